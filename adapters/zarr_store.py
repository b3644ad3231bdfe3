"""zarr replay buffers in the diffusion_policy / UMI layout: `data/<key>` arrays with all episodes
concatenated along axis 0, and `meta/episode_ends` marking where each episode stops."""

from __future__ import annotations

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

RANGE_ROWS = 1_000_000  # value ranges in the audit come from the first rows, read in chunks
CHUNK_ROWS = 65_536


def _open(root: Path):
    import zarr

    try:
        return zarr.open_group(str(root), mode="r")
    except Exception as e:
        raise AdapterError(f"{root}: cannot open zarr group: {type(e).__name__}: {e}") from None


def _ends(g, root: Path) -> np.ndarray:
    try:
        ends = np.asarray(g["meta/episode_ends"][:], dtype=np.int64)
    except KeyError:
        raise AdapterError(f"{root}: meta/episode_ends is missing (not a replay buffer)") from None
    if (np.diff(ends) <= 0).any() or (len(ends) and ends[0] <= 0):
        raise AdapterError(f"{root}: meta/episode_ends is not strictly increasing")
    return ends


def episodes(root: Path, fmt: str = "zarr", split: dict | None = None) -> list[EpisodeRef]:
    ends = _ends(_open(root), root)
    starts = np.r_[0, ends[:-1]]
    return [
        EpisodeRef(fmt, root, f"episode_{i:06d}", (int(a), int(b)))
        for i, (a, b) in enumerate(zip(starts, ends, strict=True))
    ]


def _key(stream: str) -> str:
    return stream if stream.startswith(("data/", "meta/")) else f"data/{stream}"


def read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions) -> RawEpisode:
    ep = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    a, b = ref.key
    if b <= a:
        ep.error("", "empty", "the episode has no rows")
        return ep
    try:
        g = _open(ref.source)
        times = g[_key(opts.time_key)][a:b] if opts.time_key else None
    except KeyError:
        ep.error(opts.time_key or "", "missing_stream", f"time key {opts.time_key!r} is not in the store")
        return ep
    except AdapterError as e:
        ep.error("", "unreadable", str(e))
        return ep
    t = row_times_ns(b - a, opts, times)
    for req in requests:
        key = _key(req.stream)
        try:
            arr = g[key]
        except KeyError:
            have = sorted(f"data/{k}" for k in g["data"].keys())
            ep.error(
                req.stream, "missing_stream", f"array {key!r} is not in the store (arrays: {', '.join(have)})"
            )
            continue
        if arr.shape[0] < b:
            ep.error(req.stream, "count_mismatch", f"{key} has {arr.shape[0]} rows, episode_ends reaches {b}")
            continue
        if req.image:
            ep.images[req.stream] = ImageStream(
                req.stream,
                t,
                t,
                [ImageRef("raw", file=str(ref.source), key=key, index=i) for i in range(a, b)],
            )
            continue
        data = arr[a:b]
        s = RawStream(req.stream, f"zarr:{arr.dtype}{list(arr.shape[1:])}", t, t)
        for fr in req.fields:
            v = select(ep, req.stream, data, fr)
            if v is not None:
                s.values[fr.key] = v
        ep.streams[req.stream] = s
    return ep


def audit(root: Path, progress=None) -> dict:
    g = _open(root)
    ends = _ends(g, root)
    streams = []
    for k, v in sorted(g["data"].arrays()):
        entry = {
            "name": f"data/{k}",
            "type": str(v.dtype),
            "shape": list(v.shape[1:]),
            "count": int(v.shape[0]),
        }
        if is_low_dim(v.shape[1:], v.dtype):
            acc = RangeAccumulator()
            for a in range(0, min(int(v.shape[0]), RANGE_ROWS), CHUNK_ROWS):
                acc.add(v[a : min(a + CHUNK_ROWS, RANGE_ROWS)])
            entry["range"] = acc.as_dict()
        streams.append(entry)
    return {
        "format": "zarr",
        "path": str(root),
        "episodes": len(ends),
        "lengths": np.diff(np.r_[0, ends]).tolist(),
        "streams": streams,
    }
