"""Indexed MCAP reading: every requested message located through the file's own summary and message indexes.

An MCAP file written by rosbag2 (or any indexed writer) ends with a summary: channels, schemas, statistics
and, per chunk, the file offset of one MessageIndex record per channel. A MessageIndex is a plain array of
(log_time, offset) pairs, so NumPy reads every message's position and time at once, and the header stamp of
every camera message is gathered from its first bytes without touching the pixels. rosbags' AnyReader would
parse metadata.yaml, compile the typestore and walk every record in Python; for pass 1 (no pixels) that is
most of the reading time.

Only the layout is read here; values are still decoded by rosbags (or its serializer-checked batch decoder),
with the types registered from the file's own schemas. Anything this path does not recognise (no summary, no
message index, an unknown compression or encoding, counts that disagree with the statistics, a record that is
not the message its index says) returns None, and the caller reads the file with rosbags as before.
"""

from __future__ import annotations

import hashlib
import mmap
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import static

_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 0x05, 0x06, 0x07
_MSG_HEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, record length, channel_id, sequence, log_time, publish_time


@dataclass
class TopicMessages:
    """All messages of one topic, in log-time order."""

    msgtype: str
    log_ns: np.ndarray  # int64
    chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]]  # (chunk bytes as uint8, data start, data length)
    order: np.ndarray  # permutation of the concatenated chunk entries into log-time order
    _flat_cache: tuple | None = None
    encoding: str = "cdr"  # the channel's message encoding
    schema: object = None  # the channel's mcap Schema record (None: a schemaless channel)

    def __len__(self) -> int:
        return len(self.log_ns)

    def _flat(self) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        if self._flat_cache is None:
            which = np.concatenate(
                [np.zeros(0, dtype=np.int64)]
                + [np.full(len(s), k, dtype=np.int64) for k, (_, s, _) in enumerate(self.chunks)]
            )
            start = np.concatenate([np.zeros(0, dtype=np.int64)] + [s for _, s, _ in self.chunks])
            length = np.concatenate([np.zeros(0, dtype=np.int64)] + [n for _, _, n in self.chunks])
            self._flat_cache = (
                [b for b, _, _ in self.chunks],
                which[self.order],
                start[self.order],
                length[self.order],
            )
        return self._flat_cache

    def raws(self) -> RawMessages:
        return RawMessages(self)

    def lengths(self) -> np.ndarray:
        return self._flat()[3]

    def gather(self, offset: int, width: int) -> np.ndarray | None:
        """(N, width) uint8: bytes [offset, offset + width) of every message, or None if one is shorter."""
        bufs, which, start, length = self._flat()
        if len(start) and int(length.min()) < offset + width:
            return None
        return _rows(bufs, which, start + offset, width)

    def header_stamps(self) -> np.ndarray | None:
        """The CDR header stamp (int32 sec, uint32 nanosec after the 4-byte encapsulation) of every message."""
        head = self.gather(0, 12)
        if head is None:
            return None
        little = head[:, 1] & 1
        if len(head) and not (little == little[0]).all():
            return None
        big = len(head) and not little[0]
        sec = head[:, 4:8].copy().view(">i4" if big else "<i4")[:, 0].astype(np.int64)
        nsec = head[:, 8:12].copy().view(">u4" if big else "<u4")[:, 0].astype(np.int64)
        return sec * 1_000_000_000 + nsec


class RawMessages(Sequence):
    """The serialized messages of one topic as a sequence of bytes, copied out only when asked for;
    `packed()` gives all of them as one (N, length) array when they share one length (batch decoding)."""

    def __init__(self, tm: TopicMessages):
        self._tm = tm
        self._bufs, self._which, self._start, self._length = tm._flat()

    def __len__(self) -> int:
        return len(self._start)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        s, n = int(self._start[i]), int(self._length[i])
        return self._bufs[int(self._which[i])][s : s + n].tobytes()

    def lengths(self) -> np.ndarray:
        return self._length

    def tolist(self) -> list[bytes]:
        """Every message as bytes, sliced from memoryviews of the chunks with plain ints (no NumPy scalar
        per message, and no copy of the chunks, which hold the other topics' messages too)."""
        views = [memoryview(b) for b in self._bufs]
        ends = self._start + self._length
        return [
            bytes(views[w][a:e])
            for w, a, e in zip(self._which.tolist(), self._start.tolist(), ends.tolist(), strict=True)
        ]

    def packed(self) -> np.ndarray | None:
        if len(self) == 0 or not (self._length == self._length[0]).all():
            return None
        return _rows(self._bufs, self._which, self._start, int(self._length[0]))


