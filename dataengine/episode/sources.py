"""The adapter registry and the bridge from a contract to reader requests.

`dataengine` owns this mapping (adapters know nothing of contracts): it turns a contract's source globs into
paths, lists episodes with the right reader, and asks each reader for exactly the streams and values the
contract's fields and cameras name, under keys the canonicaliser looks up again.
"""

from __future__ import annotations

import fnmatch
import glob
import os
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from adapters import hdf5, lance_table, lerobot, mcap_msgs, rlds, ros, sniff, zarr_store
from adapters.types import (
    AdapterError,
    EpisodeError,
    EpisodeRef,
    FieldRequest,
    RawEpisode,
    ReadOptions,
    StreamRequest,
)
from dataengine.base.errors import EngineError
from dataengine.base.extras import require
from dataengine.contract import LoadedContract
from dataengine.contract.model import Contract
from dataengine.contract.reads import value_reads

READERS: dict[str, ModuleType] = {
    "ros1": ros,
    "ros2-sqlite3": ros,
    "ros2-mcap": ros,
    "mcap": mcap_msgs,  # ROS 2 channels only: adapters.ros, as a ROS 2 recording; else JSON/protobuf
    "hdf5": hdf5,
    "lerobot": lerobot,
    "zarr": zarr_store,
    "rlds": rlds,
    "lance": lance_table,
}


class SourceError(EngineError):
    """A source named by a contract cannot be found or opened."""


NEEDS = {
    "rlds": ("google.protobuf", "google_crc32c"),
    "lance": ("lance",),
}  # format -> optional modules it imports
EXTRA_FOR = {"rlds": "rlds", "lance": "lance"}  # format -> the extra that installs all of them


def reader_for(fmt: str) -> ModuleType:
    try:
        mod = READERS[fmt]
    except KeyError:
        raise SourceError(f"no reader for source format {fmt!r}; known: {', '.join(READERS)}") from None
    for module in NEEDS.get(fmt, ()):  # refused here, not as every episode's read error
        require(module, f"reading {fmt} sources", EXTRA_FOR.get(fmt))
    return mod


def require_for(mod: ModuleType, path: Path) -> None:
    """Refuse a source whose content needs an optional module (an MCAP file's protobuf channels)."""
    for module, what in getattr(mod, "optional_modules", lambda p: ())(path):
        require(module, f"{path}: reading {what}")


def resolve_files(lc: LoadedContract) -> list[Path]:
    """The contract's `source.files` globs, relative to its directory, sorted and de-duplicated."""
    out: list[Path] = []
    for pattern in lc.contract.source.files:
        p = Path(pattern)
        full = str(p if p.is_absolute() else lc.base_dir / p)
        hits = sorted(Path(h).resolve() for h in glob.glob(full))  # absolute: one identity per source
        out.extend(h for h in hits if h not in out)
    if not out:
        raise SourceError(
            f"{lc.path}: source.files {lc.contract.source.files} match nothing under {lc.base_dir}"
        )
    return out


def read_options(c: Contract, keep_image_bytes: bool = False) -> ReadOptions:
    return ReadOptions(
        control_hz=c.source.control_hz,
        time_key=c.source.time_key,
        time_unit=c.source.time_unit,
        keep_image_bytes=keep_image_bytes,
        video_pairing=c.source.video_pairing,
        stamp_paths=tuple(sorted(c.source.stamps.items())),
        video_path=c.source.video_path,
        sidecar_videos=c.source.sidecars.videos if c.source.sidecars else None,
        sidecar_metadata=c.source.sidecars.metadata if c.source.sidecars else None,
        sidecar_match=c.source.sidecars.match if c.source.sidecars else "episode_id",
        sidecar_topics=c.source.sidecars.topics if c.source.sidecars else None,
    )


@dataclass
class EpisodeListing:
    refs: list[EpisodeRef]
    problems: list[EpisodeError]  # sources that could not be listed, dataset-wide inconsistencies


MAX_SEARCH_DEPTH = 8  # a download's folders down to its recordings (ABC-130k: data/train/task=*/episode_*/)


