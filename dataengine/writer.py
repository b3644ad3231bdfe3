"""Pass 2 (`dataengine write`): the retained segments as a LeRobot-v3-compatible dataset.

Layout (one data file and one video file per episode and view, which v3 allows, so episodes are
independent work units that can run in any order and resume):

    data/chunk-XXX/file-YYY.parquet                        observation.state, action, masks, timestamps
    videos/observation.images.<view>/chunk-XXX/file-YYY.mp4   AV1 (libsvtav1, yuv420p, g=2, crf 30)
    meta/info.json, meta/stats.json, meta/tasks.parquet, meta/episodes/chunk-000/file-000.parquet
    meta/canonical.json, meta/contract.yaml, meta/manifest.parquet   (our sidecars)
    meta/done/<episode_uid>.json                            done record, written last per episode

Every file is written under a temporary name and renamed. A rerun skips episodes whose done record and files
verify and redoes the rest; outputs are deterministic, so the result is byte-identical to an uninterrupted
run whatever the worker count.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .atomic import (
    DirectoryLock,
    OutputError,
    clean_temporaries,
    commit,
    sha256_file,
    tmp_name,
    write_bytes,
    write_text,
)
from .canonicalize import profile_masks, rebase
from .executors import run_units
from .kinematics import resolve_urdf
from .layout import canonical_layout
from .manifest import read_manifest, write_manifest
from .pipeline import process
from .plan import PLAN_FILE, _contract
from .sources import list_episodes
from .stats import compute as compute_stats

os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its whole configuration per stream otherwise

CHUNK = 1000
VIDEO = {"codec": "libsvtav1", "pix_fmt": "yuv420p", "gop": 2, "crf": "30", "preset": "10"}
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"


def view_key(view: str) -> str:
    return f"observation.images.{view}"


def _loc(episode_index: int) -> dict:
    return {"chunk_index": episode_index // CHUNK, "file_index": episode_index % CHUNK}


# --- frames -----------------------------------------------------------------------------------------------


def decode_frames(stream, positions: np.ndarray) -> tuple[list[np.ndarray], str]:
    """Frames at the given positions of an image stream, and their pixel format (rgb24 or bgr24)."""
    import cv2

    frames = [stream.frames[int(i)] for i in positions]
    if not frames:
        return [], "rgb24"
    enc = frames[0].encoding
    if enc in ("jpeg", "png"):
        out = []
        for f in frames:
            img = cv2.imdecode(np.frombuffer(f.data, np.uint8), cv2.IMREAD_COLOR)
            if img is None:
                raise OutputError(f"{stream.name}: frame {f.index} does not decode")
            out.append(img)
        return out, "bgr24"
    if enc == "video":
        from adapters.video import VideoReader

        with VideoReader(frames[0].file) as v:
            return v.frames([f.timestamp_s for f in frames], fmt="rgb24"), "rgb24"
    # raw arrays in an HDF5 file or a zarr store
    file, key = frames[0].file, frames[0].key
    idx = np.array([f.index for f in frames])
    if file.endswith((".hdf5", ".h5", ".he5")):
        import h5py

        with h5py.File(file, "r") as h:
            ds = h[key]
            uniq, inv = np.unique(idx, return_inverse=True)
            arr = ds[uniq.tolist()]
            return [arr[i] for i in inv], "rgb24"
    import zarr

    arr = zarr.open_array(str(Path(file) / key), mode="r")
    return [arr[int(i)] for i in idx], "rgb24"


def encode_video(path: Path, frames: list[np.ndarray], fmt: str, fps: float) -> None:
    import av

    h, w = frames[0].shape[:2]
    tmp = tmp_name(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with av.open(str(tmp), "w", format="mp4") as c:
            s = c.add_stream(VIDEO["codec"], rate=int(round(fps)))
            s.width, s.height, s.pix_fmt = w - w % 2, h - h % 2, VIDEO["pix_fmt"]
            s.codec_context.gop_size = VIDEO["gop"]
            s.options = {"crf": VIDEO["crf"], "preset": VIDEO["preset"]}
            for img in frames:
                vf = av.VideoFrame.from_ndarray(
                    np.ascontiguousarray(img[: h - h % 2, : w - w % 2]), format=fmt
                )
                for p in s.encode(vf):
                    c.mux(p)
            for p in s.encode():
                c.mux(p)
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def stream_copy(stream, positions: np.ndarray, fps: float, path: Path) -> bool:
    """Copy an already-encoded source video's packets for the retained frames instead of re-encoding.

    Only when it is exact: the frames are one contiguous run of the source video, the run starts on a
    keyframe, the packets need no reordering (no B-frames), and the source frame rate is the control rate.
    Returns False (and writes nothing) otherwise, and the caller re-encodes.
    """
    import av

    refs = [stream.frames[int(i)] for i in positions]
    if not refs or refs[0].encoding != "video" or len({r.file for r in refs}) != 1:
        return False
    idx = np.array([r.index for r in refs])
    if not (np.diff(idx) == 1).all():
        return False
    start_s = refs[0].timestamp_s
    with av.open(refs[0].file) as src:
        s = src.streams.video[0]
        if abs(float(s.average_rate or 0) - fps) > 1e-6:
            return False
        tb = float(s.time_base)
        packets = [p for p in src.demux(s) if p.size and p.pts is not None]
        frame_of = lambda p: int(round(p.pts * tb * fps - start_s * fps))  # noqa: E731
        chosen = [p for p in packets if 0 <= frame_of(p) < len(refs)]
        if len(chosen) != len(refs) or not chosen[0].is_keyframe:
            return False
        pts = [p.pts for p in chosen]
        if pts != sorted(pts) or any(p.dts is not None and p.dts != p.pts for p in chosen):
            return False  # reordered (B-frames): a cut could orphan references
        tmp = tmp_name(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            with av.open(str(tmp), "w", format="mp4") as dst:
                o = dst.add_stream_from_template(s, opaque=True)  # copy codec data, no encoder needed
                base = chosen[0].pts
                for p in chosen:
                    p.pts -= base
                    p.dts = p.pts
                    p.stream = o
                    dst.mux(p)
            commit(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    return True


# --- one episode ------------------------------------------------------------------------------------------


class SourceReadError(Exception):
    """The source cannot be read where pass 1 did not look (it decodes no image): the episode is rejected
    in pass 2, not the run."""


def _reading(what: str, out: Path, fn, *args):
    """`fn(*args)` (reading the source, maybe writing a copy into `out`), with failures to read the source
    raised as SourceReadError. Engine errors (a missing URDF: configuration, not data) and failures to
    write into `out` (disk full, permissions) pass through and stop the run."""
    import errno

    import av

    from adapters.video import VideoError

    from .errors import EngineError

    try:
        return fn(*args)
    except EngineError:
        raise
    except OSError as e:
        target = getattr(e, "filename", None)
        ours = target is not None and Path(str(target)).resolve().is_relative_to(out.resolve())
        if ours or e.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS):
            raise
        raise SourceReadError(f"{what}: {type(e).__name__}: {e}") from None
    except (VideoError, ValueError, EOFError, RuntimeError, av.error.FFmpegError) as e:
        # av's InvalidDataError is a ValueError; a truncated video is a VideoError or one of these
        raise SourceReadError(f"{what}: {type(e).__name__}: {e}") from None


def write_unit(out: str, contract_path: str, contract_sha: str, ref, row: dict, task_index: int) -> tuple:
    """Write one retained episode. Runs in a worker. Returns ("written", {relative path: sha256}) or
    ("unreadable", message) when its source fails to read."""
    import av

    try:
        return "written", _write_episode(Path(out), contract_path, contract_sha, ref, row, task_index)
    except SourceReadError as e:
        return "unreadable", f"{ref.source}: episode {ref.episode_id}: {e}"
    except (OSError, av.error.FFmpegError) as e:  # disk full, unwritable directory, encoder failure
        raise OutputError(f"{ref.source}: episode {ref.episode_id}: cannot write its output: {e}") from None


def _write_episode(out: Path, contract_path: str, contract_sha: str, ref, row: dict, task_index: int) -> dict:
    out = Path(out)
    lc = _contract(contract_path, contract_sha)
    c = lc.contract
    lay = canonical_layout()
    o = _reading("source", out, process, lc, ref, True)
    d = o.decision
    if d.status != "retained" or list(d.retained) != [row["retained_start"], row["retained_stop"]]:
        raise OutputError(
            f"{ref.source}: episode {ref.episode_id}: pass 2 decides {d.status} {d.retained}, the "
            f"manifest says {row['retained_start']}..{row['retained_stop']}; the source changed, plan again"
        )
    ce, se = o.canonical, o.synced
    a, b = d.retained
    n = b - a
    ep_index, from_index = row["episode_index"], row["dataset_from_index"]
    fps = c.source.control_hz
    bp = lay.slice("body.base_pose")
    state, action = ce.state.copy(), ce.action.copy()
    if ce.state_mask[bp].all():  # base pose relative to the first retained frame, state and action alike
        ref_pose = state[a, bp].copy()
        state = rebase(state, a, lay, ref_pose)
        if ce.action_mask[bp].all():
            action = rebase(action, a, lay, ref_pose)
    state, action = state[a:b].astype(np.float32), action[a:b].astype(np.float32)
    fi = np.arange(n, dtype=np.int64)
    cols = {
        "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(state.ravel()), lay.dims),
        "action": pa.FixedSizeListArray.from_arrays(pa.array(action.ravel()), lay.dims),
        "observation.state_mask": pa.FixedSizeListArray.from_arrays(
            pa.array(np.tile(ce.state_mask, n)), lay.dims
        ),
        "action_mask": pa.FixedSizeListArray.from_arrays(pa.array(np.tile(ce.action_mask, n)), lay.dims),
        "timestamp": pa.array((fi / fps).astype(np.float32)),
        "frame_index": pa.array(fi),
        "episode_index": pa.array(np.full(n, ep_index, dtype=np.int64)),
        "index": pa.array(from_index + fi),
        "task_index": pa.array(np.full(n, task_index, dtype=np.int64)),
        "source_timestamp_ns": pa.array(se.grid_ns[a:b].astype(np.int64)),
    }
    outputs: dict[str, str] = {}
    loc = _loc(ep_index)
    data_rel = DATA_PATH.format(**loc)
    buf = io.BytesIO()
    pq.write_table(pa.table(cols), buf)
    write_bytes(out / data_rel, buf.getvalue())
    outputs[data_rel] = sha256_file(out / data_rel)
    for cam in c.cameras:
        m = se.cameras.get(cam.view)
        im = o.raw.images.get(cam.stream)
        if m is None or im is None:
            continue
        pos = m.index[a:b]
        if (pos < 0).any():
            raise OutputError(
                f"{ref.source}: episode {ref.episode_id}: camera {cam.view} has no frame for "
                f"{int((pos < 0).sum())} retained steps"
            )
        rel = VIDEO_PATH.format(video_key=view_key(cam.view), **loc)
        what = f"camera {cam.view}"
        if not _reading(what, out, stream_copy, im, pos, fps, out / rel):
            frames, fmt = _reading(what, out, decode_frames, im, pos)
            encode_video(out / rel, frames, fmt, fps)
        outputs[rel] = sha256_file(out / rel)
    # the done record is written last: its presence means every file above is complete
    # with the indices written into the files: a later rejection renumbers the episodes after it
    placed = {
        "episode_index": ep_index,
        "dataset_from_index": from_index,
        "task_index": task_index,
        # and what decided their content: another contract or another cut means another episode
        "contract_sha256": contract_sha,
        "retained": [row["retained_start"], row["retained_stop"]],
    }
    write_text(
        out / "meta" / "done" / f"{row['episode_uid']}.json",
        json.dumps({"outputs": outputs, **placed}, indent=1),
    )
    return outputs


def _verified(out: Path, row: dict, task_index: int, contract_sha: str) -> dict | None:
    """The episode's outputs when its done record matches this plan (same place, contract and cut) and
    every file it lists is intact; None when it must be written."""
    p = out / "meta" / "done" / f"{row['episode_uid']}.json"
    try:
        rec = json.loads(p.read_text())
        outputs = rec["outputs"]
        placed = (
            rec["episode_index"],
            rec["dataset_from_index"],
            rec["task_index"],
            rec["contract_sha256"],
            rec["retained"],
        )
    except (OSError, ValueError, KeyError):
        return None
    want = (
        row["episode_index"],
        row["dataset_from_index"],
        task_index,
        contract_sha,
        [row["retained_start"], row["retained_stop"]],
    )
    if placed != want:
        return None
    for rel, sha in outputs.items():
        f = out / rel
        if not f.is_file() or sha256_file(f) != sha:
            return None
    return outputs


# --- the whole dataset ------------------------------------------------------------------------------------


def write(out: Path, executor: str = "local", workers: int | None = None, on_episode=None) -> dict:
    out = Path(out)
    meta = out / "meta"
    try:
        plan_info = json.loads((meta / PLAN_FILE).read_text())
        rows = read_manifest(meta / "manifest.parquet")
    except OSError:
        raise OutputError(f"{out}: no plan here (run `dataengine plan` first)") from None
    with DirectoryLock(out):
        clean_temporaries(out)
        lc = _contract(plan_info["contract_path"], plan_info["contract_sha256"])
        sources = [Path(s) for s in plan_info["sources"]] or None
        refs = {(str(r.source), r.episode_id): r for r in list_episodes(lc, sources).refs}
        fresh, unreadable = set(), []
        while True:  # once, unless a source fails to read in pass 2: then again, renumbered without it
            kept = [r for r in rows if r["status"] == "retained"]
            tasks: dict[str, int] = {}
            start = 0
            for i, r in enumerate(kept):  # indices from the manifest alone: independent of workers and order
                r["episode_index"], r["dataset_from_index"] = i, start
                start += r["retained_stop"] - r["retained_start"]
                tasks.setdefault(r["language"] or "", len(tasks))
            todo, done = [], {}
            for r in kept:
                v = _verified(out, r, tasks[r["language"] or ""], plan_info["contract_sha256"])
                if v is None:
                    ref = refs.get((r["source"], r["episode_key"]))
                    if ref is None:
                        raise OutputError(
                            f"{r['source']}: episode {r['episode_key']} is no longer in the sources"
                        )
                    todo.append(
                        (
                            str(out),
                            plan_info["contract_path"],
                            plan_info["contract_sha256"],
                            ref,
                            r,
                            tasks[r["language"] or ""],
                        )
                    )
                else:
                    done[r["episode_uid"]] = v
            failed = []
            for unit, (kind, result) in zip(
                todo, run_units(write_unit, todo, executor, workers), strict=True
            ):
                if kind == "unreadable":
                    failed.append((unit[4], result))
                    continue
                first = unit[4]["episode_uid"] not in fresh  # a renumbered rewrite is not progress
                fresh.add(unit[4]["episode_uid"])
                done[unit[4]["episode_uid"]] = result
                if on_episode and first:
                    on_episode(unit[4])
            if not failed:
                break
            for r, message in failed:
                _reject_in_pass2(r, message)
                unreadable.append(message)
            write_manifest(meta / "manifest.parquet", rows)  # the decision is recorded before the rewrite
            _update_plan_summary(meta, rows)
        for r in kept:
            r["outputs"] = json.dumps(done[r["episode_uid"]], sort_keys=True)
        finalize(out, lc, kept, rows, tasks)
        _remove_orphans(out, kept)
    written = len(fresh & {r["episode_uid"] for r in kept})
    return {
        "written": written,
        "skipped": len(kept) - written,
        "episodes": len(kept),
        "frames": start,
        "unreadable": unreadable,
    }


def _update_plan_summary(meta: Path, rows: list[dict]) -> None:
    from .manifest import summary

    try:
        old = json.loads((meta / "plan_summary.json").read_text())
    except (OSError, ValueError):
        old = {}
    new = summary(rows)
    new.update({k: old[k] for k in ("problems", "contract") if k in old})
    write_text(meta / "plan_summary.json", json.dumps(new, indent=2) + "\n")


def _reject_in_pass2(row: dict, message: str) -> None:
    findings = json.loads(row.get("findings") or "[]")
    findings.append(
        {
            "tier": 0,
            "code": "t0_unreadable",
            "message": message + " (found in pass 2; once the source is repaired, plan again to retry it)",
        }
    )
    row.update(
        status="rejected",
        reason="t0_unreadable",
        tier=0,
        findings=json.dumps(findings),
        retained_start=None,
        retained_stop=None,
        episode_index=None,
        dataset_from_index=None,
        outputs=None,
    )


def _remove_orphans(out: Path, kept: list[dict]) -> None:
    """Files no retained episode owns: the parts an unreadable episode left, or files of a renumbered
    episode's old place. Only under data/, videos/ and meta/done/, which the writer alone fills."""
    owned = {rel for r in kept for rel in json.loads(r["outputs"])}
    uids = {f"{r['episode_uid']}.json" for r in kept}
    for top in ("data", "videos"):
        for f in sorted((out / top).rglob("*")) if (out / top).is_dir() else []:
            if f.is_file() and f.relative_to(out).as_posix() not in owned:
                f.unlink()
    done = out / "meta" / "done"
    for f in sorted(done.glob("*.json")) if done.is_dir() else []:
        if f.name not in uids:
            f.unlink()


