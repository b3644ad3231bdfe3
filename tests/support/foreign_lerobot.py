"""A small LeRobot v3.0 dataset as another writer would leave it, with known ground truth: column names of
its own choosing, a codec of its own, one video file per episode or all in one, and metadata computed here
by numpy. Tests write it, then change what they study (a folder's name, a timestamp, the codec info.json
states)."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

VIEW = "observation.images.front"
TASK = "push the block"
NAMES = ["j0", "j1", "j2", "j3"]


def _motion(episode: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A moving 4-joint state and an action that leads it by one frame (each episode its own phase)."""
    t = np.arange(n + 1) / 10.0
    q = np.stack([0.3 * np.sin(t * (1 + d * 0.3) + episode) for d in range(len(NAMES))], axis=1)
    return q[:-1].astype(np.float32), q[1:].astype(np.float32)


def _pictures(episode: int, n: int, hw: tuple[int, int]) -> list[np.ndarray]:
    """A bright gradient with a bar that moves every frame: never black, flat or frozen."""
    h, w = hw
    base = np.add.outer(np.arange(h) * 2, np.arange(w)).astype(np.int32) + 40 * episode
    out = []
    for k in range(n):
        img = np.stack([base % 200 + 30, (base + 60) % 200 + 30, (base + 120) % 200 + 30], axis=-1)
        x = (k * 3) % (w - 8)
        img[:, x : x + 8] = 240
        out.append(img.astype(np.uint8))
    return out


def _encode(path: Path, pictures: list[np.ndarray], fps: int, codec: str, intra: bool) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as c:
        s = c.add_stream(codec, rate=fps)
        s.height, s.width = pictures[0].shape[:2]
        s.pix_fmt = "yuv420p"
        s.time_base = Fraction(1, fps)
        if intra:  # every frame a keyframe: an episode inside a shared file starts on one
            s.codec_context.gop_size = 1
        for k, img in enumerate(pictures):
            frame = av.VideoFrame.from_ndarray(img, format="rgb24")
            frame.pts = k
            for p in s.encode(frame):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def _stats(v: np.ndarray) -> dict[str, list]:
    v = v.astype(np.float64).reshape(len(v), -1)
    return {
        "min": v.min(0).tolist(),
        "max": v.max(0).tolist(),
        "mean": v.mean(0).tolist(),
        "std": v.std(0).tolist(),
        "count": [len(v)],
    }


