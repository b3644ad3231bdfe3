"""Contract mistakes of scale (Tier 1 verdicts): joints recorded in another unit than the contract declares,
and joint targets on another scale than their own joints. Each converts into numbers that look fine one
channel at a time:

- degrees declared `rad`: without a URDF nothing bounds them, so -172 "rad" is kept. No revolute arm joint
  turns more than once either way (continuous joints, which have no URDF limit, are exempt);
- radians declared `deg`: every angle divided by 57.3, inside any limit (`degrees_that_are_radians`);
- normalised units (-100..100, 0..100, raw counts) declared `deg` or `rad`: the values saturate exactly at
  round bounds, where a physical angle would not; a contract states a `calibration` for them;
- joint targets in deg over states in rad, or the reverse: each joint's command spans 57 times its motion.
"""

from __future__ import annotations

import warnings

import numpy as np

from dataengine.contract.model import Contract, JointsField
from dataengine.contract.thresholds import TierThresholds
from dataengine.core.layout import Layout
from dataengine.episode.canonicalize import CanonicalEpisode, joint_slots
from dataengine.episode.detectors import Evidence, Stage, detector
from dataengine.episode.findings import Finding

FACTOR_HINTS = (
    (180.0 / np.pi, "a factor of 57.3 (180/pi): degrees and radians?"),
    (1000.0, "a factor of 1000"),
)


def _hint(ratio: float) -> str:
    r = max(ratio, 1.0 / ratio) if ratio > 0 else 0.0
    for factor, text in FACTOR_HINTS:
        if abs(r / factor - 1.0) < 0.25:
            return f" ({text})"
    return ""


def _arm_fields(c: Contract, role: str | None = None):
    """Arm joint fields of >= 3 joints (a hand or a single joint is judged by nothing here), positions or
    joint targets."""
    for f in c.fields:
        if not (isinstance(f, JointsField) and f.target.endswith(".joints") and f.width >= 3):
            continue
        if role is not None and f.role != role:
            continue
        if f.role == "action" and f.action.type != "joint_target":
            continue  # a delta or rate is small in any unit
        yield f


def _values(ce: CanonicalEpisode, lay: Layout, f) -> np.ndarray:
    return (ce.state if f.role == "state" else ce.action)[:, joint_slots(lay, f)]


@detector("t1_joint_unit", tier=1, reads=("degree_joints_min_reach",))
def degrees_that_are_radians(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout
) -> list[Finding]:
    """An arm's joints declared in degrees that stay within 2 pi of zero for a whole episode while moving are
    radians. Converting them divides every angle by 57.3, which leaves them inside any URDF limit and, with
    no velocity stream, nothing else disagrees; but no arm manipulates with all its joints within 6.3
    degrees of its zero pose, while every radian value does."""
    bound = th.degree_joints_min_reach
    if bound <= 0:
        return []
    out = []
    for f in _arm_fields(c):
        if f.unit != "deg" or f.calibration is not None:
            continue
        q = np.degrees(_values(ce, lay, f))  # the numbers as recorded
        fin = np.isfinite(q).all(axis=1)
        if fin.sum() < 2:
            continue
        reach = float(np.abs(q[fin]).max())
        span = float(np.ptp(q[fin], axis=0).max())
        if reach > bound or span < th.degree_joints_min_span:
            continue  # beyond 2 pi somewhere, or too still to judge
        out.append(
            Finding(
                1,
                "t1_joint_unit",
                f"{f.name} ({f.role}) is declared in deg, but its {f.width} joints stay within {reach:.3g} of "
                f"zero for the whole episode while one moves {span:.3g}: radians never leave 2 pi, an arm "
                f"recorded in degrees does (a factor of 57.3 (180/pi): degrees and radians?): check "
                f"{f.name}'s unit (tiers.degree_joints_min_reach: 0 turns this check off)",
                bound,
                reach,
                fin,
                verdict=True,
            )
        )
    return out


