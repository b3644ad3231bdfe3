"""Physical-consistency detectors (Tier 1): data that disagrees with itself the way a contract mistake
makes it disagree. A wrong unit, quaternion order or column index converts into numbers that look fine
one channel at a time; two channels of the same robot (a base's twist and its pose, a joint and its URDF
limits, a planar base and its tilt, a delta command and the state's step, a joint target and its joint)
expose it.

Each detector flags frames, with its reason code, threshold and measured value. When the disagreement is
systematic (the whole episode, by a large factor), the finding is a verdict: the episode is rejected with
that reason, and the message names the contract field to check, with the unit factor it suggests
(1000: mm and m, 57.3: degrees and radians).
"""

from __future__ import annotations

import warnings

import numpy as np

from dataengine.contract.model import BasePoseField, BaseVelocityField, Contract, GripperField, JointsField
from dataengine.contract.thresholds import TierThresholds
from dataengine.core import quantiles, rotations
from dataengine.core.layout import Layout
from dataengine.episode.canonicalize import CanonicalEpisode, joint_slots
from dataengine.episode.detectors import Evidence, Stage, detector
from dataengine.episode.findings import Finding
from dataengine.episode.slots import label, slot_sources
from dataengine.episode.stale import frozen_actions, resolution

# factors a unit mistake multiplies by, and what they suggest
UNIT_FACTORS = (
    (1000.0, "a factor of 1000: mm and m?"),
    (100.0, "a factor of 100: cm and m?"),
    (180.0 / np.pi, "a factor of 57.3 (180/pi): degrees and radians?"),
    (25.4, "a factor of 25.4: inches and mm?"),
)
PLANAR_BASES = ("omni", "differential")


def unit_hint(ratio: float) -> str:
    """The unit mix-up a ratio suggests, or ''."""
    if not np.isfinite(ratio) or ratio <= 0:
        return ""
    r = max(ratio, 1.0 / ratio)
    for factor, hint in UNIT_FACTORS:
        if abs(r / factor - 1.0) < 0.15:
            return " (" + hint + ")"
    return ""


def _windows(per_step: np.ndarray, w: int) -> np.ndarray:
    """Sums over every window of w consecutive steps (len(per_step) - w + 1 of them)."""
    c = np.r_[0.0, np.cumsum(per_step)]
    return c[w:] - c[:-w]


def rate_against_position(
    moved: np.ndarray,
    integrated: np.ndarray,
    skip: np.ndarray,
    window: int,
    min_motion: float,
    ratio_max: float,
) -> tuple[np.ndarray, float, float, float]:
    """Compare, over windows of `window` steps, how far a position moved (`moved[k]`: |x[k+1] - x[k]|) with
    how far its rate says it moved (`integrated[k]`: |v[k]| dt). Steps touching a `skip` frame are not
    judged, nor windows where both stay below `min_motion`.

    Returns (frames of windows whose ratio is outside [1/ratio_max, ratio_max], episode ratio of the judged
    steps, total moved, total integrated)."""
    T = len(skip)
    mask = np.zeros(T, dtype=bool)
    n = len(moved)
    if n == 0:
        return mask, float("nan"), 0.0, 0.0
    bad_step = skip[:-1] | skip[1:] | ~np.isfinite(moved) | ~np.isfinite(integrated)
    m = np.where(bad_step, 0.0, moved)
    v = np.where(bad_step, 0.0, integrated)
    total_m, total_v = float(m.sum()), float(v.sum())
    ratio = total_m / total_v if total_v > 0 else (float("inf") if total_m > 0 else float("nan"))
    w = min(window, n)
    wm, wv = _windows(m, w), _windows(v, w)
    clean = _windows(bad_step.astype(float), w) == 0
    judged = clean & (np.maximum(wm, wv) >= min_motion)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(wv > 0, wm / wv, np.inf)
    off = judged & ((r > ratio_max) | (r < 1.0 / ratio_max))
    for k in np.flatnonzero(off):
        mask[k : k + w + 1] = True
    return mask, ratio, total_m, total_v


