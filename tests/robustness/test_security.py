"""Names and links from a source cannot reach outside the output or the source: crafted LeRobot metadata
(`../` in a task, NUL bytes, a camera key with `/`), HDF5 group names that look like paths, and symlinks
that leave a source directory (refused unless --follow-symlinks). Contract YAML is safe-loaded with
limits (tests/robustness/test_malformed.py)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from dataengine.synth import SynthConfig, write_synthetic


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


def _tree(root: Path) -> set[str]:
    return {str(p) for p in root.rglob("*")}


def test_crafted_lerobot_names_stay_inside_the_output(tmp_path):
    src = tmp_path / "s"
    write_synthetic(src, SynthConfig(fmt="lerobot", episodes=2, seed=3, duration_s=4, width=64, height=48))
    root = src / "source"
    evil = "../../../escaped\x00; rm -rf / #"
    (root / "meta/tasks.jsonl").write_text(json.dumps({"task_index": 0, "task": evil}) + "\n")
    rows = [json.loads(x) for x in (root / "meta/episodes.jsonl").read_text().splitlines()]
    for r in rows:
        r["tasks"] = [evil]
    (root / "meta/episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    info = json.loads((root / "meta/info.json").read_text())
    info["robot_type"] = "../../robot"
    (root / "meta/info.json").write_text(json.dumps(info))
    contract = (src / "contract.yaml").read_text().replace("source: constant", "source: metadata")
    (src / "contract.yaml").write_text(contract)
    before = _tree(tmp_path)
    out = tmp_path / "out"
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1", "--allow-empty")
    assert "Traceback" not in r.stderr, r.stderr
    created = _tree(tmp_path) - before
    assert all(p.startswith(str(out)) for p in created), sorted(
        p for p in created if not p.startswith(str(out))
    )
    assert not (tmp_path.parent / "escaped").exists() and not any("escaped" in Path(p).name for p in created)
    assert r.returncode == 0, r.stderr
    tasks = pq.read_table(out / "meta/tasks.parquet").to_pylist()  # the task is data, never a path
    assert [t for t in tasks if evil in t.values()], tasks


@pytest.mark.slow
def test_hdf5_groups_that_look_like_paths_are_not_episodes_or_paths(tmp_path):
    import h5py

    src = tmp_path / "s"
    write_synthetic(src, SynthConfig(fmt="hdf5", episodes=2, seed=3, duration_s=4, width=64, height=48))
    f = next((src / "source").glob("*.hdf5"))
    with h5py.File(f, "a") as h:
        h["data"].create_group("..")  # h5py refuses "/" in names; ".." and "demo_0/../x" style names are data
        h["data/.."].create_dataset("x", data=[1, 2, 3])
        h["data"].create_group("demo_1 ../../x")
    before = _tree(tmp_path)
    out = tmp_path / "out"
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    created = _tree(tmp_path) - before
    assert all(p.startswith(str(out)) for p in created)
    rows = pq.read_table(out / "meta/manifest.parquet").to_pylist()
    assert len(rows) == 2 and not any(".." in x["episode_key"] for x in rows)  # only demo_N groups are read


@pytest.mark.slow
def test_a_symlink_out_of_a_source_directory_is_refused_unless_followed(tmp_path):
    src = tmp_path / "s"
    write_synthetic(src, SynthConfig(fmt="lerobot", episodes=2, seed=3, duration_s=4, width=64, height=48))
    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "key.txt").write_text("do not read")
    os.symlink(secret, src / "source" / "meta" / "extra")
    out = tmp_path / "out"
    r = _cli("plan", str(src / "contract.yaml"), "-o", str(out))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "meta/extra: a symlink to" in line and "--follow-symlinks" in line and str(secret) in line
    assert not out.exists()
    r = _cli("plan", str(src / "contract.yaml"), "-o", str(out), "--follow-symlinks")
    assert r.returncode == 0, r.stderr
    # a symlink that stays inside the source is fine without the flag
    os.unlink(src / "source" / "meta" / "extra")
    os.symlink(src / "source" / "meta" / "info.json", src / "source" / "meta" / "info_link.json")
    shutil.rmtree(out)
    assert _cli("plan", str(src / "contract.yaml"), "-o", str(out)).returncode == 0
