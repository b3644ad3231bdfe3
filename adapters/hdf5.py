"""HDF5 demos through h5py: the robomimic / LIBERO / RoboCasa layout (`data/demo_N/obs/<key>`,
`data/demo_N/actions`), robosuite's raw demos (`data/demo_N/{states, actions}`), and one episode per file
with its datasets at the root (AgiBot World Beta's `proprio_stats.h5`: `state/joint/position`, ...), whose
videos and metadata may be sidecar files (`ReadOptions.sidecar_*`, the contract's `source.sidecars`).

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
    sidecar_path,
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


ROOT = ""  # EpisodeRef.key of a file that is one episode, its datasets at the root


def _root_layout(f) -> bool:
    import h5py

    return any(isinstance(v, h5py.Dataset) for k in _keys(f) for v in [f[k]])


def _root_episode_id(path: Path) -> str:
    """`<folder>/<stem>`: such files are often all named alike (`<episode>/proprio_stats.h5`)."""
    return f"{path.parent.name}/{path.stem}"


def episodes(path: Path, fmt: str = "hdf5", split: dict | None = None) -> list[EpisodeRef]:
    """Demo groups as episodes, or the file as one episode when its datasets are at the root. A file that
    does not open still yields one episode, so that reading it reports the problem for that episode
    instead of hiding it."""
    mode = (split or {}).get("mode", "per_group")
    try:
        with _open(path) as f:
            demos = _demos(f)
            root = not demos and "data" not in f and _root_layout(f)
    except AdapterError:
        return [EpisodeRef(fmt, path, path.stem, None)]
    if root:
        return [EpisodeRef(fmt, path, _root_episode_id(path), ROOT)]
    if not demos:
        raise AdapterError(
            f"{path}: no data/demo_N groups and no datasets at its root (not a robomimic/robosuite HDF5 "
            "file, nor one episode per file)"
        )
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
            demo = f if ref.key == ROOT else f["data"][ref.key]
            for k, v in (f.attrs if ref.key == ROOT else f["data"].attrs).items():
                _flatten(k, v, ep.metadata)
            for k, v in demo.attrs.items():
                _flatten(k, v, ep.metadata)
            if opts.sidecar_metadata and not _sidecar_metadata(ep, ref, opts):
                return ep
            n = _length(demo, opts.time_key)
            if n == 0:
                ep.error("", "empty", "the demo has no samples")
                return ep
            times = None
            if opts.time_key:
                if opts.time_key not in demo:
                    ep.error(
                        opts.time_key, "missing_stream", f"time key {opts.time_key!r} is not in {_where(ref)}"
                    )
                    return ep
                times = demo[opts.time_key][()]
            t = row_times_ns(n, opts, times)
            for req in requests:
                try:
                    _read_stream(ep, demo, req, t, n, ref, opts)
                except (ValueError, TypeError) as e:  # strings where numbers belong, an odd shape
                    ep.error(
                        req.stream, "bad_shape", f"{req.stream} in {_where(ref)}: {type(e).__name__}: {e}"
                    )
    except Exception as e:  # h5py raises OSError/KeyError on truncated or damaged files
        ep.error("", "unreadable", f"HDF5 damaged while reading: {type(e).__name__}: {e}")
    return ep


def _where(ref: EpisodeRef) -> str:
    return ref.source.name if ref.key == ROOT else ref.key


def _sidecar(ref: EpisodeRef, template: str, **fields) -> Path:
    return sidecar_path(ref.source, template, **fields)


_JSON_CACHE: dict[tuple[str, int], object] = {}  # a task's metadata file serves all its episodes


def _sidecar_metadata(ep: RawEpisode, ref: EpisodeRef, opts: ReadOptions) -> bool:
    """The episode's record of its sidecar JSON, flattened into its metadata; False (and an error naming the
    file) when the file or the record is missing."""
    path = _sidecar(ref, opts.sidecar_metadata)
    try:
        stamp = (str(path), path.stat().st_mtime_ns)
        if stamp not in _JSON_CACHE:
            _JSON_CACHE.clear()
            _JSON_CACHE[stamp] = json.loads(path.read_text())
        doc = _JSON_CACHE[stamp]
    except (OSError, ValueError) as e:
        ep.error("", "unreadable", f"sidecar metadata {path}: {getattr(e, 'strerror', None) or e}")
        return False
    if isinstance(doc, list):
        want = Path(ref.source).parent.name
        doc = next((r for r in doc if isinstance(r, dict) and str(r.get(opts.sidecar_match)) == want), None)
        if doc is None:
            ep.error("", "unreadable", f"sidecar metadata {path}: no record with {opts.sidecar_match} {want}")
            return False
    _flatten("", doc, ep.metadata)
    return True


def _sidecar_video(ep: RawEpisode, ref: EpisodeRef, req: StreamRequest, t: np.ndarray, n: int, opts) -> None:
    """Camera `req.stream` from its sidecar video: row k meets frame k, fetched by its time in the file."""
    from .video import VideoReader

    path = _sidecar(ref, opts.sidecar_videos, video_key=req.stream)
    if not path.is_file():
        ep.error(req.stream, "missing_video", f"sidecar video {path} is missing")
        return
    try:
        with VideoReader(path) as v:  # packets counted, nothing decoded
            frames, fps = v.frame_count, v.fps
    except Exception as e:  # noqa: BLE001 - a damaged container (AgiBot Beta's known corrupted mp4s)
        ep.error(req.stream, "missing_video", f"sidecar video {path} does not open: {type(e).__name__}: {e}")
        return
    if frames < n:
        ep.error(req.stream, "missing_video", f"sidecar video {path} has {frames} frames for {n} rows")
        return
    refs = [ImageRef("video", file=str(path), key=req.stream, index=i, timestamp_s=i / fps) for i in range(n)]
    ep.images[req.stream] = ImageStream(req.stream, t, t, refs)


def _length(demo, time_key: str | None = None) -> int:
    if "num_samples" in demo.attrs:
        return int(demo.attrs["num_samples"])
    if time_key and time_key in demo:  # one clock for all: a key with other rows is a count mismatch
        return int(demo[time_key].shape[0])
    for key in ("actions", "states"):
        if key in demo:
            return int(demo[key].shape[0])
    rows = {int(demo[k].shape[0]) for k in _keys(demo) if demo[k].shape}  # no attribute to say: the arrays
    return rows.pop() if len(rows) == 1 else 0


def _read_stream(
    ep: RawEpisode, demo, req: StreamRequest, t: np.ndarray, n: int, ref: EpisodeRef, opts: ReadOptions
) -> None:
    if req.image and req.stream not in demo and opts.sidecar_videos:
        _sidecar_video(ep, ref, req, t, n, opts)
        return
    if req.stream not in demo:
        have = sorted(k for k in _keys(demo))
        ep.error(
            req.stream,
            "missing_stream",
            f"key {req.stream!r} is not in {_where(ref)} (keys: {', '.join(have)})",
        )
        return
    ds = demo[req.stream]
    if ds.shape[0] != n:
        ep.error(req.stream, "count_mismatch", f"{req.stream} has {ds.shape[0]} rows, the episode {n}")
        return
    if req.image:
        key = req.stream if ref.key == ROOT else f"data/{ref.key}/{req.stream}"
        frames = [ImageRef("raw", file=str(ref.source), key=key, index=i) for i in range(n)]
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


def _groups(f, path: Path) -> list:
    """The file's episode groups: its demos, or the file itself when its datasets are at the root."""
    demos = _demos(f)
    if demos:
        return [f["data"][d] for d in demos]
    if "data" not in f and _root_layout(f):
        return [f]
    raise AdapterError(f"{path}: no data/demo_N groups and no datasets at its root")


