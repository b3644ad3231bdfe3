"""Checks of one episode: its parquet rows, values, time, rotations, contract compliance, videos and output
hashes. Runs in a worker; returns its report and its partial statistics."""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from . import rot6d, stats_check
from .contract_view import ContractView, LayoutView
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


MOVING_KINDS = ("joints", "hand", "torso", "head", "lift", "eef_pos")  # bases rest, grippers snap


def _slots(lay: LayoutView, kinds) -> np.ndarray:
    return np.array(
        sorted(d for k in kinds for s in lay.of_kind(k) for d in range(s["start"], s["stop"])), int
    )


def resolution(col: np.ndarray) -> float:
    """The smallest step between a channel's distinct values when every step between them is a whole
    multiple of it (an encoder's counts), else 0."""
    u = np.unique(col[np.isfinite(col)])
    if len(u) < 3:
        return 0.0
    steps = np.diff(u)
    q = float(steps.min())
    if q <= 0:
        return 0.0
    m = steps / q
    return q if bool((np.abs(m - np.round(m)) < 0.05).all()) else 0.0


def frozen_run(same: np.ndarray, frames: int, commanded: np.ndarray) -> int | None:
    """The first frame of a run of more than `frames` identical frames (`same[k]`: frame k+1 equals frame k)
    that neither starts the episode nor reaches its end, during which the action changes (`commanded[k]`:
    action k+1 differs from action k): a state stream repeating itself while the robot is told to move.
    A hold with the action holding too is the robot pausing (encoder counts hold exactly)."""
    n = len(same)
    k = 0
    while k < n:
        if not same[k]:
            k += 1
            continue
        a = k
        while k < n and same[k]:
            k += 1
        # frames a .. k are identical; the action at frame j is the step from frame j
        if k - a + 1 > frames and a > 0 and k < n and commanded[a : k - 1].any():
            return a
    return None


def spike_thresholds(v: np.ndarray, th: Thresholds) -> float:
    """The engine's rule (consistency.spike_thresholds): the channel's typical step or resolution, its
    spread (p5..p95), and an absolute floor."""
    typical = max(float(np.median(np.abs(np.diff(v)))), resolution(v))
    spread = float(np.percentile(v, 95) - np.percentile(v, 5))
    return max(th.spike_factor * (typical + 1e-9), th.spike_min, th.spike_range_fraction * spread)


def first_spike(v: np.ndarray, th: Thresholds) -> tuple[int, float] | None:
    """The first frame that jumps out and straight back, beyond the channel's own spike threshold, and that
    threshold."""
    if len(v) < 5 or not np.isfinite(v).all():
        return None
    least = spike_thresholds(v, th)
    out_, back = v[1:-1] - v[:-2], v[1:-1] - v[2:]
    across = np.abs(v[2:] - v[:-2])
    hit = (
        (np.sign(out_) == np.sign(back))
        & (np.minimum(np.abs(out_), np.abs(back)) > least)
        & (across < 0.25 * np.minimum(np.abs(out_), np.abs(back)))
    )
    return (_first(hit) + 1, least) if hit.any() else None


def _still_eps(lay: LayoutView, d: int, th: Thresholds) -> float:
    kind = next(s["kind"] for s in lay.segments.values() if s["start"] <= d < s["stop"])
    return th.stationary_eef_eps_m if kind in ("eef_pos", "lift") else th.stationary_joint_eps_rad


