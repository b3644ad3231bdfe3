"""The keyframes of an MP4 from its sample table (moov/trak/mdia/minf/stbl: stss and stsz), read by seeking
over the top-level boxes: the media data is never read. video.encoder judges the keyframe spacing this way
at every level (a packed file of 100,000 frames: 3 ms, against 0.37 s for demuxing every packet, which
made it most of `--level meta`); a file whose table does not say (no moov, fragments, no video track) is
demuxed instead (validator.codec)."""

from __future__ import annotations

import struct
from pathlib import Path


def _boxes(data: bytes, start: int, end: int):
    """(type, payload start, payload end) of the boxes in data[start:end]."""
    i = start
    while i + 8 <= end:
        size, kind = struct.unpack_from(">I4s", data, i)
        head = 8
        if size == 1:
            if i + 16 > end:
                return
            size = struct.unpack_from(">Q", data, i + 8)[0]
            head = 16
        elif size == 0:
            size = end - i
        if size < head or i + size > end:
            return
        yield kind, i + head, i + size
        i += size


def _moov(path: Path) -> bytes | None:
    """The file's moov box, read by seeking over the top-level boxes (mdat is never read)."""
    with open(path, "rb") as f:
        f.seek(0, 2)
        total = f.tell()
        pos = 0
        while pos + 8 <= total:
            f.seek(pos)
            head = f.read(16)
            size, kind = struct.unpack_from(">I4s", head)
            hl = 8
            if size == 1:
                size, hl = struct.unpack_from(">Q", head, 8)[0], 16
            elif size == 0:
                size = total - pos
            if size < hl:
                return None
            if kind == b"moov":
                f.seek(pos)
                return f.read(size)
            pos += size
    return None


def longest_keyframe_run(path: Path) -> int | None:
    """The longest run of frames from a keyframe to the next (as counting packets would), from the first
    video track's sample table (stss, stsz); None where the file does not say (no moov, no video track,
    fragments, a damaged header)."""
    try:
        return _from_moov(_moov(path))
    except (OSError, struct.error):
        return None


def _from_moov(moov: bytes | None) -> int | None:
    if moov is None:
        return None
    head = 16 if struct.unpack_from(">I", moov)[0] == 1 else 8  # a 64-bit size takes 8 more bytes
    kinds = [kind for kind, _, _ in _boxes(moov, head, len(moov))]
    if b"mvex" in kinds:
        return None  # fragmented: the samples are in the fragments
    for kind, a, b in _boxes(moov, head, len(moov)):
        if kind != b"trak":
            continue
        found = _track(moov, a, b)
        if found is not None:
            return found
    return None


def _find(data: bytes, a: int, b: int, path: list[bytes]) -> tuple[int, int] | None:
    for kind, x, y in _boxes(data, a, b):
        if kind == path[0]:
            return (x, y) if len(path) == 1 else _find(data, x, y, path[1:])
    return None


def _track(moov: bytes, a: int, b: int) -> int | None:
    mdia = _find(moov, a, b, [b"mdia"])
    if mdia is None:
        return None
    hdlr = _find(moov, *mdia, [b"hdlr"])
    if hdlr is None or moov[hdlr[0] + 8 : hdlr[0] + 12] != b"vide":
        return None
    stbl = _find(moov, *mdia, [b"minf", b"stbl"])
    if stbl is None:
        return None
    stsz = _find(moov, *stbl, [b"stsz"])
    if stsz is None:
        return None
    count = struct.unpack_from(">I", moov, stsz[0] + 8)[0]
    stss = _find(moov, *stbl, [b"stss"])
    if stss is None:
        return 1 if count else 0  # no sync-sample table: every sample is a keyframe
    n = struct.unpack_from(">I", moov, stss[0] + 4)[0]
    sync = struct.unpack_from(f">{n}I", moov, stss[0] + 8)
    if not sync:
        return count
    runs = [sync[0] - 1] + [y - x for x, y in zip(sync, sync[1:], strict=False)] + [count - sync[-1] + 1]
    return max(runs)
