"""Packing benchmark: many short synthetic episodes (HDF5 source, 3 cameras 64x48, 4 s at 25 Hz), converted
twice in the same run, once one episode per file (--data-file-mb 0 --video-file-mb 0, the layout before
packing) and once packed with LeRobot v3's default sizes:

1. the number of data and video files, one episode per file against packed;
2. conversion time, packed against one episode per file (goal: packing costs <= 10 % more);
3. peak RSS of the packing step alone (staged episodes -> packed files, in a fresh process) at 100 and at
   the full episode count (goal: flat);
4. at the full count, what "done" means for issue 13: the packed dataset validates, resumes byte-identically
   after kill -9 during packing, and LeRobot 0.4.4 loads it (when build/lerobot-venv exists).

Usage: python benchmarks/packing.py [--episodes 1000] [--workers 2]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dataengine.synth import SynthConfig, write_synthetic

PY = sys.executable

# pass 2 with the staging area kept (remove_staging patched out), so the packing step can be rerun alone
KEEP_STAGING = """
import sys, dataengine.passes.writer as w
w.remove_staging = lambda out: None
from dataengine.cli import main
sys.argv = ["dataengine", "write", sys.argv[1], "--workers", sys.argv[2]]
main()
"""

# the packing step alone, as the writer runs it, in one process: peak RSS after the imports and at the end
# (VmHWM of this process: ru_maxrss would carry the parent's peak over the exec)
PACK_ONLY = """
import sys
from pathlib import Path
from dataengine.dataset.packing import PackUnit, pack_file, plan_packing
from dataengine.dataset.resume import verified_done
from dataengine.dataset.manifest import read_manifest
from dataengine.passes.plan import pinned_contract
import json
from dataengine.passes.writer import placements_from_manifest

out = Path(sys.argv[1])
plan_info = json.loads((out / "meta/plan.json").read_text())
rows = read_manifest(out / "meta/manifest.parquet")
placements, _, _ = placements_from_manifest(rows, plan_info["contract_sha256"])
fps = pinned_contract(plan_info["contract_path"], plan_info["contract_sha256"]).contract.source.control_hz
records = [verified_done(out, p) for p in placements]
def hwm():
    line = next(x for x in open("/proc/self/status") if x.startswith("VmHWM:"))
    return int(line.split()[1])
base = hwm()
plan = plan_packing(out, records, [p.length for p in placements], 100.0, 500.0)
for f in plan.files:
    (out / f.rel).unlink(missing_ok=True)
    for rec in (out / "staging/packed").glob("*.json"):
        rec.unlink()
    pack_file(PackUnit(str(out), f, fps))
peak = hwm()
print(base / 1024, peak / 1024, len(plan.files))
"""


KILL_WHILE_PACKING = """
import os, signal, sys, dataengine.passes.writer as w
real, done = w.pack_file, []
def hit(unit):
    packed = real(unit)
    done.append(unit)
    if len(done) == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return packed
