"""RLDS datasets in TFDS layout (Open X-Embodiment: Bridge, DROID, Fractal, ...), read without TensorFlow.

A dataset version directory holds `dataset_info.json` (splits and their shards), `features.json` (the TFDS
FeaturesDict: every feature's shape, dtype and encoding) and the shards
`<name>-<split>.tfrecord-NNNNN-of-MMMMM`. Each record is one episode: a `tf.train.Example` whose per-step
features are flattened under `steps/...` (values of all steps concatenated) and whose episode features sit
under `episode_metadata/...`.

Shapes and dtypes come from features.json, never guessed from the values; its `description` strings are
often template text and are never used. Pass 1 reads a record's low-dimensional values and language and
keeps its images as encoded bytes only when asked (pass 2): no JPEG is decoded here. RLDS stores no time:
step k is at k / control_hz. A record that fails its checksum is an error for that episode alone.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .grid import row_times_ns, select
from .ranges import RangeAccumulator, is_low_dim
from .tf_example import parse_example
from .tfrecord import RecordError, RecordSpan, list_records, read_record
from .types import (
    AdapterError,
    EpisodeError,
    EpisodeRef,
    ImageRef,
    ImageStream,
    RawEpisode,
    RawStream,
    ReadOptions,
    StreamRequest,
)

SHARD = re.compile(r"^(?P<name>.+)-(?P<split>[^-.]+)\.tfrecord-(?P<shard>\d{5})-of-(?P<of>\d{5})$")


@dataclass(frozen=True)
class Feature:
    name: str  # flattened key, e.g. steps/observation/state
    kind: str  # tensor, image, text
    shape: tuple[int, ...]  # per step (steps/...) or per episode
    dtype: str
    encoding: str | None = None  # images: jpeg or png

    @property
    def per_step(self) -> bool:
        return self.name.startswith("steps/")

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


def _walk(node: dict, prefix: str, out: dict[str, Feature]) -> None:
    """Flatten a TFDS FeaturesDict into Feature entries, the way TFDS flattens it into the Example."""
    cls = node.get("pythonClassName", "")
    if "featuresDict" in node:
        for k, v in node["featuresDict"]["features"].items():
            _walk(v, f"{prefix}{k}/", out)
    elif "sequence" in node:  # Dataset / Sequence of steps: the inner feature, one value per step
        _walk(node["sequence"]["feature"], prefix, out)
    elif "image" in node:
        img = node["image"]
        shape = tuple(int(d) for d in img["shape"]["dimensions"])
        out[prefix[:-1]] = Feature(
            prefix[:-1], "image", shape, img.get("dtype", "uint8"), img.get("encodingFormat")
        )
    elif "text" in node or cls.endswith("Text"):
        out[prefix[:-1]] = Feature(prefix[:-1], "text", (), "string")
    elif "tensor" in node:
        t = node["tensor"]
        dims = t.get("shape", {}).get("dimensions", [])
        if any(str(d) == "-1" for d in dims):
            raise AdapterError(f"features.json: {prefix[:-1]} has a variable shape {dims}, not supported")
        out[prefix[:-1]] = Feature(
            prefix[:-1], "tensor", tuple(int(d) for d in dims), t.get("dtype", "float32")
        )
    else:
        raise AdapterError(f"features.json: {prefix[:-1]}: unsupported feature {cls or list(node)}")


@lru_cache(maxsize=16)
def _features_of(root: str) -> dict[str, Feature]:
    p = Path(root) / "features.json"
    try:
        doc = json.loads(p.read_text())
    except OSError:
        raise AdapterError(f"{root}: not a TFDS dataset directory (no features.json)") from None
    except ValueError as e:
        raise AdapterError(f"{p}: invalid JSON: {e}") from None
    out: dict[str, Feature] = {}
    _walk(doc, "", out)
    if not any(f.per_step for f in out.values()):
        raise AdapterError(f"{p}: no `steps` feature: not an RLDS dataset")
    return out


def features(root: Path) -> dict[str, Feature]:
    return _features_of(str(Path(root).resolve()))


def dataset_root(path: Path) -> Path:
    """The version directory of a dataset, or of one of its shards."""
    path = Path(path)
    return path if path.is_dir() else path.parent


def _info(root: Path) -> dict:
    p = root / "dataset_info.json"
    try:
        return json.loads(p.read_text())
    except OSError:
        raise AdapterError(f"{root}: not a TFDS dataset directory (no dataset_info.json)") from None
    except ValueError as e:
        raise AdapterError(f"{p}: invalid JSON: {e}") from None


def shards(path: Path) -> list[tuple[str, int, Path]]:
    """(split, shard number, file) for a dataset directory (every split, as dataset_info.json lists them)
    or for one shard file."""
    path = Path(path)
    if path.is_file():
        m = SHARD.match(path.name)
        if not m:
            raise AdapterError(f"{path}: not a TFRecord shard name (<name>-<split>.tfrecord-NNNNN-of-MMMMM)")
        return [(m["split"], int(m["shard"]), path)]
    info = _info(path)
    out = []
    for split in info.get("splits", []):
        n = len(split.get("shardLengths") or [1])
        for k in range(n):
            f = path / f"{info['name']}-{split['name']}.tfrecord-{k:05d}-of-{n:05d}"
            out.append((split["name"], k, f))
    if not out:
        raise AdapterError(f"{path}/dataset_info.json: lists no splits")
    return out


def _shard_lengths(root: Path) -> dict[tuple[str, int], int]:
    try:
        info = _info(root)
    except AdapterError:
        return {}
    return {
        (s["name"], k): int(n)
        for s in info.get("splits", [])
        for k, n in enumerate(s.get("shardLengths") or [])
    }


def episodes(path: Path, fmt: str = "rlds", split: dict | None = None) -> list[EpisodeRef]:
    """One episode per record of every shard. A missing shard, or one whose framing breaks, still yields
    what it can: the damage is reported through `dataset_problems` and by reading the episode."""
    refs = []
    for sp, k, f in shards(path):
        if not f.is_file():
            continue
        spans, _ = list_records(f)
        refs += [
            EpisodeRef(fmt, Path(path), f"{sp}-{k:05d}-{s.index:06d}", (str(f), s.index, s.offset, s.length))
            for s in spans
        ]
    return refs


def dataset_problems(path: Path, opts=None) -> list[EpisodeError]:
    """Missing shards, broken framing and record counts that disagree with dataset_info.json. (`opts`: the
    contract's read options, which every reader's dataset_problems takes; none applies here.)"""
    out = []
    expected = _shard_lengths(dataset_root(path))
    for sp, k, f in shards(path):
        if not f.is_file():
            out.append(
                EpisodeError(str(f), "*", "shard", "missing_data", f"{f.name}: shard listed but missing")
            )
            continue
        spans, err = list_records(f)
        if err is not None:
            out.append(
                EpisodeError(str(f), "*", "shard", "unreadable", f"{err}; {len(spans)} records before it")
            )
        n = expected.get((sp, k))
        if n is not None and err is None and n != len(spans):
            out.append(
                EpisodeError(
                    str(f),
                    "*",
                    "shard",
                    "count_mismatch",
                    f"dataset_info.json lists {n} records, the shard has {len(spans)}",
                )
            )
    return out


def _decode_record(ref: EpisodeRef) -> dict:
    file, index, offset, length = ref.key
    return parse_example(read_record(Path(file), RecordSpan(index, offset, length)))


def _steps(values: dict, feats: dict[str, Feature]) -> int | None:
    """The episode's step count: from the scalar per-step features, which must agree."""
    counts = {
        len(values[n]) // f.size
        for n, f in feats.items()
        if f.per_step and f.kind != "image" and n in values and f.size
    }
    counts |= {len(values[n]) for n, f in feats.items() if f.per_step and f.kind == "image" and n in values}
    return counts.pop() if len(counts) == 1 else None


