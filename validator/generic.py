"""Validation of a LeRobot dataset this engine did not write (codebase v2.0, v2.1 or v3.0): every check that
needs none of our sidecars (canonical.json, contract.yaml, manifest.parquet).

What LeRobot itself defines is checked by its rules:
- metadata: info.json totals, splits and chunks against the episodes metadata, the tasks and the files on
  disk (a subset of a dataset is reported once, not once per missing episode);
- rows: columns as info.json declares them, frame_index, episode_index, the global index and task_index;
- time: consecutive timestamps 1/fps apart within `tolerance_s` (LeRobotDataset's default, 1e-4 s); the
  tolerance the dataset needs is reported as a note;
- motion: frozen, spike, constant and action-frozen over the state and action, by LeRobot's names or those
  the user gives or validator/keys.py proposes;
- video: the same per-episode decode as for our datasets (frames, pts, seeks, resolution, black, frozen),
  for v3 packed files their episodes tiling them (a `to_timestamp` one frame off, which LeRobot's loader
  never reads, is a warning), and the codec the files hold against the one info.json states (a warning);
- statistics: min, max, mean, population std and count recomputed per episode and compared with
  episodes_stats.jsonl (v2.1) or the `stats/` columns (v3.0); stats.json (v2.0, v3.0) against the
  count-weighted aggregate, which is how LeRobot merges episodes, quantiles included (those LeRobot 0.4
  estimates from histograms, so they match within 1 % of the channel's range).

Checks that need our sidecars are skipped with their reason, never passed silently; so is every check
that cannot run here (no state to read, episodes too short, metadata that does not read).
"""

from __future__ import annotations

import math
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import codec
from .files import check_duplicates, check_video_files, data_file_offsets
from .generic_episode import TOLERANCE_S, Context, check_episode
from .generic_meta import (
    INDEX_COLUMNS,
    OURS,
    REQUIRED,
    TEMPLATE_FIELDS,
    VERSIONS,
    Foreign,
    hw_of,
    load,
    path_of,
)
from .generic_stats import dataset_stats, targets
from .keys import MotionKeys, choose
from .levels import left_out
from .pools import pool_context
from .registry import FOREIGN, check
from .report import Failure, Report, ranges
from .stats_check import shapes

NOT_APPLICABLE = {
    "manifest.episodes": "no meta/manifest.parquet: a LeRobot dataset not written by this engine",
    "manifest.sha256": "no meta/manifest.parquet: a LeRobot dataset not written by this engine",
    "contract.slots": "no meta/contract.yaml",
    "contract.mask_profile": "no meta/canonical.json masks",
    "contract.control_mode": "no meta/contract.yaml control mode",
    "contract.joint_limits": "no URDF in the dataset",
    "contract.gripper_range": "no canonical gripper slots",
    "rot.orthonormal": "no 6-D rotation layout (meta/canonical.json)",
    "rot.roundtrip": "no 6-D rotation layout (meta/canonical.json)",
    "rot.continuity": "no 6-D rotation layout (meta/canonical.json)",
    "values.masked_zero": "no masks: a LeRobot dataset not written by this engine",
    "values.action_lag": "needs the control mode a contract declares",
    "values.action_swap": "needs the control mode a contract declares",
    "values.action_scale": "needs the contract's joint slots (which targets command which joints)",
    "time.timestamp": "LeRobot timestamps are checked by time.sync",
    "time.source_monotonic": "no source_timestamp_ns column",
    "time.gap": "no source_timestamp_ns column (time.sync bounds every step)",
    "video.content": "not a synthetic source",
    "video.encoder": "LeRobot's info.json records no encoder facts of its own files (only the codec: video.codec)",
}


WHAT = {  # what a check means here, where its canonical description does not apply
    "meta.files": "meta/info.json and the metadata files of its LeRobot version exist and parse",
    "schema.info": "info.json: a known codebase_version, fps, every feature with dtype and shape, path templates",
    "schema.parquet": "every episode's data file exists and reads; its columns are the declared features",
    "schema.counts": "totals, splits and chunks against the episodes metadata; row ranges, rows per file",
    "schema.index": "frame_index, episode_index, the global index and task_index per row; tasks listed",
    "values.finite": "every float entry is finite",
    "values.duplicate_episode": "no episode's numeric data is an exact copy of another episode's",
    "values.spike": "no one-frame spike in a state or action channel (out and straight back, far beyond its steps)",
    "values.action_frozen": "no action channel constant for a whole episode while the same-named state moves",
    "stats.match": "per-episode statistics and stats.json equal LeRobot's definitions recomputed from the data",
}


