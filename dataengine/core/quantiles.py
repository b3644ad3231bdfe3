"""Percentile and median of a 1-D array without NaN, and the NaN-ignoring median of each column, equal to
NumPy's (`np.percentile`'s default linear method, `np.median`, `np.nanmedian(axis=0)`) bit for bit, at a
tenth of the cost.

NumPy's generic quantile machinery costs 40-130 us per call whatever the array's size; pass 1 calls it
dozens of times per episode on arrays of a few hundred values (stream periods, as-of ages, stamp spans),
where one `np.partition` is 5-10 us. tests/test_quantiles.py checks equality against NumPy.
"""

from __future__ import annotations

import numpy as np


def percentile(a: np.ndarray, q: float) -> float:
    """np.percentile(a, q) for a non-empty 1-D array without NaN (integer or float)."""
    a = np.asarray(a)
    n = a.size
    if n == 0:
        raise ValueError("percentile of an empty array")
    if not 0 <= q <= 100:
        raise ValueError(f"percentile {q} is outside [0, 100]")
    v = (n - 1) * (q / 100)  # NumPy's virtual index for the linear method
    lo = int(v)
    if lo >= n - 1:
        return float(a.max())
    part = np.partition(a, [lo, lo + 1])
    x0, x1 = part[lo], part[lo + 1]
    t = v - lo
    d = x1 - x0
    # NumPy's lerp: from the nearer end, so that t = 1 gives x1 exactly
    return float(x1 - d * (1 - t)) if t >= 0.5 else float(x0 + d * t)


def median(a: np.ndarray) -> float:
    """np.median(a) for a non-empty 1-D array without NaN (integer or float)."""
    a = np.asarray(a)
    n = a.size
    if n == 0:
        raise ValueError("median of an empty array")
    h = n // 2
    if n % 2:
        return float(np.partition(a, h)[h])
    part = np.partition(a, [h - 1, h])
    return (float(part[h - 1]) + float(part[h])) / 2


def nanmedian_columns(a: np.ndarray) -> np.ndarray:
    """np.nanmedian(a, axis=0) for a 2-D float array, without its warning: NaN for a column of NaN only.
    (NumPy takes masked arrays for a small array, ~0.5 ms a call.)"""
    a = np.asarray(a, dtype=np.float64)
    if len(a) == 0:
        return np.full(a.shape[1], np.nan)
    srt = np.sort(a, axis=0)  # NaN sorts last
    count = (~np.isnan(a)).sum(axis=0)
    cols = np.arange(a.shape[1])
    lo, hi = np.maximum(count - 1, 0) // 2, count // 2
    x0, x1 = srt[np.minimum(lo, len(a) - 1), cols], srt[np.minimum(hi, len(a) - 1), cols]
    with np.errstate(invalid="ignore", over="ignore"):
        med = np.where(lo == hi, x0, (x0 + x1) / 2)
    return np.where(count > 0, med, np.nan)
