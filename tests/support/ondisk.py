"""Reading a written dataset the way LeRobot v3 does, independently of the engine's reader: meta/episodes
gives each episode's data file and global row range, and per view its video file and [from, to) seconds.
Tests use it to check what the writer produced (and the mutation suite to plant defects in one episode)."""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np
import pyarrow.parquet as pq


def info(ds: Path) -> dict:
    return json.loads((ds / "meta/info.json").read_text())


def episodes(ds: Path) -> list[dict]:
    rows = []
    for f in sorted((ds / "meta/episodes").glob("chunk-*/file-*.parquet")):
        rows += [r for r in pq.read_table(f).to_pylist() if r.get("length") is not None]
    return sorted(rows, key=lambda r: r["episode_index"])


def data_file(ds: Path, episode: int) -> Path:
    e = episodes(ds)[episode]
    return ds / info(ds)["data_path"].format(
        chunk_index=e["data/chunk_index"], file_index=e["data/file_index"]
    )


def row_range(ds: Path, episode: int) -> tuple[int, int]:
    """The episode's rows inside its data file: [start, stop)."""
    eps = episodes(ds)
    e = eps[episode]
    key = (e["data/chunk_index"], e["data/file_index"])
    first = min(x["dataset_from_index"] for x in eps if (x["data/chunk_index"], x["data/file_index"]) == key)
    start = e["dataset_from_index"] - first
    return start, start + e["length"]


def episode_table(ds: Path, episode: int):
    a, b = row_range(ds, episode)
    return pq.read_table(data_file(ds, episode)).slice(a, b - a)


def video_file(ds: Path, episode: int, view: str) -> Path:
    e = episodes(ds)[episode]
    key = f"observation.images.{view}"
    return ds / info(ds)["video_path"].format(
        video_key=key, chunk_index=e[f"videos/{key}/chunk_index"], file_index=e[f"videos/{key}/file_index"]
    )


def span(ds: Path, episode: int, view: str) -> tuple[float, float]:
    e = episodes(ds)[episode]
    key = f"observation.images.{view}"
    return e[f"videos/{key}/from_timestamp"], e[f"videos/{key}/to_timestamp"]


def episode_frames(ds: Path, episode: int, view: str) -> tuple[list, str]:
    """Decoded frames presented in the episode's [from, to) of its video file, and the file's codec."""
    a, b = span(ds, episode, view)
    with av.open(str(video_file(ds, episode, view))) as c:
        s = c.streams.video[0]
        codec = s.codec_context.name
        frames = [f for f in c.decode(s) if a - 1e-4 <= float(f.pts * f.time_base) < b - 1e-4]
    return frames, codec


def vectors(table, column: str) -> np.ndarray:
    return np.stack(table.column(column).to_numpy(zero_copy_only=False))
