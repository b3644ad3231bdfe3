"""Joints declared in degrees or radians whose recorded values clip at a round bound.

LeRobot's normalised motors (-100..100, 0..100), a controller's -1..1 and a 12-bit encoder's 0..4095 all
sit at exactly their bound on many samples when a joint reaches its stop. Physical angles do not: a clip at
exactly 100 on many samples says the unit is not degrees, however plausible 100 degrees looks. Each
episode gets a warning (no frame flagged), and the plan says it once, so that the contract gets a
calibration rather than a unit.
"""

from __future__ import annotations

import json

import numpy as np

from adapters.ranges import column_ranges, saturated_columns
from adapters.types import RawEpisode
from dataengine.base.errors import UnitError
from dataengine.contract.model import Contract, JointsField
from dataengine.core.units import get_unit
from dataengine.episode.canonicalize import CanonicalEpisode
from dataengine.episode.detectors import Stage, detector
from dataengine.episode.findings import Finding

CODE = "t1_saturated"


@detector(CODE, tier=1)
def saturation_warnings(c: Contract, raw: RawEpisode, ce: CanonicalEpisode) -> list[Finding]:
    """One warning per joints field in an angle or length unit with a column at a round bound (a warning:
    the round bounds are the data's, nothing to retune)."""
    T = ce.num_frames
    out = []
    for f in c.fields:
        if not isinstance(f, JointsField) or f.calibration is not None:  # a calibration states the scale
            continue
        try:
            if get_unit(f.unit).dimension not in ("angle", "length"):
                continue
        except UnitError:
            continue
        s = raw.streams.get(f.stream)
        vals = s.values.get(f.name) if s is not None else None
        if vals is None or len(vals) == 0:
            continue
        r = column_ranges(vals)
        hit = saturated_columns(r)
        if not hit:
            continue
        k = min(hit)
        names = f.select.names
        label = names[k] if names and k < len(names) else f"{f.target}.{f.offset + k}"  # its slot
        more = f" (and {len(hit) - 1} more)" if len(hit) > 1 else ""
        share = max((r["at_min"][j] + r["at_max"][j]) / r["rows"] for j in hit)
        out.append(
            Finding(
                1,
                CODE,
                f"{label}{more} of {f.name} (declared {f.unit}) {hit[k]}: normalised units or raw counts, "
                f"not {f.unit}? a contract must state a calibration to the joints' physical range",
                None,
                float(share),
                np.zeros(T, dtype=bool),
            )
        )
    return out


SATURATION = Stage("Tier 1, warnings", saturation_warnings)


class SaturationNote:
    """The plan's one line on the episodes with a saturation warning."""

    def __init__(self) -> None:
        self.episodes = self.hits = 0
        self.example: str | None = None

    def add(self, row: dict) -> None:
        self.episodes += 1
        found = [f for f in json.loads(row.get("findings") or "[]") if f["code"] == CODE]
        if found:
            self.hits += 1
            self.example = self.example or f"{row['episode_key']}: {found[0]['message']}"

    def notes(self) -> list[str]:
        if not self.hits:
            return []
        return [f"{CODE} in {self.hits} of {self.episodes} episodes, e.g. {self.example}"]
