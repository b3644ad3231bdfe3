"""TFRecord framing, verified: each record is `length (uint64 LE), masked crc32c of the length, data, masked
crc32c of the data`. Listing reads only the 12-byte headers and seeks past the data, so a shard's records are
found without reading their bytes; reading a record checks both checksums. A record whose length checksum
fails ends the listing of its shard (the next record's position is unknown), one whose data checksum fails is
an error for that record only.

crc32c comes from google-crc32c (Google's maintained C implementation, with a pure-Python fallback).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

_MASK_DELTA = 0xA282EAD8
_HEADER = 12  # uint64 length + uint32 masked crc of it
_FOOTER = 4  # uint32 masked crc of the data


class RecordError(Exception):
    """A damaged record: names the file, the record index and the byte offset."""


@dataclass(frozen=True)
class RecordSpan:
    index: int  # position in the file, from 0
    offset: int  # byte offset of the record's header
    length: int  # data bytes


def masked_crc(data: bytes) -> int:
    import google_crc32c

    crc = google_crc32c.value(data)
    return (((crc >> 15) | (crc << 17)) + _MASK_DELTA) & 0xFFFFFFFF


def list_records(path: Path) -> tuple[list[RecordSpan], RecordError | None]:
    """Every record of a file by its header alone, and the error that stopped the listing early, if any."""
    spans: list[RecordSpan] = []
    size = path.stat().st_size
    with open(path, "rb") as f:
        offset = 0
        while offset < size:
            head = f.read(_HEADER)
            k = len(spans)
            if len(head) < _HEADER:
                return spans, RecordError(f"{path}: record {k} at byte {offset}: truncated header")
            (length,) = struct.unpack("<Q", head[:8])
            (crc,) = struct.unpack("<I", head[8:])
            if masked_crc(head[:8]) != crc:
                return spans, RecordError(f"{path}: record {k} at byte {offset}: length checksum mismatch")
            end = offset + _HEADER + length + _FOOTER
            if end > size:
                return spans, RecordError(
                    f"{path}: record {k} at byte {offset}: {length} bytes declared, the file ends first"
                )
            spans.append(RecordSpan(k, offset, length))
            offset = end
            f.seek(offset)
    return spans, None


def read_record(path: Path, span: RecordSpan) -> bytes:
    """The data of one record, both checksums verified."""
    with open(path, "rb") as f:
        f.seek(span.offset)
        raw = f.read(_HEADER + span.length + _FOOTER)
    where = f"{path}: record {span.index} at byte {span.offset}"
    if len(raw) < _HEADER + span.length + _FOOTER:
        raise RecordError(f"{where}: truncated")
    head, data, foot = raw[:_HEADER], raw[_HEADER:-_FOOTER], raw[-_FOOTER:]
    if (
        struct.unpack("<Q", head[:8])[0] != span.length
        or masked_crc(head[:8]) != struct.unpack("<I", head[8:])[0]
    ):
        raise RecordError(f"{where}: the header changed since it was listed")
    if masked_crc(data) != struct.unpack("<I", foot)[0]:
        raise RecordError(f"{where}: data checksum mismatch (a corrupted record)")
    return data


def write_records(path: Path, records: list[bytes]) -> None:
    """TFRecord framing around each record (for tests and fixtures)."""
    with open(path, "wb") as f:
        for data in records:
            head = struct.pack("<Q", len(data))
            f.write(head + struct.pack("<I", masked_crc(head)) + data + struct.pack("<I", masked_crc(data)))
