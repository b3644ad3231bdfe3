"""Statistics recomputed from the parquet, independently of the engine's accumulators, and compared with
meta/stats.json.

Count, min and max are exact; mean and population std merge per episode with the pairwise (Chan) update and
must agree within 1e-6 relative. Quantiles are checked against the error bound stats.json states
(`quantile_relative_error` alpha, `quantile_zero_threshold` z): if |q - v| <= alpha |v| + z for the element v of
rank r = floor(q (n - 1)), then v lies within tol = alpha (|q| + z) / (1 - alpha) + z of q, so exactly r or fewer
values may be below q - tol and more than r at or below q + tol. Both counts merge per episode, so no
episode's values are kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .registry import check
from .report import Failure, Report

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}
EPISODE_STATS = ("min", "max", "mean", "std", "count", *QUANTILES)


@dataclass
class Moments:
    n: np.ndarray
    mean: np.ndarray
    m2: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, x: np.ndarray, m: np.ndarray) -> Moments:
        n = m.sum(axis=0)
        mean = np.where(n > 0, np.where(m, x, 0).sum(axis=0) / np.maximum(n, 1), 0.0)
        m2 = (np.where(m, x - mean, 0) ** 2).sum(axis=0)
        lo = np.where(m, x, np.inf).min(axis=0) if len(x) else np.full(x.shape[1], np.inf)
        hi = np.where(m, x, -np.inf).max(axis=0) if len(x) else np.full(x.shape[1], -np.inf)
        return cls(n, mean, m2, lo, hi)

    def merge(self, o: Moments) -> Moments:
        n = self.n + o.n
        d = o.mean - self.mean
        safe = np.maximum(n, 1)
        mean = np.where(n > 0, self.mean + d * o.n / safe, 0.0)
        m2 = self.m2 + o.m2 + d**2 * self.n * o.n / safe
        return Moments(n, mean, m2, np.minimum(self.lo, o.lo), np.maximum(self.hi, o.hi))


@dataclass
class Partial:
    frames: int
    moments: dict[str, Moments]
    below: dict[str, dict[str, np.ndarray]]  # feature -> quantile -> count of values below q - tol
    upto: dict[str, dict[str, np.ndarray]]  # ... at or below q + tol

    @classmethod
    def of(cls, x: dict, m: dict, targets: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]) -> Partial:
        mom, below, upto = {}, {}, {}
        for key in x:
            ok = m[key] & np.isfinite(x[key])
            mom[key] = Moments.of(x[key], ok)
            below[key], upto[key] = {}, {}
            for q, (value, tol) in targets.get(key, {}).items():
                below[key][q] = (ok & (x[key] < value - tol)).sum(axis=0)
                upto[key][q] = (ok & (x[key] <= value + tol)).sum(axis=0)
        return cls(len(next(iter(x.values()))), mom, below, upto)

    def merge(self, o: Partial) -> Partial:
        return Partial(
            self.frames + o.frames,
            {k: v.merge(o.moments[k]) for k, v in self.moments.items()},
            {k: {q: c + o.below[k][q] for q, c in v.items()} for k, v in self.below.items()},
            {k: {q: c + o.upto[k][q] for q, c in v.items()} for k, v in self.upto.items()},
        )


def targets(stats: dict, dims: int | None = None) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The quantile values stats.json claims, each with the tolerance its stated bound allows. One of
    another shape than `dims` values is left out: compare reports it (and no episode check trips on it)."""
    out = {}
    for key, s in stats.items():
        if not isinstance(s, dict):
            continue
        alpha = float((s.get("quantile_relative_error") or [0.0])[0])
        z = float((s.get("quantile_zero_threshold") or [0.0])[0])
        out[key] = {}
        for q in QUANTILES:
            if q in s:
                v = np.asarray(s[q], dtype=np.float64)
                if dims is not None and v.shape != (dims,):
                    continue
                out[key][q] = (v, alpha * (np.abs(v) + z) / (1 - alpha) + z + 1e-12)
    return out


