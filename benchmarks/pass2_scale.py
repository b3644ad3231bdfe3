"""Pass 2 at scale: `dataengine write` over N small episodes (HDF5, 4 s at 25 Hz, one 64x48 view), after
`dataengine plan`, local pool. Prints per size the write's episodes/s and the driver's peak memory (VmHWM
of the `dataengine write` process, the pool workers excluded), then their ratios between the smallest and
the largest size: goal (issue 36), memory flat (pass 2 streams the manifest) and time per episode flat.

The sources are variants of 20 synthetic episodes: each copied without its two wrist views (HDF5 copies the
compressed chunks, about 3 ms an episode) and its first three actions moved by at most 0.01 (units of the
channel, degrees) so that no two are duplicates. Every episode is read, decided, encoded and packed for real.

Packed files of at most `--file-mb` (10 MB by default, for data and video alike): from 500 episodes on,
every size packs several files, as a corpus does at LeRobot's 100 / 500 MB from some 3,000 of these
episodes on. A data file's parquet footer grows with the episodes in it (a row group each: about 1 KB of
metadata in memory per episode and column), so the driver's memory is flat only once the files are full.

Usage: python benchmarks/pass2_scale.py [--sizes 500,4000] [--workers 2] [--file-mb 10]
"""

import argparse
import os
import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from meta_scale import variant  # the same variants, with the primary view
from peak import run_measured

from dataengine.synth import SynthConfig, write_synthetic

DISTINCT = 20


def sources(root: Path, n: int, seed_dir: Path) -> Path:
    """n distinct episode files and a contract with one camera."""
    src = root / "source"
    src.mkdir(parents=True)
    originals = sorted((seed_dir / "source").glob("*.hdf5"))
    for i in range(n):
        variant(originals[i % len(originals)], src / f"episode_{i:06d}.hdf5", i, camera=True)
    c = yaml.safe_load((seed_dir / "contract.yaml").read_text())
    c["cameras"] = c["cameras"][:1]
    (root / "contract.yaml").write_text(yaml.safe_dump(c, sort_keys=False))
    (root / "robot.urdf").write_bytes((seed_dir / "robot.urdf").read_bytes())
    return root / "contract.yaml"


def command(step: str, contract: Path, out: Path, workers: int, mb: float) -> tuple[float, float]:
    """(seconds, driver peak MiB) of `dataengine plan` or `dataengine write`."""
    sizes = ["--data-file-mb", str(mb), "--video-file-mb", str(mb)]
    target = [str(contract), "-o", str(out)] if step == "plan" else [str(out), *sizes]
    cmd = [sys.executable, "-m", "dataengine.cli", step, *target, "--workers", str(workers)]
    wall, driver, _, code, err = run_measured(cmd, os.environ | {"OMP_NUM_THREADS": "1"})
    if code != 0:
        raise SystemExit(f"{step} {contract} failed: {err}")
    return wall, driver


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="500,4000")
    ap.add_argument("--file-mb", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        seed = tmp / "seed"
        write_synthetic(seed, SynthConfig(fmt="hdf5", episodes=DISTINCT, duration_s=4.0, width=64, height=48))
        rows = []
        for n in sizes:
            contract = sources(tmp / f"n{n}", n, seed)
            out = tmp / f"n{n}" / "out"
            command("plan", contract, out, a.workers, a.file_mb)
            wall, mib = command("write", contract, out, a.workers, a.file_mb)
            kept = pq.read_table(out / "meta" / "manifest.parquet", columns=["status"]).column(0)
            retained = kept.to_pylist().count("retained")
            assert retained == n, (retained, n)  # the clean sources are all kept
            rows.append((n, wall, n / wall, mib))
            print(
                f"{n:>7} episodes: write {wall:7.1f} s, {n / wall:7.1f} episodes/s, driver peak {mib:6.0f} MiB"
            )
        (n0, _, r0, m0), (n1, _, r1, m1) = rows[0], rows[-1]
        print(
            f"{n1 // n0}x the episodes: throughput {r1 / r0:.2f}x, driver peak memory {m1 / m0:.2f}x "
            f"(+{(m1 - m0) / (n1 - n0) * 1024:.2f} KiB per episode)"
        )


if __name__ == "__main__":
    main()
