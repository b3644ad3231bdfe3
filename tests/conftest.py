"""Test configuration: one thread for BLAS/OpenMP/torch (shared 2-core machines), shared-data fixtures."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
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


@pytest.fixture(scope="session")
def synth_dataset(tmp_path_factory) -> Path:
    """A converted synthetic dataset (ROS 2 MCAP, 8 episodes with planted defects: 5 retained, 730 frames).
    Shared by the stats and validator tests: copy it before changing anything."""
    import subprocess
    import sys

    from dataengine.synth import SynthConfig, write_synthetic

    root = tmp_path_factory.mktemp("synth_dataset")
    write_synthetic(root / "src", SynthConfig(fmt="ros2-mcap", episodes=8, seed=3, defects=True))
    out = root / "dataset"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(root / "src" / "contract.yaml"),
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return out


def pytest_terminal_summary(terminalreporter):
    """The mutation suite's detection table (tests/validator/test_validator.py), whenever it ran."""
    try:
        from test_validator import DETECTIONS
    except ImportError:
        return
    if not DETECTIONS:
        return
    tr = terminalreporter
    tr.section("validator mutation suite: detections")
    tr.write_line(f"{'dataset':10s} {'planted defect':52s} {'expected check':24s} caught by")
    for base, name, expect, got in sorted(DETECTIONS):
        tr.write_line(f"{base:10s} {name:52s} {expect:24s} {got}")
    caught = sum(e in g.split(", ") for _, _, e, g in DETECTIONS)
    tr.write_line(f"detected {caught}/{len(DETECTIONS)} by the expected check")
