"""Test configuration: one thread for BLAS/OpenMP/torch (shared 2-core machines), shared-data fixtures."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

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
