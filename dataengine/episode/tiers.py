"""Quality tiers (paper, Section 5.4): small detectors, each returning a per-frame mask or an episode verdict
with its reason code, threshold and measured value; then segmenting and stationary trimming.

- Tier 0, episode: unreadable, field missing, too short, state/action length mismatch, no finite frame,
  required camera missing, language missing.
- Tier 1, per frame: non-finite input, EEF speed, workspace, invalid rotation, frozen channel, gripper
  chatter, gripper out of range, FK disagreement (recorded EEF vs FK of the joints), and the physical-
  consistency detectors of `consistency.py` (twist against pose, planar base, URDF joint limits, TCP
  reach, degree joints, delta actions against the state in size and direction, gripper direction, joint
  targets against their own joints), which reject the episode outright when the disagreement is
  systematic (a contract mistake).
- Tier 2, per frame: backward timestamp jumps, gaps / stale streams, jitter.
- Segmenting keeps the longest contiguous frame run free of Tier 1-2 flags; interior frames are never
  removed. Tier 3 trims stationary prefix and suffix and rejects stationary or motionless episodes.

Each detector is a small function registered (`detectors.detector`) with its codes, tier and the thresholds
that retune it; the stages here run them in the order they list them (`STAGES`, the judging order: the
first verdict names the episode's reason). Thresholds come from `TierThresholds` (defaults in one place,
overridden by the contract's `tiers:`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from adapters.types import RawEpisode
from dataengine.contract.model import Contract
from dataengine.contract.reads import value_reads
from dataengine.contract.thresholds import DETECTORS, TierThresholds, how_to_tune
from dataengine.core import quantiles, rotations
from dataengine.core.layout import Layout, canonical_layout
from dataengine.episode.canonicalize import CanonicalEpisode
from dataengine.episode.consistency import CONSISTENCY
from dataengine.episode.detectors import Evidence, Stage, declared, detector
from dataengine.episode.episode_sync import SyncedEpisode
from dataengine.episode.findings import Finding, mask_intervals, per_frame
from dataengine.episode.saturation import SATURATION
from dataengine.episode.scales import SCALES
from dataengine.episode.sources import field_requests
from dataengine.episode.stale import channel_quanta, frozen_findings
from dataengine.episode.zero_fill import ZERO_FILL

# verdicts that say the contract, not the episode, is wrong (a unit, index, order or direction): when
# they reject more than a few episodes, the episodes they could not judge are wrong in the same way
CONTRACT_MISTAKES = frozenset(
    {
        "t0_shared_column",
        "t1_base_not_planar",
        "t1_delta_action",
        "t1_delta_direction",
        "t1_gripper_direction",
        "t1_implausible",
        "t1_joint_target_swap",
        "t1_joint_unit",
        "t1_joint_velocity",
        "t1_twist_pose",
        "t1_action_scale",
        "t1_normalized_units",
    }
)


def contract_doubt(summary: dict, th: TierThresholds) -> str | None:
    """Why a plan must not be written, from its reason counts, or None."""
    by = summary["rejected_by_reason"]
    mistakes = {k: v for k, v in by.items() if k in CONTRACT_MISTAKES}
    wrong = sum(mistakes.values())
    judged = summary["retained"] + wrong
    if not wrong or not summary["retained"] or wrong <= th.contract_mistake_max_share * judged:
        return None  # nothing retained is refused as such, with every reason
    worst = max(mistakes, key=mistakes.get)
    example = summary.get("reason_examples", {}).get(worst, worst)
    return (
        f"{wrong} of {judged} judged episodes are rejected for a contract mistake "
        f"({', '.join(f'{k} x{v}' for k, v in sorted(mistakes.items()))}), so the {summary['retained']} "
        f"retained are likely wrong the same way: fix the contract (e.g. {example}), or set "
        f"tiers.contract_mistake_max_share: 1 in it to write them anyway"
    )


FIELD_ERRORS = {
    "missing_stream",
    "missing_joint",
    "unknown_type",
    "bad_path",
    "short_array",
    "bad_shape",
    "empty_stream",
    "count_mismatch",
}


# --- Tier 0 -------------------------------------------------------------------------------------------------


@detector("t0_unreadable", tier=0, structural="a source that cannot be opened or holds no data")
def unreadable(raw: RawEpisode) -> Finding | None:
    errors = [e for e in raw.errors if e.code in ("unreadable", "missing_data")]
    return Finding(0, "t0_unreadable", _named(errors[0])) if errors else None


@detector("t0_zero_stamps", tier=0, structural="a header clock that is all 0 (one control step)")
def zero_stamps(se: SyncedEpisode) -> Finding | None:
    zero = next((e for e in se.errors if e.code == "zero_stamps"), None)
    return None if zero is None else Finding(0, "t0_zero_stamps", _named(zero))


@detector("t0_field_missing", tier=0, structural="a mapped field the source does not deliver")
def field_missing(c: Contract, raw: RawEpisode) -> Finding | None:
    """The first reader error about a field's stream or value (cameras and language have their own)."""
    cams = {cam.stream for cam in c.cameras}
    lang_stream = c.language.stream if c.language.source == "stream" else None
    field_streams = {s for s, _ in field_requests(c)}
    for e in raw.errors:
        if (
            e.code in FIELD_ERRORS
            and e.field not in cams
            and e.field != lang_stream
            and (e.field in field_streams or e.field in {f.name for f in c.fields} or "." in e.field)
        ):
            return Finding(0, "t0_field_missing", _named(e, f"{e.field}: {e.message}"))
    return None


@detector("t0_shared_column", tier=0, structural="two fields of one role reading one column of a stream")
def shared_columns(c: Contract, raw: RawEpisode) -> Finding | None:
    """Two fields of one role reading one column of a row-per-step stream. The contract check compares
    names with names and indices with indices; here a dataset's feature names meet indices (a hand's
    `select.indices` shifted into the arm's named joints)."""
    owner: dict[tuple, str] = {}
    for r in value_reads(c):
        for k in raw.columns.get(r.key, ()):
            prev = owner.setdefault((r.role, r.stream, r.path, k), r.key)
            if prev.split(".")[0] != r.field:
                return Finding(
                    0,
                    "t0_shared_column",
                    f"{r.key} and {prev} ({r.role}) both read column {k} of {r.stream}: check the select of "
                    "both (an index off by one takes the neighbouring field's column)",
                )
    return None


