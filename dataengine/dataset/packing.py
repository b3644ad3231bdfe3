"""Packing staged episodes into the dataset's files, as LeRobot v3 does: episodes in order, a new data file
when the next episode would take the current one past `data_mb`, a new video file per view likewise with
`video_mb` (or when the next episode's stream cannot share the file by stream copy). Video is remuxed,
never re-encoded; a file of one episode is its staged file, hard-linked. Each packed file is one unit of
work: any order, any worker, and a rerun skips the files whose pack record verifies."""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from dataengine.base.atomic import OutputError, commit, sha256_file, tmp_name
from dataengine.dataset import format as fmt
from dataengine.dataset.resume import DoneRecord, verified_pack, write_pack_record
from dataengine.dataset.video import StreamFormat, concat, probe


@dataclass(frozen=True, slots=True)
class Member:
    uid: str
    episode_index: int
    staged: str  # the staged part's path relative to the dataset root
    staged_sha256: str
    frames: int


@dataclass(frozen=True, slots=True)
class PackedFile:
    key: str  # "data" or a video key
    location: fmt.FileLocation
    members: tuple[Member, ...]

    @property
    def rel(self) -> str:
        return self.location.data_path() if self.key == "data" else self.location.video_path(self.key)

    def record_members(self) -> list:
        return [[m.uid, m.staged_sha256] for m in self.members]


@dataclass(frozen=True)
class PackUnit:
    out: str
    file: PackedFile
    fps: float


@dataclass(frozen=True)
class Packed:
    rel: str
    sha256: str
    reused: bool


@dataclass(frozen=True, slots=True)
class Slot:
    """An episode's place in one packed file: the file and the frames of the episodes before it there."""

    location: fmt.FileLocation
    frames_before: int


@dataclass(frozen=True)
class PackPlan:
    files: tuple[PackedFile, ...]
    slots: dict[str, dict[str, Slot]]  # uid -> key -> slot

    def rels(self) -> list[str]:
        return [f.rel for f in self.files]


def _limit(mb: float) -> int:
    return int(mb * 1024 * 1024)


def plan_packing(out: Path, records: list[DoneRecord], lengths: list[int], data_mb: float, video_mb: float):
    """The packing of these staged episodes (in episode order). Deterministic: it depends only on the
    staged files, which are themselves deterministic."""
    keys = ["data", *sorted({p.key for r in records for p in r.parts if p.key != "data"})]
    files: list[PackedFile] = []
    slots: dict[str, dict[str, Slot]] = {r.uid: {} for r in records}
    for key in keys:
        limit = _limit(data_mb if key == "data" else video_mb)
        groups: list[list[Member]] = []
        size = frames = 0
        stream: tuple[StreamFormat, bool | None] | None = None
        for rec, n in zip(records, lengths, strict=True):
            part = rec.part(key)
            if part is None:
                continue
            # a file holds one stream format, and either copies or our encodes, so info.json can say which
            this = (probe(out / part.rel), part.copied) if key != "data" else None
            if not groups or size + part.size > limit or this != stream:
                groups.append([])
                size = frames = 0
            stream = this
            slots[rec.uid][key] = Slot(fmt.FileLocation.of(len(groups) - 1), frames)
            groups[-1].append(Member(rec.uid, rec.placement[0], part.rel, part.sha256, n))
            size += part.size
            frames += n
        files += [PackedFile(key, fmt.FileLocation.of(i), tuple(g)) for i, g in enumerate(groups)]
    return PackPlan(tuple(files), slots)


def views_to_encode(
    records: list[DoneRecord], known: dict[str, set[str]] | None = None
) -> dict[str, set[str]]:
    """uid -> the video keys it must encode rather than copy, so that every view holds one codec and
    info.json's `video.codec` is true of each of its files: where a view's episodes would mix codecs (an
    H.264 source copied where its cut falls on a keyframe, encoded to AV1 where it does not), the copies
    that are not AV1 are encoded too. A pure function of what each episode could be (its `copyable`), never
    of what was staged before, so a resumed or repaired run decides the same. `known`: key -> codecs of
    a finished dataset's files that are not staged again."""
    would = {}  # (uid, key) -> the codec staging gives unless told to encode
    for r in records:
        for part in r.parts:
            if part.key != "data":
                would[(r.uid, part.key)] = part.copyable or fmt.ENCODED_CODEC
    out: dict[str, set[str]] = {}
    for key in sorted({k for _, k in would}):
        codecs = {c for (_, k), c in would.items() if k == key} | set((known or {}).get(key, ()))
        if len(codecs) > 1:
            for (uid, k), c in would.items():
                if k == key and c != fmt.ENCODED_CODEC:
                    out.setdefault(uid, set()).add(key)
    return out


