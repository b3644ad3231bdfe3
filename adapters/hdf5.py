"""HDF5 demos through h5py: the robomimic / LIBERO / RoboCasa layout (`data/demo_N/obs/<key>`,
`data/demo_N/actions`) and robosuite's raw demos (`data/demo_N/{states, actions}`).

Stream names are dataset paths relative to the demo group (`obs/robot0_eef_pos`, `actions`). Attributes of
`data` and of the demo group become metadata; JSON-valued attributes are parsed and flattened with dots
(`problem_info.language_instruction`). Images stay in the file: frames are lazy (file, key, row) references.
"""

from __future__ import annotations

import json
import re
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

_DEMO = re.compile(r"^demo_(\d+)$")
RANGE_DEMOS = 200  # value ranges in the audit come from the first demos


def _open(path: Path):
    import h5py

    try:
        return h5py.File(path, "r")
    except OSError as e:
        raise AdapterError(f"{path}: cannot open HDF5: {e}") from None


def _demos(f) -> list[str]:
    if "data" not in f:
        return []
    names = [k for k in f["data"].keys() if _DEMO.match(k)]
    return sorted(names, key=lambda k: int(_DEMO.match(k).group(1)))


def episodes(path: Path, fmt: str = "hdf5", split: dict | None = None) -> list[EpisodeRef]:
    """Demo groups as episodes. A file that does not open still yields one episode, so that reading it
    reports the problem for that episode instead of hiding it."""
    mode = (split or {}).get("mode", "per_group")
    try:
        with _open(path) as f:
            demos = _demos(f)
    except AdapterError:
        return [EpisodeRef(fmt, path, path.stem, None)]
    if not demos:
        raise AdapterError(f"{path}: no data/demo_N groups (not a robomimic/robosuite HDF5 file)")
    if mode == "per_file":
        if len(demos) != 1:
            raise AdapterError(
                f"{path}: split per_file needs one demo per file, found {len(demos)}; use per_group"
            )
        return [EpisodeRef(fmt, path, path.stem, demos[0])]
    return [EpisodeRef(fmt, path, f"{path.stem}/{d}", d) for d in demos]


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, str) and value[:1] in "{[":
        try:
            value = json.loads(value)
        except ValueError:
            pass
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value.item() if isinstance(value, np.generic) else value


def read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions) -> RawEpisode:
    ep = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    try:
        f = _open(ref.source)
    except AdapterError as e:
        ep.error("", "unreadable", str(e).split(": ", 1)[-1])
        return ep
    try:
        with f:
            demo = f["data"][ref.key]
            for k, v in f["data"].attrs.items():
                _flatten(k, v, ep.metadata)
            for k, v in demo.attrs.items():
                _flatten(k, v, ep.metadata)
            n = _length(demo)
            if n == 0:
                ep.error("", "empty", "the demo has no samples")
                return ep
            times = None
            if opts.time_key:
                if opts.time_key not in demo:
                    ep.error(
                        opts.time_key, "missing_stream", f"time key {opts.time_key!r} is not in {ref.key}"
                    )
                    return ep
                times = demo[opts.time_key][()]
            t = row_times_ns(n, opts, times)
            for req in requests:
                try:
                    _read_stream(ep, demo, req, t, n, ref)
                except (ValueError, TypeError) as e:  # strings where numbers belong, an odd shape
                    ep.error(req.stream, "bad_shape", f"{req.stream} in {ref.key}: {type(e).__name__}: {e}")
    except Exception as e:  # h5py raises OSError/KeyError on truncated or damaged files
        ep.error("", "unreadable", f"HDF5 damaged while reading: {type(e).__name__}: {e}")
    return ep


def _length(demo) -> int:
    if "num_samples" in demo.attrs:
        return int(demo.attrs["num_samples"])
    for key in ("actions", "states"):
        if key in demo:
            return int(demo[key].shape[0])
    rows = {int(demo[k].shape[0]) for k in _keys(demo) if demo[k].shape}  # no attribute to say: the arrays
    return rows.pop() if len(rows) == 1 else 0


def _read_stream(ep: RawEpisode, demo, req: StreamRequest, t: np.ndarray, n: int, ref: EpisodeRef) -> None:
    if req.stream not in demo:
        have = sorted(k for k in _keys(demo))
        ep.error(
            req.stream, "missing_stream", f"key {req.stream!r} is not in {ref.key} (keys: {', '.join(have)})"
        )
        return
    ds = demo[req.stream]
    if ds.shape[0] != n:
        ep.error(req.stream, "count_mismatch", f"{req.stream} has {ds.shape[0]} rows, the demo {n}")
        return
    if req.image:
        frames = [
            ImageRef("raw", file=str(ref.source), key=f"data/{ref.key}/{req.stream}", index=i)
            for i in range(n)
        ]
        ep.images[req.stream] = ImageStream(req.stream, t, t, frames)
        return
    data = ds[()]
    s = RawStream(req.stream, f"hdf5:{ds.dtype}{list(ds.shape[1:])}", t, t)
    for fr in req.fields:
        v = select(ep, req.stream, data, fr)
        if v is not None:
            s.values[fr.key] = v
    ep.streams[req.stream] = s


def _keys(group, prefix: str = ""):
    import h5py

    for k, v in group.items():
        if isinstance(v, h5py.Dataset):
            yield prefix + k
        else:
            yield from _keys(v, prefix + k + "/")


def layout(path: Path) -> list[tuple[str, str, tuple]]:
    """(key, dtype, per-sample shape) of the first demo's datasets, without reading them: files of one
    folder compared cheaply."""
    with _open(path) as f:
        demos = _demos(f)
        if not demos:
            raise AdapterError(f"{path}: no data/demo_N groups")
        first = f["data"][demos[0]]
        return sorted((k, str(first[k].dtype), tuple(first[k].shape[1:])) for k in _keys(first))


def audit(path: Path, progress=None) -> dict:
    with _open(path) as f:
        demos = _demos(f)
        if not demos:
            raise AdapterError(f"{path}: no data/demo_N groups")
        first = f["data"][demos[0]]
        keys = []
        for k in _keys(first):
            ds = first[k]
            entry = {"name": k, "type": str(ds.dtype), "shape": list(ds.shape[1:]), "count": int(ds.shape[0])}
            if is_low_dim(ds.shape[1:], ds.dtype):  # over every demo: one demo may not reach a joint's range
                acc = RangeAccumulator()
                for d in demos[:RANGE_DEMOS]:
                    if k in f["data"][d]:
                        acc.add(f["data"][d][k][()])
                entry["range"] = acc.as_dict()
            keys.append(entry)
        meta: dict = {}
        for k, v in f["data"].attrs.items():
            _flatten(k, v, meta)
        lengths = [_length(f["data"][d]) for d in demos]
    return {
        "format": "hdf5",
        "path": str(path),
        "episodes": len(demos),
        "lengths": lengths,
        "streams": keys,
        "metadata": {k: (str(v)[:120]) for k, v in meta.items()},
    }
