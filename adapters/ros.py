"""ROS 1 `.bag`, ROS 2 bag directories (sqlite3 or MCAP storage) and bare `.mcap` files, via rosbags.

rosbags' `AnyReader` does the reading. Where it disagrees with the bag's own message counts (it can report
messages it then never iterates, e.g. when a bag's metadata.yaml lists topics in another order than the
storage's ids), the storage is read again directly, with the `mcap` library for MCAP and with sqlite3 for
`.db3`, and the episode records which reader produced it. A disagreement that no reader resolves is an
episode error, never a silently empty episode.

MCAP storage is first located through the file's own message indexes (adapters.mcap_index), which skips
rosbags' per-bag start-up and per-record walk; rosbags reads whatever that path does not recognise.

Camera messages are not deserialized: their header stamp is read from the serialized bytes, and the frame
is kept as its compressed bytes (or as a lazy reference to the message).
"""

from __future__ import annotations

import gc
import itertools
import sqlite3
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from . import batch_decode, mcap_index, static
from .paths import PathError, VectorConverter, compile_path, joint_indices, raw_getter, resolve
from .ranges import MAX_COLUMNS as MAX_RANGE_COLUMNS
from .ranges import RangeAccumulator, rate_stats
from .types import (
    AdapterError,
    EpisodeRef,
    FieldRequest,
    ImageRef,
    ImageStream,
    RawEpisode,
    RawStream,
    ReadOptions,
    StreamRequest,
)

FORMATS = ("ros1", "ros2-sqlite3", "ros2-mcap", "mcap")
_STAMPED_IMAGE = {"sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image"}


def _typestore(path: Path):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if path.suffix == ".bag" else Stores.ROS2_HUMBLE)


def is_ros_source(path: Path) -> bool:
    return path.suffix in (".bag", ".mcap") or (path.is_dir() and (path / "metadata.yaml").is_file())


def storage_files(path: Path) -> list[Path]:
    if path.is_dir():
        return sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
    return [path]


def _open(path: Path):
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([path], default_typestore=_typestore(path))
        reader.open()
    except Exception as e:  # rosbags raises many error types for damaged files
        raise AdapterError(f"{path}: cannot open bag: {type(e).__name__}: {e}") from None
    return reader


def _header_stamp_raw(raw: bytes, ros1: bool) -> int:
    """Header stamp from the serialized bytes of a header-first message, without deserializing it."""
    if ros1:  # seq uint32, sec uint32, nsec uint32
        _, sec, nsec = struct.unpack_from("<III", raw, 0)
    else:  # 4-byte CDR encapsulation, then sec int32, nanosec uint32
        endian = "<" if raw[1] & 1 else ">"
        sec, nsec = struct.unpack_from(endian + "iI", raw, 4)
    return sec * 1_000_000_000 + nsec


def _batch_stamps(msgs: list) -> np.ndarray | None:
    """header.stamp of every message as int64 ns, or None when the type has no header."""
    if not msgs:
        return np.zeros(0, dtype=np.int64)
    try:
        stamps = [m.header.stamp for m in msgs]
        sec = np.fromiter((st.sec for st in stamps), dtype=np.int64, count=len(stamps))
        nsec = np.fromiter((st.nanosec for st in stamps), dtype=np.int64, count=len(stamps))
    except AttributeError:
        got = [_stamp_of(m) for m in msgs]
        return None if any(g is None for g in got) else np.asarray(got, dtype=np.int64)
    return sec * 1_000_000_000 + nsec


def _stamp_of(msg) -> int | None:
    h = getattr(msg, "header", None)
    st = getattr(h, "stamp", None) if h is not None else None
    if st is None:
        return None
    sec = getattr(st, "sec", None)
    if sec is None:  # ROS 1 style naming in some decoders
        sec, nsec = getattr(st, "secs", 0), getattr(st, "nsecs", 0)
    else:
        nsec = st.nanosec
    return int(sec) * 1_000_000_000 + int(nsec)


class _Irregular(Exception):
    """Messages differ (name lists, widths): extract them one by one."""


