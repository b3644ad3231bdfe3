"""Test configuration: one thread for BLAS/OpenMP/torch (shared 2-core machines), shared-data fixtures."""

from __future__ import annotations

import json
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
# The suite starts hundreds of Python processes (CLI runs, kill -9 resumes, training, fresh venvs). Where the
# environment turns Python's bytecode cache off, each would compile what it imports again (torch and Qwen3-VL:
# 9 CPU-s a process), so the cache is on for this process, its workers and their subprocesses.
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False
if "DATAENGINE_CACHE_DIR" not in os.environ:  # the source-hash cache of test runs stays out of ~/.cache
    import atexit
    import shutil
    import tempfile

    os.environ["DATAENGINE_CACHE_DIR"] = tempfile.mkdtemp(prefix="dataengine-cache-")
    atexit.register(shutil.rmtree, os.environ["DATAENGINE_CACHE_DIR"], True)  # and is not left in /tmp

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

try:  # torch is installed with the project; pin it to one thread before any test uses it
    import torch  # noqa: E402

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

REPO = Path(__file__).resolve().parent.parent
SHARED_DATA = REPO / ".." / "shared" / "data"


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data, the real third-party fixtures; tests using it skip with a reason when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(
            f"third-party fixtures not found at {SHARED_DATA.resolve()} (../shared/data beside the checkout)"
        )
    return SHARED_DATA.resolve()


def built_once(tmp_path_factory, name: str, build) -> Path:
    """A fixture's output built once per test run, also when pytest-xdist runs several workers: the first
    worker to take the lock builds it under the run's shared temporary root, the others wait and reuse it.
    `build(path)` writes into `path`; a build that fails leaves no marker, so the next worker tries again."""
    import fcntl

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # basetemp is per worker; its parent is the run's
        root = root.parent
    out, done = root / f"shared-{name}", root / f"shared-{name}.done"
    with open(root / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            if out.exists():
                import shutil

                shutil.rmtree(out)
            build(out)
            done.touch()
    return out


@pytest.fixture(scope="session")
def synth_dataset(tmp_path_factory) -> Path:
    """A converted synthetic dataset (ROS 2 MCAP, 8 episodes with planted defects: 5 retained, 730 frames).
    Shared by the stats, validator, loader, report and model tests: copy it before changing anything."""

    def convert(root: Path) -> None:
        import subprocess
        import sys

        from dataengine.synth import SynthConfig, write_synthetic

        write_synthetic(root / "src", SynthConfig(fmt="ros2-mcap", episodes=8, seed=3, defects=True))
        r = subprocess.run(
            [sys.executable, "-m", "dataengine.cli", "convert", str(root / "src" / "contract.yaml"), "-o",
             str(root / "dataset")],
            capture_output=True,
            text=True,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr

    return built_once(tmp_path_factory, "synth_dataset", convert) / "dataset"


def pytest_terminal_summary(terminalreporter):
    """The mutation suite's detection table (tests/validator/test_validator.py), whenever it ran. Each case
    records its row as a user property of its report, which pytest-xdist carries back from its workers."""
    rows = [
        tuple(json.loads(value))
        for outcome in ("passed", "failed")
        for rep in terminalreporter.stats.get(outcome, [])
        if getattr(rep, "when", "") == "call"
        for key, value in getattr(rep, "user_properties", [])
        if key == "detection"
    ]
    if not rows:
        return
    tr = terminalreporter
    tr.section("validator mutation suite: detections")
    tr.write_line(f"{'dataset':10s} {'planted defect':52s} {'expected check':24s} caught by")
    for base, name, expect, got in sorted(rows):
        tr.write_line(f"{base:10s} {name:52s} {expect:24s} {got}")
    caught = sum(e in g.split(", ") for _, _, e, g in rows)
    tr.write_line(f"detected {caught}/{len(rows)} by the expected check")


# The longest files, longest first (measured with `--durations`, README "Development"): pytest-xdist hands out
# whole files in collection order, so starting these first lets the workers finish together. A file not
# listed keeps its place; a stale entry only costs balance, never a test.
LONGEST_FIRST = (
    "tests/model/test_model_train.py",
    "tests/model/test_model_overfit.py",
    "tests/passes/test_faults.py",
    "tests/synth/test_replicas.py",  # about 5 min on one worker: started early, not left for last
    "tests/validator/test_validator.py",
    "tests/synth/test_replicas_agibot.py",
    "tests/synth/test_replicas_more.py",
    "tests/project/test_install.py",
    "tests/corpus/test_corpus.py",
    "tests/synth/test_embodiments.py",
    "tests/episode/test_unseen_data.py",
    "tests/passes/test_cluster.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))  # stable: the rest in order
