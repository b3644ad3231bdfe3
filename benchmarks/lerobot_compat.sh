#!/usr/bin/env bash
# LeRobot compatibility check (not part of CI): opens our packed output with LeRobot 0.4.4, the newest
# release for Python 3.11, which reads format v3.0. LeRobot needs torch<2.11, so it gets its own venv.
# 52 synthetic episodes are packed into one data file and one video file per view (LeRobot's default
# sizes); LeRobotDataset must find every episode and decode, in each view, the first and last frame of the
# first, a middle and the last episode, each showing the picture the synthetic source drew for it (LeRobot
# itself checks that each decoded frame is presented within 1e-4 s of from_timestamp + k / fps).
# Then co-installation: our core goes into that same venv (`pip install -e .`, beside lerobot==0.4.4 and
# torch 2.9.1), `pip check` must pass and `import lerobot` still work, and in that one environment our CLI
# converts a synthetic source, LeRobotDataset opens it and our loader reads a batch. The venv also runs
# the peer converter of benchmarks/vs_lerobot.py (rosbags added to it).
#   usage: bash benchmarks/lerobot_compat.sh [OUT_DIR]     (SUITE=1 also runs our tests in that venv)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${LEROBOT_VENV:-build/lerobot-venv}
OUT=${1:-build/lerobot_compat}
EPISODES=${EPISODES:-52}
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q torch==2.9.1 torchvision==0.24.1 lerobot==0.4.4 rosbags
fi
rm -rf "$OUT"
.venv/bin/dataengine synth "$OUT/src" --format ros2-mcap --episodes "$EPISODES" --duration 4 --seed 7 >/dev/null
.venv/bin/dataengine convert "$OUT/src/contract.yaml" -o "$OUT/dataset" >/dev/null
# what each checked frame must show, from the source's ground truth and our manifest
.venv/bin/python - "$OUT" > "$OUT/expected.json" <<'PY'
import json, sys
from pathlib import Path
import pyarrow.parquet as pq
out = Path(sys.argv[1])
truth = json.loads((out / "src/truth.json").read_text())
rows = [r for r in pq.read_table(out / "dataset/meta/manifest.parquet").to_pylist() if r["status"] == "retained"]
n = len(rows)
expected = []
for e in sorted({0, n // 2, n - 1}):
    r = rows[e]
    a, b = r["retained_start"], r["retained_stop"]
    t = truth["episodes"][int(r["episode_key"].split("_")[-1])]
    for k in (0, (b - a) // 2, b - a - 1):
        for view in ("primary", "wrist_left", "wrist_right"):
            expected.append({"episode": e, "frame": k, "view": view, "code": t["camera_frame"][view][a + k]})
print(json.dumps({"episodes": n, "checks": expected}))
PY
HF_HUB_OFFLINE=1 "$VENV/bin/python" - "$OUT" <<'PY'
import importlib.util, json, sys
from pathlib import Path
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

out = Path(sys.argv[1])
spec = importlib.util.spec_from_file_location("pattern", "dataengine/synth/pattern.py")  # numpy only
pattern = importlib.util.module_from_spec(spec); spec.loader.exec_module(pattern)
want = json.loads((out / "expected.json").read_text())
files = sorted(p.relative_to(out / "dataset").as_posix() for p in (out / "dataset").rglob("*") if p.suffix in (".parquet", ".mp4") and "meta" not in p.parts)
ds = LeRobotDataset("local/mmabc_synth", root=out / "dataset", video_backend="pyav",
                    delta_timestamps={"action": [i / 25 for i in range(64)]})
print(f"LeRobotDataset: {ds.num_episodes} episodes, {ds.num_frames} frames, fps {ds.fps}, in {len(files)} data and video files")
assert ds.num_episodes == want["episodes"] >= 50, (ds.num_episodes, want["episodes"])
bad = 0
for c in want["checks"]:
    start = int(ds.meta.episodes[c["episode"]]["dataset_from_index"])
    item = ds[start + c["frame"]]
    assert int(item["episode_index"]) == c["episode"] and int(item["frame_index"]) == c["frame"]
    img = (item[f"observation.images.{c['view']}"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    got = pattern.decode_frame(img)
    ok = got == c["code"]
    bad += not ok
    print(f"episode {c['episode']:3d} frame {c['frame']:3d} {c['view']:11s}: code {got} (want {c['code']}) {'ok' if ok else 'WRONG'}")
assert bad == 0, f"{bad} frames decoded wrong"
print("LEROBOT_COMPAT_OK")
PY

# --- co-installation: our core in LeRobot's venv -------------------------------------------------------
"$VENV/bin/pip" install -q -e . 2>&1 | grep -v "^WARNING: Location" || true
"$VENV/bin/pip" check
"$VENV/bin/python" -c "import lerobot, dataengine, validator; from importlib.metadata import version as v
print('one venv:', ', '.join(f'{p} {v(p)}' for p in ('lerobot', 'mmabc-dataengine', 'torch', 'av', 'opencv-python-headless', 'numpy')))"
CO="$OUT/coinstalled"
"$VENV/bin/dataengine" synth "$CO/src" --format ros2-mcap --episodes 3 --duration 4 --seed 3 >/dev/null
"$VENV/bin/dataengine" convert "$CO/src/contract.yaml" -o "$CO/dataset" >/dev/null
"$VENV/bin/dataengine-validate" "$CO/dataset" >/dev/null
HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1 "$VENV/bin/python" - "$CO/dataset" <<'PY'
import sys
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from dataengine.readers.loader import make_dataloader

torch.set_num_threads(1)
ds = LeRobotDataset("local/coinstalled", root=sys.argv[1], video_backend="pyav")
item = ds[len(ds) - 1]
batch = next(iter(make_dataloader([sys.argv[1]], batch_size=2, num_workers=0, image_size=64)))
print(f"LeRobotDataset: {ds.num_episodes} episodes, {ds.num_frames} frames, last item {tuple(item['observation.images.primary'].shape)}; "
      f"our loader: actions {tuple(batch['actions'].shape)}, images {tuple(batch['images'].shape)}")
assert ds.num_episodes >= 2 and batch["actions"].shape == (2, 64, 80)
print("COINSTALL_OK")
PY
if [ "${SUITE:-0}" = 1 ]; then  # our suite on LeRobot's versions (PyAV 15, OpenCV 4.12, NumPy 2.2, torch 2.9)
  "$VENV/bin/pip" install -q "pytest>=9.2,<10" "hypothesis>=6.173" "psutil>=7.2,<8" "ruff==0.17.7" 2>&1 | grep -v "^WARNING: Location" || true
  OMP_NUM_THREADS=1 "$VENV/bin/python" -m pytest -m "not slow" -p no:cacheprovider ${SUITE_ARGS:-}
fi
