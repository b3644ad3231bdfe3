import subprocess
import sys

import pytest


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("module, name", [("model.cli", "mmabc")])
def test_placeholder_entry_points_exit_2(module, name):
    r = subprocess.run(
        [sys.executable, "-c", f"import {module} as m; m.main()"], capture_output=True, text=True
    )
    assert r.returncode == 2 and f"{name}: not yet available" in r.stderr


def test_help_lists_commands():
    r = run("dataengine.cli", "--help")
    assert r.returncode == 0
    for cmd in ("layout", "contract", "synth", "demo", "stats"):
        assert cmd in r.stdout


def test_demo_runs_end_to_end(tmp_path):
    r = run("dataengine.cli", "demo", "--out", str(tmp_path / "demo"), "--episodes", "4")
    assert r.returncode == 0, r.stdout + r.stderr
    for fmt in ("ros2-mcap", "ros2-sqlite3", "ros1", "hdf5", "lerobot"):
        assert (tmp_path / "demo" / fmt / "src" / "truth.json").is_file()
        assert (tmp_path / "demo" / fmt / "dataset" / "meta" / "info.json").is_file()
        assert any(line.startswith(fmt) for line in r.stdout.splitlines()), r.stdout
    assert r.stdout.count("decisions = truth in 4/4") == 5, r.stdout
    assert "shipped contract panda_robomimic_lift.yaml: ok" in r.stdout
