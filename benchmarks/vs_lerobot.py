"""`dataengine convert` against what a LeRobot user does by hand (LeRobot 0.4.4 in the venv of
`lerobot_compat.sh`), on the same synthetic source, in one of two scenarios (`--source`):
- `ros2` (the default): the converter a user writes for a ROS 2 MCAP source (`peers/lerobot_converter.py`):
  3 cameras, JPEG at 15 Hz, 25 Hz control, 10 s episodes; 4 episodes (1,000 frames) and 16 (4,000).
- `lerobot`: a LeRobot v3.0 source already in AV1 at its own fps, the ABC-130k port's replica
  (`dataengine synth --dataset abc130k`: 30 fps, 3 views 224x224, g=2), 250 frames an episode; 4 episodes
  (1,000 frames x 3 views) and 16. Ours stream-copies every view (after decoding it for the camera
  checks); the peer (`peers/lerobot_reencode.py`) loads it with `LeRobotDataset` and writes it again with
  `add_frame`/`save_episode`, which decodes and re-encodes every frame.

Both are whole commands in their own process (start-up and imports included), timed back to back in
each repetition, alternating which goes first, after one untimed run of each (`--warmup`, since 12-25:
a first run reads both programs' files from disk, which a converter running all day does not). The ratio of a repetition is the peer's wall time over
ours, per written frame (ours trims an episode's invalid ends; the peer writes every grid step); a goal
is met only when the worst repetition meets it.

Usage: python benchmarks/vs_lerobot.py [--source ros2|lerobot] [--reps 3] [--episodes 4,16]
                                      [--venv build/lerobot-venv]
The LeRobot venv is built by `bash benchmarks/lerobot_compat.sh` (about 8 GB); without it this prints
how to build it and exits.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dataengine.synth import SynthConfig, write_synthetic

REPO = Path(__file__).resolve().parent.parent
PEERS = {
    "ros2": REPO / "benchmarks" / "peers" / "lerobot_converter.py",
    "lerobot": REPO / "benchmarks" / "peers" / "lerobot_reencode.py",
}
# goals per written frames, by scenario
GOALS = {"ros2": {1000: 5.0, 4000: 6.0}, "lerobot": {1000: 20.0}}
LEROBOT_FPS, LEROBOT_FRAMES = 30, 250  # the ABC-130k port's rate; frames per episode


def timed(cmd: list[str], env=None) -> tuple[float, str]:
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:3])}...: failed:\n{p.stderr[-1500:]}")
    return wall, p.stdout


def ours(src: Path, out: Path) -> tuple[float, int]:
    shutil.rmtree(out, ignore_errors=True)
    wall, _ = timed(
        [sys.executable, "-m", "dataengine.cli", "convert", str(src / "contract.yaml"), "-o", str(out)]
    )
    return wall, json.loads((out / "meta" / "info.json").read_text())["total_frames"]


def peer(venv: Path, source: str, src: Path, out: Path) -> tuple[float, int]:
    shutil.rmtree(out, ignore_errors=True)
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    # the LeRobot peer reads the dataset itself, the ROS one the folder of bags
    arg = src / "source" if source == "lerobot" else src
    wall, stdout = timed([str(venv / "bin" / "python"), str(PEERS[source]), str(arg), str(out)], env)
    return wall, json.loads(stdout.strip().splitlines()[-1])["frames"]


def make_source(source: str, src: Path, episodes: int, width: int, height: int) -> str:
    """Writes the scenario's source; returns how it is described."""
    if source == "lerobot":
        from dataengine.synth.replicas import write_replica

        write_replica(src, "abc130k", episodes, seed=0, duration_s=LEROBOT_FRAMES / LEROBOT_FPS)
        return f"{episodes} episodes x {LEROBOT_FRAMES} frames, LeRobot v3.0 AV1 source, 3 views 224x224"
    write_synthetic(
        src,
        SynthConfig(fmt="ros2-mcap", episodes=episodes, seed=0, duration_s=10.0, width=width, height=height),
    )
    return f"{episodes} episodes x 10 s, 3 cameras {width}x{height}"


def summary(xs: list[float]) -> str:
    return f"median {np.median(xs):.2f}x (range {min(xs):.2f}-{max(xs):.2f}x)"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--source", choices=sorted(PEERS), default="ros2")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1, help="untimed runs of each before the repetitions")
    ap.add_argument("--episodes", default="4,16")
    ap.add_argument("--venv", type=Path, default=REPO / "build" / "lerobot-venv")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    a = ap.parse_args()
    if not (a.venv / "bin" / "python").exists():
        print(f"skipped: no LeRobot venv at {a.venv}; build it with `bash benchmarks/lerobot_compat.sh`")
        return
    goals = GOALS[a.source]
    per_episode = LEROBOT_FRAMES if a.source == "lerobot" else 250
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in (int(x) for x in a.episodes.split(",")):
            src = tmp / f"src{n}"
            what = make_source(a.source, src, n, a.width, a.height)
            ratios, rows = [], []
            runs = [
                ("ours", lambda src=src: ours(src, tmp / "ours")),
                ("peer", lambda src=src: peer(a.venv, a.source, src, tmp / "peer")),
            ]
            for _ in range(a.warmup):  # untimed: both programs' files in the page cache, not on disk
                for _, fn in runs:
                    fn()
            for rep in range(a.reps):
                got = dict((name, fn()) for name, fn in (runs if rep % 2 == 0 else runs[::-1]))
                (tw, fw), (tp, fp) = got["ours"], got["peer"]
                ratios.append((tp / fp) / (tw / fw))
                rows.append(
                    f"   rep {rep + 1}: ours {tw:.2f} s ({fw} frames), LeRobot {tp:.2f} s ({fp} frames): {ratios[-1]:.2f}x"
                )
            goal = goals.get(n * per_episode)
            verdict = (
                ""
                if goal is None
                else f"; goal >= {goal:.0f}x: {'met' if min(ratios) >= goal else 'NOT met'}"
            )
            print(f"{what}: ours vs LeRobot 0.4.4, per frame: {summary(ratios)}{verdict}")
            print("\n".join(rows))


if __name__ == "__main__":
    main()
