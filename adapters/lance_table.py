"""Lance tables with a LeRobot v3.0 schema (Hy-Embodied-0.5's VLA data: `table_000` .. `table_021`),
through `lance` (pylance, the `[lance]` extra).

A source is one table: a Lance dataset directory whose metadata sits beside its data as LeRobot v3 writes
it, in `<table>/<table>_meta/` or `<table>/meta/` (`info.json`, `tasks.parquet`, `episodes/**/*.parquet`).
Columns are the LeRobot feature names with `.` spelt `_` (`observation.state` -> `observation_state`);
streams may be named either way. Cameras are encoded images (JPEG or PNG bytes) in columns, fetched only
when pass 2 asks for pixels (`ReadOptions.keep_image_bytes`); each row is a frame.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .grid import row_times_ns, select
from .ranges import RangeAccumulator, is_low_dim
from .types import (
    AdapterError,
    EpisodeRef,
    ImageRef,
    ImageStream,
    RawEpisode,
    RawStream,
    ReadOptions,
    StreamRequest,
)

RANGE_ROWS = 100_000  # the audit's value ranges come from the table's first rows


def meta_dir(table: Path) -> Path:
    for d in (table / f"{table.name}_meta", table / "meta"):
        if (d / "info.json").is_file():
            return d
    raise AdapterError(f"{table}: no {table.name}_meta/info.json nor meta/info.json beside the Lance table")


def _info(table: Path) -> dict:
    p = meta_dir(table) / "info.json"
    try:
        return json.loads(p.read_text())
    except ValueError as e:
        raise AdapterError(f"{p}: invalid JSON: {e}") from None


def _episode_rows(table: Path) -> list[dict]:
    import pyarrow.parquet as pq

    files = sorted((meta_dir(table) / "episodes").rglob("*.parquet"))
    if not files:
        raise AdapterError(f"{meta_dir(table)}: no episodes/*.parquet")
    rows = []
    for f in files:
        cols = [c for c in pq.read_schema(f).names if not c.startswith("stats/")]
        rows += pq.ParquetFile(f).read(columns=cols).to_pylist()
    return sorted(rows, key=lambda r: int(r["episode_index"]))


def _tasks(table: Path) -> dict[int, str]:
    import pyarrow.parquet as pq

    p = meta_dir(table) / "tasks.parquet"
    if not p.is_file():
        return {}
    return {
        int(r["task_index"]): r.get("task", r.get("__index_level_0__")) for r in pq.read_table(p).to_pylist()
    }


def _open(table: Path):
    import lance

    try:
        return lance.dataset(str(table))
    except (OSError, ValueError) as e:
        raise AdapterError(f"{table}: not a readable Lance table: {e}") from None


def column(schema_names: list[str], stream: str) -> str | None:
    """The Lance column of a LeRobot feature: its own name, or with `.` spelt `_`."""
    for name in (stream, stream.replace(".", "_")):
        if name in schema_names:
            return name
    return None


def episodes(path: Path, fmt: str = "lance", split: dict | None = None) -> list[EpisodeRef]:
    """One per row of the episodes metadata; key: (episode_index, first row, end row, task), the rows from
    LeRobot v3's `dataset_from_index`/`dataset_to_index`, so a read takes its rows, never scans the table."""
    path = Path(path)
    out = []
    for r in _episode_rows(path):
        idx = int(r["episode_index"])
        span = (r.get("dataset_from_index"), r.get("dataset_to_index"))
        if None in span:
            raise AdapterError(f"{meta_dir(path)}: episode {idx} has no dataset_from_index/dataset_to_index")
        task = r.get("tasks")
        task = task[0] if isinstance(task, list) and task else task
        out.append(EpisodeRef(fmt, path, f"episode_{idx:06d}", (idx, int(span[0]), int(span[1]), task)))
    return out


def _encoding(data: bytes | None) -> str:
    return "png" if data and data[:4] == b"\x89PNG" else "jpeg"


