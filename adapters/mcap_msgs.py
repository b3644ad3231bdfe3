"""MCAP files whose channels carry JSON or protobuf messages (the Foxglove convention), alone or beside ROS 2
channels.

A file whose every channel is ROS 2 CDR is a ROS 2 recording and goes to `adapters.ros` exactly as before.
Any other file is read here: messages are located through the file's message indexes (adapters.mcap_index)
or, without a usable index or summary, by the `mcap` stream reader through the data section; each topic is
decoded in one batch by the decoder of its channel's encoding (adapters.mcap_decode), and values are taken along the same dotted paths as ROS fields
(`pose.position`, `arms[1].position`, `position[3]`, names from a `name` list beside an array). A field's
`timestamp: header` is the message's own stamp: the path the contract gives for the topic, else a Foxglove
`timestamp` or a ROS-style `header.stamp` ({sec, nsec}, {seconds, nanos}, {sec, nanosec}); without one it is
the log time.
"""

from __future__ import annotations

import base64
import itertools
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import mcap_index, static
from .mcap_decode import ENCODINGS, DecodeError, MessageDecoders
from .paths import PathError, joint_indices, parse_path
from .ranges import MAX_COLUMNS, RangeAccumulator, rate_stats
from .ros import VIDEO_CHUNKS
from .types import (
    AdapterError,
    EpisodeRef,
    ImageRef,
    ImageStream,
    RawEpisode,
    RawStream,
    ReadOptions,
    sidecar_path,
)

FORMATS = ("mcap",)
RANGE_MESSAGES = 2000  # value ranges in the audit come from about this many messages per topic


# --- what the file holds ----------------------------------------------------------------------------------


@dataclass
class Topic:
    """All messages of one topic in log-time order, still serialized."""

    name: str
    schema: object  # mcap Schema record, or None for a schemaless channel
    encoding: str  # the channel's message encoding
    log_ns: np.ndarray
    raws: Sequence[bytes]

    @property
    def msgtype(self) -> str:
        return self.schema.name if self.schema is not None else ""


def channels(path: Path) -> list[tuple[str, str, str]]:
    """(topic, message encoding, schema encoding) of every channel: from the summary, else by a scan of the
    data section (of what is readable in a damaged file). AdapterError when not one channel can be read."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
        if summary is not None:
            return [
                (c.topic, c.message_encoding, _schema_enc(summary.schemas.get(c.schema_id)))
                for c in summary.channels.values()
            ]
    except Exception:  # a damaged summary or footer: scan the records
        pass
    seen: dict[str, tuple[str, str, str]] = {}
    try:
        for sc, ch, _ in _records(path):
            seen.setdefault(ch.topic, (ch.topic, ch.message_encoding, _schema_enc(sc)))
    except Exception as e:
        if not seen:
            raise AdapterError(f"{path}: cannot read MCAP: {type(e).__name__}: {e}") from None
    return list(seen.values())


def _records(path: Path):
    """(schema, channel, message or None) through the data section, in file order, up to DataEnd: the
    summary after it is not needed (and may be what is damaged). A channel is yielded once without message."""
    from mcap.records import Channel, DataEnd, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, object] = {}
    chans: dict[int, object] = {}
    with open(path, "rb") as f:
        for rec in StreamReader(f).records:
            if isinstance(rec, DataEnd):
                return
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel) and rec.id not in chans:
                chans[rec.id] = rec
                yield schemas.get(rec.schema_id), rec, None
            elif isinstance(rec, Message):
                ch = chans.get(rec.channel_id)
                if ch is None:
                    raise AdapterError(f"message on channel {rec.channel_id}, which no record declares")
                yield schemas.get(ch.schema_id), ch, rec


def _schema_enc(sc) -> str:
    return sc.encoding if sc is not None else ""


def is_ros2(path: Path) -> bool:
    """Every channel is ROS 2 CDR (or there is none): a ROS 2 recording, for adapters.ros."""
    if not path.is_file():
        return True  # a rosbag2 directory, or nothing: adapters.ros says what it is
    try:
        found = channels(path)
    except AdapterError:
        return True  # unreadable: rosbags reads it and says what is wrong, as for any ROS 2 file
    return all(enc == "cdr" for _, enc, _ in found)  # ros2msg or ros2idl schemas: rosbags knows both


def optional_modules(path: Path) -> list[tuple[str, str]]:
    """(module, why) for what the file's channels need beyond the core: protobuf for protobuf messages."""
    try:
        encodings = {enc for _, enc, _ in channels(path)} if path.is_file() else set()
    except AdapterError:
        return []  # the reader says what is wrong with it
    return [("google.protobuf", "its protobuf channels")] if "protobuf" in encodings else []