def applies(root: Path) -> bool:
    """A LeRobot dataset without any sidecar of ours (a damaged one of ours still fails meta.files)."""
    root = Path(root)
    return (root / "meta/info.json").is_file() and not any((root / p).exists() for p in OURS)


@check("schema.info", level="dataset", kinds=(FOREIGN,), reads="meta/info.json")
def _check_info(ds: Foreign, rep: Report) -> bool:
    def fail(where, expected, actual):
        rep.fail(Failure("schema.info", ds.name, None, f"meta/info.json {where}", str(expected), str(actual)))

    rep.ran("schema.info")
    info = ds.info
    if ds.version not in VERSIONS:
        fail(
            "codebase_version", f"a LeRobot version this validator reads ({', '.join(VERSIONS)})", ds.version
        )
        return False
    ok = rep.tallies["schema.info"].failed
    if not isinstance(info.get("fps"), (int, float)) or not info["fps"] > 0:
        fail("fps", "a positive number", info.get("fps"))
    feats = info.get("features")
    if not isinstance(feats, dict) or not feats:
        fail("features", "an object of features", type(feats).__name__)
        return False
    for key, f in feats.items():
        if not isinstance(f, dict) or "dtype" not in f or not isinstance(f.get("shape"), list):
            fail(f"features.{key}", "dtype and shape", f)
        elif f["dtype"] == "video":
            vfps = (f.get("info") or {}).get("video.fps")
            if hw_of(f) is None:
                fail(
                    f"features.{key}.shape",
                    "[height, width, channels] or [channels, height, width]",
                    f["shape"],
                )
            if vfps is not None and float(vfps) != float(info.get("fps") or 0):
                fail(f"features.{key}.info.video.fps", info.get("fps"), vfps)
    for key in INDEX_COLUMNS:
        if key not in feats:
            fail(f"features.{key}", "declared", "missing")
    size = info.get("chunks_size", 1000)
    if not isinstance(size, int) or isinstance(size, bool) or size <= 0:
        fail("chunks_size", "a positive integer", size)
        return False
    for key in ("data_path", "video_path"):
        template = info.get(key)
        if template is None and key == "video_path":
            continue
        try:
            path_of(template, info, {"episode_index": 0}, "observation.images.x")
        except (AttributeError, KeyError, ValueError, IndexError, TypeError):
            fail(key, f"a path template of {', '.join(TEMPLATE_FIELDS)}", template)
    if any(isinstance(f, dict) and f.get("dtype") == "video" for f in feats.values()) and not isinstance(
        info.get("video_path"), str
    ):
        fail("video_path", "a path template", info.get("video_path"))
    return rep.tallies["schema.info"].failed == ok


@check(
    "schema.counts",
    level="dataset",
    kinds=(FOREIGN,),
    reads="meta/info.json totals, splits and chunks; the episodes metadata",
)
def _check_counts(ds: Foreign, rep: Report) -> None:
    """Totals, splits, chunks and row ranges against the episodes metadata."""

    def fail(where, expected, actual, message=""):
        rep.fail(Failure("schema.counts", ds.name, None, where, str(expected), str(actual), message))

    info, eps = ds.info, ds.episodes
    n = len(eps)
    rep.ran("schema.counts")
    meta = REQUIRED[ds.version][0]
    if info.get("total_episodes") != n:
        fail("meta/info.json total_episodes", f"{n} ({meta})", info.get("total_episodes"))
    total = sum(int(e["length"]) for e in eps)
    if info.get("total_frames") != total:
        fail(
            "meta/info.json total_frames", f"{total} (sum of the lengths in {meta})", info.get("total_frames")
        )
    if ds.tasks is not None and info.get("total_tasks") != len(ds.tasks):
        fail("meta/info.json total_tasks", f"{len(ds.tasks)} (the tasks file)", info.get("total_tasks"))
    for split, span in (info.get("splits") or {}).items():
        rep.ran("schema.counts")
        try:
            a, b = (int(x) for x in str(span).split(":"))
            if not 0 <= a <= b <= n:
                raise ValueError
        except ValueError:
            fail(f"meta/info.json splits.{split}", f"a:b within the {n} episodes", span)
    videos = [k for k, f in info["features"].items() if f.get("dtype") == "video"]
    if ds.version != "v3.0":
        size = int(info.get("chunks_size") or 1000)
        if "total_chunks" in info and info["total_chunks"] != max(1, math.ceil(n / size)):
            fail(
                "meta/info.json total_chunks",
                f"{max(1, math.ceil(n / size))} ({n} episodes of {size})",
                info["total_chunks"],
            )
        if "total_videos" in info and info["total_videos"] != n * len(videos):
            fail(
                "meta/info.json total_videos",
                f"{n * len(videos)} ({n} episodes x {len(videos)} views)",
                info["total_videos"],
            )
    got = [int(e["episode_index"]) for e in eps]
    if got != list(range(n)):
        fail(
            f"{meta} episode_index",
            f"0..{n - 1}, each once",
            ranges(got) if len(set(got)) == n else "repeats",
        )
    if ds.version == "v3.0":
        start = 0
        for e in eps:
            rep.ran("schema.counts")
            a, b = e.get("dataset_from_index"), e.get("dataset_to_index")
            if a != start or b is None or b - a != e["length"]:
                fail(
                    f"meta/episodes episode {e['episode_index']} row range",
                    f"{start}..{start + e['length']}",
                    f"{a}..{b}",
                )
            start += int(e["length"])


