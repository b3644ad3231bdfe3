"""kill -9 at 20 seeded points across plan, write, packing, stats and corpus build: each run is killed at
its N-th file publish (dataengine.base.atomic's fault hook, just before or just after the rename), resumed by
running the same command again, and must end byte-identical to an uninterrupted run."""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from dataengine.synth import SynthConfig, tree_digest, write_synthetic

pytestmark = pytest.mark.slow
SEED = 20261215


def _run(args, env_extra=None, cwd=None):
    env = {**os.environ, **(env_extra or {})}
    return subprocess.run(
        [sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True, env=env, cwd=cwd
    )


def _count(args, tmp: Path) -> int:
    log = tmp / "publish.log"
    log.unlink(missing_ok=True)
    r = _run(args, {"DATAENGINE_FAULT_LOG": str(log)})
    assert r.returncode == 0, r.stderr
    return len(log.read_text().splitlines())


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    d = tmp_path_factory.mktemp("faults")
    for fmt in ("ros2-mcap", "hdf5"):
        write_synthetic(d / fmt, SynthConfig(fmt=fmt, episodes=4, seed=2, duration_s=4, width=64, height=48))
    (d / "corpus.yaml").write_text(
        "name: faults\noutput: OUT\nprofiles:\n  - contract: ros2-mcap/contract.yaml\n"
        "  - contract: hdf5/contract.yaml\nmixture: {alpha: 0.4, cap: 0.6}\n"
        "packing: {data_file_mb: 0, video_file_mb: 0}\nexecutor: {kind: local, workers: 1}\n"
    )
    return d


def _points(n_events: int, k: int, rng: random.Random) -> list[str]:
    picks = sorted(rng.sample(range(1, n_events + 1), min(k, n_events)))
    return [f"{n}:before" if rng.random() < 0.5 else str(n) for n in picks]


def _kill_and_resume(args, point: str) -> None:
    r = _run(args, {"DATAENGINE_FAULT_AT": point})
    assert r.returncode in (-signal.SIGKILL, 1, 2), (point, r.returncode, r.stderr[-1500:])
    assert "Traceback" not in r.stderr or r.returncode == -signal.SIGKILL, r.stderr[-1500:]
    r = _run(args)  # the resume: the same command again, no fault
    assert r.returncode == 0, (point, r.stderr[-1500:])


def _convert_args(src: Path, out: Path) -> list[str]:
    return ["convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1", "--data-file-mb", "0"]


def test_kill_9_at_seeded_points_of_convert_and_stats_then_resume_is_byte_identical(sources, tmp_path):
    rng = random.Random(SEED)
    src = sources / "ros2-mcap"
    ref = tmp_path / "ref"
    n = _count(_convert_args(src, ref), tmp_path)
    assert n >= 20  # plan's manifest and summary, staged episodes, packed files, stats, metadata
    want = tree_digest(ref)
    for point in _points(n, 11, rng):
        out = tmp_path / f"killed_{point.replace(':', '_')}"
        _kill_and_resume(_convert_args(src, out), point)
        assert not any(out.rglob(".*.tmp-*")), point
        assert tree_digest(out) == want, point
        shutil.rmtree(out)
    # `dataengine stats` alone, over a finished dataset
    n = _count(["stats", str(ref)], tmp_path)
    assert tree_digest(ref) == want and n >= 2
    for point in _points(n, 3, rng):
        out = tmp_path / "stats_killed"
        shutil.copytree(ref, out)
        _kill_and_resume(["stats", str(out)], point)
        assert tree_digest(out) == want, point
        shutil.rmtree(out)


def test_kill_9_at_seeded_points_of_corpus_build_then_resume_gives_the_same_corpus(sources, tmp_path):
    rng = random.Random(SEED + 1)
    spec_text = (sources / "corpus.yaml").read_text()

    def spec(name: str) -> Path:
        p = sources / f"corpus_{name}.yaml"
        p.write_text(spec_text.replace("OUT", name))
        return p

    ref = spec("ref")
    n = _count(["corpus", "build", str(ref)], tmp_path)
    assert n >= 20
    names = json.loads((sources / "ref" / "corpus.json").read_text())["profiles"]
    assert sorted(names) == ["synth_hdf5", "synth_ros2_mcap"]
    want = {p: tree_digest(sources / "ref" / p) for p in names}
    assert all((sources / "ref" / p / "meta" / "info.json").is_file() for p in names)
    for point in _points(n, 6, rng):
        name = f"killed_{point.replace(':', '_')}"
        _kill_and_resume(["corpus", "build", str(spec(name))], point)
        for p, digest in want.items():
            assert tree_digest(sources / name / p) == digest, (point, p)
        mix = [
            json.loads((sources / d / "mixture.json").read_text().replace(d, "ref")) for d in (name, "ref")
        ]
        for m in mix:
            m.pop("sha256")  # over the dataset paths, which differ by name
        assert mix[0] == mix[1], point
        shutil.rmtree(sources / name)


def test_a_source_changed_between_the_passes_rejects_only_its_episode(tmp_path):
    import h5py
    import pyarrow.parquet as pq

    src = tmp_path / "s"
    write_synthetic(src, SynthConfig(fmt="hdf5", episodes=4, seed=5, duration_s=4, width=64, height=48))
    out = tmp_path / "out"
    assert _run(["plan", str(src / "contract.yaml"), "-o", str(out), "--workers", "1"]).returncode == 0
    victim = src / "source" / "episode_001.hdf5"
    with h5py.File(victim, "a") as f:  # still a valid file, no longer the one pass 1 decided on
        f["data"].attrs["edited"] = "after pass 1"
    r = _run(["write", str(out), "--workers", "1"])
    assert r.returncode == 0, r.stderr
    rows = {x["source"]: x for x in pq.read_table(out / "meta/manifest.parquet").to_pylist()}
    (row,) = [x for x in rows.values() if x["reason"] == "t0_source_changed"]
    assert row["source"] == str(victim) and row["status"] == "rejected"
    msg = [f["message"] for f in json.loads(row["findings"]) if f["code"] == "t0_source_changed"][0]
    assert "changed since pass 1 (sha256" in msg and "plan again" in msg, msg
    assert sum(x["status"] == "retained" for x in rows.values()) >= 3
    v = subprocess.run([sys.executable, "-m", "validator.cli", str(out)], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout[-2000:]


@pytest.mark.parametrize(
    "kind, says", [("enospc", "No space left on device"), ("erofs", "Read-only file system")]
)
def test_a_full_disk_or_read_only_output_is_one_line_and_a_rerun_completes(sources, tmp_path, kind, says):
    rng = random.Random(SEED + 2)
    src = sources / "ros2-mcap"
    ref = tmp_path / "ref"
    n = _count(_convert_args(src, ref), tmp_path)
    want = tree_digest(ref)
    for k in sorted(rng.sample(range(1, n + 1), 3)) if kind == "enospc" else [1]:
        out = tmp_path / f"{kind}_{k}"
        r = _run(_convert_args(src, out), {"DATAENGINE_FAULT_AT": f"{k}:{kind}"})
        assert r.returncode == 2 and "Traceback" not in r.stderr, (k, r.stderr[-1500:])
        (line,) = [x for x in r.stderr.strip().splitlines() if x.strip()][-1:]
        assert says in line and str(out) in line, (k, line)
        assert not any(out.rglob(".*.tmp-*")), k  # nothing half-written left
        r = _run(_convert_args(src, out))  # space freed, or the mount made writable again
        assert r.returncode == 0, r.stderr[-1500:]
        assert tree_digest(out) == want, k


@pytest.mark.skipif(
    hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into a read-only directory"
)
def test_an_unwritable_output_directory_is_one_line_exit_2(sources, tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        r = _run(_convert_args(sources / "ros2-mcap", out))
    finally:
        out.chmod(0o755)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert str(out) in r.stderr.strip().splitlines()[-1]


def test_corpus_build_beside_a_write_on_one_of_its_profiles(sources, tmp_path):
    """A `write` holds one profile's directory: the build records that profile as failed in one line, builds
    the other, exits 1, and completes once the writer is gone."""
    spec = sources / "corpus_concurrent.yaml"
    spec.write_text((sources / "corpus.yaml").read_text().replace("OUT", "concurrent"))
    busy = sources / "concurrent" / "synth_hdf5"
    busy.mkdir(parents=True)
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        (busy / ".dataengine.lock").write_text(str(holder.pid))
        r = _run(["corpus", "build", str(spec)])
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stdout + r.stderr
        state = json.loads((sources / "concurrent" / "corpus.json").read_text())
        text = json.dumps(state)
        assert f"pid {holder.pid}" in text, text[:2000]
        assert (
            sources / "concurrent" / "synth_ros2_mcap" / "meta" / "info.json"
        ).is_file()  # the other built
    finally:
        holder.kill()
        holder.wait()
    r = _run(["corpus", "build", str(spec)])  # the writer is gone: its stale lock is taken over
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    shutil.rmtree(sources / "concurrent")
