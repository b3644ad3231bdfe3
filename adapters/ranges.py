"""Value ranges for the audit: the min and max of every numeric column, so that a unit (degrees against
radians, mm against m) or a shifted index can be judged before a contract is written.

Ranges fold batch by batch (`RangeAccumulator`), so a large source is never held whole; the audit says how
many rows they come from. They also count the rows at exactly the min and the max: a column that clips at a
round bound (exactly -100 and 100 on many rows) is in normalised units or raw counts, whatever its size
suggests (`saturation`).
"""

from __future__ import annotations

import warnings

import numpy as np

MAX_COLUMNS = 64  # wider values (images, point clouds) are not low-dimensional state


class RangeAccumulator:
    def __init__(self) -> None:
        self.lo: np.ndarray | None = None
        self.hi: np.ndarray | None = None
        self.n_lo: np.ndarray | None = None  # rows at exactly the min, per column
        self.n_hi: np.ndarray | None = None
        self.rows = 0
        self.mixed = False  # rows of different widths (a JointState whose name list changes)

    def add(self, rows) -> None:
        """rows: (N,) values of one column, or (N, ...) rows flattened to columns."""
        a = np.asarray(rows, dtype=np.float64)
        a = a.reshape(len(a), -1) if a.ndim else a.reshape(1, 1)
        if a.shape[1] == 0 or a.shape[1] > MAX_COLUMNS or len(a) == 0:
            return
        if self.lo is not None and a.shape[1] != len(self.lo):
            self.mixed = True
            return
        with warnings.catch_warnings():  # an all-NaN column gives NaN, without numpy's warning
            warnings.simplefilter("ignore", RuntimeWarning)
            lo, hi = np.nanmin(a, axis=0), np.nanmax(a, axis=0)
        n_lo, n_hi = (a == lo).sum(axis=0), (a == hi).sum(axis=0)
        if self.lo is None:
            self.lo, self.hi, self.n_lo, self.n_hi = lo, hi, n_lo, n_hi
        else:  # the count of whichever side holds the new bound (both, when they are equal; NaN: neither)
            new_lo, new_hi = np.fmin(self.lo, lo), np.fmax(self.hi, hi)
            self.n_lo = np.where(self.lo == new_lo, self.n_lo, 0) + np.where(lo == new_lo, n_lo, 0)
            self.n_hi = np.where(self.hi == new_hi, self.n_hi, 0) + np.where(hi == new_hi, n_hi, 0)
            self.lo, self.hi = new_lo, new_hi
        self.rows += len(a)

    def as_dict(self) -> dict | None:
        if self.lo is None:
            return None
        return {
            "min": _list(self.lo),
            "max": _list(self.hi),
            "rows": self.rows,
            "at_min": [int(x) for x in self.n_lo],
            "at_max": [int(x) for x in self.n_hi],
        }


def _list(a: np.ndarray) -> list[float | None]:
    return [float(x) if np.isfinite(x) else None for x in a]


def rate_stats(ts: np.ndarray) -> dict:
    """Rate (1 / median dt), dt percentiles and span of message times (int64 ns), in any order."""
    if len(ts) < 2:
        return {"rate_hz": None, "dt_p5_s": None, "dt_p95_s": None, "span_s": 0.0}
    dt = np.diff(np.sort(ts)) / 1e9
    med = float(np.median(dt))
    return {
        "rate_hz": (1.0 / med) if med > 0 else None,
        "dt_p5_s": float(np.percentile(dt, 5)),
        "dt_p95_s": float(np.percentile(dt, 95)),
        "span_s": float((ts.max() - ts.min()) / 1e9),
    }


def column_ranges(rows) -> dict | None:
    acc = RangeAccumulator()
    acc.add(rows)
    return acc.as_dict()


def is_low_dim(shape, dtype) -> bool:
    """A per-row value small enough to have ranges (not an image or a blob)."""
    n = int(np.prod(shape)) if len(shape) else 1
    return np.issubdtype(np.dtype(dtype), np.number) and 0 < n <= MAX_COLUMNS and len(shape) <= 2


def format_ranges(r: dict, names: list[str] | None = None, limit: int = 8) -> str:
    """`name lo..hi` per column, the first `limit` of them."""
    cols = []
    for k, (lo, hi) in enumerate(zip(r["min"], r["max"], strict=True)):
        if k == limit:
            cols.append(f"... ({len(r['min'])} columns)")
            break
        label = names[k] if names and k < len(names) else str(k)
        cols.append(f"{label} {_g(lo)}..{_g(hi)}")
    return ", ".join(cols)


def _g(x) -> str:
    return "nan" if x is None else f"{x:.3g}"


# Bounds a normalised or raw-count channel clips at: +-1, +-100 (LeRobot's MotorNormMode), +-1000, and the
# full scale of 8- to 16-bit encoders. 0 alone is no sign (a joint resting at its zero, a closed gripper).
ROUND_BOUNDS = frozenset({1.0, 100.0, 1000.0, 255.0, 1023.0, 2047.0, 4095.0, 4096.0, 32767.0, 65535.0})
SATURATION_MIN_SHARE = 0.01  # of the rows at exactly one bound: a clip, not a value passed through
SATURATION_MIN_ROWS = 5


def round_bound(x: float | None) -> bool:
    return x is not None and abs(float(x)) in ROUND_BOUNDS


def saturation(lo, hi, n_lo: int, n_hi: int, rows: int) -> str | None:
    """`saturates at exactly -100 and 100 on 12% of rows` when a varying column sits at exactly a round
    bound on many rows (the other bound may be 0: 0..100), else None."""
    if lo is None or hi is None or not lo < hi or rows == 0:
        return None
    hit = [
        (b, n)
        for b, n in ((lo, n_lo), (hi, n_hi))
        if round_bound(b) and n >= max(SATURATION_MIN_ROWS, SATURATION_MIN_SHARE * rows)
    ]
    if not hit:
        return None
    share = sum(n for _, n in hit) / rows
    return f"saturates at exactly {' and '.join(f'{b:g}' for b, _ in hit)} on {share:.0%} of rows"


def saturated_columns(r: dict | None) -> dict[int, str]:
    """Column -> its saturation (see `saturation`) for a range dict of `RangeAccumulator.as_dict`."""
    if not r or "at_min" not in r:
        return {}
    out = {}
    for k, (lo, hi, n_lo, n_hi) in enumerate(zip(r["min"], r["max"], r["at_min"], r["at_max"], strict=True)):
        s = saturation(lo, hi, n_lo, n_hi, r["rows"])
        if s is not None:
            out[k] = s
    return out