def topics(path: Path) -> tuple[dict[str, Topic], object]:
    """Every topic of the file, and the rosbags typestore of its ROS 2 schemas (or None)."""
    bag = mcap_index.read([path], None, any_encoding=True)
    if bag is not None:
        out = {
            name: Topic(name, tm.schema, tm.encoding, tm.log_ns, tm.raws()) for name, tm in bag.topics.items()
        }
        return out, bag.typestore
    return _scan(path)


def _scan(path: Path) -> tuple[dict[str, Topic], object]:
    """Without a usable index or summary: every message of the data section, sorted by log time (file
    order for ties, as the indexed path)."""
    found: dict[str, tuple] = {}
    try:
        for sc, ch, msg in _records(path):
            entry = found.setdefault(ch.topic, (sc, ch.message_encoding, [], []))
            if msg is not None:
                entry[2].append(msg.log_time)
                entry[3].append(bytes(msg.data))
    except Exception as e:
        raise AdapterError(f"{path}: cannot read MCAP: {type(e).__name__}: {e}") from None
    out = {}
    for t, (sc, enc, log, raws) in found.items():
        log = np.asarray(log, dtype=np.int64)
        order = np.argsort(log, kind="stable")
        out[t] = Topic(t, sc, enc, log[order], [raws[i] for i in order.tolist()])
    ros2 = {t.msgtype: t.schema.data.decode() for t in out.values() if t.encoding == "cdr" and t.schema}
    store = mcap_index.typestore_for(ros2) if ros2 else None
    return out, store


# --- paths into decoded messages (dicts from JSON, protobuf messages, rosbags dataclasses) -----------------


class Missing(Exception):
    """A path step that is not in the message: `step` and the fields that are there."""

    def __init__(self, step: str, there: list[str]):
        super().__init__(step)
        self.step, self.there = step, there


def field_names(obj) -> list[str]:
    if isinstance(obj, dict):
        return [str(k) for k in obj]
    d = getattr(type(obj), "DESCRIPTOR", None)
    if d is not None and hasattr(d, "fields"):
        return [f.name for f in d.fields]
    return [n for n in getattr(obj, "__dataclass_fields__", {}) if n != "__msgtype__"]


def _has(obj, name: str) -> bool:
    d = getattr(type(obj), "DESCRIPTOR", None)
    if d is not None and hasattr(d, "fields_by_name"):
        return name in d.fields_by_name  # not a method of the message class
    return hasattr(obj, name) and not callable(getattr(obj, name))


def getter(path: str):
    """A function resolving `path` in one decoded message; raises Missing (or PathError for bad syntax)."""
    tokens = parse_path(path)

    def get(obj):
        for kind, arg in tokens:
            if kind == "attr":
                if isinstance(obj, dict):
                    if arg not in obj:
                        raise Missing(arg, field_names(obj))
                    obj = obj[arg]
                elif _has(obj, arg):
                    obj = getattr(obj, arg)
                else:
                    raise Missing(arg, field_names(obj))
            elif kind == "index":
                try:
                    obj = obj[arg]
                except (IndexError, KeyError, TypeError):
                    n = len(obj) if hasattr(obj, "__len__") else 0
                    raise Missing(f"[{arg}]", [f"{n} entries"]) from None
            else:
                obj = list(obj)[arg[0] : arg[1]]
        return obj

    return get


def fast_getter(path: str, first):
    """`getter(path)` made of C-level item/attribute getters, for a topic whose first message resolves:
    JSON dicts and lists index by key or position, protobuf messages by attribute. Raises what those
    raise (KeyError, AttributeError, IndexError, TypeError): the caller then resolves message by message."""
    getter(path)(first)  # the path is checked on the first message: a protobuf method is no field
    steps = []
    obj_is_dict = isinstance(first, dict)
    for kind, arg in parse_path(path):
        if kind == "attr" and not obj_is_dict:
            steps.append(operator.attrgetter(arg))
        else:
            steps.append(operator.itemgetter(slice(*arg) if kind == "slice" else arg))
    if not steps:
        return lambda m: m
    if len(steps) == 1:
        return steps[0]
    if len(steps) == 2:
        a, b = steps
        return lambda m: b(a(m))

    def get(m):
        for step in steps:
            m = step(m)
        return m

    return get