def _systematic(ratio: float, total: float, min_total: float, ratio_max: float) -> bool:
    return total >= min_total and (not np.isfinite(ratio) or ratio > ratio_max or ratio < 1.0 / ratio_max)


@detector("t1_twist_pose", tier=1, reads=("twist_pose_ratio_max", "twist_pose_window_ratio_max"))
def twist_against_pose(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, skip
) -> list[Finding]:
    """The base twist (state) against the derivative of the base pose (state): speed and heading rate."""
    twist = next((f for f in c.fields_by_role("state") if isinstance(f, BaseVelocityField)), None)
    pose = next((f for f in c.fields_by_role("state") if isinstance(f, BasePoseField)), None)
    if twist is None or pose is None or ce.base_pose_absolute is None:
        return []
    hz = c.source.control_hz
    tw = ce.state[:, lay.slice("body.base_vel")]
    xyyaw = ce.base_pose_absolute
    skip = skip | ~np.isfinite(tw).all(axis=1) | ~np.isfinite(xyyaw).all(axis=1)
    w = max(2, int(round(th.twist_pose_window_s * hz)))
    out = []
    checks = (
        (
            "speed",
            np.linalg.norm(np.diff(xyyaw[:, :2], axis=0), axis=1),
            np.linalg.norm(tw[:-1, :2], axis=1) / hz,
            th.twist_pose_min_motion_m,
            "m",
            f"check {pose.name} position.unit and {twist.name} linear.unit",
            "moves",
        ),
        (
            "heading",
            np.abs(np.diff(xyyaw[:, 2])),
            np.abs(tw[:-1, 2]) / hz,
            th.twist_pose_min_turn_rad,
            "rad",
            f"check {twist.name} angular.unit and {pose.name} orientation",
            "heading turns",
        ),
    )
    for what, moved, integrated, min_motion, unit, advice, verb in checks:
        mask, ratio, tm, tv = rate_against_position(
            moved, integrated, skip, w, min_motion, th.twist_pose_window_ratio_max
        )
        verdict = _systematic(ratio, max(tm, tv), 5 * min_motion, th.twist_pose_ratio_max)
        if not mask.any() and not verdict:
            continue
        what_v = "speed" if what == "speed" else "wz"
        msg = (
            f"{pose.name} {verb} {tm:.3g} {unit} while {twist.name} {what_v} integrates to {tv:.3g} {unit} "
            f"(ratio {ratio:.3g}{unit_hint(ratio)}): {advice}"
        )
        if verdict and not mask.any():
            mask = ~skip
        out.append(
            Finding(1, "t1_twist_pose", msg, th.twist_pose_ratio_max, float(ratio), mask, verdict=verdict)
        )
    return out


@detector("t1_joint_velocity", tier=1, reads=("joint_velocity_ratio_max", "joint_velocity_window_ratio_max"))
def joint_velocity_against_position(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, skip
) -> list[Finding]:
    """Each joints field's recorded velocity against the derivative of its positions, summed over the
    field's joints: a wrong unit on either side is a constant factor, a shifted index a mismatch."""
    hz = c.source.control_hz
    if hz < th.joint_velocity_min_hz:
        return []
    w = max(2, int(round(th.joint_velocity_window_s * hz)))
    out = []
    for f in c.fields_by_role("state"):
        vel = ce.joint_velocity.get(f.name) if isinstance(f, JointsField) else None
        if vel is None:
            continue
        q = ce.state[:, joint_slots(lay, f)]
        bad = skip | ~np.isfinite(q).all(axis=1) | ~np.isfinite(vel).all(axis=1)
        moved = np.abs(np.diff(q, axis=0)).sum(axis=1)
        integrated = np.abs((vel[1:] + vel[:-1]) / 2.0).sum(axis=1) / hz  # trapezoid: the step's mean rate
        mask, ratio, tm, tv = rate_against_position(
            moved, integrated, bad, w, th.joint_velocity_min_motion, th.joint_velocity_window_ratio_max
        )
        verdict = _systematic(
            ratio, max(tm, tv), 5 * th.joint_velocity_min_motion, th.joint_velocity_ratio_max
        )
        if not mask.any() and not verdict:
            continue
        if verdict and not mask.any():
            mask = ~bad
        unit = "rad" if f.unit in ("rad", "deg") else f.unit
        out.append(
            Finding(
                1,
                "t1_joint_velocity",
                f"{f.name} positions travel {tm:.3g} {unit} while its velocities integrate to {tv:.3g} {unit} "
                f"(ratio {ratio:.3g}{unit_hint(ratio)}): check {f.name}'s unit, velocity.unit and the "
                "select/velocity.indices of both",
                th.joint_velocity_ratio_max,
                float(ratio),
                mask,
                verdict=verdict,
            )
        )
    return out