def finalize(out: Path, lc, kept: list[dict], rows: list[dict], tasks: dict[str, int]) -> None:
    c = lc.contract
    lay = canonical_layout()
    meta = out / "meta"
    fps = c.source.control_hz
    names = lay.slot_names()
    shapes: dict[str, list[int]] = {}
    codecs: dict[str, str] = {}
    ep_rows = []
    for r in kept:
        loc = _loc(r["episode_index"])
        n = r["retained_stop"] - r["retained_start"]
        e = {
            "episode_index": r["episode_index"],
            "tasks": [r["language"] or ""],
            "length": n,
            "data/chunk_index": loc["chunk_index"],
            "data/file_index": loc["file_index"],
            "dataset_from_index": r["dataset_from_index"],
            "dataset_to_index": r["dataset_from_index"] + n,
        }
        for rel in json.loads(r["outputs"]):
            if rel.startswith("videos/"):
                key = rel.split("/")[1]
                e[f"videos/{key}/chunk_index"] = loc["chunk_index"]
                e[f"videos/{key}/file_index"] = loc["file_index"]
                e[f"videos/{key}/from_timestamp"] = 0.0
                e[f"videos/{key}/to_timestamp"] = n / fps
                if key not in shapes:
                    from adapters.video import VideoReader

                    with VideoReader(out / rel) as v:
                        shapes[key] = [v.size[1], v.size[0], 3]
                        codecs[key] = {"libdav1d": "av1"}.get(v.codec, v.codec)
        e["meta/episodes/chunk_index"], e["meta/episodes/file_index"] = 0, 0
        ep_rows.append(e)
    total = sum(e["length"] for e in ep_rows)
    features = {
        "observation.state": {"dtype": "float32", "shape": [lay.dims], "names": names},
        "action": {"dtype": "float32", "shape": [lay.dims], "names": names},
        "observation.state_mask": {"dtype": "bool", "shape": [lay.dims], "names": names},
        "action_mask": {"dtype": "bool", "shape": [lay.dims], "names": names},
    }
    for key, shape in sorted(shapes.items()):
        features[key] = {
            "dtype": "video",
            "shape": shape,
            "names": ["height", "width", "channels"],
            "info": {
                "video.fps": fps,
                "video.height": shape[0],
                "video.width": shape[1],
                "video.codec": "av1",
                "video.pix_fmt": VIDEO["pix_fmt"],
                "video.is_depth_map": False,
                "has_audio": False,
                "video.g": VIDEO["gop"],
                "video.crf": int(VIDEO["crf"]),
            },
        }
    features.update(
        {
            "timestamp": {"dtype": "float32", "shape": [1], "names": None},
            "frame_index": {"dtype": "int64", "shape": [1], "names": None},
            "episode_index": {"dtype": "int64", "shape": [1], "names": None},
            "index": {"dtype": "int64", "shape": [1], "names": None},
            "task_index": {"dtype": "int64", "shape": [1], "names": None},
            "source_timestamp_ns": {"dtype": "int64", "shape": [1], "names": None},
        }
    )
    info = {
        "codebase_version": "v3.0",
        "robot_type": c.source.robot.name,
        "total_episodes": len(ep_rows),
        "total_frames": total,
        "total_tasks": len(tasks),
        "chunks_size": CHUNK,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 500,
        "fps": fps,
        "splits": {"train": f"0:{len(ep_rows)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if shapes else None,
        "features": features,
    }
    write_text(meta / "info.json", json.dumps(info, indent=4) + "\n")
    buf = io.BytesIO()
    pq.write_table(
        pa.Table.from_pylist(ep_rows) if ep_rows else pa.table({"episode_index": pa.array([], pa.int64())}),
        buf,
    )
    write_bytes(meta / "episodes" / "chunk-000" / "file-000.parquet", buf.getvalue())
    buf = io.BytesIO()
    pq.write_table(_tasks_table(tasks), buf)
    write_bytes(meta / "tasks.parquet", buf.getvalue())
    smask, amask = profile_masks(c, lay)
    urdf = None
    if c.source.robot.urdf:  # a copy of the robot description keeps the dataset self-describing
        src = resolve_urdf(c.source.robot.urdf, lc.base_dir)
        write_bytes(meta / "robot.urdf", src.read_bytes())
        urdf = {
            "file": "meta/robot.urdf",
            "source": c.source.robot.urdf,
            "sha256": sha256_file(meta / "robot.urdf"),
        }
    canonical = {
        "layout": lay.to_dict(),
        "profiles": {
            c.name: {
                "embodiment": c.source.robot.embodiment,
                "state_mask": smask.tolist(),
                "action_mask": amask.tolist(),
                "control": c.control.model_dump(),
                "control_hz": fps,
                "thresholds": c.tiers.model_dump(),
                "urdf": urdf,
            }
        },
    }
    write_text(meta / "canonical.json", json.dumps(canonical, indent=1) + "\n")
    write_text(meta / "contract.yaml", lc.text)
    write_text(meta / "contract.sha256", lc.sha256 + "\n")
    compute_stats(out)  # recomputed from the parquet just written, never from memory
    by_uid = {r["episode_uid"]: r for r in kept}
    write_manifest(meta / "manifest.parquet", [by_uid.get(r["episode_uid"], r) for r in rows])


def _tasks_table(tasks: dict[str, int]) -> pa.Table:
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