@detector("t0_length_mismatch", tier=0, structural="a source whose own row counts disagree")
def count_mismatch(raw: RawEpisode, found: tuple[Finding, ...]) -> Finding | None:
    """The source contradicts itself: which of the two is right cannot be known here. Said only when no
    earlier verdict explains it."""
    counts = [e for e in raw.errors if e.code == "count_mismatch"]
    return Finding(0, "t0_length_mismatch", _named(counts[0])) if counts and not found else None


@detector("t0_camera_missing", tier=0, structural="a required camera without frames")
def camera_missing(c: Contract, raw: RawEpisode) -> list[Finding]:
    out = []
    for cam in c.cameras:
        im = raw.images.get(cam.stream)
        if cam.required and (im is None or len(im) == 0):
            why = next((e.message for e in raw.errors if e.field == cam.stream), "no frames")
            out.append(Finding(0, "t0_camera_missing", f"camera {cam.view} ({cam.stream}): {why}"))
    return out


@detector("t0_language_missing", tier=0, reads=("require_language",), structural="no language instruction")
def language_missing(c: Contract, se: SyncedEpisode, th: TierThresholds) -> Finding | None:
    if th.require_language and not se.language:
        return Finding(0, "t0_language_missing", f"no language instruction ({c.language.source})")
    return None


@detector("t0_too_short", tier=0, reads=("min_length_steps",), structural="fewer control steps than needed")
def too_short(se: SyncedEpisode, th: TierThresholds) -> Finding | None:
    n = len(se.grid_ns)
    if n < th.min_length_steps:
        return Finding(0, "t0_too_short", f"{n} control steps", th.min_length_steps, n)
    return None


def _named(e, message: str | None = None) -> str:
    """A reader's message with the file it is about, once (a truncated bag says `cannot open bag: ...`): its
    folder and name, which tell apart releases that name every episode's file alike (ABC-130k's
    episode_<uuid>/episode.mcap)."""
    msg = message if message is not None else e.message
    if not e.file:
        return msg
    p = Path(e.file)
    if str(p) in msg:
        return msg
    name = f"{p.parent.name}/{p.name}" if p.parent.name else p.name
    return msg if name in msg else f"{name}: {msg}"


@detector("t0_length_mismatch", tier=0, structural="state and action streams covering different spans")
def length_mismatch(c: Contract, raw: RawEpisode) -> Finding | None:
    """State and action streams must cover the same span (grid formats: the same number of rows)."""
    spans = {"state": [], "action": []}
    for stream, fr in field_requests(c):
        f = c.field(fr.key.split(".")[0])
        s = raw.streams.get(stream)
        if s is not None and len(s):
            st = s.stamps(getattr(f, "timestamp", "header"))
            spans[f.role].append((len(s), int(st.min()), int(st.max())))
    if not spans["state"] or not spans["action"]:
        return None
    grid = c.source.format in ("hdf5", "lerobot", "zarr", "rlds")
    if grid:
        ns = {n for n, _, _ in spans["state"]}
        na = {n for n, _, _ in spans["action"]}
        if ns != na:
            return Finding(
                0,
                "t0_length_mismatch",
                f"state rows {sorted(ns)} vs action rows {sorted(na)}",
                0,
                float(abs(max(ns) - max(na))),
            )
        return None
    s0, s1 = max(a for _, a, _ in spans["state"]), min(b for _, _, b in spans["state"])
    a0, a1 = max(a for _, a, _ in spans["action"]), min(b for _, _, b in spans["action"])
    miss = max(0, s1 - s0 - max(0, min(s1, a1) - max(s0, a0))) / 1e9
    tol = max(2.0 / c.source.control_hz, 0.05 * (s1 - s0) / 1e9)
    if miss > tol:
        return Finding(
            0, "t0_length_mismatch", f"actions leave {miss:.2f} s of the state span uncovered", tol, miss
        )
    return None


@detector("t0_non_finite", tier=0, structural="no frame with valid values for every mapped field")
def no_finite_frame(se: SyncedEpisode, ce: CanonicalEpisode | None) -> Finding | None:
    n = len(se.grid_ns)
    if ce is not None and n and ce.defect.all():
        return Finding(0, "t0_non_finite", "no frame has valid values for every mapped field", None, float(n))
    return None


READ = Stage("Tier 0, readable", unreadable)  # an unreadable episode has nothing else to judge
TIER0 = Stage(
    "Tier 0, episode",
    zero_stamps,  # before the length it explains: one control step
    field_missing,
    shared_columns,
    count_mismatch,
    camera_missing,
    language_missing,
    too_short,
    length_mismatch,
    no_finite_frame,
)


def tier0(
    c: Contract, raw: RawEpisode, se: SyncedEpisode, ce: CanonicalEpisode | None, th: TierThresholds
) -> list[Finding]:
    ev = Evidence(c, th, raw=raw, se=se, ce=ce)
    return READ(ev) or TIER0(ev)


# --- Tier 1 -------------------------------------------------------------------------------------------------


def _binarize(g: np.ndarray, lo: float = 0.4, hi: float = 0.6) -> np.ndarray:
    """Open/closed with hysteresis; NaN keeps the previous state."""
    out = np.zeros(len(g), dtype=np.int8)
    cur = 1 if (np.isfinite(g[0]) and g[0] >= 0.5) else 0
    for k, v in enumerate(g):  # sequential by nature (hysteresis); episodes are short
        if v > hi:
            cur = 1
        elif v < lo:
            cur = 0
        out[k] = cur
    return out


def gripper_switches(g: np.ndarray) -> np.ndarray:
    """Frames at which the binarized gripper changes state."""
    b = _binarize(g)
    return np.flatnonzero(np.diff(b) != 0) + 1