@detector(
    "t1_delta_action",
    "t1_delta_direction",
    tier=1,
    reads={
        "t1_delta_action": ("delta_action_ratio_max",),
        "t1_delta_direction": ("delta_direction_min_cos", "delta_direction_max_lag"),
    },
)
def delta_action_against_state(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, skip
) -> list[Finding]:
    """A delta pose action against the state pose it is added to: over an episode, the arm travels about
    what its commands add up to (BridgeData 0.9-1.1x, robosuite's OSC 0.27x). A wrong unit or scale on
    either side is a constant factor (57.3, 100, 1000), which here no other channel shows: a TCP pose
    recorded in radians but declared in degrees is still a valid rotation, only a 57 times smaller one.
    Then their directions: a sum of sizes cannot see axes swapped, a sign, an Euler sequence or the wrong
    delta frame, whose steps are as large as before but point elsewhere."""
    out = []
    for name, cmd in ce.pose_delta.items():
        f = c.field(name)
        arm = f.target.split(".")[0]
        state_pose = next(
            (s.name for s in c.fields_by_role("state") if getattr(s, "target", "") == f.target), ""
        )
        p = ce.state[:, lay.slice(f"{arm}.eef_pos")]
        r = rotations.rot6d_to_matrix(np.nan_to_num(ce.state[:, lay.slice(f"{arm}.eef_rot6d")]))
        turns = r[1:] @ np.swapaxes(r[:-1], -1, -2)  # world-frame steps, as the commands are compared
        moved = np.c_[
            np.linalg.norm(np.diff(p, axis=0), axis=1),
            rotations.rotation_angle(turns),
            np.diff(p, axis=0),
            rotations.axis_sine(turns),
        ]
        steps = cmd[:-1]  # alignment does not matter for the sizes: both are summed over the episode
        bad = skip[:-1] | skip[1:] | ~np.isfinite(moved).all(axis=1) | ~np.isfinite(steps).all(axis=1)
        sized = len(out)
        for k, (verb, part, unit, least) in enumerate(
            (
                ("moves", "position", "m", th.delta_action_min_motion_m),
                ("turns", "orientation", "rad", th.delta_action_min_turn_rad),
            )
        ):
            tm, tc = float(moved[~bad, k].sum()), float(steps[~bad, k].sum())
            ratio = tm / tc if tc > 0 else float("inf")
            if not _systematic(ratio, max(tm, tc), least, th.delta_action_ratio_max):
                continue
            out.append(
                Finding(
                    1,
                    "t1_delta_action",
                    f"{state_pose or arm + ' TCP'} {verb} {tm:.3g} {unit} while the deltas of {name} add up to "
                    f"{tc:.3g} {unit} (ratio {ratio:.3g}{unit_hint(ratio)}): check the {part} unit of both "
                    f"and {name}'s {part}.scale",
                    th.delta_action_ratio_max,
                    ratio,
                    np.r_[~bad, False] | np.r_[False, ~bad],
                    verdict=True,
                )
            )
        if len(out) == sized:  # sizes agree: now the directions
            out += _delta_directions(name, state_pose or arm + " TCP", moved, steps, bad, th)
    return out


