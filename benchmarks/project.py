"""Projected wall time of converting the paper's corpus, from throughput measured here.

Measured: `dataengine convert` with one worker per core of this machine (each episode's encoder on one
thread: the split a 16-core node uses, see `dataengine.base.executors.threads_per_unit`) of a synthetic
3-camera ROS 2 MCAP source at 640x480 (JPEG cameras, AV1 output), `--reps` times; the median and the
worst repetition give camera frames written per core-second. The rate is marginal: the same command on
as many 4 s episodes is timed too, and the extra frames of the larger run over its extra time leave
start-up and per-run fixed costs out (a cluster pays them once per worker, not per episode).

Projected: frames = hours x 3600 x rate x views; wall = frames / (rate per core x nodes x cores) x the
cluster overhead. Assumptions, printed with the result:
- 5,166 h (the paper's corpus), 3 views per control step (the canonical views; sources with fewer cost
  less), at 15, 25 and 30 Hz: the paper gives the range 15-30 Hz, not each source's rate (its Figure 4(b)
  is not in the source text);
- every frame re-encoded to AV1 at 640x480 (sources already in AV1 at the control rate are stream-copied
  and cost almost nothing, so this is an upper bound for them);
- per-core throughput scales linearly with cores (one worker per core), as `convert.py` 3 measures within
  noise on 2 cores;
- the cluster overhead factor is `corpus.py`'s Ray measurement (1.02x of local on a 2-node simulated
  cluster), passed as --overhead;
- content: the synthetic cameras are simple pictures at 15 Hz, so consecutive grid steps often repeat a
  frame, which AV1 encodes almost for free. When the shared fixtures are there, the same number of frames
  of the written synthetic video and of a real 640x480 camera (the Unitree G1 LeRobot fixture, 30 Hz,
  every frame distinct) are encoded at the dataset's settings on one thread, and the projection is
  repeated at the synthetic rate times (synthetic encode cost / real encode cost): real content.

By the real mix (`--mix`): the same wall time from the per-core rates of the three things a control step
costs, each measured here and applied to the sources of `corpus_mix.py` (hours, rate, views, copy or encode,
every figure with its basis in ../shared/CORPUS-SOURCES.md or the paper):
- a copied view: its check (decoded frame by frame with dav1d, RGB, the camera checks) plus the copy;
  an encoded view: the same decode and checks plus the AV1 encode at the dataset's settings, one thread.
  Both per frame of the G1 fixture's real 640x480 head camera (`copy_check.measure`), scaled to each
  view by its pixels (decode and encode cost grow with the pixels);
- everything else of a step (reading, sync, Tier 0-3, canonical rows, parquet, packing, statistics): the
  marginal core-seconds per step of `dataengine convert` of the ABC-130k port's replica (LeRobot v3.0, 3
  views 224x224, copied) from 4 to 12 episodes of 250 frames, less its three views' copy and check.
The hours are scaled to the corpus's 5,166.2 (see corpus_mix.py); `--hours abc130k=900,...` sets any.
It prints each source's core-hours and share, which sources dominate, and the projection against 1 h.

Usage: python benchmarks/project.py [--nodes 100 --cores 16 --reps 3 --seconds 8]
       python benchmarks/project.py --mix [--hours NAME=H,...] [--nodes 100 --cores 16 --reps 3]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dataengine.synth import SynthConfig, write_synthetic

HOURS = 5166
VIEWS = 3


CORES = os.cpu_count() or 1


def convert_wall(src: Path, out: Path) -> float:
    cmd = [sys.executable, "-m", "dataengine.cli", "convert", str(src / "contract.yaml"), "-o", str(out)]
    t = time.perf_counter()
    r = subprocess.run([*cmd, "--workers", str(CORES)], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"convert {src}: exit {r.returncode}: {r.stderr.strip()[-400:]}")
    return time.perf_counter() - t


def content_factor(out: Path, n: int = 150) -> float | None:
    """Encode CPU seconds of n frames of the written synthetic video over those of n real camera frames,
    at the dataset's preset, one thread (video_presets.py's encoder); None without the fixtures."""
    from video_presets import CLIPS, encode, frames_of

    real = CLIPS["G1 head 640x480"]
    if not real.is_file():
        print(f"content: no real camera fixture at {real}; the projection is for the synthetic content only")
        return None
    from dataengine.dataset.format import VIDEO

    synth = frames_of(next((out / "videos").rglob("*.mp4")), n)
    real_frames = frames_of(real, n)
    preset = int(VIDEO["preset"])
    costs = [(encode(synth, preset)[0], encode(real_frames, preset)[0]) for _ in range(2)]
    return min(c[0] for c in costs) / min(c[1] for c in costs)


G1_PIXELS = 640 * 480  # the clip the per-frame video costs are measured on


def step_cost(tmp: Path, reps: int) -> list[float]:
    """Core-seconds per control step of a whole conversion, marginal (4 -> 12 episodes), per repetition:
    the ABC-130k port's replica, every view copied."""
    from dataengine.synth.replicas import write_replica

    sizes = {4: tmp / "abc4", 12: tmp / "abc12"}
    for n, src in sizes.items():
        write_replica(src, "abc130k", n, seed=0, duration_s=250 / 30)
    out = []
    for r in range(reps):
        walls = {n: convert_wall(src, tmp / f"abc_out{n}_{r}") for n, src in sizes.items()}
        out.append((walls[12] - walls[4]) * CORES / (8 * 250))
    return out


