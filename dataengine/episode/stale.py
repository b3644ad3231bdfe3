"""Stale streams and stuck channels, told apart from idle ones (Tier 1).

A channel that holds still while others move is not a defect: an unused arm, a finger that does not take
part, a wrist that holds by design. What is a defect:
- a **stale stream**: every channel of one stream bit-identical for longer than `frozen_max_s` while it
  keeps being received and the robot moves elsewhere (or moves before and after): a driver repeating its
  last message. Encoders with counts hold exact values when still, so for such a stream a hold is stale
  only when its own commands move meanwhile;
- a **stuck channel**: one channel holding while its own velocity says it moves, or (continuous-valued
  channels, which never hold exactly) while its own command moves;
- a **stale command**: an action channel constant for the whole episode while its own joint moves beyond
  its stillness threshold. A constant command over a joint that does not move either is idle.

Where one channel is suspect for most of an episode, its slot is masked for that episode (recorded in the
manifest) instead of cutting or dropping the episode; a whole command stream that never changes while its
joints move rejects the episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dataengine.contract.model import Contract, JointsField
from dataengine.contract.thresholds import TierThresholds
from dataengine.core.layout import Layout
from dataengine.episode.canonicalize import CanonicalEpisode
from dataengine.episode.detectors import detector
from dataengine.episode.findings import Finding, mask_intervals
from dataengine.episode.slots import label, slot_sources

MOVING_KINDS = ("joints", "hand", "torso", "head", "lift", "eef_pos")  # bases rest, grippers snap


def still_eps(kind: str, th: TierThresholds) -> float:
    """A channel's stillness threshold by kind (Tier 3's): motion smaller than this is holding still."""
    if kind in ("eef_pos", "lift"):
        return th.stationary_eef_eps_m
    return th.stationary_joint_eps_rad


def resolution(col: np.ndarray) -> float:
    """The quantum of a channel: the smallest step between its distinct values when every step between them
    is a whole multiple of it (an encoder's counts), else 0 (continuous values)."""
    u = np.unique(col[np.isfinite(col)])
    if len(u) < 3:
        return 0.0
    steps = np.diff(u)
    q = float(steps.min())
    if q <= 0:
        return 0.0
    m = steps / q
    return q if bool((np.abs(m - np.round(m)) < 0.05).all()) else 0.0


def channel_quanta(c: Contract, raw, lay: Layout) -> dict[tuple[str, int], float]:
    """(feature, slot) -> the quantum of the values as recorded, in SI units (`resolution` of the raw samples:
    values resampled onto the control grid lie between counts), and ("velocity", slot) for recorded joint
    velocities. Slots of fields the reader did not deliver are absent."""
    from dataengine.core.units import get_unit

    out: dict[tuple[str, int], float] = {}
    for f in c.fields:
        if not isinstance(f, JointsField):
            continue
        rs = raw.streams.get(f.stream) if raw is not None else None
        first = lay.segment(f.target).start + f.offset
        parts = [(f.role, f.name, f.unit, rs)]
        if f.velocity is not None:
            vs = raw.streams.get(f.velocity.stream or f.stream) if raw is not None else None
            parts.append(("velocity", f"{f.name}.velocity", f.velocity.unit, vs))
        for feature, key, unit, stream in parts:
            v = stream.values.get(key) if stream is not None else None
            if v is None or v.ndim != 2:
                continue
            scale = abs(get_unit(unit).scale)
            for k in range(min(v.shape[1], f.width)):
                out[(feature, first + k)] = resolution(v[:, k]) * scale
    return out


def moves(col: np.ndarray, eps: float, quantum: float) -> bool:
    """The channel moves beyond its stillness threshold and beyond a count's flicker."""
    fin = col[np.isfinite(col)]
    return len(fin) > 1 and float(fin.max() - fin.min()) > max(eps, 3 * quantum)


def _kind(lay: Layout, d: int) -> str:
    return next(s.kind for s in lay.segments if s.start <= d < s.stop)


def _moving_dims(lay: Layout, mask: np.ndarray) -> list[int]:
    return [d for s in lay.segments if s.kind in MOVING_KINDS for d in range(s.start, s.stop) if mask[d]]


def _holds(x: np.ndarray, tol: float) -> np.ndarray:
    """same[k]: frame k repeats frame k-1 in every column (within tol), both finite."""
    fin = np.isfinite(x).all(axis=1)
    same = np.zeros(len(x), dtype=bool)
    same[1:] = (np.abs(np.diff(x, axis=0)) <= tol).all(axis=1) & fin[1:] & fin[:-1]
    return same


def _runs(same: np.ndarray, min_frames: int) -> list[tuple[int, int]]:
    """[start, stop) of the frames of each hold longer than min_frames (a run includes the frame it repeats)."""
    return [(a - 1, b) for a, b in mask_intervals(same) if b - (a - 1) > min_frames]


def _velocity_travel(
    c: Contract, ce: CanonicalEpisode, lay: Layout, d: int, a: int, b: int, quantum: float | None
) -> float:
    """|signed integral| of slot d's recorded velocity over [a, b), beyond what a bias of 3 of the velocity's
    own counts adds up to: a count's flicker cancels and a count of bias is noise, motion is neither."""
    hz = c.source.control_hz
    for f in c.fields_by_role("state"):
        v = ce.joint_velocity.get(f.name) if isinstance(f, JointsField) else None
        if v is None:
            continue
        seg = lay.segment(f.target)
        k = d - (seg.start + f.offset)
        if 0 <= k < f.width:
            noise = 3 * (resolution(v[:, k]) if quantum is None else quantum) * (b - a) / hz
            return max(float(abs(np.nansum(v[a:b, k])) / hz) - noise, 0.0)
    return 0.0


@dataclass(frozen=True)
class _Judged:
    """The moving state channels of one episode, each on its own scale, and how long a hold may last."""

    dims: list[int]  # slots of moving kinds the state maps
    quantum: dict[int, float]  # slot -> its recorded resolution
    eps: dict[int, float]  # slot -> motion smaller than this is holding still
    min_frames: int  # holds longer than frozen_max_s
    hint: str  # how a message says to retune or switch it off


def _judged(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, quanta: dict) -> _Judged:
    dims = _moving_dims(lay, ce.state_mask)
    q = {d: quanta.get(("state", d), resolution(ce.state[:, d])) for d in dims}
    return _Judged(
        dims,
        q,
        {d: max(still_eps(_kind(lay, d), th), 3 * q[d]) for d in dims},
        int(round(th.frozen_max_s * c.source.control_hz)),
        f"tiers.frozen_max_s (now {th.frozen_max_s} s) retunes it, tiers.disable: [t1_frozen] turns it off",
    )


def _command_moves(c: Contract, ce: CanonicalEpisode, th: TierThresholds, d: int, eps: float, a: int, b: int):
    """Slot d's own command moves beyond eps inside the hold [a, b): a command leads (or trails) its joint
    by a few frames, so the hold's inside is judged."""
    lag = th.action_lag_frames
    return (
        c.control.action_source == "stream"
        and ce.action_mask[d]
        and np.ptp(_finite(ce.action[a + lag : max(b - lag, a + lag + 1), d])) > eps
    )


@detector("t1_frozen", tier=1, reads=("frozen_max_s", "frozen_quantum"))
def frozen_findings(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, quanta: dict | None = None
) -> list[Finding]:
    """t1_frozen: frames of stale streams and of stuck channels; a channel stuck for most of the episode is
    masked instead (a warning with `masked`)."""
    if ce.num_frames < 3 or not _moving_dims(lay, ce.state_mask):
        return []
    quanta = quanta or {}
    ch = _judged(c, ce, th, lay, quanta)
    return _stale_streams(c, ce, th, lay, ch) + _stuck_channels(c, ce, th, lay, ch, quanta)


def _stale_streams(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, ch: _Judged
) -> list[Finding]:
    """Every channel of one stream holding while its commands move, the robot moves elsewhere, or it moved
    before and after: one finding over all such holds, named by the longest."""
    hz, st = c.source.control_hz, ce.state
    names, sources = lay.slot_names(), slot_sources(c, lay, "state")
    stale = np.zeros(ce.num_frames, dtype=bool)
    worst = None  # (frames, message)
    by_stream: dict[str, list[int]] = {}
    for d in ch.dims:
        by_stream.setdefault(sources[d].stream if d in sources else names[d], []).append(d)
    for stream, g in by_stream.items():
        same = _holds(st[:, g], th.frozen_tol)
        if same[1:].all():
            continue  # never changes: unused or still, Tier 3's to judge
        counted = all(ch.quantum[d] >= th.frozen_quantum for d in g if moves(st[:, d], ch.eps[d], 0.0))
        others = [d for d in ch.dims if d not in g]
        for a, b in _runs(same, ch.min_frames):
            ordered = any(_command_moves(c, ce, th, d, ch.eps[d], a, b) for d in g)
            if counted and not ordered:
                continue  # counts hold exactly when still
            elsewhere = any(np.ptp(_finite(st[a:b, d])) > ch.eps[d] for d in others)
            inside = not same[1 : a + 1].all() and not same[b:].all()  # it moved before and after
            if ordered or elsewhere or inside:
                stale[a:b] = True
                if worst is None or b - a > worst[0]:
                    worst = (
                        b - a,
                        f"every channel of {stream} holds one value for {(b - a) / hz:.2f} s (frames {a}..{b}) "
                        f"while {'its commands move' if ordered else 'the robot moves'}: a stale stream "
                        f"(limit {th.frozen_max_s} s; {ch.hint})",
                    )
    if worst is None:
        return []
    return [Finding(1, "t1_frozen", worst[1], th.frozen_max_s, worst[0] / hz, stale)]


def _stuck_runs(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, ch: _Judged, d: int, quanta: dict
) -> list[tuple[int, int, str]]:
    """Slot d's holds while its own velocity says it moves, or (continuous values) its own command moves."""
    runs = []
    for a, b in _runs(_holds(ce.state[:, d : d + 1], th.frozen_tol), ch.min_frames):
        travel = _velocity_travel(c, ce, lay, d, a, b, quanta.get(("velocity", d)))
        if travel > ch.eps[d]:
            runs.append((a, b, f"its velocity integrates to {travel:.3g}"))
        elif ch.quantum[d] < th.frozen_quantum and _command_moves(c, ce, th, d, ch.eps[d], a, b):
            lag = th.action_lag_frames
            runs.append((a, b, f"its command moves {np.ptp(_finite(ce.action[a + lag : b - lag, d])):.3g}"))
    return runs


def _stuck_channels(
    c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout, ch: _Judged, quanta: dict
) -> list[Finding]:
    """One finding per channel stuck for most of the episode (its slot masked), then one over the others'
    stuck frames, named by the longest hold."""
    T, hz = ce.num_frames, c.source.control_hz
    names, sources = lay.slot_names(), slot_sources(c, lay, "state")
    commands = c.control.action_source == "stream"
    out: list[Finding] = []
    stuck = np.zeros(T, dtype=bool)
    worst = None
    for d in ch.dims:
        runs = _stuck_runs(c, ce, th, lay, ch, d, quanta)
        if not runs:
            continue
        held = sum(b - a for a, b, _ in runs)
        a, b, why = max(runs, key=lambda r: r[1] - r[0])
        what = f"{label(sources, d, names)} holds one value for {(b - a) / hz:.2f} s while {why}: a stuck encoder"
        if held > T / 2:  # suspect for most of the episode: mask the slot, keep the episode
            out.append(
                Finding(
                    1,
                    "t1_frozen",
                    f"{what}; the slot is masked in the state for this episode ({ch.hint})",
                    th.frozen_max_s,
                    held / hz,
                    np.zeros(T, dtype=bool),
                    masked=(("state", d),) + ((("action", d),) if not commands and ce.action_mask[d] else ()),
                )
            )
            continue
        for a, b, _ in runs:
            stuck[a:b] = True
        if worst is None or b - a > worst[0]:
            worst = (b - a, f"{what} (limit {th.frozen_max_s} s; {ch.hint})")
    if worst is not None:
        out.append(Finding(1, "t1_frozen", worst[1], th.frozen_max_s, worst[0] / hz, stuck))
    return out


def _finite(x: np.ndarray) -> np.ndarray:
    x = x[np.isfinite(x)]
    return x if len(x) else np.zeros(1)


@detector("t1_action_frozen", tier=1, reads=("stationary_joint_eps_rad", "stationary_eef_eps_m"))
def frozen_actions(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """t1_action_frozen: action channels constant for the whole episode while their own joint moves. The
    whole command stream so is stale (a verdict); some of its channels only are masked for the episode."""
    if c.control.action_source != "stream" or ce.num_frames < 3:
        return []
    T = ce.num_frames
    names = lay.slot_names()
    sources = slot_sources(c, lay, "action")
    dims = _moving_dims(lay, ce.state_mask & ce.action_mask)
    hint = "tiers.disable: [t1_action_frozen] turns this check off"
    by_field: dict[str, list[int]] = {}
    for d in _moving_dims(lay, ce.action_mask):
        by_field.setdefault(sources[d].field if d in sources else names[d], []).append(d)
    out = []
    for fname, g in by_field.items():
        a = ce.action[:, g]
        fin = np.isfinite(a).all(axis=0)
        constant = [d for d, ok, col in zip(g, fin, a.T, strict=True) if ok and np.ptp(col) == 0]
        suspect = []
        for d in constant:
            if d not in dims:
                continue
            s = ce.state[:, d]
            # the resolution of the values as written (not as recorded): what the validator can see too
            eps = max(still_eps(_kind(lay, d), th), 3 * resolution(s))
            if moves(s, eps, 0.0):
                suspect.append((d, float(np.nanmax(s) - np.nanmin(s))))
        if not suspect:
            continue  # constant over idle joints: nothing to learn, nothing wrong
        d, span = max(suspect, key=lambda x: x[1])
        what = (
            f"{label(sources, d, names)}: the action holds {ce.action[0, d]:.4g} for the whole episode while "
            f"its own joint spans {span:.3g}"
        )
        if len(constant) == len(g):
            out.append(
                Finding(
                    1,
                    "t1_action_frozen",
                    f"{what}, and no channel of {fname} ever changes: a stale command stream ({hint})",
                    0.0,
                    span,
                    np.ones(T, dtype=bool),
                    verdict=True,
                )
            )
        else:
            out.append(
                Finding(
                    1,
                    "t1_action_frozen",
                    f"{what}: a stuck command channel; {len(suspect)} slot(s) of {fname} are masked in the "
                    f"action for this episode ({hint})",
                    0.0,
                    span,
                    np.zeros(T, dtype=bool),
                    masked=tuple(("action", d) for d, _ in suspect),
                )
            )
    return out