def _rows(bufs: list[np.ndarray], which: np.ndarray, start: np.ndarray, width: int) -> np.ndarray:
    """(N, width) uint8: bytes [start, start + width) of buffer `which` for every message. Each buffer is
    viewed as overlapping width-byte items, one per byte offset, so that NumPy copies a message with one
    memcpy (4x a join of memoryview slices, which made a Python object per message)."""
    item = np.dtype((np.void, width))
    out = np.empty(len(start), dtype=item)
    order = np.argsort(which, kind="stable")
    cuts = np.searchsorted(which[order], np.arange(len(bufs) + 1))
    for k, b in enumerate(bufs):
        idx = order[cuts[k] : cuts[k + 1]]
        if len(idx):
            items = np.ndarray((len(b) - width + 1,), dtype=item, buffer=b, strides=(1,))
            out[idx] = items[start[idx]]
    return out.view(np.uint8).reshape(len(start), width)


@dataclass
class IndexedBag:
    topics: dict[str, TopicMessages]  # every topic of the file(s), requested or not, with its type
    typestore: object  # rosbags typestore with the files' ROS 2 schemas registered (None: there are none)


_STORES: dict[str, object] = {}  # schema set digest -> typestore: bags of one dataset share their types


def typestore_for(schemas: dict[str, str]):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    digest = hashlib.sha256(repr(sorted(schemas.items())).encode()).hexdigest()
    store = _STORES.get(digest)
    if store is None:
        types: dict = {}
        for name, text in schemas.items():
            types.update(get_types_from_msg(text, name))
        # A ros2msg schema carries the definitions it depends on, so the file's own types usually suffice:
        # an empty store skips building ROS 2 Humble's ~0.3 s of types in every worker. A schema that
        # leaves a dependency out is read against Humble's definitions, as before.
        store = get_typestore(Stores.EMPTY)
        store.register(types)
        try:
            for name in schemas:
                store.get_msgdef(name)
        except KeyError:
            store = get_typestore(Stores.ROS2_HUMBLE)
            store.register(types)
        _STORES[digest] = store
    return store


_typestore_for = typestore_for  # the name tests/test_mcap_index.py knows


def _u64(buf, pos: int) -> int:
    return struct.unpack_from("<Q", buf, pos)[0]


def _chunk_records(mm, ci) -> np.ndarray | None:
    """The records region of one chunk as uint8, decompressed where needed."""
    pos = ci.chunk_start_offset
    if mm[pos] != _OP_CHUNK:
        return None
    pos += 1 + 8 + 8 + 8 + 8 + 4  # opcode, length, start time, end time, uncompressed size, crc
    (clen,) = struct.unpack_from("<I", mm, pos)
    compression = bytes(mm[pos + 4 : pos + 4 + clen]).decode()
    pos += 4 + clen
    rlen = _u64(mm, pos)
    pos += 8
    if compression == "":
        return np.frombuffer(mm, dtype=np.uint8, count=rlen, offset=pos)
    data = mm[pos : pos + rlen]
    if compression == "zstd":
        import zstandard

        raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=ci.uncompressed_size)
    elif compression == "lz4":
        import lz4.frame

        raw = lz4.frame.decompress(data)
    else:
        return None
    if len(raw) != ci.uncompressed_size:
        return None
    return np.frombuffer(raw, dtype=np.uint8)