def chatter_mask(g: np.ndarray, hz: float, max_switch_hz: float, window_s: float) -> tuple[np.ndarray, float]:
    """Gripper chatter: a burst of open/close switches, each within 1/max_switch_hz of the previous one,
    with more than max_switch_hz * window_s switches. Flags the frames from the burst's first switch to
    its last. Returns the mask and the fastest burst's switch rate."""
    ev = gripper_switches(g)
    mask = np.zeros(len(g), dtype=bool)
    if len(ev) < 2:
        return mask, 0.0
    max_gap = hz / max_switch_hz
    need = int(np.floor(max_switch_hz * window_s)) + 1
    worst = 0.0
    groups = np.split(ev, np.flatnonzero(np.diff(ev) > max_gap) + 1)
    for grp in groups:
        if len(grp) >= 2:
            worst = max(worst, (len(grp) - 1) * hz / max(grp[-1] - grp[0], 1))
        if len(grp) >= need:
            mask[grp[0] : grp[-1] + 1] = True
    return mask, worst


@detector(
    "t1_eef_speed",
    "t1_workspace",
    "t1_fk_disagreement",
    tier=1,
    reads={
        "t1_eef_speed": ("eef_speed_max_mps",),
        "t1_workspace": ("workspace_min_m", "workspace_max_m"),
        "t1_fk_disagreement": ("fk_pos_tol_m", "fk_rot_tol_rad"),
    },
)
def tcp_motion(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding | None]:
    """Each arm's TCP: its speed, the workspace box, and the recorded pose against FK of the joints."""
    out: list[Finding | None] = []
    for arm in ("left", "right"):
        ps = lay.slice(f"{arm}.eef_pos")
        if not ce.state_mask[ps].all():
            continue
        p = ce.state[:, ps]
        out += [_tcp_speed(arm, p, c.source.control_hz, th), _outside_workspace(arm, p, th)]
        if arm in ce.fk_eef and arm in ce.recorded_eef:
            out.append(_fk_disagreement(arm, ce, th))
    return out


def _tcp_speed(arm: str, p: np.ndarray, hz: float, th: TierThresholds) -> Finding | None:
    speed = np.r_[0.0, np.linalg.norm(np.diff(p, axis=0), axis=1) * hz]
    m = np.nan_to_num(speed) > th.eef_speed_max_mps
    return per_frame(
        1,
        "t1_eef_speed",
        m,
        f"{arm} TCP faster than {th.eef_speed_max_mps} m/s",
        th.eef_speed_max_mps,
        np.nanmax(speed[m]) if m.any() else None,
    )


def _outside_workspace(arm: str, p: np.ndarray, th: TierThresholds) -> Finding | None:
    lo, hi = np.array(th.workspace_min_m), np.array(th.workspace_max_m)
    outside = np.isfinite(p).all(axis=1) & ((p < lo) | (p > hi)).any(axis=1)
    return per_frame(
        1,
        "t1_workspace",
        outside,
        f"{arm} TCP outside the workspace box",
        f"{th.workspace_min_m}..{th.workspace_max_m}",
    )


def _fk_disagreement(arm: str, ce: CanonicalEpisode, th: TierThresholds) -> Finding | None:
    rec, fk = ce.recorded_eef[arm], ce.fk_eef[arm]
    both = np.isfinite(rec).all(axis=(1, 2)) & np.isfinite(fk).all(axis=(1, 2))
    dpos = np.where(both, np.linalg.norm(np.nan_to_num(rec[:, :3, 3] - fk[:, :3, 3]), axis=1), 0.0)
    drot = np.zeros(ce.num_frames)
    if both.any():
        drot[both] = rotations.rotation_angle(rotations.relative(fk[both, :3, :3], rec[both, :3, :3]))
    m = both & ((dpos > th.fk_pos_tol_m) | (drot > th.fk_rot_tol_rad))
    return per_frame(
        1,
        "t1_fk_disagreement",
        m,
        f"{arm} recorded TCP vs FK(joints): up to {dpos.max() * 1e3:.1f} mm, {np.degrees(drot.max()):.1f} deg",
        f"{th.fk_pos_tol_m} m / {th.fk_rot_tol_rad} rad",
        float(dpos.max()),
    )


@detector("t1_rotation_invalid", tier=1, reads=("rotation_tol",))
def invalid_rotations(ce: CanonicalEpisode, th: TierThresholds) -> list[Finding | None]:
    out = []
    for name, err in ce.rotation_error.items():
        m = err > th.rotation_tol
        out.append(
            per_frame(
                1,
                "t1_rotation_invalid",
                m,
                f"{name}: rotation not orthonormal (det/orthogonality)",
                th.rotation_tol,
                err.max() if m.any() else None,
            )
        )
    return out


@detector("t1_gripper_chatter", tier=1, reads=("gripper_max_switch_hz", "gripper_switch_window_s"))
def gripper_chatter(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout
) -> list[Finding | None]:
    out = []
    for arm in ("left", "right"):
        gs = lay.slice(f"{arm}.gripper")
        if ce.state_mask[gs].all():
            m, rate = chatter_mask(
                ce.state[:, gs.start],
                c.source.control_hz,
                th.gripper_max_switch_hz,
                th.gripper_switch_window_s,
            )
            out.append(
                per_frame(
                    1,
                    "t1_gripper_chatter",
                    m,
                    f"{arm} gripper switches {rate:.1f}/s",
                    th.gripper_max_switch_hz,
                    rate,
                )
            )
    return out


@detector("t1_gripper_range", tier=1)
def gripper_range(c: Contract, ce: CanonicalEpisode) -> list[Finding | None]:
    """Raw gripper values outside the declared closed..open (the contract's own values: nothing to retune)."""
    out = []
    for name, oor in ce.gripper_out_of_range.items():
        if not oor.any():
            continue
        g = c.field(name)
        lo, hi = ce.gripper_raw_range.get(name, (float("nan"), float("nan")))
        a, b = sorted((g.closed, g.open))
        excess = max(a - lo, hi - b, 0.0) / (b - a)
        likely = f", by {excess:.0%} of the range: a likely unit or range error" if excess > 0.2 else ""
        out.append(
            per_frame(
                1,
                "t1_gripper_range",
                oor,
                f"{name}: raw values {lo:.4g}..{hi:.4g}{'' if g.unit == '1' else ' ' + g.unit} leave the declared closed {g.closed:g} / open "
                f"{g.open:g} by more than its tolerance {g.tolerance:g} on {int(oor.sum())} frames{likely}: check its "
                "unit, closed and open (or its tolerance, for a state that overshoots)",
                f"{g.closed:g}..{g.open:g}",
                hi if abs(hi - g.open) > abs(lo - g.closed) else lo,
            )
        )
    return out


