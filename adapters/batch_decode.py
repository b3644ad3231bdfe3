"""Batch decoding of fixed-layout messages straight from their serialized bytes.

Most robot streams repeat one layout: a JointState with the same name list, a PoseStamped with the same
frame_id, an Odometry. When every message of a topic has the same byte length, the byte offset of each
requested float64 is found once, with rosbags' own serializer (serialize the first message with the value
replaced by a sentinel and find the sentinel), and the column is then read for all messages at once with
NumPy. Nothing here re-implements CDR: offsets come from rosbags, and the result is checked against rosbags'
deserialisation of 16 messages spread over the stream. Any doubt (lengths differ, a string or name list
region differs between messages, a non-float64 leaf, a mismatch) returns None and the caller deserialises
every message with rosbags as usual.
"""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Sequence

import numpy as np

from .paths import PathError, joint_indices, parse_path, resolve
from .types import FieldRequest

_SENTINEL = 987654.3212345678


def _replace_leaf(obj, tokens: tuple, fn):
    """A copy of `obj` with the value at `tokens` replaced by fn(value); rosbags messages are dataclasses."""
    if not tokens:
        return fn(obj)
    kind, arg = tokens[0]
    if kind != "attr" or not dataclasses.is_dataclass(obj):
        raise PathError("only attribute paths are batch-decoded")
    return dataclasses.replace(obj, **{arg: _replace_leaf(getattr(obj, arg), tokens[1:], fn)})


def _offset_of(
    msg, msgtype: str, serialize, tokens: tuple, element: int | None, attr: str | None
) -> int | None:
    """Byte offset of one float64 leaf: an array element, a geometry attribute, or the value itself."""

    def put(value):
        if element is not None:
            arr = np.array(value, dtype=np.float64, copy=True)
            arr[element] = _SENTINEL
            return arr
        if attr is not None:
            return dataclasses.replace(value, **{attr: _SENTINEL})
        return _SENTINEL

    try:
        raw = serialize(_replace_leaf(msg, tokens, put), msgtype)
    except Exception:
        return None
    for fmt in ("<d", ">d"):
        pos = bytes(raw).find(struct.pack(fmt, _SENTINEL))
        if pos >= 0:
            return pos
    return None


def _stamp_offsets(msg, msgtype: str, serialize) -> tuple[int, int] | None:
    hdr = getattr(msg, "header", None)
    if hdr is None or not dataclasses.is_dataclass(hdr) or not hasattr(hdr.stamp, "sec"):
        return None
    st = hdr.stamp
    try:
        marked = dataclasses.replace(
            msg,
            header=dataclasses.replace(hdr, stamp=dataclasses.replace(st, sec=0x1234567, nanosec=0x7654321)),
        )
        raw = bytes(serialize(marked, msgtype))
    except Exception:
        return None
    a, b = raw.find(struct.pack("<i", 0x1234567)), raw.find(struct.pack("<I", 0x7654321))
    return (a, b) if a >= 0 and b >= 0 else None


@dataclasses.dataclass(frozen=True)
class _Layout:
    """Where one stream's requested values lie, found from a message with rosbags' serializer."""

    offsets: dict[str, list[int]]  # request key -> byte offset of each float64 column
    names: dict[str, list | None]  # request key -> the name list its indices were looked up in
    indices: dict[str, list[int]]  # request key -> element indices (arrays) or [] (scalars, attributes)
    stamps: tuple[int, int] | None  # header.stamp sec / nanosec offsets
    first_value: int  # bytes before it hold strings and name lists
    head: np.ndarray  # which of those bytes must be equal in every message (stamps, ROS 1 seq excluded)
    head_bytes: np.ndarray  # their values in the message the layout was found from


# Layouts found per (store, type, length, requests): most episodes of a source repeat the first one's.
# A hit is used only when the new stream's head bytes (name lists, frame ids, string lengths) equal the
# ones it was found from; the values are then checked against rosbags as on a miss.
_LAYOUTS: dict[tuple, _Layout] = {}
_MAX_LAYOUTS = 256


def _find_layout(first, raw0: bytes, msgtype: str, requests: list[FieldRequest], serialize, ros1: bool):
    length = len(raw0)
    offsets: dict[str, list[int]] = {}
    names: dict[str, list | None] = {}
    indices: dict[str, list[int]] = {}
    for req in requests:
        tokens = parse_path(req.path)
        try:
            value = resolve(first, req.path)
        except PathError:
            return None
        offs: list[int | None]
        names[req.key] = None
        if isinstance(value, np.ndarray):
            if value.dtype != np.float64 or value.ndim != 1:
                return None
            if req.names:
                try:
                    msg_names = list(resolve(first, _names_path(req.path)))
                except PathError:
                    return None
                idx, missing = joint_indices(msg_names, req.names)
                if missing:
                    return None
                names[req.key] = msg_names
            else:
                idx = list(req.indices) if req.indices else list(range(len(value)))
            if any(i >= len(value) or i < 0 for i in idx):
                return None
            offs = [_offset_of(first, msgtype, serialize, tokens, i, None) for i in idx]
            indices[req.key] = idx
        elif isinstance(value, float):
            if req.names or req.indices:
                return None
            offs = [_offset_of(first, msgtype, serialize, tokens, None, None)]
            indices[req.key] = []
        elif dataclasses.is_dataclass(value):
            fields = [f.name for f in dataclasses.fields(value)]
            attrs = [a for a in ("x", "y", "z", "w") if a in fields]
            if len(attrs) < 3 or any(not isinstance(getattr(value, a), float) for a in attrs):
                return None
            if req.names:
                return None
            picked = [attrs[i] for i in req.indices] if req.indices else attrs
            offs = [_offset_of(first, msgtype, serialize, tokens, None, a) for a in picked]
            indices[req.key] = []
        else:
            return None
        if any(o is None for o in offs):
            return None
        offsets[req.key] = offs  # type: ignore[assignment]
    stamps = _stamp_offsets(first, msgtype, serialize)
    first_value = min(min(v) for v in offsets.values()) if offsets else length
    head = np.ones(first_value, dtype=bool)
    if stamps is not None:
        head[stamps[0] : stamps[0] + 4] = False
        head[stamps[1] : stamps[1] + 4] = False
    if ros1 and stamps is not None:
        head[: min(4, first_value)] = False  # the ROS 1 header's seq counts up
    head_bytes = np.frombuffer(raw0, dtype=np.uint8, count=first_value)[head].copy()
    return _Layout(offsets, names, indices, stamps, first_value, head, head_bytes)


