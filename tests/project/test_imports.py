"""Light commands stay light: `--help` and `contract check` do not import the heavy libraries
they never use (torch, transformers, rerun, ray, matplotlib), and a contract check does not import scipy's
spatial package or, once a URDF has been read, yourdfpy (its cached inspection is used)."""

import json
import os
import subprocess
import sys

import pytest

HEAVY = ("torch", "transformers", "rerun", "ray", "matplotlib", "trimesh")


def _modules(code: str, env: dict) -> set[str]:
    r = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return set(json.loads(r.stdout.strip().splitlines()[-1]))


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    from dataengine.synth import SynthConfig, write_synthetic

    root = tmp_path_factory.mktemp("imports")
    write_synthetic(root / "s", SynthConfig(fmt="ros2-mcap", episodes=1, duration_s=2.0))
    return root


def test_cli_help_imports_nothing_heavy(source):
    env = dict(os.environ, DATAENGINE_CACHE_DIR=str(source / "cache"))
    got = _modules(
        "from dataengine.cli import app\ntry:\n    app(['--help'])\nexcept SystemExit:\n    pass", env
    )
    assert not {m.split(".")[0] for m in got} & {*HEAVY, "yourdfpy", "pinocchio"}


def test_contract_check_is_light_once_the_urdf_was_read(source):
    env = dict(os.environ, DATAENGINE_CACHE_DIR=str(source / "cache"))
    code = f"from dataengine.contract import load_contract\nload_contract({str(source / 's' / 'contract.yaml')!r})"
    first = _modules(code, env)
    assert "yourdfpy" in first  # nothing cached yet
    second = _modules(code, env)
    tops = {m.split(".")[0] for m in second}
    assert not tops & {*HEAVY, "yourdfpy"}
    assert "scipy.spatial" not in second
