#!/usr/bin/env bash
# LeRobot compatibility check (not part of CI): opens our converted output with LeRobot 0.4.4, the newest
# release for Python 3.11, which reads format v3.0. LeRobot needs torch<2.11, so it gets its own venv.
#   usage: bash benchmarks/lerobot_compat.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${LEROBOT_VENV:-build/lerobot-venv}
OUT=${1:-build/lerobot_compat}
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q torch==2.9.1 torchvision==0.24.1 lerobot==0.4.4
fi
rm -rf "$OUT"
.venv/bin/dataengine synth "$OUT/src" --format ros2-mcap --episodes 5 --seed 7 >/dev/null
.venv/bin/dataengine convert "$OUT/src/contract.yaml" -o "$OUT/dataset" >/dev/null
HF_HUB_OFFLINE=1 "$VENV/bin/python" - "$OUT/dataset" <<'PY'
import sys
from lerobot.datasets.lerobot_dataset import LeRobotDataset

root = sys.argv[1]
fps = 25
ds = LeRobotDataset("local/mmabc_synth", root=root, video_backend="pyav",
                    delta_timestamps={"action": [i / fps for i in range(64)]})
print(f"LeRobotDataset: {ds.num_episodes} episodes, {ds.num_frames} frames, fps {ds.fps}")
for i in (0, 1, len(ds) // 2, len(ds) - 1):
    item = ds[i]
    imgs = {k: tuple(v.shape) for k, v in item.items() if k.startswith("observation.images")}
    print(f"item {i}: state {tuple(item['observation.state'].shape)} action {tuple(item['action'].shape)} "
          f"pad {int(item['action_is_pad'].sum())} images {imgs} task {item['task']!r}")
print("LEROBOT_COMPAT_OK")
PY
