"""Statistics of a LeRobot dataset someone else wrote, by LeRobot's definitions: each episode's (min, max,
mean, population std, count and quantiles) and stats.json's count-weighted aggregate of them."""

from __future__ import annotations

import math

import numpy as np

from .registry import FOREIGN, check
from .report import Failure, Report
from .stats_check import QUANTILES

STAT_TOL = 1e-4  # float32 statistics of float32 data, relative to the value's scale and the channel's range
QUANTILE_TOL = 0.01  # of the channel's range


def compare_stats(
    stored: dict, want: dict, rng: np.ndarray, where: str, fail, sep: str = ".", bounds: dict | None = None
) -> None:
    """One episode's (or the dataset's) statistics of one feature, by LeRobot's definitions. A quantile in
    `bounds` may lie anywhere between the order statistics around its rank (linear, lower, nearest and
    histogram estimates all do), give or take 1 % of the range."""
    bounds = bounds or {}
    for stat, value in want.items():
        if stat not in stored:
            continue
        try:
            got = np.asarray(stored[stat], dtype=np.float64).ravel()
        except (TypeError, ValueError):
            fail(f"{where}{sep}{stat}", "numbers", repr(stored[stat])[:60])
            return
        if got.shape != value.shape:
            fail(f"{where}{sep}{stat}", f"{value.size} values", f"{got.size}")
            return
        if stat == "count":
            tol = np.zeros_like(value)
        elif stat in QUANTILES:
            tol = 1e-6 + QUANTILE_TOL * rng
        else:  # float32 accumulation: a constant channel's std comes out near |mean| x 1e-6, not 0
            tol = 1e-6 + STAT_TOL * (np.abs(value) + np.abs(want["mean"]) + rng)
        if stat in bounds:
            lo, hi = bounds[stat]
            bad = (got < lo - tol) | (got > hi + tol)
        else:
            bad = ~(np.abs(got - value) <= tol)
        if bad.any():
            d = int(np.flatnonzero(bad)[0])
            expected = f"{value[d]:.6g} (recomputed)"
            if stat in bounds:
                expected = f"within [{bounds[stat][0][d]:.6g}, {bounds[stat][1][d]:.6g}] (the values around its rank)"
            fail(f"{where}{sep}{stat}[{d}]", expected, f"{got[d]:.6g}")
            return


def targets(ds) -> dict:
    """stats.json's quantiles, each with its tolerance (1 % of its feature's range there), for counting."""
    out = {}
    for key, s in (ds.stats or {}).items():
        f = (ds.info or {}).get("features", {}).get(key) or {}
        if not isinstance(s, dict) or f.get("dtype") in ("video", "image", "string", None):
            continue
        try:
            lo, hi = np.asarray(s["min"], np.float64).ravel(), np.asarray(s["max"], np.float64).ravel()
            width = int(np.prod(f.get("shape") or [1]))
            qs = {q: np.asarray(s[q], np.float64).ravel() for q in QUANTILES if q in s}
        except (KeyError, TypeError, ValueError):
            continue
        if lo.size == width and hi.size == width and all(v.size == width for v in qs.values()):
            out[key] = {q: (v, 1e-6 + QUANTILE_TOL * np.abs(hi - lo)) for q, v in qs.items()}
    return out


@check(
    "stats.match",
    level="dataset",
    kinds=(FOREIGN,),
    reads="meta/stats.json, every episode's moments and quantiles",
    depth="data",
)
def dataset_stats(ds, rep: Report, per: list, complete: bool) -> None:
    """stats.json against LeRobot's aggregate of the episodes: count-weighted means (the pooled mean and
    variance for mean and std, and the weighted mean of each episode's quantiles). A quantile that is the
    pooled one instead (as this engine writes) passes too: counted against the stated value, per episode."""
    if ds.stats is None:
        return
    if not complete:
        rep.note(
            f"{ds.root.name}: meta/stats.json not compared: it describes every episode, "
            f"{len(per)} of {len(ds.episodes)} were read"
        )
        return

    def fail(where, expected, actual):
        rep.fail(Failure("stats.match", ds.name, None, where, expected, actual))

    for key, s in ds.stats.items():
        if key not in per[0].moments:
            continue  # image and video features (see the note), or a feature the data lacks (schema.parquet)
        rep.ran("stats.match")
        total = per[0].moments[key]
        for p in per[1:]:
            total = total.merge(p.moments[key])
        count = sum(p.count for p in per)
        want = {
            "min": total.lo,
            "max": total.hi,
            "mean": total.mean,
            "std": np.sqrt(total.m2 / max(count, 1)),
            "count": np.array([count], np.float64),
        }
        if not isinstance(s, dict):
            fail(f"meta/stats.json {key}", "statistics of the feature", type(s).__name__)
            continue
        compare_stats(s, want, total.hi - total.lo, f"meta/stats.json {key}", fail)
        for q, p in QUANTILES.items():
            if q not in s or q not in per[0].below.get(key, {}):
                continue  # absent (v2.x), or malformed: _targets left it out and the moments say why
            got = np.asarray(s[q], dtype=np.float64).ravel()
            weighted = sum(e.count * e.quantiles[key][q] for e in per) / max(count, 1)
            lerobot = np.abs(got - weighted) <= 1e-6 + QUANTILE_TOL * (total.hi - total.lo)
            r = math.floor(p * (count - 1))  # or the pooled quantile: r values below it, more up to it
            pooled = (sum(e.below[key][q] for e in per) <= r) & (sum(e.upto[key][q] for e in per) > r)
            bad = ~(lerobot | pooled)
            if bad.any():
                d = int(np.flatnonzero(bad)[0])
                fail(
                    f"meta/stats.json {key}.{q}[{d}]",
                    f"{weighted[d]:.6g} (LeRobot's count-weighted mean of the episodes' {q}) or the pooled {q}",
                    f"{got[d]:.6g}",
                )