def _delta_directions(name: str, state: str, moved, steps, bad, th: TierThresholds) -> list[Finding]:
    """The state's steps against the commands' as the normalised inner product of the two sequences (each
    step weighted by its size), at the lag where they agree best: BridgeData 0.71-0.97 per 10-step
    episode, robosuite's OSC 0.97 (position) and 0.98 (rotation, with its sign)."""
    out = []
    for cols, verb, part, least, suspects in (
        (slice(2, 5), "moves", "position", th.delta_action_min_motion_m, "indices, sign (scale) and frame"),
        (
            slice(5, 8),
            "turns",
            "orientation",
            th.delta_action_min_turn_rad,
            f"indices, sign (scale), rotation convention and {name}'s rotation_delta_frame",
        ),
    ):
        k = 0 if part == "position" else 1
        if min(moved[~bad, k].sum(), steps[~bad, k].sum()) < least:
            continue  # too little of either to say where it points
        best = -1.0
        for lag in range(th.delta_direction_max_lag + 1):  # command t against the step t + lag -> t + lag + 1
            n = len(steps) - lag
            ok = ~bad[:n] & ~bad[lag:]
            a, b = steps[:n][ok, cols], moved[lag:][ok, cols]
            norm = float(np.sqrt((a * a).sum() * (b * b).sum()))
            if norm > 0:
                best = max(best, float((a * b).sum()) / norm)
        if best >= th.delta_direction_min_cos:
            continue
        out.append(
            Finding(
                1,
                "t1_delta_direction",
                f"{state} {verb} elsewhere than the deltas of {name} point (inner product {best:.2f} of "
                f"the two step sequences, 1 the same way, -1 the opposite): check the {part} of both: "
                f"{suspects}",
                th.delta_direction_min_cos,
                best,
                np.r_[~bad, False] | np.r_[False, ~bad],
                verdict=True,
            )
        )
    return out


