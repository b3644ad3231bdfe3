"""Checks of one of our episodes: its parquet rows, values, time, motion, rotations, contract compliance,
videos and statistics. Each check is a registered function (validator.registry) over `Episode`, the rows
read once; `check_episode` runs them in a worker and returns the report and the partial statistics."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from . import rot6d, stats_check
from .contract_view import ContractView, LayoutView
from .motion import first_spike, frozen_run, resolution, target_of_another_joint, target_scale
from .registry import OURS, check, checks, run
from .report import Failure, Report
from .stats_check import Partial
from .tiers_view import Thresholds
from .video import check_video

ROT_TOL = 1e-4  # float32 storage of exact rotations leaves ~1e-7
JOINT_TOL = 1e-3
GRIPPER_TOL = 1e-6
MAX_STEP_RAD = np.pi / 2
FEATURES = {"observation.state": "observation.state_mask", "action": "action_mask"}
FEATURE_OF = {"state": "observation.state", "action": "action"}  # the manifest's masked_slots features
MOVING_KINDS = ("joints", "hand", "torso", "head", "lift", "eef_pos")  # bases rest, grippers snap
COLUMNS = {  # what every data file holds: (list or scalar, element type)
    "observation.state": ("list", "float"),
    "action": ("list", "float"),
    "observation.state_mask": ("list", "bool"),
    "action_mask": ("list", "bool"),
    "timestamp": ("scalar", "float"),
    "frame_index": ("scalar", "int64"),
    "episode_index": ("scalar", "int64"),
    "index": ("scalar", "int64"),
    "task_index": ("scalar", "int64"),
    "source_timestamp_ns": ("scalar", "int64"),
}


@dataclass
class Context:
    """Everything an episode check needs, small and picklable."""

    root: Path
    dataset: str
    fps: float
    dims: int
    data_path: str
    video_path: str | None
    video_shapes: dict[str, tuple[int, int]]
    layout: dict
    profile_masks: dict[str, np.ndarray]  # feature -> (D,) bool, from canonical.json
    contract: ContractView
    limits: dict[str, tuple[float, float]]
    tasks: dict[str, int]
    gap_factor: float
    synthetic: bool
    quantiles: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # stats.json values to verify
    seed: int = 0
    thresholds: Thresholds = field(default_factory=Thresholds)  # the engine's, as the dataset records them
    depth: str = "full"  # --level: the episode checks that read more are left out (registry.DEPTHS)


def file_hash(path: Path) -> str:
    """sha256 of a file, or "missing"."""
    if not path.is_file():
        return "missing"
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _slots(lay: LayoutView, kinds) -> np.ndarray:
    return np.array(
        sorted(d for k in kinds for s in lay.of_kind(k) for d in range(s["start"], s["stop"])), int
    )


def _still_eps(lay: LayoutView, d: int, th: Thresholds) -> float:
    kind = next(s["kind"] for s in lay.segments.values() if s["start"] <= d < s["stop"])
    return th.stationary_eef_eps_m if kind in ("eef_pos", "lift") else th.stationary_joint_eps_rad


def episode_rows(path: Path, first: int, length: int):
    """The episode's rows of a (packed) data file: only the row groups that hold them."""
    f = pq.ParquetFile(path)
    md = f.metadata
    groups, offset, start = [], 0, None
    for g in range(md.num_row_groups):
        n = md.row_group(g).num_rows
        if offset < first + length and offset + n > first:
            groups.append(g)
            start = offset if start is None else start
        offset += n
    if not groups:
        return f.schema_arrow.empty_table()
    return f.read_row_groups(groups).slice(first - start, length)


@dataclass
class Rotation:
    """One arm's 6-D rotation slots in one feature, over the rows that hold them all (finite)."""

    where: str
    rows: np.ndarray  # the frame of each of `six`'s rows
    six: np.ndarray
    err: np.ndarray  # orthonormality error per row


