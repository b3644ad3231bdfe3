"""The dataset's metadata once its files are packed: LeRobot v3's info.json, meta/episodes (where each
episode's rows and frames are), tasks.parquet, and our sidecars (canonical.json, the contract as used, the
robot description, the manifest with each episode's files and their sha256)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from dataengine.base.atomic import OutputError, sha256_file, write_bytes, write_text
from dataengine.core.kinematics import resolve_urdf
from dataengine.core.layout import canonical_layout
from dataengine.dataset import format as fmt
from dataengine.dataset.encoder_facts import svt_facts
from dataengine.dataset.manifest import iter_manifest, rewrite_manifest
from dataengine.dataset.packing import PackPlan
from dataengine.dataset.video import probe
from dataengine.episode.canonicalize import profile_masks


def episode_outputs(plan: PackPlan, uid: str, shas: dict[str, str]) -> dict[str, str]:
    """{file: sha256} of the packed files an episode lives in: the manifest's per-episode record."""
    out = {}
    for key, slot in plan.slots[uid].items():
        rel = slot.location.data_path() if key == "data" else slot.location.video_path(key)
        out[rel] = shas[rel]
    return out


def _episode_rows(placements, plan: PackPlan, tasks_of: dict[str, str], fps: float, start: int) -> list[dict]:
    """meta/episodes rows of `placements`, the episodes from number `start` on (one meta/episodes file's)."""
    rows = []
    for k, p in enumerate(placements, start):
        slots = plan.slots[p.uid]
        d = slots["data"].location
        e = {
            "episode_index": p.episode_index,
            "tasks": [tasks_of[p.uid]],
            "length": p.length,
            "data/chunk_index": d.chunk_index,
            "data/file_index": d.file_index,
            "dataset_from_index": p.from_index,
            "dataset_to_index": p.from_index + p.length,
        }
        for key, slot in sorted(slots.items()):
            if key == "data":
                continue
            e[f"videos/{key}/chunk_index"] = slot.location.chunk_index
            e[f"videos/{key}/file_index"] = slot.location.file_index
            e[f"videos/{key}/from_timestamp"] = slot.frames_before / fps
            e[f"videos/{key}/to_timestamp"] = (slot.frames_before + p.length) / fps
        m = fmt.FileLocation.of(k // fmt.EPISODES_PER_META_FILE)
        e["meta/episodes/chunk_index"], e["meta/episodes/file_index"] = m.chunk_index, m.file_index
        rows.append(e)
    return rows


def write_metadata(
    out: Path,
    lc,
    placements: list,
    plan: PackPlan,
    shas: dict[str, str],
    tasks: dict[str, int],
    tasks_of: dict[str, str],
    sizes: tuple[float, float],
    executor: str = "local",
    workers: int | None = None,
    copied: set[str] = frozenset(),
    preset: str = fmt.VIDEO["preset"],
) -> None:
    """`copied`: the packed video files that hold a source's packets rather than our encode; `preset`: the
    SVT-AV1 preset our encodes ran at."""
    from dataengine.dataset.stats import compute as compute_stats

    c = lc.contract
    lay = canonical_layout()
    videos = _video_features(out, plan, copied, preset)
    info = _info(c, lay, placements, len(tasks), sizes, videos)
    write_text(out / fmt.INFO, json.dumps(info, indent=4) + "\n")
    _write_episodes(out, placements, plan, tasks_of, c.source.control_hz)
    buf = io.BytesIO()
    pq.write_table(tasks_table(tasks), buf)
    write_bytes(out / fmt.TASKS, buf.getvalue())
    canonical = {"layout": lay.to_dict(), "profiles": {c.name: _profile(c, lay, _copy_urdf(out, lc))}}
    write_text(out / fmt.CANONICAL, json.dumps(canonical, indent=1) + "\n")
    write_text(out / fmt.CONTRACT, lc.text)
    write_text(out / fmt.CONTRACT_SHA, lc.sha256 + "\n")
    compute_stats(out, executor=executor, workers=workers)  # from the parquet just written, never from memory
    write_outputs(out, placements, plan, shas)


def _video_features(out: Path, plan: PackPlan, copied: set[str], preset: str) -> dict[str, dict]:
    """Each view's shape from its first packed file, and what every file holds."""
    videos: dict[str, dict] = {}
    for f in plan.files:
        if f.key == "data":
            continue
        s = probe(out / f.rel)
        v = videos.setdefault(f.key, {"shape": [s.height, s.width, 3], "files": {}, "first": f.rel})
        if v["shape"][:2] != [s.height, s.width]:  # packed apart by format, but one feature has one shape
            raise OutputError(
                f"{out / f.rel}: {s.width} x {s.height} frames, but {v['first']} of the same view has "
                f"{v['shape'][1]} x {v['shape'][0]}: set the view's cameras[].size in the contract"
            )
        encoded = f.rel not in copied
        facts = svt_facts(str(preset)) if encoded else None  # probed once per PyAV build and preset
        v["files"][f.rel] = fmt.file_facts(s.codec, s.pix_fmt, not encoded, facts)
    for v in videos.values():
        del v["first"]
    return videos


def _info(c, lay, placements: list, n_tasks: int, sizes: tuple[float, float], videos: dict) -> dict:
    """LeRobot v3's info.json."""
    fps = c.source.control_hz
    return {
        "codebase_version": fmt.CODEBASE_VERSION,
        "robot_type": c.source.robot.name,
        "total_episodes": len(placements),
        "total_frames": sum(p.length for p in placements),
        "total_tasks": n_tasks,
        "chunks_size": fmt.CHUNKS_SIZE,
        "data_files_size_in_mb": sizes[0],
        "video_files_size_in_mb": sizes[1],
        "fps": fps,
        "splits": {"train": f"0:{len(placements)}"},
        "data_path": fmt.DATA_PATH,
        "video_path": fmt.VIDEO_PATH if videos else None,
        "features": fmt.features(lay.dims, lay.slot_names(), videos, fps),
    }


def _copy_urdf(out: Path, lc) -> dict | None:
    """A copy of the robot description keeps the dataset self-describing; where it is and what it was."""
    robot = lc.contract.source.robot
    if not robot.urdf:
        return None
    src = resolve_urdf(robot.urdf, lc.base_dir)
    write_bytes(out / fmt.ROBOT_URDF, src.read_bytes())
    return {"file": fmt.ROBOT_URDF, "source": robot.urdf, "sha256": sha256_file(out / fmt.ROBOT_URDF)}


def _profile(c, lay, urdf: dict | None) -> dict:
    """canonical.json's entry for this source: its robot, masks, control and thresholds."""
    smask, amask = profile_masks(c, lay)
    return {
        "embodiment": c.source.robot.embodiment,
        "robot": {
            "name": c.source.robot.name,
            "arms": c.source.robot.arms,
            "base": c.source.robot.base,
        },
        "state_mask": smask.tolist(),
        "action_mask": amask.tolist(),
        "control": c.control.model_dump(),
        "control_hz": c.source.control_hz,
        "thresholds": c.tiers.model_dump(),
        "urdf": urdf,
    }


def write_outputs(out: Path, placements: list, plan: PackPlan, shas: dict[str, str]) -> None:
    """The manifest with each retained episode's place and files (with their sha256), streamed a batch at a
    time (placements are the retained rows in manifest order), and the dataset card."""
    order = iter(placements)

    def place(r: dict) -> None:
        if r["status"] != "retained":
            return
        p = next(order, None)
        if p is None or p.uid != r["episode_uid"]:
            raise OutputError(f"{out / fmt.MANIFEST}: episode {r['episode_uid']} is retained but not placed")
        r["episode_index"], r["dataset_from_index"] = p.episode_index, p.from_index
        r["outputs"] = json.dumps(episode_outputs(plan, p.uid, shas), sort_keys=True)

    rewrite_manifest(out / fmt.MANIFEST, place)
    write_text(out / fmt.CARD, dataset_card(out))


def manifest_counts(out: Path) -> tuple[int, int, float, dict[str, int]]:
    """(episodes, retained, retained hours, rejected by reason) from the manifest, a batch at a time."""
    from collections import Counter

    rows = retained = 0
    seconds, reasons = 0.0, Counter()
    for r in iter_manifest(out / fmt.MANIFEST, ("status", "reason", "duration_s")):
        rows += 1
        if r["status"] == "retained":
            retained += 1
            seconds += r["duration_s"] or 0.0
        else:
            reasons[r["reason"]] += 1
    return rows, retained, seconds / 3600, dict(reasons)


def dataset_card(out: Path, verdict: dict | None = None) -> str:
    """README.md in the dataset root, as LeRobot's writer leaves one: what this is and where it came from.
    Derived from the metadata and the manifest only (no clock), so a resumed run writes the same bytes. With
    `verdict` (the validator's JSON report), the validator's verdict too: `corpus build` validates each
    dataset it writes. The card is no part of meta/final.json: writing the verdict changes no fingerprint."""
    info = json.loads((out / fmt.INFO).read_text())
    canonical = json.loads((out / fmt.CANONICAL).read_text())
    name, prof = next(iter(canonical["profiles"].items()))
    robot = prof.get("robot") or {}
    rows, kept, hours, reasons = manifest_counts(out)
    sha = (out / fmt.CONTRACT_SHA).read_text().strip() if (out / fmt.CONTRACT_SHA).is_file() else "?"
    lines = [
        f"# {name}",
        "",
        "A LeRobot v3.0 dataset in the MM-ABC 80-D canonical layout, written by the MM-ABC data engine.",
        "",
        "| | |",
        "|---|---|",
        f"| profile | `{name}` |",
        f"| embodiment | `{prof.get('embodiment')}` |",
        f"| robot | {robot.get('name', '?')}: {robot.get('arms', '?')} arm(s), base {robot.get('base', '?')} |",
        f"| control rate | {info.get('fps')} Hz |",
        f"| contract | `meta/contract.yaml`, sha256 `{sha}` |",
        f"| episodes | {kept} retained of {rows} ({rows - kept} rejected) |",
        f"| frames | {info.get('total_frames')} ({hours:.4f} h) |",
    ]
    if reasons:
        lines.append(
            "| rejected by reason | " + ", ".join(f"{k} x{v}" for k, v in sorted(reasons.items())) + " |"
        )
    lines += [
        "",
        "Every decision, with its reason and the source file's sha256, is in `meta/manifest.parquet`.",
        # no verdict here: this line is written before any validation (the section below states it)
        "Check it with `dataengine-validate .` (exit 0 when every check passes, 1 when one fails).",
        "",
    ]
    if verdict is not None:
        checks = verdict.get("checks", {}).values()
        count = {
            s: sum(c.get("status") == s for c in checks) for s in ("passed", "failed", "skipped", "warning")
        }
        failed = sorted(k for k, c in verdict.get("checks", {}).items() if c.get("status") == "failed")
        lines += [
            "## Validation",
            "",
            f"`dataengine-validate`: **{'valid' if verdict.get('ok') else 'invalid'}** "
            f"(exit {0 if verdict.get('ok') else 1}), "
            f"{verdict.get('episodes_checked', 0)} episodes checked: {count['passed']} checks passed, "
            f"{count['failed']} failed, {count['warning']} with warnings, {count['skipped']} skipped "
            "(not applicable here)." + (f" Failed: {', '.join(f'`{c}`' for c in failed)}." if failed else ""),
            "",
        ]
    return "\n".join(lines)


def write_card_verdict(out: Path, verdict: dict) -> None:
    """The dataset card again, with the validator's verdict (after `corpus build` validated the dataset)."""
    write_text(out / fmt.CARD, dataset_card(out, verdict))


def _write_episodes(
    out: Path, placements: list, plan: PackPlan, tasks_of: dict[str, str], fps: float
) -> None:
    """meta/episodes in files of EPISODES_PER_META_FILE rows, each built when it is written (a million rows
    as dicts would be about 1.5 GB); files left from a larger dataset removed."""
    written = set()
    per = fmt.EPISODES_PER_META_FILE
    for start in range(0, max(len(placements), 1), per):
        part = _episode_rows(placements[start : start + per], plan, tasks_of, fps, start)
        rel = fmt.FileLocation.of(start // per).episodes_path()
        buf = io.BytesIO()
        table = pa.Table.from_pylist(part) if part else pa.table({"episode_index": pa.array([], pa.int64())})
        pq.write_table(table, buf)
        write_bytes(out / rel, buf.getvalue())
        written.add(rel)
    for f in sorted((out / "meta" / "episodes").rglob("*.parquet")):
        if f.relative_to(out).as_posix() not in written:
            f.unlink()


def tasks_table(tasks: dict[str, int]) -> pa.Table:
    """LeRobot v3 reads tasks.parquet with pandas and takes each task string from the frame's index, so the
    table carries the pandas index metadata (written here without depending on pandas)."""
    t = pa.table(
        {
            "task_index": pa.array(list(tasks.values()), pa.int64()),
            "__index_level_0__": pa.array(list(tasks.keys()), pa.string()),
        }
    )
    meta = {
        "index_columns": ["__index_level_0__"],
        "column_indexes": [
            {
                "name": None,
                "field_name": None,
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": {"encoding": "UTF-8"},
            }
        ],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": None,
                "field_name": "__index_level_0__",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.3.3",
    }
    return t.replace_schema_metadata({"pandas": json.dumps(meta)})