class _FieldExtractor:
    """Pulls one FieldRequest out of successive messages, caching JointState name lookups."""

    def __init__(self, req: FieldRequest):
        self.req = req
        self.rows: list = []
        self.problem: tuple[str, str] | None = None
        self._names_key: list | None = None
        self._idx: list[int] = []
        head, _, _ = req.path.rpartition(".")
        self._get = compile_path(req.path)
        self._get_names = compile_path((head + ".name") if head else "name")
        self._vec = VectorConverter()
        self._sel = list(req.indices) if req.indices else None
        self._batch: np.ndarray | None = None
        self.width = len(req.names) if req.names else len(req.indices) if req.indices else None

    def extract_all(self, msgs: list) -> None:
        """Batch extraction: one list comprehension per field when the messages are regular (same
        JointState name list, same array width), which is most of the time; per message otherwise."""
        r = self.req
        try:
            if not msgs:
                return
            fast = raw_getter(r.path)
            values = [fast(m) for m in msgs] if fast is not None else [self._get(m) for m in msgs]
            if r.text:
                self.rows = [str(v) for v in values]
                return
            first = values[0]
            if isinstance(first, np.ndarray):
                if r.names:
                    head = r.path.rpartition(".")[0]
                    gn = raw_getter((head + ".name") if head else "name")
                    names = [gn(m) for m in msgs]
                    n0 = names[0]
                    if not all(n == n0 for n in names):
                        raise _Irregular
                    idx, missing = joint_indices(n0, r.names)
                    if missing or not idx:
                        raise _Irregular
                    arr = np.stack(values)
                    if max(idx) >= arr.shape[1]:
                        raise _Irregular
                    self._batch = arr[:, idx].astype(np.float64)
                    return
                arr = np.stack(values).astype(np.float64).reshape(len(values), -1)
            elif isinstance(first, (int, float, np.number, bool)):
                arr = np.asarray(values, dtype=np.float64)[:, None]
            else:
                getter = VectorConverter.field_getter(first)
                if getter is None:
                    raise _Irregular
                arr = np.array([getter(v) for v in values], dtype=np.float64)
            if r.names:
                raise _Irregular
            if self._sel is not None:
                if max(self._sel) >= arr.shape[1] or min(self._sel) < -arr.shape[1]:
                    raise _Irregular
                arr = arr[:, self._sel]
            self._batch = arr
        except (_Irregular, PathError, AttributeError, ValueError, TypeError):
            self._batch = None
            self.rows = []
            for m in msgs:
                self.add(m)

    def _fail(self, code: str, msg: str) -> None:
        if self.problem is None:
            self.problem = (code, msg)
        self.rows.append(None)

    def add(self, msg) -> None:
        r = self.req
        try:
            value = self._get(msg)
        except PathError as e:
            return self._fail("bad_path", str(e))
        if r.text:
            self.rows.append(str(value))
            return
        try:
            v = self._vec(value)
        except PathError as e:
            return self._fail("bad_path", str(e))
        if r.names:
            try:
                names = self._get_names(msg)
            except PathError:
                return self._fail("bad_path", f"no `name` list next to {r.path!r} to select joints by name")
            if names != self._names_key:  # list compare in C; re-index only when the name list changes
                idx, missing = joint_indices(names, r.names)
                if missing:
                    return self._fail(
                        "missing_joint",
                        f"joint(s) {', '.join(missing)} not in the message's "
                        f"name list ({', '.join(names) or 'empty'})",
                    )
                self._names_key, self._idx = list(names), idx
            if self._idx and max(self._idx) >= len(v):
                return self._fail("short_array", f"{r.path!r} has {len(v)} values for {len(names)} names")
            v = v[self._idx]
        elif self._sel is not None:
            if max(self._sel) >= len(v) or min(self._sel) < -len(v):
                return self._fail(
                    "short_array",
                    f"{r.path or 'value'} has {len(v)} entries, index {max(self._sel)} requested",
                )
            v = v[self._sel]
        self.rows.append(v)

    def array(self) -> np.ndarray:
        if getattr(self, "_batch", None) is not None:
            return self._batch
        if self.req.text:
            return np.array([x if x is not None else "" for x in self.rows], dtype=object)
        width = self.width or max((len(x) for x in self.rows if x is not None), default=0)
        if self.rows and all(x is not None and len(x) == width for x in self.rows):
            return np.stack(self.rows).astype(np.float64, copy=False)
        out = np.full((len(self.rows), width), np.nan)
        for i, x in enumerate(self.rows):
            if x is not None and len(x) == width:
                out[i] = x
        return out


class _Collector:
    """Accumulates one requested stream while messages arrive."""

    def __init__(self, req: StreamRequest, msgtype: str):
        self.req, self.msgtype = req, msgtype
        self.header: list[int] = []
        self.recv: list[int] = []
        self.frames: list[ImageRef] = []
        self.fields = [_FieldExtractor(f) for f in req.fields]
        self.msgs: list = []  # deserialized messages; fields are extracted in one batch at the end
        self.raws: list = []  # serialized messages, decoded at the end (batch_decode or rosbags)
        self.batch: tuple | None = None  # (header_ns, {key: values}) when batch decoding succeeded
        self.has_header = True
        self.failed = False  # messages do not decode: reported once, the rest skipped


