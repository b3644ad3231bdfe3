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

import hashlib
import json
import math
import re
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from . import codec
from .dataset import read_tasks
from .episode import episode_rows, first_spike, frozen_run, resolution
from .files import check_duplicates, check_video_files, data_file_offsets
from .keys import MotionKeys, choose
from .pools import pool_context
from .report import Failure, Report, ranges
from .stats_check import QUANTILES, Moments
from .tiers_view import Thresholds
from .video import check_video

VERSIONS = ("v2.0", "v2.1", "v3.0")
TOLERANCE_S = 1e-4  # LeRobotDataset(tolerance_s=1e-4): the default a user loads with
OURS = ("meta/canonical.json", "meta/contract.yaml", "meta/manifest.parquet")
INDEX_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")
REQUIRED = {
    "v3.0": ("meta/episodes", "meta/tasks.parquet", "meta/stats.json"),
    "v2.1": ("meta/episodes.jsonl", "meta/tasks.jsonl", "meta/episodes_stats.jsonl"),
    "v2.0": ("meta/episodes.jsonl", "meta/tasks.jsonl", "meta/stats.json"),
}
STAT_TOL = 1e-4  # float32 statistics of float32 data, relative to the value's scale and the channel's range
QUANTILE_TOL = 0.01  # of the channel's range
MOVING = 1e-2  # a state channel spanning this much moves (an action frozen beside it is a finding)...
IDLE_SHARE = (
    0.01  # ...unless that is under 1% of the feature's widest channel (an unused arm beside a used one)
)
ENGINE = Thresholds()  # the engine's default thresholds: the same motion rules on datasets without a contract
CONSTANT_MIN_FRAMES = 10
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


@dataclass
class Foreign:
    root: Path
    info: dict | None = None
    episodes: list[dict] | None = None  # sorted by episode_index
    tasks: dict[str, int] | None = None
    stats: dict | None = None  # stats.json (v2.0, v3.0)
    episode_stats: dict[int, dict] = field(default_factory=dict)  # episode -> feature -> stat -> values
    stats_file: str = ""  # where the per-episode statistics live
    problems: list[Failure] = field(default_factory=list)

    @property
    def name(self) -> str:
        return str(self.root)

    @property
    def version(self) -> str:
        return str((self.info or {}).get("codebase_version"))

    @property
    def fps(self) -> float:
        return float(self.info["fps"])


def _jsonl(path: Path) -> list[dict]:
    rows = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except ValueError as e:
                raise ValueError(f"line {k}: {e}") from None
    return rows


def _v3_episodes(path: Path) -> tuple[list[dict], dict[int, dict]]:
    rows, stats = [], {}
    for f in sorted(path.glob("chunk-*/file-*.parquet")):
        for r in pq.read_table(f).to_pylist():
            e = r.get("episode_index")
            per = stats.setdefault(e, {})
            for k in [k for k in r if k.startswith("stats/")]:
                feature, _, stat = k[len("stats/") :].rpartition("/")
                if r[k] is not None:
                    per.setdefault(feature, {})[stat] = r.pop(k)
                else:
                    r.pop(k)
            rows.append(r)
    return rows, stats


