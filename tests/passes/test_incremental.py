"""Incremental rebuilds (passes.reuse): after a re-plan, pass 2 stages from the previous output every episode
whose content keys are unchanged, and only the others from their source. Counted through the write's
result, and every output compared byte for byte with a build of the same plan from scratch."""

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from dataengine.passes.plan import plan
from dataengine.passes.writer import write
from dataengine.synth import SynthConfig, tree_digest, write_synthetic

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    d = tmp_path_factory.mktemp("incremental")
    cfg = dict(fmt="hdf5", duration_s=4, width=64, height=48)
    write_synthetic(d / "base", SynthConfig(episodes=4, seed=2, **cfg))
    write_synthetic(d / "extra", SynthConfig(episodes=5, seed=7, **cfg))
    return d


@pytest.fixture
def src(seeds, tmp_path):
    s = tmp_path / "src"
    shutil.copytree(seeds / "base", s)
    return s


def _edit(contract: Path, old: str, new: str) -> None:
    text = contract.read_text()
    assert old in text
    contract.write_text(text.replace(old, new, 1))


def _build(contract: Path, out: Path, **sizes):
    plan(contract, out, workers=1)
    return write(out, workers=2, **sizes)


def _scratch(contract: Path, tmp_path: Path, **sizes) -> str:
    out = tmp_path / f"scratch{len(list(tmp_path.glob('scratch*')))}"
    r = _build(contract, out, **sizes)
    assert r.reused == 0 and r.written == r.episodes
    return tree_digest(out)


@pytest.mark.parametrize("sizes", [{}, {"data_mb": 0, "video_mb": 0}], ids=["packed", "a file per episode"])
def test_a_one_field_edit_then_a_new_source_file_restage_only_what_changed(src, seeds, tmp_path, sizes):
    contract, out = src / "contract.yaml", tmp_path / "out"
    first = _build(contract, out, **sizes)
    assert (first.written, first.reused) == (4, 0)

    _edit(contract, "description: ", "description: (edited) ")  # the contract's sha changes, no value does
    r = _build(contract, out, **sizes)
    assert (r.written, r.reused, r.episodes) == (0, 4, 4)
    assert not (out / "staging").exists()
    assert tree_digest(out) == _scratch(contract, tmp_path, **sizes)

    shutil.copy(seeds / "extra" / "source" / "episode_004.hdf5", src / "source" / "episode_004.hdf5")
    r = _build(contract, out, **sizes)
    assert (r.written, r.reused, r.episodes) == (1, 4, 5)
    assert tree_digest(out) == _scratch(contract, tmp_path, **sizes)


def test_an_edit_that_changes_a_view_restages_every_episode(src, tmp_path):
    """A camera's size is in every view's key: nothing encoded at the old size is taken for the new one."""
    contract, out = src / "contract.yaml", tmp_path / "out"
    _build(contract, out)
    _edit(
        contract,
        "  stream: obs/primary_image\n",
        "  stream: obs/primary_image\n  size: {width: 32, height: 24}\n",
    )
    r = _build(contract, out)
    assert (r.written, r.reused) == (4, 0)
    assert tree_digest(out) == _scratch(contract, tmp_path)


def test_a_damaged_old_file_lends_nothing(src, tmp_path):
    """An old packed file that no longer has the sha256 its final record says: its episodes come from their
    sources, the others from the old output, and the result is still the scratch build's bytes."""
    contract, out = src / "contract.yaml", tmp_path / "out"
    one = {"data_mb": 0, "video_mb": 0}  # a file per episode and view
    _build(contract, out, **one)
    video = sorted((out / "videos").rglob("*.mp4"))[0]
    blob = bytearray(video.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    video.write_bytes(bytes(blob))
    _edit(contract, "description: ", "description: (edited) ")
    r = _build(contract, out, **one)
    assert (r.written, r.reused) == (1, 3)
    assert tree_digest(out) == _scratch(contract, tmp_path, **one)


def test_a_manifest_planned_before_stage_keys_restages_everything(src, tmp_path):
    contract, out = src / "contract.yaml", tmp_path / "out"
    _build(contract, out)
    _edit(contract, "description: ", "description: (edited) ")
    plan(contract, out, workers=1)
    m = pq.read_table(out / "meta" / "manifest.parquet")
    pq.write_table(m.drop(["stage_keys"]), out / "meta" / "manifest.parquet")
    r = write(out, workers=2)
    assert (r.written, r.reused) == (4, 0)


def test_kill_9_during_an_incremental_write_then_resume_is_byte_identical(src, seeds, tmp_path):
    """Killed at its 3rd and at its 9th file publish (the old listing kept aside, some episodes cut out of
    the old files), the same command again ends with the scratch build's bytes."""
    contract = src / "contract.yaml"
    shutil.copy(seeds / "extra" / "source" / "episode_004.hdf5", src / "source" / "episode_004.hdf5")
    for point in ("3", "9"):
        out = tmp_path / f"out{point}"
        _build(contract, out)
        _edit(contract, "description: ", f"description: (edited at {point}) ")
        plan(contract, out, workers=1)
        args = [sys.executable, "-m", "dataengine.cli", "write", str(out), "--workers", "1"]
        r = subprocess.run(args, env={**os.environ, "DATAENGINE_FAULT_AT": point}, capture_output=True)
        assert r.returncode == -signal.SIGKILL, r.stderr[-800:]
        assert (out / "staging" / "previous" / "final.json").is_file()
        r = subprocess.run(args, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-800:]
        assert "from the previous output" in r.stdout
        assert tree_digest(out) == _scratch(contract, tmp_path)


@pytest.mark.parametrize("exact", [False, True], ids=["every view copied", "copies and encodes mixed"])
def test_stream_copied_views_are_reused_as_copies(tmp_path, exact):
    """A LeRobot source's H.264 views: cut at keyframes, each is a stream copy; cut anywhere, a view mixes
    copies with encodes and so is encoded whole (one codec per view). Either way a re-plan takes every
    episode from the old output in the form staging gives now, with the scratch build's bytes."""
    from exact_starts import exact_starts

    src, out = tmp_path / "lr", tmp_path / "out"
    write_synthetic(src, SynthConfig(fmt="lerobot", episodes=5, seed=0, duration_s=4, width=64, height=48))
    if exact:
        exact_starts(src / "contract.yaml")
    contract = src / "contract.yaml"
    _build(contract, out)
    _edit(contract, "description: ", "description: (edited) ")
    r = _build(contract, out)
    assert (r.written, r.reused) == (0, r.episodes) and r.episodes >= 4
    assert tree_digest(out) == _scratch(contract, tmp_path)