def _motion_checks(
    rep, lay: LayoutView, x: dict, m: dict, rel: str, fail, th: Thresholds, fps: float
) -> None:
    """Defects a per-value check misses: a frozen state, a spike, a frozen or lagging action."""
    st, ac = x["observation.state"], x["action"]
    sm, am = m["observation.state"][0], m["action"][0]
    n = len(st)
    moving = _slots(lay, MOVING_KINDS)
    dims = moving[sm[moving]] if len(moving) else moving
    skipped = th.skipped()
    for check, why in skipped.items():
        rep.skip(check, why)
    frames = int(round(th.frozen_max_s * fps))
    if "values.state_frozen" not in skipped:
        rep.ran("values.state_frozen")
        acted = moving[am[moving]] if len(moving) else moving
        if len(dims) and len(acted) and n > frames + 2:
            commanded = (np.diff(ac[:, acted], axis=0) != 0).any(axis=1)
            a = frozen_run((np.diff(st[:, dims], axis=0) == 0).all(axis=1), frames, commanded)
            if a is not None:
                fail(
                    "values.state_frozen",
                    f"{rel} frames {a}..",
                    "a state that changes while its action does",
                    f"more than {frames} identical frames ({th.frozen_max_s:g} s) while the action changes",
                )
    for key, arr, mask in (("observation.state", st, sm), ("action", ac, am)):
        if "values.spike" in skipped:
            break
        rep.ran("values.spike")
        for d in moving[mask[moving]] if len(moving) else []:
            v = arr[:, d]
            spike = first_spike(v, th)
            if spike is not None:
                k, least = spike
                fail(
                    "values.spike",
                    f"{rel} frame {k} {key}[{d}]",
                    f"within {least:.3g} of its neighbours (the channel's own spike threshold)",
                    f"{v[k]:.4g} between {v[k - 1]:.4g} and {v[k + 1]:.4g}",
                )
                break
    both = moving[(sm & am)[moving]] if len(moving) else moving
    if "values.action_frozen" not in skipped:
        rep.ran("values.action_frozen")
        for d in both:
            idle = max(_still_eps(lay, int(d), th), 3 * resolution(st[:, d]))  # the engine's rule
            if np.ptp(st[:, d]) > idle and np.ptp(ac[:, d]) == 0:
                fail(
                    "values.action_frozen",
                    f"{rel} action[{d}]",
                    "an action that follows its moving state",
                    f"{ac[0, d]:.4g} on all {n} frames while the state spans {np.ptp(st[:, d]):.3g}",
                )
                break
    joints = _slots(lay, ("joints",))
    jd = joints[(sm & am)[joints]] if len(joints) else joints
    if "values.action_lag" not in skipped:
        rep.ran("values.action_lag")
        if len(jd) and n > 20:
            moved = np.ptp(st[:, jd], axis=0) > 1e-2
            if moved.any():
                s, a = st[:, jd[moved]], ac[:, jd[moved]]
                err = {
                    lag: float(
                        np.mean(np.abs(a[max(0, -lag) : n - max(0, lag)] - s[max(0, lag) : n - max(0, -lag)]))
                    )
                    for lag in range(-8, 9)
                }  # err[lag]: action[t] against state[t + lag]
                best = min(err, key=err.get)
                if best <= -th.action_lag_frames and err[best] < 0.5 * err[0]:
                    fail(
                        "values.action_lag",
                        f"{rel} joints",
                        "action[t] ~ state[t] or a later state",
                        f"action[t] ~ state[t{best}] (mean error {err[best]:.3g} against {err[0]:.3g} at lag 0)",
                    )
    scaled = False
    if "values.action_scale" not in skipped:
        rep.ran("values.action_scale")
        ratio = _target_scale(st[:, jd], ac[:, jd], th) if len(jd) and n > 20 else None
        if ratio is not None:
            scaled = True
            fail(
                "values.action_scale",
                f"{rel} joints",
                f"joint targets spanning about their joints' motion (within {th.action_scale_ratio_max:g}x)",
                f"{ratio:.3g} times (median over the moving joints; 57.3: degrees against radians)",
            )
    if "values.action_swap" not in skipped and not scaled:  # a target on another scale is closer to nothing
        rep.ran("values.action_swap")
        for kind in ("joints", "hand"):
            kd = _slots(lay, (kind,))
            kd = kd[(sm & am)[kd]] if len(kd) else kd
            swap = _target_of_another_joint(st[:, kd], ac[:, kd], th) if len(kd) >= 2 and n > 20 else None
            if swap is not None:
                j, k, near, own = swap
                fail(
                    "values.action_swap",
                    f"{rel} action[{kd[j]}]",
                    f"the target of joint {kd[j]} tracks state[{kd[j]}]",
                    f"it tracks state[{kd[k]}] within {near:.3g}, against {own:.3g} for its own joint",
                )
                break