@check(
    "schema.index", level="dataset", kinds=(FOREIGN,), reads="the episodes metadata's tasks, the tasks file"
)
def _check_episode_tasks(ds: Foreign, rep: Report) -> None:
    """Every task an episode lists is in the tasks file."""
    for e in ds.episodes:
        if ds.tasks is not None and any(t not in ds.tasks for t in e.get("tasks") or []):
            rep.fail(
                Failure(
                    "schema.index",
                    ds.name,
                    int(e["episode_index"]),
                    f"{REQUIRED[ds.version][0]} tasks",
                    f"tasks listed in {REQUIRED[ds.version][1]}",
                    e.get("tasks"),
                )
            )


@check(
    "schema.parquet",
    "video.open",
    level="dataset",
    kinds=(FOREIGN,),
    reads="the files the path templates name",
)
def _present(ds: Foreign, rep: Report) -> tuple[list[dict], dict[int, set[str]]]:
    """Episodes whose data file exists, and per episode the video keys whose file exists. What is missing is
    one finding per kind of file, naming the episodes, however many there are."""
    feats = ds.info["features"]
    videos = sorted(k for k, f in feats.items() if f.get("dtype") == "video")
    have, views = [], {}
    missing_data: dict[str, list[int]] = {}
    missing_video: dict[str, list[int]] = {}  # view -> episodes
    video_files: dict[str, list[str]] = {}  # view -> the missing files, in episode order
    for e in ds.episodes:
        k = int(e["episode_index"])
        rel = path_of(ds.info["data_path"], ds.info, e)
        rep.ran("schema.parquet")
        if (ds.root / rel).is_file():
            have.append(e)
        else:
            missing_data.setdefault(rel, []).append(k)
        views[k] = set()
        for key in videos:
            if ds.version == "v3.0" and e.get(f"videos/{key}/chunk_index") is None:
                rep.ran("video.open")
                rep.fail(
                    Failure(
                        "video.open", ds.name, k, f"meta/episodes videos/{key}", "a video reference", "none"
                    )
                )
                continue
            vrel = path_of(ds.info["video_path"], ds.info, e, key)
            rep.ran("video.open")
            if (ds.root / vrel).is_file():
                views[k].add(key)
            else:
                missing_video.setdefault(key, []).append(k)
                video_files.setdefault(key, []).append(vrel)
    n = len(ds.episodes)
    meta = REQUIRED[ds.version][0]
    if missing_data:
        gone = sorted(k for ks in missing_data.values() for k in ks)
        first = sorted(missing_data)[0]
        rep.fail(
            Failure(
                "schema.parquet",
                ds.name,
                None,
                "data files",
                f"data for the {n} episodes {meta} and meta/info.json (total_episodes, splits) list",
                f"{n - len(gone)} episodes with data; none for episodes {ranges(gone)}",
                f"{first} is missing: a copy of part of a dataset keeps its full metadata",
            )
        )
    for key, ks in sorted(missing_video.items()):
        files = list(dict.fromkeys(video_files[key]))
        rep.fail(
            Failure(
                "video.open",
                ds.name,
                ks[0] if len(ks) == 1 else None,
                files[0] if len(files) == 1 else f"{files[0]} and {len(files) - 1} more",
                "the video file",
                f"missing for episodes {ranges(ks)}",
                near_miss(ds.root, files[0]),
            )
        )
    return have, views


