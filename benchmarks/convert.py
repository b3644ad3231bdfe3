"""Conversion benchmarks on synthetic 3-camera ROS 2 MCAP sources, every figure from --reps repetitions in
one run (median and range; a goal is met only when its worst repetition meets it):

1. pass 1 (plan) vs pass 2 (write) per episode, in one process: CPU seconds (every thread's) of
   `plan_unit` against `stage_episode` with one encoder thread, on the same episodes, alternating; and,
   for comparison, the slope of whole commands from N to 4N episodes, which cancels each command's fixed
   start-up but carries its noise;
2. `dataengine convert` vs the floor: a bare rosbags read of the same bags plus PyAV AV1 encoding of the
   same camera frames at the same settings, nothing else. Both run as commands in their own process
   (interpreter start-up and imports included), back to back in each repetition;
3. the core split on this machine: `--workers 2` (two episodes at once, one encoder thread each) vs
   `--workers 1` (one episode, its encoder on every core);
4. scaling over 1x, 4x and 16x episodes: time per frame and peak memory (each run in a fresh process).

Usage: python benchmarks/convert.py [--width 320 --height 240 --episodes 4 --reps 3]
       python benchmarks/convert.py --floor SOURCE_DIR   (the floor alone; what section 2 times)
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dataengine.synth import SynthConfig, write_synthetic

PY = sys.executable


def run_cli(*args) -> tuple[float, float]:
    """Wall seconds and peak RSS (MiB) of one CLI run in its own process."""
    t = time.perf_counter()
    p = subprocess.Popen(
        [PY, "-m", "dataengine.cli", *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    if status != 0:
        raise SystemExit(f"{args}: failed: {p.stderr.read().decode()[-500:]}")
    return wall, usage.ru_maxrss / 1024


def floor(src: Path, fps: float) -> float:
    """Bare read of every bag (deserialize all messages) + AV1 encode of the frames the dataset holds: one per
    control step and camera (the as-of frame), as LeRobot needs one video frame per row."""
    import av
    import cv2
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    os.environ.setdefault("SVT_LOG", "1")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for k, bag in enumerate(sorted((src / "source").iterdir())):
            frames: dict[str, list] = {}
            stamps: dict[str, list] = {}
            with AnyReader([bag], default_typestore=ts) as r:
                t0, t1 = r.start_time, r.end_time
                for conn, t_ns, raw in r.messages():
                    m = r.deserialize(raw, conn.msgtype)
                    if conn.msgtype.endswith("CompressedImage"):
                        frames.setdefault(conn.topic, []).append(bytes(m.data))
                        stamps.setdefault(conn.topic, []).append(t_ns)
            grid = np.arange(t0, t1, int(1e9 / fps))
            for j, topic in enumerate(sorted(frames)):
                pick = np.clip(np.searchsorted(np.array(stamps[topic]), grid, side="right") - 1, 0, None)
                jpgs = [frames[topic][i] for i in pick]
                with av.open(f"{tmp}/{k}_{j}.mp4", "w", format="mp4") as c:
                    first = cv2.imdecode(np.frombuffer(jpgs[0], np.uint8), cv2.IMREAD_COLOR)
                    s = c.add_stream("libsvtav1", rate=int(fps))
                    s.width, s.height, s.pix_fmt = first.shape[1], first.shape[0], "yuv420p"
                    s.codec_context.gop_size = 2
                    s.options = {"crf": "30", "preset": "10"}
                    for b in jpgs:
                        img = cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_COLOR)
                        for p in s.encode(av.VideoFrame.from_ndarray(img, format="bgr24")):
                            c.mux(p)
                    for p in s.encode():
                        c.mux(p)
    return time.perf_counter() - t


def frames_of(out: Path) -> int:
    return json.loads((out / "meta" / "info.json").read_text())["total_frames"]


def floor_cli(src: Path) -> float:
    t = time.perf_counter()
    subprocess.run([PY, __file__, "--floor", str(src)], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def per_episode(out: Path) -> tuple[float, float]:
    """CPU seconds (all threads: SVT-AV1's included) per episode of pass 1 and of pass 2, in this process,
    for the episodes `plan` put in `out`'s manifest: pass 1 is `plan_unit` (read, sync, canonicalise,
    decide), pass 2 `stage_episode` with one encoder thread (read again, decode, check and encode every
    camera, write the data file), each episode once through each, warm (one episode of each first)."""
    from dataengine.dataset.manifest import read_manifest
    from dataengine.episode.sources import list_episodes
    from dataengine.passes.episode_writer import EpisodeUnit, stage_episode
    from dataengine.passes.plan import PlanUnit, pinned_contract, plan_unit
    from dataengine.passes.writer import placements_from_manifest

    info = json.loads((out / "meta" / "plan.json").read_text())
    path, sha = info["contract_path"], info["contract_sha256"]
    lc = pinned_contract(path, sha)
    refs = {(str(r.source), r.episode_id): r for r in list_episodes(lc).refs}
    placements, _, _ = placements_from_manifest(read_manifest(out / "meta" / "manifest.parquet"), sha)
    units = [(refs[(p.source, p.episode_key)], p) for p in placements]
    plan_unit(PlanUnit(path, sha, units[0][0]))
    stage_episode(EpisodeUnit(str(out), path, *units[0], 1))
    c1 = c2 = 0.0
    for ref, p in units:
        t = time.process_time()
        plan_unit(PlanUnit(path, sha, ref))
        c1 += time.process_time() - t
        t = time.process_time()
        stage_episode(EpisodeUnit(str(out), path, ref, p, 1))
        c2 += time.process_time() - t
    return c1 / len(units), c2 / len(units)


def spread(xs: list[float], unit: str = "x") -> str:
    return f"median {np.median(xs):.2f}{unit} (range {min(xs):.2f}-{max(xs):.2f}{unit})"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--floor", type=Path, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.floor:
        floor(a.floor, 25.0)
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = dict(fmt="ros2-mcap", seed=0, duration_s=10.0, width=a.width, height=a.height)
        src, big = tmp / "src", tmp / "src4x"
        write_synthetic(src, SynthConfig(episodes=a.episodes, **cfg))
        write_synthetic(big, SynthConfig(episodes=4 * a.episodes, **cfg))
        contract = str(src / "contract.yaml")
        t_start, _ = run_cli("--help")
        cheaper, in_process, vs_floor, split, plans, rows = [], [], [], [], [], []
        for rep in range(a.reps):
            o, o4 = tmp / f"o{rep}", tmp / f"o4x{rep}"
            t1, _ = run_cli("plan", contract, "-o", str(o), "--workers", "1")
            plans.append(t1)
            t2, _ = run_cli("write", str(o), "--workers", "1")
            t1b, _ = run_cli("plan", str(big / "contract.yaml"), "-o", str(o4), "--workers", "1")
            t2b, _ = run_cli("write", str(o4), "--workers", "1")
            k = 3 * a.episodes
            e1, e2 = (t1b - t1) / k, (t2b - t2) / k
            cheaper.append(e2 / max(e1, 1e-4))
            c1, c2 = per_episode(o4)
            in_process.append(c2 / c1)
            out_c = tmp / f"c{rep}"
            if rep % 2 == 0:  # alternate which goes first
                tc, tf = run_cli("convert", contract, "-o", str(out_c))[0], floor_cli(src)
            else:
                tf = floor_cli(src)
                tc = run_cli("convert", contract, "-o", str(out_c))[0]
            vs_floor.append(tc / tf)
            tw1, _ = run_cli("convert", contract, "-o", str(tmp / f"w1_{rep}"), "--workers", "1")
            split.append(tw1 / tc)
            rows.append(
                f"   rep {rep + 1}: per episode in process, CPU: pass 1 {1e3 * c1:.1f} ms vs pass 2 {1e3 * c2:.0f} ms; "
                f"whole-command slope: {1e3 * e1:.0f} vs {1e3 * e2:.0f} ms; convert "
                f"{tc:.2f} s (--workers 1: {tw1:.2f} s) vs floor {tf:.2f} s"
            )
        n = frames_of(tmp / "c0")
        print(
            f"source: {a.episodes} x 10 s episodes, 3 cameras {a.width}x{a.height} JPEG @15 Hz, control 25 Hz; "
            f"{n} frames written; {a.reps} repetitions"
        )
        print(f"   (process start-up and imports alone: {t_start:.2f} s per command)")
        print(
            f"1. pass 1 vs pass 2 per episode, in process (CPU, {4 * a.episodes} episodes): pass 1 is "
            f"{spread(in_process)} cheaper; goal >= 50x: {'met' if min(in_process) >= 50 else 'NOT met'}"
        )
        print(
            f"   the whole-command slope from {a.episodes} to {4 * a.episodes} episodes (noisy): {spread(cheaper)}"
        )
        print(
            f"2. convert vs floor (bare read + AV1 encode, both whole commands): {spread(vs_floor)} the floor; "
            f"goal <= 1.3x: {'met' if max(vs_floor) <= 1.3 else 'NOT met'}"
        )
        print(
            f"3. --workers 2 (1 encoder thread each) vs --workers 1 (encoder on both cores): speed-up {spread(split)}"
        )
        print(
            f"   `dataengine plan` of {a.episodes} episodes (--workers 1, whole command): {spread(plans, ' s')}; "
            f"goal <= 0.8 s: {'met' if max(plans) <= 0.8 else 'NOT met'}"
        )
        print("\n".join(rows))
        print("4. scaling (fresh process per run, --workers 1):")
        print("   episodes | frames | wall s | ms/frame | peak RSS MiB")
        for mult in (1, 4, 16):
            s = tmp / f"scale{mult}"
            write_synthetic(s, SynthConfig(episodes=mult, **{**cfg, "width": 160, "height": 120}))
            o = tmp / f"os{mult}"
            tp, mp = run_cli("plan", str(s / "contract.yaml"), "-o", str(o), "--workers", "1")
            tw, mw = run_cli("write", str(o), "--workers", "1")
            fr = frames_of(o)
            print(
                f"   {mult:8d} | {fr:6d} | {tp + tw:6.2f} | {1e3 * (tp + tw) / fr:8.2f} | {max(mp, mw):8.0f}"
            )


if __name__ == "__main__":
    main()
