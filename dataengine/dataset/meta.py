"""`DatasetMeta`: a written dataset's metadata, read once and typed, in the manner of LeRobot's
`LeRobotDatasetMetadata`. It answers where episode k's rows and frames are, for packed files (many
episodes per file) and one-episode files alike. Every engine module that reads a written dataset goes
through it; a missing or damaged file is one EngineError naming it."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from dataengine.base.errors import EngineError
from dataengine.dataset import format as fmt


@dataclass(frozen=True)
class VideoSpan:
    """One episode's frames inside a (packed) video file: [from_timestamp, to_timestamp) seconds."""

    path: Path
    from_timestamp: float
    to_timestamp: float


@dataclass(frozen=True)
class EpisodeMeta:
    index: int
    length: int
    task: str
    from_index: int  # global row range [from_index, to_index)
    to_index: int
    data_path: Path
    data_row: int  # the episode's first row inside data_path
    videos: dict[str, VideoSpan]  # view -> span


@dataclass(frozen=True)
class Profile:
    """The one training profile a dataset holds (canonical.json)."""

    name: str
    embodiment: str
    state_mask: np.ndarray
    action_mask: np.ndarray
    control: dict
    control_hz: float
    thresholds: dict
    urdf: dict | None
    robot: dict = field(default_factory=dict)  # name, arms, base (datasets written before it: empty)


def _json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise EngineError(f"{path}: missing (not a converted dataset?)") from None
    except (OSError, ValueError) as e:
        raise EngineError(f"{path}: unreadable ({type(e).__name__}: {e})") from None


def _table(path: Path, columns: list[str] | None = None, skip_prefix: str | None = None):
    from dataengine.base.tables import read_table, schema_names

    if skip_prefix is not None:
        columns = [c for c in schema_names(path) if not c.startswith(skip_prefix)]
    return read_table(path, columns)