def write_v3(
    out: Path,
    lengths: tuple[int, ...] = (48, 52),
    fps: int = 30,
    state_key: str = "observation.state",
    action_key: str = "action",
    codec: str = "mpeg4",
    info_codec: str = "mpeg4",
    one_file_per_episode: bool = True,
    hw: tuple[int, int] = (48, 64),
    edit=None,
) -> Path:
    """Episodes 0..len(lengths)-1, one data file, videos under videos/ as info.json's template says.
    `edit(episode, state, action)` changes an episode's arrays in place before anything is computed from
    them (a planted defect with statistics that agree)."""
    cols: dict[str, list] = {
        k: [] for k in (state_key, action_key, "timestamp", "frame_index", "episode_index", "index")
    }
    cols["task_index"] = []
    episodes, start, t0 = [], 0, 0.0
    pictures_all: list[np.ndarray] = []
    for e, n in enumerate(lengths):
        st, ac = _motion(e, n)
        if edit is not None:
            edit(e, st, ac)
        cols[state_key] += list(st)
        cols[action_key] += list(ac)
        cols["timestamp"] += list((np.arange(n) / fps).astype(np.float32))
        cols["frame_index"] += list(range(n))
        cols["episode_index"] += [e] * n
        cols["index"] += list(range(start, start + n))
        cols["task_index"] += [0] * n
        pics = _pictures(e, n, hw)
        file_index = e if one_file_per_episode else 0
        if one_file_per_episode:
            _encode(out / f"videos/{VIEW}/chunk-000/file-{e:03d}.mp4", pics, fps, codec, False)
            t0 = 0.0
        pictures_all += pics
        row = {
            "episode_index": e,
            "tasks": [TASK],
            "length": n,
            "data/chunk_index": 0,
            "data/file_index": 0,
            "dataset_from_index": start,
            "dataset_to_index": start + n,
            f"videos/{VIEW}/chunk_index": 0,
            f"videos/{VIEW}/file_index": file_index,
            f"videos/{VIEW}/from_timestamp": t0,
            f"videos/{VIEW}/to_timestamp": t0 + n / fps,
        }
        episodes.append(row)
        start += n
        t0 += n / fps
    if not one_file_per_episode:
        _encode(out / f"videos/{VIEW}/chunk-000/file-000.mp4", pictures_all, fps, codec, True)
    vec = pa.list_(pa.float32(), len(NAMES))
    table = pa.table(
        {
            state_key: pa.array([list(map(float, r)) for r in cols[state_key]], vec),
            action_key: pa.array([list(map(float, r)) for r in cols[action_key]], vec),
            "timestamp": pa.array(cols["timestamp"], pa.float32()),
            "frame_index": pa.array(cols["frame_index"], pa.int64()),
            "episode_index": pa.array(cols["episode_index"], pa.int64()),
            "index": pa.array(cols["index"], pa.int64()),
            "task_index": pa.array(cols["task_index"], pa.int64()),
        }
    )
    (out / "data/chunk-000").mkdir(parents=True, exist_ok=True)
    pq.write_table(table, out / "data/chunk-000/file-000.parquet")
    for row in episodes:
        a, b = row["dataset_from_index"], row["dataset_to_index"]
        for key in table.column_names:
            v = np.asarray(table.column(key).slice(a, b - a).to_pylist(), np.float64)
            for stat, value in _stats(v).items():
                row[f"stats/{key}/{stat}"] = value
    (out / "meta/episodes/chunk-000").mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(episodes), out / "meta/episodes/chunk-000/file-000.parquet")
    pq.write_table(
        pa.table({"task_index": pa.array([0], pa.int64()), "task": [TASK]}), out / "meta/tasks.parquet"
    )
    stats = {k: _stats(np.asarray(table.column(k).to_pylist(), np.float64)) for k in (state_key, action_key)}
    (out / "meta/stats.json").write_text(json.dumps(stats))
    vector = {"dtype": "float32", "shape": [len(NAMES)], "names": NAMES}
    scalar = {"shape": [1], "names": None}
    info = {
        "codebase_version": "v3.0",
        "robot_type": "toy_arm",
        "total_episodes": len(lengths),
        "total_frames": start,
        "total_tasks": 1,
        "chunks_size": 1000,
        "fps": fps,
        "splits": {"train": f"0:{len(lengths)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
        "features": {
            state_key: vector,
            action_key: vector,
            VIEW: {
                "dtype": "video",
                "shape": [hw[0], hw[1], 3],
                "names": ["height", "width", "channels"],
                "info": {
                    "video.fps": float(fps),
                    "video.height": hw[0],
                    "video.width": hw[1],
                    "video.codec": info_codec,
                    "video.pix_fmt": "yuv420p",
                },
            },
            "timestamp": {"dtype": "float32", **scalar},
            "frame_index": {"dtype": "int64", **scalar},
            "episode_index": {"dtype": "int64", **scalar},
            "index": {"dtype": "int64", **scalar},
            "task_index": {"dtype": "int64", **scalar},
        },
    }
    (out / "meta/info.json").write_text(json.dumps(info, indent=2))
    return out


def edit_episodes(ds: Path, fn) -> None:
    """Change meta/episodes' rows (a list of dicts) in place."""
    p = ds / "meta/episodes/chunk-000/file-000.parquet"
    rows = pq.read_table(p).to_pylist()
    fn(rows)
    pq.write_table(pa.Table.from_pylist(rows), p)