def read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions) -> RawEpisode:
    from adapters.lerobot import feature_names

    ep = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    table = Path(ref.source)
    try:
        info, ds = _info(table), _open(table)
    except AdapterError as e:
        ep.error("", "unreadable", str(e).split(": ", 1)[-1])
        return ep
    names = ds.schema.names
    ep_col = column(names, "episode_index")
    if ep_col is None:
        ep.error("", "unreadable", f"{table}: no episode_index column (columns: {', '.join(names)})")
        return ep
    wanted = {req.stream: column(names, req.stream) for req in requests}
    for req in requests:
        if wanted[req.stream] is None:
            ep.error(
                req.stream, "missing_stream", f"column {req.stream!r} (or with `_`) is not in {table.name}"
            )
    idx, a, b, ep.metadata["task"] = ref.key
    time_col = column(names, opts.time_key or "timestamp")
    cols = [ep_col] + ([time_col] if time_col else [])
    cols += sorted(
        {wanted[r.stream] for r in requests if wanted[r.stream] and (not r.image or opts.keep_image_bytes)}
    )
    t_read = ds.take(list(range(a, b)), columns=list(dict.fromkeys(cols)))
    n = t_read.num_rows
    if n == 0:
        ep.error("", "empty", f"episode {idx} has no rows in {table.name}")
        return ep
    if set(t_read.column(ep_col).to_pylist()) != {idx}:  # the metadata's rows are not this episode's
        ep.error("", "unreadable", f"{table.name}: rows {a}..{b} of the metadata are not all episode {idx}")
        return ep
    times = t_read.column(time_col).to_numpy() if time_col else None
    t = row_times_ns(n, opts if opts.time_key else ReadOptions(opts.control_hz, "timestamp", "s"), times)
    features = info.get("features", {})
    for req in requests:
        col = wanted[req.stream]
        if col is None:
            continue
        if req.image:
            _images(ep, ds, req, col, t, n, ref, opts)
            continue
        vals = np.array(t_read.column(col).to_pylist(), dtype=np.float64)
        s = RawStream(req.stream, f"lance:{t_read.schema.field(col).type}", t, t)
        for fr in req.fields:
            v = select(ep, req.stream, vals, fr, feature_names(features.get(req.stream, {})))
            if v is not None:
                s.values[fr.key] = v
        ep.streams[req.stream] = s
    return ep


def _images(ep: RawEpisode, ds, req: StreamRequest, col: str, t, n: int, ref: EpisodeRef, opts) -> None:
    """Pass 1 reads one frame's bytes (to tell JPEG from PNG); pass 2 reads them all."""
    _, a, b, _ = ref.key
    enc = "jpeg"
    if opts.keep_image_bytes:
        data = ds.take(list(range(a, b)), columns=[col]).column(col).to_pylist()
    else:
        first = ds.take([a], columns=[col]).column(col).to_pylist()
        data = [None] * n
        enc = _encoding(first[0] if first else None)
    frames = [ImageRef(_encoding(b) if b is not None else enc, data=b, index=k) for k, b in enumerate(data)]
    ep.images[req.stream] = ImageStream(req.stream, t, t, frames)


def audit(path: Path, progress=None) -> dict:
    """Features from info.json with their Lance columns, episodes and lengths from the metadata."""
    path = Path(path)
    info, ds, rows = _info(path), _open(path), _episode_rows(path)
    names = ds.schema.names
    streams = []
    for k, v in info.get("features", {}).items():
        col = column(names, k)
        entry = {"name": k, "type": v.get("dtype"), "shape": v.get("shape"), "names": v.get("names")}
        if (
            col
            and v.get("dtype") not in ("image", "video", "string")
            and is_low_dim(v.get("shape") or [], v["dtype"])
        ):
            acc = RangeAccumulator()  # the first rows only: a table holds about 100 hours
            acc.add(
                np.array(
                    ds.to_table(columns=[col], limit=RANGE_ROWS).column(col).to_pylist(), dtype=np.float64
                )
            )
            entry["range"] = acc.as_dict()
        streams.append(entry)
    return {
        "format": "lance",
        "path": str(path),
        "fps": info.get("fps"),
        "episodes": len(rows),
        "lengths": [int(r["length"]) for r in rows],
        "rows_on_disk": ds.count_rows(),
        "streams": streams,
        "tasks": sorted(set(_tasks(path).values()) - {None}),
        "notes": [],
    }