def _message_index(mm, pos: int, channel: int) -> np.ndarray | None:
    if mm[pos] != _OP_MESSAGE_INDEX or struct.unpack_from("<H", mm, pos + 9)[0] != channel:
        return None
    (n,) = struct.unpack_from("<I", mm, pos + 11)
    return np.frombuffer(mm, dtype="<u8", count=n // 8, offset=pos + 15).reshape(-1, 2)


def _read_file(
    path: Path, span: tuple[int, int] | None, into: dict, schemas: dict, any_encoding: bool = False
) -> bool:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        if summary is None or not summary.chunk_indexes or summary.statistics is None:
            return False
        mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    channels = summary.channels
    for ch in channels.values():
        sc = summary.schemas.get(ch.schema_id)
        if ch.message_encoding == "cdr" and sc is not None and sc.encoding == "ros2msg":
            schemas[sc.name] = sc.data.decode()
        elif not any_encoding:
            return False
    found = dict.fromkeys(channels, 0)
    parts: dict[int, list] = {c: [] for c in channels}
    for ci in summary.chunk_indexes:
        if not ci.message_index_offsets:
            if ci.uncompressed_size > 0:
                return False  # a chunk without its message index: walk it with rosbags instead
            continue
        recs = None
        for cid, off in ci.message_index_offsets.items():
            if cid not in channels:
                return False
            idx = _message_index(mm, off, cid)
            if idx is None:
                return False
            found[cid] += len(idx)
            if len(idx) == 0:
                continue
            if recs is None:
                recs = _chunk_records(mm, ci)
                if recs is None:
                    return False
            log = idx[:, 0].astype(np.int64)
            at = idx[:, 1].astype(np.int64)
            if int(at.max()) + _MSG_HEAD > len(recs):
                return False
            head = recs[at[:, None] + np.arange(11)]
            length = head[:, 1:9].copy().view("<u8")[:, 0].astype(np.int64)
            chan = head[:, 9:11].copy().view("<u2")[:, 0]
            if not ((head[:, 0] == _OP_MESSAGE).all() and (chan == cid).all()):
                return False
            if span is not None:
                keep = (log >= span[0]) & (log < span[1])
                if span[0] >= static.WALL_CLOCK_NS:  # static messages (log time 0) hold in every episode
                    keep |= log == 0
                log, at, length = log[keep], at[keep], length[keep]
            # position in the file orders ties in log time as the file does
            parts[cid].append(
                (recs, log, at + _MSG_HEAD, length - (_MSG_HEAD - 9), ci.chunk_start_offset + at)
            )
    declared = summary.statistics.channel_message_counts
    if any(declared.get(c, 0) != n for c, n in found.items()):
        return False
    for cid, ch in channels.items():
        sc = summary.schemas.get(ch.schema_id)
        key = (sc.name if sc else "", ch.message_encoding, sc.encoding if sc else "", sc.data if sc else b"")
        if not any_encoding:  # ROS 2 storage: files of one bag agree on the type name (as rosbags requires)
            key = (key[0], "cdr", "ros2msg", b"")
        into.setdefault(ch.topic, []).append((key, parts[cid], sc))
    return True


def read(
    files: list[Path], span: tuple[int, int] | None = None, any_encoding: bool = False
) -> IndexedBag | None:
    """Every topic of the MCAP file(s) located through their indexes, or None: read with rosbags instead.
    `any_encoding`: channels of every message encoding (JSON, protobuf, ...), not only ROS 2 CDR."""
    per_topic: dict[str, list] = {}
    schemas: dict[str, str] = {}
    try:
        for f in files:
            if not _read_file(f, span, per_topic, schemas, any_encoding):
                return None
        topics: dict[str, TopicMessages] = {}
        for topic, entries in per_topic.items():
            kinds = {k for k, _, _ in entries}  # one type, encoding and schema per topic across files
            if len(kinds) != 1:
                return None
            (msgtype, encoding, _, _), sc = kinds.pop(), entries[0][2]
            pieces = [p for _, ps, _ in entries for p in ps]
            if pieces:
                log = np.concatenate([p[1] for p in pieces])
                pos = np.concatenate([np.full(len(p[1]), k, dtype=np.int64) for k, p in enumerate(pieces)])
                filepos = np.concatenate([p[4] for p in pieces])
                order = np.lexsort((filepos, pos, log))
            else:
                log, order = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
            chunks = [(p[0], p[2], p[3]) for p in pieces]
            topics[topic] = TopicMessages(msgtype, log[order], chunks, order, encoding=encoding, schema=sc)
        return IndexedBag(topics, typestore_for(schemas) if schemas or not any_encoding else None)
    except Exception:  # a damaged or unusual file: rosbags reads it and reports what is wrong
        return None
