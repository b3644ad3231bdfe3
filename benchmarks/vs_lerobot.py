"""`dataengine convert` against the converter a LeRobot user writes by hand (`peers/lerobot_converter.py`,
LeRobot 0.4.4 in the venv of `lerobot_compat.sh`), on the same synthetic ROS 2 MCAP source: 3 cameras,
JPEG at 15 Hz, 25 Hz control, 10 s episodes; 4 episodes (1,000 frames) and 16 (4,000 frames).

Both are whole commands in their own process (start-up and imports included), timed back to back in
each repetition, alternating which goes first. The ratio of a repetition is the peer's wall time over
ours, per written frame (ours trims an episode's invalid ends; the peer writes every grid step); a goal
is met only when the worst repetition meets it.

Usage: python benchmarks/vs_lerobot.py [--reps 3] [--episodes 4,16] [--venv build/lerobot-venv]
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
PEER = REPO / "benchmarks" / "peers" / "lerobot_converter.py"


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


def peer(venv: Path, src: Path, out: Path) -> tuple[float, int]:
    shutil.rmtree(out, ignore_errors=True)
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    wall, stdout = timed([str(venv / "bin" / "python"), str(PEER), str(src), str(out)], env)
    return wall, json.loads(stdout.strip().splitlines()[-1])["frames"]


def summary(xs: list[float]) -> str:
    return f"median {np.median(xs):.2f}x (range {min(xs):.2f}-{max(xs):.2f}x)"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--episodes", default="4,16")
    ap.add_argument("--venv", type=Path, default=REPO / "build" / "lerobot-venv")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    a = ap.parse_args()
    if not (a.venv / "bin" / "python").exists():
        print(f"skipped: no LeRobot venv at {a.venv}; build it with `bash benchmarks/lerobot_compat.sh`")
        return
    goals = {1000: 5.0, 4000: 6.0}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in (int(x) for x in a.episodes.split(",")):
            src = tmp / f"src{n}"
            write_synthetic(
                src,
                SynthConfig(
                    fmt="ros2-mcap", episodes=n, seed=0, duration_s=10.0, width=a.width, height=a.height
                ),
            )
            ratios, rows = [], []
            for rep in range(a.reps):
                runs = [
                    ("ours", lambda src=src: ours(src, tmp / "ours")),
                    ("peer", lambda src=src: peer(a.venv, src, tmp / "peer")),
                ]
                got = dict((name, fn()) for name, fn in (runs if rep % 2 == 0 else runs[::-1]))
                (tw, fw), (tp, fp) = got["ours"], got["peer"]
                ratios.append((tp / fp) / (tw / fw))
                rows.append(
                    f"   rep {rep + 1}: ours {tw:.2f} s ({fw} frames), LeRobot {tp:.2f} s ({fp} frames): {ratios[-1]:.2f}x"
                )
            goal = goals.get(n * 250)
            verdict = (
                ""
                if goal is None
                else f"; goal >= {goal:.0f}x: {'met' if min(ratios) >= goal else 'NOT met'}"
            )
            print(
                f"{n} episodes x 10 s, 3 cameras {a.width}x{a.height}: ours vs LeRobot 0.4.4, per frame: {summary(ratios)}{verdict}"
            )
            print("\n".join(rows))


if __name__ == "__main__":
    main()