@detector("t1_gripper_direction", tier=1, reads=("gripper_direction_min_anticorrelation",))
def gripper_direction(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """A gripper's state and its command move the same way (correlation 0.7-0.97 on BridgeData, robosuite
    and the synthetic sources, the command leading). Opposite ways means one side has `closed` and `open`
    swapped, which normalises to a valid but inverted fraction."""
    out = []
    for arm in ("left", "right"):
        sl = lay.slice(f"{arm}.gripper")
        if not (ce.state_mask[sl].all() and ce.action_mask[sl].all()):
            continue
        s, a = ce.state[:, sl.start], ce.action[:, sl.start]
        ok = np.isfinite(s) & np.isfinite(a)
        if ok.sum() < 3 or min(np.ptp(s[ok]), np.ptp(a[ok])) < th.gripper_direction_min_span:
            continue  # a gripper that does not open and close says nothing
        r = float(np.corrcoef(s[ok], a[ok])[0, 1])
        if r > -th.gripper_direction_min_anticorrelation:
            continue
        names = {
            f.role: f.name for f in c.fields if isinstance(f, GripperField) and f.target == f"{arm}.gripper"
        }
        state, action = names.get("state", f"{arm} gripper"), names.get("action", "its command")
        out.append(
            Finding(
                1,
                "t1_gripper_direction",
                f"{state} and {action} move opposite ways (correlation {r:.2f}): one of them has closed and open "
                "swapped; check both",
                -th.gripper_direction_min_anticorrelation,
                r,
                ok,
                verdict=True,
            )
        )
    return out


@detector("t1_base_not_planar", tier=1, reads=("base_tilt_max_rad",))
def base_planarity(c: Contract, ce: CanonicalEpisode, th: TierThresholds) -> Finding | None:
    """A planar (omni or differential) base turns about z only: a tilted orientation is a misread one."""
    if c.source.robot.base not in PLANAR_BASES or ce.base_tilt is None:
        return None
    tilt = ce.base_tilt
    fin = np.isfinite(tilt)
    m = fin & (tilt > th.base_tilt_max_rad)
    if not m.any():
        return None
    pose = next((f for f in c.fields_by_role("state") if isinstance(f, BasePoseField)), None)
    order = ""
    if pose is not None and pose.orientation.rotation.convention == "quat":
        order = f" (declared order {pose.orientation.rotation.order}: is it the other one?)"
    worst = float(np.nanmax(tilt))
    return Finding(
        1,
        "t1_base_not_planar",
        f"{pose.name if pose else 'base pose'} tilts up to {np.degrees(worst):.1f} deg from vertical on "
        f"{int(m.sum())} frames, impossible for a {c.source.robot.base} base: check the orientation's "
        f"convention and order{order}",
        th.base_tilt_max_rad,
        worst,
        m,
        verdict=bool(np.median(tilt[fin]) > th.base_tilt_max_rad),
    )


OVERSHOOT_SHARE = (
    0.1  # past a limit by at most this share of the joint's range: maybe the robot, not the contract
)


@detector("t1_joint_limits", tier=1, reads=("joint_limit_tol_rad",))
def joint_limits(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> Finding | None:
    """Mapped joints (state and action) within their URDF limits, with the validator's tolerance."""
    if not ce.joint_limits:
        return None
    T = ce.num_frames
    mask = np.zeros(T, dtype=bool)
    worst = None  # (excess, slot, name, lo, hi, value, which, frames out)
    for slot, (name, lo, hi, field_name) in sorted(ce.joint_limits.items()):
        for which, arr, amask in (("state", ce.state, ce.state_mask), ("action", ce.action, ce.action_mask)):
            if not amask[slot]:
                continue
            v = arr[:, slot]
            with np.errstate(invalid="ignore"):
                out = np.isfinite(v) & ((v < lo - th.joint_limit_tol_rad) | (v > hi + th.joint_limit_tol_rad))
            if not out.any():
                continue
            mask |= out
            k = int(np.nanargmax(np.where(out, np.maximum(lo - v, v - hi), -np.inf)))
            excess = float(max(lo - v[k], v[k] - hi))
            if worst is None or excess > worst[0]:
                worst = (excess, slot, name, lo, hi, float(v[k]), which, int(out.sum()), field_name)
    if worst is None:
        return None
    _, slot, name, lo, hi, value, which, n, field_name = worst
    reach = max(abs(lo), abs(hi))
    excess = max(lo - value, value - hi)
    if which == "action":
        field_name = next(
            (s.field for d, s in slot_sources(c, lay, "action").items() if d == slot), field_name
        )
    where = f"{field_name}[{name}] ({which})"
    if abs(value) > 10 * reach:
        why = f"{unit_hint(abs(value) / reach).strip(' ()') or 'far outside'}: check {field_name}'s unit and select"
    elif excess <= OVERSHOOT_SHARE * (hi - lo):
        why = (
            f"past its limit by {excess:.3g} ({excess / (hi - lo):.1%} of its range): a real overshoot (a joint "
            f"moved by hand, a URDF limit tighter than the robot's) or a select off by one; "
            f"tiers.joint_limit_tol_rad: {float(f'{excess * 1.2:.2g}')} accepts it"
        )
    else:
        why = f"check {field_name}'s select (an index off by one takes the neighbouring column) and unit"
    return Finding(
        1,
        "t1_joint_limits",
        f"{where} reaches {value:.4g}, outside its URDF limits [{lo:.4g}, {hi:.4g}] on {n} frames: {why}",
        th.joint_limit_tol_rad,
        value,
        mask,
        verdict=bool(mask.mean() > 0.5),
    )


@detector("t1_implausible", tier=1, reads=("tcp_reach_max_m",))
def implausible_tcp(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """A TCP farther from the canonical frame than any arm reaches is a unit or frame error, not motion."""
    out = []
    for arm in ("left", "right"):
        ps = lay.slice(f"{arm}.eef_pos")
        if not ce.state_mask[ps].all():
            continue
        d = np.linalg.norm(ce.state[:, ps], axis=1)
        fin = np.isfinite(d)
        m = fin & (d > th.tcp_reach_max_m)
        if not m.any():
            continue
        med = float(np.median(d[fin]))
        out.append(
            Finding(
                1,
                "t1_implausible",
                f"{arm} TCP {np.nanmax(d):.3g} m from {c.canonical_frame} (median {med:.3g} m), beyond any arm's "
                f"reach of {th.tcp_reach_max_m} m: a likely unit error (check the pose's position.unit) or a "
                "wrong parent frame",
                th.tcp_reach_max_m,
                float(np.nanmax(d)),
                m,
                verdict=med > th.tcp_reach_max_m,
            )
        )
    return out


def _warning(code: str, message: str, threshold, value: float, T: int) -> Finding:
    """A finding that flags no frame: recorded in the manifest, the episode and its segment unchanged."""
    return Finding(1, code, message, threshold, float(value), np.zeros(T, dtype=bool))


@detector("t1_zero_slot", tier=1)
def zero_slots(c: Contract, ce: CanonicalEpisode, lay: Layout) -> list[Finding]:
    """A mapped joint slot that is exactly 0 on every frame while the field's other slots move is more
    often a wrong index than a joint resting at 0: a warning naming the slot and its field."""
    out = []
    names = lay.slot_names()
    for f in c.fields_by_role("state"):
        if not isinstance(f, JointsField):
            continue
        sl = joint_slots(lay, f)
        x = ce.state[:, sl]
        fin = np.isfinite(x)
        zero = [k for k in range(x.shape[1]) if fin[:, k].any() and (x[fin[:, k], k] == 0.0).all()]
        if zero and len(zero) < x.shape[1]:  # every slot zero is a still or unused part: Tier 3's to judge
            slots = ", ".join(names[sl.start + k] for k in zero)
            out.append(
                _warning(
                    "t1_zero_slot",
                    f"{slots} of {f.name} stay exactly 0 on every frame while its other slots move: check "
                    f"{f.name}'s select (a wrong index or name reads an unused column)",
                    0.0,
                    len(zero),
                    ce.num_frames,
                )
            )
    return out


def _kind_of(lay: Layout, d: int) -> str:
    return next(s.kind for s in lay.segments if s.start <= d < s.stop)


@detector("t1_action_range", tier=1, reads=("action_range_factor", "action_range_min"))
def action_range(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """Joint targets far outside the range the joints themselves cover (hand commands of -3..3 over hand
    positions of 0..1.8) are written in another unit, range or order than the state: a warning."""
    names = lay.slot_names()
    for d in np.flatnonzero(ce.state_mask & ce.action_mask):
        if _kind_of(lay, int(d)) not in ("joints", "hand", "torso", "head"):
            continue
        s, a = ce.state[:, d], ce.action[:, d]
        if not (np.isfinite(s).any() and np.isfinite(a).any()):
            continue
        slo, shi, alo, ahi = np.nanmin(s), np.nanmax(s), np.nanmin(a), np.nanmax(a)
        beyond = max(slo - alo, ahi - shi, 0.0)
        if beyond > max(th.action_range_factor * (shi - slo), th.action_range_min):
            return [  # the first slot says it; the others would repeat it
                _warning(
                    "t1_action_range",
                    f"{names[d]}: the action spans {alo:.3g}..{ahi:.3g} over a state of {slo:.3g}..{shi:.3g}: "
                    "check the action field's unit, scale and select against the state's",
                    th.action_range_factor,
                    beyond,
                    ce.num_frames,
                )
            ]
    return []


MOVING_KINDS = ("joints", "hand", "torso", "head", "lift", "eef_pos")  # bases rest, grippers snap


def _moving_dims(lay: Layout, mask: np.ndarray) -> list[int]:
    return [d for s in lay.segments if s.kind in MOVING_KINDS for d in range(s.start, s.stop) if mask[d]]


def spike_thresholds(v: np.ndarray, factor: float, least: float, range_fraction: float) -> np.ndarray:
    """Per column: the smallest excursion that is a spike, judged against the channel's own scale: its typical
    step (or, for a channel that mostly holds, its resolution: 2-count flicks of a hand in raw counts are
    its steps), the spread of its values (sub-1% noise on a -100..100 channel is not a spike), and an
    absolute floor. The validator's values.spike applies the same rule to the written values."""
    typical = np.maximum(
        quantiles.nanmedian_columns(np.abs(np.diff(v, axis=0))), [resolution(c) for c in v.T]
    )
    spread = np.array([_spread(c) for c in v.T])
    return np.maximum(np.maximum(factor * (typical + 1e-9), least), range_fraction * spread)


def _spread(col: np.ndarray) -> float:
    """p95 - p5 of the finite values: the range a single corrupt sample does not widen."""
    fin = col[np.isfinite(col)]
    if len(fin) < 2:
        return 0.0
    return quantiles.percentile(fin, 95) - quantiles.percentile(fin, 5)


@detector("t1_spike", tier=1, reads=("spike_factor", "spike_min", "spike_range_fraction"))
def spikes(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, skip) -> list[Finding]:
    """One frame out and straight back, far beyond the slot's typical step (inside its limits too): a
    corrupt sample. The frame is flagged, so the retained segment never contains it (the validator's
    values.spike would fail it)."""
    out = []
    for which, arr, mask in (("state", ce.state, ce.state_mask), ("action", ce.action, ce.action_mask)):
        flagged = np.zeros(ce.num_frames, dtype=bool)
        worst = None
        dims = _moving_dims(lay, mask)
        if dims and ce.num_frames >= 5:  # every slot at once: one column per moving slot
            v = arr[:, dims]
            fin = np.isfinite(v)
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                # NaN steps of a slot that drops out (masked below)
                warnings.simplefilter("ignore", RuntimeWarning)
                least = spike_thresholds(v, th.spike_factor, th.spike_min, th.spike_range_fraction)
                out_, back = v[1:-1] - v[:-2], v[1:-1] - v[2:]
                small = np.minimum(np.abs(out_), np.abs(back))
                hit = (
                    (np.sign(out_) == np.sign(back))
                    & (small > least)
                    & (np.abs(v[2:] - v[:-2]) < 0.25 * small)
                    & fin[1:-1]
                    & fin[:-2]
                    & fin[2:]
                )
            hit &= ~skip[1:-1, None]
            flagged[1:-1] = hit.any(axis=1)
            cols = np.flatnonzero(hit.any(axis=0))
            if len(cols):
                j = int(cols[0])
                k = int(np.flatnonzero(hit[:, j])[0]) + 1
                where = label(slot_sources(c, lay, which), dims[j], lay.slot_names())
                worst = (where, k, float(v[k, j]), float(v[k - 1, j]), float(v[k + 1, j]))
        if worst is not None:
            name, k, x, a, b = worst
            out.append(
                Finding(
                    1,
                    "t1_spike",
                    f"{name} ({which}) jumps to {x:.4g} at frame {k} between {a:.4g} and {b:.4g} and straight back "
                    f"({int(flagged.sum())} frame(s)): a corrupt sample (tiers.spike_factor, spike_min and "
                    "spike_range_fraction retune it, tiers.disable: [t1_spike] turns it off)",
                    th.spike_factor,
                    x,
                    flagged,
                )
            )
    return out


@detector("t1_action_lag", tier=1, reads=("action_lag_frames",))
def action_lag(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> Finding | None:
    """Joint targets that trail the state: the command stream is shifted. A verdict: no segment of such an
    episode teaches."""
    T = ce.num_frames
    both = _moving_dims(lay, ce.state_mask & ce.action_mask)
    joints = [d for d in both if any(s.kind == "joints" and s.start <= d < s.stop for s in lay.segments)]
    # only slots with values on both sides: a missing stream leaves its slots all NaN
    joints = [d for d in joints if np.isfinite(ce.state[:, d]).any() and np.isfinite(ce.action[:, d]).any()]
    if not joints or T <= 20 or c.control.action_source != "stream":
        return None
    s, a = ce.state[:, joints], ce.action[:, joints]
    moved = (np.nanmax(s, axis=0) - np.nanmin(s, axis=0)) > 1e-2
    if not moved.any():
        return None
    s, a = s[:, moved], a[:, moved]
    err = {}
    for lag in range(-8, 9):  # err[lag]: action[t] against state[t + lag]
        x = a[max(0, -lag) : T - max(0, lag)] - s[max(0, lag) : T - max(0, -lag)]
        err[lag] = float(np.nanmean(np.abs(x)))
    best = min(err, key=err.get)
    if not (best <= -th.action_lag_frames and err[best] < 0.5 * err[0]):  # NaN errors say nothing
        return None
    return Finding(
        1,
        "t1_action_lag",
        f"joint targets trail the state: action[t] matches state[t{best}] "
        f"(error {err[best]:.3g} against {err[0]:.3g} at lag 0): check the action's delay_steps or timestamp",
        float(th.action_lag_frames),
        float(-best),
        np.ones(T, dtype=bool),
        verdict=True,
    )


def _joint_owners(c: Contract, lay: Layout, role: str) -> dict[int, str]:
    """Slot -> the joints field that fills it (for actions: only joint targets, which track their state)."""
    out = {}
    for f in c.fields_by_role(role):
        if isinstance(f, JointsField) and (
            role == "state" or getattr(f.action, "type", "") == "joint_target"
        ):
            sl = joint_slots(lay, f)
            out.update(dict.fromkeys(range(sl.start, sl.stop), f.name))
    return out


@detector("t1_joint_target_swap", tier=1, reads=("joint_target_other_ratio", "joint_target_min_span"))
def joint_targets_follow_their_joints(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout
) -> list[Finding]:
    """Each joint target tracks its own joint's state, a few frames ahead. One that tracks another joint of
    the same kind several times closer reads a permuted select (two columns, or the arms' blocks swapped):
    every value is in range and moves like a joint, only the wrong one."""
    T = ce.num_frames
    if T <= 20 or c.control.action_source != "stream":
        return []
    acts, states = _joint_owners(c, lay, "action"), _joint_owners(c, lay, "state")
    names = lay.slot_names()
    span = th.joint_target_min_span

    def moves(x: np.ndarray) -> np.ndarray:
        return np.nanmax(x, axis=0) - np.nanmin(x, axis=0) > span

    for kind in ("joints", "hand"):
        dims = [
            d
            for d in acts
            if d in states and _kind_of(lay, d) == kind and ce.state_mask[d] and ce.action_mask[d]
        ]
        if len(dims) < 2:
            continue
        a, s = ce.action[:, dims], ce.state[:, dims]
        err = np.full((len(dims), len(dims)), np.inf)  # [target j, state k]: best over lags
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: no finite frame
            every = max(1, T // 2000)  # a long episode is judged on 2,000 of its frames: pairs x lags x T
            for lag in range(th.action_lag_frames + 1):  # action[t] against state[t + lag]
                e = np.nanmean(np.abs(a[: T - lag : every, :, None] - s[lag::every, None, :]), axis=0)
                err = np.fmin(err, e)
            own = np.diag(err).copy()
            # a moving target against the other moving joints (its own may be still: blocked, or not its own)
            err[~moves(a), :] = np.inf
            err[:, ~moves(s)] = np.inf
        np.fill_diagonal(err, np.inf)
        other = err.argmin(axis=1)
        closest = err[np.arange(len(dims)), other]
        ratio = np.full(len(dims), np.inf)  # a target that tracks its own joint exactly is never doubted
        np.divide(closest, own, out=ratio, where=(own > 0) & np.isfinite(own) & np.isfinite(closest))
        j = int(np.argmin(ratio))
        if not ratio[j] < th.joint_target_other_ratio:
            continue
        d, k = dims[j], dims[other[j]]
        return [
            Finding(
                1,
                "t1_joint_target_swap",
                f"{acts[d]}'s target for {names[d]} follows {names[k]} ({states[k]}) within {err[j, other[j]]:.3g} "
                f"against {own[j]:.3g} for its own joint: check the select of {acts[d]}"
                + (f" and {acts[k]}" if acts[k] != acts[d] else "")
                + " (columns in another order, or the arms' blocks swapped)",
                th.joint_target_other_ratio,
                float(ratio[j]),
                np.ones(T, dtype=bool),
                verdict=True,
            )
        ]
    return []


CONSISTENCY = Stage(
    "Tier 1, physical consistency",
    base_planarity,  # a misread quaternion also breaks the heading rate, but planarity says why
    joint_limits,
    implausible_tcp,
    gripper_direction,
    twist_against_pose,
    delta_action_against_state,
    joint_velocity_against_position,
    zero_slots,
    action_range,
    spikes,
    frozen_actions,
    action_lag,
    joint_targets_follow_their_joints,
)


def consistency(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, skip) -> list[Finding]:
    """Every detector, the most specific first: the first verdict names the episode's reason."""
    return CONSISTENCY(Evidence(c, th, lay, ce=ce, skip=skip))