def recordings_in(path: Path, c: Contract) -> list[Path]:
    """The recordings a folder given as a source stands for, sorted; [] when it is itself one (or not a
    folder). Those directly inside it (a folder of bags, of rosbag2 directories, of HDF5 files), else those
    below it whose names the contract's `source.files` end with (a whole download: ABC-130k's
    `episode.mcap`, `task=*/episode_*/` down); a sidecar file (`source.sidecars.topics`) is never one. A
    folder with none is refused in one line, not read as a broken recording."""
    path = Path(path)
    if not path.is_dir() or sniff.detect(path) is not None:
        return []
    side = {Path(c.source.sidecars.topics).name} if c.source.sidecars and c.source.sidecars.topics else set()
    direct = [p for p in sniff.recordings(path) if p.name not in side]
    if direct:
        return direct
    names = [Path(f).name for f in c.source.files]
    found = []
    for root, dirs, _files in os.walk(path):
        depth = len(Path(root).relative_to(path).parts)
        dirs[:] = sorted(d for d in dirs if not d.startswith(".")) if depth < MAX_SEARCH_DEPTH else []
        for p in sniff.recordings(Path(root)):
            if p.name not in side and any(fnmatch.fnmatch(p.name, n) for n in names):
                found.append(p)
                if p.is_dir() and p.name in dirs:
                    dirs.remove(p.name)  # a recording directory is not searched inside
    if not found:
        if sniff.looks_like_recording(path):
            return []  # a damaged recording (a rosbag2 folder naming a missing file): its reader says what
        raise SourceError(
            f"{path}: no {c.source.format} recording in this folder or below it (the contract's source.files "
            f"name {', '.join(sorted(set(names)))}): pass the recordings, or their folder"
        )
    return sorted(set(found))


def list_episodes(lc: LoadedContract, sources: list[Path] | None = None) -> EpisodeListing:
    """Every episode of the contract's sources. An unopenable source becomes a problem, not an exception,
    so the other sources are still listed."""
    c = lc.contract
    mod = reader_for(c.source.format)
    split = c.source.episodes.model_dump()
    refs: list[EpisodeRef] = []
    problems: list[EpisodeError] = []
    paths = sources if sources is not None else resolve_files(lc)
    # a folder of recordings (bags, rosbag2 directories, HDF5 files) is each of them, not one source
    paths = [r for p in paths for r in (recordings_in(p, c) or [p])]
    for path in paths:
        wrong = sniff.mismatch(path, c.source.format)
        if wrong:  # a reader that copes with the other format would hide the contract's mistake
            raise SourceError(wrong)
        try:
            require_for(mod, path)
            refs.extend(mod.episodes(path, c.source.format, split))
            if mod in (lerobot, rlds):  # metadata that disagrees with the files, damaged shards
                problems.extend(mod.dataset_problems(path, read_options(c)))
        except AdapterError as e:
            problems.append(EpisodeError(str(path), "*", "", "unreadable", str(e).split(": ", 1)[-1]))
    return EpisodeListing(refs, problems)


# --- contract -> requests -----------------------------------------------------------------------------


def field_requests(c: Contract) -> list[tuple[str, FieldRequest]]:
    """(stream, request) for every value the contract's fields read. Keys: the field name, or
    `<field>.<part>` for multi-part fields (position, orientation, linear, angular, velocity)."""
    return [(r.stream, FieldRequest(r.key, r.path, names=r.names, indices=r.indices)) for r in value_reads(c)]


def stream_requests(c: Contract, cameras: bool = True) -> list[StreamRequest]:
    by_stream: dict[str, list[FieldRequest]] = {}
    for stream, fr in field_requests(c):
        by_stream.setdefault(stream, []).append(fr)
    if c.language.source == "stream":
        by_stream.setdefault(c.language.stream, []).append(
            FieldRequest("language", c.language.path, text=True)
        )
    reqs = [StreamRequest(s, tuple(frs)) for s, frs in by_stream.items()]
    if cameras:
        reqs += [StreamRequest(cam.stream, image=True) for cam in c.cameras]
    return reqs


def read_episode(
    lc: LoadedContract, ref: EpisodeRef, keep_image_bytes: bool = False, cameras: bool = True
) -> RawEpisode:
    """Read one episode with exactly the contract's streams. Problems are in `RawEpisode.errors`."""
    c = lc.contract
    return reader_for(c.source.format).read(
        ref, stream_requests(c, cameras), read_options(c, keep_image_bytes)
    )