class Episode:
    """One episode while it is checked: its rows (read by the schema.parquet check) and what several checks
    derive from them, computed once."""

    features = tuple(FEATURES)

    def __init__(self, ctx: Context, ep: dict, first_row: int):
        self.ctx, self.ep, self.first_row = ctx, ep, first_row
        self.e = int(ep["episode_index"])
        self.rep = Report(episodes_checked=1)
        self.rel = ctx.data_path.format(
            chunk_index=ep.get("data/chunk_index", 0), file_index=ep.get("data/file_index", 0)
        )
        self.table = None
        self.codes: dict[str, np.ndarray] = {}  # synthetic: view -> each frame's code
        self.scaled = False  # values.action_scale failed: targets on another scale track no joint
        self._disabled: dict[str, str] | None = None

    def fail(self, check: str, where: str, expected, actual, message: str = "") -> None:
        self.rep.fail(Failure(check, self.ctx.dataset, self.e, where, str(expected), str(actual), message))

    def disabled(self, code: str) -> bool:
        """Whether the contract switched off the engine detector behind `code`. The first question records
        every switched-off check's reason in the report."""
        if self._disabled is None:
            self._disabled = self.ctx.thresholds.skipped()
            for c, why in self._disabled.items():
                self.rep.skip(c, why)
        return code in self._disabled

    @property
    def n(self) -> int:
        return self.table.num_rows

    def col(self, name: str) -> np.ndarray:
        return self.table.column(name).to_numpy()

    def _mat(self, name: str, dtype) -> np.ndarray:
        values = self.table.column(name).combine_chunks().values.to_numpy(zero_copy_only=False)
        return values.reshape(self.n, self.ctx.dims).astype(dtype)

    @cached_property
    def x(self) -> dict[str, np.ndarray]:
        return {k: self._mat(k, np.float64) for k in FEATURES}

    @cached_property
    def m(self) -> dict[str, np.ndarray]:
        return {k: self._mat(v, bool) for k, v in FEATURES.items()}

    @cached_property
    def lay(self) -> LayoutView:
        return LayoutView(self.ctx.layout)

    def unmasked(self, kinds, by=("observation.state",)) -> np.ndarray:
        """The slots of these kinds that the first row of every feature in `by` unmasks."""
        dims = _slots(self.lay, kinds)
        mask = np.logical_and.reduce([self.m[k][0] for k in by])
        return dims[mask[dims]] if len(dims) else dims

    @cached_property
    def rotations(self) -> list[Rotation]:
        out = []
        for arm in ("left", "right"):
            sl = list(self.lay.range(f"{arm}.eef_rot6d"))
            for key in FEATURES:
                m, x = self.m[key][:, sl], self.x[key][:, sl]
                if not m.all(axis=1).any():
                    continue
                rows = m.all(axis=1) & np.isfinite(x).all(axis=1)
                six = x[rows]
                where = f"{self.rel} {key} {arm}.eef_rot6d"
                out.append(Rotation(where, np.flatnonzero(rows), six, rot6d.orthonormality_error(six)))
        return out

    @property
    def views(self) -> list[tuple[str, tuple[int, int]]]:
        return sorted(self.ctx.video_shapes.items())

    @cached_property
    def rng(self) -> np.random.Generator:
        return np.random.default_rng([self.ctx.seed, self.e])  # the views' seeks, in turn

    @cached_property
    def moving(self) -> np.ndarray | None:
        """(n - 1,) bool: some moving slot of the state changes between frames k and k+1."""
        md = self.unmasked(MOVING_KINDS)
        st = self.x["observation.state"]
        return (np.abs(np.diff(st[:, md], axis=0)) > 1e-4).any(axis=1) if len(md) else None


def check_episode(ctx: Context, ep: dict, first_row: int = 0) -> tuple[Report, Partial | None]:
    e = Episode(ctx, ep, first_row)
    if not run(checks("episode", OURS, ctx.depth), e):
        return e.rep, None
    return e.rep, Partial.of(e.x, e.m, ctx.quantiles)


BOTH = tuple(FEATURES)  # a slot the state and the action both unmask


# --- the checks, in the report's order ---