class DatasetMeta:
    """A converted dataset's metadata. info.json and canonical.json are read on opening; the rest (episodes,
    tasks, stats, normalisation, manifest) when first asked for, then kept."""

    def __init__(self, root: Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise EngineError(f"{self.root}: not a converted dataset (no such directory)")
        self.info = _json(self.root / fmt.INFO)
        self.canonical = _json(self.root / fmt.CANONICAL)
        try:
            self.fps = float(self.info["fps"])
            self.total_frames = int(self.info["total_frames"])
            self.total_episodes = int(self.info["total_episodes"])
            self.layout = self.canonical["layout"]
            name, p = next(iter(self.canonical["profiles"].items()))
            self.profile = Profile(
                name=name,
                embodiment=str(p.get("embodiment")),
                state_mask=np.asarray(p["state_mask"], dtype=bool),
                action_mask=np.asarray(p["action_mask"], dtype=bool),
                control=p.get("control") or {},
                control_hz=float(p.get("control_hz") or self.fps),
                thresholds=p.get("thresholds") or {},
                urdf=p.get("urdf"),
                robot=p.get("robot") or {},
            )
        except (KeyError, TypeError, ValueError, StopIteration) as e:
            raise EngineError(f"{self.root}: meta/info.json or canonical.json lacks {e}") from None

    def __repr__(self) -> str:
        return f"DatasetMeta({str(self.root)!r}, {self.total_episodes} episodes, {self.total_frames} frames)"

    @property
    def hours(self) -> float:
        return self.total_frames / self.fps / 3600

    @property
    def video_keys(self) -> list[str]:
        return sorted(k for k, f in self.info["features"].items() if f.get("dtype") == "video")

    def path(self, rel: str) -> Path:
        return self.root / rel

    # --- episodes -----------------------------------------------------------------------------------------

    @cached_property
    def episode_rows(self) -> list[dict]:
        """meta/episodes as dicts, by episode_index (every meta/episodes file, in file order)."""
        files = sorted((self.root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
        if not files:
            raise EngineError(f"{self.root / 'meta' / 'episodes'}: missing (not a converted dataset?)")
        rows = [r for f in files for r in _table(f, skip_prefix="stats/").to_pylist()]  # not the statistics
        return sorted((r for r in rows if r.get("length")), key=lambda r: r["episode_index"])

    @cached_property
    def episodes(self) -> list[EpisodeMeta]:
        rows = self.episode_rows
        first_index: dict[tuple, int] = {}  # data file -> global index of its first row
        for r in rows:
            key = (r["data/chunk_index"], r["data/file_index"])
            first_index[key] = min(first_index.get(key, r["dataset_from_index"]), r["dataset_from_index"])
        out = []
        for r in rows:
            key = (r["data/chunk_index"], r["data/file_index"])
            videos = {}
            for vkey in self.video_keys:
                if r.get(f"videos/{vkey}/chunk_index") is None:
                    continue
                loc = fmt.FileLocation(r[f"videos/{vkey}/chunk_index"], r[f"videos/{vkey}/file_index"])
                videos[fmt.view_of_key(vkey)] = VideoSpan(
                    self.root / loc.video_path(vkey),
                    float(r[f"videos/{vkey}/from_timestamp"]),
                    float(r[f"videos/{vkey}/to_timestamp"]),
                )
            out.append(
                EpisodeMeta(
                    index=int(r["episode_index"]),
                    length=int(r["length"]),
                    task=(r.get("tasks") or [""])[0],
                    from_index=int(r["dataset_from_index"]),
                    to_index=int(r["dataset_to_index"]),
                    data_path=self.root / fmt.FileLocation(*key).data_path(),
                    data_row=int(r["dataset_from_index"]) - first_index[key],
                    videos=videos,
                )
            )
        return out

    def episode(self, k: int) -> EpisodeMeta:
        eps = self.episodes
        if not 0 <= k < len(eps) or eps[k].index != k:
            match = [e for e in eps if e.index == k]
            if not match and not eps:
                raise EngineError(f"{self.root}: nothing was retained ({self._rejections()})")
            if not match:
                raise EngineError(
                    f"{self.root}: no episode {k} (the dataset has {len(eps)}: 0..{len(eps) - 1})"
                )
            return match[0]
        return eps[k]

    def _rejections(self) -> str:
        """Why the source episodes were rejected, from the manifest: `6 rejected: t3_stationary x6; ...`."""
        try:
            rows = self.manifest_columns(["status", "reason"])
        except (OSError, ValueError, KeyError, EngineError):
            return "no manifest says why"
        counts: dict[str, int] = {}
        for r in rows:
            if r["status"] != "retained":
                counts[r["reason"]] = counts.get(r["reason"], 0) + 1
        reasons = ", ".join(f"{k} x{v}" for k, v in sorted(counts.items())) or "no source episode"
        return f"{sum(counts.values())} rejected: {reasons}; every reason is in {self.path(fmt.MANIFEST)}"

    def data_files(self) -> list[Path]:
        """Every data file, in order (each once, however many episodes it packs)."""
        return sorted({e.data_path for e in self.episodes})

    def video_files(self) -> list[Path]:
        return sorted({s.path for e in self.episodes for s in e.videos.values()})

    # --- the other metadata -------------------------------------------------------------------------------

    @cached_property
    def tasks(self) -> dict[str, int]:
        t = _table(self.root / fmt.TASKS)
        text = "__index_level_0__" if "__index_level_0__" in t.column_names else "task"
        return dict(zip(t.column(text).to_pylist(), t.column("task_index").to_pylist(), strict=True))

    @cached_property
    def stats(self) -> dict:
        return _json(self.root / fmt.STATS)

    @cached_property
    def normalization(self) -> dict:
        return _json(self.root / fmt.NORMALIZATION)

    @cached_property
    def manifest(self) -> list[dict]:
        return _table(self.root / fmt.MANIFEST).to_pylist()

    def manifest_columns(self, columns: list[str]) -> list[dict]:
        return _table(self.root / fmt.MANIFEST, columns).to_pylist()

    @cached_property
    def contract_text(self) -> str:
        try:
            return (self.root / fmt.CONTRACT).read_text()
        except OSError as e:
            raise EngineError(f"{self.root / fmt.CONTRACT}: unreadable ({e.strerror})") from None

    @cached_property
    def contract_sha256(self) -> str:
        try:
            return (self.root / fmt.CONTRACT_SHA).read_text().strip()
        except OSError as e:
            raise EngineError(f"{self.root / fmt.CONTRACT_SHA}: unreadable ({e.strerror})") from None

    def retained_row(self, k: int) -> dict:
        row = next(
            (r for r in self.manifest if r.get("episode_index") == k and r["status"] == "retained"), None
        )
        if row is None:
            raise EngineError(f"{self.root}: episode {k} has no retained row in {fmt.MANIFEST}")
        return row


class EpisodeRows:
    """Reads episodes' rows out of (packed) data files: only the row groups that hold the episode, through
    a small cache of open files. Checks that the rows it returns are the episode's (episode_index)."""

    def __init__(self, cache: int = 8):
        self.cache = cache
        self._files: dict[Path, object] = {}

    def _file(self, path: Path):
        import pyarrow.parquet as pq

        f = self._files.pop(path, None)
        if f is None:
            try:
                f = pq.ParquetFile(path)
            except FileNotFoundError:
                raise EngineError(f"{path}: missing") from None
            except Exception as e:  # pyarrow raises several kinds for a damaged footer
                raise EngineError(f"{path}: unreadable parquet ({type(e).__name__}: {e})") from None
        self._files[path] = f  # most recently used last
        while len(self._files) > self.cache:
            self._files.pop(next(iter(self._files)))
        return f

    def read(self, ep: EpisodeMeta, columns: list[str]):
        """The episode's rows (a pyarrow Table) with these columns."""
        import pyarrow as pa

        f = self._file(ep.data_path)
        md = f.metadata
        start, stop = ep.data_row, ep.data_row + ep.length
        groups, offset, first = [], 0, None
        for g in range(md.num_row_groups):
            n = md.row_group(g).num_rows
            if offset < stop and offset + n > start:
                groups.append(g)
                first = offset if first is None else first
            offset += n
        if stop > offset:
            raise EngineError(
                f"{ep.data_path}: episode {ep.index}: rows {start}..{stop} past the file's {offset} rows"
            )
        want = list(dict.fromkeys([*columns, "episode_index"]))
        try:
            t = f.read_row_groups(groups, columns=want)
        except (OSError, pa.ArrowException) as e:
            raise EngineError(f"{ep.data_path}: unreadable parquet ({type(e).__name__}: {e})") from None
        t = t.slice(start - first, ep.length)
        epi = t.column("episode_index").to_numpy()
        if len(epi) and not (epi == ep.index).all():
            raise EngineError(
                f"{ep.data_path}: episode {ep.index}: its rows hold episode_index {int(epi[epi != ep.index][0])}"
            )
        return t.select(columns)


def vectors(table, column: str) -> np.ndarray:
    """A fixed-size-list column as an (n, dims) float64 array."""
    n = table.num_rows
    c = table.column(column).combine_chunks()
    return c.values.to_numpy(zero_copy_only=False).reshape(n, -1).astype(np.float64)