def layout(path: Path) -> list[tuple[str, str, tuple]]:
    """(key, dtype, per-sample shape) of the first demo's datasets, without reading them: files of one
    folder compared cheaply."""
    with _open(path) as f:
        first = _groups(f, path)[0]
        return sorted((k, str(first[k].dtype), tuple(first[k].shape[1:])) for k in _keys(first))


def audit(path: Path, progress=None) -> dict:
    with _open(path) as f:
        groups = _groups(f, path)
        first = groups[0]
        keys = []
        for k in _keys(first):
            ds = first[k]
            entry = {"name": k, "type": str(ds.dtype), "shape": list(ds.shape[1:]), "count": int(ds.shape[0])}
            if is_low_dim(ds.shape[1:], ds.dtype):  # over every demo: one demo may not reach a joint's range
                acc = RangeAccumulator()
                for g in groups[:RANGE_DEMOS]:
                    if k in g:
                        acc.add(g[k][()])
                entry["range"] = acc.as_dict()
            keys.append(entry)
        meta: dict = {}
        for k, v in (f["data"].attrs if "data" in f else f.attrs).items():
            _flatten(k, v, meta)
        lengths = [_length(g, "timestamp") for g in groups]
    return {
        "format": "hdf5",
        "path": str(path),
        "episodes": len(groups),
        "lengths": lengths,
        "streams": keys,
        "metadata": {k: (str(v)[:120]) for k, v in meta.items()},
    }
