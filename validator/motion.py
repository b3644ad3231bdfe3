"""The detectors the motion checks share, ours and foreign alike: a state frozen mid-episode, a one-frame
spike, an encoder's resolution, targets on another scale or of another joint. Arrays in, findings out."""

from __future__ import annotations

import warnings

import numpy as np

from .tiers_view import Thresholds


def resolution(col: np.ndarray) -> float:
    """The smallest step between a channel's distinct values when every step between them is a whole
    multiple of it (an encoder's counts), else 0."""
    u = np.unique(col[np.isfinite(col)])
    if len(u) < 3:
        return 0.0
    steps = np.diff(u)
    q = float(steps.min())
    if q <= 0:
        return 0.0
    m = steps / q
    return q if bool((np.abs(m - np.round(m)) < 0.05).all()) else 0.0


def frozen_run(same: np.ndarray, frames: int, commanded: np.ndarray) -> int | None:
    """The first frame of a run of more than `frames` identical frames (`same[k]`: frame k+1 equals frame k)
    that neither starts the episode nor reaches its end, during which the action changes (`commanded[k]`:
    action k+1 differs from action k): a state stream repeating itself while the robot is told to move.
    A hold with the action holding too is the robot pausing (encoder counts hold exactly)."""
    n = len(same)
    k = 0
    while k < n:
        if not same[k]:
            k += 1
            continue
        a = k
        while k < n and same[k]:
            k += 1
        # frames a .. k are identical; the action at frame j is the step from frame j
        if k - a + 1 > frames and a > 0 and k < n and commanded[a : k - 1].any():
            return a
    return None


def spike_thresholds(v: np.ndarray, th: Thresholds) -> float:
    """The engine's rule (consistency.spike_thresholds): the channel's typical step or resolution, its
    spread (p5..p95), and an absolute floor."""
    typical = max(float(np.median(np.abs(np.diff(v)))), resolution(v))
    spread = float(np.percentile(v, 95) - np.percentile(v, 5))
    return max(th.spike_factor * (typical + 1e-9), th.spike_min, th.spike_range_fraction * spread)


def first_spike(v: np.ndarray, th: Thresholds) -> tuple[int, float] | None:
    """The first frame that jumps out and straight back, beyond the channel's own spike threshold, and that
    threshold."""
    if len(v) < 5 or not np.isfinite(v).all():
        return None
    least = spike_thresholds(v, th)
    out_, back = v[1:-1] - v[:-2], v[1:-1] - v[2:]
    across = np.abs(v[2:] - v[:-2])
    hit = (
        (np.sign(out_) == np.sign(back))
        & (np.minimum(np.abs(out_), np.abs(back)) > least)
        & (across < 0.25 * np.minimum(np.abs(out_), np.abs(back)))
    )
    return (int(np.flatnonzero(hit)[0]) + 1, least) if hit.any() else None


def target_scale(st: np.ndarray, ac: np.ndarray, th: Thresholds) -> float | None:
    """The median over joints of target span / state span when it is outside [1/x, x] (the engine's
    t1_action_scale), else None."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ss, sa = np.ptp(st, axis=0), np.ptp(ac, axis=0)
        judged = (np.maximum(ss, sa) >= th.action_scale_min_span) & (np.minimum(ss, sa) > 0)
        if judged.sum() < min(2, st.shape[1]):
            return None
        ratio = float(np.median(sa[judged] / ss[judged]))
        cors = [float(np.corrcoef(st[:, j], ac[:, j])[0, 1]) for j in np.flatnonzero(judged)]
    ok = 1.0 / th.action_scale_ratio_max <= ratio <= th.action_scale_ratio_max
    # a target on another scale still follows its own joint; one that follows none is a swap's
    return None if ok or float(np.median(cors)) < 0.5 else ratio


SWAP_RATIO = 0.5  # a target this much closer to another joint than to its own reads the wrong column
SWAP_MIN_SPAN = 0.02  # joints moving less than this say nothing about which target is whose


def target_of_another_joint(st: np.ndarray, ac: np.ndarray, th: Thresholds):
    """(j, k, error to k, error to j) for the target j that tracks another moving joint k's state (best of
    lags 0..LAG_FRAMES) at most SWAP_RATIO times as far as its own, or None."""
    n = len(st)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        err = np.min(
            [
                np.nanmean(np.abs(ac[: n - lag, :, None] - st[lag:, None, :]), axis=0)
                for lag in range(th.action_lag_frames + 1)
            ],
            axis=0,
        )
        moving_a = np.nanmax(ac, axis=0) - np.nanmin(ac, axis=0) > SWAP_MIN_SPAN
        moving_s = np.nanmax(st, axis=0) - np.nanmin(st, axis=0) > SWAP_MIN_SPAN
    own = np.diag(err).copy()
    err[~moving_a, :] = np.inf
    err[:, ~moving_s] = np.inf
    np.fill_diagonal(err, np.inf)
    near = err.min(axis=1)
    ratio = np.full(len(own), np.inf)  # a target that tracks its own joint exactly is never doubted
    np.divide(near, own, out=ratio, where=(own > 0) & np.isfinite(own) & np.isfinite(near))
    j = int(ratio.argmin())
    if not ratio[j] < SWAP_RATIO:
        return None
    return j, int(err[j].argmin()), float(near[j]), float(own[j])
