"""The peer of `vs_lerobot.py`: the converter a LeRobot user writes by hand for a ROS 2 source, run in the
LeRobot 0.4.4 venv of `lerobot_compat.sh` (it imports nothing of ours).

It reads each bag with rosbags, takes the newest message of every stream at each step of the control grid,
decodes the JPEGs with OpenCV, and calls `LeRobotDataset.add_frame` per step and `save_episode` per bag
with LeRobot's defaults (PNG frames, then libsvtav1 with g=2, crf=30 and SVT-AV1's default preset).

Usage (LeRobot venv): python benchmarks/peers/lerobot_converter.py SOURCE_DIR OUT_DIR [--fps 25] [--streaming]
It prints one JSON line: {"episodes": N, "frames": N, "seconds": S}.
"""

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

# the synthetic source's streams (`dataengine synth --format ros2-mcap`)
STATE = {
    "/left_arm/joint_states": lambda m: m.position,
    "/right_arm/joint_states": lambda m: m.position,
    "/left_arm/flange_pose": lambda m: _pose(m.pose),
    "/right_arm/flange_pose": lambda m: _pose(m.pose),
    "/odom": lambda m: np.r_[_pose(m.pose.pose), _vec(m.twist.twist.linear), _vec(m.twist.twist.angular)],
}
ACTION = {
    "/left_arm/joint_cmd": lambda m: m.position,
    "/right_arm/joint_cmd": lambda m: m.position,
    "/cmd_vel": lambda m: np.r_[_vec(m.linear), _vec(m.angular)],
}
CAMERAS = {
    "primary": "/cam_primary/image/compressed",
    "wrist_left": "/cam_wrist_left/image/compressed",
    "wrist_right": "/cam_wrist_right/image/compressed",
}
TASK = "/task/instruction"


def _vec(v):
    return np.array([v.x, v.y, v.z])


def _pose(p):
    q = p.orientation
    return np.r_[_vec(p.position), [q.x, q.y, q.z, q.w]]


def read_bag(bag: Path, ts) -> tuple[dict, dict, str, int, int]:
    values: dict[str, tuple[list, list]] = {}
    images: dict[str, tuple[list, list]] = {}
    task = ""
    with AnyReader([bag], default_typestore=ts) as r:
        t0, t1 = r.start_time, r.end_time
        for conn, t_ns, raw in r.messages():
            m = r.deserialize(raw, conn.msgtype)
            if conn.topic in STATE or conn.topic in ACTION:
                get = STATE.get(conn.topic) or ACTION[conn.topic]
                stamps, vals = values.setdefault(conn.topic, ([], []))
                stamps.append(t_ns)
                vals.append(np.asarray(get(m), dtype=np.float32))
            elif conn.topic in CAMERAS.values():
                stamps, jpgs = images.setdefault(conn.topic, ([], []))
                stamps.append(t_ns)
                jpgs.append(bytes(m.data))
            elif conn.topic == TASK and not task:
                task = m.data
    return values, images, task or "do the task", t0, t1


def as_of(stamps: list, grid: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(np.asarray(stamps), grid, side="right") - 1, 0, None)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("source", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--fps", type=int, default=25)
    ap.add_argument(
        "--streaming",
        action="store_true",
        help="LeRobot's streaming_encoding (no PNG frames; not the default)",
    )
    a = ap.parse_args()
    t = time.perf_counter()
    ts = get_typestore(Stores.ROS2_HUMBLE)
    bags = sorted(p for p in (a.source / "source").iterdir())
    ds, frames = None, 0
    for bag in bags:
        values, images, task, t0, t1 = read_bag(bag, ts)
        grid = np.arange(t0, t1, int(1e9 / a.fps))
        state = np.concatenate([np.stack(values[k][1])[as_of(values[k][0], grid)] for k in STATE], axis=1)
        action = np.concatenate([np.stack(values[k][1])[as_of(values[k][0], grid)] for k in ACTION], axis=1)
        picks = {v: as_of(images[topic][0], grid) for v, topic in CAMERAS.items()}
        if ds is None:
            first = cv2.imdecode(np.frombuffer(images[CAMERAS["primary"]][1][0], np.uint8), cv2.IMREAD_COLOR)
            h, w = first.shape[:2]
            features = {
                "observation.state": {"dtype": "float32", "shape": (state.shape[1],), "names": None},
                "action": {"dtype": "float32", "shape": (action.shape[1],), "names": None},
                **{
                    f"observation.images.{v}": {
                        "dtype": "video",
                        "shape": (h, w, 3),
                        "names": ["height", "width", "channels"],
                    }
                    for v in CAMERAS
                },
            }
            ds = LeRobotDataset.create(
                "local/peer", a.fps, features, root=a.out, use_videos=True, streaming_encoding=a.streaming
            )
        for k in range(len(grid)):
            frame = {"observation.state": state[k], "action": action[k], "task": task}
            for v, topic in CAMERAS.items():
                jpg = images[topic][1][picks[v][k]]
                bgr = cv2.imdecode(np.frombuffer(jpg, np.uint8), cv2.IMREAD_COLOR)
                frame[f"observation.images.{v}"] = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            ds.add_frame(frame)
        ds.save_episode()
        frames += len(grid)
    ds.finalize()
    print(json.dumps({"episodes": len(bags), "frames": frames, "seconds": time.perf_counter() - t}))


if __name__ == "__main__":
    main()