@check("schema.parquet", level="episode", kinds=(OURS,), reads="the episode's rows of its data file")
def rows_and_columns(e: Episode) -> bool:
    """The rows read, and every column of the declared type; nothing else can be checked without them."""
    e.rep.ran("schema.parquet")
    try:
        e.table = episode_rows(e.ctx.root / e.rel, e.first_row, int(e.ep["length"]))
    except Exception as exc:
        e.fail("schema.parquet", e.rel, "a readable parquet file", f"{type(exc).__name__}: {exc}")
        return False
    dims = e.ctx.dims
    for col, (kind, dtype) in COLUMNS.items():
        if col not in e.table.column_names:
            e.fail("schema.parquet", f"{e.rel} column {col}", "present", "missing")
            return False
        typ = e.table.schema.field(col).type
        if kind == "list":
            if getattr(typ, "list_size", None) != dims or str(typ.value_type) != dtype:
                e.fail(
                    "schema.parquet", f"{e.rel} column {col}", f"fixed_size_list<{dtype}>[{dims}]", str(typ)
                )
                return False
        elif str(typ) != dtype:
            e.fail("schema.parquet", f"{e.rel} column {col}", dtype, str(typ))
            return False
    return True


@check("schema.counts", level="episode", kinds=(OURS,), reads="the row count, the episodes metadata's length")
def row_count(e: Episode) -> None:
    e.rep.ran("schema.counts")
    if e.n != e.ep["length"]:
        e.fail("schema.counts", e.rel, f"{e.ep['length']} rows (episodes metadata)", f"{e.n}")


@check("schema.index", level="episode", kinds=(OURS,), reads="frame_index, index, episode_index, task_index")
def row_indices(e: Episode) -> None:
    e.rep.ran("schema.index")
    n, ar = e.n, np.arange(e.n)
    expect = [
        ("frame_index", ar),
        ("index", e.ep["dataset_from_index"] + ar),
        ("episode_index", np.full(n, e.e)),
    ]
    task = (e.ep.get("tasks") or [None])[0]
    if task in e.ctx.tasks:
        expect.append(("task_index", np.full(n, e.ctx.tasks[task])))
    else:
        e.fail("schema.index", f"{e.rel} task", "a task listed in meta/tasks.parquet", repr(task))
    for name, want in expect:
        got = e.col(name)
        bad = got != want
        if bad.any():
            k = _first(bad)
            e.fail("schema.index", f"{e.rel} row {k} {name}", int(want[k]), int(got[k]))


@check("values.finite", level="episode", kinds=(OURS,), each="features", reads="unmasked state/action")
def unmasked_finite(e: Episode, key: str) -> None:
    e.rep.ran("values.finite")
    x = e.x[key]
    bad = e.m[key] & ~np.isfinite(x)
    if bad.any():
        r, d = np.argwhere(bad)[0]
        e.fail("values.finite", f"{e.rel} frame {r} {key}[{d}]", "a finite value", x[r, d])


@check("values.masked_zero", level="episode", kinds=(OURS,), each="features", reads="masked state/action")
def masked_zero(e: Episode, key: str) -> None:
    e.rep.ran("values.masked_zero")
    x = e.x[key]
    bad = ~e.m[key] & (x != 0)
    if bad.any():
        r, d = np.argwhere(bad)[0]
        e.fail("values.masked_zero", f"{e.rel} frame {r} {key}[{d}]", 0, x[r, d])


@check("time.timestamp", level="episode", kinds=(OURS,), reads="timestamp, frame_index, fps")
def timestamps(e: Episode) -> None:
    e.rep.ran("time.timestamp")
    fps, fi = e.ctx.fps, e.col("frame_index")
    ts = e.col("timestamp").astype(np.float64)
    want = (fi / fps).astype(np.float32).astype(np.float64)
    bad = np.abs(ts - fi / fps) > 1e-6 + np.spacing(np.abs(want).astype(np.float32)).astype(np.float64)
    if bad.any():
        k = _first(bad)
        e.fail("time.timestamp", f"{e.rel} frame {k}", f"{fi[k] / fps:.6f} s", f"{ts[k]:.6f} s")