def resolve_all(path: str, msgs: list) -> list:
    """`path` in every message: the fast getter when the topic is regular, else one by one (raises
    Missing or PathError for the first message that lacks it)."""
    if not msgs:
        return []
    get = getter(path)
    try:
        fast = fast_getter(path, msgs[0])
        return list(map(fast, msgs))
    except Missing:
        raise
    except (KeyError, AttributeError, IndexError, TypeError):
        return [get(m) for m in msgs]


_VECTOR = (("x", "y", "z", "w"), ("x", "y", "z"), ("x", "y", "theta"))


def _vector_keys(v) -> tuple[str, ...] | None:
    names = set(field_names(v))
    return next((k for k in _VECTOR if set(k) <= names), None)


def _vector_keys_safe(v):
    return None if isinstance(v, (list, tuple, np.ndarray)) else _vector_keys(v)


def as_vector(v) -> np.ndarray:
    if isinstance(v, (bool, int, float, np.number)):
        return np.array([float(v)])
    if isinstance(v, (str, bytes)):
        raise PathError(f"a {type(v).__name__} value, not a number")
    if isinstance(v, np.ndarray):
        return v.astype(np.float64).ravel()
    keys = _vector_keys_safe(v)
    if keys is not None:
        get = (lambda k: v[k]) if isinstance(v, dict) else (lambda k: getattr(v, k))
        return np.array([float(get(k)) for k in keys])
    if hasattr(v, "__len__"):
        return np.asarray(list(v), dtype=np.float64).ravel()
    raise PathError(f"a {type(v).__name__} value, not a number")


def _batch(values: list) -> np.ndarray:
    """(N, k) float64 of regular values in one step; raises on anything irregular."""
    first = values[0]
    if isinstance(first, (bool, int, float)):
        return np.asarray(values, dtype=np.float64)[:, None]
    if isinstance(first, np.ndarray):
        return np.stack(values).astype(np.float64).reshape(len(values), -1)
    keys = None if isinstance(first, list) else _vector_keys_safe(first)
    if keys is not None:
        get = operator.itemgetter(*keys) if isinstance(first, dict) else operator.attrgetter(*keys)
        return np.asarray(list(map(get, values)), dtype=np.float64)
    if hasattr(first, "__len__") and not isinstance(
        first, (str, bytes, dict)
    ):  # JSON list, protobuf repeated
        width = len(first)
        if any(len(v) != width for v in values):
            raise ValueError("values of different widths")
        flat = np.fromiter(itertools.chain.from_iterable(values), dtype=np.float64, count=len(values) * width)
        return flat.reshape(len(values), width)
    raise TypeError(type(first).__name__)


# --- stamps -----------------------------------------------------------------------------------------------

_SEC, _NSEC = ("sec", "secs", "seconds"), ("nsec", "nanosec", "nsecs", "nanos")
AUTO_STAMPS = ("timestamp", "header.stamp")


def _stamp_parts(v) -> tuple[str, str] | None:
    names = set(field_names(v)) if not isinstance(v, (int, float, str, bytes, list)) else set()
    sec = next((n for n in _SEC if n in names), None)
    nsec = next((n for n in _NSEC if n in names), None)
    return (sec, nsec) if sec and nsec else None


def stamps(msgs: list, path: str, scale_ns: float) -> np.ndarray:
    """int64 ns of the stamp at `path` in every message: a {sec, nsec}-like struct, or a number in the
    source's time unit. Raises Missing or PathError."""
    vals = resolve_all(path, msgs)
    parts = _stamp_parts(vals[0]) if vals else None
    if parts is not None:
        pick = operator.itemgetter(*parts) if isinstance(vals[0], dict) else operator.attrgetter(*parts)
        sn = np.asarray(list(map(pick, vals)), dtype=np.int64).reshape(-1, 2)
        return sn[:, 0] * 1_000_000_000 + sn[:, 1]
    if vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return np.round(np.asarray(vals, dtype=np.float64) * scale_ns).astype(np.int64)
    raise PathError(f"{path!r} is not a stamp (a {{sec, nsec}} struct or a number)")


def auto_stamp_path(first) -> str | None:
    for p in AUTO_STAMPS:
        try:
            if _stamp_parts(getter(p)(first)) is not None:
                return p
        except (Missing, PathError):
            continue
    return None


# --- extraction -------------------------------------------------------------------------------------------


