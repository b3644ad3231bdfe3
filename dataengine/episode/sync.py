"""Stream synchronisation onto the control clock.

Every stream is resampled onto one grid `t_k = t_0 + k / control_hz` (integer nanoseconds):
- `asof`: the last sample at or before t_k, no older than `max_age`; the future never leaks into the past;
- `interp`: linear between the samples around t_k (slerp for rotations), at most `max_age` apart, so a
  gap is never bridged;
- `hold`: the last sample at or before t_k, however old (commands sent on change, buttons).

A grid point without a valid sample is invalid in the returned mask and its value is NaN: nothing is
filled. Non-finite samples never count as valid. When a stream's timestamps run backwards, the span they
revisit is ambiguous and its grid points are invalid too. Each stream gets diagnostics (hit rate, stale
count, p95 age, backward jumps) for Tier 2 and the manifest.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

from dataengine.core import quantiles
from dataengine.core.rotations import scipy_rotation

Mode = Literal["asof", "interp", "hold"]


@dataclass(frozen=True)
class StreamDiagnostics:
    stream: str
    mode: str
    samples: int
    grid_points: int
    hit_rate: float  # fraction of grid points with a valid value
    stale: int  # grid points whose last sample is older than max_age (interp: whose bracket is wider)
    before_first: int  # grid points before the stream's first sample
    non_finite: int  # grid points whose sample held NaN/inf
    backward_jumps: int  # times the stream's timestamps went backwards
    ambiguous: int  # grid points inside a span revisited by a backward jump
    p95_age_s: float | None  # 95th percentile of (t_k - last sample time)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Synced:
    values: np.ndarray  # (T, k) or (T, 3, 3) for rotations; NaN where invalid
    valid: np.ndarray  # (T,) bool
    diagnostics: StreamDiagnostics
    # why a grid point is invalid, per frame (Tier 2 reads these)
    stale: np.ndarray | None = None  # no sample recent enough (a gap), or past the last sample
    ambiguous: np.ndarray | None = None  # revisited by a backward timestamp jump
    non_finite: np.ndarray | None = None  # the sample held NaN/inf


@dataclass
class FrameMatch:
    """Camera frames matched to grid points (as-of): `index[k]` is the frame shown at t_k, -1 if none."""

    index: np.ndarray
    valid: np.ndarray
    diagnostics: StreamDiagnostics


def control_grid(start_ns: int, end_ns: int, hz: float) -> np.ndarray:
    """Grid times from start to end inclusive, in exact integer nanoseconds (no float drift)."""
    if end_ns < start_ns:
        return np.zeros(0, dtype=np.int64)
    step = 1e9 / hz
    n = int(np.floor((end_ns - start_ns) / step + 1e-6)) + 1
    return start_ns + np.round(np.arange(n) * step).astype(np.int64)


def _ambiguous_spans(stamps: np.ndarray) -> tuple[int, list[tuple[int, int]]]:
    """Backward jumps and the time spans they make ambiguous, from stamps in arrival order."""
    if len(stamps) < 2:
        return 0, []
    run_max = np.maximum.accumulate(stamps)
    back = np.flatnonzero(stamps[1:] < run_max[:-1]) + 1
    jumps = int(np.count_nonzero(stamps[1:] < stamps[:-1]))
    return jumps, [(int(stamps[i]), int(run_max[i - 1])) for i in back]


def _prepare(stamps_ns: np.ndarray, values: np.ndarray):
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    jumps, spans = _ambiguous_spans(stamps_ns)
    order = np.argsort(stamps_ns, kind="stable")
    return stamps_ns[order], np.asarray(values)[order], jumps, spans


def _flag_spans(grid: np.ndarray, spans: list[tuple[int, int]]) -> np.ndarray:
    bad = np.zeros(len(grid), dtype=bool)
    for a, b in spans:
        bad[np.searchsorted(grid, a, "left") : np.searchsorted(grid, b, "right")] = True
    return bad


def _finite_rows(v: np.ndarray) -> np.ndarray:
    return np.isfinite(v.reshape(len(v), -1)).all(axis=1) if len(v) else np.zeros(0, dtype=bool)


def _slerp(q0: np.ndarray, q1: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Row-wise slerp of unit quaternions (any component order), shortest arc."""
    dot = np.einsum("ij,ij->i", q0, q1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-8
    s = np.sin(theta)
    a = np.where(small, 1.0 - w, np.sin((1.0 - w) * theta) / np.where(small, 1.0, s))
    b = np.where(small, w, np.sin(w * theta) / np.where(small, 1.0, s))
    q = a[:, None] * q0 + b[:, None] * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def resample(
    stamps_ns,
    values,
    grid_ns: np.ndarray,
    mode: Mode,
    max_age_s: float | None,
    stream: str = "",
    rotation: bool = False,
) -> Synced:
    """Resample one stream. `values` is (N, k), or (N, 3, 3) rotation matrices when `rotation`."""
    s, v, jumps, spans = _prepare(stamps_ns, values)
    grid = np.asarray(grid_ns, dtype=np.int64)
    T = len(grid)
    out_shape = (T,) + v.shape[1:]
    out = np.full(out_shape, np.nan)
    valid = np.zeros(T, dtype=bool)
    finite = _finite_rows(v)
    max_age = None if max_age_s is None else int(round(max_age_s * 1e9))
    k0 = np.searchsorted(s, grid, side="right") - 1  # last sample at or before t
    has = k0 >= 0
    k0c = np.clip(k0, 0, max(len(s) - 1, 0))
    age = np.where(has, grid - (s[k0c] if len(s) else 0), np.iinfo(np.int64).max)
    if len(s) == 0:
        diag = StreamDiagnostics(stream, mode, 0, T, 0.0, 0, T, 0, 0, 0, None)
        return Synced(out, valid, diag)
    if mode in ("asof", "hold"):
        ok, stale_m, nonfin_m = _resample_asof(mode, v, finite, has, k0c, age, max_age, out)
    else:
        ok, stale_m, nonfin_m = _resample_interp(s, v, finite, grid, k0, k0c, age, max_age, rotation, out)
    amb = _flag_spans(grid, spans)
    ok &= ~amb
    stale, non_finite = int(np.count_nonzero(stale_m)), int(np.count_nonzero(nonfin_m))
    out[~ok] = np.nan
    valid[:] = ok
    ages = age[has] / 1e9
    diag = StreamDiagnostics(
        stream,
        mode,
        int(len(s)),
        T,
        float(valid.mean()) if T else 0.0,
        stale,
        int(np.count_nonzero(~has)),
        non_finite,
        jumps,
        int(np.count_nonzero(amb)),
        quantiles.percentile(ages, 95) if len(ages) else None,
    )
    return Synced(out, valid, diag, stale_m & ~amb, amb, nonfin_m & ~amb)


def _resample_asof(mode: Mode, v, finite, has, k0c, age, max_age, out) -> tuple[np.ndarray, ...]:
    """The last sample at or before each grid time, if fresh enough; (valid, stale, non-finite) masks."""
    fresh = (
        has
        if (mode == "hold" and max_age is None)
        else has & (age <= (max_age if max_age is not None else np.iinfo(np.int64).max))
    )
    ok = fresh & finite[k0c]
    out[ok] = v[k0c[ok]]
    return ok, has & ~fresh, fresh & ~finite[k0c]


def _resample_interp(s, v, finite, grid, k0, k0c, age, max_age, rotation, out) -> tuple[np.ndarray, ...]:
    """Exact samples, else interpolation between bracketing samples at most max_age apart; (valid, stale,
    non-finite) masks."""
    has = k0 >= 0
    exact = has & (age == 0)
    k1 = np.clip(k0 + 1, 0, len(s) - 1)
    has_next = has & (k0 + 1 < len(s))
    lim = max_age if max_age is not None else np.iinfo(np.int64).max
    # the bracketing samples must be at most max_age apart: never interpolate across a gap
    span = np.where(has_next, s[k1] - s[k0c], np.iinfo(np.int64).max)
    near = has_next & (span <= lim)
    ok_exact = exact & finite[k0c]
    ok_interp = ~exact & near & finite[k0c] & finite[k1]
    out[ok_exact] = v[k0c[ok_exact]]
    if ok_interp.any():
        i0, i1 = k0c[ok_interp], k1[ok_interp]
        w = (grid[ok_interp] - s[i0]) / (s[i1] - s[i0])
        out[ok_interp] = _interpolate(v[i0], v[i1], w, rotation)
    stale_m = has & ~exact & ~near
    nonfin_m = (exact & ~finite[k0c]) | (~exact & near & ~(finite[k0c] & finite[k1]))
    return ok_exact | ok_interp, stale_m, nonfin_m


def _interpolate(v0: np.ndarray, v1: np.ndarray, w: np.ndarray, rotation: bool) -> np.ndarray:
    """Values a fraction `w` of the way from v0 to v1: slerp for rotation matrices, linear otherwise."""
    if rotation:
        Rotation = scipy_rotation()
        q = _slerp(Rotation.from_matrix(v0).as_quat(), Rotation.from_matrix(v1).as_quat(), w)
        r = Rotation.from_quat(q).as_matrix()
        same = (v0 == v1).all(axis=(1, 2))
        r[same] = v0[same]  # no round trip through a quaternion for a rotation that holds
        return r
    w = w.reshape((-1,) + (1,) * (v0.ndim - 1))
    # v0 + w (v1 - v0): exactly v0 between equal neighbours (a still joint invents no motion)
    return v0 + w * (v1 - v0)


def match_frames(stamps_ns, grid_ns: np.ndarray, max_age_s: float, stream: str = "") -> FrameMatch:
    """As-of camera matching: the newest frame at or before each grid point, within `max_age_s`."""
    idx = np.arange(len(stamps_ns), dtype=np.float64)[:, None]
    r = resample(stamps_ns, idx, grid_ns, "asof", max_age_s, stream)
    index = np.where(r.valid, np.nan_to_num(r.values[:, 0], nan=-1), -1).astype(np.int64)
    return FrameMatch(index, r.valid, r.diagnostics)