ONE_VALUE = ("count", "quantile_relative_error", "quantile_zero_threshold")
PER_CHANNEL = ("min", "max", "mean", "std", "count_per_dim", *QUANTILES)
NOT_NUMERIC = ("video", "image", "string")


@check(
    "stats.match",
    level="dataset",
    reads="meta/stats.json's array shapes, info.json's feature shapes",
    depth="meta",
)
def shapes(stats: dict | None, features: dict, rep: Report, dataset: str) -> None:
    """--level meta's part of stats.match: each numeric feature's statistics in stats.json have its shape
    (a count, one value). Image and video statistics follow LeRobot's own (C, 1, 1) and are not judged.
    The values are --level data's (compare), which checks these shapes too."""
    for key, s in sorted((stats or {}).items()):
        f = features.get(key)
        if not isinstance(f, dict) or f.get("dtype") in NOT_NUMERIC or not isinstance(s, dict):
            continue
        rep.ran("stats.match")
        channels = tuple(int(x) for x in f.get("shape") or (1,))
        for name, value in s.items():
            want = (1,) if name in ONE_VALUE else channels if name in PER_CHANNEL else None
            got = np.shape(value)
            if want is not None and got != want and not (want == (1,) and got == ()):
                rep.fail(
                    Failure(
                        "stats.match",
                        dataset,
                        None,
                        f"meta/stats.json {key}.{name}",
                        f"shape {list(want)} (info.json's {key})",
                        f"shape {list(got)}",
                    )
                )


def compare(stats: dict, total: Partial, rep: Report, dataset: str) -> None:
    def fail(where, expected, actual, message=""):
        rep.fail(Failure("stats.match", dataset, None, where, str(expected), str(actual), message))

    for key, mom in total.moments.items():
        s = stats.get(key)
        rep.ran("stats.match")
        if not isinstance(s, dict):
            if total.frames:
                fail(f"stats.json {key}", "statistics of the feature", "none")
            continue
        has = mom.n > 0
        std = np.sqrt(np.where(has, mom.m2 / np.maximum(mom.n, 1), 0.0))
        want = {
            "min": np.where(has, mom.lo, 0.0),
            "max": np.where(has, mom.hi, 0.0),
            "mean": np.where(has, mom.mean, 0.0),
            "std": std,
        }
        if s.get("count") != [total.frames]:
            fail(f"stats.json {key}.count", [total.frames], s.get("count"))
        if "count_per_dim" in s and list(s["count_per_dim"]) != mom.n.tolist():
            d = int(np.flatnonzero(np.asarray(s["count_per_dim"]) != mom.n)[0])
            fail(f"stats.json {key}.count_per_dim[{d}]", int(mom.n[d]), s["count_per_dim"][d])
        scale = 1.0 + np.abs(want["mean"]) + std
        for name, value in want.items():
            got = np.asarray(s.get(name, []), dtype=np.float64)
            if got.shape != value.shape:
                fail(f"stats.json {key}.{name}", f"{len(value)} values", f"{got.shape}")
                continue
            tol = 0.0 if name in ("min", "max") else 1e-6 * scale
            bad = ~(np.abs(got - value) <= tol)
            if bad.any():
                d = int(np.flatnonzero(bad)[0])
                fail(f"stats.json {key}.{name}[{d}]", f"{value[d]:.9g}", f"{got[d]:.9g}")
        for q in QUANTILES:
            if q in s and np.shape(s[q]) != mom.n.shape:
                fail(f"stats.json {key}.{q}", f"{len(mom.n)} values", f"{np.shape(s[q])}")
                continue
            if q not in total.below.get(key, {}):
                fail(f"stats.json {key}.{q}", "a quantile", "none")
                continue
            rank = np.floor(QUANTILES[q] * (mom.n - 1))
            ok = ~has | ((total.below[key][q] <= rank) & (total.upto[key][q] > rank))
            if not ok.all():
                d = int(np.flatnonzero(~ok)[0])
                fail(
                    f"stats.json {key}.{q}[{d}]",
                    f"the rank-{int(rank[d])} value within the stated bound",
                    f"{np.asarray(s[q])[d]:.9g}",
                )