def _fields_hint(e: Missing) -> str:
    there = ", ".join(e.there[:12]) + (", ..." if len(e.there) > 12 else "")
    return there or "none"


def _missing_msg(topic: str, msgtype: str, path: str, e: Missing) -> str:
    where = f"in {msgtype}" if msgtype else "in the message"
    if e.step.startswith("["):
        return f"{topic}: path {path!r}: index {e.step} out of range {where} ({_fields_hint(e)})"
    return f"{topic}: no field {e.step!r} {where} (path {path!r}; fields there: {_fields_hint(e)})"


def extract(req, msgs: list, topic: str, msgtype: str) -> tuple[np.ndarray, tuple[str, str] | None]:
    """(values, problem) of one FieldRequest over decoded messages: (N, k) float64 (NaN where a message
    lacks it) or an object array of str for text; problem is (code, one line) for the first failure."""
    try:
        get = getter(req.path)
    except PathError as e:
        return np.zeros((len(msgs), 0)), ("bad_path", f"{topic}: {e}")
    if req.text:
        try:
            return np.array([str(get(m)) for m in msgs], dtype=object), None
        except Missing as e:
            return np.array([""] * len(msgs), dtype=object), (
                "bad_path",
                _missing_msg(topic, msgtype, req.path, e),
            )
    try:  # regular messages (the same width, the same name list): one step per field
        values = resolve_all(req.path, msgs)
        arr = _batch(values) if values else np.zeros((0, 0))
        if req.names:
            head = req.path.rpartition(".")[0]
            names = resolve_all(f"{head}.name" if head else "name", msgs)
            n0 = list(names[0])
            if not all(n == n0 for n in names):  # compared in C, list to list or to a repeated field
                raise ValueError("name lists differ")
            idx, missing = joint_indices(n0, req.names)
            if missing or max(idx) >= arr.shape[1]:
                raise ValueError("not every name")
            arr = arr[:, idx]
        elif req.indices:
            if max(req.indices) >= arr.shape[1] or min(req.indices) < -arr.shape[1]:
                raise ValueError("short")
            arr = arr[:, list(req.indices)]
        return arr, None
    except (Missing, PathError, ValueError, TypeError, KeyError, AttributeError):
        return _one_by_one(req, msgs, get, topic, msgtype)


def _one_by_one(req, msgs: list, get, topic: str, msgtype: str):
    width = len(req.names) if req.names else len(req.indices) if req.indices else None
    rows: list = []
    problem = None
    head = req.path.rpartition(".")[0]
    gn = getter(f"{head}.name" if head else "name")
    for m in msgs:
        try:
            v = as_vector(get(m))
            if req.names:
                try:
                    names = list(gn(m))
                except Missing:
                    raise PathError(f"no `name` list next to {req.path!r} to select joints by name") from None
                idx, missing = joint_indices(names, req.names)
                if missing:
                    raise PathError(f"joint(s) {', '.join(missing)} not in the message's name list")
                if idx and max(idx) >= len(v):
                    raise PathError(f"{req.path!r} has {len(v)} values for {len(names)} names")
                v = v[idx]
            elif req.indices:
                if max(req.indices) >= len(v) or min(req.indices) < -len(v):
                    raise PathError(
                        f"{req.path or 'value'} has {len(v)} entries, index {max(req.indices)} requested"
                    )
                v = v[list(req.indices)]
            rows.append(v)
        except Missing as e:
            problem = problem or ("bad_path", _missing_msg(topic, msgtype, req.path, e))
            rows.append(None)
        except (PathError, ValueError, TypeError) as e:
            code = "missing_joint" if "name list" in str(e) else "bad_path"
            problem = problem or (code, f"{topic}: {e}")
            rows.append(None)
    width = width or max((len(r) for r in rows if r is not None), default=0)
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        if r is not None and len(r) == width:
            out[i] = r
    return out, problem


# --- cameras ----------------------------------------------------------------------------------------------


def _image_view(m) -> SimpleNamespace:
    """A camera message's format/encoding and bytes, whatever decoded it (JSON bytes are base64)."""
    get = (
        (lambda k: m.get(k))
        if isinstance(m, dict)
        else (lambda k: getattr(m, k, None) if _has(m, k) else None)
    )
    data = get("data")
    if isinstance(data, str):
        data = base64.b64decode(data)
    elif data is not None:
        data = bytes(data)
    ns = SimpleNamespace(data=data or b"")
    if get("format") is not None:
        ns.format = get("format")
    else:
        for k in ("encoding", "width", "height", "step"):
            setattr(ns, k, get(k))
    return ns


