"""Small sources written by tests, with known content: a ROS 1 bag of joint states (header stamps set, or all
0 as some drivers leave them), and a LeRobot v2.1 dataset of any features (no videos)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

T0 = 1_700_000_000_000_000_000
JOINTS = [f"joint{i}" for i in range(1, 7)]


def joint_positions(n: int, hz: float) -> np.ndarray:
    """(n, 6) smooth joint motion in rad, every joint moving."""
    t = np.arange(n)[:, None] / hz
    return 0.6 * np.sin(2 * np.pi * 0.2 * t + np.arange(6)[None, :])


def joint_state_bag(path: Path, n: int = 400, hz: float = 100.0, zero_stamps: bool = False) -> np.ndarray:
    """/arm/joint_states (sensor_msgs/JointState) at `hz`, received at T0 + k / hz; returns the positions."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    q = joint_positions(n, hz)
    with Writer(path) as w:
        conn = w.add_connection("/arm/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        for k in range(n):
            t = T0 + int(k * 1e9 / hz)
            stamp = 0 if zero_stamps else t
            msg = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](
                    seq=k,
                    stamp=T["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9),
                    frame_id="",
                ),
                name=JOINTS,
                position=q[k],
                velocity=np.zeros(6),
                effort=np.zeros(6),
            )
            w.write(conn, t, store.serialize_ros1(msg, "sensor_msgs/msg/JointState"))
    return q


def float_array_bag(path: Path, n: int = 100, hz: float = 100.0) -> None:
    """/arm/joint_states as std_msgs/Float64MultiArray: the topic of `joint_state_bag` with another type."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    q = joint_positions(n, hz)
    with Writer(path) as w:
        conn = w.add_connection("/arm/joint_states", "std_msgs/msg/Float64MultiArray", typestore=store)
        for k in range(n):
            layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
            msg = T["std_msgs/msg/Float64MultiArray"](layout=layout, data=q[k])
            w.write(conn, T0 + int(k * 1e9 / hz), store.serialize_ros1(msg, "std_msgs/msg/Float64MultiArray"))


def lerobot_v21(
    root: Path,
    features: dict[str, tuple[np.ndarray, list[str]]],
    lengths: list[int],
    fps: int = 25,
    task: str = "move the arm",
) -> Path:
    """A LeRobot v2.1 dataset: `features` maps a column to its (rows of every episode, value names)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    assert all(len(v) == sum(lengths) for v, _ in features.values())
    start = 0
    for e, n in enumerate(lengths):
        cols = {
            k: pa.FixedSizeListArray.from_arrays(
                pa.array(v[start : start + n].astype(np.float32).ravel()), v.shape[1]
            )
            for k, (v, _) in features.items()
        }
        cols.update(
            timestamp=pa.array((np.arange(n) / fps).astype(np.float32)),
            frame_index=pa.array(np.arange(n, dtype=np.int64)),
            episode_index=pa.array(np.full(n, e, dtype=np.int64)),
            index=pa.array(np.arange(start, start + n, dtype=np.int64)),
            task_index=pa.array(np.zeros(n, dtype=np.int64)),
        )
        p = root / "data" / "chunk-000" / f"episode_{e:06d}.parquet"
        p.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.table(cols), p)
        start += n
    scalar = {"dtype": "int64", "shape": [1], "names": None}
    info = {
        "codebase_version": "v2.1",
        "robot_type": "handmade_arm",
        "total_episodes": len(lengths),
        "total_frames": sum(lengths),
        "total_tasks": 1,
        "total_videos": 0,
        "total_chunks": 1,
        "chunks_size": 1000,
        "fps": fps,
        "splits": {"train": f"0:{len(lengths)}"},
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4",
        "features": {
            **{
                k: {"dtype": "float32", "shape": [v.shape[1]], "names": names}
                for k, (v, names) in features.items()
            },
            "timestamp": {"dtype": "float32", "shape": [1], "names": None},
            **{k: scalar for k in ("frame_index", "episode_index", "index", "task_index")},
        },
    }
    (root / "meta").mkdir(parents=True, exist_ok=True)
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    (root / "meta" / "episodes.jsonl").write_text(
        "".join(
            json.dumps({"episode_index": e, "tasks": [task], "length": n}) + "\n"
            for e, n in enumerate(lengths)
        )
    )
    (root / "meta" / "tasks.jsonl").write_text(json.dumps({"task_index": 0, "task": task}) + "\n")
    return root
