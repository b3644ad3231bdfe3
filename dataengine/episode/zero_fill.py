"""t1_zero_filled: a whole joints field exactly 0.0 on every frame while the robot moves.

Real encoders never read exact zeros on every joint of an arm; an exporter that fills a missing stream with
zeros does (ABC-130k's `export_mcap.py` appends `np.zeros` for a missing topic). Left in, the zeros pass for a
robot at rest in its zero pose: FK makes a TCP of them, and the detectors after this one misread them (a
joint target "following another arm's joint" is a contract mistake that refuses the whole dataset). So the
field's slots, and the TCP computed from it by FK, are masked for the episode before any other detector
judges it; the episode keeps its other parts. Judged first, on the canonical values.
"""

from __future__ import annotations

import numpy as np

from dataengine.contract.model import Contract, FkPoseField, JointsField
from dataengine.contract.thresholds import TierThresholds
from dataengine.core.layout import Layout
from dataengine.episode.canonicalize import CanonicalEpisode, joint_slots
from dataengine.episode.detectors import Stage, detector
from dataengine.episode.findings import Finding

HINT = "tiers.disable: [t1_zero_filled] turns this check off"


def _values(ce: CanonicalEpisode, f: JointsField, lay: Layout) -> np.ndarray:
    return (ce.state if f.role == "state" else ce.action)[:, joint_slots(lay, f)]


def _all_zero(x: np.ndarray) -> bool:
    fin = np.isfinite(x)
    return bool(fin.any()) and bool((x[fin] == 0.0).all())


def _span(x: np.ndarray) -> float:
    """The widest range one joint of the field covers (its finite values)."""
    spans = [float(np.ptp(col[np.isfinite(col)])) for col in x.T if np.isfinite(col).any()]
    return max(spans, default=0.0)


def _masked_slots(c: Contract, f: JointsField, lay: Layout) -> tuple[tuple[str, int], ...]:
    """The field's own slots, and for a state field the TCP slots FK computes from it."""
    sl = joint_slots(lay, f)
    out = [(f.role, d) for d in range(sl.start, sl.stop)]
    if f.role == "state":
        for p in c.fields:
            if isinstance(p, FkPoseField) and p.joints == f.name:
                arm = p.target.split(".")[0]
                for seg in (f"{arm}.eef_pos", f"{arm}.eef_rot6d"):
                    s = lay.slice(seg)
                    out += [("state", d) for d in range(s.start, s.stop)]
    return tuple(out)


@detector("t1_zero_filled", tier=1, reads=("stationary_joint_eps_rad",))
def zero_filled(c: Contract, ce: CanonicalEpisode, th: TierThresholds, lay: Layout) -> list[Finding]:
    """One masking warning per joints field of two or more joints that is exactly 0 throughout while
    another joints field moves (a still robot, every field at 0, is left to Tier 3)."""
    fields = [f for f in c.fields if isinstance(f, JointsField) and f.width >= 2]
    if ce.num_frames < 2 or not fields:
        return []
    values = {f.name: _values(ce, f, lay) for f in fields}
    zero = [f for f in fields if _all_zero(values[f.name])]
    out = []
    for f in zero:
        movers = [
            (g.name, _span(values[g.name]))
            for g in fields
            if g.name != f.name and not _all_zero(values[g.name]) and np.isfinite(values[g.name]).any()
        ]
        moving = [m for m in movers if m[1] > th.stationary_joint_eps_rad]
        if not moving:
            continue
        name, span = max(moving, key=lambda m: m[1])
        out.append(
            Finding(
                1,
                "t1_zero_filled",
                f"{f.name}: all {f.width} joints read exactly 0 on every frame while {name} moves "
                f"{span:.3g}: a missing stream filled with zeros (an exporter's fill, not a robot at rest); "
                f"its slots{' and the TCP from it' if f.role == 'state' else ''} are masked for this episode "
                f"({HINT})",
                0.0,
                span,
                np.zeros(ce.num_frames, dtype=bool),
                masked=_masked_slots(c, f, lay),
            )
        )
    return out


ZERO_FILL = Stage("zero-filled streams", zero_filled)