def _images(ep, req, msgs, keep_bytes: bool) -> list[ImageRef] | None:
    from .ros import image_problem, image_ref

    if not msgs:
        return []
    views = [_image_view(m) for m in msgs]
    why = image_problem(views[0]) if views[0].data or hasattr(views[0], "format") else "no image data"
    if why is not None:
        ep.error(req.stream, "unsupported_encoding", f"{req.stream}: {why}")
        return None
    return [image_ref(v, keep_bytes, req.stream, i) for i, v in enumerate(views)]


# --- reading ----------------------------------------------------------------------------------------------


def episodes(path: Path, fmt: str, split: dict | None = None) -> list[EpisodeRef]:
    from . import ros

    if is_ros2(path):
        return ros.episodes(path, fmt, split)
    split = split or {"mode": "per_file"}
    if split["mode"] == "per_file":
        return [EpisodeRef(fmt, path, path.stem, None)]
    found, store = topics(path)
    t = found.get(split["topic"])
    if t is None:
        raise AdapterError(f"{path}: split topic {split['topic']!r} is not in the file")
    log = t.log_ns
    if split["mode"] == "topic":
        marks = log.tolist()
    else:
        msgs = _decode(t, store, t.raws)
        get = getter(split["path"] or "")
        marks = []
        for m, when in zip(msgs, log.tolist(), strict=True):
            try:
                if get(m) == split["value"]:
                    marks.append(when)
            except Missing:
                continue
    every = [tp.log_ns for tp in found.values()]
    first = static.recording_start(every)
    nonempty = [a for a in every if len(a)]
    start = first if first is not None else min((int(a.min()) for a in nonempty), default=0)
    end = max((int(a.max()) for a in nonempty), default=0) + 1
    bounds = sorted({start, *(m for m in marks if m >= start), end})
    return [
        EpisodeRef(fmt, path, f"{path.stem}#{k}", (a, b))
        for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True))
    ]


def _decode(t: Topic, store, raws) -> list:
    if t.encoding not in ENCODINGS:
        raise DecodeError(
            f"message encoding {t.encoding!r} is not one this engine reads ({', '.join(ENCODINGS)})"
        )
    dec = MessageDecoders(store).batch_decoder(t.encoding, t.schema)
    return dec(raws)


def read(ref: EpisodeRef, requests, opts: ReadOptions | None = None) -> RawEpisode:
    from . import ros

    opts = opts or ReadOptions()
    if is_ros2(ref.source):
        return ros.read(ref, requests, opts)
    ep = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    try:
        found, store = topics(ref.source)
    except AdapterError as e:
        ep.error("", "unreadable", str(e).split(": ", 1)[-1])
        return ep
    wall = static.recording_start([t.log_ns for t in found.values()]) is not None
    by_stream: dict[str, list] = {}
    for req in requests:
        by_stream.setdefault(req.stream, []).append(req)
    side = _sidecar_topics(ref, opts, set(by_stream) - set(found))
    stamp_paths = dict(opts.stamp_paths)
    for stream, reqs in by_stream.items():
        t, st = (found[stream], store) if stream in found else side.get(stream, (None, None))
        if t is None:
            ep.error(stream, "missing_stream", _missing_topic(ref, stream, found, side, opts))
            continue
        try:
            _read_stream(
                ep, t, reqs, st, ref.key if st is store else None, wall, stamp_paths.get(stream), opts
            )
        except Exception as e:  # whatever a damaged file does to a decoder: this stream's error, not a crash
            ep.error(stream, "unreadable", f"{stream}: cannot read: {type(e).__name__}: {e}")
    static.settle(ep)
    used = {
        found[s].encoding if s in found else side[s][0].encoding for s in by_stream if s in found or s in side
    }
    ep.metadata["reader"] = "mcap-" + "+".join(sorted(used))
    return ep


def _chunk_resolution(data: bytes, fmt: str) -> list[int] | None:
    """Width and height from a CompressedVideo stream's first chunk (its parameter sets), or None."""
    import av

    codec = av.CodecContext.create("h264" if fmt == "h264" else "hevc", "r")
    try:
        frames = codec.decode(av.Packet(data)) + codec.decode(None)
    except av.error.FFmpegError:
        return None
    return [frames[0].width, frames[0].height] if frames else None