def episodes(path: Path, fmt: str, split: dict | None = None) -> list[EpisodeRef]:
    """One bag = one episode, or one episode per span between split messages (topic/marker)."""
    split = split or {"mode": "per_file"}
    if split["mode"] == "per_file":
        return [EpisodeRef(fmt, path, path.stem if path.is_file() else path.name, None)]
    reader = _open(path)
    try:
        conns = [c for c in reader.connections if c.topic == split["topic"]]
        if not conns:
            raise AdapterError(f"{path}: split topic {split['topic']!r} is not in the bag")
        marks: list[int] = []
        for conn, t, raw in reader.messages(connections=conns):
            if split["mode"] == "topic":
                marks.append(t)
            else:
                v = resolve(reader.deserialize(raw, conn.msgtype), split["path"] or "")
                if v == split["value"]:
                    marks.append(t)
        start, end = reader.start_time, reader.end_time + 1
        if start == 0:  # static messages latched at 0 (adapters.static): the episodes begin with the rest
            later = next((t for _, t, _ in reader.messages(start=1)), None)
            start = later if later is not None and later >= static.WALL_CLOCK_NS else start
            marks = [m for m in marks if m >= start]
    finally:
        reader.close()
    bounds = sorted({start, *marks, end})
    refs = []
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        refs.append(EpisodeRef(fmt, path, f"{path.stem if path.is_file() else path.name}#{k}", (a, b)))
    return refs


def read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions | None = None) -> RawEpisode:
    ep = _read(ref, requests, opts or ReadOptions())
    static.settle(ep)  # messages latched at log time 0 hold from the start, not from 1970
    return ep


def _read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions) -> RawEpisode:
    keep_image_bytes = opts.keep_image_bytes
    ep = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    if opts.indexed_mcap and ref.source.suffix != ".bag":
        files = storage_files(ref.source)
        if (
            files
            and all(f.suffix == ".mcap" for f in files)
            and _read_indexed(ep, files, ref, requests, keep_image_bytes)
        ):
            return ep
        ep = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    try:
        reader = _open(ref.source)
    except AdapterError as e:
        ep.error("", "unreadable", str(e).split(": ", 1)[-1])
        return ep
    gc_was = gc.isenabled()
    gc.disable()  # messages are held until batch extraction; cyclic GC passes over them would cost ~2x
    try:
        _read_into(ep, reader, ref, requests, keep_image_bytes)
    except Exception as e:  # a truncated chunk can surface mid-iteration
        ep.error("", "unreadable", f"bag damaged while reading: {type(e).__name__}: {e}")
    finally:
        if gc_was:
            gc.enable()
        try:
            reader.close()
        except Exception:
            pass
    return ep


def _read_into(
    ep: RawEpisode, reader, ref: EpisodeRef, requests: list[StreamRequest], keep_bytes: bool
) -> None:
    ros1 = ref.source.suffix == ".bag"
    by_topic = {c.topic: c for c in reader.connections}
    wanted = {}
    for req in requests:
        conn = by_topic.get(req.stream)
        if conn is None:
            ep.error(
                req.stream,
                "missing_stream",
                f"topic {req.stream!r} is not in the bag (topics: {', '.join(sorted(by_topic)) or 'none'})",
            )
            continue
        wanted.setdefault(req.stream, []).append(_Collector(req, conn.msgtype))
    if not wanted:
        return
    conns = [c for c in reader.connections if c.topic in wanted]
    span = {} if ref.key is None else {"start": ref.key[0], "stop": ref.key[1]}
    counts = dict.fromkeys(wanted, 0)
    latched = []  # a split episode of a wall-clock recording: the static messages (log time 0) hold in it too
    if span and span["start"] >= static.WALL_CLOCK_NS:
        latched = list(reader.messages(connections=conns, start=0, stop=1))
    for conn, t, raw in itertools.chain(latched, reader.messages(connections=conns, **span)):
        counts[conn.topic] += 1
        _ingest(wanted[conn.topic], conn.msgtype, t, raw, reader, ros1, keep_bytes, ep)
    expected = {c.topic: c.msgcount for c in conns}
    short = {t: (counts[t], expected[t]) for t in wanted if span == {} and counts[t] < expected[t]}
    if short:
        _fallback(ep, ref, wanted, short, ros1, keep_bytes)
        _finish(ep, wanted)
        return
    store = reader.typestore
    codec = (reader.deserialize, store.serialize_ros1 if ros1 else store.serialize_cdr, ros1)
    _finish(ep, wanted, codec)