@check("time.source_monotonic", level="episode", kinds=(OURS,), reads="source_timestamp_ns")
def source_time_increases(e: Episode) -> None:
    src = e.col("source_timestamp_ns").astype(np.int64)
    dt = np.diff(src)
    e.rep.ran("time.source_monotonic")
    if (dt <= 0).any():
        k = _first(dt <= 0) + 1
        e.fail("time.source_monotonic", f"{e.rel} frame {k}", f"> {src[k - 1]} ns", f"{src[k]} ns")


@check("time.gap", level="episode", kinds=(OURS,), reads="source_timestamp_ns, the gap factor, fps")
def source_time_gaps(e: Episode) -> None:
    dt = np.diff(e.col("source_timestamp_ns").astype(np.int64))
    e.rep.ran("time.gap")
    limit = e.ctx.gap_factor * 1e9 / e.ctx.fps
    if (dt > limit).any():
        k = _first(dt > limit) + 1
        e.fail("time.gap", f"{e.rel} frame {k}", f"step <= {limit / 1e9:.3f} s", f"{dt[k - 1] / 1e9:.3f} s")


@check("values.duplicate_episode", level="episode", kinds=(OURS,), reads="the state and action bytes")
def digest(e: Episode) -> None:
    """The episode's digest; the dataset level compares them (validator.files.check_duplicates)."""
    x = e.x
    e.rep.digests[e.e] = hashlib.sha256(
        np.ascontiguousarray(x["observation.state"]).tobytes() + np.ascontiguousarray(x["action"]).tobytes()
    ).hexdigest()


@check("values.state_frozen", level="episode", kinds=(OURS,), reads="moving state slots, the action")
def state_frozen(e: Episode) -> None:
    if e.disabled("values.state_frozen"):
        return
    th = e.ctx.thresholds
    e.rep.ran("values.state_frozen")
    frames = int(round(th.frozen_max_s * e.ctx.fps))
    dims, acted = e.unmasked(MOVING_KINDS), e.unmasked(MOVING_KINDS, by=("action",))
    if not (len(dims) and len(acted) and e.n > frames + 2):
        return
    st, ac = e.x["observation.state"], e.x["action"]
    commanded = (np.diff(ac[:, acted], axis=0) != 0).any(axis=1)
    a = frozen_run((np.diff(st[:, dims], axis=0) == 0).all(axis=1), frames, commanded)
    if a is not None:
        e.fail(
            "values.state_frozen",
            f"{e.rel} frames {a}..",
            "a state that changes while its action does",
            f"more than {frames} identical frames ({th.frozen_max_s:g} s) while the action changes",
        )


@check("values.spike", level="episode", kinds=(OURS,), reads="moving state and action slots")
def spikes(e: Episode) -> None:
    """The first spike of each feature."""
    if e.disabled("values.spike"):
        return
    for key in FEATURES:
        e.rep.ran("values.spike")
        for d in e.unmasked(MOVING_KINDS, by=(key,)):
            v = e.x[key][:, d]
            spike = first_spike(v, e.ctx.thresholds)
            if spike is not None:
                k, least = spike
                e.fail(
                    "values.spike",
                    f"{e.rel} frame {k} {key}[{d}]",
                    f"within {least:.3g} of its neighbours (the channel's own spike threshold)",
                    f"{v[k]:.4g} between {v[k - 1]:.4g} and {v[k + 1]:.4g}",
                )
                break


@check("values.action_frozen", level="episode", kinds=(OURS,), reads="moving slots of state and action")
def action_frozen(e: Episode) -> None:
    if e.disabled("values.action_frozen"):
        return
    e.rep.ran("values.action_frozen")
    st, ac = e.x["observation.state"], e.x["action"]
    for d in e.unmasked(MOVING_KINDS, by=BOTH):
        idle = max(_still_eps(e.lay, int(d), e.ctx.thresholds), 3 * resolution(st[:, d]))  # the engine's rule
        if np.ptp(st[:, d]) > idle and np.ptp(ac[:, d]) == 0:
            e.fail(
                "values.action_frozen",
                f"{e.rel} action[{d}]",
                "an action that follows its moving state",
                f"{ac[0, d]:.4g} on all {e.n} frames while the state spans {np.ptp(st[:, d]):.3g}",
            )
            break


