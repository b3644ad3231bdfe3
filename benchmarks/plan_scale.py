"""Pass 1 at scale: `dataengine plan` over 2,000 and 10,000 small episodes with no cameras (HDF5, 5 s at
25 Hz), local pool. Prints episodes/s and the driver's peak memory (VmHWM of the `dataengine plan`
process, the pool workers excluded) at each size, and their ratios: goal, memory flat (rows stream into
the manifest and a bounded summary, they are not held in a list) and throughput flat.

The sources are 20 synthetic episodes hard-linked under N names, so generating them costs nothing and every
episode is read and decided for real (its uid and manifest row are its own).

Usage: python benchmarks/plan_scale.py [--sizes 2000,10000] [--workers 2]
"""

import argparse
import os
import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from peak import run_measured

from dataengine.synth import SynthConfig, write_synthetic

DISTINCT = 20


def sources(root: Path, n: int, seed_dir: Path) -> Path:
    """n episode files (hard links to the DISTINCT generated ones) and a contract without cameras."""
    src = root / "source"
    src.mkdir(parents=True)
    originals = sorted((seed_dir / "source").glob("*.hdf5"))
    for i in range(n):
        os.link(originals[i % len(originals)], src / f"episode_{i:06d}.hdf5")
    c = yaml.safe_load((seed_dir / "contract.yaml").read_text())
    c.pop("cameras", None)
    (root / "contract.yaml").write_text(yaml.safe_dump(c, sort_keys=False))
    (root / "robot.urdf").write_bytes((seed_dir / "robot.urdf").read_bytes())
    return root / "contract.yaml"


def plan(contract: Path, out: Path, workers: int) -> tuple[float, float]:
    """(seconds, driver peak MiB)."""
    cmd = [
        sys.executable,
        "-m",
        "dataengine.cli",
        "plan",
        str(contract),
        "-o",
        str(out),
        "--workers",
        str(workers),
    ]
    wall, driver, _, code, err = run_measured(cmd, os.environ | {"OMP_NUM_THREADS": "1"})
    if code != 0:
        raise SystemExit(f"plan {contract} failed: {err}")
    return wall, driver


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2000,10000")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        seed = tmp / "seed"
        write_synthetic(seed, SynthConfig(fmt="hdf5", episodes=DISTINCT, duration_s=5.0, width=16, height=8))
        rows = []
        for n in sizes:
            contract = sources(tmp / f"n{n}", n, seed)
            out = tmp / f"n{n}" / "out"
            wall, mib = plan(contract, out, a.workers)
            m = pq.ParquetFile(out / "meta" / "manifest.parquet")
            assert m.metadata.num_rows == n, (m.metadata.num_rows, n)
            rows.append((n, wall, n / wall, mib, m.metadata.num_row_groups))
            print(
                f"{n:>7} episodes: {wall:7.1f} s, {n / wall:7.1f} episodes/s, driver peak {mib:6.0f} MiB, "
                f"manifest {m.metadata.num_row_groups} row groups"
            )
        (n0, _, r0, m0, _), (n1, _, r1, m1, _) = rows[0], rows[-1]
        print(
            f"{n1 // n0}x the episodes: throughput {r1 / r0:.2f}x, driver peak memory {m1 / m0:.2f}x "
            f"(+{(m1 - m0) / (n1 - n0) * 1024:.2f} KiB per episode)"
        )


if __name__ == "__main__":
    main()
