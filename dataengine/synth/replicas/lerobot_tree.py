"""LeRobot trees as `LeRobotDataset` lays them out, for the replicas of published datasets.

v3.0 (`write_v30`):
- `data/chunk-000/file-000.parquet`: every episode's rows in one file (fixed-size float lists, LeRobot's
  `timestamp`, `frame_index`, `episode_index`, `index`, `task_index`, plus any per-frame scalars and strings).
- `videos/<key>/chunk-000/file-000.mp4` per camera: the episodes one after another, AV1 (libsvtav1, g 2,
  yuv420p, as LeRobot 0.4 encodes), each frame carrying its index within its episode in its pixels.
- `meta/episodes/chunk-000/file-000.parquet`: one row per episode with its data span, each video's file
  and time span, and per-episode `stats/<feature>/{min,max,mean,std,count}`.
- `meta/tasks.parquet` (the task text as its pandas index, as LeRobot writes it), `meta/info.json`,
  `meta/stats.json`.

v2.1 (`write_v21`): `data/chunk-000/episode_NNNNNN.parquet` and `videos/chunk-000/<key>/episode_NNNNNN.mp4`
(H.264, as the early RoboCOIN release) per episode; `meta/info.json`, `episodes.jsonl`,
`episodes_stats.jsonl`, `tasks.jsonl`. A layout's features are written to info.json as given, so a
replica keeps its source's own spelling (the early RoboCOIN `name` key for `names`).

These writers are is independent of the engine's own dataset writer (`dataengine/dataset/`), so a replica tests
the reader against the published layouts rather than against our own output.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from dataengine.synth.pattern import render_frame

os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its whole configuration per stream otherwise

DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
AV1 = {"crf": "30", "preset": "12", "svtav1-params": "lp=1"}  # one thread: the bytes repeat run to run
GOP = 2
TEXT = ("string", "language")  # `language`: LeRobot's newer per-frame text dtype (HIW-500's subtask events)


@dataclass
class Camera:
    key: str  # e.g. observation.images.top
    width: int
    height: int
    view: str = "primary"  # the tint render_frame gives it
    packed_stereo: bool = False  # a stereo pair side by side (HIW-500's head): the right image shifted


@dataclass
class ReplicaEpisode:
    """One episode's columns: feature name -> (T, k) float array, (T,) bool or int array, or a str that
    repeats on every row."""

    columns: dict[str, np.ndarray | str]
    task: str
    frames: int = 0

    def __post_init__(self):
        self.frames = next(len(v) for v in self.columns.values() if not isinstance(v, str))


@dataclass
class ReplicaLayout:
    """What info.json declares: the features (name -> dtype, shape, names) in upstream's order."""

    robot_type: str
    fps: int | Fraction  # a camera at 30000/1001 (NTSC) is a Fraction
    features: dict[str, dict]
    cameras: list[Camera] = field(default_factory=list)
    codec: str = "av1"  # av1 (LeRobot 0.4's libsvtav1), h264 (libx264, no B-frames) or hevc (libx265)
    video_mb: int = 500
    data_mb: int = 100
    # v2.1 trees laid out otherwise (BEHAVIOR-1K 2025: the chunk is the task, 8-digit episode numbers)
    data_path: str | None = None  # default V21_DATA
    video_path: str | None = None  # default V21_VIDEO
    own: tuple[str, ...] = ("timestamp", "frame_index", "episode_index", "index", "task_index")
    first_episode: int = 0
    chunks_size: int = 1000
    info_extra: dict = field(default_factory=dict)


def _json_fps(fps):
    """info.json's fps: a whole number as it is, an NTSC rate as its float (29.97002997002997)."""
    return float(fps) if isinstance(fps, Fraction) else fps


def _column(name: str, feat: dict, values: list):
    import pyarrow as pa

    dtype = feat["dtype"]
    if dtype in TEXT:
        return pa.array([v for ep in values for v in ep], pa.string())
    flat = np.concatenate(values)
    if dtype == "bool":
        return pa.array(flat.astype(bool).ravel())
    shape = feat["shape"]
    arr = pa.array(flat.astype(np.dtype(dtype)).ravel())
    # LeRobot stores a shape-(1,) feature as a plain value column (datasets.Value), wider ones as lists,
    # and a 2-D one ([2, 4]: two arms' quaternions) as lists of lists (datasets.Array2D)
    if shape == [1]:
        return arr
    for width in reversed(shape):
        arr = pa.FixedSizeListArray.from_arrays(arr, width)
    return arr


def _rows(ep: ReplicaEpisode, name: str, feat: dict):
    v = ep.columns[name]
    if feat["dtype"] in TEXT:
        return [v] * ep.frames if isinstance(v, str) else list(v)
    return np.asarray(v)


def _stats(x: np.ndarray) -> dict:
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    return {
        "min": x.min(0).tolist(),
        "max": x.max(0).tolist(),
        "mean": x.mean(0).tolist(),
        "std": x.std(0).tolist(),
        "count": [len(x)],
    }