@check("values.action_lag", level="episode", kinds=(OURS,), reads="joint slots of state and action")
def action_lag(e: Episode) -> None:
    if e.disabled("values.action_lag"):
        return
    e.rep.ran("values.action_lag")
    jd, n = e.unmasked(("joints",), by=BOTH), e.n
    if not (len(jd) and n > 20):
        return
    st, ac = e.x["observation.state"], e.x["action"]
    moved = np.ptp(st[:, jd], axis=0) > 1e-2
    if not moved.any():
        return
    s, a = st[:, jd[moved]], ac[:, jd[moved]]
    err = {
        lag: float(np.mean(np.abs(a[max(0, -lag) : n - max(0, lag)] - s[max(0, lag) : n - max(0, -lag)])))
        for lag in range(-8, 9)
    }  # err[lag]: action[t] against state[t + lag]
    best = min(err, key=err.get)
    if best <= -e.ctx.thresholds.action_lag_frames and err[best] < 0.5 * err[0]:
        e.fail(
            "values.action_lag",
            f"{e.rel} joints",
            "action[t] ~ state[t] or a later state",
            f"action[t] ~ state[t{best}] (mean error {err[best]:.3g} against {err[0]:.3g} at lag 0)",
        )


@check("values.action_scale", level="episode", kinds=(OURS,), reads="joint slots of state and action")
def action_scale(e: Episode) -> None:
    if e.disabled("values.action_scale"):
        return
    th = e.ctx.thresholds
    e.rep.ran("values.action_scale")
    jd = e.unmasked(("joints",), by=BOTH)
    st, ac = e.x["observation.state"], e.x["action"]
    ratio = target_scale(st[:, jd], ac[:, jd], th) if len(jd) and e.n > 20 else None
    if ratio is not None:
        e.scaled = True
        e.fail(
            "values.action_scale",
            f"{e.rel} joints",
            f"joint targets spanning about their joints' motion (within {th.action_scale_ratio_max:g}x)",
            f"{ratio:.3g} times (median over the moving joints; 57.3: degrees against radians)",
        )


@check("values.action_swap", level="episode", kinds=(OURS,), reads="joint and hand slots of state and action")
def action_swap(e: Episode) -> None:
    if e.disabled("values.action_swap") or e.scaled:  # a target on another scale is closer to nothing
        return
    e.rep.ran("values.action_swap")
    st, ac = e.x["observation.state"], e.x["action"]
    for kind in ("joints", "hand"):
        kd = e.unmasked((kind,), by=BOTH)
        enough = len(kd) >= 2 and e.n > 20
        swap = target_of_another_joint(st[:, kd], ac[:, kd], e.ctx.thresholds) if enough else None
        if swap is not None:
            j, k, near, own = swap
            e.fail(
                "values.action_swap",
                f"{e.rel} action[{kd[j]}]",
                f"the target of joint {kd[j]} tracks state[{kd[j]}]",
                f"it tracks state[{kd[k]}] within {near:.3g}, against {own:.3g} for its own joint",
            )
            break


@check("rot.orthonormal", level="episode", kinds=(OURS,), each="rotations", reads="6-D rotation slots")
def orthonormal(e: Episode, r: Rotation) -> None:
    e.rep.ran("rot.orthonormal")
    if (r.err > ROT_TOL).any():
        k = _first(r.err > ROT_TOL)
        e.fail(
            "rot.orthonormal", f"{r.where} frame {int(r.rows[k])}", f"error <= {ROT_TOL}", f"{r.err[k]:.3g}"
        )


@check("rot.roundtrip", level="episode", kinds=(OURS,), each="rotations", reads="6-D rotation slots")
def roundtrip(e: Episode, r: Rotation) -> None:
    e.rep.ran("rot.roundtrip")
    ok = r.err <= ROT_TOL
    if not ok.any():
        return
    back = rot6d.from_matrix(rot6d.to_matrix(r.six[ok]))
    dev = np.abs(back - r.six[ok]).max(axis=1)
    if (dev > ROT_TOL).any():
        k = _first(dev > ROT_TOL)
        e.fail("rot.roundtrip", f"{r.where} frame {int(r.rows[ok][k])}", f"<= {ROT_TOL}", f"{dev[k]:.3g}")