def _metadata_value(v):
    """An episode-level feature as plain data: the first string, a scalar, a list, or None."""
    return (
        v[0].decode("utf-8", "replace")
        if isinstance(v, list) and v
        else (
            v.tolist()[0]
            if isinstance(v, np.ndarray) and v.size == 1
            else v.tolist()
            if isinstance(v, np.ndarray)
            else None
        )
    )


def _read_stream(ep: RawEpisode, req: StreamRequest, f: Feature, v, n: int, t, opts: ReadOptions) -> None:
    """One requested step feature into `ep`: image bytes (or only their count), text, or a numeric array
    of n rows; a feature of the wrong kind is an error on the episode."""
    if req.image:
        if f.kind != "image":
            ep.error(req.stream, "bad_shape", f"{req.stream} is a {f.kind} feature, not an image")
            return
        enc = f.encoding or "jpeg"
        frames = [
            ImageRef(enc, data=bytes(b) if opts.keep_image_bytes else None, index=k) for k, b in enumerate(v)
        ]
        ep.images[req.stream] = ImageStream(req.stream, t, t, frames)
        return
    if f.kind == "text":
        s = RawStream(req.stream, "rlds:text", t, t)
        for fr in req.fields:
            s.values[fr.key] = np.array([b.decode("utf-8", "replace") for b in v], dtype=object)
        ep.streams[req.stream] = s
        return
    if f.kind != "tensor" or not f.per_step:
        ep.error(req.stream, "bad_shape", f"{req.stream}: a {f.kind} feature cannot be a numeric stream")
        return
    rows = (
        np.asarray(v, dtype=np.float64).reshape(n, *f.shape) if f.shape else np.asarray(v, dtype=np.float64)
    )
    s = RawStream(req.stream, f"rlds:{f.dtype}{list(f.shape)}", t, t)
    for fr in req.fields:
        x = select(ep, req.stream, rows, fr)
        if x is not None:
            s.values[fr.key] = x
    ep.streams[req.stream] = s


