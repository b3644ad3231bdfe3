"""Validator time vs the floor of reading every parquet file and decoding every video frame once, on the same
dataset in the same run; then --sample at growing sample sizes (time should follow the sample); then --shard:
N shards run one after another, plus their merge, against the unsharded run (goal: <= 1.1x).

Usage: python benchmarks/validate.py [--episodes 8 --width 320 --height 240]
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import av
import pyarrow.parquet as pq

from dataengine.synth import SynthConfig, write_synthetic
from validator.core import merge_partials, validate


def floor(ds: Path, as_array: bool) -> float:
    """Read every data file and decode every frame of every video once; `as_array` also converts each frame
    to an RGB array (what a reader of the pixels gets), otherwise frames are only decoded."""
    t = time.perf_counter()
    for p in sorted((ds / "data").rglob("*.parquet")):
        pq.read_table(p).to_pydict()
    for p in sorted((ds / "videos").rglob("*.mp4")):
        with av.open(str(p)) as c:
            for f in c.decode(c.streams.video[0]):
                if as_array:
                    f.to_ndarray(format="rgb24")
    return time.perf_counter() - t


def best(fn, n=3) -> float:
    out = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_synthetic(
            tmp / "src",
            SynthConfig(fmt="ros2-mcap", episodes=a.episodes, seed=0, width=a.width, height=a.height),
        )
        ds = tmp / "ds"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "dataengine.cli",
                "convert",
                str(tmp / "src" / "contract.yaml"),
                "-o",
                str(ds),
            ],
            check=True,
            capture_output=True,
        )
        info = json.loads((ds / "meta" / "info.json").read_text())
        t_floor = best(lambda: floor(ds, as_array=False))
        t_floor_rgb = best(lambda: floor(ds, as_array=True))
        t_full = best(lambda: validate([ds], workers=1))
        t_full2 = best(lambda: validate([ds], workers=2))
        print(
            f"dataset: {info['total_episodes']} episodes, {info['total_frames']} frames, 3 views {a.width}x{a.height} AV1"
        )
        print(f"floor (read every parquet + decode every frame once): {t_floor:.2f} s")
        print(f"   the same with every frame converted to an RGB array: {t_floor_rgb:.2f} s")
        print(f"validate, full, 1 worker : {t_full:.2f} s = {t_full / t_floor:.2f}x the floor (goal <= 2x)")
        print(f"validate, full, 2 workers: {t_full2:.2f} s = {t_full2 / t_floor:.2f}x the floor")
        print("--sample (1 worker): n | s | s per sampled episode")
        for n in (1, 2, 4):
            if n <= info["total_episodes"]:
                t = best(lambda n=n: validate([ds], sample=n, workers=1))
                print(f"   {n} | {t:.2f} | {t / n:.2f}")
        print("--shard I/N, N shards one after another + merge (1 worker each), against the unsharded run:")
        for n in (2, 4, 8):

            def sharded(n=n):
                docs = [json.loads(validate([ds], workers=1, shard=(i, n)).to_json()) for i in range(n)]
                return merge_partials(docs)

            t = best(sharded)
            print(f"   N={n}: {t:.2f} s = {t / t_full:.2f}x (goal <= 1.1x)")


if __name__ == "__main__":
    main()