def _target_scale(st: np.ndarray, ac: np.ndarray, th: Thresholds) -> float | None:
    """The median over joints of target span / state span when it is outside [1/x, x] (the engine's
    t1_action_scale), else None."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ss, sa = np.ptp(st, axis=0), np.ptp(ac, axis=0)
        judged = (np.maximum(ss, sa) >= th.action_scale_min_span) & (np.minimum(ss, sa) > 0)
        if judged.sum() < min(2, st.shape[1]):
            return None
        ratio = float(np.median(sa[judged] / ss[judged]))
        cors = [float(np.corrcoef(st[:, j], ac[:, j])[0, 1]) for j in np.flatnonzero(judged)]
    ok = 1.0 / th.action_scale_ratio_max <= ratio <= th.action_scale_ratio_max
    # a target on another scale still follows its own joint; one that follows none is a swap's
    return None if ok or float(np.median(cors)) < 0.5 else ratio


SWAP_RATIO = 0.5  # a target this much closer to another joint than to its own reads the wrong column
SWAP_MIN_SPAN = 0.02  # joints moving less than this say nothing about which target is whose


def _target_of_another_joint(st: np.ndarray, ac: np.ndarray, th: Thresholds):
    """(j, k, error to k, error to j) for the target j that tracks another moving joint k's state (best of
    lags 0..LAG_FRAMES) at most SWAP_RATIO times as far as its own, or None."""
    n = len(st)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        err = np.min(
            [
                np.nanmean(np.abs(ac[: n - lag, :, None] - st[lag:, None, :]), axis=0)
                for lag in range(th.action_lag_frames + 1)
            ],
            axis=0,
        )
        moving_a = np.nanmax(ac, axis=0) - np.nanmin(ac, axis=0) > SWAP_MIN_SPAN
        moving_s = np.nanmax(st, axis=0) - np.nanmin(st, axis=0) > SWAP_MIN_SPAN
    own = np.diag(err).copy()
    err[~moving_a, :] = np.inf
    err[:, ~moving_s] = np.inf
    np.fill_diagonal(err, np.inf)
    near = err.min(axis=1)
    ratio = np.full(len(own), np.inf)  # a target that tracks its own joint exactly is never doubted
    np.divide(near, own, out=ratio, where=(own > 0) & np.isfinite(own) & np.isfinite(near))
    j = int(ratio.argmin())
    if not ratio[j] < SWAP_RATIO:
        return None
    return j, int(err[j].argmin()), float(near[j]), float(own[j])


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


def check_episode(ctx: Context, ep: dict, first_row: int = 0) -> tuple[Report, Partial | None]:
    rep = Report()
    e = int(ep["episode_index"])
    ds = ctx.dataset

    def fail(check, where, expected, actual, message=""):
        rep.fail(Failure(check, ds, e, where, str(expected), str(actual), message))

    rep.episodes_checked = 1
    rel = ctx.data_path.format(
        chunk_index=ep.get("data/chunk_index", 0), file_index=ep.get("data/file_index", 0)
    )
    rep.ran("schema.parquet")
    try:
        t = episode_rows(ctx.root / rel, first_row, int(ep["length"]))
    except Exception as exc:
        fail("schema.parquet", rel, "a readable parquet file", f"{type(exc).__name__}: {exc}")
        return rep, None
    need = {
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
    for col, (kind, dtype) in need.items():
        if col not in t.column_names:
            fail("schema.parquet", f"{rel} column {col}", "present", "missing")
            return rep, None
        typ = t.schema.field(col).type
        if kind == "list":
            size = getattr(typ, "list_size", None)
            if size != ctx.dims or str(typ.value_type) != dtype:
                fail(
                    "schema.parquet", f"{rel} column {col}", f"fixed_size_list<{dtype}>[{ctx.dims}]", str(typ)
                )
                return rep, None
        elif str(typ) != dtype:
            fail("schema.parquet", f"{rel} column {col}", dtype, str(typ))
            return rep, None
    n = t.num_rows

    def col(name):
        return t.column(name).to_numpy()

    def mat(name, dtype):
        return (
            t.column(name)
            .combine_chunks()
            .values.to_numpy(zero_copy_only=False)
            .reshape(n, ctx.dims)
            .astype(dtype)
        )

    # --- counts and indices ---
    rep.ran("schema.counts")
    if n != ep["length"]:
        fail("schema.counts", rel, f"{ep['length']} rows (episodes metadata)", f"{n}")
    rep.ran("schema.index")
    fi, idx, epi, ti = col("frame_index"), col("index"), col("episode_index"), col("task_index")
    ar = np.arange(n)
    checks = [
        ("frame_index", fi, ar),
        ("index", idx, ep["dataset_from_index"] + ar),
        ("episode_index", epi, np.full(n, e)),
    ]
    task = (ep.get("tasks") or [None])[0]
    if task in ctx.tasks:
        checks.append(("task_index", ti, np.full(n, ctx.tasks[task])))
    else:
        fail("schema.index", f"{rel} task", "a task listed in meta/tasks.parquet", repr(task))
    for name, got, want in checks:
        bad = got != want
        if bad.any():
            k = _first(bad)
            fail("schema.index", f"{rel} row {k} {name}", int(want[k]), int(got[k]))
    # --- values ---
    x = {k: mat(k, np.float64) for k in FEATURES}
    m = {k: mat(v, bool) for k, v in FEATURES.items()}
    for key in FEATURES:
        rep.ran("values.finite")
        bad = m[key] & ~np.isfinite(x[key])
        if bad.any():
            r, d = np.argwhere(bad)[0]
            fail("values.finite", f"{rel} frame {r} {key}[{d}]", "a finite value", x[key][r, d])
        rep.ran("values.masked_zero")
        bad = ~m[key] & (x[key] != 0)
        if bad.any():
            r, d = np.argwhere(bad)[0]
            fail("values.masked_zero", f"{rel} frame {r} {key}[{d}]", 0, x[key][r, d])
    # --- time ---
    rep.ran("time.timestamp")
    ts = col("timestamp").astype(np.float64)
    want = (fi / ctx.fps).astype(np.float32).astype(np.float64)
    bad = np.abs(ts - fi / ctx.fps) > 1e-6 + np.spacing(np.abs(want).astype(np.float32)).astype(np.float64)
    if bad.any():
        k = _first(bad)
        fail("time.timestamp", f"{rel} frame {k}", f"{fi[k] / ctx.fps:.6f} s", f"{ts[k]:.6f} s")
    src = col("source_timestamp_ns").astype(np.int64)
    dt = np.diff(src)
    rep.ran("time.source_monotonic")
    if (dt <= 0).any():
        k = _first(dt <= 0) + 1
        fail("time.source_monotonic", f"{rel} frame {k}", f"> {src[k - 1]} ns", f"{src[k]} ns")
    rep.ran("time.gap")
    limit = ctx.gap_factor * 1e9 / ctx.fps
    if (dt > limit).any():
        k = _first(dt > limit) + 1
        fail("time.gap", f"{rel} frame {k}", f"step <= {limit / 1e9:.3f} s", f"{dt[k - 1] / 1e9:.3f} s")
    rep.digests[e] = hashlib.sha256(
        np.ascontiguousarray(x["observation.state"]).tobytes() + np.ascontiguousarray(x["action"]).tobytes()
    ).hexdigest()
    # --- values that move the way a robot does ---
    lay = LayoutView(ctx.layout)
    _motion_checks(rep, lay, x, m, rel, fail, ctx.thresholds, ctx.fps)
    # --- rotations ---
    for arm in ("left", "right"):
        sl = list(lay.range(f"{arm}.eef_rot6d"))
        for key in FEATURES:
            if not m[key][:, sl].all(axis=1).any():
                continue
            rows = m[key][:, sl].all(axis=1) & np.isfinite(x[key][:, sl]).all(axis=1)
            six = x[key][rows][:, sl]
            where = f"{rel} {key} {arm}.eef_rot6d"
            rep.ran("rot.orthonormal")
            err = rot6d.orthonormality_error(six)
            if (err > ROT_TOL).any():
                k = _first(err > ROT_TOL)
                fail(
                    "rot.orthonormal",
                    f"{where} frame {int(np.flatnonzero(rows)[k])}",
                    f"error <= {ROT_TOL}",
                    f"{err[k]:.3g}",
                )
            rep.ran("rot.roundtrip")
            ok = err <= ROT_TOL
            if ok.any():
                back = rot6d.from_matrix(rot6d.to_matrix(six[ok]))
                dev = np.abs(back - six[ok]).max(axis=1)
                if (dev > ROT_TOL).any():
                    k = _first(dev > ROT_TOL)
                    fail(
                        "rot.roundtrip",
                        f"{where} frame {int(np.flatnonzero(rows)[ok][k])}",
                        f"<= {ROT_TOL}",
                        f"{dev[k]:.3g}",
                    )
            rep.ran("rot.continuity")
            r = rot6d.to_matrix(six)
            ang = rot6d.step_angles(r)
            if (ang > MAX_STEP_RAD).any():
                k = _first(ang > MAX_STEP_RAD)
                fail(
                    "rot.continuity",
                    f"{where} frame {int(np.flatnonzero(rows)[k + 1])}",
                    f"step <= {np.degrees(MAX_STEP_RAD):.0f} deg",
                    f"{np.degrees(ang[k]):.1f} deg",
                )
    # --- contract compliance ---
    cv = ctx.contract
    allowed = {"observation.state": cv.state_slots, "action": cv.action_slots}
    for key in FEATURES:
        rep.ran("contract.mask_profile")
        prof = ctx.profile_masks.get(key)
        if prof is not None and ep.get("masked_slots"):  # masked for this episode, as the manifest records
            prof = prof.copy()
            for feature, d in ep["masked_slots"]:
                if FEATURE_OF.get(feature) == key:
                    prof[d] = False
        if prof is None:
            fail("contract.mask_profile", f"canonical.json {key}", "a profile mask", "none")
        else:
            bad = (m[key] != prof[None, :]).any(axis=1)
            if bad.any():
                k = _first(bad)
                d = int(np.flatnonzero(m[key][k] != prof)[0])
                fail(
                    "contract.mask_profile", f"{rel} frame {k} {key}[{d}]", bool(prof[d]), bool(m[key][k, d])
                )
        rep.ran("contract.slots")
        extra = m[key].any(axis=0) & ~allowed[key]
        if extra.any():
            d = int(np.flatnonzero(extra)[0])
            fail("contract.slots", f"{rel} {key}[{d}]", "masked (the contract maps nothing here)", "unmasked")
    rep.ran("contract.control_mode")
    wrong = m["action"].any(axis=0) & cv.forbidden_in_action
    if wrong.any():
        d = int(np.flatnonzero(wrong)[0])
        fail(
            "contract.control_mode",
            f"{rel} action[{d}]",
            f"masked under {cv.supervision} supervision",
            "unmasked",
        )
    if ctx.limits:
        for slot, joint in cv.joint_slots.items():
            if joint not in ctx.limits:
                continue
            lo, hi = ctx.limits[joint]
            for key in FEATURES:
                if not m[key][:, slot].any():
                    continue
                rep.ran("contract.joint_limits")
                v = np.where(m[key][:, slot], x[key][:, slot], (lo + hi) / 2)
                tol = max(JOINT_TOL, ctx.thresholds.joint_limit_tol_rad)  # the contract's tolerance, if wider
                bad = (v < lo - tol) | (v > hi + tol)
                if bad.any():
                    k = _first(bad)
                    fail(
                        "contract.joint_limits",
                        f"{rel} frame {k} {key}[{slot}] ({joint})",
                        f"within [{lo:.4f}, {hi:.4f}] rad",
                        f"{v[k]:.4f}",
                    )
    for slot in cv.gripper_slots:
        for key in FEATURES:
            if not m[key][:, slot].any():
                continue
            rep.ran("contract.gripper_range")
            v = np.where(m[key][:, slot], x[key][:, slot], 0.5)
            bad = (v < -GRIPPER_TOL) | (v > 1 + GRIPPER_TOL)
            if bad.any():
                k = _first(bad)
                fail(
                    "contract.gripper_range", f"{rel} frame {k} {key}[{slot}]", "within [0, 1]", f"{v[k]:.4f}"
                )
    # --- videos ---
    rng = np.random.default_rng([ctx.seed, e])
    codes = {}
    moving_dims = _slots(lay, MOVING_KINDS)
    md = moving_dims[m["observation.state"][0][moving_dims]] if len(moving_dims) else moving_dims
    moving = (np.abs(np.diff(x["observation.state"][:, md], axis=0)) > 1e-4).any(axis=1) if len(md) else None
    for key, shape in sorted(ctx.video_shapes.items()):
        if f"videos/{key}/chunk_index" not in ep or ep.get(f"videos/{key}/chunk_index") is None:
            rep.ran("video.open")
            fail("video.open", f"episodes metadata videos/{key}", "a video reference", "none")
            continue
        vrel = ctx.video_path.format(
            video_key=key,
            chunk_index=ep[f"videos/{key}/chunk_index"],
            file_index=ep[f"videos/{key}/file_index"],
        )
        view = key.rsplit(".", 1)[-1]
        vr = check_video(
            ctx.root / vrel,
            vrel,
            view,
            n,
            ctx.fps,
            float(ep[f"videos/{key}/from_timestamp"]),
            shape,
            ctx.synthetic,
            rng,
            ds,
            e,
            moving,
        )
        skipped = ctx.thresholds.skipped()  # video.black / video.frozen, when the contract disables them
        for c, k in vr.checked.items():
            if c not in skipped:
                rep.ran(c, k)
        for f in vr.failures:
            if f.check not in skipped:
                rep.fail(f)
        if vr.codes is not None:
            codes[view] = vr.codes
    if len(codes) > 1:  # synthetic cameras share one clock: every view shows the same counter per row
        views = sorted(codes)
        ref = codes[views[0]]
        for v in views[1:]:
            rep.ran("video.content")
            k = min(len(ref), len(codes[v]))  # a length difference is video.frames' finding
            differ = np.flatnonzero(codes[v][:k] != ref[:k])
            if len(differ):
                j = int(differ[0])
                fail(
                    "video.content",
                    f"{v} vs {views[0]} frame {j}",
                    f"counter {ref[j]} in every view",
                    f"{codes[v][j]}",
                )
    # --- the episode's own statistics in meta/episodes ---
    scalars = {
        c: col(c).astype(np.float64)[:, None]
        for c in ("timestamp", "frame_index", "episode_index", "index", "task_index")
    }
    stats_check.check_episode_stats(
        stats_check.stored_episode_stats(ctx.root, ep) if "meta/_file" in ep else None,
        {**x, **scalars},
        "meta/episodes",
        lambda: rep.ran("stats.match"),
        lambda where, expected, actual: fail("stats.match", where, expected, actual),
    )
    partial = Partial.of(x, m, ctx.quantiles)
    return rep, partial
