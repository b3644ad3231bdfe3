"""Loading a dataset directory for checking: every metadata file, each problem a `meta.files` failure."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq
import yaml

from .registry import OURS, check
from .report import Failure

EPISODES_DIR = "meta/episodes"  # chunk-XXX/file-YYY.parquet, as many as the dataset has
REQUIRED = (
    "meta/info.json",
    "meta/canonical.json",
    "meta/contract.yaml",
    "meta/stats.json",
    "meta/tasks.parquet",
    "meta/manifest.parquet",
    EPISODES_DIR,
)


@dataclass
class Dataset:
    root: Path
    info: dict | None = None
    canonical: dict | None = None
    contract: dict | None = None
    stats: dict | None = None
    tasks: dict[str, int] | None = None  # task string -> task_index
    manifest: list[dict] | None = None
    episodes: list[dict] | None = None
    problems: list[Failure] = field(default_factory=list)

    @property
    def name(self) -> str:
        return str(self.root)

    @property
    def fps(self) -> float:
        return float(self.info["fps"])

    @property
    def profile(self) -> dict | None:
        profiles = (self.canonical or {}).get("profiles") or {}
        return next(iter(profiles.values()), None)


def read_tasks(path: Path) -> dict[str, int]:
    t = pq.ParquetFile(path).read()
    cols = t.column_names
    text_col = next((c for c in ("__index_level_0__", "task") if c in cols), None)
    if text_col is None or "task_index" not in cols:
        raise ValueError(f"columns {cols}: no task text and task_index")
    return dict(zip(t.column(text_col).to_pylist(), t.column("task_index").to_pylist(), strict=True))


def _episodes(path: Path) -> list[dict]:
    """Every episode's row without its `stats/` columns (an episode's check reads its own, see
    stats_check.stored_episode_stats), with where it is: `meta/_file` and `meta/_row`."""
    rows = []
    for f in sorted(path.glob("chunk-*/file-*.parquet")):
        names = pq.ParquetFile(f).schema_arrow.names
        t = pq.ParquetFile(f).read(columns=[c for c in names if not c.startswith("stats/")])
        rel = f"{EPISODES_DIR}/{f.relative_to(path).as_posix()}"
        rows += [
            r | {"meta/_file": rel, "meta/_row": k}
            for k, r in enumerate(t.to_pylist())
            if r.get("length") is not None
        ]
    return rows


# libyaml's parser where PyYAML has it: the pure-Python one took ~30 ms per run, a shard's fixed cost
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@check("meta.files", level="dataset", kinds=(OURS,), reads="every meta/ file of ours")
def load(root: Path) -> Dataset:
    ds = Dataset(Path(root))
    readers = {
        "meta/info.json": ("info", lambda p: json.loads(p.read_text())),
        "meta/canonical.json": ("canonical", lambda p: json.loads(p.read_text())),
        "meta/contract.yaml": ("contract", lambda p: yaml.load(p.read_text(), Loader=_YAML_LOADER)),
        "meta/stats.json": ("stats", lambda p: json.loads(p.read_text())),
        "meta/tasks.parquet": ("tasks", read_tasks),
        "meta/manifest.parquet": ("manifest", lambda p: pq.ParquetFile(p).read().to_pylist()),
        EPISODES_DIR: ("episodes", _episodes),
    }
    for rel, (attr, read) in readers.items():
        p = ds.root / rel
        if not (p.is_dir() and any(p.glob("chunk-*/file-*.parquet")) if rel == EPISODES_DIR else p.is_file()):
            ds.problems.append(Failure("meta.files", ds.name, None, rel, "the file", "missing"))
            continue
        try:
            setattr(ds, attr, read(p))
        except Exception as e:  # any parse error of any of the formats is the same finding
            ds.problems.append(
                Failure("meta.files", ds.name, None, rel, "a readable file", f"{type(e).__name__}: {e}")
            )
    return ds
