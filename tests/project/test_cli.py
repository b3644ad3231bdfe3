import json
import subprocess
import sys

import pytest


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=cwd)


def test_mmabc_help_lists_its_commands():
    r = subprocess.run([sys.executable, "-m", "model.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "train" in r.stdout and "sample" in r.stdout


def test_help_lists_commands():
    r = run("dataengine.cli", "--help")
    assert r.returncode == 0
    for cmd in ("layout", "contract", "synth", "demo", "stats"):
        assert cmd in r.stdout


@pytest.mark.slow
def test_demo_runs_end_to_end(tmp_path):
    r = run("dataengine.cli", "demo", "--out", str(tmp_path / "demo"), "--episodes", "6")
    assert r.returncode == 0, r.stdout + r.stderr
    for fmt in ("ros2-mcap", "ros2-sqlite3", "ros1", "hdf5", "lerobot"):
        assert (tmp_path / "demo" / fmt / "src" / "truth.json").is_file()
        assert (tmp_path / "demo" / fmt / "dataset" / "meta" / "info.json").is_file()
        assert any(line.startswith(fmt) for line in r.stdout.splitlines()), r.stdout
    assert r.stdout.count("decisions = truth in 6/6") == 5, r.stdout
    assert "shipped contract panda_robomimic_lift.yaml: ok" in r.stdout
    # validate -> mix -> report -> view
    assert r.stdout.count("valid (") == 5 and "validation of all 5 datasets: valid" in r.stdout
    assert json.loads((tmp_path / "demo" / "validation.json").read_text())["ok"]
    mix = json.loads((tmp_path / "demo" / "mixture.json").read_text())
    assert len(mix["profiles"]) == 5 and abs(sum(q["probability"] for q in mix["profiles"]) - 1) < 1e-9
    assert (tmp_path / "demo" / "report" / "index.html").is_file() and (
        tmp_path / "demo" / "episode.rrd"
    ).is_file()
    assert "rerun " in r.stdout


@pytest.mark.slow
def test_output_off_a_terminal_never_wraps_a_path_or_a_name(tmp_path):
    """In a log (stdout/stderr piped) with COLUMNS=40 and a long path, each message stays one line and the
    audit table keeps every topic and type whole: CI greps these lines."""
    import os

    from dataengine.synth import SynthConfig, write_synthetic

    deep = tmp_path / ("a_rather_long_directory_name_" * 4) / "x"
    write_synthetic(deep / "src", SynthConfig(fmt="ros2-mcap", episodes=1, seed=1))
    draft = deep / "draft_contract_with_a_long_name.yaml"
    env = {**os.environ, "COLUMNS": "40"}
    src = next((deep / "src").rglob("*.mcap")).parent
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "audit", str(src), "--draft-contract", str(draft)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    (wrote,) = [line for line in r.stderr.splitlines() if line.startswith("wrote ")]
    assert wrote.endswith(f"`dataengine contract check {draft}`"), r.stderr
    from dataengine.audit import audit_source

    for s in audit_source(src)["streams"]:
        rows = [line for line in r.stdout.splitlines() if line.split("│")[0].strip() == s["name"]]
        assert len(rows) == 1 and f" {s['type']} " in rows[0], (s["name"], r.stdout)


def test_a_section_rule_in_a_log_is_a_line_not_the_log_width():
    r = subprocess.run(
        [sys.executable, "-c", "from dataengine.base.console import console; console().rule('plan summary')"],
        capture_output=True,
        text=True,
    )
    (line,) = r.stdout.splitlines()
    assert "plan summary" in line and len(line) <= 100, len(line)


@pytest.mark.slow
def test_the_validator_runs_in_parallel_under_a_long_temporary_directory(synth_dataset, tmp_path):
    """forkserver's Unix socket lives under TMPDIR and holds 107 bytes: a cluster job's long TMPDIR must
    not make `--workers 2` crash (AF_UNIX path too long)."""
    import os

    long = tmp_path / ("a_long_temporary_directory_name_" * 3)
    long.mkdir()
    r = subprocess.run(
        [sys.executable, "-m", "validator.cli", str(synth_dataset), "--workers", "2"],
        capture_output=True,
        text=True,
        env={**os.environ, "TMPDIR": str(long)},
    )
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