def _read_indexed(
    ep: RawEpisode, files: list[Path], ref: EpisodeRef, requests: list[StreamRequest], keep_bytes: bool
) -> bool:
    """The MCAP fast path (adapters.mcap_index); False when it does not apply and rosbags should read."""
    bag = mcap_index.read(files, ref.key)
    if bag is None or any(r.stream not in bag.topics for r in requests):
        return False  # missing topics are reported by the rosbags path, which also knows metadata.yaml
    store = bag.typestore
    deserialize = store.deserialize_cdr
    for req in requests:
        tm = bag.topics[req.stream]
        col = _Collector(req, tm.msgtype)
        col.recv = tm.log_ns
        if req.image and tm.msgtype in _STAMPED_IMAGE:
            stamps = tm.header_stamps()
            if stamps is None:
                return False
            raws = tm.raws()
            first = deserialize(raws[0], tm.msgtype) if raws else None
            why = image_problem(first) if first is not None else None
            if why is not None:
                ep.error(req.stream, "unsupported_encoding", f"{req.stream}: {why}")
                col.recv = []
            else:
                col.header = stamps
                if keep_bytes:
                    col.frames = [
                        image_ref(deserialize(r, tm.msgtype), True, req.stream, i) for i, r in enumerate(raws)
                    ]
                elif first is not None:
                    enc = image_ref(first, False, req.stream, 0).encoding
                    col.frames = [ImageRef(enc, key=req.stream, index=i) for i in range(len(tm))]
        elif req.image:
            col.recv = []
            for t, raw in zip(tm.log_ns.tolist(), tm.raws(), strict=True):
                _ingest([col], tm.msgtype, t, raw, None, False, keep_bytes, ep, deserialize(raw, tm.msgtype))
        else:
            col.raws = tm.raws()
        _finish(ep, {req.stream: [col]}, (deserialize, store.serialize_cdr, False))
    ep.metadata["reader"] = "mcap-index"
    return True


RAW_COLOUR = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")  # sensor_msgs/Image encodings converted
DEPTH = ("16uc1", "32fc1", "16sc1", "mono16", "32sc1")


# foxglove.CompressedVideo formats read here (one access unit per message, Annex B): name -> the NAL unit
# type of the parameter set a stream must start with (H.264 SPS, H.265 VPS)
VIDEO_CHUNKS = {"h264": 7, "h265": 32}


def _starts_decodable(data: bytes, fmt: str) -> bool:
    """Whether an Annex B chunk carries the parameter set decoding starts from (a mid-stream start does not)."""
    want, at = VIDEO_CHUNKS[fmt], data.find(b"\x00\x00\x01")
    while 0 <= at < len(data) - 3:
        b = data[at + 3]
        if (b & 0x1F if fmt == "h264" else (b >> 1) & 0x3F) == want:
            return True
        at = data.find(b"\x00\x00\x01", at + 3)
    return False


def image_problem(msg) -> str | None:
    """Why a camera message cannot become a colour view, or None. Judged from the first message of a
    topic in pass 1, so a wrong camera is a clear error, never a crash in pass 2 or a black video."""
    fmt = getattr(msg, "format", None)
    if fmt is not None and str(fmt).lower() in VIDEO_CHUNKS:  # foxglove.CompressedVideo
        f = str(fmt).lower()
        if not _starts_decodable(bytes(msg.data), f):
            return f"its first {f} chunk has no parameter set (SPS/VPS): the stream cannot be decoded from its start"
        return None
    if fmt is not None:  # CompressedImage: the bytes' magic decides, the format string explains
        head = bytes(msg.data[:8])
        f = str(fmt).lower()
        if "compresseddepth" in f:
            return f"a compressed depth image (format {fmt!r}, compressedDepth): depth is not a colour view"
        if head.startswith(b"\xff\xd8\xff") or head.startswith(b"\x89PNG"):
            return None
        return (
            f"CompressedImage format {fmt!r} is not an encoding this engine decodes (jpeg, png; "
            f"CompressedVideo: {', '.join(VIDEO_CHUNKS)})"
        )
    enc = str(getattr(msg, "encoding", ""))
    if enc.lower() in DEPTH:
        return f"a depth image ({enc}): depth is not a colour view, so this camera is refused"
    if enc.lower() not in RAW_COLOUR:
        return f"Image encoding {enc!r} is not one this engine converts ({', '.join(RAW_COLOUR)})"
    return None


