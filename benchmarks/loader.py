"""Loader throughput: samples/s of the 3-view, 64-step sample (current frames and the +32/+64 future frames)
with 2 workers on a packed dataset (LeRobot v3's default sizes: every episode in one file per view),
against (a) the same source written one episode per file, (b) a naive loader that decodes each needed
frame from the episode's start and (c) LeRobot 0.4.4's LeRobotDataset with delta_timestamps giving the
same action window and the same views and frames (in the compat venv of benchmarks/lerobot_compat.sh, when
it exists). Peak memory of the workers at 4 and 16 episodes. Ratios from one run.

Usage: python benchmarks/loader.py [--samples 256]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dataengine.readers.loader import FrameReader, make_dataloader
from dataengine.synth import SynthConfig, write_synthetic

LEROBOT_PY = Path("build/lerobot-venv/bin/python")


class NaiveFrameReader(FrameReader):
    """Opens the file and decodes from the episode's first frame up to each wanted one, every time."""

    def frames(self, path, indices, fps, from_ts):
        import av
        import cv2
        import numpy as np

        out = {}
        with av.open(str(path)) as c:
            s = c.streams.video[0]
            if from_ts > 0:  # the episode's first frame inside a packed file (a keyframe)
                c.seek(int(round(from_ts / s.time_base)), stream=s, backward=True)
            want = set(indices)
            decoded = (f for f in c.decode(s) if float(f.pts * f.time_base) >= from_ts - 1e-4)
            for k, frame in enumerate(decoded):
                self.decoded += 1
                if k in want:
                    img = cv2.resize(
                        frame.to_ndarray(format="rgb24"), (self.size, self.size), interpolation=cv2.INTER_AREA
                    )
                    out[k] = np.ascontiguousarray(img.transpose(2, 0, 1))
                if k >= max(want):
                    break
        return out


def ours(ds: Path, samples: int, naive: bool = False) -> float:
    dl = make_dataloader(ds, batch_size=8, num_workers=2, seed=0, limit=samples // 2, image_size=224)
    if naive:  # set on the instance: it travels to the workers with the dataset
        dl.dataset.builder.frame_reader = NaiveFrameReader
    it = iter(dl)
    next(it)  # workers started and warm
    t = time.perf_counter()
    got = 8
    for b in it:
        got += len(b["n"])
    dt = time.perf_counter() - t
    del it, dl
    return (got - 8) / dt


LEROBOT_SCRIPT = r"""
import sys, time, torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
root, samples = sys.argv[1], int(sys.argv[2])
fps = 25
views = ["observation.images.primary", "observation.images.wrist_left", "observation.images.wrist_right"]
dt = {"action": [i / fps for i in range(64)]}
dt.update({v: [0.0, 32 / fps, 64 / fps] for v in views})
ds = LeRobotDataset("local/bench", root=root, video_backend="pyav", delta_timestamps=dt)
g = torch.Generator().manual_seed(0)
dl = torch.utils.data.DataLoader(ds, batch_size=8, num_workers=2, sampler=torch.utils.data.RandomSampler(ds, generator=g))
it = iter(dl); next(it)
t = time.perf_counter(); n = 0
for b in it:
    n += len(b["index"])
    if n >= samples - 8:
        break
print(n / (time.perf_counter() - t))
"""


def lerobot(ds: Path, samples: int) -> float | None:
    if not LEROBOT_PY.is_file():
        return None
    r = subprocess.run(
        [str(LEROBOT_PY), "-c", LEROBOT_SCRIPT, str(ds), str(samples)],
        capture_output=True,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
    )
    if r.returncode != 0:
        print("LeRobotDataset run failed:", r.stderr[-800:])
        return None
    return float(r.stdout.strip().splitlines()[-1])


def peak_rss_children_mib(ds: Path, samples: int) -> float:
    code = (
        "import sys, resource; from dataengine.readers.loader import make_dataloader\n"
        f"dl = make_dataloader({str(ds)!r}, batch_size=8, num_workers=2, limit={samples // 2}, image_size=224)\n"
        "for b in dl: pass\n"
        "del dl\n"
        "import gc; gc.collect()\n"
        "print(max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def convert(tmp: Path, name: str, episodes: int, *args: str) -> Path:
    if not (tmp / name / "contract.yaml").is_file():
        write_synthetic(
            tmp / name, SynthConfig(fmt="ros2-mcap", episodes=episodes, seed=0, width=320, height=240)
        )
    out = tmp / f"{name}_ds{''.join(args)}"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(tmp / name / "contract.yaml"),
            "-o",
            str(out),
            *args,
        ],
        check=True,
        capture_output=True,
    )
    return out


def files(ds: Path) -> int:
    return sum(1 for _ in (ds / "data").rglob("*.parquet")) + sum(1 for _ in (ds / "videos").rglob("*.mp4"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=256)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ds = convert(tmp, "s8", 8)
        one_each = convert(tmp, "s8", 8, "--data-file-mb", "0", "--video-file-mb", "0")
        info = json.loads((ds / "meta" / "info.json").read_text())
        print(
            f"dataset: {info['total_episodes']} episodes x 10 s, 3 views 320x240 AV1 (g=2), 25 Hz; packed in "
            f"{files(ds)} files, or {files(one_each)} one episode per file"
        )
        r_ours = ours(ds, a.samples)
        r_one = ours(one_each, a.samples)
        r_naive = ours(ds, max(a.samples // 4, 32), naive=True)
        r_le = lerobot(ds, a.samples)
        print(
            f"ours, 2 workers          : {r_ours:7.1f} samples/s (3 views x [n, n+32, n+64] at 224x224, 64x80 actions)"
        )
        print(
            f"one episode per file     : {r_one:7.1f} samples/s -> packed is {r_ours / r_one:.2f}x (goal >= 0.9x)"
        )
        print(f"naive (decode from start): {r_naive:7.1f} samples/s -> ours is {r_ours / r_naive:.1f}x")
        if r_le is None:
            print(
                "LeRobotDataset           : not run (build/lerobot-venv missing: bash benchmarks/lerobot_compat.sh)"
            )
        else:
            print(
                f"LeRobotDataset 0.4.4     : {r_le:7.1f} samples/s -> ours is {r_ours / r_le:.1f}x (goal >= 3x)"
            )
        ds16 = convert(tmp, "s16", 16)
        ds4 = convert(tmp, "s4", 4)
        m4, m16 = peak_rss_children_mib(ds4, a.samples), peak_rss_children_mib(ds16, a.samples)
        print(f"peak RSS (largest process): 4 episodes {m4:.0f} MiB, 16 episodes {m16:.0f} MiB")


if __name__ == "__main__":
    main()
