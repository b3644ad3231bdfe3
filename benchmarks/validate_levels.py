"""`dataengine-validate --level meta | data | full` on the same packed dataset, as whole commands (start-up
included), `--reps` repetitions in rotating order, median and range; at two sizes, so that the marginal
cost per episode of each level shows apart from its start-up (issue 36, item 5).

Dataset: synthetic HDF5 episodes of 4 s at 25 Hz with 3 cameras 64x48 (the smallest our synthetic source
writes; 2 s episodes are rejected as too short), converted with LeRobot's default packing (one data file,
one video file per view). Also times the bare interpreter start (`python -c pass`), the floor no level can
go below.

Usage: python benchmarks/validate_levels.py [--episodes 250,1000 --reps 3 --workers 2]
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dataengine.synth import SynthConfig, write_synthetic

LEVELS = ("meta", "data", "full")


def wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:  # the dataset converts and validates, at every level
        raise SystemExit(f"{' '.join(cmd[:4])}: exit {r.returncode}: {r.stderr.strip()[-400:]}")
    return time.perf_counter() - t


def build(root: Path, episodes: int, workers: int) -> Path:
    write_synthetic(
        root / "src", SynthConfig(fmt="hdf5", episodes=episodes, seed=0, duration_s=4.0, width=64, height=48)
    )
    out = root / "ds"
    convert = [sys.executable, "-m", "dataengine.cli", "convert", str(root / "src" / "contract.yaml")]
    wall([*convert, "-o", str(out), "--workers", str(workers)])
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", default="250,1000")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    sizes = [int(x) for x in a.episodes.split(",")]
    base = [wall([sys.executable, "-c", "pass"]) for _ in range(a.reps)]
    print(f"python -c pass: {statistics.median(base):.3f} s (median of {a.reps})")
    medians: dict[int, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            t = time.perf_counter()
            ds = build(Path(tmp) / f"n{n}", n, a.workers)
            print(f"{n} episodes of 4 s (3 views 64x48), converted in {time.perf_counter() - t:.1f} s")
            times: dict[str, list[float]] = {lv: [] for lv in LEVELS}
            for r in range(a.reps):
                for lv in LEVELS[r % 3 :] + LEVELS[: r % 3]:  # rotate which level runs first
                    cmd = [sys.executable, "-m", "validator.cli", str(ds), "--level", lv]
                    times[lv].append(wall([*cmd, "--workers", str(a.workers)]))
            medians[n] = {lv: statistics.median(v) for lv, v in times.items()}
            for lv, v in times.items():
                print(
                    f"  --level {lv:4s}: {statistics.median(v):6.2f} s (range {min(v):.2f}-{max(v):.2f}); "
                    f"{statistics.median(v) / medians[n]['full']:.3f}x full"
                )
    if len(sizes) >= 2:
        lo, hi = sizes[0], sizes[-1]
        for lv in LEVELS:
            per = (medians[hi][lv] - medians[lo][lv]) / (hi - lo)
            print(f"  marginal, {lo} -> {hi} episodes, --level {lv}: {per * 1e3:.2f} ms per episode")


if __name__ == "__main__":
    main()