def partial_to_dict(p: Partial) -> dict:
    """A Partial as JSON-able lists (inf and NaN stay floats: Python's json round-trips them)."""
    return {
        "frames": p.frames,
        "moments": {
            k: {f: getattr(m, f).tolist() for f in ("n", "mean", "m2", "lo", "hi")}
            for k, m in p.moments.items()
        },
        "below": {k: {q: c.tolist() for q, c in v.items()} for k, v in p.below.items()},
        "upto": {k: {q: c.tolist() for q, c in v.items()} for k, v in p.upto.items()},
    }


def partial_from_dict(d: dict) -> Partial:
    return Partial(
        int(d["frames"]),
        {
            k: Moments(
                *(
                    np.asarray(m[f], dtype=np.int64 if f == "n" else np.float64)
                    for f in ("n", "mean", "m2", "lo", "hi")
                )
            )
            for k, m in d["moments"].items()
        },
        {k: {q: np.asarray(c, dtype=np.int64) for q, c in v.items()} for k, v in d["below"].items()},
        {k: {q: np.asarray(c, dtype=np.int64) for q, c in v.items()} for k, v in d["upto"].items()},
    )


def stored_episode_stats(root, ep: dict) -> dict | None:
    """The episode's `stats/<feature>/<stat>` columns from its meta/episodes file (only the row group that
    holds its row), or None when the file has none."""
    import pyarrow.parquet as pq

    f = pq.ParquetFile(root / ep["meta/_file"])
    names = [c for c in f.schema_arrow.names if c.startswith("stats/")]
    if not names:
        return None
    row, start = int(ep["meta/_row"]), 0
    for g in range(f.metadata.num_row_groups):
        n = f.metadata.row_group(g).num_rows
        if row < start + n:
            return f.read_row_group(g, columns=names).slice(row - start, 1).to_pylist()[0]
        start += n
    return None


def check_episode_stats(stored: dict | None, values: dict[str, np.ndarray], where: str, ran, fail) -> None:
    """An episode's statistics as LeRobot v3 keeps them in meta/episodes, recomputed from its rows: min, max,
    count and the quantiles (the value of rank floor(q (n - 1))) exactly, mean and population std within
    1e-9 relative."""
    ran()
    if stored is None:
        fail(f"{where} stats/ columns", "per-episode statistics (LeRobot v3 writes them)", "none")
        return
    for key, x in values.items():
        n = len(x)
        if not n:
            continue
        srt = np.sort(x, axis=0)
        want = {
            "min": srt[0],
            "max": srt[-1],
            "mean": x.mean(axis=0),
            "std": x.std(axis=0),
            "count": np.array([n]),
        }
        for name, q in QUANTILES.items():
            want[name] = srt[int(np.floor(q * (n - 1)))]
        ran()
        for stat in EPISODE_STATS:
            col = f"stats/{key}/{stat}"
            if stored.get(col) is None:
                fail(f"{where} {col}", "the column", "missing")
                break
            got = np.asarray(stored[col], dtype=np.float64).ravel()
            w = np.asarray(want[stat], dtype=np.float64)
            if got.shape != w.shape:
                fail(f"{where} {col}", f"{w.size} values", f"{got.size}")
                break
            tol = 1e-9 * (1 + np.abs(w)) if stat in ("mean", "std") else 0.0
            bad = ~((np.abs(got - w) <= tol) | (np.isnan(got) & np.isnan(w)))  # NaN data: values.finite's
            if bad.any():
                d = int(np.flatnonzero(bad)[0])
                fail(f"{where} {col}[{d}]", f"{w[d]:.9g} (recomputed)", f"{got[d]:.9g}")
                break