def image_ref(msg, keep_bytes: bool, stream: str, index: int) -> ImageRef:
    fmt = str(getattr(msg, "format", "")).lower()
    if fmt in VIDEO_CHUNKS:  # one frame of a video stream: decodable only after the ones before it
        return ImageRef(fmt, data=bytes(msg.data) if keep_bytes else None, key=stream, index=index)
    if getattr(msg, "format", None) is not None:
        enc = "png" if bytes(msg.data[:4]) == b"\x89PNG" else "jpeg"
        return ImageRef(enc, data=bytes(msg.data) if keep_bytes else None, key=stream, index=index)
    return ImageRef(
        "raw",
        data=bytes(msg.data) if keep_bytes else None,
        key=stream,
        index=index,
        pixel_format=str(msg.encoding).lower(),
        width=int(msg.width),
        height=int(msg.height),
        step=int(msg.step),
    )


def _ingest(
    cols: list[_Collector],
    msgtype: str,
    t: int,
    raw: bytes,
    reader,
    ros1: bool,
    keep_bytes: bool,
    ep: RawEpisode,
    msg=None,
) -> None:
    for col in cols:
        if col.failed:
            continue
        if col.req.image:
            first = not col.frames
            if msg is None and msgtype in _STAMPED_IMAGE and not keep_bytes and not first:
                col.recv.append(t)  # pass 1: the stamp from the bytes, nothing deserialised
                col.header.append(_header_stamp_raw(raw, ros1))
                ref = col.frames[-1]
                col.frames.append(ImageRef(ref.encoding, key=col.req.stream, index=len(col.frames)))
                continue
            m = msg if msg is not None else reader.deserialize(raw, msgtype)
            if first and (why := image_problem(m)) is not None:
                ep.error(col.req.stream, "unsupported_encoding", f"{col.req.stream}: {why}")
                col.failed = True
                continue
            col.recv.append(t)
            st = _stamp_of(m)
            col.header.append(st if st is not None else t)
            col.has_header &= st is not None
            col.frames.append(image_ref(m, keep_bytes, col.req.stream, len(col.frames)))
            continue
        col.recv.append(t)
        if msg is None:  # hot path: keep the bytes; they are decoded in one batch at the end
            col.raws.append(raw)
        else:
            col.msgs.append(msg)


def _decode_collected(ep: RawEpisode, col: _Collector, codec) -> bool:
    """Turn a collector's raw bytes into values: batch decoding when the layout is fixed, else rosbags.
    Returns False when the messages do not decode (reported once)."""
    if not col.raws:
        return True
    deserialize, serialize, ros1 = codec
    fast = None
    try:
        fast = batch_decode.decode(col.raws, col.msgtype, list(col.req.fields), deserialize, serialize, ros1)
    except Exception:  # any surprise in the fast path: the general path decides
        fast = None
    if fast is not None:
        col.batch = fast
        col.raws = []
        return True
    try:
        col.msgs = [deserialize(r, col.msgtype) for r in col.raws]
    except Exception as e:
        ep.error(col.req.stream, "unknown_type", f"cannot decode {col.msgtype}: {type(e).__name__}: {e}")
        col.failed = True
        return False
    col.raws = []
    return True


def _finish(ep: RawEpisode, wanted: dict[str, list[_Collector]], codec=None) -> None:
    for topic, cols in wanted.items():
        for col in cols:
            if codec is not None and not col.req.image and not _decode_collected(ep, col, codec):
                continue
            recv = np.asarray(col.recv, dtype=np.int64)
            batch = col.batch
            if col.req.image:
                header = np.asarray(col.header, dtype=np.int64) if col.has_header else None
            elif batch is not None:
                header = batch[0]
            else:
                header = _batch_stamps(col.msgs)
            if col.req.image:
                ep.images[topic] = ImageStream(topic, header, recv, col.frames)
                continue
            s = ep.streams.get(topic) or RawStream(topic, col.msgtype, header, recv)
            for fx in col.fields:
                if batch is not None:
                    fx._batch = batch[1][fx.req.key]
                else:
                    fx.extract_all(col.msgs)
                if fx.problem:
                    code, msg = fx.problem
                    ep.error(fx.req.key, code, f"{topic}: {msg}")
                s.values[fx.req.key] = fx.array()
            ep.streams[topic] = s
            if len(recv) == 0 and not col.failed:
                ep.error(topic, "empty_stream", f"topic {topic!r} has no message in this episode")


