"""The peer of `vs_lerobot.py --source lerobot`: what a LeRobot user does today to turn one LeRobot v3.0
dataset into another, run in the LeRobot 0.4.4 venv of `lerobot_compat.sh` (it imports nothing of ours).

It opens the source with `LeRobotDataset` (PyAV backend, the one that works offline here), reads every
frame in order (`ds[i]`: state, action, task and each view decoded), and writes it back with
`add_frame` per frame and `save_episode` per episode, with LeRobot's defaults (PNG frames, then libsvtav1
with g=2, crf=30 and LeRobot's preset). LeRobot has no stream copy, so every view is decoded and
encoded again.

Usage (LeRobot venv): python benchmarks/peers/lerobot_reencode.py SOURCE_ROOT OUT_DIR [--streaming]
It prints one JSON line: {"episodes": N, "frames": N, "seconds": S}.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

# LeRobot adds these itself when it writes a frame
BOOKKEEPING = {"timestamp", "frame_index", "episode_index", "index", "task_index"}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("source", type=Path, help="the source dataset's root (meta/info.json inside)")
    ap.add_argument("out", type=Path)
    ap.add_argument(
        "--streaming",
        action="store_true",
        help="LeRobot's streaming_encoding (no PNG frames; not the default)",
    )
    a = ap.parse_args()
    t = time.perf_counter()
    src = LeRobotDataset("local/source", root=a.source, video_backend="pyav")
    features = {k: v for k, v in src.meta.features.items() if k not in BOOKKEEPING}
    views = [k for k, v in features.items() if v["dtype"] == "video"]
    out = LeRobotDataset.create(
        "local/peer",
        src.fps,
        features,
        root=a.out,
        robot_type=src.meta.robot_type,
        use_videos=True,
        streaming_encoding=a.streaming,
    )
    frames = 0
    for e in range(src.num_episodes):
        ep = src.meta.episodes[e]
        for i in range(int(ep["dataset_from_index"]), int(ep["dataset_to_index"])):
            item = src[i]
            frame = {"task": item["task"]}
            for k in features:
                value = item[k]
                if k in views:  # (C, H, W) float in [0, 1] -> (H, W, C) uint8, as a camera gives it
                    value = (value.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
                else:
                    value = value.numpy()
                frame[k] = value
            out.add_frame(frame)
            frames += 1
        out.save_episode()
    out.finalize()
    print(json.dumps({"episodes": src.num_episodes, "frames": frames, "seconds": time.perf_counter() - t}))


if __name__ == "__main__":
    main()