@check("rot.continuity", level="episode", kinds=(OURS,), each="rotations", reads="6-D rotation slots")
def continuity(e: Episode, r: Rotation) -> None:
    e.rep.ran("rot.continuity")
    ang = rot6d.step_angles(rot6d.to_matrix(r.six))
    if (ang > MAX_STEP_RAD).any():
        k = _first(ang > MAX_STEP_RAD)
        e.fail(
            "rot.continuity",
            f"{r.where} frame {int(r.rows[k + 1])}",
            f"step <= {np.degrees(MAX_STEP_RAD):.0f} deg",
            f"{np.degrees(ang[k]):.1f} deg",
        )


@check(
    "contract.mask_profile",
    level="episode",
    kinds=(OURS,),
    each="features",
    reads="row masks, canonical.json profile masks, the manifest's masked slots",
)
def mask_profile(e: Episode, key: str) -> None:
    e.rep.ran("contract.mask_profile")
    prof = e.ctx.profile_masks.get(key)
    if prof is not None and e.ep.get("masked_slots"):  # masked for this episode, as the manifest records
        prof = prof.copy()
        for feature, d in e.ep["masked_slots"]:
            if FEATURE_OF.get(feature) == key:
                prof[d] = False
    if prof is None:
        e.fail("contract.mask_profile", f"canonical.json {key}", "a profile mask", "none")
        return
    m = e.m[key]
    bad = (m != prof[None, :]).any(axis=1)
    if bad.any():
        k = _first(bad)
        d = int(np.flatnonzero(m[k] != prof)[0])
        e.fail("contract.mask_profile", f"{e.rel} frame {k} {key}[{d}]", bool(prof[d]), bool(m[k, d]))


@check(
    "contract.slots", level="episode", kinds=(OURS,), each="features", reads="row masks, the contract's slots"
)
def mapped_slots(e: Episode, key: str) -> None:
    e.rep.ran("contract.slots")
    cv = e.ctx.contract
    allowed = {"observation.state": cv.state_slots, "action": cv.action_slots}[key]
    extra = e.m[key].any(axis=0) & ~allowed
    if extra.any():
        d = int(np.flatnonzero(extra)[0])
        e.fail("contract.slots", f"{e.rel} {key}[{d}]", "masked (the contract maps nothing here)", "unmasked")


@check(
    "contract.control_mode", level="episode", kinds=(OURS,), reads="action masks, the contract's control mode"
)
def control_mode(e: Episode) -> None:
    e.rep.ran("contract.control_mode")
    cv = e.ctx.contract
    wrong = e.m["action"].any(axis=0) & cv.forbidden_in_action
    if wrong.any():
        d = int(np.flatnonzero(wrong)[0])
        e.fail(
            "contract.control_mode",
            f"{e.rel} action[{d}]",
            f"masked under {cv.supervision} supervision",
            "unmasked",
        )


@check(
    "contract.joint_limits", level="episode", kinds=(OURS,), reads="joint slots, the dataset's URDF limits"
)
def joint_limits(e: Episode) -> None:
    limits = e.ctx.limits
    tol = max(JOINT_TOL, e.ctx.thresholds.joint_limit_tol_rad)  # the contract's tolerance, if wider
    for slot, joint in e.ctx.contract.joint_slots.items() if limits else ():
        if joint not in limits:
            continue
        lo, hi = limits[joint]
        for key in FEATURES:
            m = e.m[key][:, slot]
            if not m.any():
                continue
            e.rep.ran("contract.joint_limits")
            v = np.where(m, e.x[key][:, slot], (lo + hi) / 2)
            bad = (v < lo - tol) | (v > hi + tol)
            if bad.any():
                k = _first(bad)
                e.fail(
                    "contract.joint_limits",
                    f"{e.rel} frame {k} {key}[{slot}] ({joint})",
                    f"within [{lo:.4f}, {hi:.4f}] rad",
                    f"{v[k]:.4f}",
                )