def _sidecar_topics(ref: EpisodeRef, opts: ReadOptions, wanted: set[str]) -> dict[str, tuple]:
    """topic -> (Topic, store) of the requested topics that are not in the episode's file but in its
    sidecar MCAP (ABC-130k's annotation.mcap); empty when there is none or it does not open (said by
    `_missing_topic` for each topic then missing)."""
    if not opts.sidecar_topics or not wanted:
        return {}
    path = sidecar_path(ref.source, opts.sidecar_topics)
    try:
        side, store = topics(path)
    except (AdapterError, OSError):
        return {}
    return {k: (side[k], store) for k in wanted if k in side}


def _missing_topic(ref: EpisodeRef, stream: str, found: dict, side: dict, opts: ReadOptions) -> str:
    msg = f"topic {stream!r} is not in the file (topics: {', '.join(sorted(found)) or 'none'})"
    if not opts.sidecar_topics:
        return msg
    path = sidecar_path(ref.source, opts.sidecar_topics)
    if not path.is_file():
        return f"{msg}, and its sidecar {path} is missing"
    try:
        there = sorted(topics(path)[0])
    except (AdapterError, OSError) as e:
        return f"{msg}, and its sidecar {path} does not open: {e}"
    return f"{msg} nor in its sidecar {path} (topics: {', '.join(there) or 'none'})"


def _read_stream(ep: RawEpisode, t: Topic, reqs: list, store, key, wall: bool, stamp_path, opts) -> None:
    """One topic's requests into `ep`: decoded once, then each field along its path."""
    stream = t.name
    keep = np.arange(len(t.log_ns))
    if key is not None:  # a split episode: its span, and the static messages valid in every one
        a, b = key
        keep = np.flatnonzero(((t.log_ns >= a) & (t.log_ns < b)) | ((t.log_ns == 0) & wall))
    raws = t.raws.tolist() if hasattr(t.raws, "tolist") else list(t.raws)  # requested topics only
    if len(keep) != len(raws):
        raws = [raws[i] for i in keep.tolist()]
    try:
        msgs = _decode(t, store, raws)
    except DecodeError as e:
        code = "unsupported_encoding" if "not one this engine reads" in str(e) else "unknown_type"
        ep.error(stream, code, f"{stream}: {e}")
        return
    recv = t.log_ns[keep]
    header = _header(ep, stream, t.msgtype, msgs, stamp_path, opts)
    if len(msgs) == 0:
        ep.error(stream, "empty_stream", f"topic {stream!r} has no message in this episode")
    for req in reqs:
        if req.image:
            frames = _images(ep, req, msgs, opts.keep_image_bytes)
            if frames is not None:
                ep.images[stream] = ImageStream(stream, header if header is not None else recv, recv, frames)
            continue
        s = ep.streams.get(stream) or RawStream(stream, t.msgtype, header, recv)
        for fr in req.fields:
            vals, problem = extract(fr, msgs, stream, t.msgtype)
            if problem:
                ep.error(fr.key, *problem)
            s.values[fr.key] = vals
        ep.streams[stream] = s


def _header(ep, stream: str, msgtype: str, msgs: list, path: str | None, opts: ReadOptions):
    """The messages' own stamps (the contract's path for the topic, else a known one), or None."""
    if not msgs:
        return np.zeros(0, dtype=np.int64)
    chosen = path or auto_stamp_path(msgs[0])
    if chosen is None:
        return None
    try:
        st = stamps(msgs, chosen, opts.time_scale_ns())
    except Missing as e:
        ep.error(stream, "bad_stamp", _missing_msg(stream, msgtype, chosen, e) + " (the stamp path)")
        return None
    except (PathError, ValueError, TypeError) as e:
        ep.error(stream, "bad_stamp", f"{stream}: stamp: {e}")
        return None
    if path is None and not st.any():  # an unset protobuf timestamp reads as 0 everywhere: no stamp
        return None
    return st


# --- audit ------------------------------------------------------------------------------------------------


