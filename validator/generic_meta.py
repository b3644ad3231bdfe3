"""A LeRobot dataset this engine did not write (codebase v2.0, v2.1 or v3.0), as its metadata files give it:
`load` reads them (what does not read is a meta.files finding), `path_of` fills its path templates."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq

from .dataset import read_tasks
from .registry import FOREIGN, check
from .report import Failure

VERSIONS = ("v2.0", "v2.1", "v3.0")
OURS = ("meta/canonical.json", "meta/contract.yaml", "meta/manifest.parquet")
INDEX_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")
REQUIRED = {
    "v3.0": ("meta/episodes", "meta/tasks.parquet", "meta/stats.json"),
    "v2.1": ("meta/episodes.jsonl", "meta/tasks.jsonl", "meta/episodes_stats.jsonl"),
    "v2.0": ("meta/episodes.jsonl", "meta/tasks.jsonl", "meta/stats.json"),
}
TEMPLATE_FIELDS = ("episode_chunk", "episode_index", "video_key", "chunk_index", "file_index")


@dataclass
class Foreign:
    root: Path
    info: dict | None = None
    episodes: list[dict] | None = None  # sorted by episode_index
    tasks: dict[str, int] | None = None
    stats: dict | None = None  # stats.json (v2.0, v3.0)
    episode_stats: dict[int, dict] = field(default_factory=dict)  # episode -> feature -> stat -> values
    stats_file: str = ""  # where the per-episode statistics live
    problems: list[Failure] = field(default_factory=list)

    @property
    def name(self) -> str:
        return str(self.root)

    @property
    def version(self) -> str:
        return str((self.info or {}).get("codebase_version"))

    @property
    def fps(self) -> float:
        return float(self.info["fps"])


def _jsonl(path: Path) -> list[dict]:
    rows = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except ValueError as e:
                raise ValueError(f"line {k}: {e}") from None
    return rows


def _v3_episodes(path: Path) -> tuple[list[dict], dict[int, dict]]:
    rows, stats = [], {}
    for f in sorted(path.glob("chunk-*/file-*.parquet")):
        for r in pq.read_table(f).to_pylist():
            e = r.get("episode_index")
            per = stats.setdefault(e, {})
            for k in [k for k in r if k.startswith("stats/")]:
                feature, _, stat = k[len("stats/") :].rpartition("/")
                if r[k] is not None:
                    per.setdefault(feature, {})[stat] = r.pop(k)
                else:
                    r.pop(k)
            rows.append(r)
    return rows, stats


@check(
    "meta.files", level="dataset", kinds=(FOREIGN,), reads="meta/info.json and its version's metadata files"
)
def load(root: Path) -> Foreign:
    ds = Foreign(Path(root))

    def problem(rel, expected, actual):
        ds.problems.append(Failure("meta.files", ds.name, None, rel, expected, actual))

    try:
        ds.info = json.loads((ds.root / "meta/info.json").read_text())
        if not isinstance(ds.info, dict):
            raise ValueError(f"a JSON {type(ds.info).__name__}, not an object")
    except (OSError, ValueError) as e:
        problem("meta/info.json", "a readable JSON object", f"{type(e).__name__}: {e}")
        ds.info = None
        return ds
    if ds.version not in VERSIONS:
        return ds  # schema.info names the version
    for rel in REQUIRED[ds.version]:
        p = ds.root / rel
        present = (
            p.is_dir() and any(p.glob("chunk-*/file-*.parquet")) if rel == "meta/episodes" else p.is_file()
        )
        if not present:
            problem(rel, "the file", "missing")
            continue
        try:
            if rel == "meta/episodes":
                ds.episodes, ds.episode_stats = _v3_episodes(p)
                ds.stats_file = "meta/episodes stats/"
            elif rel == "meta/tasks.parquet":
                ds.tasks = read_tasks(p)
            elif rel.endswith("stats.json"):
                ds.stats = json.loads(p.read_text())
            elif rel == "meta/episodes.jsonl":
                ds.episodes = _jsonl(p)
            elif rel == "meta/tasks.jsonl":
                ds.tasks = {r["task"]: int(r["task_index"]) for r in _jsonl(p)}
            elif rel == "meta/episodes_stats.jsonl":
                ds.episode_stats = {int(r["episode_index"]): r["stats"] for r in _jsonl(p)}
                ds.stats_file = rel
        except Exception as e:  # any parse error of any of the formats is the same finding
            problem(rel, "a readable file", f"{type(e).__name__}: {e}")
    if ds.episodes is not None:
        bad = [
            r
            for r in ds.episodes
            if not isinstance(r.get("episode_index"), int)
            or not isinstance(r.get("length"), int)
            or r["length"] < 0
        ]
        if bad:
            problem(
                REQUIRED[ds.version][0], "episode_index and length on every row", f"{len(bad)} rows without"
            )
            ds.episodes = None
        else:
            ds.episodes.sort(key=lambda r: r["episode_index"])
    return ds


def hw_of(f: dict) -> tuple[int, int] | None:
    """(height, width) of a video/image feature, whichever order its names give ([h, w, c] or [c, h, w])."""
    shape, names = f.get("shape") or [], f.get("names") or []
    if len(shape) != 3:
        return None
    if isinstance(names, list) and "height" in names and "width" in names:
        return int(shape[names.index("height")]), int(shape[names.index("width")])
    return (int(shape[1]), int(shape[2])) if shape[0] in (1, 3, 4) else (int(shape[0]), int(shape[1]))


def path_of(template: str, info: dict, e: dict, key: str | None = None) -> str:
    k = int(e["episode_index"])
    fields = {
        "episode_chunk": k // int(info.get("chunks_size") or 1000),
        "episode_index": k,
        "video_key": key,
        "chunk_index": e.get(f"videos/{key}/chunk_index" if key else "data/chunk_index", 0),
        "file_index": e.get(f"videos/{key}/file_index" if key else "data/file_index", 0),
    }
    return template.format_map(fields)
