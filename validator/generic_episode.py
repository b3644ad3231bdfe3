"""Checks of one episode of a LeRobot dataset someone else wrote: its rows as info.json declares them,
indices, time by LeRobot's rule, values, motion, videos and its statistics. Each check is a registered
function (validator.registry) over `ForeignEpisode`, the rows read once; `check_episode` runs them in a
worker and returns the report and what the dataset-level checks need of the episode."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .episode import episode_rows
from .generic_meta import INDEX_COLUMNS, REQUIRED, hw_of, path_of
from .generic_stats import compare_stats
from .keys import MotionKeys
from .motion import first_spike, frozen_run, resolution
from .registry import FOREIGN, check, checks, run
from .report import Failure, Report, ranges
from .stats_check import QUANTILES, Moments
from .tiers_view import Thresholds
from .video import check_video

TOLERANCE_S = 1e-4  # LeRobotDataset(tolerance_s=1e-4): the default a user loads with
MOVING = 1e-2  # a state channel spanning this much moves (an action frozen beside it is a finding)...
IDLE_SHARE = (
    0.01  # ...unless that is under 1% of the feature's widest channel (an unused arm beside a used one)
)
ENGINE = Thresholds()  # the engine's default thresholds: the same motion rules on datasets without a contract
CONSTANT_MIN_FRAMES = 10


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
    depth: str = "full"  # --level: the episode checks that read more are left out (registry.DEPTHS)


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


@dataclass
class Statistics:
    """One episode's statistics per numeric feature, by LeRobot's definitions."""

    moments: dict[str, Moments] = field(default_factory=dict)
    quantiles: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    bounds: dict[str, dict] = field(default_factory=dict)  # the order statistics around each quantile's rank
    below: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    upto: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)


class ForeignEpisode:
    """One episode while it is checked: its rows (read by the schema.parquet check) and what several checks
    derive from them, computed once."""

    def __init__(self, ctx: Context, ep: dict, first_row: int, start: int, views: set[str], stored):
        self.ctx, self.ep, self.first_row, self.start, self.stored = ctx, ep, first_row, start, stored
        self.view_keys = sorted(views)
        self.e = int(ep["episode_index"])
        self.n_meta = int(ep["length"])
        self.feats = ctx.info["features"]
        self.rep = Report(episodes_checked=1)
        self.rel = path_of(ctx.info["data_path"], ctx.info, ep)
        self.table = None
        self.x: dict[str, np.ndarray] = {}  # every numeric feature as (n, d) float64
        self.worst = 0.0  # the largest |timestamp step - 1/fps| (time.sync)
        self.codecs: dict[str, tuple[str, str]] = {}

    def fail(self, check: str, where: str, expected, actual, message: str = "") -> None:
        self.rep.fail(Failure(check, self.ctx.dataset, self.e, where, str(expected), str(actual), message))

    def warn(self, check: str, where: str, expected, actual, message: str = "") -> None:
        self.rep.warn(Failure(check, self.ctx.dataset, self.e, where, str(expected), str(actual), message))

    @property
    def n(self) -> int:
        return self.table.num_rows

    @cached_property
    def values(self) -> dict[str, np.ndarray]:
        """The float features but the index columns."""
        return {
            k: v
            for k, v in self.x.items()
            if k not in INDEX_COLUMNS and self.feats[k].get("dtype", "").startswith("float")
        }

    def _joined(self, keys: tuple[str, ...]) -> np.ndarray | None:
        return np.concatenate([self.values[k] for k in keys], axis=1) if keys else None

    @cached_property
    def st(self) -> np.ndarray | None:
        return self._joined(self.ctx.keys.state)

    @cached_property
    def ac(self) -> np.ndarray | None:
        return self._joined(self.ctx.keys.action)

    @cached_property
    def moving(self) -> np.ndarray | None:
        """(n - 1,) bool: the state changes between frames k and k+1 (a frozen camera's question)."""
        return (np.abs(np.diff(self.st, axis=0)) > 1e-4).any(axis=1) if self.st is not None else None

    @cached_property
    def rng(self) -> np.random.Generator:
        return np.random.default_rng([self.ctx.seed, self.e])  # the views' seeks, in turn

    @property
    def motion_keys(self) -> list[str]:
        keys = self.ctx.keys
        return list(dict.fromkeys(keys.state + keys.action))

    @cached_property
    def statistics(self) -> Statistics:
        s, n = Statistics(), self.n
        for key, v in self.x.items():
            s.moments[key] = Moments.of(v, np.ones_like(v, dtype=bool))
            s.quantiles[key] = {q: np.quantile(v, p, axis=0) for q, p in QUANTILES.items()}
            srt = np.sort(v, axis=0)
            s.bounds[key] = {
                q: (srt[max(0, math.floor(p * (n - 1)) - 1)], srt[min(n - 1, math.ceil(p * (n - 1)) + 1)])
                for q, p in QUANTILES.items()
            }
            s.below[key], s.upto[key] = {}, {}
            for q, (value, tol) in (self.ctx.targets.get(key) or {}).items():  # stats.json's pooled quantiles
                s.below[key][q] = (v < value - tol).sum(axis=0)
                s.upto[key][q] = (v <= value + tol).sum(axis=0)
        return s


def check_episode(ctx: Context, ep: dict, first_row: int, start: int, views: set[str], stored: dict | None):
    e = ForeignEpisode(ctx, ep, first_row, start, views, stored)
    if not run(checks("episode", FOREIGN, ctx.depth), e):
        return e.rep, None
    s = e.statistics
    return e.rep, EpisodeStats(e.n, s.moments, s.quantiles, e.worst, s.below, s.upto, e.codecs)


# --- the checks, in the report's order ---


@check(
    "schema.parquet", level="episode", kinds=(FOREIGN,), reads="the episode's data file, info.json features"
)
def rows_as_declared(e: ForeignEpisode) -> bool:
    """The rows read, and every declared feature a column of its shape; nothing else can be checked
    without them."""
    ctx = e.ctx
    e.rep.ran("schema.parquet")
    try:
        path = ctx.root / e.rel
        e.table = pq.read_table(path) if ctx.version != "v3.0" else episode_rows(path, e.first_row, e.n_meta)
    except Exception as exc:
        e.fail("schema.parquet", e.rel, "a readable parquet file", f"{type(exc).__name__}: {exc}")
        return False
    for key, f in e.feats.items():
        if f.get("dtype") != "video" and not _column_as_declared(e, key, f):
            return False
    extra = sorted(set(e.table.column_names) - set(e.feats))
    if extra:
        e.fail(
            "schema.parquet", f"{e.rel} column {extra[0]}", "a column meta/info.json declares", "undeclared"
        )
    return True


def _column_as_declared(e: ForeignEpisode, key: str, f: dict) -> bool:
    """Feature `key`'s column is there and, if numeric, reads as (n, its width) into e.x."""
    t, n, where = e.table, e.n, f"{e.rel} column {key}"
    if key not in t.column_names:
        e.fail("schema.parquet", where, "present (meta/info.json declares it)", "missing")
        return False
    if f.get("dtype") in ("image", "string") or not n:
        return True
    try:
        e.x[key] = _matrix(t.column(key), n)
    except Exception as exc:  # strings, structs, ragged lists
        e.fail("schema.parquet", where, f"{f['dtype']} {f['shape']}", f"{t.schema.field(key).type} ({exc})")
        return False
    width = int(np.prod(f["shape"])) if f["shape"] else 1
    if e.x[key].shape[1] != width:
        e.fail("schema.parquet", where, f"{width} values per row ({f['shape']})", e.x[key].shape[1])
        return False
    return True


@check(
    "schema.counts", level="episode", kinds=(FOREIGN,), reads="the row count, the episodes metadata's length"
)
def row_count(e: ForeignEpisode) -> bool:
    """Rows against the metadata's length; an episode without rows has nothing more to check."""
    e.rep.ran("schema.counts")
    if e.n != e.n_meta:
        e.fail("schema.counts", e.rel, f"{e.n_meta} rows ({REQUIRED[e.ctx.version][0]})", e.n)
    return bool(e.n)


@check(
    "schema.index", level="episode", kinds=(FOREIGN,), reads="frame_index, episode_index, index, task_index"
)
def row_indices(e: ForeignEpisode) -> None:
    e.rep.ran("schema.index")
    n, ar, x = e.n, np.arange(e.n), e.x
    for name, want in (("frame_index", ar), ("episode_index", np.full(n, e.e)), ("index", e.start + ar)):
        got = x[name][:, 0].astype(np.int64)
        bad = got != want
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            e.fail("schema.index", f"{e.rel} row {k} {name}", int(want[k]), int(got[k]))
    tasks = e.ctx.tasks
    if tasks is None:  # meta.files reported the tasks file
        return
    allowed = {tasks[s] for s in e.ep.get("tasks") or [] if s in tasks} or set(tasks.values())
    ti = x["task_index"][:, 0].astype(np.int64)
    bad = ~np.isin(ti, sorted(allowed))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        e.fail(
            "schema.index",
            f"{e.rel} row {k} task_index",
            f"one of {sorted(allowed)} (the episode's tasks)",
            int(ti[k]),
        )


@check("time.sync", level="episode", kinds=(FOREIGN,), reads="timestamp, fps")
def timestamps_in_step(e: ForeignEpisode) -> None:
    """LeRobot's rule: consecutive timestamps 1/fps apart within tolerance_s."""
    e.rep.ran("time.sync")
    fps = e.ctx.fps
    ts = e.x["timestamp"][:, 0]
    steps = np.abs(np.diff(ts) - 1 / fps)
    e.worst = float(steps.max()) if len(steps) else 0.0
    if e.worst > TOLERANCE_S:
        k = int(np.argmax(steps)) + 1
        e.fail(
            "time.sync",
            f"{e.rel} frame {k} timestamp",
            f"a step of {1 / fps:.6f} s within {TOLERANCE_S:g} s",
            f"{ts[k] - ts[k - 1]:.6f} s",
            f"this episode needs tolerance_s >= {e.worst:.3g}",
        )


@check("values.finite", level="episode", kinds=(FOREIGN,), reads="every float feature")
def finite(e: ForeignEpisode) -> None:
    if not e.values:
        e.rep.skip("values.finite", "no float feature")
    for key, v in e.values.items():
        e.rep.ran("values.finite")
        bad = ~np.isfinite(v)
        if bad.any():
            r, d = np.argwhere(bad)[0]
            e.fail("values.finite", f"{e.rel} frame {r} {key}[{d}]", "a finite value", v[r, d])


@check("values.state_frozen", level="episode", kinds=(FOREIGN,), reads="the state (and the action), fps")
def state_frozen(e: ForeignEpisode) -> None:
    st, ac, n = e.st, e.ac, e.n
    frames = int(round(ENGINE.frozen_max_s * e.ctx.fps))
    if st is None:
        return
    if n <= frames:
        e.rep.skip("values.state_frozen", f"every episode has {frames} frames or fewer: no run to judge")
        return
    e.rep.ran("values.state_frozen")
    same = (np.diff(st, axis=0) == 0).all(axis=1)
    commanded = (
        (np.diff(ac, axis=0) != 0).any(axis=1) if ac is not None and len(ac) == n else np.ones(n - 1, bool)
    )
    a = frozen_run(same, frames, commanded)
    state_name = " + ".join(e.ctx.keys.state)
    if same.all():
        e.fail(
            "values.state_frozen",
            f"{e.rel} {state_name}",
            "a state that changes",
            f"all {st.shape[1]} channels identical on all {n} frames",
        )
    elif a is not None:
        e.fail(
            "values.state_frozen",
            f"{e.rel} frames {a}.. {state_name}",
            "a state that changes while its action does",
            f"more than {frames} identical frames ({ENGINE.frozen_max_s:g} s) while the action changes",
        )


def _too_short(e: ForeignEpisode, code: str) -> bool:
    """Fewer frames than a constant channel or a spike says anything about: skipped, with the reason."""
    if e.n < CONSTANT_MIN_FRAMES:
        e.rep.skip(code, f"every episode has fewer than {CONSTANT_MIN_FRAMES} frames")
        return True
    return False


@check("values.constant", level="episode", kinds=(FOREIGN,), each="motion_keys", reads="the state and action")
def constant_channels(e: ForeignEpisode, key: str) -> None:
    """A warning: a channel that never changes (a whole frozen state is values.state_frozen's)."""
    if _too_short(e, "values.constant"):
        return
    v, n, keys = e.values[key], e.n, e.ctx.keys
    e.rep.ran("values.constant")
    state_flat = e.st is not None and bool((np.ptp(e.st, axis=0) == 0).all())
    flat = np.flatnonzero(np.ptp(v, axis=0) == 0)
    if len(flat) and not (key in keys.state and state_flat):
        e.warn(
            "values.constant",
            f"{e.rel} {key}[{ranges(flat.tolist())}]",
            "channels that change",
            f"{len(flat)} of {v.shape[1]} channels constant over all {n} frames",
        )


@check("values.spike", level="episode", kinds=(FOREIGN,), each="motion_keys", reads="the state and action")
def spikes(e: ForeignEpisode, key: str) -> None:
    """The feature's first spike."""
    if _too_short(e, "values.spike"):
        return
    v = e.values[key]
    e.rep.ran("values.spike")
    for d in range(v.shape[1]):
        spike = first_spike(v[:, d], ENGINE)
        if spike is not None:
            k, least = spike
            e.fail(
                "values.spike",
                f"{e.rel} frame {k} {key}[{d}]",
                f"within {least:.3g} of its neighbours (the channel's own spike threshold)",
                f"{v[k, d]:.4g} between {v[k - 1, d]:.4g} and {v[k + 1, d]:.4g}",
            )
            break


@check("values.action_frozen", level="episode", kinds=(FOREIGN,), reads="the state and action, their names")
def action_frozen(e: ForeignEpisode) -> None:
    st, ac, n, keys = e.st, e.ac, e.n, e.ctx.keys
    short = _too_short(e, "values.action_frozen")
    if st is None or ac is None:
        return
    if st.shape != ac.shape:
        why = f"the state has {st.shape[1]} channels, the action {ac.shape[1]}: no channel pairs with one"
        e.rep.skip("values.action_frozen", why)
        return
    if short:
        return
    # channel d of the action is the target of channel d of the state only where both name them alike
    same_names = [e.feats[k].get("names") for k in keys.state] == [
        e.feats[k].get("names") for k in keys.action
    ]
    if not same_names:
        e.rep.skip("values.action_frozen", "the state and the action name their channels differently")
        return
    e.rep.ran("values.action_frozen")
    # exactly 0 throughout is an unused (padded) channel, not a frozen one
    span = np.ptp(st, axis=0)
    least = np.maximum(
        np.maximum(MOVING, IDLE_SHARE * span.max(initial=0.0)), [3 * resolution(c) for c in st.T]
    )
    frozen = np.flatnonzero((np.ptp(ac, axis=0) == 0) & (ac[0] != 0) & (span > least))
    if len(frozen):
        d = int(frozen[0])
        e.fail(
            "values.action_frozen",
            f"{e.rel} {' + '.join(keys.action)}[{d}]",
            "an action that follows its moving state",
            f"{ac[0, d]:.4g} on all {n} frames while the state spans {np.ptp(st[:, d]):.3g}",
        )


@check("values.duplicate_episode", level="episode", kinds=(FOREIGN,), reads="every float feature's bytes")
def digest(e: ForeignEpisode) -> None:
    """The episode's digest; the dataset level compares them (validator.files.check_duplicates)."""
    digest = hashlib.sha256()
    for key in sorted(e.values):
        digest.update(key.encode() + np.ascontiguousarray(e.values[key]).tobytes())
    if e.values:
        e.rep.digests[e.e] = digest.hexdigest()


@check(
    "video.open",
    level="episode",
    kinds=(FOREIGN,),
    each="view_keys",
    depth="full",
    reads="the view's file (the video level's checks)",
)
def view_video(e: ForeignEpisode, key: str) -> None:
    """The checks of the view's file (validator.video; a missing file is the dataset level's finding), and
    the codec it holds, for the dataset level to judge."""
    ctx = e.ctx
    vrel = path_of(ctx.info["video_path"], ctx.info, e.ep, key)
    from_ts = float(e.ep.get(f"videos/{key}/from_timestamp") or 0.0)
    vr = check_video(
        ctx.root / vrel,
        vrel,
        key,
        e.n,
        ctx.fps,
        from_ts,
        hw_of(e.feats[key]),
        False,
        e.rng,
        ctx.dataset,
        e.e,
        e.moving,
        kind=FOREIGN,
    )
    for c, k in vr.checked.items():
        e.rep.ran(c, k)
    for f in vr.failures:
        e.rep.fail(f)
    if vr.codec:
        e.codecs[key] = (vrel, vr.codec)


@check("stats.match", level="episode", kinds=(FOREIGN,), reads="episodes_stats.jsonl or meta/episodes stats/")
def episode_stats(e: ForeignEpisode) -> None:
    ctx = e.ctx
    if not ctx.stats_file:
        return

    def fail(where, expected, actual):
        e.fail("stats.match", where, expected, actual)

    e.rep.ran("stats.match")
    if e.stored is None:
        fail(ctx.stats_file, "the episode's statistics", "none")
        return
    s = e.statistics
    for key, v in e.x.items():
        stored = e.stored.get(key)
        e.rep.ran("stats.match")
        if not isinstance(stored, dict):
            fail(f"{ctx.stats_file} {key}", "statistics of the feature", "none")
            continue
        want = {
            "min": v.min(axis=0),
            "max": v.max(axis=0),
            "mean": v.mean(axis=0),
            "std": v.std(axis=0),
            "count": np.array([e.n], np.float64),
            **s.quantiles[key],
        }
        where, sep = (
            (f"meta/episodes stats/{key}", "/") if ctx.version == "v3.0" else (f"{ctx.stats_file} {key}", ".")
        )
        compare_stats(stored, want, np.ptp(v, axis=0), where, fail, sep, s.bounds[key])
