"""Shared helpers for row-per-step formats (HDF5, LeRobot, zarr): slicing rows into requested values."""

from __future__ import annotations

import numpy as np

from .types import FieldRequest, RawEpisode, ReadOptions


def row_times_ns(n: int, opts: ReadOptions, times: np.ndarray | None, t0_ns: int = 0) -> np.ndarray:
    """Row times in ns: the time column when there is one, else row index / control_hz."""
    if times is not None:
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if opts.time_unit == "ns" and np.issubdtype(np.asarray(times).dtype, np.integer):
            return np.asarray(times, dtype=np.int64).reshape(-1) + t0_ns
        return np.round(t * opts.time_scale_ns()).astype(np.int64) + t0_ns
    return t0_ns + np.round(np.arange(n) * (1e9 / opts.control_hz)).astype(np.int64)


def select(
    ep: RawEpisode, stream: str, data: np.ndarray, req: FieldRequest, feature_names: list[str] | None = None
) -> np.ndarray | None:
    """(N, ...) rows -> (N, k) float64 for one FieldRequest; records an error and returns None on a bad
    selection (index out of range, unknown feature name)."""
    rows = np.asarray(data)
    if rows.ndim == 1:
        rows = rows[:, None]
    rows = rows.reshape(len(rows), -1).astype(np.float64, copy=False)
    if req.path:
        ep.error(req.key, "bad_path", f"{stream}: rows have no sub-fields (path {req.path!r}); use indices")
        return None
    if req.names:
        if not feature_names:
            ep.error(req.key, "missing_joint", f"{stream}: no feature names to select {', '.join(req.names)}")
            return None
        missing = [n for n in req.names if n not in feature_names]
        if missing:
            ep.error(
                req.key,
                "missing_joint",
                f"{stream}: name(s) {', '.join(missing)} not in its feature "
                f"names ({', '.join(feature_names)})",
            )
            return None
        ep.columns[req.key] = tuple(feature_names.index(n) for n in req.names)
        return rows[:, list(ep.columns[req.key])]
    if req.indices:
        if max(req.indices) >= rows.shape[1] or min(req.indices) < -rows.shape[1]:
            ep.error(
                req.key,
                "short_array",
                f"{stream}: rows have {rows.shape[1]} values, index {max(req.indices)} requested",
            )
            return None
        ep.columns[req.key] = tuple(k % rows.shape[1] for k in req.indices)
        return rows[:, list(req.indices)]
    return rows