# --- fallbacks when rosbags iterates fewer messages than the bag declares -----------------------------


def _fallback(ep, ref, wanted, short, ros1, keep_bytes) -> None:
    files = storage_files(ref.source)
    detail = ", ".join(f"{t}: {got} of {exp}" for t, (got, exp) in sorted(short.items()))
    for cols in wanted.values():  # start over for every requested topic: mixing readers is not safe
        for col in cols:
            col.__init__(col.req, col.msgtype)
    got: dict[str, int] = dict.fromkeys(wanted, 0)
    used = None
    try:
        if files and all(f.suffix == ".mcap" for f in files):
            used = "mcap"
            for f in files:
                for topic, t, msg in _iter_mcap(f, set(wanted)):
                    got[topic] += 1
                    _ingest(wanted[topic], wanted[topic][0].msgtype, t, b"", None, ros1, keep_bytes, ep, msg)
        elif files and all(f.suffix == ".db3" for f in files):
            used = "sqlite3"
            ts = _typestore(ref.source)
            for f in files:
                for topic, msgtype, t, raw in _iter_sqlite(f, set(wanted)):
                    got[topic] += 1
                    msg = ts.deserialize_cdr(raw, msgtype)
                    _ingest(wanted[topic], msgtype, t, raw, None, ros1, keep_bytes, ep, msg)
    except Exception as e:
        ep.error(
            "",
            "count_mismatch",
            f"rosbags iterated fewer messages than declared ({detail}); the "
            f"{used or 'direct'} fallback failed: {type(e).__name__}: {e}",
        )
        return
    still = {t: exp for t, (_, exp) in short.items() if got[t] != exp}
    if used is None or still:
        ep.error(
            "",
            "count_mismatch",
            f"rosbags iterated fewer messages than declared ({detail}) and no fallback reader recovered them",
        )
        return
    ep.metadata["reader"] = f"{used} (rosbags iterated {detail})"


def _iter_mcap(path: Path, topics: set[str]) -> Iterator[tuple[str, int, object]]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, msg in r.iter_decoded_messages(
            topics=sorted(topics), log_time_order=True
        ):
            yield channel.topic, message.log_time, msg


def _iter_sqlite(path: Path, topics: set[str]) -> Iterator[tuple[str, str, int, bytes]]:
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        ids = {row[0]: (row[1], row[2]) for row in con.execute("SELECT id, name, type FROM topics")}
        for tid, t, data in con.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp"):
            name, msgtype = ids[tid]
            if name in topics:
                yield name, msgtype, int(t), bytes(data)
    finally:
        con.close()


# --- audit ------------------------------------------------------------------------------------------------


