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


def pick_encoding(
    values, encodings: list[tuple[float, float]], tolerance: float = 0.02, min_coverage: float = 0.5
) -> tuple[int | None, list[bool], list[float]]:
    """Which (closed, open) range one episode's raw values were recorded in, for a key whose encoding
    changes between episodes: among the ranges the values fit (within `tolerance` of the range), the one
    they span the largest fraction of. Returns (its index, or None when the episode cannot be told: no range
    fits, or several fit and none is spanned by `min_coverage`), which ranges fit, and the fraction of each
    range the values span."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not len(v):
        return None, [False] * len(encodings), [0.0] * len(encodings)
    lo, hi = float(v.min()), float(v.max())
    fits, cover = [], []
    for closed, open_ in encodings:
        a, b = sorted((closed, open_))
        slack = tolerance * (b - a)
        fits.append(lo >= a - slack and hi <= b + slack)
        cover.append(min(1.0, (hi - lo) / (b - a)))
    fitting = [k for k, ok in enumerate(fits) if ok]
    if not fitting:
        return None, fits, cover
    best = max(fitting, key=lambda k: cover[k])
    if len(fitting) > 1 and cover[best] < min_coverage:
        return None, fits, cover
    return best, fits, cover