@detector("t1_joint_unit", tier=1, reads=("radian_joints_max_reach",))
def radians_that_are_degrees(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout
) -> list[Finding]:
    """An arm's joints declared in radians of which several reach beyond a full turn are degrees: a revolute
    arm joint turns less than once either way. Joints the URDF bounds are the joint-limit check's; those it
    leaves unbounded (continuous joints) and every joint without a URDF are judged here, two at least."""
    bound = th.radian_joints_max_reach
    if bound <= 0:
        return []
    out = []
    for f in _arm_fields(c):
        if f.unit != "rad" or f.calibration is not None:
            continue
        sl = joint_slots(lay, f)
        q = _values(ce, lay, f)
        fin = np.isfinite(q).all(axis=1)
        if fin.sum() < 2:
            continue
        free = [k for k in range(f.width) if sl.start + k not in ce.joint_limits]
        reach = np.abs(q[fin][:, free]).max(axis=0) if free else np.zeros(0)
        far = [free[k] for k in np.flatnonzero(reach > bound)]
        if len(far) < th.radian_joints_min_count:
            continue
        worst = float(np.abs(q[fin][:, far]).max())
        names = [f"{f.name}[{n}]" for n in (f.select.names or f.select.indices or [])]
        out.append(
            Finding(
                1,
                "t1_joint_unit",
                f"{f.name} ({f.role}) is declared in rad, but {len(far)} of its joints ({', '.join(names[k] for k in far)}) "
                f"reach beyond a full turn (up to {worst:.4g}): a revolute arm joint turns less than once either "
                f"way, an arm recorded in degrees does not stay within 2 pi (a factor of 57.3 (180/pi): degrees "
                f"and radians?): check {f.name}'s unit (tiers.radian_joints_max_reach: 0 turns this check off)",
                bound,
                worst,
                fin,
                verdict=True,
            )
        )
    return out


ROUND_BOUNDS = (1.0, 10.0, 100.0, 1000.0, 127.0, 255.0, 1023.0, 4095.0, 4096.0, 32767.0, 65535.0)


def _round(b: float) -> bool:
    return any(abs(abs(b) - r) <= 1e-6 * r for r in ROUND_BOUNDS)


@detector("t1_normalized_units", tier=1, reads=("normalized_saturation_share",))
def normalised_units(c: Contract, ce: CanonicalEpisode, raw, th: TierThresholds) -> list[Finding]:
    """Joints declared deg or rad whose recorded values saturate exactly at a round bound (+-100, 0..100,
    +-1, raw counts such as 4095) on a share of the frames, on two joints at least (all of a narrower
    field): a normalised or raw scale, which no unit factor converts. A contract states a `calibration`."""
    share = th.normalized_saturation_share
    if share <= 0 or raw is None:
        return []
    out = []
    for f in c.fields:
        if not isinstance(f, JointsField) or f.unit not in ("deg", "rad") or f.calibration is not None:
            continue
        if f.role == "action" and f.action.type != "joint_target":
            continue
        rs = raw.streams.get(f.stream)
        v = rs.values.get(f.name) if rs is not None else None
        if v is None or v.ndim != 2 or len(v) < 10:
            continue
        hits = []
        for k in range(min(v.shape[1], f.width)):
            col = v[:, k][np.isfinite(v[:, k])]
            if len(col) < 10:
                continue
            for b in (col.min(), col.max()):
                if b != 0 and _round(b) and (col == b).mean() >= share:
                    hits.append((k, float(b), float((col == b).mean())))
        joints = {k for k, _, _ in hits}
        if len(joints) < min(2, f.width):
            continue
        names = [f"{f.name}[{n}]" for n in (f.select.names or f.select.indices or [])]
        bounds = sorted({b for _, b, _ in hits})
        worst = max(s for _, _, s in hits)
        out.append(
            Finding(
                1,
                "t1_normalized_units",
                f"{f.name} ({f.role}) is declared in {f.unit}, but {len(joints)} of its joints "
                f"({', '.join(names[k] for k in sorted(joints))}) saturate at exactly "
                f"{', '.join(f'{b:g}' for b in bounds)} (up to {worst:.0%} of the samples): normalised units or "
                f"raw counts, not {f.unit}: state the mapping in the field (calibration: {{raw: [lo, hi], "
                f"physical: [lo, hi]}}, physical in {f.unit}); if these really are {f.unit}, "
                "tiers.disable: [t1_normalized_units]",
                share,
                worst,
                np.ones(ce.num_frames, dtype=bool),
                verdict=True,
            )
        )
    return out