def frame(k: int, cam: Camera) -> np.ndarray:
    if not cam.packed_stereo:
        return render_frame(k, cam.width, cam.height, cam.view)
    left = render_frame(k, cam.width // 2, cam.height, cam.view)
    right = np.roll(left, -max(2, cam.width // 50), axis=1)  # the same scene, a disparity to the left
    return np.concatenate([left, right], axis=1)


H264 = {"crf": "18", "preset": "veryfast", "threads": "1", "x264-params": "bframes=0"}
HEVC = {"crf": "23", "preset": "ultrafast", "x265-params": "log-level=error:pools=1:frame-threads=1"}
ENCODERS = {"av1": ("libsvtav1", AV1), "h264": ("libx264", H264), "hevc": ("libx265", HEVC)}


def encode(path: Path, lengths: list[int], cam: Camera, fps: int, codec: str = "av1") -> None:
    """The episodes one after another in one file, each frame carrying its index within its episode."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w", format="mp4") as c:
        name, options = ENCODERS[codec]
        s = c.add_stream(name, rate=fps)
        s.width, s.height, s.pix_fmt = cam.width, cam.height, "yuv420p"
        s.codec_context.gop_size = GOP if codec == "av1" else 10
        s.options = dict(options)
        for n in lengths:
            for k in range(n):
                img = frame(k, cam)
                for p in s.encode(av.VideoFrame.from_ndarray(img, format="bgr24")):
                    c.mux(p)
        for p in s.encode():
            c.mux(p)


OWN = ("timestamp", "frame_index", "episode_index", "index", "task_index")  # LeRobot's own columns


@dataclass
class _Plan:
    """Where each episode goes: its task index and its first row in the dataset."""

    lay: ReplicaLayout
    episodes: list[ReplicaEpisode]
    tasks: dict[str, int] = field(default_factory=dict)

    def __post_init__(self):
        for ep in self.episodes:
            self.tasks.setdefault(ep.task, len(self.tasks))
        self.lengths = [ep.frames for ep in self.episodes]
        self.starts = np.r_[0, np.cumsum(self.lengths)].astype(int)

    @property
    def data_features(self) -> dict[str, dict]:
        return {k: v for k, v in self.lay.features.items() if v["dtype"] != "video"}

    @property
    def numeric(self) -> list[str]:
        return [k for k, v in self.data_features.items() if v["dtype"] not in TEXT]

    def columns(self, e: int) -> dict[str, np.ndarray]:
        """Episode e's numeric columns, LeRobot's own included (for its statistics)."""
        ep, n, fps = self.episodes[e], self.lengths[e], float(self.lay.fps)
        own = {
            "timestamp": np.arange(n) / fps,
            "frame_index": np.arange(n),
            "episode_index": np.full(n, self.lay.first_episode + e),
            "index": self.starts[e] + np.arange(n),
            "task_index": np.full(n, self.tasks[ep.task]),
        }
        return {**{k: v for k, v in ep.columns.items() if not isinstance(v, str)}, **own}


def _data_table(p: _Plan):
    import pyarrow as pa

    cols = {
        name: _column(name, feat, [_rows(ep, name, feat) for ep in p.episodes])
        for name, feat in p.data_features.items()
        if name not in OWN
    }
    every = [p.columns(e) for e in range(len(p.episodes))]
    for name, dtype in zip(OWN, (np.float32, np.int64, np.int64, np.int64, np.int64), strict=True):
        if name in p.lay.own:
            cols[name] = pa.array(np.concatenate([c[name] for c in every]).astype(dtype))
    return pa.table(cols)


def _write_data(root: Path, p: _Plan) -> Path:
    import pyarrow.parquet as pq

    data = root / DATA_PATH.format(chunk_index=0, file_index=0)
    data.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(_data_table(p), data)
    return data


def _episode_row(p: _Plan, e: int) -> dict:
    a, b, fps = int(p.starts[e]), int(p.starts[e + 1]), float(p.lay.fps)
    row = {
        "episode_index": e,
        "tasks": [p.episodes[e].task],
        "length": b - a,
        "data/chunk_index": 0,
        "data/file_index": 0,
        "dataset_from_index": a,
        "dataset_to_index": b,
    }
    for cam in p.lay.cameras:
        row[f"videos/{cam.key}/chunk_index"] = 0
        row[f"videos/{cam.key}/file_index"] = 0
        row[f"videos/{cam.key}/from_timestamp"] = a / fps
        row[f"videos/{cam.key}/to_timestamp"] = b / fps
    row["meta/episodes/chunk_index"] = 0
    row["meta/episodes/file_index"] = 0
    cols = p.columns(e)
    for k in p.numeric:
        for stat, v in _stats(cols[k]).items():
            row[f"stats/{k}/{stat}"] = v
    return row


def _write_meta(root: Path, p: _Plan) -> list[Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    meta = root / "meta"
    (meta / "episodes/chunk-000").mkdir(parents=True, exist_ok=True)
    rows = [_episode_row(p, e) for e in range(len(p.episodes))]
    pq.write_table(pa.Table.from_pylist(rows), meta / "episodes/chunk-000/file-000.parquet")
    tasks = {
        "task_index": pa.array(list(p.tasks.values()), pa.int64()),
        "__index_level_0__": pa.array(list(p.tasks), pa.string()),  # pandas' index: the task text
    }
    pq.write_table(pa.table(tasks), meta / "tasks.parquet")
    every = [p.columns(e) for e in range(len(p.episodes))]
    stats = {
        k: _stats(np.concatenate([np.asarray(c[k], dtype=np.float64) for c in every])) for k in p.numeric
    }
    (meta / "stats.json").write_text(json.dumps(stats, indent=4) + "\n")
    lay = p.lay
    info = {
        "codebase_version": "v3.0",
        "robot_type": lay.robot_type,
        "total_episodes": len(p.episodes),
        "total_frames": int(p.starts[-1]),
        "total_tasks": len(p.tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": lay.data_mb,
        "video_files_size_in_mb": lay.video_mb,
        "fps": _json_fps(lay.fps),
        "splits": {"train": f"0:{len(p.episodes)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if lay.cameras else None,
        "features": {k: _with_video_info(k, v, lay) for k, v in lay.features.items()},
    }
    (meta / "info.json").write_text(json.dumps(info, indent=4) + "\n")
    return [meta / "info.json", meta / "stats.json", meta / "tasks.parquet"]


def write_v30(root: Path, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list[Path]:
    """The whole tree under `root`; returns the files written."""
    p = _Plan(lay, episodes)
    files = [_write_data(root, p)]
    for cam in lay.cameras:
        video = root / VIDEO_PATH.format(video_key=cam.key, chunk_index=0, file_index=0)
        encode(video, p.lengths, cam, lay.fps, lay.codec)
        files.append(video)
    return files + _write_meta(root, p)


V21_DATA = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
V21_VIDEO = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"


def _jsonl(path: Path, rows: list[dict]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def write_v21(root: Path, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list[Path]:
    """A v2.1 tree: one parquet and one MP4 per camera per episode, the JSON-lines metadata."""
    import pyarrow.parquet as pq

    p = _Plan(lay, episodes)
    table, files = _data_table(p), []
    data_path, video_path = lay.data_path or V21_DATA, lay.video_path or V21_VIDEO
    for e, n in enumerate(p.lengths):
        index = lay.first_episode + e
        chunk = index // lay.chunks_size
        data = root / data_path.format(episode_chunk=chunk, episode_index=index)
        data.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table.slice(int(p.starts[e]), n), data)
        files.append(data)
        for cam in lay.cameras:
            video = root / video_path.format(episode_chunk=chunk, video_key=cam.key, episode_index=index)
            encode(video, [n], cam, lay.fps, lay.codec)
            files.append(video)
    meta = root / "meta"
    meta.mkdir(parents=True, exist_ok=True)
    stats = [{k: _stats(p.columns(e)[k]) for k in p.numeric} for e in range(len(episodes))]
    info = {
        "codebase_version": "v2.1",
        "robot_type": lay.robot_type,
        "total_episodes": len(episodes),
        "total_frames": int(p.starts[-1]),
        "total_tasks": len(p.tasks),
        "total_videos": len(episodes) * len(lay.cameras),
        "total_chunks": 1,
        "chunks_size": lay.chunks_size,
        "fps": _json_fps(lay.fps),
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": data_path,
        "video_path": video_path if lay.cameras else None,
        **lay.info_extra,
        "features": {k: _with_video_info(k, v, lay) for k, v in lay.features.items()},
    }
    (meta / "info.json").write_text(json.dumps(info, indent=4) + "\n")
    return files + [
        meta / "info.json",
        _jsonl(meta / "episodes.jsonl", [_episode_line(p, e) for e in range(len(episodes))]),
        _jsonl(
            meta / "episodes_stats.jsonl",
            [{"episode_index": lay.first_episode + e, "stats": s} for e, s in enumerate(stats)],
        ),
        _jsonl(meta / "tasks.jsonl", [{"task_index": i, "task": t} for t, i in p.tasks.items()]),
    ]


def _episode_line(p: _Plan, e: int) -> dict:
    return {"episode_index": p.lay.first_episode + e, "tasks": [p.episodes[e].task], "length": p.lengths[e]}


def _with_video_info(key: str, feat: dict, lay: ReplicaLayout) -> dict:
    if feat["dtype"] != "video":
        return feat
    cam = next(c for c in lay.cameras if c.key == key)
    return {
        **feat,
        "info": {
            "video.height": cam.height,
            "video.width": cam.width,
            "video.codec": ENCODERS[lay.codec][0] if lay.codec == "hevc" else lay.codec,  # BEHAVIOR: libx265
            "video.pix_fmt": "yuv420p",
            "video.is_depth_map": False,
            "video.fps": _json_fps(lay.fps),
            "video.channels": 3,
            "has_audio": False,
        },
    }
