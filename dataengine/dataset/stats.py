"""Statistics recomputed from the written dataset, per profile and per canonical dim, over unmasked entries.

Accumulators are mergeable, so per-episode or per-worker partial statistics combine into the global ones:
- count, min and max merge exactly;
- mean and variance merge with Chan et al.'s pairwise update (the Welford step generalised to batches),
  numerically stable in float64;
- quantiles come from a DDSketch (Masson et al., 2019) with relative accuracy ALPHA: bucket counts add, so a
  merged sketch is identical to the sketch of all the data, whatever the order. Every quantile it returns is
  within ALPHA * |true quantile| of the true one (the element of rank floor(q (n - 1)) in sorted order), for
  |values| >= ZERO_THRESHOLD; smaller values collapse to 0 (absolute error below ZERO_THRESHOLD) and
  magnitudes above MAX_MAGNITUDE saturate. LeRobot's own stats keep only a min/max envelope of per-episode
  quantiles, which bounds nothing.

`meta/stats.json` keeps LeRobot's layout (feature -> min/max/mean/std/count/q01..q99, 80 values each; std is
the population std) with our per-dim detail beside them in each feature (`count_per_dim`, the sketch's
`quantile_relative_error` and `quantile_zero_threshold`), numbers only; masked dims hold 0 (count 0). `meta/normalization.json`
holds what the loader applies: q01/q99 -> [-1, 1], mean/std, and which dims pass through unchanged.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from dataengine.base.atomic import commit, tmp_name, write_text
from dataengine.base.errors import EngineError

ALPHA = 0.005  # relative accuracy of every quantile
ZERO_THRESHOLD = 1e-9
MAX_MAGNITUDE = 1e9
QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}
FEATURES = {"observation.state": "observation.state_mask", "action": "action_mask"}
NORM_EPS = 1e-8

_GAMMA = (1 + ALPHA) / (1 - ALPHA)
_LOG_GAMMA = np.log(_GAMMA)
_KMIN = int(np.ceil(np.log(ZERO_THRESHOLD) / _LOG_GAMMA))
_KMAX = int(np.ceil(np.log(MAX_MAGNITUDE) / _LOG_GAMMA))
_K = _KMAX - _KMIN + 1  # buckets per sign
_NB = 2 * _K + 1  # negative buckets (descending magnitude), zero, positive buckets (ascending)


def _bucket_ids(x: np.ndarray) -> np.ndarray:
    """Bucket of each value, ordered like the values: negatives, zero, positives."""
    mag = np.abs(x)
    small = mag < ZERO_THRESHOLD
    k = np.ceil(np.log(np.where(small, 1.0, mag)) / _LOG_GAMMA).astype(np.int64)
    j = np.clip(k, _KMIN, _KMAX) - _KMIN
    ids = np.where(x > 0, _K + 1 + j, _K - 1 - j)
    return np.where(small, _K, ids)


def _bucket_values() -> np.ndarray:
    j = np.arange(_K)
    k = j + _KMIN
    pos = 2.0 * _GAMMA**k / (_GAMMA + 1.0)  # the value with relative error <= ALPHA to its whole bucket
    return np.concatenate([-pos[::-1], [0.0], pos])


_VALUES = _bucket_values()


@dataclass
class FeatureStats:
    """Mergeable per-dim statistics of one feature (D dims) over unmasked entries."""

    dims: int
    count: np.ndarray = field(init=False)
    mean: np.ndarray = field(init=False)
    m2: np.ndarray = field(init=False)
    min: np.ndarray = field(init=False)
    max: np.ndarray = field(init=False)
    sketch: np.ndarray = field(init=False)  # (D, _NB) bucket counts
    frames: int = 0

    def __post_init__(self) -> None:
        d = self.dims
        self.count = np.zeros(d, dtype=np.int64)
        self.mean = np.zeros(d)
        self.m2 = np.zeros(d)
        self.min = np.full(d, np.inf)
        self.max = np.full(d, -np.inf)
        self.sketch = np.zeros((d, _NB), dtype=np.int64)

    def add(self, x: np.ndarray, mask: np.ndarray) -> None:
        """x: (N, D) values; mask: (N, D) bool, True where the entry counts. The sketch's counts are added in
        place (a D x 8,291 array: a batch's own copy of it would cost more than the batch)."""
        x = np.asarray(x, dtype=np.float64)
        mask = np.asarray(mask, dtype=bool) & np.isfinite(x)
        n = mask.sum(axis=0)
        safe = np.where(mask, x, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(n > 0, safe.sum(axis=0) / np.maximum(n, 1), 0.0)
        m2 = (np.where(mask, x - mean, 0.0) ** 2).sum(axis=0)  # two-pass within the batch
        lo = np.where(mask, x, np.inf).min(axis=0) if len(x) else np.full(self.dims, np.inf)
        hi = np.where(mask, x, -np.inf).max(axis=0) if len(x) else np.full(self.dims, -np.inf)
        self._merge_moments(n.astype(np.int64), mean, m2, lo, hi, len(x))
        rows, cols = np.nonzero(mask)
        if len(rows):
            ids, counts = np.unique(_bucket_ids(x[rows, cols]) + cols * _NB, return_counts=True)
            self.sketch.reshape(-1)[ids] += counts  # unique ids: one increment each

    def merge(self, other: FeatureStats) -> FeatureStats:
        if other.dims != self.dims:
            raise ValueError(f"cannot merge stats of {other.dims} dims into {self.dims}")
        self._merge_moments(other.count, other.mean, other.m2, other.min, other.max, other.frames)
        self.sketch += other.sketch
        return self

    def _merge_moments(self, count, mean_b, m2_b, lo, hi, frames: int) -> None:
        """Chan et al.'s pairwise update of count, mean and M2, and the exact min, max and frames."""
        na, nb = self.count.astype(np.float64), count.astype(np.float64)
        n = na + nb
        with np.errstate(invalid="ignore", divide="ignore"):
            delta = mean_b - self.mean
            mean = np.where(n > 0, self.mean + delta * np.where(n > 0, nb / n, 0.0), 0.0)
            m2 = self.m2 + m2_b + np.where(n > 0, delta**2 * na * nb / np.where(n > 0, n, 1.0), 0.0)
        self.mean, self.m2 = mean, m2
        self.count = self.count + count
        self.min = np.minimum(self.min, lo)
        self.max = np.maximum(self.max, hi)
        self.frames += frames

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.where(self.count > 0, self.m2 / np.maximum(self.count, 1), 0.0))

    def quantile(self, q: float) -> np.ndarray:
        """Per dim: the value of rank floor(q (n - 1)), within ALPHA relative error; 0 where n = 0."""
        out = np.zeros(self.dims)
        cum = np.cumsum(self.sketch, axis=1)
        for d in np.nonzero(self.count > 0)[0]:
            rank = int(np.floor(q * (self.count[d] - 1)))
            b = int(np.searchsorted(cum[d], rank, side="right"))
            out[d] = np.clip(_VALUES[b], self.min[d], self.max[d])  # never outside the data
        return out

    def summary(self) -> dict:
        has = self.count > 0
        s = {
            "min": np.where(has, self.min, 0.0).tolist(),
            "max": np.where(has, self.max, 0.0).tolist(),
            "mean": np.where(has, self.mean, 0.0).tolist(),
            "std": self.std.tolist(),
            "count": [int(self.frames)],
        }
        for name, q in QUANTILES.items():
            s[name] = self.quantile(q).tolist()
        return s


# --- the dataset ------------------------------------------------------------------------------------------


SCALARS = ("timestamp", "frame_index", "episode_index", "index", "task_index", "source_timestamp_ns")
EPISODE_STATS = ("min", "max", "mean", "std", "count", *QUANTILES)
EPISODE_ROW_GROUP = 128  # meta/episodes rows per row group: a reader of one episode's stats decodes 128


def episode_summary(t) -> dict[str, list]:
    """One episode's `stats/<feature>/<stat>` columns, as LeRobot v3 writes them in meta/episodes: min, max,
    mean, population std and count over every frame (masked dims are 0 throughout, so their statistics are
    0), and exact quantiles (the value of rank floor(q (n - 1)))."""
    n = t.num_rows
    out: dict[str, list] = {}
    vectors = (*FEATURES, *FEATURES.values())  # the masks too: LeRobot keeps statistics of every feature
    for key in (*vectors, *SCALARS):
        col = t.column(key)
        x = (
            np.stack(col.to_numpy(zero_copy_only=False)) if key in vectors else col.to_numpy()[:, None]
        ).astype(np.float64)
        srt = np.sort(x, axis=0)
        values = {
            "min": srt[0],
            "max": srt[-1],
            "mean": x.mean(axis=0),
            "std": x.std(axis=0),
            "count": np.array([n]),
        }
        for name, q in QUANTILES.items():
            values[name] = srt[int(np.floor(q * (n - 1)))]
        for stat in EPISODE_STATS:
            v = values[stat]
            out[f"stats/{key}/{stat}"] = [int(c) for c in v] if stat == "count" else v.tolist()
    return out


def summaries_table(summaries: list[dict]) -> pa.Table:
    """Episode summaries (episode_summary's dicts, with their `episode_index`) as meta/episodes columns."""
    cols = {"episode_index": pa.array([s.pop("episode_index") for s in summaries], pa.int64())}
    for name in summaries[0] if summaries else ():
        typ = pa.list_(pa.int64() if name.endswith("/count") else pa.float64())
        cols[name] = pa.array([s[name] for s in summaries], typ)
    return pa.table(cols)


def file_stats(path: Path, dims: int, side: str) -> tuple[dict[str, FeatureStats], int]:
    """One data file's statistics, a row group at a time (one episode in our packed files), and the number
    of episodes in it. Each episode's own summary goes, in row order, to the parquet file `side` in row
    groups of EPISODE_ROW_GROUP episodes: memory holds one row group of rows and one of summaries, however
    many episodes the file packs (a summary is about 100 KiB as Python lists: a packed file of 10,000
    episodes would otherwise come back to the driver as 1 GB). A work unit: files are summed on the
    executor, then merged in file order."""
    acc = {k: FeatureStats(dims) for k in FEATURES}
    pending: list[dict] = []
    episodes, writer = 0, None
    try:
        f = pq.ParquetFile(path)
        for g in range(f.num_row_groups):
            t = f.read_row_group(g, columns=[*FEATURES, *FEATURES.values(), *SCALARS])
            _add(acc, t, dims)
            ep = t.column("episode_index").to_numpy()
            cuts = [0, *(np.flatnonzero(np.diff(ep)) + 1).tolist(), len(ep)]
            for a, b in zip(cuts[:-1], cuts[1:], strict=False):
                if b > a:
                    pending.append({"episode_index": int(ep[a])} | episode_summary(t.slice(a, b - a)))
            if len(pending) >= EPISODE_ROW_GROUP or (g == f.num_row_groups - 1 and pending):
                part = summaries_table(pending)
                writer = writer or pq.ParquetWriter(side, part.schema)
                writer.write_table(part, row_group_size=EPISODE_ROW_GROUP)
                episodes += part.num_rows
                pending = []
    except (OSError, ValueError, KeyError) as e:
        raise EngineError(f"{path}: cannot read for statistics: {e}") from None
    finally:
        if writer is not None:
            writer.close()
    return acc, episodes


def accumulate(
    files: list[Path],
    dims: int,
    progress=None,
    executor: str = "local",
    workers: int | None = None,
    on_episodes=None,
) -> dict[str, FeatureStats]:
    """One pass over the data files: per-file statistics (on the executor), merged in file order, so the
    result does not depend on the executor or the worker count. `on_episodes(table)` gets each file's
    episode summaries (summaries_table's columns), a row group at a time, in row order, as the file
    arrives; their side files (hidden siblings of the data files, so a killed run's are cleaned as
    temporaries) are removed once read."""
    from dataengine.base.executors import run_units

    acc = {k: FeatureStats(dims) for k in FEATURES}
    sides = [tmp_name(p.with_name(p.name + ".episode-stats")) for p in files]
    units = ((path, dims, str(side)) for path, side in zip(files, sides, strict=True))
    try:
        for i, (part, episodes) in enumerate(run_units(file_stats, units, executor, workers)):
            for k in FEATURES:
                acc[k].merge(part[k])
            if episodes:
                pf = pq.ParquetFile(sides[i])
                for g in range(pf.num_row_groups):
                    if on_episodes is not None:
                        on_episodes(pf.read_row_group(g))
            sides[i].unlink(missing_ok=True)
            if progress:
                progress(i + 1, len(files))
    finally:
        for side in sides:
            side.unlink(missing_ok=True)
    return acc


def _add(acc: dict, t, dims: int) -> None:
    for key, mkey in FEATURES.items():
        x = np.stack(t.column(key).to_numpy(zero_copy_only=False)) if t.num_rows else np.zeros((0, dims))
        m = (
            np.stack(t.column(mkey).to_numpy(zero_copy_only=False))
            if t.num_rows
            else np.zeros((0, dims), bool)
        )
        acc[key].add(x, m)


def normalization(acc: dict[str, FeatureStats], layout: dict, profile: str, stats_sha256: str) -> dict:
    """What the loader applies, per feature and dim; identity dims (6-D rotation, gripper) pass through."""
    identity = np.zeros(acc["action"].dims, dtype=bool)
    for seg in layout["segments"]:
        if seg["normalization"] == "identity":
            identity[seg["start"] : seg["stop"]] = True
    out: dict = {
        "profile": profile,
        "eps": NORM_EPS,
        "stats_sha256": stats_sha256,
        "identity": identity.tolist(),
        "features": {},
    }
    for key, a in acc.items():
        lo, hi = a.quantile(QUANTILES["q01"]), a.quantile(QUANTILES["q99"])
        out["features"][key] = {
            "mask": (a.count > 0).tolist(),
            "quantile": {"low": lo.tolist(), "high": hi.tolist()},
            "mean_std": {"mean": np.where(a.count > 0, a.mean, 0.0).tolist(), "std": a.std.tolist()},
        }
    return out


def compute(root: Path, progress=None, executor: str = "local", workers: int | None = None) -> dict:
    """Recompute meta/stats.json and meta/normalization.json from the dataset's data files."""
    from dataengine.dataset import format as fmt
    from dataengine.dataset.meta import DatasetMeta

    root = Path(root)
    ds = DatasetMeta(root)
    layout, profile = ds.layout, ds.profile.name
    files = ds.data_files()
    columns = EpisodeStatsWriter(root)  # meta/episodes gains each episode's stats/ columns as files arrive
    try:
        acc = accumulate(files, layout["dims"], progress, executor, workers, columns.push)
        columns.close()
    finally:
        columns.abort()
    stats = {}
    for key, a in acc.items():
        if a.frames:  # numbers only, so LeRobot's loader (which makes every leaf an array) reads it as is
            stats[key] = a.summary() | {
                "count_per_dim": a.count.tolist(),
                "quantile_relative_error": [ALPHA],
                "quantile_zero_threshold": [ZERO_THRESHOLD],
            }
    text = json.dumps(stats, indent=1) + "\n"
    write_text(root / fmt.STATS, text)
    norm = normalization(acc, layout, profile, hashlib.sha256(text.encode()).hexdigest())
    write_text(root / fmt.NORMALIZATION, json.dumps(norm, indent=1) + "\n")
    return {"frames": int(acc["action"].frames), "files": len(files), "profile": profile}


class EpisodeStatsWriter:
    """Adds each episode's `stats/<feature>/<stat>` columns to meta/episodes as the summaries arrive, in
    episode order (tables of summaries_table's columns, of any length): a row group of EPISODE_ROW_GROUP
    rows at a time (memory holds one row group), each file published atomically once its last row is in.
    Columns it wrote before are replaced."""

    def __init__(self, root: Path):
        self.group = EPISODE_ROW_GROUP
        self.queue = [
            f for f in sorted((Path(root) / "meta" / "episodes").glob("chunk-*/file-*.parquet")) if _rows(f)
        ]
        self.path: Path | None = None
        self.writer = None

    def _open(self) -> None:
        if not self.queue:
            raise EngineError("meta/episodes: the data files hold more episodes than it lists")
        self.path = self.queue.pop(0)
        t = pq.ParquetFile(self.path).read()
        self.base = t.select([c for c in t.column_names if not c.startswith("stats/")])
        self.order = self.base.column("episode_index").to_numpy()
        self.pos, self.pending = 0, []
        self.tmp = tmp_name(self.path)

    def push(self, summaries: pa.Table) -> None:
        while summaries.num_rows:
            if self.path is None:
                self._open()
            at = self.pos + sum(p.num_rows for p in self.pending)
            take = min(summaries.num_rows, len(self.order) - at, self.group - (at - self.pos))
            got = summaries.column("episode_index").to_numpy()[:take]
            want = self.order[at : at + take]
            if not np.array_equal(got, want):
                k = int(np.flatnonzero(got != want)[0])
                raise EngineError(
                    f"{self.path}: row {at + k} is episode {want[k]}, but the data files hold episode "
                    f"{got[k]} next"
                )
            self.pending.append(summaries.slice(0, take).drop_columns(["episode_index"]))
            summaries = summaries.slice(take)
            if at + take - self.pos == self.group or at + take == len(self.order):
                self._flush()

    def _flush(self) -> None:
        stats = pa.concat_tables(self.pending)
        part = self.base.slice(self.pos, stats.num_rows)
        for name in stats.column_names:
            part = part.append_column(name, stats.column(name))
        if self.writer is None:
            self.writer = pq.ParquetWriter(self.tmp, part.schema)
        self.writer.write_table(part, row_group_size=self.group)
        self.pos += stats.num_rows
        self.pending = []
        if self.pos == len(self.order):
            self.writer.close()
            self.writer = None
            commit(self.tmp, self.path)
            self.path = None

    def close(self) -> None:
        if self.path is not None or self.queue:
            left = self.order[self.pos] if self.path is not None else "?"
            raise EngineError(f"meta/episodes: episode {left} has no rows in the data files")

    def abort(self) -> None:
        """After an error: no temporary left behind (a finished writer has none)."""
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        if self.path is not None:
            self.tmp.unlink(missing_ok=True)


def _rows(path: Path) -> int:
    return pq.ParquetFile(path).metadata.num_rows
