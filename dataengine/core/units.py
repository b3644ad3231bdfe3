"""Unit conversion to SI by declared unit name.

A contract names a unit per field; the engine converts to the SI unit of the canonical slot. A unit this
table does not know, or one of the wrong dimension for its slot (mm for a joint angle), is a contract error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dataengine.base.errors import UnitError


@dataclass(frozen=True)
class Unit:
    name: str
    dimension: str  # angle, length, linear_velocity, angular_velocity, time, dimensionless, raw
    scale: float  # SI value = raw * scale
    si: str


_DEG = np.pi / 180.0
UNITS: dict[str, Unit] = {
    u.name: u
    for u in [
        Unit("rad", "angle", 1.0, "rad"),
        Unit("deg", "angle", _DEG, "rad"),
        Unit("m", "length", 1.0, "m"),
        Unit("cm", "length", 1e-2, "m"),
        Unit("mm", "length", 1e-3, "m"),
        Unit("m/s", "linear_velocity", 1.0, "m/s"),
        Unit("cm/s", "linear_velocity", 1e-2, "m/s"),
        Unit("mm/s", "linear_velocity", 1e-3, "m/s"),
        Unit("rad/s", "angular_velocity", 1.0, "rad/s"),
        Unit("deg/s", "angular_velocity", _DEG, "rad/s"),
        Unit("s", "time", 1.0, "s"),
        Unit("ms", "time", 1e-3, "s"),
        Unit("us", "time", 1e-6, "s"),
        Unit("ns", "time", 1e-9, "s"),
        Unit("1", "dimensionless", 1.0, "1"),
        Unit("percent", "dimensionless", 1e-2, "1"),
        # Device counts (e.g. a gripper's 0..1000 ticks): only meaningful with a declared range.
        Unit("count", "raw", 1.0, "count"),
    ]
}

# Which physical dimensions may fill each canonical segment kind. Joints may be revolute or prismatic.
KIND_DIMENSIONS: dict[str, frozenset[str]] = {
    "joints": frozenset({"angle", "length"}),
    "hand": frozenset({"angle", "length", "dimensionless"}),  # dexterous hands often report 0..1 closure
    "torso": frozenset({"angle", "length"}),
    "head": frozenset({"angle"}),
    "lift": frozenset({"length"}),
    "eef_pos": frozenset({"length"}),
    "base_pose": frozenset({"length", "angle"}),
    "base_vel": frozenset({"linear_velocity", "angular_velocity"}),
    # A gripper is normalised from its declared closed/open values, so any unit works.
    "gripper": frozenset({"angle", "length", "dimensionless", "raw"}),
    "aux": frozenset(
        {"angle", "length", "linear_velocity", "angular_velocity", "dimensionless", "raw", "time"}
    ),
    "eef_rot6d": frozenset({"dimensionless"}),
}


def get_unit(name: str) -> Unit:
    try:
        return UNITS[name]
    except KeyError:
        raise UnitError(f"unknown unit {name!r}; known: {', '.join(UNITS)}") from None


def check_dimension(name: str, allowed: frozenset[str] | set[str]) -> Unit:
    u = get_unit(name)
    if u.dimension not in allowed:
        article = "an" if u.dimension[:1] in "aeiou" else "a"
        raise UnitError(
            f"unit {name!r} is {article} {u.dimension}, expected one of: {', '.join(sorted(allowed))}"
        )
    return u


def to_si(values, unit: str) -> np.ndarray:
    """Convert `values` in `unit` to float64 SI."""
    return np.asarray(values, dtype=np.float64) * get_unit(unit).scale


def from_si(values, unit: str) -> np.ndarray:
    """Inverse of to_si (used by the synthetic sources to write non-SI data)."""
    return np.asarray(values, dtype=np.float64) / get_unit(unit).scale