def read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions) -> RawEpisode:
    root = dataset_root(ref.source)
    ep = RawEpisode(str(ref.key[0]), ref.episode_id, ref.format)
    try:
        feats = features(root)
        values = _decode_record(ref)
    except (AdapterError, RecordError) as e:
        ep.error("", "unreadable", str(e))
        return ep
    except Exception as e:  # protobuf's DecodeError: not an Example
        ep.error(
            "",
            "unreadable",
            f"{ref.key[0]}: record {ref.key[1]}: not a tf.train.Example: {type(e).__name__}: {e}",
        )
        return ep
    n = _steps(values, feats)
    if n is None:
        sizes = {k: len(v) for k, v in values.items() if k.startswith("steps/")}
        ep.error(
            "steps",
            "count_mismatch",
            f"{ref.key[0]}: record {ref.key[1]}: per-step features disagree on the step count ({sizes})",
        )
        return ep
    if n == 0:
        ep.error("", "empty", "the episode has no steps")
        return ep
    for name, f in feats.items():
        if not f.per_step and name in values:
            ep.metadata[name] = _metadata_value(values[name])
    t = row_times_ns(n, opts, None)
    for req in requests:
        f = feats.get(req.stream)
        if f is None or req.stream not in values:
            have = ", ".join(sorted(k for k in feats if k.startswith("steps/")))
            ep.error(req.stream, "missing_stream", f"{req.stream!r} is not a step feature (features: {have})")
            continue
        _read_stream(ep, req, f, values[req.stream], n, t, opts)
    return ep


def audit(path: Path, progress=None) -> dict:
    """Splits, episodes (step counts), step features with shapes, images, languages, value ranges."""
    root = dataset_root(path)
    feats = features(root)
    splits: dict[str, int] = {}
    lengths: list[int] = []
    accs = {
        n: RangeAccumulator()
        for n, f in feats.items()
        if f.per_step and f.kind == "tensor" and is_low_dim(f.shape, f.dtype)
    }
    langs: set[str] = set()
    refs = episodes(path)
    for k, ref in enumerate(refs[:AUDIT_EPISODES]):
        try:
            values = _decode_record(ref)
        except (RecordError, Exception):
            continue
        n = _steps(values, feats) or 0
        lengths.append(n)
        for name, acc in accs.items():
            if name in values and n:
                acc.add(np.asarray(values[name], dtype=np.float64).reshape(n, -1))
        for name, f in feats.items():
            if f.kind == "text" and f.per_step and name in values:
                langs |= {b.decode("utf-8", "replace") for b in values[name]}
        if progress:
            progress(k + 1, min(len(refs), AUDIT_EPISODES))
    for ref in refs:
        sp = ref.episode_id.split("-")[0]
        splits[sp] = splits.get(sp, 0) + 1
    streams = []
    for name, f in sorted(feats.items()):
        e = {
            "name": name,
            "type": f.kind if f.kind != "tensor" else f.dtype,
            "shape": list(f.shape),
            "count": None,
        }
        if f.kind == "image":
            e.update(resolution=[f.shape[1], f.shape[0]] if len(f.shape) >= 2 else None, encoding=f.encoding)
        if name in accs:
            e["range"] = accs[name].as_dict()
        streams.append(e)
    info = _info(root)
    return {
        "format": "rlds",
        "path": str(path),
        "name": info.get("name"),
        "version": info.get("version"),
        "splits": splits,
        "episodes": len(refs),
        "lengths": lengths,
        "streams": streams,
        "tasks": sorted(langs)[:20],
        "problems": [str(p) for p in dataset_problems(path)],
        "notes": [
            "RLDS stores no rate: the contract's control_hz times the steps",
            "features.json descriptions are often template text: judge units and meaning from the value ranges",
        ],
    }


AUDIT_EPISODES = 200  # the audit reads the first episodes for ranges and lengths
