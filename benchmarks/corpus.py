"""Corpus build benchmark: a synthetic corpus of 4 profiles in 2 formats (ROS 2 MCAP and HDF5, 3 cameras
64x48, 4 s episodes at 25 Hz), built end to end with `dataengine corpus build` (plan, packed write, stats,
validation, mixture, report, corpus manifest) at 10, 100 and 1,000 episodes in all: time per frame (goal:
falls or stays flat), peak RSS of the build (goal: flat) and the file count. Then the 100-episode corpus
built on a simulated two-node Ray cluster (ray.cluster_utils) against the local build: same datasets, and
the overhead ratio. One run; ratios only.

`--at-once 1,4`: instead, a corpus of `--profiles` small profiles (`--episodes` each, alternating ROS 2
MCAP and HDF5) built with `executor.profiles_at_once` at each value, `--reps` times in rotating order:
median wall time of each against the first (one after another), and whether every dataset and the corpus
manifest are byte-identical between the settings (issue 36, item 2).

Usage: python benchmarks/corpus.py [--sizes 10,100,1000] [--workers 2]
       python benchmarks/corpus.py --at-once 1,4 [--profiles 10 --episodes 10 --reps 3]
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


def corpus_file(root: Path, out: str, executor: str, profiles=PROFILES) -> Path:
    lines = [f"name: bench\noutput: {out}\nprofiles:"]
    lines += [f"  - contract: {name}/contract.yaml" for name, _, _ in profiles]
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


def synth_profiles(root: Path, profiles, episodes: int) -> None:
    for name, fmt, seed in profiles:
        cfg = SynthConfig(fmt=fmt, episodes=episodes, seed=seed, duration_s=4.0, width=64, height=48)
        write_synthetic(root / name, cfg)
        c = root / name / "contract.yaml"  # each profile its own name (synth names them by format)
        c.write_text(
            re.sub(r"(?m)^name: .*$", f"name: {name}_{fmt.replace('-', '_')}", c.read_text(), count=1)
        )


def at_once(a) -> None:
    """The same corpus built with each profiles_at_once setting: wall time and identical outputs."""
    import statistics

    import pyarrow.parquet as pq

    settings = [int(x) for x in a.at_once.split(",")]
    profiles = [(f"p{i}", ("ros2-mcap", "hdf5")[i % 2], i) for i in range(a.profiles)]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        synth_profiles(root, profiles, a.episodes)
        times: dict[int, list[float]] = {k: [] for k in settings}
        for r in range(a.reps):
            for k in settings[r % len(settings) :] + settings[: r % len(settings)]:
                out = f"at{k}_r{r}"
                ex = f"{{kind: local, workers: {a.workers}, profiles_at_once: {k}}}"
                wall, _, _ = build(corpus_file(root, out, ex, profiles))
                times[k].append(wall)
        digests = {
            k: {
                d.name: tree_digest(d)
                for d in sorted((root / f"at{k}_r0").iterdir())
                if (d / "meta").is_dir()
            }
            for k in settings
        }
        manifests = {
            k: pq.read_table(root / f"at{k}_r0" / "manifest.parquet").drop(["dataset"]) for k in settings
        }
        base = statistics.median(times[settings[0]])
        print(f"{a.profiles} profiles x {a.episodes} episodes (4 s, 3 views 64x48), --workers {a.workers}:")
        for k in settings:
            m = statistics.median(times[k])
            print(
                f"  profiles_at_once {k}: {m:6.1f} s (range {min(times[k]):.1f}-{max(times[k]):.1f}); "
                f"{base / m:.2f}x the speed of profiles_at_once {settings[0]}"
            )
        same = all(digests[k] == digests[settings[0]] for k in settings) and all(
            manifests[k].equals(manifests[settings[0]]) for k in settings
        )
        print(f"  every dataset and the corpus manifest byte-identical between the settings: {same}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--at-once", default=None, help="e.g. 1,4: compare profiles_at_once settings")
    ap.add_argument("--profiles", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    if a.at_once:
        at_once(a)
        return
    sizes = [int(x) for x in a.sizes.split(",")]
    local = f"{{kind: local, workers: {a.workers}}}"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = []
        for n in sizes:
            root = tmp / f"n{n}"
            synth_profiles(root, PROFILES, max(1, n // len(PROFILES)))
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