w.pack_file = hit
from dataengine.cli import main
sys.argv = ["dataengine", "write", sys.argv[1], "--workers", "1"]
main()
"""

LEROBOT = r"""
import sys
from lerobot.datasets.lerobot_dataset import LeRobotDataset
ds = LeRobotDataset("local/packing", root=sys.argv[1], video_backend="pyav")
n = ds.num_episodes
for e in (0, n // 2, n - 1):
    start, stop = int(ds.meta.episodes[e]["dataset_from_index"]), int(ds.meta.episodes[e]["dataset_to_index"])
    for i in (start, stop - 1):
        item = ds[i]
        assert int(item["episode_index"]) == e, (e, int(item["episode_index"]))
        assert all(item[k].shape[0] == 3 for k in item if k.startswith("observation.images."))
print(n, ds.num_frames)
"""


def run(*args, code: str | None = None) -> float:
    t = time.perf_counter()
    cmd = [PY, "-c", code, *args] if code else [PY, "-m", "dataengine.cli", *args]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{cmd[:4]}: failed: {r.stderr[-800:]}")
    return time.perf_counter() - t


def files(ds: Path) -> int:
    return sum(
        1 for p in ds.rglob("*") if p.is_file() and p.suffix in (".parquet", ".mp4") and "meta" not in p.parts
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    w = str(a.workers)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = tmp / "src"
        write_synthetic(
            src, SynthConfig(fmt="hdf5", episodes=a.episodes, seed=0, duration_s=4.0, width=64, height=48)
        )
        contract = str(src / "contract.yaml")
        one, packed = tmp / "one", tmp / "packed"
        # one run of each first, so the page cache holds the source for both timed runs
        run("plan", contract, "-o", str(tmp / "warm"), "--workers", w)
        t_one = run(
            "convert", contract, "-o", str(one), "--workers", w, "--data-file-mb", "0", "--video-file-mb", "0"
        )
        t_packed = run("convert", contract, "-o", str(packed), "--workers", w)
        n_one, n_packed = files(one), files(packed)
        print(
            f"{a.episodes} episodes x 4 s, 3 views: {n_one} data and video files one episode per file, {n_packed} packed"
        )
        print(
            f"conversion: one episode per file {t_one:.1f} s, packed {t_packed:.1f} s -> packing costs {100 * (t_packed / t_one - 1):+.1f} % (goal <= +10 %)"
        )
        peaks = {}
        for n in sorted({min(100, a.episodes), a.episodes}):
            d = tmp / f"rss{n}"
            sources = sorted((src / "source").iterdir())[:n]
            run("plan", contract, *map(str, sources), "-o", str(d), "--workers", w)
            run(str(d), w, code=KEEP_STAGING)
            r = subprocess.run([PY, "-c", PACK_ONLY, str(d)], capture_output=True, text=True, check=True)
            base, peak, nfiles = r.stdout.split()
            peaks[n] = float(peak)
            print(
                f"packing {n:5d} staged episodes into {nfiles} files: peak RSS {float(peak):.0f} MiB (after imports {float(base):.0f} MiB)"
            )
        lo, hi = peaks[min(peaks)], peaks[max(peaks)]
        print(f"peak RSS of packing, {max(peaks)} vs {min(peaks)} episodes: {hi / lo:.2f}x (goal: flat)")
        from dataengine.synth import tree_digest

        r = subprocess.run(
            [PY, "-m", "validator.cli", str(packed), "--workers", w], capture_output=True, text=True
        )
        print(
            f"dataengine-validate on the packed dataset: exit {r.returncode} ({r.stdout.strip().splitlines()[-1]})"
        )
        killed = tmp / "killed"
        run("plan", contract, "-o", str(killed), "--workers", w)
        r = subprocess.run([PY, "-c", KILL_WHILE_PACKING, str(killed)], capture_output=True, text=True)
        run("write", str(killed), "--workers", w)
        same = tree_digest(killed) == tree_digest(packed)
        killed_by = "SIGKILL" if r.returncode == -9 else f"exit {r.returncode}: {r.stderr.strip()[-200:]}"
        print(f"kill -9 after 2 packed files ({killed_by}), then resume: byte-identical {same}")
        venv = Path("build/lerobot-venv/bin/python")
        if venv.is_file():
            r = subprocess.run(
                [str(venv), "-c", LEROBOT, str(packed)],
                capture_output=True,
                text=True,
                env={**os.environ, "HF_HUB_OFFLINE": "1"},
            )
            got = r.stdout.strip().splitlines()[-1] if r.returncode == 0 else r.stderr.strip()[-300:]
            print(f"LeRobotDataset 0.4.4 (episodes, frames; first and last frame of 3 episodes): {got}")
        else:
            print(
                "LeRobotDataset 0.4.4: not run (build/lerobot-venv missing: bash benchmarks/lerobot_compat.sh)"
            )


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
