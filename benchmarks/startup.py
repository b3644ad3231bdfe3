"""The commands a person types and waits for (issue 35's decision): `dataengine --help` and `dataengine contract
check` under 0.8 s, and `dataengine plan` of 4 episodes under 1.5 s, each a whole command in its own process
(interpreter start-up and imports included). Baselines measured in the same run: `python -c pass` (the
interpreter alone) and `python -c "import numpy, pydantic"` (the import floor every command shares), so a
slow machine shows as a slow baseline, not as a regression.

Source: the synthetic ROS 2 MCAP of `dataengine synth` (4 x 10 s episodes, 3 cameras 320x240). --reps
repetitions in rotating order; a goal is met only when the worst repetition meets it.

Usage: python benchmarks/startup.py [--reps 5]
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dataengine.synth import SynthConfig, write_synthetic

GOALS = {"--help": 0.8, "contract check": 0.8, "plan (4 episodes)": 1.5}


def _wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {r.stderr[-1000:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_synthetic(
            tmp / "src",
            SynthConfig(fmt="ros2-mcap", episodes=4, seed=0, duration_s=10.0, width=320, height=240),
        )
        contract = str(tmp / "src" / "contract.yaml")
        cmds = {
            "python -c pass": [py, "-c", "pass"],
            "import numpy, pydantic": [py, "-c", "import numpy, pydantic"],
            "--help": [py, "-m", "dataengine.cli", "--help"],
            "contract check": [py, "-m", "dataengine.cli", "contract", "check", contract],
        }
        times: dict[str, list[float]] = {k: [] for k in [*cmds, "plan (4 episodes)"]}
        for rep in range(args.reps):
            names = list(times)
            names = names[rep % len(names) :] + names[: rep % len(names)]
            for name in names:
                if name == "plan (4 episodes)":
                    cmd = [
                        py,
                        "-m",
                        "dataengine.cli",
                        "plan",
                        contract,
                        "-o",
                        str(tmp / f"o{rep}"),
                        "--workers",
                        "1",
                    ]
                else:
                    cmd = cmds[name]
                times[name].append(_wall(cmd))
    base = sorted(times["python -c pass"])[len(times["python -c pass"]) // 2]
    print(f"{args.reps} repetitions, wall seconds: median (range), and the median over `python -c pass`")
    for name, ts in times.items():
        med = sorted(ts)[len(ts) // 2]
        goal = GOALS.get(name)
        verdict = "" if goal is None else f"; goal <= {goal} s: {'met' if max(ts) <= goal else 'NOT met'}"
        print(
            f"  {name:24s} {med:.3f} s ({min(ts):.3f}-{max(ts):.3f}), {med / base:.1f}x the interpreter{verdict}"
        )


if __name__ == "__main__":
    main()