class _MessagePass:
    """What one pass over a bag's messages collects per topic: log times, each message's first 16 bytes
    (header stamps), the first message, and every k-th message of a low-dimensional topic (value ranges)."""

    def __init__(self, reader, conns, progress=None):
        self.times: dict[str, list[int]] = {c.topic: [] for c in conns}
        self.heads: dict[str, list[bytes]] = {c.topic: [] for c in conns}
        self.first: dict[str, tuple[str, bytes]] = {}
        self.total = sum(c.msgcount for c in conns)
        stride = {c.topic: max(1, int(c.msgcount) // RANGE_MESSAGES) for c in conns if _ranged(c.msgtype)}
        self.sampled: dict[str, list] = {t: [] for t in stride}
        done = 0
        for conn, t, raw in reader.messages(connections=conns) if conns else []:
            self.times[conn.topic].append(t)
            self.heads[conn.topic].append(bytes(raw[:16]))
            self.first.setdefault(conn.topic, (conn.msgtype, raw))
            k = stride.get(conn.topic)
            if k is not None and (len(self.times[conn.topic]) - 1) % k == 0:
                self.sampled[conn.topic].append((conn.msgtype, bytes(raw)))
            done += 1
            if progress and done % 5000 == 0:
                progress(done, self.total)

    def use_storage_reader_if_short(self, path: Path, conns, notes: list[str]) -> None:
        """When rosbags iterated fewer messages than a topic declares: the storage's own reader's times
        (and first message) instead, said in a note."""
        declared = {c.topic: c.msgcount for c in conns}
        if not any(len(self.times[t]) < n for t, n in declared.items()):
            return
        got = _audit_fallback(path, set(declared))
        if got is None:
            return
        notes.append(
            "rosbags iterated "
            + ", ".join(
                f"{t}: {len(self.times[t])} of {n}"
                for t, n in sorted(declared.items())
                if len(self.times[t]) < n
            )
            + "; read with the storage's own reader"
        )
        for topic, (ts, msgtype, msg) in got.items():
            self.times[topic] = ts
            if msg is not None:
                self.first[topic] = (msgtype, msg)


def _topic_entry(
    reader, scan: _MessagePass, c, ts: np.ndarray, declared: int, real, ros1: bool, notes: list[str]
) -> dict:
    """One topic of the audit: type, counts, rate (static messages at log time 0 apart), what its first
    message says, value ranges, and the header clock's rate (or that its stamps are all 0)."""
    topic = c.topic
    entry = {"name": topic, "type": c.msgtype, "count": int(len(ts)), "declared": declared}
    n_static = int((ts == 0).sum()) if real is not None else 0
    entry.update(rate_stats(ts[ts > 0] if n_static else ts))
    if n_static:
        entry["static"] = n_static
        notes.append(
            f"{topic}: {n_static} static message(s) logged at time 0 (latched, valid from the start): "
            "kept out of the span, read as stamped at the recording's start"
        )
    if topic in scan.first:
        msgtype, payload = scan.first[topic]
        entry.update(_describe_first(reader, msgtype, payload, ros1))
    if scan.sampled.get(topic):
        entry["ranges"] = _value_ranges(reader, scan.sampled[topic])
    if entry.get("has_header") and len(scan.heads[topic]) == len(ts):
        hdr = _header_stamps(scan.heads[topic], ros1)
        if hdr is not None and len(hdr) > 1 and not hdr.any():
            entry["header_stamps_zero"] = True  # a driver that never sets them: no header clock
        elif hdr is not None:
            entry["header_rate_hz"] = rate_stats(hdr)["rate_hz"]
    return entry


def audit(path: Path, progress=None) -> dict:
    """Topics with type, count, rate and span; JointState names; camera resolution and encoding.

    Iterates log times without deserializing (fast); decodes only each topic's first message. When rosbags
    iterates fewer messages than it declares, the direct storage reader's times are used and that is noted.
    """
    reader = _open(path)
    ros1 = path.suffix == ".bag"
    try:
        conns = list(reader.connections)
        scan = _MessagePass(reader, conns, progress)
        notes = []
        scan.use_storage_reader_if_short(path, conns, notes)
        declared_of: dict[str, int] = {}
        for c in conns:
            declared_of[c.topic] = declared_of.get(c.topic, 0) + int(c.msgcount)
        every = {t: np.asarray(v, dtype=np.int64) for t, v in scan.times.items()}
        real = static.recording_start(list(every.values()))  # None unless some are static at log time 0
        topics = [
            _topic_entry(
                reader,
                scan,
                next(c for c in conns if c.topic == t),
                every[t],
                declared_of[t],
                real,
                ros1,
                notes,
            )
            for t in sorted(declared_of)
        ]
        total = scan.total
        return {
            "format": "ros1" if ros1 else ("mcap" if path.suffix == ".mcap" else "ros2"),
            "path": str(path),
            "storage": [p.name for p in storage_files(path)],
            "episodes": 1,
            "duration_s": (reader.end_time - (real or reader.start_time)) / 1e9 if total else 0.0,
            "start_ns": int(real or reader.start_time) if total else None,
            "messages": int(sum(len(v) for v in scan.times.values())),
            "streams": topics,
            "notes": notes,
        }
    except Exception as e:
        raise AdapterError(f"{path}: cannot read bag: {type(e).__name__}: {e}") from None
    finally:
        reader.close()


def layout(path: Path) -> list[tuple[str, str]]:
    """(topic, message type) of every connection, from the bag's index alone: recordings of one folder
    compared without reading their messages."""
    reader = _open(path)
    try:
        return sorted({(c.topic, c.msgtype) for c in reader.connections})
    finally:
        reader.close()


RANGE_MESSAGES = 2000  # value ranges in the audit come from about this many messages per topic
_NOT_RANGED = ("Image", "CompressedImage", "PointCloud2", "PointCloud", "LaserScan", "String", "TFMessage")


def _ranged(msgtype: str) -> bool:
    return not msgtype.rsplit("/", 1)[-1].endswith(_NOT_RANGED)


def _numeric_leaves(msg, prefix: str = ""):
    """(path, names, values) for each group of numbers in a message: an array field (JointState position,
    velocity, effort), or the scalar fields of one sub-message (pose.pose.position: x, y, z). Headers and
    covariances are left out: they say nothing about units."""
    fields = getattr(msg, "__dataclass_fields__", None)
    if fields is None:
        return
    scalars: list[tuple[str, float]] = []
    for name in fields:
        if name in ("header", "__msgtype__") or "covariance" in name or name.isupper():  # UPPER: constants
            continue
        v = getattr(msg, name)
        if isinstance(v, bool):
            continue
        if isinstance(v, (int, float, np.integer, np.floating)):
            scalars.append((name, float(v)))
        elif isinstance(v, np.ndarray) and v.dtype.kind in "fiu" and 0 < v.size <= MAX_RANGE_COLUMNS:
            yield f"{prefix}{name}", None, v.astype(np.float64).reshape(-1)
        elif hasattr(v, "__dataclass_fields__"):
            yield from _numeric_leaves(v, f"{prefix}{name}.")
    if scalars:
        yield prefix.rstrip("."), [n for n, _ in scalars], np.array([x for _, x in scalars])


def _value_ranges(reader, sampled: list) -> list[dict]:
    accs: dict[str, tuple[list | None, RangeAccumulator]] = {}
    for msgtype, raw in sampled:
        try:
            msg = reader.deserialize(raw, msgtype)
        except Exception:
            continue
        for path, names, vals in _numeric_leaves(msg):
            accs.setdefault(path, (names, RangeAccumulator()))[1].add(vals[None, :])
    out = []
    for path, (names, acc) in accs.items():
        r = acc.as_dict()
        if r is not None:
            out.append({"path": path, "names": names, **r, **({"varying_width": True} if acc.mixed else {})})
    return out


def _header_stamps(heads: list[bytes], ros1: bool) -> np.ndarray | None:
    """header.stamp of each message from its first bytes, without deserialising: ROS 1 `seq, sec, nsec`
    (uint32 LE), ROS 2 CDR `encapsulation, sec (int32), nanosec (uint32)`. None when any is too short, or
    the stamps are not plausible times (the first field was not a header after all)."""
    if any(len(h) < 12 for h in heads):
        return None
    buf = np.frombuffer(b"".join(h[:12].ljust(12, b"\0") for h in heads), dtype="<u4").reshape(-1, 3)
    if not ros1 and any(h[1] not in (1, 3) for h in heads):  # big-endian CDR: not worth the branch
        return None
    sec, nsec = buf[:, 1].astype(np.int64), buf[:, 2].astype(np.int64)
    if (nsec >= 1_000_000_000).any():
        return None
    return sec * 1_000_000_000 + nsec


def _describe_first(reader, msgtype: str, payload, ros1: bool) -> dict:
    out: dict = {}
    try:
        msg = (
            payload
            if not isinstance(payload, (bytes, bytearray, memoryview))
            else reader.deserialize(payload, msgtype)
        )
    except Exception as e:
        return {"decodes": f"no ({type(e).__name__})"}
    out["decodes"] = "ok"
    out["has_header"] = _stamp_of(msg) is not None
    labels = {  # a command's `name: gripper`: what its numbers are, when only a convention says it
        k: str(v)[:40]
        for k in getattr(msg, "__dataclass_fields__", {})
        if k != "__msgtype__" and isinstance(v := getattr(msg, k), str) and v
    }
    if labels:
        out["labels"] = dict(list(labels.items())[:4])
    if msgtype.endswith("JointState"):
        out["joint_names"] = [str(n) for n in msg.name]
    if msgtype.endswith("CompressedImage"):
        import cv2

        img = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
        out["encoding"] = str(msg.format)
        out["resolution"] = [int(img.shape[1]), int(img.shape[0])] if img is not None else None
    elif msgtype.endswith("msg/Image"):
        out["encoding"] = str(msg.encoding)
        out["resolution"] = [int(msg.width), int(msg.height)]
    return out


def _audit_fallback(path: Path, topics: set[str]):
    files = storage_files(path)
    out: dict[str, tuple[list[int], str, object]] = {}
    try:
        if files and all(f.suffix == ".mcap" for f in files):
            for f in files:
                for topic, t, msg in _iter_mcap(f, topics):
                    ts, _, m = out.get(topic, ([], "", None))
                    ts.append(t)
                    out[topic] = (ts, type(msg).__name__, m if m is not None else msg)
            return out
        if files and all(f.suffix == ".db3" for f in files):
            ts_store = _typestore(path)
            for f in files:
                for topic, msgtype, t, raw in _iter_sqlite(f, topics):
                    ts, _, m = out.get(topic, ([], msgtype, None))
                    ts.append(t)
                    out[topic] = (ts, msgtype, m if m is not None else ts_store.deserialize_cdr(raw, msgtype))
            return out
    except Exception:
        return None
    return None
