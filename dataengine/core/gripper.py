"""Gripper normalisation: any declared range and direction to the canonical opening fraction.

A contract declares the raw value at which the gripper is closed and the one at which it is open; either
may be the larger (an "inverted" gripper). Canonical: 0 = closed, 1 = open.
"""

from __future__ import annotations

import numpy as np


def normalize_gripper(
    values, closed: float, open: float, tolerance: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """Return (fraction in [0, 1], out_of_range mask).

    Values beyond the declared range by more than `tolerance` (as a fraction of the range) are flagged,
    not silently accepted; all values are clipped into [0, 1] so a small overshoot stays usable.
    NaN stays NaN (it is a defect upstream, never a filled value).
    """
    if closed == open:
        raise ValueError("gripper `closed` and `open` values must differ")
    v = np.asarray(values, dtype=np.float64)
    frac = (v - closed) / (open - closed)
    with np.errstate(invalid="ignore"):
        out_of_range = (frac < -tolerance) | (frac > 1.0 + tolerance)
    return np.clip(frac, 0.0, 1.0), out_of_range


def denormalize_gripper(frac, closed: float, open: float) -> np.ndarray:
    """Inverse map, used by the synthetic sources to write raw gripper values."""
    return closed + np.asarray(frac, dtype=np.float64) * (open - closed)