@detector("t1_action_scale", tier=1, reads=("action_scale_ratio_max", "action_scale_min_span"))
def action_scale(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """Joint targets against their own joints: over an episode each joint's command spans about its motion.
    Targets in deg over states in rad (or the reverse) span 57 times more (or less) on every joint while
    still following them in shape: the median ratio over the field's moving joints outside [1/x, x] is a
    verdict. Targets that follow other joints (the arms' blocks swapped) are the swap check's. A target wider
    than its joint alone is `action_range`'s warning."""
    if c.control.action_source != "stream":
        return []
    ratio_max, least = th.action_scale_ratio_max, th.action_scale_min_span
    out = []
    for f in _arm_fields(c, "action"):
        sl = joint_slots(lay, f)
        dims = [d for d in range(sl.start, sl.stop) if ce.state_mask[d] and ce.action_mask[d]]
        if not dims:
            continue
        s, a = ce.state[:, dims], ce.action[:, dims]
        with warnings.catch_warnings():  # an all-NaN column (a field that read nothing) is not judged
            warnings.simplefilter("ignore", RuntimeWarning)
            ss = np.nanmax(s, axis=0) - np.nanmin(s, axis=0)
            sa = np.nanmax(a, axis=0) - np.nanmin(a, axis=0)
        judged = np.isfinite(ss) & np.isfinite(sa) & (np.maximum(ss, sa) >= least) & (np.minimum(ss, sa) > 0)
        if judged.sum() < min(2, len(dims)):
            continue
        ratio = float(np.median(sa[judged] / ss[judged]))
        if 1.0 / ratio_max <= ratio <= ratio_max or _shape_agreement(s[:, judged], a[:, judged]) < 0.5:
            continue  # same scale; or targets that do not follow their joints at all (a swap: not a unit)
        state = next(
            (g.name for g in c.fields_by_role("state") if getattr(g, "target", "") == f.target), "its joints"
        )
        out.append(
            Finding(
                1,
                "t1_action_scale",
                f"{f.name}'s targets span {ratio:.3g} times what {state} move over the episode (median of "
                f"{int(judged.sum())} joints{_hint(ratio)}): check the unit of {f.name} against {state}'s "
                f"(tiers.action_scale_ratio_max retunes it, tiers.disable: [t1_action_scale] turns it off)",
                ratio_max,
                ratio,
                np.ones(ce.num_frames, dtype=bool),
                verdict=True,
            )
        )
    return out


def _shape_agreement(s: np.ndarray, a: np.ndarray) -> float:
    """Median over joints of the correlation of target and state: a target in another unit still follows its
    own joint (scaled), one read from another joint's column does not."""
    ok = np.isfinite(s).all(axis=1) & np.isfinite(a).all(axis=1)
    cors = []
    for j in range(s.shape[1]):
        x, y = s[ok, j], a[ok, j]
        if len(x) > 2 and np.std(x) > 0 and np.std(y) > 0:
            cors.append(float(np.corrcoef(x, y)[0, 1]))
    return float(np.median(cors)) if cors else 0.0


SCALES = Stage(
    "Tier 1, scales",
    normalised_units,
    degrees_that_are_radians,
    radians_that_are_degrees,
    action_scale,
)


def scales(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, raw) -> list[Finding]:
    return SCALES(Evidence(c, th, lay, raw=raw, ce=ce))
