"""What a source file or directory is, from its magic bytes and layout, not its name: a contract that
declares `format: ros2-mcap` for a ROS 1 bag must be refused, not read by a reader that happens to cope.
"""

from __future__ import annotations

import re
from pathlib import Path

_TFRECORD_SHARD = re.compile(r"^.+-[^-.]+\.tfrecord-\d{5}-of-\d{5}$")

MAGIC = (
    (b"#ROSBAG V2.0", "ros1"),
    (b"\x89MCAP0\r\n", "mcap"),
    (b"\x89HDF\r\n\x1a\n", "hdf5"),
    (b"SQLite format 3\x00", "sqlite3"),
)
# the formats a detected kind may be declared as
COMPATIBLE = {
    "ros1": {"ros1"},
    "mcap": {"mcap", "ros2-mcap"},  # a bare MCAP file may carry ROS 2 messages
    "ros2-mcap": {"ros2-mcap"},
    "ros2-sqlite3": {"ros2-sqlite3"},
    "hdf5": {"hdf5"},
    "lerobot": {"lerobot"},
    "zarr": {"zarr"},
    "rlds": {"rlds"},
    "lance": {"lance"},
}
NAMES = {
    "ros1": "a ROS 1 bag",
    "mcap": "an MCAP file",
    "ros2-mcap": "a rosbag2 directory with MCAP storage",
    "ros2-sqlite3": "a rosbag2 directory with sqlite3 storage",
    "hdf5": "an HDF5 file",
    "lerobot": "a LeRobot dataset",
    "zarr": "a zarr store",
    "rlds": "an RLDS/TFDS dataset",
    "lance": "a Lance table",
}


def _magic(path: Path) -> str | None:
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError:
        return None
    return next((kind for magic, kind in MAGIC if head.startswith(magic)), None)


def detect(path: Path) -> str | None:
    """The source kind of `path` (a key of COMPATIBLE), or None when it is not recognised (the reader
    then says what is wrong with it)."""
    path = Path(path)
    if path.is_file():
        kind = _magic(path)
        if kind is None and _TFRECORD_SHARD.match(path.name):  # TFRecord has no magic: its name and framing
            return "rlds"
        return None if kind == "sqlite3" else kind
    if not path.is_dir():
        return None
    if (path / "metadata.yaml").is_file():
        storage = {_magic(p) for p in path.iterdir() if p.is_file() and p.suffix in (".mcap", ".db3")}
        if storage == {"mcap"}:
            return "ros2-mcap"
        if storage == {"sqlite3"}:
            return "ros2-sqlite3"
        return None
    if (path / "meta" / "info.json").is_file():
        return "lerobot"
    if (path / ".zgroup").is_file() or (path / "zarr.json").is_file():
        return "zarr"
    if (path / "dataset_info.json").is_file() and (path / "features.json").is_file():
        return "rlds"
    if (path / "_versions").is_dir() and any((path / "data").glob("*.lance")):
        return "lance"
    return None


# files that make a folder a recording of some format, whole or damaged (a rosbag2 folder naming a missing file)
RECORDING_MARKERS = (
    "metadata.yaml",
    "meta",
    "dataset_info.json",
    "features.json",
    ".zgroup",
    "zarr.json",
    "_versions",
)


def looks_like_recording(path: Path) -> bool:
    """Whether a folder that `detect` does not recognise still has a recording's own files: a damaged one,
    for its reader to explain, rather than a folder of recordings."""
    return any((Path(path) / m).exists() for m in RECORDING_MARKERS)


def recordings(path: Path) -> list[Path]:
    """The recordings directly inside a directory that is not itself one (a folder of bags, of rosbag2
    directories, of HDF5 files): each one an episode source, sorted; [] when there are none."""
    path = Path(path)
    if not path.is_dir() or detect(path) is not None:
        return []
    return sorted(p for p in path.iterdir() if not p.name.startswith(".") and detect(p) is not None)


def mismatch(path: Path, declared: str) -> str | None:
    """One line when `path` is recognisably not the declared format, else None."""
    kind = detect(path)
    if kind == "mcap" and declared == "ros2-mcap" and path.is_file():  # ROS 2 messages only, then
        from .mcap_msgs import channels, is_ros2

        if not is_ros2(path):
            other = sorted({enc for _, enc, _ in channels(path)} - {"cdr"})
            return (
                f"{path}: the contract declares format ros2-mcap, but this is an MCAP file with "
                f"{' and '.join(other)} channels (format: mcap)"
            )
    if kind is None or declared in COMPATIBLE.get(kind, {declared}):
        return None
    fits = sorted(COMPATIBLE[kind])
    return (
        f"{path}: the contract declares format {declared}, but this is {NAMES[kind]} "
        f"(format: {' or '.join(fits)})"
    )