def _encoding_text(g, k: int) -> str:
    e = g if k == 0 else g.alternatives[k - 1]  # the field's own encoding, or its k-th alternative
    return f"{e.unit} {e.closed:g}..{e.open:g}"


@detector("t1_gripper_encoding", tier=1, reads=("gripper_encoding_min_coverage",))
def gripper_encoding(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """Which of a gripper key's declared encodings this episode was read in (a warning, for the record),
    or, when its values fit several and span less than half of each, its gripper slot masked."""
    out = []
    for name, (k, fits, cover) in ce.gripper_encoding.items():
        g = c.field(name)
        lo, hi = ce.gripper_raw_range.get(name, (float("nan"), float("nan")))
        if k is not None:
            if k:  # the field's own encoding needs no record
                out.append(
                    Finding(
                        1,
                        "t1_gripper_encoding",
                        f"{name}: raw values {lo:.4g}..{hi:.4g} read as its alternative {_encoding_text(g, k)} "
                        f"(they span {cover[k]:.0%} of it) in this episode",
                        th.gripper_encoding_min_coverage,
                        cover[k],
                        np.zeros(ce.num_frames, dtype=bool),
                    )
                )
            continue
        if sum(fits) < 2:
            continue  # fits none: t1_gripper_range says so
        told = ", ".join(_encoding_text(g, j) for j, ok in enumerate(fits) if ok)
        d = lay.slice(g.target).start
        out.append(
            Finding(
                1,
                "t1_gripper_encoding",
                f"{name}: raw values {lo:.4g}..{hi:.4g} fit several of its encodings ({told}) and span less than "
                f"{th.gripper_encoding_min_coverage:.0%} of any: this episode's unit cannot be told, so its gripper "
                "slot is masked",
                th.gripper_encoding_min_coverage,
                max(c_ for c_, ok in zip(cover, fits, strict=True) if ok),
                np.zeros(ce.num_frames, dtype=bool),
                masked=((g.role, d),),
            )
        )
    return out


TIER1 = Stage(
    "Tier 1, per frame",
    tcp_motion,
    invalid_rotations,
    frozen_findings,  # stale streams and stuck channels, not idle ones
    gripper_chatter,
    gripper_range,
    gripper_encoding,
)


def tier1(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, quanta: dict | None = None
) -> list[Finding]:
    if ce.num_frames == 0:
        return []
    return TIER1(Evidence(c, th, lay, ce=ce, quanta=quanta))


# --- Tier 2 -------------------------------------------------------------------------------------------------


def timing_masks(
    stamps_ns: np.ndarray,
    grid_ns: np.ndarray,
    gap_factor: float,
    jitter_frac: float,
    jitter_window: int = 10,
    jitter_min_count: int = 3,
    gap_min_s: float = 0.0,
    jitter_chance: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Grid points inside a sample interval that is a gap (dt > gap_factor x the stream's median dt, and
    longer than `gap_min_s`, the stream's max age in sync) or jittered (|dt - median| / median > jitter_frac,
    short of a gap) where jitter is sustained: at least `jitter_min_count` jittered intervals among the
    `jitter_window` around it, and more than the stream's own background of jittered intervals puts into
    a window by chance (`background_jitter_count`): a stream irregular throughout is judged against itself.
    Backward steps are Tier 2's
    non-monotonic finding, not jitter. Returns (gap mask, jitter mask, largest dt, worst deviation)."""
    gap = np.zeros(len(grid_ns), dtype=bool)
    jit = np.zeros(len(grid_ns), dtype=bool)
    s = np.asarray(stamps_ns, dtype=np.int64)
    if len(s) < 3:
        return gap, jit, 0.0, 0.0
    dt = np.diff(s).astype(np.float64)
    fwd = dt > 0
    if not fwd.any():
        return gap, jit, 0.0, 0.0
    nominal = quantiles.median(dt[fwd])
    dev = np.where(fwd, np.abs(dt - nominal) / nominal, 0.0)
    is_gap = fwd & (dt > max(gap_factor * nominal, gap_min_s * 1e9))
    is_jit = fwd & ~is_gap & (dev > jitter_frac)
    need = max(jitter_min_count, background_jitter_count(is_jit, jitter_window, jitter_chance))
    # jittered intervals among the window centred on each (np.convolve's "same" would return the window's
    # length, not the stream's, for a stream shorter than the window)
    c = np.r_[0, np.cumsum(is_jit.astype(np.int64))]
    k = np.arange(len(is_jit))
    lo = np.clip(k - jitter_window // 2, 0, len(is_jit))
    hi = np.clip(k - jitter_window // 2 + jitter_window, 0, len(is_jit))
    is_jit &= (c[hi] - c[lo]) >= need
    for mask, sel in ((gap, is_gap), (jit, is_jit)):
        for i in np.flatnonzero(sel):  # grid points strictly inside (s_i, s_i+1)
            mask[np.searchsorted(grid_ns, s[i], "right") : np.searchsorted(grid_ns, s[i + 1], "left")] = True
    worst_dev = float(dev[is_jit].max()) if is_jit.any() else 0.0
    return gap, jit, float(dt[fwd].max() / 1e9), worst_dev


BACKGROUND_MIN_EVENTS = 20  # irregular moments a stream must show throughout for them to be its background


def background_jitter_count(is_jit: np.ndarray, window: int, chance: float) -> int:
    """The fewest jittered intervals in a window of `window` that the stream's own background explains with
    less than `chance` expected windows over the whole stream. Jittered intervals come in runs (a message
    late, the next one catching up: two), so events are counted: each run is one event of the median run
    length, events independent at the stream's own rate. 0 (no background) when chance is 0 or the stream
    shows fewer than BACKGROUND_MIN_EVENTS such moments."""
    n = len(is_jit)
    if chance <= 0 or n == 0 or not is_jit.any():
        return 0
    edges = np.diff(np.r_[0, is_jit.astype(np.int8), 0])
    lengths = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    starts = len(lengths)
    if starts < BACKGROUND_MIN_EVENTS:
        return 0  # a few irregular moments are no background (and a burst must not define its own)
    run = float(np.median(lengths))
    p = starts / n
    tail = 1.0
    for k in range(window + 1):  # P(events >= k), k = 0, 1, ...
        if tail * n < chance:
            return int(np.ceil(k * run))
        tail -= math.comb(window, k) * p**k * (1 - p) ** (window - k)
    return int(np.ceil((window + 1) * run))  # beyond any window: the background explains every count


@dataclass
class _SyncMasks:
    """What sync marked on the grid, over every mapped stream."""

    ambiguous: np.ndarray  # inside a span a backward timestamp jump revisits
    stale: np.ndarray  # no sample within max age
    non_finite: np.ndarray
    backward_jumps: int
    worst_age: float  # the largest p95 sample age of a stream, s


def _sync_masks(se: SyncedEpisode) -> _SyncMasks:
    T = len(se.grid_ns)
    m = _SyncMasks(np.zeros(T, dtype=bool), np.zeros(T, dtype=bool), np.zeros(T, dtype=bool), 0, 0.0)
    for s in se.values.values():
        if s.ambiguous is not None:
            m.ambiguous |= s.ambiguous
            m.stale |= s.stale
            m.non_finite |= s.non_finite
        m.backward_jumps += s.diagnostics.backward_jumps
        m.worst_age = max(m.worst_age, s.diagnostics.p95_age_s or 0.0)
    return m


def _stream_timing(
    c: Contract, se: SyncedEpisode, th: TierThresholds, raw: RawEpisode | None
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Gaps and jitter from each mapped stream's own sample times (header or receive, as the contract says):
    (gap mask, jitter mask, largest dt, worst deviation), as `timing_masks` over all of them."""
    T = len(se.grid_ns)
    dt_gap = np.zeros(T, dtype=bool)
    jitter = np.zeros(T, dtype=bool)
    max_dt, worst_dev = 0.0, 0.0
    if raw is None or not T:
        return dt_gap, jitter, max_dt, worst_dev
    seen = set()
    for stream, fr in field_requests(c):
        f = c.field(fr.key.split(".")[0])
        src = getattr(f, "timestamp", "header")
        rs = raw.streams.get(stream)
        if rs is None or (stream, src) in seen:
            continue
        seen.add((stream, src))
        g, j, mdt, dev = timing_masks(
            rs.stamps(src),
            se.grid_ns,
            th.gap_factor,
            th.jitter_max_frac,
            th.jitter_window,
            th.jitter_min_count,
            getattr(f, "max_age_s", None) or th.stale_max_age_s,
            th.jitter_chance,
        )
        dt_gap |= g
        jitter |= j
        max_dt, worst_dev = max(max_dt, mdt), max(worst_dev, dev)
    return dt_gap, jitter, max_dt, worst_dev


@detector("t2_non_monotonic", tier=2, structural="backward timestamp jumps (the revisited span is ambiguous)")
def backward_jumps(se: SyncedEpisode) -> Finding | None:
    m = _sync_masks(se)
    return per_frame(
        2,
        "t2_non_monotonic",
        m.ambiguous,
        f"{m.backward_jumps} backward timestamp jump(s): revisited span is ambiguous",
    )


@detector(
    "t2_gap",
    "t2_jitter",
    tier=2,
    reads={
        "t2_gap": ("gap_factor", "stale_max_age_s"),
        "t2_jitter": ("jitter_max_frac", "jitter_min_count", "jitter_chance"),
    },
)
def sample_intervals(
    c: Contract, se: SyncedEpisode, th: TierThresholds, raw: RawEpisode | None
) -> list[Finding | None]:
    """Gaps (stale in sync, or a long interval in a stream's own samples), then sustained jitter."""
    m = _sync_masks(se)
    dt_gap, jitter, max_dt, worst_dev = _stream_timing(c, se, th, raw)
    gaps = (m.stale | dt_gap) & ~m.ambiguous
    return [
        per_frame(
            2,
            "t2_gap",
            gaps,
            f"gap: no sample within max age or dt above {th.gap_factor}x nominal and the stream's max age "
            f"(largest dt {max_dt:.3f} s, p95 age {m.worst_age:.3f} s)",
            th.gap_factor,
            max_dt,
        ),
        per_frame(
            2,
            "t2_jitter",
            jitter & ~gaps & ~m.ambiguous,
            f"sample interval deviates up to {worst_dev:.0%} from nominal, sustained (tiers.jitter_max_frac, "
            "jitter_min_count and jitter_chance retune it, tiers.disable: [t2_jitter] turns it off)",
            th.jitter_max_frac,
            worst_dev,
        ),
    ]


@detector("t1_non_finite", tier=1, structural="NaN or inf in a mapped field")
def non_finite_values(se: SyncedEpisode) -> Finding | None:
    m = _sync_masks(se)
    return per_frame(1, "t1_non_finite", m.non_finite & ~m.ambiguous & ~m.stale, "NaN/inf in a mapped field")


@detector("t2_camera_stale", tier=2, reads=("stale_max_age_s",))
def camera_stale(c: Contract, se: SyncedEpisode, th: TierThresholds) -> Finding | None:
    cam_stale = np.zeros(len(se.grid_ns), dtype=bool)
    for cam in c.cameras:
        m = se.cameras.get(cam.view)
        if cam.required and m is not None:
            cam_stale |= ~m.valid
    return per_frame(
        2,
        "t2_camera_stale",
        cam_stale,
        "a required camera has no frame within its max age",
        th.stale_max_age_s,
    )


@detector("t2_unsynced", tier=2, structural="frames a mapped field has no value at, for any other reason")
def unsynced(se: SyncedEpisode, ce: CanonicalEpisode) -> Finding | None:
    """Anything else the canonicaliser could not fill (before a stream's first sample, delay shifts)."""
    m = _sync_masks(se)
    other = ce.defect & ~m.ambiguous & ~m.stale & ~m.non_finite
    return per_frame(2, "t2_unsynced", other, "a mapped field has no value at these frames")


@detector("t2_clock_outlier", tier=2, structural="samples left off the grid as a clock error")
def clock_outliers(se: SyncedEpisode) -> list[Finding]:
    """Said, not silently dropped; no frame flagged."""
    T = len(se.grid_ns)
    return [
        Finding(2, "t2_clock_outlier", e.message, None, None, np.zeros(T, dtype=bool))
        for e in se.errors
        if e.code == "clock_outlier"
    ]


TIER2 = Stage(
    "Tier 2, time",
    backward_jumps,
    sample_intervals,
    non_finite_values,
    camera_stale,
    unsynced,
    clock_outliers,
)


def tier2(
    c: Contract, se: SyncedEpisode, ce: CanonicalEpisode, th: TierThresholds, raw: RawEpisode | None = None
) -> list[Finding]:
    return TIER2(Evidence(c, th, raw=raw, se=se, ce=ce))


# --- segmenting and Tier 3 ----------------------------------------------------------------------------------


def longest_segment(bad: np.ndarray) -> tuple[int, int]:
    """[start, stop) of the longest run without a flagged frame (the earliest on ties); (0, 0) if none."""
    runs = mask_intervals(~np.asarray(bad, dtype=bool))
    if not runs:
        return 0, 0
    a, b = max(runs, key=lambda r: (r[1] - r[0], -r[0]))
    return a, b


def _motion_channels(ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """State channels that show motion, each with its stillness threshold."""
    cols, eps = [], []
    for s in lay.segments:
        m = np.flatnonzero(ce.state_mask[s.slice]) + s.start
        if s.kind in ("joints", "hand", "torso", "head"):
            e = th.stationary_joint_eps_rad
        elif s.kind == "eef_pos":
            e = th.stationary_eef_eps_m
        elif s.kind == "base_pose":
            e = th.stationary_base_eps_m
        elif s.kind in ("lift",):
            e = th.stationary_eef_eps_m
        elif s.kind == "gripper":  # opening and closing is the task (a release is its last step)
            e = th.stationary_gripper_eps
        else:
            continue
        cols.extend(m.tolist())
        eps.extend([e] * len(m))
    return np.asarray(cols, dtype=int), np.asarray(eps)


def _largest_motion(
    x: np.ndarray, eps: np.ndarray, cols: np.ndarray, lay: Layout
) -> tuple[str, float, float]:
    """(channel, its range over the segment, its threshold) for the channel closest to moving."""
    if x.size == 0:
        return "no channel", 0.0, 0.0
    rng = np.nanmax(x, axis=0) - np.nanmin(x, axis=0)
    j = int(np.nanargmax(rng / eps))
    return lay.slot_names()[int(cols[j])], float(rng[j]), float(eps[j])


def stationary_trim(x: np.ndarray, eps: np.ndarray) -> tuple[int, int]:
    """Stationary prefix and suffix lengths. Frames that stay within `eps` of the segment's first frame are
    still; all but the last of them are trimmed, so the retained segment starts at the pose the motion leaves
    from (whose action is the first move). Symmetrically at the end, the first frame of the final rest is
    kept as the pose the motion arrives at."""
    if len(x) == 0 or x.shape[1] == 0:
        return 0, 0
    d0 = (np.abs(x - x[0]) / eps).max(axis=1)
    moved = np.flatnonzero(d0 > 1.0)
    if len(moved) == 0:
        return len(x), 0
    prefix = max(int(moved[0]) - 1, 0)
    d1 = (np.abs(x - x[-1]) / eps).max(axis=1)
    last_moved = int(np.flatnonzero(d1 > 1.0)[-1])
    suffix = max(len(x) - 1 - last_moved - 1, 0)
    return prefix, suffix


def still_fraction(x: np.ndarray, eps: np.ndarray, window: int) -> float:
    """Fraction of frames whose displacement over the next `window` frames stays within eps."""
    if len(x) <= window:
        return 1.0
    disp = (np.abs(x[window:] - x[:-window]) / eps).max(axis=1)
    return float((disp <= 1.0).mean())


@dataclass
class Decision:
    status: str  # retained | rejected
    reason: str | None
    findings: list[Finding] = field(default_factory=list)
    segment: tuple[int, int] = (0, 0)  # longest valid segment, [start, stop) in source frames
    retained: tuple[int, int] = (0, 0)  # after Tier 3 trims
    trim_prefix: int = 0
    trim_suffix: int = 0
    masked: list[tuple[str, int]] = field(default_factory=list)  # (feature, slot) masked for this episode
    pieces: list[Decision] = field(default_factory=list)  # segments: all: the other retained segments

    @property
    def retained_frames(self) -> int:
        return self.retained[1] - self.retained[0]


def _tunable(f: Finding) -> Finding:
    """Every detector's message says how to retune it or switch it off (unless it already does)."""
    if f.code not in DETECTORS or "tiers.disable" in f.message:
        return f
    return replace(f, message=f"{f.message} ({how_to_tune(f.code)})")


def mask_suspect_slots(ce: CanonicalEpisode, findings: list[Finding]) -> list[tuple[str, int]]:
    """Drops the slots findings mask (one suspect channel) from this episode's masks and values, so that
    segmenting, Tier 3 and the written rows see them as unmapped. The profile's masks are not touched."""
    masked = sorted({m for f in findings for m in f.masked})
    if masked:
        ce.state_mask, ce.action_mask = ce.state_mask.copy(), ce.action_mask.copy()
        for feature, d in masked:
            if feature == "state":
                ce.state_mask[d], ce.state[:, d] = False, 0.0
            else:
                ce.action_mask[d], ce.action[:, d] = False, 0.0
    return masked


# after Tier 1-2, on frames whose inputs are otherwise sound (a gap is not a unit error); the scale checks
# first: a unit mistake also moves targets away from their joints (the swap check)
CROSS_CHANNEL = (SCALES, CONSISTENCY, SATURATION)


def frame_findings(
    c: Contract, raw: RawEpisode, se: SyncedEpisode, ce: CanonicalEpisode, lay: Layout
) -> list[Finding]:
    """Tier 1-2 and the cross-channel stages, in judging order, less the detectors the contract disables."""
    th = c.tiers
    quanta = channel_quanta(c, raw, lay)  # each channel's recorded resolution: the scale it is judged on
    t1, t2 = tier1(c, ce, th, lay, quanta), tier2(c, se, ce, th, raw)
    skip = ce.defect.copy()
    for f in t2:
        skip |= f.frames
    ev = Evidence(c, th, lay, raw=raw, se=se, ce=ce, quanta=quanta, skip=skip)
    checks = t1 + t2 + [f for stage in CROSS_CHANNEL for f in stage(ev)]
    return [_tunable(f) for f in checks if f.code not in th.disable]


def decide(
    c: Contract, raw: RawEpisode, se: SyncedEpisode, ce: CanonicalEpisode | None, layout: Layout | None = None
) -> Decision:
    lay = layout or canonical_layout()
    th = c.tiers
    t0 = tier0(c, raw, se, ce, th)
    if any(f.code == "t0_unreadable" for f in t0) or ce is None:
        if not t0:  # no Tier 0 verdict explains the missing canonical values: say what did
            why = next((e.message for e in raw.errors), "no canonical values")
            t0 = [Finding(0, "t0_engine_error", why)]
        return Decision("rejected", t0[0].code, t0)
    # zero-filled streams first, masked at once: left in, the detectors below would misread them
    zero = [_tunable(f) for f in ZERO_FILL(Evidence(c, th, lay, ce=ce)) if f.code not in th.disable]
    mask_suspect_slots(ce, zero)
    flagged = zero + frame_findings(c, raw, se, ce, lay)
    findings = t0 + flagged
    if t0:
        return Decision("rejected", t0[0].code, findings)
    systematic = next((f for f in flagged if f.verdict), None)
    if systematic is not None:  # a contract mistake: no segment of this episode is trustworthy
        return Decision("rejected", systematic.code, findings)
    masked = mask_suspect_slots(ce, flagged)
    bad = ce.defect.copy()
    for f in flagged:
        bad |= f.frames
    if th.segments == "all":
        kept = every_segment(c, ce, th, lay, bad, masked)
        if kept:
            primary = max(kept, key=lambda d: (d.retained_frames, -d.retained[0]))
            primary.findings = findings + primary.findings
            primary.pieces = [d for d in kept if d is not primary]
            return primary
    a, b = longest_segment(bad)
    dec = Decision("retained", None, findings, (a, b), (a, b), masked=masked)
    short = SEGMENTING.first(Evidence(c, th, lay, ce=ce, segment=(a, b)))
    if short is not None:
        return _rejected(dec, _with_main_cause(short, flagged, len(bad)))
    return judge_segment(c, ce, th, lay, dec)


@detector(
    "seg_too_short", tier=0, reads=("min_length_steps",), structural="a longest valid segment too short"
)
def segment_too_short(th: TierThresholds, segment: tuple[int, int]) -> Finding | None:
    a, b = segment
    if b - a < th.min_length_steps:
        return Finding(
            0, "seg_too_short", f"longest valid segment {b - a} frames", th.min_length_steps, float(b - a)
        )
    return None


SEGMENTING = Stage("segmenting", segment_too_short)


def _with_main_cause(short: Finding, flagged: list[Finding], frames: int) -> Finding:
    """A too-short segment names the frame-level finding that cut the most frames (a wrong quaternion order
    flags every frame of t1_fk_disagreement): the reason a summary prints should lead to the fix."""
    cut = [(int(f.frames.sum()), f.code) for f in flagged if f.frames is not None and f.frames.any()]
    if not cut:
        return short
    n, code = max(cut)
    return replace(short, message=f"{short.message}: {code} flags {n} of {frames} frames")


def _rejected(dec: Decision, why: Finding) -> Decision:
    dec.status, dec.reason = "rejected", why.code
    dec.findings.append(why)
    return dec


def every_segment(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, bad: np.ndarray, masked
) -> list[Decision]:
    """`tiers.segments: all`: each run of unflagged frames at least min_length_steps long, judged by Tier 3
    on its own; the retained ones, each to become its own episode (the manifest records its source episode
    and range)."""
    out = []
    for a, b in mask_intervals(~np.asarray(bad, dtype=bool)):
        if b - a >= th.min_length_steps:
            d = judge_segment(c, ce, th, lay, Decision("retained", None, [], (a, b), (a, b), masked=masked))
            if d.status == "retained":
                out.append(d)
    return out


def judge_segment(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, dec: Decision
) -> Decision:
    """Tier 3 on the segment dec.segment: stationary prefix and suffix trimmed, then stationary or
    motionless segments rejected."""
    a, b = dec.segment
    cols, eps = _motion_channels(ce, th, lay)
    pre, suf = stationary_trim(ce.state[a:b][:, cols], eps)
    ev = Evidence(c, th, lay, ce=ce, segment=(a, b), trim=(pre, suf))
    if pre < b - a:  # something moves: the still ends go
        dec.trim_prefix, dec.trim_suffix = pre, suf
        dec.retained = (a + pre, b - suf)
        dec.findings += TRIMS(ev)
    why = TIER3.first(ev)
    return dec if why is None else _rejected(dec, why)


_STILL_EPS = (
    "stationary_eef_eps_m",
    "stationary_joint_eps_rad",
    "stationary_base_eps_m",
    "stationary_gripper_eps",
)


@detector(
    "t3_trim_prefix", "t3_trim_suffix", tier=3, structural="stationary frames trimmed off a segment's ends"
)
def stationary_ends(ce: CanonicalEpisode, segment: tuple[int, int], trim: tuple[int, int]) -> list[Finding]:
    """The still frames before the first motion and after the last, each flagged (all but the pose the
    motion leaves from or arrives at)."""
    (a, b), (pre, suf), n = segment, trim, len(ce.defect)
    out = []
    if pre:
        out.append(
            Finding(
                3,
                "t3_trim_prefix",
                f"{pre} stationary frames trimmed",
                None,
                float(pre),
                _frames(n, a, a + pre),
            )
        )
    if suf:
        out.append(
            Finding(
                3,
                "t3_trim_suffix",
                f"{suf} stationary frames trimmed",
                None,
                float(suf),
                _frames(n, b - suf, b),
            )
        )
    return out


@detector("t3_stationary", tier=3, reads=_STILL_EPS, structural="a segment in which nothing moves")
def motionless(
    ce: CanonicalEpisode, th: TierThresholds, lay: Layout, segment: tuple[int, int], trim: tuple[int, int]
) -> Finding | None:
    """No channel moves beyond its stillness threshold: the trim would take every frame."""
    (a, b), (pre, _) = segment, trim
    if pre < b - a:
        return None
    cols, eps = _motion_channels(ce, th, lay)
    name, moved, eps_j = _largest_motion(ce.state[a:b][:, cols], eps, cols, lay)
    return Finding(
        3,
        "t3_stationary",
        f"no motion beyond the stillness thresholds: the most, {name}, moves {moved:.3g} (threshold {eps_j:g})",
        eps_j,
        moved,
    )


def _retained(segment: tuple[int, int], trim: tuple[int, int]) -> tuple[int, int]:
    return segment[0] + trim[0], segment[1] - trim[1]


@detector(
    "t3_too_short_after_trim",
    tier=3,
    reads=("min_length_steps",),
    structural="a segment too short once trimmed",
)
def too_short_after_trim(
    th: TierThresholds, segment: tuple[int, int], trim: tuple[int, int]
) -> Finding | None:
    ra, rb = _retained(segment, trim)
    if rb - ra < th.min_length_steps:
        return Finding(
            3,
            "t3_too_short_after_trim",
            f"{rb - ra} frames after trimming",
            th.min_length_steps,
            float(rb - ra),
        )
    return None


@detector(
    "t3_stationary",
    tier=3,
    reads=("stationary_window_s", "stationary_max_fraction"),
    structural="a segment still over most of its windows",
)
def mostly_still(
    c: Contract,
    ce: CanonicalEpisode,
    th: TierThresholds,
    lay: Layout,
    segment: tuple[int, int],
    trim: tuple[int, int],
) -> Finding | None:
    ra, rb = _retained(segment, trim)
    cols, eps = _motion_channels(ce, th, lay)
    xs = ce.state[ra:rb][:, cols]
    frac = still_fraction(xs, eps, max(1, int(round(th.stationary_window_s * c.source.control_hz))))
    if frac <= th.stationary_max_fraction:
        return None
    return Finding(
        3,
        "t3_stationary",
        f"{frac:.0%} of frames are still over {th.stationary_window_s} s windows (limit "
        f"{th.stationary_max_fraction:.0%})",
        th.stationary_max_fraction,
        frac,
    )


@detector(
    "t3_negligible_motion",
    tier=3,
    reads=("min_total_displacement_m",),
    structural="TCPs and base barely moving",
)
def negligible_motion(
    ce: CanonicalEpisode, th: TierThresholds, lay: Layout, segment: tuple[int, int], trim: tuple[int, int]
) -> Finding | None:
    ra, rb = _retained(segment, trim)
    disp = _total_displacement(ce, ra, rb, lay)
    if disp < th.min_total_displacement_m:
        return Finding(
            3, "t3_negligible_motion", f"EEF/base travel {disp:.4f} m", th.min_total_displacement_m, disp
        )
    return None


TRIMS = Stage("Tier 3, stationary ends", stationary_ends)
TIER3 = Stage("Tier 3, motion", motionless, too_short_after_trim, mostly_still, negligible_motion)
# judged elsewhere, listed with the others (`dataengine contract detectors`)
ELSEWHERE = Stage(
    "elsewhere",
    declared(
        "t0_camera_black",
        "t0_camera_frozen",
        "t0_camera_stereo_pair",
        tier=0,
        where="dataengine/passes/episode_writer.py",
    ),
    declared(
        "t3_keyframe_start",
        tier=3,
        where="dataengine/episode/keyframes.py",
        reads=("keyframe_shift_max_frames",),
    ),
    declared(
        "t0_engine_error",
        tier=0,
        where="decide and pipeline.failed_outcome",
        structural="an episode the engine itself failed on (its error says why)",
    ),
)
# every stage, in judging order
STAGES = (READ, TIER0, ZERO_FILL, TIER1, TIER2, *CROSS_CHANNEL, SEGMENTING, TRIMS, TIER3, ELSEWHERE)


def _frames(n: int, a: int, b: int) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[a:b] = True
    return m


def _total_displacement(ce: CanonicalEpisode, a: int, b: int, lay: Layout) -> float:
    """Largest path length of any TCP or of the base over the segment; joint-only sources use the joint
    path in radians (a joint-space trajectory still moves the robot)."""
    best = 0.0
    for name in ("left.eef_pos", "right.eef_pos"):
        sl = lay.slice(name)
        if ce.state_mask[sl].all():
            best = max(best, float(np.nansum(np.linalg.norm(np.diff(ce.state[a:b, sl], axis=0), axis=1))))
    sl = lay.slice("body.base_pose")
    if ce.state_mask[sl].all():
        xy = ce.state[a:b, sl][:, :2]
        best = max(best, float(np.nansum(np.linalg.norm(np.diff(xy, axis=0), axis=1))))
    if best == 0.0:
        for name in ("left.joints", "right.joints"):
            sl = lay.slice(name)
            m = ce.state_mask[sl]
            if m.any():
                q = ce.state[a:b, sl][:, m]
                best = max(best, float(np.nansum(np.abs(np.diff(q, axis=0)).max(axis=1))))
    return best
