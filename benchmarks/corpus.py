"""Corpus build benchmark: a synthetic corpus of 4 profiles in 2 formats (ROS 2 MCAP and HDF5, 3 cameras
64x48, 4 s episodes at 25 Hz), built end to end with `dataengine corpus build` (plan, packed write, stats,
validation, mixture, report, corpus manifest) at 10, 100 and 1,000 episodes in all: time per frame (goal:
falls or stays flat), peak RSS of the build (goal: flat) and the file count. Then the 100-episode corpus
built on a simulated two-node Ray cluster (ray.cluster_utils) against the local build: same datasets, and
the overhead ratio. One run; ratios only.

Usage: python benchmarks/corpus.py [--sizes 10,100,1000] [--workers 2]
"""

import argparse
import json
import os
import re
import sys
import tempfile
from pathlib import Path

from peak import run_measured

from dataengine.synth import SynthConfig, tree_digest, write_synthetic

PY = sys.executable
PROFILES = [("p0", "ros2-mcap", 0), ("p1", "ros2-mcap", 1), ("p2", "hdf5", 0), ("p3", "hdf5", 1)]


def corpus_file(root: Path, out: str, executor: str) -> Path:
    lines = [f"name: bench\noutput: {out}\nprofiles:"]
    lines += [f"  - contract: {name}/contract.yaml" for name, _, _ in PROFILES]
    lines.append(f"mixture: {{cap: 0.3}}\nexecutor: {executor}\n")
    f = root / f"{out}.yaml"
    f.write_text("\n".join(lines))
    return f


def build(f: Path, env=None) -> tuple[float, float, float]:
    """(seconds, driver peak MiB, largest process MiB)."""
    wall, driver, largest, code, err = run_measured(
        [PY, "-m", "dataengine.cli", "corpus", "build", str(f)], env
    )
    if code != 0:
        raise SystemExit(f"corpus build {f} failed: {err}")
    return wall, driver, largest


def files(d: Path) -> int:
    return sum(1 for p in d.rglob("*") if p.is_file())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    local = f"{{kind: local, workers: {a.workers}}}"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = []
        for n in sizes:
            root = tmp / f"n{n}"
            for name, fmt, seed in PROFILES:
                cfg = SynthConfig(
                    fmt=fmt,
                    episodes=max(1, n // len(PROFILES)),
                    seed=seed,
                    duration_s=4.0,
                    width=64,
                    height=48,
                )
                write_synthetic(root / name, cfg)
                c = root / name / "contract.yaml"  # each profile its own name (synth names them by format)
                c.write_text(
                    re.sub(r"(?m)^name: .*$", f"name: {name}_{fmt.replace('-', '_')}", c.read_text(), count=1)
                )
            wall, rss, largest = build(corpus_file(root, "out", local))
            frames = sum(
                int(json.loads((d / "meta/info.json").read_text())["total_frames"])
                for d in (root / "out").iterdir()
                if (d / "meta/info.json").is_file()
            )
            rows.append((n, wall, rss, frames, files(root / "out"), largest))
            print(
                f"{n:5d} episodes: {wall:6.1f} s, {1000 * wall / frames:6.2f} ms per frame, driver peak {rss:4.0f} MiB, "
                f"largest process {largest:4.0f} MiB, "
                f"{files(root / 'out')} files in the output"
            )
        (n0, w0, r0, f0, _, l0), (n1, w1, r1, f1, _, l1) = rows[0], rows[-1]
        print(
            f"per-frame cost {n1} vs {n0} episodes: {(w1 / f1) / (w0 / f0):.2f}x (goal <= 1); driver peak "
            f"{r1 / r0:.2f}x, largest process {l1 / l0:.2f}x (goal: flat)"
        )
        mid = min(sizes, key=lambda n: abs(n - 100))
        root = tmp / f"n{mid}"
        from ray.cluster_utils import Cluster

        c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
        c.add_node(num_cpus=1)
        try:
            ray = f"{{kind: ray, ray_address: '{c.address}', workers: {a.workers}}}"
            env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
            wall_ray, _, _ = build(corpus_file(root, "ray", ray), env)
        finally:
            c.shutdown()
        wall_local = next(w for n, w, *_ in rows if n == mid)
        same = all(
            tree_digest(root / "ray" / d.name) == tree_digest(d)
            for d in (root / "out").iterdir()
            if (d / "meta").is_dir()
        )
        print(
            f"{mid} episodes on a 2-node Ray cluster: {wall_ray:.1f} s vs {wall_local:.1f} s local -> {wall_ray / wall_local:.2f}x; same datasets: {same}"
        )


if __name__ == "__main__":
    main()