def staged_as(record: DoneRecord, encode: set[str]) -> bool:
    """Whether a staged episode's videos are what staging with `encode` gives: a copy exactly where one is
    possible and not refused."""
    return all(
        p.copied == (p.copyable is not None and p.key not in encode) for p in record.parts if p.key != "data"
    )


def layout_of(meta) -> list[tuple[int, int, dict[str, Slot]]]:
    """A finished dataset's packing, read back from its meta/episodes: (episode_index, length, key -> slot)
    per episode, in episode order."""
    out = []
    for e in meta.episodes:
        slots = {"data": Slot(_location(e.data_path), e.data_row)}
        for view, span in e.videos.items():
            slots[fmt.view_key(view)] = Slot(_location(span.path), round(span.from_timestamp * meta.fps))
        out.append((e.index, e.length, slots))
    return out


def _location(path: Path) -> fmt.FileLocation:
    chunk, file = path.parent.name, path.stem  # chunk-XXX/file-YYY.ext
    return fmt.FileLocation(int(chunk.split("-")[1]), int(file.split("-")[1]))


def plan_from_layout(layout, uid_of: dict[int, str], staged: dict[str, DoneRecord]) -> PackPlan:
    """The packing a finished dataset has, with the staged parts that exist now: what rebuilding a damaged
    file of a finished dataset needs (its members are staged again first)."""
    groups: dict[tuple[str, fmt.FileLocation], list[Member]] = {}
    slots: dict[str, dict[str, Slot]] = {}
    for index, length, where in layout:
        uid = uid_of[index]
        rec = staged.get(uid)
        slots[uid] = dict(where)
        for key, slot in where.items():
            part = rec.part(key) if rec else None
            groups.setdefault((key, slot.location), []).append(
                Member(uid, index, part.rel if part else "", part.sha256 if part else "", length)
            )
    files = tuple(PackedFile(key, loc, tuple(m)) for (key, loc), m in groups.items())
    return PackPlan(files, slots)


def pack_file(unit: PackUnit) -> Packed:
    """Runs in a worker: write one packed file unless its pack record says it is already there."""
    out, f = Path(unit.out), unit.file
    members = f.record_members()
    sha = verified_pack(out, f.rel, members)
    if sha is not None:
        return Packed(f.rel, sha, True)
    import av

    dst = out / f.rel
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        if len(f.members) == 1:  # a file of one episode is its staged file: linked, nothing copied
            _link(out / f.members[0].staged, dst)
        elif f.key == "data":
            _concat_parquet([out / m.staged for m in f.members], dst)
        else:
            concat([(out / m.staged, m.frames) for m in f.members], unit.fps, dst)
    except (OSError, av.error.FFmpegError) as e:  # disk full, permissions: one line naming the file
        raise OutputError(f"{dst}: cannot pack {len(f.members)} episode(s) into it: {e}") from None
    sha = sha256_file(dst)
    write_pack_record(out, f.rel, members, sha)
    return Packed(f.rel, sha, False)


def _link(src: Path, dst: Path) -> None:
    tmp = tmp_name(dst)
    tmp.unlink(missing_ok=True)
    try:
        os.link(src, tmp)
    except OSError:  # a file system without hard links
        shutil.copyfile(src, tmp)
    commit(tmp, dst)


def _concat_parquet(parts: list[Path], dst: Path) -> None:
    """One row group per episode, streamed: memory holds one episode at a time."""
    import pyarrow.parquet as pq

    tmp = tmp_name(dst)
    try:
        writer = None
        for p in parts:
            t = pq.ParquetFile(p).read()
            if writer is None:
                writer = pq.ParquetWriter(tmp, t.schema)
            writer.write_table(t, row_group_size=max(t.num_rows, 1))
        writer.close()
        commit(tmp, dst)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
