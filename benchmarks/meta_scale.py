"""A dataset of many tiny episodes, end to end (issue 36, item 6): per size, `dataengine plan` and
`dataengine write` (episodes/s, the driver's peak memory, peak disk against the final size), then
`dataengine-validate --level meta` on the result (a whole command, `--reps` times: median and range), and
the loader opening it and yielding its first batch (in a fresh process: from before `make_dataloader` to
the first batch, and the whole command).

Episodes: HDF5, 4 s at 25 Hz (2 s is below the synthetic contract's minimum duration), 20 synthetic ones
copied with h5py and their first three actions moved by at most 0.01 so that none is a duplicate (about
3 ms an episode). By default without cameras, which keeps 100,000 episodes within about an hour on 2
cores; `--camera` keeps the 64x48 primary view (about 6x the write time). LeRobot's default packing (100 MB
data files, 500 MB video files).

Peak disk is the largest drop in the file system's free space while the write runs (nothing else should
write meanwhile), against the dataset's size when it is done: staging holds every episode until the end.

Usage: python benchmarks/meta_scale.py [--sizes 10000,100000] [--workers 2] [--reps 3] [--camera]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import h5py
import yaml
from peak import run_measured

from dataengine.synth import SynthConfig, write_synthetic

DISTINCT = 20
PY = sys.executable


def variant(seed: Path, dest: Path, i: int, camera: bool) -> None:
    """Episode i: the seed's rows (and primary view), its actions moved by i's digits in 1e-4 steps."""
    with h5py.File(seed) as s, h5py.File(dest, "w") as d:
        demo = d.create_group("data/demo_0")
        demo.attrs.update(s["data/demo_0"].attrs)  # the language instruction
        obs = demo.create_group("obs")
        for k, v in s["data/demo_0"].items():
            if k != "obs":
                s.copy(v, demo, k)
        for k, v in s["data/demo_0/obs"].items():
            if not k.endswith("_image") or (camera and k == "primary_image"):
                s.copy(v, obs, k)
        a = demo["actions"][...]
        for row, digits in enumerate((i % 100, i // 100 % 100, i // 10000 % 100)):
            a[row, 0] += digits * 1e-4
        demo["actions"][...] = a


def sources(root: Path, n: int, seed_dir: Path, camera: bool) -> Path:
    src = root / "source"
    src.mkdir(parents=True)
    originals = sorted((seed_dir / "source").glob("*.hdf5"))
    for i in range(n):
        variant(originals[i % len(originals)], src / f"episode_{i:06d}.hdf5", i, camera)
    c = yaml.safe_load((seed_dir / "contract.yaml").read_text())
    if camera:
        c["cameras"] = c["cameras"][:1]
    else:
        c.pop("cameras", None)
    (root / "contract.yaml").write_text(yaml.safe_dump(c, sort_keys=False))
    (root / "robot.urdf").write_bytes((seed_dir / "robot.urdf").read_bytes())
    return root / "contract.yaml"


def du(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


class DiskPeak:
    """The largest drop in free space of `path`'s file system while the block runs, polled."""

    def __init__(self, path: Path):
        self.path, self.peak, self._stop = path, 0, threading.Event()

    def _free(self) -> int:
        st = os.statvfs(self.path)
        return st.f_bavail * st.f_frsize

    def __enter__(self):
        self.start = self._free()
        self._t = threading.Thread(target=self._poll, daemon=True)
        self._t.start()
        return self

    def _poll(self):
        while not self._stop.wait(0.2):
            self.peak = max(self.peak, self.start - self._free())

    def __exit__(self, *exc):
        self._stop.set()
        self._t.join()
        self.peak = max(self.peak, self.start - self._free())


def step(cmd: list[str]) -> tuple[float, float]:
    wall, driver, _, code, err = run_measured(cmd, os.environ | {"OMP_NUM_THREADS": "1"})
    if code != 0:
        raise SystemExit(f"{' '.join(cmd[2:5])} failed: {err}")
    return wall, driver


