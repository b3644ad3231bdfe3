"""Value ranges for the audit: the min and max of every numeric column, so that a unit (degrees against
radians, mm against m) or a shifted index can be judged before a contract is written.

Ranges fold batch by batch (`RangeAccumulator`), so a large source is never held whole; the audit says how
many rows they come from.
"""

from __future__ import annotations

import warnings

import numpy as np

MAX_COLUMNS = 64  # wider values (images, point clouds) are not low-dimensional state


class RangeAccumulator:
    def __init__(self) -> None:
        self.lo: np.ndarray | None = None
        self.hi: np.ndarray | None = None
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
        self.lo = lo if self.lo is None else np.fmin(self.lo, lo)
        self.hi = hi if self.hi is None else np.fmax(self.hi, hi)
        self.rows += len(a)

    def as_dict(self) -> dict | None:
        if self.lo is None:
            return None
        return {"min": _list(self.lo), "max": _list(self.hi), "rows": self.rows}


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