def _hours(spec: str | None, sources) -> dict[str, float]:
    hours = {s.name: s.hours for s in sources}
    for item in filter(None, (spec or "").split(",")):
        name, _, h = item.partition("=")
        if name not in hours:
            raise SystemExit(f"--hours: no source {name!r}; the sources: {', '.join(hours)}")
        try:
            hours[name] = float(h)
        except ValueError:
            raise SystemExit(f"--hours {item}: not NAME=HOURS (for example abc130k=900)") from None
    return hours


def project_mix(a) -> None:
    from copy_check import measure
    from corpus_mix import CORPUS_HOURS, SOURCES

    hours = _hours(a.hours, SOURCES)
    scale = CORPUS_HOURS / sum(hours.values())
    video, _, _ = measure(a.reps)
    with tempfile.TemporaryDirectory() as tmp:
        steps = step_cost(Path(tmp), a.reps)
    abc_views = 3 * 224 * 224 / G1_PIXELS
    cases = {
        "median": {k: statistics.median(v) for k, v in video.items()} | {"step": statistics.median(steps)},
        "worst": {k: max(v) for k, v in video.items()} | {"step": max(steps)},
    }
    for case in cases.values():  # the step's own part: the measured step less its views' copy and check
        case["rest"] = max(case["step"] - abc_views * (case["copy"] + case["check"]), 0.0)
    m = cases["median"]
    print(
        f"measured ({a.reps} repetitions, median): per 640x480 frame, check {m['check'] * 1e3:.2f} ms, copy "
        f"{m['copy'] * 1e3:.2f} ms, encode {m['encode'] * 1e3:.2f} ms (CPU, one thread); a step of the ABC "
        f"replica {m['step'] * 1e3:.2f} core-ms, of which {m['rest'] * 1e3:.2f} ms is not video"
    )
    print(f"hours scaled by {scale:.3f} to the corpus's {CORPUS_HOURS:,} h (each source keeps its share)")
    cores = a.nodes * a.cores
    for name, c in cases.items():
        rows = []
        for s in SOURCES:
            px = sum(w * ht for w, ht in s.views) / G1_PIXELS
            per_step = c["rest"] + px * (c["check"] + (c["copy"] if s.copied else c["encode"]))
            rows.append((s, hours[s.name] * scale, hours[s.name] * scale * 3600 * s.hz * per_step / 3600))
        total = sum(r[2] for r in rows)
        wall = total / cores * a.overhead
        print(
            f"\n{name}: {total:,.0f} core-hours; on {a.nodes} x {a.cores} cores {wall:.2f} h "
            f"(goal <= 1 h: {'met' if wall <= 1 else 'not met'})"
        )
        for s, h, ch in sorted(rows, key=lambda r: -r[2]):
            print(
                f"  {s.name:20s} {h:7.0f} h  {s.hz:g} Hz  {'copy  ' if s.copied else 'encode'}  "
                f"{ch:8,.0f} core-h  {ch / total:6.1%}   hours: {s.hours_basis}; video: {s.video_basis}"
            )
        for s, h, _ in rows:  # a source whose codec is assumed: the projection the other way
            if s.assumed:
                px = sum(w * ht for w, ht in s.views) / G1_PIXELS
                delta = h * s.hz * px * (c["encode"] - c["copy"]) * (1 if s.copied else -1)
                other = "encoded" if s.copied else "copied"
                print(
                    f"  if {s.name} (codec assumed) had to be {other}: {(total + delta) / cores * a.overhead:.2f} h"
                )
        enc = sum(r[2] for r in rows if not r[0].copied)
        print(
            f"  encoded sources: {enc / total:.1%} of the core-hours, {sum(r[1] for r in rows if not r[0].copied) / CORPUS_HOURS:.1%} of the hours"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--mix", action="store_true", help="project the paper's corpus by its sources (corpus_mix.py)"
    )
    ap.add_argument("--hours", help="with --mix: NAME=H,... replaces sources' hours before scaling")
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--cores", type=int, default=16)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=8.0, help="episode length of the measured source")
    ap.add_argument("--episodes", type=int, default=CORES, help="episodes of each source (one per worker)")
    ap.add_argument("--overhead", type=float, default=1.02, help="cluster / local wall (corpus.py's Ray run)")
    a = ap.parse_args()
    if a.mix:
        project_mix(a)
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = SynthConfig(
            fmt="ros2-mcap", episodes=a.episodes, seed=0, duration_s=a.seconds, width=640, height=480
        )
        write_synthetic(tmp / "src", cfg)
        write_synthetic(
            tmp / "one",
            SynthConfig(fmt="ros2-mcap", episodes=a.episodes, seed=0, duration_s=4.0, width=640, height=480),
        )
        small = [convert_wall(tmp / "one", tmp / f"one_{k}") for k in range(a.reps)]
        walls = [convert_wall(tmp / "src", tmp / f"out_{k}") for k in range(a.reps)]
        import pyarrow.parquet as pq

        def steps(root: Path) -> int:
            return sum(pq.read_table(p).num_rows for p in (root / "data").rglob("*.parquet"))

        frames, frames_small = steps(tmp / "out_0"), steps(tmp / "one_0")
        content = content_factor(tmp / "out_0")
    # the marginal rate: the larger run's extra frames over its extra time, so start-up and per-run fixed
    # costs cancel; the worst case pairs the slowest large run with the fastest small one
    extra = (frames - frames_small) * VIEWS
    rate = {  # per core: the machine's rate over its cores, every core running one worker
        "median": extra / max(statistics.median(walls) - statistics.median(small), 1e-9) / CORES,
        "worst": extra / max(max(walls) - min(small), 1e-9) / CORES,
    }
    print(
        f"measured (--workers {CORES} on {CORES} cores, {a.reps} repetitions): {frames} control steps x {VIEWS} views at 640x480 in "
        f"{', '.join(f'{w:.1f}' for w in walls)} s; {frames_small} steps in {', '.join(f'{w:.1f}' for w in small)} s: "
        f"{rate['median']:.1f} camera frames per core-second (median), {rate['worst']:.1f} (worst)"
    )
    if content is not None:
        rate["median, real content"] = rate["median"] * content
        rate["worst, real content"] = rate["worst"] * content
        print(
            f"content: a real 640x480 camera costs {1 / content:.2f}x the synthetic video's encode per frame "
            f"(one thread, the dataset's settings): {rate['median, real content']:.1f} frames per core-second"
        )
    cores = a.nodes * a.cores
    for hz in (15, 25, 30):
        total = HOURS * 3600 * hz * VIEWS
        for k in rate:
            wall_h = total / (rate[k] * cores) * a.overhead / 3600
            print(
                f"{HOURS} h at {hz} Hz, {VIEWS} views ({total / 1e9:.2f} G frames) on {a.nodes} x {a.cores} cores "
                f"({k}): {wall_h:.1f} h  (goal <= 1 h: {'met' if wall_h <= 1 else 'not met'})"
            )
    need = HOURS * 3600 * 30 * VIEWS / (cores * 3600 / a.overhead)
    print(f"1 h at 30 Hz on {cores} cores needs {need:.0f} camera frames per core-second")


if __name__ == "__main__":
    main()
