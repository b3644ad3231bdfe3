"""What every reader returns: raw episodes of named, timestamped streams.

Readers extract values along generic paths (a dotted message path, JointState entries by name, array
indices) and report problems as structured `EpisodeError`s rather than raising, so one bad episode never
stops the others. Nothing here knows what a field means: that is the contract's job, in `dataengine`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


class AdapterError(Exception):
    """A source cannot be opened at all (wrong format, unreadable directory). One line, no traceback."""


@dataclass(frozen=True)
class EpisodeError:
    """One problem with one episode: printable as `FILE: episode E: field F: message`."""

    file: str
    episode: str
    field: str
    code: str  # stable machine code, e.g. unreadable, missing_stream, missing_joint
    message: str

    def __str__(self) -> str:
        fld = f" field {self.field}:" if self.field else ""
        return f"{self.file}: episode {self.episode}:{fld} {self.message}"


@dataclass(frozen=True)
class FieldRequest:
    """One value to extract from each message (or row) of a stream.

    `key` names the result. `path` is a dotted path with optional indexing (`pose.pose.orientation`,
    `position[3]`; empty = the message/row itself). `names` picks JointState-style entries by name from
    the array at `path`, looking up the message's own `name` list every time. `indices` picks array entries.
    """

    key: str
    path: str = ""
    names: tuple[str, ...] | None = None
    indices: tuple[int, ...] | None = None
    text: bool = False  # a string value (e.g. a language instruction), kept as str


@dataclass(frozen=True)
class StreamRequest:
    stream: str  # topic, dataset key or parquet column
    fields: tuple[FieldRequest, ...] = ()
    image: bool = False  # camera: collect frame references, never decode pixels


@dataclass
class RawStream:
    """Samples of one stream. `header_ns` is the message's own stamp where it has one; `recv_ns` is the
    bag's log time (grid formats: both equal the row time)."""

    name: str
    msgtype: str
    header_ns: np.ndarray | None
    recv_ns: np.ndarray
    values: dict[str, np.ndarray] = field(default_factory=dict)  # key -> (N, k) float64, NaN where missing

    def __len__(self) -> int:
        return len(self.recv_ns)

    def stamps(self, source: str = "header") -> np.ndarray:
        if source == "header" and self.header_ns is not None:
            return self.header_ns
        return self.recv_ns


@dataclass(frozen=True)
class ImageRef:
    """A camera frame, never decoded in pass 1: compressed bytes, or where to find it (file + key +
    index for an HDF5 array row, file + timestamp for a video frame)."""

    encoding: str  # jpeg, png, raw, video
    data: bytes | None = None
    file: str | None = None
    key: str | None = None
    index: int | None = None
    timestamp_s: float | None = None
    # raw pixels (a ROS sensor_msgs/Image): how to lay `data` out
    pixel_format: str | None = None  # rgb8, bgr8, rgba8, bgra8, mono8
    width: int | None = None
    height: int | None = None
    step: int | None = None  # bytes per row


@dataclass
class ImageStream:
    name: str
    header_ns: np.ndarray | None
    recv_ns: np.ndarray
    frames: list[ImageRef]

    def __len__(self) -> int:
        return len(self.recv_ns)

    def stamps(self, source: str = "header") -> np.ndarray:
        if source == "header" and self.header_ns is not None:
            return self.header_ns
        return self.recv_ns


@dataclass
class RawEpisode:
    source: str  # file or directory the episode came from
    episode_id: str
    format: str
    streams: dict[str, RawStream] = field(default_factory=dict)
    images: dict[str, ImageStream] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    errors: list[EpisodeError] = field(default_factory=list)
    # row-per-step formats: the columns each request's names or indices resolved to, so that two fields
    # reading one column can be told apart from two that read neighbours
    columns: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.errors

    def error(self, field: str, code: str, message: str) -> None:
        self.errors.append(EpisodeError(self.source, self.episode_id, field, code, message))


@dataclass(frozen=True)
class ReadOptions:
    """Reader settings that come from the contract but carry no semantics."""

    control_hz: float = 30.0  # grid formats without a time column: row k is at k / control_hz
    time_key: str | None = None  # grid formats: key/column holding each row's time
    time_unit: str = "s"  # s, ms, us, ns
    keep_image_bytes: bool = False  # pass 1 never needs pixels; pass 2 asks for them
    indexed_mcap: bool = True  # MCAP through its message indexes (adapters.mcap_index); False: rosbags only
    video_pairing: str = "index"  # LeRobot: rows meet video frames by frame_index, or by timestamp
    stamp_paths: tuple[tuple[str, str], ...] = ()  # JSON/protobuf MCAP: (topic, path of its own stamp)
    video_path: str | None = None  # LeRobot: the video path template, instead of info.json's
    # HDF5: templates of the episode's sidecar video and metadata files, and the key naming a record
    sidecar_videos: str | None = None
    sidecar_metadata: str | None = None
    sidecar_match: str = "episode_id"
    sidecar_topics: str | None = None  # MCAP: another MCAP file beside the episode's, whose topics join it

    def time_scale_ns(self) -> float:
        return {"s": 1e9, "ms": 1e6, "us": 1e3, "ns": 1.0}[self.time_unit]


def sidecar_path(episode_file: Path, template: str, **fields) -> Path:
    """A sidecar template (ReadOptions.sidecar_*) resolved beside an episode's file: `{episode}` is the
    file's folder name, `{task}` its parent's."""
    folder = Path(episode_file).parent
    return folder / template.format(episode=folder.name, task=folder.parent.name, **fields)


@dataclass(frozen=True)
class EpisodeRef:
    """A located episode: enough to read it later, cheap to list."""

    format: str
    source: Path
    episode_id: str
    key: Any = None  # reader-specific: HDF5 demo group, LeRobot episode index, zarr (start, stop), time span