@check("contract.gripper_range", level="episode", kinds=(OURS,), reads="gripper slots")
def gripper_range(e: Episode) -> None:
    for slot in e.ctx.contract.gripper_slots:
        for key in FEATURES:
            m = e.m[key][:, slot]
            if not m.any():
                continue
            e.rep.ran("contract.gripper_range")
            v = np.where(m, e.x[key][:, slot], 0.5)
            bad = (v < -GRIPPER_TOL) | (v > 1 + GRIPPER_TOL)
            if bad.any():
                k = _first(bad)
                e.fail(
                    "contract.gripper_range",
                    f"{e.rel} frame {k} {key}[{slot}]",
                    "within [0, 1]",
                    f"{v[k]:.4f}",
                )


@check(
    "video.open",
    level="episode",
    kinds=(OURS,),
    each="views",
    depth="full",
    reads="episodes metadata videos/<view>/*, then the file (the video level's checks)",
)
def view_video(e: Episode, view: tuple[str, tuple[int, int]]) -> None:
    """The view's reference in the episodes metadata, then its file's checks (validator.video)."""
    key, shape = view
    ep = e.ep
    if f"videos/{key}/chunk_index" not in ep or ep.get(f"videos/{key}/chunk_index") is None:
        e.rep.ran("video.open")
        e.fail("video.open", f"episodes metadata videos/{key}", "a video reference", "none")
        return
    vrel = e.ctx.video_path.format(
        video_key=key, chunk_index=ep[f"videos/{key}/chunk_index"], file_index=ep[f"videos/{key}/file_index"]
    )
    name = key.rsplit(".", 1)[-1]
    from_ts = float(ep[f"videos/{key}/from_timestamp"])
    vr = check_video(
        e.ctx.root / vrel,
        vrel,
        name,
        e.n,
        e.ctx.fps,
        from_ts,
        shape,
        e.ctx.synthetic,
        e.rng,
        e.ctx.dataset,
        e.e,
        e.moving,
    )
    skipped = e.ctx.thresholds.skipped()  # video.black / video.frozen, when the contract disables them
    for c, k in vr.checked.items():
        if c not in skipped:
            e.rep.ran(c, k)
    for f in vr.failures:
        if f.check not in skipped:
            e.rep.fail(f)
    if vr.codes is not None:
        e.codes[name] = vr.codes


@check(
    "video.content",
    level="episode",
    kinds=(OURS,),
    reads="the synthetic code of every frame of each view",
    depth="full",
)
def views_in_step(e: Episode) -> None:
    """Synthetic cameras share one clock: every view shows the same counter per row."""
    if len(e.codes) < 2:
        return
    views = sorted(e.codes)
    ref = e.codes[views[0]]
    for v in views[1:]:
        e.rep.ran("video.content")
        k = min(len(ref), len(e.codes[v]))  # a length difference is video.frames' finding
        differ = np.flatnonzero(e.codes[v][:k] != ref[:k])
        if len(differ):
            j = int(differ[0])
            e.fail(
                "video.content",
                f"{v} vs {views[0]} frame {j}",
                f"counter {ref[j]} in every view",
                f"{e.codes[v][j]}",
            )


@check("stats.match", level="episode", kinds=(OURS,), reads="meta/episodes stats/ columns, the rows")
def episode_stats(e: Episode) -> None:
    """The episode's own statistics in meta/episodes."""
    scalars = {
        c: e.col(c).astype(np.float64)[:, None]
        for c in ("timestamp", "frame_index", "episode_index", "index", "task_index")
    }
    stats_check.check_episode_stats(
        stats_check.stored_episode_stats(e.ctx.root, e.ep) if "meta/_file" in e.ep else None,
        {**e.x, **scalars},
        "meta/episodes",
        lambda: e.rep.ran("stats.match"),
        lambda where, expected, actual: e.fail("stats.match", where, expected, actual),
    )