def _plain(obj, depth: int = 0):
    """A decoded message as dicts, lists and numbers (protobuf messages and rosbags dataclasses alike)."""
    if depth > 16 or isinstance(obj, (bool, int, float, str, bytes)) or obj is None:
        return obj
    if isinstance(obj, dict):
        return {k: _plain(v, depth + 1) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return obj.tolist() if obj.size <= MAX_COLUMNS else None
    if isinstance(obj, (list, tuple)) or (hasattr(obj, "__len__") and not field_names(obj)):
        return [_plain(v, depth + 1) for v in list(obj)[: MAX_COLUMNS + 1]]
    return {n: _plain(getattr(obj, n), depth + 1) for n in field_names(obj)}


def numeric_leaves(obj, prefix: str = ""):
    """(path, names, values) per group of numbers: an array of numbers, or the numeric scalars of one
    sub-message ({x, y, z}); stamps and covariances are left out (they say nothing of units)."""
    if not isinstance(obj, dict):
        return
    scalars: list[tuple[str, float]] = []
    for name, v in obj.items():
        if name in ("header", "timestamp") or "covariance" in name:
            continue
        if isinstance(v, bool):
            continue
        if isinstance(v, (int, float)):
            scalars.append((name, float(v)))
        elif (
            isinstance(v, list)
            and 0 < len(v) <= MAX_COLUMNS
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        ):
            yield f"{prefix}{name}", None, np.asarray(v, dtype=np.float64)
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v) and len(v) <= 8:
            for k, x in enumerate(v):  # repeated sub-messages: one group per entry
                yield from numeric_leaves(x, f"{prefix}{name}[{k}].")
        elif isinstance(v, dict):
            yield from numeric_leaves(v, f"{prefix}{name}.")
    if scalars:
        yield prefix.rstrip("."), [n for n, _ in scalars], np.array([x for _, x in scalars])


def _name_lists(obj, prefix: str = "") -> dict[str, list[str]]:
    """`path.name` lists of strings beside numeric arrays (a JointState-like message)."""
    out = {}
    if isinstance(obj, dict):
        names = obj.get("name")
        if isinstance(names, list) and names and all(isinstance(n, str) for n in names):
            out[prefix.rstrip(".") or ""] = names
        for k, v in obj.items():
            if isinstance(v, dict):
                out.update(_name_lists(v, f"{prefix}{k}."))
    return out


def schema_fields(schema) -> list[dict]:
    """The fields a schema declares: path, type and whether repeated (protobuf: its descriptor; JSON: its
    JSON Schema's properties). [] when there is no schema or it does not parse (the note says which)."""
    if schema is None:
        return []
    if schema.encoding == "protobuf":
        from .mcap_decode import proto_class

        return _proto_fields(proto_class(schema.name, schema.data).DESCRIPTOR, "", 0)
    if schema.encoding == "jsonschema":
        import json

        try:
            doc = json.loads(bytes(schema.data))
        except ValueError as e:
            raise DecodeError(f"schema {schema.name!r} is not JSON: {e}") from None
        return _json_fields(doc, "", 0)
    return []


def _proto_fields(desc, prefix: str, depth: int) -> list[dict]:
    from google.protobuf.descriptor import FieldDescriptor

    out = []
    for f in desc.fields:
        repeated = f.is_repeated if hasattr(f, "is_repeated") else f.label == FieldDescriptor.LABEL_REPEATED
        if f.message_type is not None:
            kind = f.message_type.full_name
            out.append({"path": prefix + f.name, "type": kind, "repeated": repeated})
            if depth < 4 and kind != "google.protobuf.Timestamp":
                out += _proto_fields(
                    f.message_type, prefix + f.name + ("[k]." if repeated else "."), depth + 1
                )
        else:
            names = {v: k for k, v in vars(FieldDescriptor).items() if k.startswith("TYPE_")}
            out.append(
                {"path": prefix + f.name, "type": names.get(f.type, "?")[5:].lower(), "repeated": repeated}
            )
    return out


def _json_fields(doc, prefix: str, depth: int) -> list[dict]:
    out = []
    props = doc.get("properties") if isinstance(doc, dict) else None
    for name, sub in (props or {}).items():
        if not isinstance(sub, dict):
            continue
        kind = sub.get("type", "?")
        if kind == "array":
            items = sub.get("items", {}) if isinstance(sub.get("items"), dict) else {}
            out.append({"path": prefix + name, "type": items.get("type", "?"), "repeated": True})
            if depth < 4 and items.get("type") == "object":
                out += _json_fields(items, f"{prefix}{name}[k].", depth + 1)
        else:
            out.append({"path": prefix + name, "type": kind, "repeated": False})
            if depth < 4 and kind == "object":
                out += _json_fields(sub, f"{prefix}{name}.", depth + 1)
    return out