def load(root: Path) -> Foreign:
    ds = Foreign(Path(root))

    def problem(rel, expected, actual):
        ds.problems.append(Failure("meta.files", ds.name, None, rel, expected, actual))

    try:
        ds.info = json.loads((ds.root / "meta/info.json").read_text())
        if not isinstance(ds.info, dict):
            raise ValueError(f"a JSON {type(ds.info).__name__}, not an object")
    except (OSError, ValueError) as e:
        problem("meta/info.json", "a readable JSON object", f"{type(e).__name__}: {e}")
        ds.info = None
        return ds
    if ds.version not in VERSIONS:
        return ds  # schema.info names the version
    for rel in REQUIRED[ds.version]:
        p = ds.root / rel
        present = (
            p.is_dir() and any(p.glob("chunk-*/file-*.parquet")) if rel == "meta/episodes" else p.is_file()
        )
        if not present:
            problem(rel, "the file", "missing")
            continue
        try:
            if rel == "meta/episodes":
                ds.episodes, ds.episode_stats = _v3_episodes(p)
                ds.stats_file = "meta/episodes stats/"
            elif rel == "meta/tasks.parquet":
                ds.tasks = read_tasks(p)
            elif rel.endswith("stats.json"):
                ds.stats = json.loads(p.read_text())
            elif rel == "meta/episodes.jsonl":
                ds.episodes = _jsonl(p)
            elif rel == "meta/tasks.jsonl":
                ds.tasks = {r["task"]: int(r["task_index"]) for r in _jsonl(p)}
            elif rel == "meta/episodes_stats.jsonl":
                ds.episode_stats = {int(r["episode_index"]): r["stats"] for r in _jsonl(p)}
                ds.stats_file = rel
        except Exception as e:  # any parse error of any of the formats is the same finding
            problem(rel, "a readable file", f"{type(e).__name__}: {e}")
    if ds.episodes is not None:
        bad = [
            r
            for r in ds.episodes
            if not isinstance(r.get("episode_index"), int)
            or not isinstance(r.get("length"), int)
            or r["length"] < 0
        ]
        if bad:
            problem(
                REQUIRED[ds.version][0], "episode_index and length on every row", f"{len(bad)} rows without"
            )
            ds.episodes = None
        else:
            ds.episodes.sort(key=lambda r: r["episode_index"])
    return ds


def _hw(f: dict) -> tuple[int, int] | None:
    """(height, width) of a video/image feature, whichever order its names give ([h, w, c] or [c, h, w])."""
    shape, names = f.get("shape") or [], f.get("names") or []
    if len(shape) != 3:
        return None
    if isinstance(names, list) and "height" in names and "width" in names:
        return int(shape[names.index("height")]), int(shape[names.index("width")])
    return (int(shape[1]), int(shape[2])) if shape[0] in (1, 3, 4) else (int(shape[0]), int(shape[1]))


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
            if _hw(f) is None:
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
            _path(template, info, {"episode_index": 0}, "observation.images.x")
        except (AttributeError, KeyError, ValueError, IndexError, TypeError):
            fail(key, f"a path template of {', '.join(TEMPLATE_FIELDS)}", template)
    if any(isinstance(f, dict) and f.get("dtype") == "video" for f in feats.values()) and not isinstance(
        info.get("video_path"), str
    ):
        fail("video_path", "a path template", info.get("video_path"))
    return rep.tallies["schema.info"].failed == ok


TEMPLATE_FIELDS = ("episode_chunk", "episode_index", "video_key", "chunk_index", "file_index")


def _path(template: str, info: dict, e: dict, key: str | None = None) -> str:
    k = int(e["episode_index"])
    fields = {
        "episode_chunk": k // int(info.get("chunks_size") or 1000),
        "episode_index": k,
        "video_key": key,
        "chunk_index": e.get(f"videos/{key}/chunk_index" if key else "data/chunk_index", 0),
        "file_index": e.get(f"videos/{key}/file_index" if key else "data/file_index", 0),
    }
    return template.format_map(fields)


def _check_counts(ds: Foreign, rep: Report) -> None:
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
    for e in eps:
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
        rel = _path(ds.info["data_path"], ds.info, e)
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
            vrel = _path(ds.info["video_path"], ds.info, e, key)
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


@dataclass
class Context:
    root: Path
    dataset: str
    version: str
    fps: float
    info: dict
    tasks: dict[str, int] | None
    seed: int
    stats_file: str
    targets: dict = field(default_factory=dict)  # feature -> quantile -> (stats.json value, tolerance)
    keys: MotionKeys = field(default_factory=lambda: MotionKeys(("observation.state",), ("action",)))


@dataclass
class EpisodeStats:
    """What the dataset-level checks (statistics, codecs) need of one episode."""

    count: int
    moments: dict[str, Moments]
    quantiles: dict[str, dict[str, np.ndarray]]  # feature -> q01.. -> exact per-episode quantile
    worst_step: float  # the largest |timestamp step - 1/fps|
    below: dict[str, dict[str, np.ndarray]]  # values below each stats.json quantile - tol, per channel
    upto: dict[str, dict[str, np.ndarray]]  # ... at or below it + tol
    codecs: dict[str, tuple[str, str]] = field(default_factory=dict)  # view -> (its file, the codec it holds)