def near_miss(root: Path, rel: str) -> str:
    """Where a file that the path template names, and the disk lacks, is instead: the same file (numbers
    compared by value, so chunk-0 is chunk-000) under another folder. '' when there is none."""

    def norm(parts):
        return [re.sub(r"\d+", lambda m: str(int(m.group())), p) for p in parts]

    def common(a, b):
        k = 0
        while k < min(len(a), len(b)) and a[-1 - k] == b[-1 - k]:
            k += 1
        return k

    want = Path(rel).parts
    best = None
    for p in root.rglob(f"*{Path(rel).suffix}"):
        got = p.relative_to(root).parts
        score = (common(norm(want), norm(got)), common(want, got))
        if score[0] >= 2 and p.is_file() and (best is None or score > best[0]):
            best = (score, got)
    if best is None:
        return ""
    (_, raw), got = best
    if raw >= 2 and raw < len(want):  # the same tail under another folder
        return (
            f"found under {'/'.join(got[: len(got) - raw])}/, not {'/'.join(want[: len(want) - raw])}/: "
            "the files are not where meta/info.json video_path puts them"
        )
    return f"found as {'/'.join(got)}: the files are not named as meta/info.json video_path names them"


def _run(args):
    return check_episode(*args)


def validate(
    root: Path,
    sample: int | None = None,
    workers: int = 1,
    seed: int = 0,
    allow_empty: bool = False,
    state_keys: list[str] | None = None,
    action_keys: list[str] | None = None,
    level: str = "full",
) -> Report:
    """`state_keys`, `action_keys`: the features the motion checks read (default: LeRobot's names, else
    those proposed from the features' names); a key the dataset lacks is a ValueError (a usage error).
    `level`: how deep it reads (validator.levels)."""
    rep = Report(datasets=[str(Path(root).resolve())])
    ds = load(root)
    for f in ds.problems:
        rep.fail(f)
    rep.ran("meta.files", 1 + len(REQUIRED.get(ds.version, ())))
    for code, why in NOT_APPLICABLE.items():
        rep.skip(code, why)
    if ds.info is None:
        return _unreached(rep, "meta/info.json does not read (see meta.files)")
    rep.note(
        f"{ds.root.name}: a LeRobot {ds.version} dataset not written by this engine (no meta/canonical.json): "
        "LeRobot's own rules; the contract, mask and rotation checks need our sidecars"
    )
    rep.what.update(WHAT)
    if not _check_info(ds, rep):
        return _unreached(
            rep, "meta/info.json does not describe a dataset this validator reads (see schema.info)"
        )
    if ds.episodes is None:
        return _unreached(rep, f"{REQUIRED[ds.version][0]} does not read (see meta.files)")
    keys = _motion_keys(ds, rep, state_keys, action_keys)
    _check_counts(ds, rep)
    _check_episode_tasks(ds, rep)
    _check_not_empty(ds, rep, allow_empty)
    have, views = _present(ds, rep)
    first_row = _check_files(ds, rep, level)
    eps = have
    if sample is not None and sample < len(eps):
        pick = np.random.default_rng(seed).choice(len(eps), sample, replace=False)
        eps = [eps[k] for k in sorted(pick)]
        rep.sampled = True
    if level == "meta":  # no episode's rows or frames are read
        if ds.version != "v3.0" and ds.info.get("video_path"):
            rep.note(
                f"{ds.root.name}: --level meta: a {ds.version} video file per episode is opened by the "
                "episode checks, which this level leaves out (their codecs and frame counts are not checked)"
            )
        shapes(ds.stats, ds.info.get("features") or {}, rep, ds.name)
        return left_out(rep, level, FOREIGN)
    per = _check_episodes(ds, rep, eps, first_row, views, keys, seed, workers, level)
    left_out(rep, level, FOREIGN)  # first: a video check --level data leaves out says so, not "no file"
    _judge_dataset(ds, rep, per)
    if not ds.episodes:
        return _unreached(rep, "the dataset holds no episode")
    if not per:
        return _unreached(rep, "no episode's data file reads (see schema.parquet)")
    return rep


def _motion_keys(ds: Foreign, rep: Report, state_keys, action_keys) -> MotionKeys:
    """The features the motion checks read, and the report's note on why those."""
    try:
        keys = choose(ds.info["features"], state_keys, action_keys)
    except ValueError as e:
        raise ValueError(f"{ds.root}: {e}") from None
    if keys.why:
        rep.note(f"{ds.root.name}: {keys.why}")
    _skip_motion(rep, keys)
    return keys