def incremental(contract: Path, out: Path, w: list[str]) -> tuple[float, float, str]:
    """The contract's description edited (its sha256 changes, no value does), then plan and write again:
    (plan s, write s, what the write says it staged from source and from the previous output)."""
    text = contract.read_text()
    contract.write_text(text.replace("description: ", "description: (edited) ", 1))
    plan_s, _ = step([PY, "-m", "dataengine.cli", "plan", str(contract), "-o", str(out), *w])
    t = time.perf_counter()
    r = subprocess.run([PY, "-m", "dataengine.cli", "write", str(out), *w], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"the incremental write failed: {r.stderr[-600:]}")
    said = r.stdout.strip().splitlines()[-1].split(";")[0]
    return plan_s, time.perf_counter() - t, said


FIRST_BATCH = """
import sys, time
t = time.perf_counter()
from dataengine.readers.loader import make_dataloader
batch = next(iter(make_dataloader(sys.argv[1], batch_size=8, num_workers=2)))
print(f"{time.perf_counter() - t:.3f}")
"""


def first_batch(ds: Path) -> tuple[float, float]:
    """(seconds from before make_dataloader to the first batch, whole command)."""
    t = time.perf_counter()
    r = subprocess.run([PY, "-c", FIRST_BATCH, str(ds)], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"loader on {ds}: {r.stderr.strip()[-400:]}")
    return float(r.stdout.strip().splitlines()[-1]), time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--camera", action="store_true")
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    w = ["--workers", str(a.workers)]
    with tempfile.TemporaryDirectory(dir=os.environ.get("BENCH_TMP")) as tmp:
        tmp = Path(tmp)
        write_synthetic(
            tmp / "seed", SynthConfig(fmt="hdf5", episodes=DISTINCT, duration_s=4.0, width=64, height=48)
        )
        rows = []
        for n in sizes:
            t = time.perf_counter()
            contract = sources(tmp / f"n{n}", n, tmp / "seed", a.camera)
            made = time.perf_counter() - t
            out = tmp / f"n{n}" / "out"
            plan_s, plan_mib = step([PY, "-m", "dataengine.cli", "plan", str(contract), "-o", str(out), *w])
            with DiskPeak(out.parent) as disk:
                write_s, write_mib = step([PY, "-m", "dataengine.cli", "write", str(out), *w])
            final = du(out)
            meta = []
            for _ in range(a.reps):
                t = time.perf_counter()
                r = subprocess.run(
                    [PY, "-m", "validator.cli", str(out), "--level", "meta", *w],
                    capture_output=True,
                    text=True,
                )
                meta.append(time.perf_counter() - t)
                if r.returncode != 0:
                    raise SystemExit(f"--level meta failed on {out}: {r.stdout[-800:]}{r.stderr[-400:]}")
            batch, batch_cmd = first_batch(out)
            again = incremental(contract, out, w)
            rows.append((n, write_s, write_mib, statistics.median(meta)))
            print(
                f"{n:>7} episodes (sources made in {made:.0f} s): plan {plan_s:.0f} s ({n / plan_s:.0f} episodes/s, "
                f"driver peak {plan_mib:.0f} MiB); write {write_s:.0f} s ({n / write_s:.0f} episodes/s, driver "
                f"peak {write_mib:.0f} MiB); peak disk {disk.peak / 2**20:.0f} MiB = {disk.peak / final:.2f}x the "
                f"final {final / 2**20:.0f} MiB; --level meta {statistics.median(meta):.2f} s (range "
                f"{min(meta):.2f}-{max(meta):.2f}); loader first batch {batch:.2f} s ({batch_cmd:.2f} s as a command)",
                flush=True,
            )
            replan_s, rewrite_s, line = again
            print(
                f"{'':>7} after a one-field contract edit: plan {replan_s:.0f} s, write {rewrite_s:.0f} s "
                f"({rewrite_s / write_s:.2f}x the first write): {line}",
                flush=True,
            )
        if len(rows) >= 2:
            (n0, w0, m0, v0), (n1, w1, m1, v1) = rows[0], rows[-1]
            print(
                f"{n1 // n0}x the episodes: write time per episode {(w1 / n1) / (w0 / n0):.2f}x, driver peak "
                f"{m1 / m0:.2f}x (+{(m1 - m0) / (n1 - n0) * 1024:.2f} KiB per episode), --level meta {v1 / v0:.2f}x "
                f"({(v1 - v0) / (n1 - n0) * 1e6:.1f} us per episode)"
            )


if __name__ == "__main__":
    main()