def _matrix(col: pa.ChunkedArray, n: int) -> np.ndarray:
    """A numeric column as (n, d) float64, whether it is scalar, a list or a nested list per row."""
    arr = col.combine_chunks()
    while (
        pa.types.is_list(arr.type)
        or pa.types.is_fixed_size_list(arr.type)
        or pa.types.is_large_list(arr.type)
    ):
        arr = arr.flatten()
    v = arr.to_numpy(zero_copy_only=False).astype(np.float64)
    if n == 0 or len(v) % n:
        raise ValueError(f"{len(v)} values for {n} rows")
    return v.reshape(n, len(v) // n)


def _compare(
    stored: dict, want: dict, rng: np.ndarray, where: str, fail, sep: str = ".", bounds: dict | None = None
) -> None:
    """One episode's (or the dataset's) statistics of one feature, by LeRobot's definitions. A quantile in
    `bounds` may lie anywhere between the order statistics around its rank (linear, lower, nearest and
    histogram estimates all do), give or take 1 % of the range."""
    bounds = bounds or {}
    for stat, value in want.items():
        if stat not in stored:
            continue
        try:
            got = np.asarray(stored[stat], dtype=np.float64).ravel()
        except (TypeError, ValueError):
            fail(f"{where}{sep}{stat}", "numbers", repr(stored[stat])[:60])
            return
        if got.shape != value.shape:
            fail(f"{where}{sep}{stat}", f"{value.size} values", f"{got.size}")
            return
        if stat == "count":
            tol = np.zeros_like(value)
        elif stat in QUANTILES:
            tol = 1e-6 + QUANTILE_TOL * rng
        else:  # float32 accumulation: a constant channel's std comes out near |mean| x 1e-6, not 0
            tol = 1e-6 + STAT_TOL * (np.abs(value) + np.abs(want["mean"]) + rng)
        if stat in bounds:
            lo, hi = bounds[stat]
            bad = (got < lo - tol) | (got > hi + tol)
        else:
            bad = ~(np.abs(got - value) <= tol)
        if bad.any():
            d = int(np.flatnonzero(bad)[0])
            expected = f"{value[d]:.6g} (recomputed)"
            if stat in bounds:
                expected = f"within [{bounds[stat][0][d]:.6g}, {bounds[stat][1][d]:.6g}] (the values around its rank)"
            fail(f"{where}{sep}{stat}[{d}]", expected, f"{got[d]:.6g}")
            return


def check_episode(ctx: Context, ep: dict, first_row: int, start: int, views: set[str], stored: dict | None):
    rep = Report()
    e = int(ep["episode_index"])
    n_meta = int(ep["length"])
    feats = ctx.info["features"]

    def fail(check, where, expected, actual, message=""):
        rep.fail(Failure(check, ctx.dataset, e, where, str(expected), str(actual), message))

    def warn(check, where, expected, actual, message=""):
        rep.warn(Failure(check, ctx.dataset, e, where, str(expected), str(actual), message))

    rep.episodes_checked = 1
    rel = _path(ctx.info["data_path"], ctx.info, ep)
    rep.ran("schema.parquet")
    try:
        t = (
            pq.read_table(ctx.root / rel)
            if ctx.version != "v3.0"
            else episode_rows(ctx.root / rel, first_row, n_meta)
        )
    except Exception as exc:
        fail("schema.parquet", rel, "a readable parquet file", f"{type(exc).__name__}: {exc}")
        return rep, None
    n = t.num_rows
    x: dict[str, np.ndarray] = {}
    for key, f in feats.items():
        if f.get("dtype") == "video":
            continue
        if key not in t.column_names:
            fail("schema.parquet", f"{rel} column {key}", "present (meta/info.json declares it)", "missing")
            return rep, None
        if f.get("dtype") in ("image", "string") or not n:
            continue
        try:
            x[key] = _matrix(t.column(key), n)
        except Exception as exc:  # strings, structs, ragged lists
            fail(
                "schema.parquet",
                f"{rel} column {key}",
                f"{f['dtype']} {f['shape']}",
                f"{t.schema.field(key).type} ({exc})",
            )
            return rep, None
        width = int(np.prod(f["shape"])) if f["shape"] else 1
        if x[key].shape[1] != width:
            fail(
                "schema.parquet",
                f"{rel} column {key}",
                f"{width} values per row ({f['shape']})",
                x[key].shape[1],
            )
            return rep, None
    extra = sorted(set(t.column_names) - set(feats))
    if extra:
        fail("schema.parquet", f"{rel} column {extra[0]}", "a column meta/info.json declares", "undeclared")
    rep.ran("schema.counts")
    if n != n_meta:
        fail("schema.counts", rel, f"{n_meta} rows ({REQUIRED[ctx.version][0]})", n)
    if not n:
        return rep, None
    # --- indices ---
    rep.ran("schema.index")
    ar = np.arange(n)
    checks = [("frame_index", ar), ("episode_index", np.full(n, e)), ("index", start + ar)]
    for name, want in checks:
        got = x[name][:, 0].astype(np.int64)
        bad = got != want
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            fail("schema.index", f"{rel} row {k} {name}", int(want[k]), int(got[k]))
    if ctx.tasks is not None:  # else meta.files reported the tasks file
        allowed = {ctx.tasks[s] for s in ep.get("tasks") or [] if s in ctx.tasks} or set(ctx.tasks.values())
        ti = x["task_index"][:, 0].astype(np.int64)
        bad = ~np.isin(ti, sorted(allowed))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            fail(
                "schema.index",
                f"{rel} row {k} task_index",
                f"one of {sorted(allowed)} (the episode's tasks)",
                int(ti[k]),
            )
    # --- time, by LeRobot's rule ---
    rep.ran("time.sync")
    ts = x["timestamp"][:, 0]
    steps = np.abs(np.diff(ts) - 1 / ctx.fps)
    worst = float(steps.max()) if len(steps) else 0.0
    if worst > TOLERANCE_S:
        k = int(np.argmax(steps)) + 1
        fail(
            "time.sync",
            f"{rel} frame {k} timestamp",
            f"a step of {1 / ctx.fps:.6f} s within {TOLERANCE_S:g} s",
            f"{ts[k] - ts[k - 1]:.6f} s",
            f"this episode needs tolerance_s >= {worst:.3g}",
        )
    # --- values ---
    values = {
        k: v for k, v in x.items() if k not in INDEX_COLUMNS and feats[k].get("dtype", "").startswith("float")
    }
    if not values:
        rep.skip("values.finite", "no float feature")
    for key, v in values.items():
        rep.ran("values.finite")
        bad = ~np.isfinite(v)
        if bad.any():
            r, d = np.argwhere(bad)[0]
            fail("values.finite", f"{rel} frame {r} {key}[{d}]", "a finite value", v[r, d])
    keys = ctx.keys  # the dataset's state and action, by LeRobot's names or as chosen (validator/keys.py)
    st = np.concatenate([values[k] for k in keys.state], axis=1) if keys.state else None
    ac = np.concatenate([values[k] for k in keys.action], axis=1) if keys.action else None
    state_name = " + ".join(keys.state)
    frames = int(round(ENGINE.frozen_max_s * ctx.fps))
    if st is not None and n <= frames:
        rep.skip("values.state_frozen", f"every episode has {frames} frames or fewer: no run to judge")
    if st is not None and n > frames:
        rep.ran("values.state_frozen")
        same = (np.diff(st, axis=0) == 0).all(axis=1)
        commanded = (
            (np.diff(ac, axis=0) != 0).any(axis=1)
            if ac is not None and len(ac) == n
            else np.ones(n - 1, bool)
        )
        a = frozen_run(same, frames, commanded)
        if same.all():
            fail(
                "values.state_frozen",
                f"{rel} {state_name}",
                "a state that changes",
                f"all {st.shape[1]} channels identical on all {n} frames",
            )
        elif a is not None:
            fail(
                "values.state_frozen",
                f"{rel} frames {a}.. {state_name}",
                "a state that changes while its action does",
                f"more than {frames} identical frames ({ENGINE.frozen_max_s:g} s) while the action changes",
            )
    if n < CONSTANT_MIN_FRAMES:
        why = f"every episode has fewer than {CONSTANT_MIN_FRAMES} frames"
        for code in ("values.constant", "values.spike", "values.action_frozen"):
            rep.skip(code, why)
    state_flat = st is not None and bool((np.ptp(st, axis=0) == 0).all())  # state_frozen says it
    for key in dict.fromkeys(keys.state + keys.action):
        v = values[key]
        if n < CONSTANT_MIN_FRAMES:
            continue
        rep.ran("values.constant")
        flat = np.flatnonzero(np.ptp(v, axis=0) == 0)
        if len(flat) and not (key in keys.state and state_flat):
            warn(
                "values.constant",
                f"{rel} {key}[{ranges(flat.tolist())}]",
                "channels that change",
                f"{len(flat)} of {v.shape[1]} channels constant over all {n} frames",
            )
        rep.ran("values.spike")
        for d in range(v.shape[1]):
            spike = first_spike(v[:, d], ENGINE)
            if spike is not None:
                k, least = spike
                fail(
                    "values.spike",
                    f"{rel} frame {k} {key}[{d}]",
                    f"within {least:.3g} of its neighbours (the channel's own spike threshold)",
                    f"{v[k, d]:.4g} between {v[k - 1, d]:.4g} and {v[k + 1, d]:.4g}",
                )
                break
    if st is not None and ac is not None and st.shape != ac.shape:
        rep.skip(
            "values.action_frozen",
            f"the state has {st.shape[1]} channels, the action {ac.shape[1]}: no channel pairs with one",
        )
    elif st is not None and ac is not None and n >= CONSTANT_MIN_FRAMES:
        # channel d of the action is the target of channel d of the state only where both name them alike
        same_names = [feats[k].get("names") for k in keys.state] == [
            feats[k].get("names") for k in keys.action
        ]
        if not same_names:
            rep.skip("values.action_frozen", "the state and the action name their channels differently")
        else:
            rep.ran("values.action_frozen")
        # exactly 0 throughout is an unused (padded) channel, not a frozen one
        span = np.ptp(st, axis=0)
        least = np.maximum(
            np.maximum(MOVING, IDLE_SHARE * span.max(initial=0.0)), [3 * resolution(c) for c in st.T]
        )
        frozen = np.flatnonzero((np.ptp(ac, axis=0) == 0) & (ac[0] != 0) & (span > least))
        if same_names and len(frozen):
            d = int(frozen[0])
            fail(
                "values.action_frozen",
                f"{rel} {' + '.join(keys.action)}[{d}]",
                "an action that follows its moving state",
                f"{ac[0, d]:.4g} on all {n} frames while the state spans {np.ptp(st[:, d]):.3g}",
            )
    digest = hashlib.sha256()
    for key in sorted(values):
        digest.update(key.encode() + np.ascontiguousarray(values[key]).tobytes())
    if values:
        rep.digests[e] = digest.hexdigest()
    # --- videos ---
    moving = (np.abs(np.diff(st, axis=0)) > 1e-4).any(axis=1) if st is not None else None
    rng = np.random.default_rng([ctx.seed, e])
    codecs = {}
    for key in sorted(views):
        vrel = _path(ctx.info["video_path"], ctx.info, ep, key)
        from_ts = float(ep.get(f"videos/{key}/from_timestamp") or 0.0)
        vr = check_video(
            ctx.root / vrel,
            vrel,
            key,
            n,
            ctx.fps,
            from_ts,
            _hw(feats[key]),
            False,
            rng,
            ctx.dataset,
            e,
            moving,
        )
        for c, k in vr.checked.items():
            rep.ran(c, k)
        for f in vr.failures:
            rep.fail(f)
        if vr.codec:
            codecs[key] = (vrel, vr.codec)
    # --- statistics, by LeRobot's definitions ---
    moments, quantiles, bounds, below, upto = {}, {}, {}, {}, {}
    for key, v in x.items():
        moments[key] = Moments.of(v, np.ones_like(v, dtype=bool))
        quantiles[key] = {q: np.quantile(v, p, axis=0) for q, p in QUANTILES.items()}
        srt = np.sort(v, axis=0)
        bounds[key] = {
            q: (srt[max(0, math.floor(p * (n - 1)) - 1)], srt[min(n - 1, math.ceil(p * (n - 1)) + 1)])
            for q, p in QUANTILES.items()
        }
        below[key], upto[key] = {}, {}
        for q, (value, tol) in (ctx.targets.get(key) or {}).items():  # stats.json's pooled quantiles
            below[key][q] = (v < value - tol).sum(axis=0)
            upto[key][q] = (v <= value + tol).sum(axis=0)

    def stats_fail(where, expected, actual):
        fail("stats.match", where, expected, actual)

    if ctx.stats_file:
        rep.ran("stats.match")
        if stored is None:
            stats_fail(ctx.stats_file, "the episode's statistics", "none")
        else:
            for key, v in x.items():
                s = stored.get(key)
                rep.ran("stats.match")
                if not isinstance(s, dict):
                    stats_fail(f"{ctx.stats_file} {key}", "statistics of the feature", "none")
                    continue
                want = {
                    "min": v.min(axis=0),
                    "max": v.max(axis=0),
                    "mean": v.mean(axis=0),
                    "std": v.std(axis=0),
                    "count": np.array([n], np.float64),
                    **quantiles[key],
                }
                if ctx.version == "v3.0":
                    where, sep = f"meta/episodes stats/{key}", "/"
                else:
                    where, sep = f"{ctx.stats_file} {key}", "."
                _compare(s, want, np.ptp(v, axis=0), where, stats_fail, sep, bounds[key])
    return rep, EpisodeStats(n, moments, quantiles, worst, below, upto, codecs)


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
) -> Report:
    """`state_keys`, `action_keys`: the features the motion checks read (default: LeRobot's names, else
    those proposed from the features' names); a key the dataset lacks is a ValueError (a usage error)."""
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
    try:
        keys = choose(ds.info["features"], state_keys, action_keys)
    except ValueError as e:
        raise ValueError(f"{ds.root}: {e}") from None
    if keys.why:
        rep.note(f"{ds.root.name}: {keys.why}")
    _skip_motion(rep, keys)
    _check_counts(ds, rep)
    rep.ran("dataset.empty")
    if not ds.episodes and not allow_empty:
        rep.fail(
            Failure("dataset.empty", ds.name, None, REQUIRED[ds.version][0], "at least one episode", "0")
        )
    have, views = _present(ds, rep)
    first_row = {}
    if ds.version == "v3.0":
        first_row = data_file_offsets(ds, rep)
        if ds.info.get("video_path"):
            check_video_files(ds, rep, foreign=True)
    else:
        rep.skip("video.span", f"LeRobot {ds.version}: one video file per episode, nothing to tile")
    start, acc = {}, 0
    for e in ds.episodes:  # the global index of an episode's first row, by LeRobot's numbering
        k = int(e["episode_index"])
        start[k] = int(e.get("dataset_from_index", acc)) if ds.version == "v3.0" else acc
        acc += int(e["length"])
    eps = have
    if sample is not None and sample < len(eps):
        pick = np.random.default_rng(seed).choice(len(eps), sample, replace=False)
        eps = [eps[k] for k in sorted(pick)]
        rep.sampled = True
    ctx = Context(
        ds.root, ds.name, ds.version, ds.fps, ds.info, ds.tasks, seed, ds.stats_file, _targets(ds), keys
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
    if per:
        worst = max(s.worst_step for s in per)
        rep.note(
            f"{ds.root.name}: timestamps step 1/fps within {worst:.3g} s: LeRobotDataset loads it with "
            f"tolerance_s >= {max(worst, 0):.3g} (its default is {TOLERANCE_S:g})"
        )
    if any(f.get("dtype") in ("video", "image") for f in ds.info["features"].values()):
        rep.note(
            f"{ds.root.name}: statistics of image and video features are not recomputed "
            "(LeRobot computes them from sampled, downscaled frames)"
        )
    if ds.version != "v3.0":  # one file per episode: the files' codecs are what the episodes' decode read
        for key in sorted({k for s in per for k in s.codecs}):
            seen = dict(s.codecs[key] for s in per if key in s.codecs)
            codec.judge(ds.name, key, ds.info["features"][key], seen, rep, warn=True)
    check_duplicates(ds, rep)
    _dataset_stats(ds, rep, per, complete=len(per) == len(ds.episodes) and not rep.sampled)
    videos = any(f.get("dtype") == "video" for f in ds.info["features"].values())
    for code in [c for c, t in rep.tallies.items() if c.startswith("video.") and t.checked == 0]:
        rep.skip(
            code, "no video file to decode (see video.open)" if videos else "the dataset declares no video"
        )
    if not ds.episodes:
        return _unreached(rep, "the dataset holds no episode")
    if not per:
        return _unreached(rep, "no episode's data file reads (see schema.parquet)")
    return rep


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


def _targets(ds: Foreign) -> dict:
    """stats.json's quantiles, each with its tolerance (1 % of its feature's range there), for counting."""
    out = {}
    for key, s in (ds.stats or {}).items():
        f = (ds.info or {}).get("features", {}).get(key) or {}
        if not isinstance(s, dict) or f.get("dtype") in ("video", "image", "string", None):
            continue
        try:
            lo, hi = np.asarray(s["min"], np.float64).ravel(), np.asarray(s["max"], np.float64).ravel()
            width = int(np.prod(f.get("shape") or [1]))
            qs = {q: np.asarray(s[q], np.float64).ravel() for q in QUANTILES if q in s}
        except (KeyError, TypeError, ValueError):
            continue
        if lo.size == width and hi.size == width and all(v.size == width for v in qs.values()):
            out[key] = {q: (v, 1e-6 + QUANTILE_TOL * np.abs(hi - lo)) for q, v in qs.items()}
    return out


def _dataset_stats(ds: Foreign, rep: Report, per: list[EpisodeStats], complete: bool) -> None:
    """stats.json against LeRobot's aggregate of the episodes: count-weighted means (the pooled mean and
    variance for mean and std, and the weighted mean of each episode's quantiles). A quantile that is the
    pooled one instead (as this engine writes) passes too: counted against the stated value, per episode."""
    if ds.stats is None:
        return
    if not complete:
        rep.note(
            f"{ds.root.name}: meta/stats.json not compared: it describes every episode, "
            f"{len(per)} of {len(ds.episodes)} were read"
        )
        return

    def fail(where, expected, actual):
        rep.fail(Failure("stats.match", ds.name, None, where, expected, actual))

    for key, s in ds.stats.items():
        if key not in per[0].moments:
            continue  # image and video features (see the note), or a feature the data lacks (schema.parquet)
        rep.ran("stats.match")
        total = per[0].moments[key]
        for p in per[1:]:
            total = total.merge(p.moments[key])
        count = sum(p.count for p in per)
        want = {
            "min": total.lo,
            "max": total.hi,
            "mean": total.mean,
            "std": np.sqrt(total.m2 / max(count, 1)),
            "count": np.array([count], np.float64),
        }
        if not isinstance(s, dict):
            fail(f"meta/stats.json {key}", "statistics of the feature", type(s).__name__)
            continue
        _compare(s, want, total.hi - total.lo, f"meta/stats.json {key}", fail)
        for q, p in QUANTILES.items():
            if q not in s or q not in per[0].below.get(key, {}):
                continue  # absent (v2.x), or malformed: _targets left it out and the moments say why
            got = np.asarray(s[q], dtype=np.float64).ravel()
            weighted = sum(e.count * e.quantiles[key][q] for e in per) / max(count, 1)
            lerobot = np.abs(got - weighted) <= 1e-6 + QUANTILE_TOL * (total.hi - total.lo)
            r = math.floor(p * (count - 1))  # or the pooled quantile: r values below it, more up to it
            pooled = (sum(e.below[key][q] for e in per) <= r) & (sum(e.upto[key][q] for e in per) > r)
            bad = ~(lerobot | pooled)
            if bad.any():
                d = int(np.flatnonzero(bad)[0])
                fail(
                    f"meta/stats.json {key}.{q}[{d}]",
                    f"{weighted[d]:.6g} (LeRobot's count-weighted mean of the episodes' {q}) or the pooled {q}",
                    f"{got[d]:.6g}",
                )