def audit(path: Path, progress=None) -> dict:
    """Topics with schema, encoding, count, rate and span, the schema's fields, JointState-like names and
    numeric value ranges; static messages are said and kept out of the span."""
    from . import ros

    if is_ros2(path):
        return ros.audit(path, progress)
    found, store = topics(path)
    every = [t.log_ns for t in found.values()]
    start = static.recording_start(every)
    notes: list[str] = []
    entries = []
    total = sum(len(t.log_ns) for t in found.values())
    done = 0
    for name in sorted(found):
        t = found[name]
        log = t.log_ns
        n_static = int((log == 0).sum()) if start is not None else 0
        live = log[log > 0] if n_static else log
        entry: dict = {
            "name": name,
            "type": t.msgtype or "(schemaless)",
            "message_encoding": t.encoding,
            "schema_encoding": t.schema.encoding if t.schema is not None else "",
            "count": int(len(log)),
            "declared": int(len(log)),
        }
        entry.update(rate_stats(live))
        if n_static:
            entry["static"] = n_static
            notes.append(
                f"{name}: {n_static} static message(s) logged at time 0 (latched, valid from the start): "
                "kept out of the span, read as stamped at the recording's start"
            )
        try:
            entry["fields"] = schema_fields(t.schema)
        except DecodeError as e:
            notes.append(f"{name}: {e}")
        if t.encoding not in ENCODINGS:
            notes.append(
                f"{name}: message encoding {t.encoding!r} is not one this engine reads ({', '.join(ENCODINGS)})"
            )
            entries.append(entry)
            continue
        if len(log):
            k = max(1, len(log) // RANGE_MESSAGES)
            pick = list(range(0, len(log), k))
            try:
                msgs = _decode(t, store, [t.raws[i] for i in pick])
            except DecodeError as e:
                entry["decodes"] = "no"
                notes.append(f"{name}: {e}")
                entries.append(entry)
                continue
            entry["decodes"] = "ok"
            _describe(entry, msgs, t)
        entries.append(entry)
        done += len(log)
        if progress:
            progress(done, total)
    live_all = [a[a > 0] if start is not None else a for a in every]
    live_all = [a for a in live_all if len(a)]
    lo = min((int(a.min()) for a in live_all), default=0)
    hi = max((int(a.max()) for a in live_all), default=0)
    return {
        "format": "mcap",
        "path": str(path),
        "storage": [path.name],
        "episodes": 1,
        "duration_s": (hi - lo) / 1e9 if live_all else 0.0,
        "start_ns": lo if live_all else None,
        "messages": int(total),
        "streams": entries,
        "notes": notes,
    }


def _describe(entry: dict, msgs: list, t: Topic) -> None:
    stamp = auto_stamp_path(msgs[0])
    entry["has_header"] = stamp is not None
    if stamp is not None:
        entry["stamp_path"] = stamp
        try:
            st = stamps(msgs, stamp, 1e9)
            rate = rate_stats(st[st > 0])["rate_hz"]
            if rate:  # from every k-th message: k times the sampled rate
                entry["header_rate_hz"] = rate * max(1, len(t.log_ns) // RANGE_MESSAGES)
        except (Missing, PathError, ValueError, TypeError):
            pass
    first = _plain(msgs[0])
    names = _name_lists(first)
    if names:
        entry["joint_names"] = next(iter(names.values()))
        entry["name_lists"] = names
    view = _image_view(msgs[0])
    if view.data and (hasattr(view, "format") or getattr(view, "encoding", None)):
        if hasattr(view, "format") and str(view.format).lower() in VIDEO_CHUNKS:
            entry["encoding"] = str(view.format)
            entry["resolution"] = _chunk_resolution(view.data, str(view.format).lower())
        elif hasattr(view, "format"):
            import cv2

            img = cv2.imdecode(np.frombuffer(view.data, np.uint8), cv2.IMREAD_COLOR)
            entry["encoding"] = str(view.format)
            entry["resolution"] = [int(img.shape[1]), int(img.shape[0])] if img is not None else None
        else:
            entry["encoding"] = str(view.encoding)
            entry["resolution"] = [int(view.width or 0), int(view.height or 0)]
        entry["image"] = True
        return
    accs: dict[str, tuple[list | None, RangeAccumulator]] = {}
    for m in msgs:
        for p, nm, vals in numeric_leaves(_plain(m)):
            accs.setdefault(p, (nm, RangeAccumulator()))[1].add(vals[None, :])
    ranges = []
    for p, (nm, acc) in accs.items():
        r = acc.as_dict()
        if r is not None:
            ranges.append({"path": p, "names": nm, **r, **({"varying_width": True} if acc.mixed else {})})
    entry["ranges"] = ranges