@check("dataset.empty", level="dataset", kinds=(FOREIGN,), reads="the episodes metadata")
def _check_not_empty(ds: Foreign, rep: Report, allow_empty: bool) -> None:
    rep.ran("dataset.empty")
    if not ds.episodes and not allow_empty:
        rep.fail(
            Failure("dataset.empty", ds.name, None, REQUIRED[ds.version][0], "at least one episode", "0")
        )


def _check_files(ds: Foreign, rep: Report, level: str = "full") -> dict[int, int]:
    """v3.0's packed files: rows per data file, episodes tiling each video file. Returns each episode's
    first row inside its data file. At --level meta a file that does not open is reported here."""
    if ds.version != "v3.0":
        rep.skip("video.span", f"LeRobot {ds.version}: one video file per episode, nothing to tile")
        return {}
    first_row = data_file_offsets(ds, rep, unread=level == "meta", foreign=True)
    if ds.info.get("video_path"):
        check_video_files(ds, rep, foreign=True, unread=level != "full")
    return first_row


def _check_episodes(
    ds: Foreign, rep: Report, eps, first_row, views, keys, seed: int, workers: int, level: str = "full"
) -> list:
    """Every episode's checks (validator.generic_episode), in workers; their reports merged into `rep`.
    Returns what the dataset level needs of each episode whose rows read."""
    start, acc = {}, 0
    for e in ds.episodes:  # the global index of an episode's first row, by LeRobot's numbering
        k = int(e["episode_index"])
        start[k] = int(e.get("dataset_from_index", acc)) if ds.version == "v3.0" else acc
        acc += int(e["length"])
    ctx = Context(
        ds.root, ds.name, ds.version, ds.fps, ds.info, ds.tasks, seed, ds.stats_file, targets(ds), keys, level
    )
    units = []
    for e in eps:
        k = int(e["episode_index"])
        stored = ds.episode_stats.get(k) if ds.stats_file else None
        units.append((ctx, e, first_row.get(k, 0), start[k], views[k], stored))
    if workers > 1 and len(units) > 1:  # forkserver: forking a process that already runs threads can hang
        with ProcessPoolExecutor(min(workers, len(units)), mp_context=pool_context()) as pool:
            results = list(pool.map(_run, units))
    else:
        results = [_run(u) for u in units]
    per = []
    for r, s in results:
        rep.merge(r)
        if s is not None:
            per.append(s)
    return per


def _judge_dataset(ds: Foreign, rep: Report, per: list) -> None:
    """What needs every episode: the timestamps' tolerance, the files' codecs (v2.x), duplicates and
    stats.json; and why a video check that never ran did not."""
    features = ds.info["features"]
    if per:
        worst = max(s.worst_step for s in per)
        rep.note(
            f"{ds.root.name}: timestamps step 1/fps within {worst:.3g} s: LeRobotDataset loads it with "
            f"tolerance_s >= {max(worst, 0):.3g} (its default is {TOLERANCE_S:g})"
        )
    if any(f.get("dtype") in ("video", "image") for f in features.values()):
        rep.note(
            f"{ds.root.name}: statistics of image and video features are not recomputed "
            "(LeRobot computes them from sampled, downscaled frames)"
        )
    if ds.version != "v3.0":  # one file per episode: the files' codecs are what the episodes' decode read
        for key in sorted({k for s in per for k in s.codecs}):
            seen = dict(s.codecs[key] for s in per if key in s.codecs)
            codec.judge(ds.name, key, features[key], seen, rep, warn=True)
    check_duplicates(ds, rep)
    dataset_stats(ds, rep, per, complete=len(per) == len(ds.episodes) and not rep.sampled)
    videos = any(f.get("dtype") == "video" for f in features.values())
    for code in [c for c, t in rep.tallies.items() if c.startswith("video.") and t.checked == 0]:
        rep.skip(
            code, "no video file to decode (see video.open)" if videos else "the dataset declares no video"
        )


def _skip_motion(rep: Report, keys: MotionKeys) -> None:
    """The motion checks without a state or an action to read say so (the episodes give the other
    reasons: too few frames, channels that do not pair)."""
    if not keys.state:
        rep.skip("values.state_frozen", keys.missing("state"))
    for role, have in (("state", keys.state), ("action", keys.action)):
        if not have:
            rep.skip("values.action_frozen", keys.missing(role))
    if not keys.state and not keys.action:
        for code in ("values.constant", "values.spike"):
            rep.skip(code, keys.missing("state") + "; " + keys.missing("action"))


def _unreached(rep: Report, why: str) -> Report:
    """Every check validation stopped before: its reason, never an empty one."""
    for t in rep.tallies.values():
        if t.checked == 0 and not t.skipped:
            t.skipped = why
    return rep