def _names_path(path: str) -> str:
    head = path.rpartition(".")[0]
    return (head + ".name") if head else "name"


def decode(
    raws: Sequence[bytes], msgtype: str, requests: list[FieldRequest], deserialize, serialize, ros1: bool
):
    """(header_ns or None, {key: (N, k) float64}) for all messages, or None to fall back."""
    n = len(raws)
    if n < 4 or any(r.text for r in requests):
        return None
    length = len(raws[0])
    packed = getattr(raws, "packed", None)  # adapters.mcap_index hands its messages over without copies
    if packed is not None:
        buf = packed()
        if buf is None:
            return None
    elif any(len(r) != length for r in raws):
        return None
    else:
        buf = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(n, length)
    big_endian = not ros1 and raws[0][1] == 0  # CDR encapsulation: 0x0000 big, 0x0001 little endian
    key = (
        getattr(deserialize, "__self__", deserialize),  # the typestore: the type's definition
        msgtype,
        ros1,
        big_endian,
        length,
        tuple((r.key, r.path, tuple(r.names or ()), tuple(r.indices or ())) for r in requests),
    )
    layout = _LAYOUTS.get(key)
    if layout is not None and not np.array_equal(
        buf[0, : layout.first_value][layout.head], layout.head_bytes
    ):
        layout = None  # another name list or frame id of the same length: find this stream's own
    if layout is None:
        layout = _find_layout(deserialize(raws[0], msgtype), raws[0], msgtype, requests, serialize, ros1)
        if layout is None:
            return None
        if len(_LAYOUTS) >= _MAX_LAYOUTS:
            _LAYOUTS.pop(next(iter(_LAYOUTS)))
        _LAYOUTS[key] = layout
    f8 = ">f8" if big_endian else "<f8"
    # the bytes before the first value hold strings and name lists: they must be the same everywhere
    fv = layout.first_value
    if layout.head.any() and not (buf[:, :fv][:, layout.head] == layout.head_bytes).all():
        return None
    values = {}
    for k, offs in layout.offsets.items():
        cols = [buf[:, o : o + 8].copy().view(f8)[:, 0] for o in offs]
        values[k] = np.stack(cols, axis=1).astype(np.float64)
    header = None
    stamps = layout.stamps
    if stamps is not None:
        i4 = ">i4" if big_endian else "<i4"
        u4 = ">u4" if big_endian else "<u4"
        sec = buf[:, stamps[0] : stamps[0] + 4].copy().view(i4)[:, 0].astype(np.int64)
        nsec = buf[:, stamps[1] : stamps[1] + 4].copy().view(u4)[:, 0].astype(np.int64)
        header = sec * 1_000_000_000 + nsec
    if not _agrees_with_rosbags(raws, msgtype, requests, deserialize, layout, values, header):
        return None
    return header, values


def _agrees_with_rosbags(raws, msgtype, requests, deserialize, layout: _Layout, values, header) -> bool:
    """Rosbags' own deserialisation of 16 messages spread over the stream (first and last included)
    gives the same values and stamps, bit for bit."""
    n = len(raws)
    sample = sorted({int(k) for k in np.linspace(0, n - 1, min(n, 16))})
    refs: dict[str, list] = {r.key: [] for r in requests}
    stamps = []
    for i in sample:
        m = deserialize(raws[i], msgtype)
        for req in requests:
            v = resolve(m, req.path)
            if isinstance(v, np.ndarray):
                idx = layout.indices[req.key]
                if req.names:
                    msg_names = list(resolve(m, _names_path(req.path)))
                    if msg_names != layout.names[req.key]:
                        idx, missing = joint_indices(msg_names, req.names)
                        if missing:
                            return False
                row = np.asarray(v, dtype=np.float64)[idx]
            elif isinstance(v, float):
                row = np.array([v])
            else:
                attrs = [a for a in ("x", "y", "z", "w") if hasattr(v, a)]
                picked = [attrs[j] for j in req.indices] if req.indices else attrs
                row = np.array([getattr(v, a) for a in picked], dtype=np.float64)
            refs[req.key].append(row)
        if header is not None:
            st = m.header.stamp
            stamps.append(st.sec * 1_000_000_000 + st.nanosec)
    for req in requests:
        rows = refs[req.key]
        if any(r.shape != rows[0].shape for r in rows):
            return False
        if not np.array_equal(np.stack(rows), values[req.key][sample], equal_nan=True):
            return False
    return header is None or np.array_equal(np.asarray(stamps, dtype=np.int64), header[sample])
