"""The core installs and works on its own (no torch, ray, rerun, matplotlib, transformers, protobuf), and
`[loader]` adds what a training job needs: each in a fresh venv, at the lock's versions (slow: minutes)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
OPTIONAL = ("torch", "ray", "rerun", "matplotlib", "transformers", "safetensors", "google.protobuf")
TORCH_SPEC = os.environ.get("TORCH_SPEC", "torch==2.13.0")  # the Makefile's: the local CPU build

pytestmark = pytest.mark.slow


def _run(*cmd, ok: bool = True, **kw) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if ok:
        assert r.returncode == 0, f"{' '.join(map(str, cmd))[:300]}\n{r.stdout[-1500:]}\n{r.stderr[-3000:]}"
    return r


@pytest.fixture(scope="module")
def core_venv(tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("install") / "core"
    _run(sys.executable, "-m", "venv", venv)
    _run(venv / "bin" / "pip", "install", "-q", "--no-compile", "-c", REPO / "requirements.lock", "-e", REPO)
    return venv


def test_the_core_alone_converts_and_validates_and_names_the_extra_it_lacks(core_venv, tmp_path):
    py, bin_ = core_venv / "bin" / "python", core_venv / "bin"
    probe = (
        "import importlib, json\nfound = {}\nfor m in %r:\n    try:\n        importlib.import_module(m)\n"
        "        found[m] = True\n    except ImportError:\n        found[m] = False\nprint(json.dumps(found))"
    )
    try_import = _run(py, "-c", probe % (OPTIONAL,)).stdout
    assert not any(json.loads(try_import).values()), try_import  # none of the extras came with the core
    env = {**os.environ, "DATAENGINE_CACHE_DIR": str(tmp_path / "cache")}
    _run(bin_ / "dataengine", "synth", tmp_path / "src", "--format", "ros2-mcap", "--episodes", "2",
         "--duration", "4", env=env)  # fmt: skip
    _run(bin_ / "dataengine", "convert", tmp_path / "src" / "contract.yaml", "-o", tmp_path / "ds", env=env)
    report = _run(bin_ / "dataengine-validate", tmp_path / "ds", env=env)
    assert "FAIL" not in report.stdout
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    assert info["total_episodes"] >= 1 and info["total_frames"] > 100
    # a command that needs an extra says which, in one line, without a traceback
    for cmd, extra in (
        (["view", tmp_path / "ds", "--episode", "0", "--save", tmp_path / "v.rrd"], "[view]"),
        (
            ["convert", tmp_path / "src" / "contract.yaml", "-o", tmp_path / "ds2", "--executor", "ray"],
            "[cluster]",
        ),
        (["report", tmp_path / "ds", "-o", tmp_path / "report"], "[report]"),
    ):
        r = _run(bin_ / "dataengine", *cmd, ok=False, env=env)
        lines = r.stderr.strip().splitlines()
        assert r.returncode != 0 and len(lines) == 1 and extra in lines[0], (cmd, r.stderr[-2000:])
        assert "mmabc-dataengine" + extra in lines[0] and "Traceback" not in r.stderr
    r = _run(bin_ / "mmabc", "train", "--mixture", tmp_path / "ds", "--steps", "1", "--out", tmp_path / "ck",
             ok=False, env=env)  # fmt: skip
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "mmabc-dataengine[model]" in lines[0], r.stderr[-2000:]


def test_the_loader_extra_reads_a_batch(core_venv, tmp_path):
    pip, py = core_venv / "bin" / "pip", core_venv / "bin" / "python"
    _run(
        pip, "install", "-q", "--no-compile", TORCH_SPEC
    )  # first, as the Makefile does: the range alone may pull CUDA
    _run(pip, "install", "-q", "--no-compile", "-c", REPO / "requirements.lock", "-e", f"{REPO}[loader]")
    env = {**os.environ, "DATAENGINE_CACHE_DIR": str(tmp_path / "cache"), "OMP_NUM_THREADS": "1"}
    _run(core_venv / "bin" / "dataengine", "synth", tmp_path / "src", "--format", "hdf5", "--episodes", "2",
         "--duration", "4", env=env)  # fmt: skip
    _run(core_venv / "bin" / "dataengine", "convert", tmp_path / "src" / "contract.yaml", "-o", tmp_path / "ds",
         env=env)  # fmt: skip
    read = (
        "import sys, torch; torch.set_num_threads(1)\n"
        "from dataengine.readers.loader import make_dataloader\n"
        "b = next(iter(make_dataloader([sys.argv[1]], batch_size=2, num_workers=0, image_size=64)))\n"
        "print(tuple(b['actions'].shape), tuple(b['images'].shape), 'matplotlib' in sys.modules)\n"
    )
    out = _run(py, "-c", read, tmp_path / "ds", env=env).stdout.split("\n")[0]
    assert out == "(2, 64, 80) (2, 3, 3, 64, 64) False", out
