"""Two-pass conversion end to end on synthetic sources with every defect kind: manifest decisions, the
written LeRobot-v3 dataset against the ground truth, determinism across workers, kill -9 and resume, the
concurrent-writer lock, and pass 1 decoding no image."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import ondisk
import pyarrow.parquet as pq
import pytest
from exact_starts import exact_starts

from dataengine.core.layout import canonical_layout
from dataengine.episode.canonicalize import rebase
from dataengine.passes.plan import plan
from dataengine.passes.writer import write
from dataengine.synth import SynthConfig, tree_digest, write_synthetic
from dataengine.synth.pattern import decode_frame

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

LAY = canonical_layout()


def _cli(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True, **kw
    )


def _outputs_digest(out: Path) -> str:
    """Digest of everything a consumer reads (the lock and temporaries excluded by construction)."""
    return tree_digest(out)


@pytest.fixture(scope="module")
def src(tmp_path_factory):
    d = tmp_path_factory.mktemp("convert") / "src"
    write_synthetic(d, SynthConfig(fmt="ros2-mcap", episodes=9, seed=3, defects=True))
    return d


@pytest.fixture(scope="module")
def converted(src, tmp_path_factory):
    out = tmp_path_factory.mktemp("convert") / "out"
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out


def test_manifest_records_every_decision(src, converted):
    truth = json.loads((src / "truth.json").read_text())
    rows = pq.read_table(converted / "meta" / "manifest.parquet").to_pylist()
    assert len(rows) == 9 and len({r["episode_uid"] for r in rows}) == 9
    for r, e in zip(rows, truth["episodes"], strict=True):
        x = e["expected"]
        assert (r["status"], r["reason"]) == (x["status"], x["reason"])
        if x["retained"]:
            assert [r["retained_start"], r["retained_stop"]] == x["retained"]
            assert r["outputs"] and all(len(v) == 64 for v in json.loads(r["outputs"]).values())
        assert r["contract_sha256"] and r["engine_version"]
        assert bool(json.loads(r["sync_diagnostics"])) == (x["reason"] != "t0_unreadable")
    jump = next(
        r for r, e in zip(rows, truth["episodes"], strict=True) if "timestamp_jump_back" in e["defects"]
    )
    codes = {f["code"]: f for f in json.loads(jump["findings"])}
    assert codes["t2_non_monotonic"]["intervals"] and "backward" in codes["t2_non_monotonic"]["message"]
    s = json.loads((converted / "meta" / "plan_summary.json").read_text())
    assert s["retained"] == 6 and s["rejected_by_reason"] == {
        "t0_language_missing": 1,
        "t0_unreadable": 1,
        "t3_stationary": 1,
    }


def test_written_dataset_is_consistent_and_equals_the_truth(src, converted):
    truth = json.loads((src / "truth.json").read_text())
    info = ondisk.info(converted)
    eps = ondisk.episodes(converted)
    rows = [
        r
        for r in pq.read_table(converted / "meta" / "manifest.parquet").to_pylist()
        if r["status"] == "retained"
    ]
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == len(eps) == 6
    assert info["features"]["observation.state"]["shape"] == [80]
    # packed: six short episodes share one data file and one video file per view
    assert len(list((converted / "data").rglob("*.parquet"))) == 1
    assert len(list((converted / "videos").rglob("*.mp4"))) == 3
    assert not (converted / "staging").exists()
    total = 0
    for k, (e, r) in enumerate(zip(eps, rows, strict=True)):
        data = ondisk.episode_table(converted, k)
        n = data.num_rows
        assert n == e["length"] == e["dataset_to_index"] - e["dataset_from_index"]
        assert data.column("index").to_pylist() == list(range(e["dataset_from_index"], e["dataset_to_index"]))
        assert set(data.column("episode_index").to_pylist()) == {k}
        assert e["dataset_from_index"] == total
        total += n
        ts = data.column("timestamp").to_numpy()
        np.testing.assert_allclose(ts, np.arange(n) / info["fps"], atol=1e-6)
        assert (np.diff(data.column("source_timestamp_ns").to_numpy()) > 0).all()
        t = truth["episodes"][int(r["episode_key"].split("_")[-1])]
        a, b = t["expected"]["retained"]
        st_truth = np.array([[np.nan if v is None else v for v in row] for row in t["state"]])
        want = rebase(st_truth, a)[a:b]
        np.testing.assert_allclose(ondisk.vectors(data, "observation.state"), want, atol=2e-6)  # float32
        mask = np.array(data.column("observation.state_mask")[0].as_py())
        np.testing.assert_array_equal(mask, truth["state_mask"])
        for view in ("primary", "wrist_left", "wrist_right"):
            key = f"observation.images.{view}"
            frames, codec = ondisk.episode_frames(converted, k, view)
            assert codec in ("libdav1d", "av1")
            assert len(frames) == n and frames[0].key_frame  # every episode starts on a keyframe
            assert [f.width for f in frames[:1]] == [info["features"][key]["shape"][1]]
            # LeRobot's convention: frame j of the episode is presented at from_timestamp + j / fps
            pts = np.array([float(f.pts * f.time_base) for f in frames])
            np.testing.assert_allclose(
                pts, ondisk.span(converted, k, view)[0] + np.arange(n) / info["fps"], atol=1e-6
            )
            content = [decode_frame(frames[j].to_ndarray(format="rgb24")) for j in range(0, n, 9)]
            assert content == [t["camera_frame"][view][a + j] for j in range(0, n, 9)]
    assert info["total_frames"] == total
    stats = json.loads((converted / "meta" / "stats.json").read_text())
    assert stats["observation.state"]["count"] == [total]
    canon = json.loads((converted / "meta" / "canonical.json").read_text())
    assert (
        canon["layout"]["dims"] == 80
        and canon["profiles"]["synth_ros2_mcap"]["state_mask"] == truth["state_mask"]
    )
    assert (converted / "meta" / "contract.yaml").read_text() == (src / "contract.yaml").read_text()


def test_pass1_decodes_no_image(src, tmp_path, monkeypatch):
    import cv2

    import adapters.video

    def boom(*a, **k):
        raise AssertionError("pass 1 decoded an image")

    monkeypatch.setattr(cv2, "imdecode", boom)
    monkeypatch.setattr(adapters.video, "VideoReader", boom)
    s = plan(src / "contract.yaml", tmp_path / "p", workers=1)
    assert s["retained"] == 6


def test_workers_give_byte_identical_output(src, converted, tmp_path):
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(tmp_path / "w2"), "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert _outputs_digest(tmp_path / "w2") == _outputs_digest(converted)


def test_rerun_skips_done_episodes_and_redoes_damaged_ones(src, converted, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(converted, out)
    before = _outputs_digest(out)
    r = write(out, workers=1)
    assert (r.written, r.skipped) == (0, 6)
    victim = next((out / "data" / "chunk-000").glob("file-000.parquet"))
    victim.write_bytes(b"garbage")
    r = write(out, workers=1)  # the packed file's episodes are staged again and it is packed again
    assert r.written == 6 and _outputs_digest(out) == before
    # one episode per file: only the damaged file's episode is written again
    small = tmp_path / "small"
    args = ["--data-file-mb", "0", "--video-file-mb", "0", "--workers", "1"]
    assert _cli("convert", str(src / "contract.yaml"), "-o", str(small), *args).returncode == 0
    before = _outputs_digest(small)
    assert len(list((small / "data").rglob("*.parquet"))) == 6
    (small / "videos/observation.images.primary/chunk-000/file-002.mp4").write_bytes(b"garbage")
    r = write(small, workers=1)  # packed as before: the sizes it was packed with
    assert r.written == 1 and _outputs_digest(small) == before


def test_the_video_preset_is_an_option_kept_by_later_writes_and_recorded_as_it_ran(src, converted, tmp_path):
    """`write --video-preset N`: the encodes run at N, info.json records the preset SVT-AV1 really ran (and
    the one asked for where they differ), a later write keeps it, another one stages the episodes again,
    and the default again gives the default dataset, byte for byte."""
    from dataengine.dataset.encoder_facts import svt_facts

    out = tmp_path / "p12"
    shutil.copytree(converted, out)
    r = _cli("write", str(out), "--workers", "1", "--video-preset", "12")
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((out / "meta/info.json").read_text())
    ran = svt_facts("12")["video.preset"]
    for f in (f for f in info["features"].values() if f["dtype"] == "video"):
        assert f["info"]["video.preset"] == ran and f["info"].get("video.preset_requested", 12) == 12, f[
            "info"
        ]
    assert json.loads((out / "meta/final.json").read_text())["preset"] == "12"
    assert write(out, workers=1).written == 0  # kept: nothing staged again
    assert write(out, workers=1, video_preset=10).written == 6  # another preset: every encode again
    assert _outputs_digest(out) == _outputs_digest(converted)
    r = _cli("write", str(out), "--video-preset", "14")
    assert r.returncode == 2 and "--video-preset" in r.stderr


@pytest.mark.parametrize("after_done", [0, 3])
def test_kill_9_during_pass_2_then_resume_is_byte_identical(src, converted, tmp_path, after_done):
    out = tmp_path / "killed"
    assert _cli("plan", str(src / "contract.yaml"), "-o", str(out), "--workers", "1").returncode == 0
    proc = subprocess.Popen(
        [sys.executable, "-m", "dataengine.cli", "write", str(out), "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    done = out / "staging" / "done"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        n = len(list(done.glob("*.json"))) if done.is_dir() else 0
        if n >= after_done and any(out.rglob(".*.tmp-*")) or n > after_done:
            break
        time.sleep(0.01)
    if proc.poll() is None:  # on a fast machine it may have finished: resume must then be a no-op
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # nothing partial is visible: every non-hidden file that exists is complete (done records last)
    for f in out.rglob("*"):
        if f.is_file() and not f.name.startswith("."):
            assert f.stat().st_size > 0
    r = _cli("write", str(out), "--workers", "1")  # a stale lock from the killed pid is taken over
    assert r.returncode == 0, r.stderr
    assert not any(out.rglob(".*.tmp-*"))
    assert _outputs_digest(out) == _outputs_digest(converted)


# kill -9 at a chosen point of packing or of the finish: the writer runs with one function wrapped so that
# the process kills itself there (deterministic, unlike a timed kill)
KILL_POINTS = {
    "inside a packed video file": """
import dataengine.dataset.packing as m
from dataengine.base.atomic import tmp_name
def hit(parts, fps, path):
    tmp_name(path).write_bytes(b"half a file")
    die()
m.concat = hit""",
    "after the first packed file": """
import dataengine.passes.writer as m
real = m.pack_file
def hit(unit):
    real(unit)
    die()
m.pack_file = hit""",
    "after the final record": """
import dataengine.passes.writer as m
m.remove_staging = lambda out: die()""",
    "while removing the staging area": """
import shutil, dataengine.passes.writer as m
def hit(out):
    for d in sorted((out / "staging" / "episodes").iterdir())[:3]:
        shutil.rmtree(d)
    die()
m.remove_staging = hit""",
}


@pytest.mark.parametrize("point", sorted(KILL_POINTS))
def test_kill_9_during_packing_then_resume_is_byte_identical(src, converted, tmp_path, point):
    out = tmp_path / "killed"
    assert _cli("plan", str(src / "contract.yaml"), "-o", str(out), "--workers", "1").returncode == 0
    driver = (
        "import os, signal, sys\n"
        "def die():\n    os.kill(os.getpid(), signal.SIGKILL)\n"
        + KILL_POINTS[point]
        + "\nfrom dataengine.cli import main\nsys.argv = ['dataengine', 'write', sys.argv[1], '--workers', '1']\nmain()\n"
    )
    r = subprocess.run([sys.executable, "-c", driver, str(out)], capture_output=True, text=True)
    assert r.returncode == -signal.SIGKILL, r.stderr
    r = _cli("write", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert not any(out.rglob(".*.tmp-*")) and not (out / "staging").exists()
    assert _outputs_digest(out) == _outputs_digest(converted)


def test_disk_full_while_packing_is_one_line_and_a_rerun_completes(src, converted, tmp_path):
    out = tmp_path / "full"
    assert _cli("plan", str(src / "contract.yaml"), "-o", str(out), "--workers", "1").returncode == 0
    driver = (
        "import errno, sys, dataengine.dataset.packing as m\n"
        "def full(parts, fps, path):\n"
        "    raise OSError(errno.ENOSPC, 'No space left on device', str(path))\n"
        "m.concat = full\n"
        "from dataengine.cli import main\n"
        "sys.argv = ['dataengine', 'write', sys.argv[1], '--workers', '1']\nmain()\n"
    )
    r = subprocess.run([sys.executable, "-c", driver, str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "videos/observation.images." in line and "No space left on device" in line
    assert not (out / "meta" / "final.json").exists() and not list((out / "videos").rglob("*.mp4"))
    assert _cli("write", str(out), "--workers", "1").returncode == 0  # space freed: the run completes
    assert _outputs_digest(out) == _outputs_digest(converted)


def test_packed_files_respect_their_size_and_every_reader_agrees(src, converted, tmp_path):
    """Small limits: several packed files, each holding several episodes, none past its limit by more
    than one episode; byte-identical across worker counts; valid; the engine's readers find the episodes."""
    from dataengine.dataset.meta import DatasetMeta, EpisodeRows
    from validator.core import validate

    outs = {}
    for w in ("1", "2"):
        outs[w] = tmp_path / f"w{w}"
        args = ["--data-file-mb", "0.12", "--video-file-mb", "0.1", "--workers", w]
        r = _cli("convert", str(src / "contract.yaml"), "-o", str(outs[w]), *args)
        assert r.returncode == 0, r.stderr
    out = outs["1"]
    assert _outputs_digest(out) == _outputs_digest(outs["2"])
    data = sorted((out / "data").rglob("*.parquet"))
    video = sorted((out / "videos/observation.images.primary").rglob("*.mp4"))
    assert 1 < len(data) < 6 and 1 < len(video) < 6, (data, video)
    info = ondisk.info(out)
    assert (info["data_files_size_in_mb"], info["video_files_size_in_mb"]) == (0.12, 0.1)
    ds = DatasetMeta(out)
    assert sorted(ds.data_files()) == data
    rows = EpisodeRows()
    for k, e in enumerate(ondisk.episodes(out)):
        ours = rows.read(ds.episode(k), ["index"]).column("index").to_pylist()
        assert ours == ondisk.episode_table(out, k).column("index").to_pylist()
        assert ours == list(range(e["dataset_from_index"], e["dataset_to_index"]))
    rep = validate([out], workers=1)
    assert rep.ok, [f.line() for f in rep.failures]
    # the same content as the default packing, episode by episode
    for k in range(6):
        a, b = ondisk.episode_table(out, k), ondisk.episode_table(converted, k)
        assert a.equals(b)


def test_a_second_writer_refuses(src, converted, tmp_path):
    out = tmp_path / "locked"
    shutil.copytree(converted, out)
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".dataengine.lock").write_text(str(holder.pid))
        r = _cli("write", str(out))
        assert r.returncode == 2
        assert f"another writer (pid {holder.pid})" in r.stderr and "Traceback" not in r.stderr
    finally:
        holder.kill()
        holder.wait()
    r = _cli("write", str(out))  # its holder is gone: the stale lock is taken over
    assert r.returncode == 0, r.stderr


def test_whole_run_failures_are_one_line(src, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = _cli("plan", str(src / "contract.yaml"), "-o", str(blocker / "out"))
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = _cli("write", str(tmp_path / "nothing"))
    assert r.returncode == 2 and "no plan here" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text((src / "contract.yaml").read_text().replace("unit: deg", "unit: degs", 1))
    r = _cli("convert", str(bad), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "unknown unit 'degs'" in r.stderr and "Traceback" not in r.stderr


def test_ray_executor_matches_local(src, converted, tmp_path):
    pytest.importorskip("ray")
    r = _cli(
        "convert",
        str(src / "contract.yaml"),
        "-o",
        str(tmp_path / "ray"),
        "--executor",
        "ray",
        "--workers",
        "2",
    )
    assert r.returncode == 0, r.stderr
    assert _outputs_digest(tmp_path / "ray") == _outputs_digest(converted)


def test_lerobot_views_hold_one_codec_when_some_cuts_miss_a_keyframe(tmp_path):
    """Source videos are H.264 (keyframe every 10 frames, no B-frames): an episode whose retained segment
    starts on a keyframe could be copied, the others must be encoded to AV1. A view holds one codec, so that
    info.json's video.codec is true of each file: here every view is AV1, the would-be copies included, and
    content is exact. A finished dataset whose file of a would-be copy is damaged rebuilds it as AV1 again,
    byte for byte."""
    src = tmp_path / "lr"
    write_synthetic(src, SynthConfig(fmt="lerobot", episodes=9, seed=0, defects=True))
    exact_starts(src / "contract.yaml")  # else every start moves on to a keyframe and every view is copied
    out = tmp_path / "o"
    assert _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1").returncode == 0
    truth = json.loads((src / "truth.json").read_text())
    starts = {}
    for r in pq.read_table(out / "meta" / "manifest.parquet").to_pylist():
        if r["status"] != "retained":
            continue
        a = r["retained_start"]
        e = truth["episodes"][int(r["episode_key"].split("_")[-1])]
        frames, codec = ondisk.episode_frames(out, r["episode_index"], "wrist_left")
        n = len(frames)
        assert n == r["retained_stop"] - a
        got = [decode_frame(f.to_ndarray(format="bgr24")) for f in frames]
        assert got == e["camera_frame"]["wrist_left"][a : a + n]
        assert codec == "libdav1d", (r["episode_key"], a, codec)
        starts[r["episode_index"]] = a
    on_key = [k for k, a in starts.items() if a % 10 == 0]
    assert on_key and len(on_key) < len(starts)  # both kinds of cut are here
    info = ondisk.info(out)
    for view in ("primary", "wrist_left", "wrist_right"):
        vi = info["features"][f"observation.images.{view}"]["info"]
        assert (vi["video.codec"], vi["video.g"], vi["video.crf"]) == (
            "av1",
            2,
            30,
        ) and "video.files" not in vi
    before = _outputs_digest(out)
    damaged = ondisk.video_file(out, on_key[0], "wrist_left")
    damaged.write_bytes(b"damaged")
    r = _cli("write", str(out))
    assert r.returncode == 0, r.stderr
    assert _outputs_digest(out) == before
    # the validator fails a codec no file of the view holds
    from validator.core import validate

    assert validate([out], workers=1).ok
    info["features"]["observation.images.wrist_left"]["info"]["video.codec"] = "hevc"
    (out / "meta" / "info.json").write_text(json.dumps(info))
    rep = validate([out], workers=1)
    assert rep.failed_checks() == ["video.codec"], [f.line() for f in rep.failures]


def test_per_episode_failures_are_recorded_not_raised(tmp_path):
    """A contract field missing from the episodes and a NaN burst over a whole episode are manifest rows
    with a reason; the run itself succeeds while any episode is retained."""
    import h5py
    import yaml

    src = tmp_path / "h"
    write_synthetic(src, SynthConfig(fmt="hdf5", episodes=3, seed=1))
    with h5py.File(src / "source" / "episode_001.hdf5", "r+") as f:
        f["data/demo_0/obs/left_joint_pos"][...] = np.nan
    r = _cli("plan", str(src / "contract.yaml"), "-o", str(tmp_path / "p1"))
    assert r.returncode == 0, r.stderr
    rows = pq.read_table(tmp_path / "p1" / "meta" / "manifest.parquet").to_pylist()
    assert [x["reason"] for x in rows] == [None, "t0_non_finite", None]
    doc = yaml.safe_load((src / "contract.yaml").read_text())
    doc["fields"][0]["stream"] = "obs/left_joint_position"
    (src / "contract.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    r = _cli("plan", str(src / "contract.yaml"), "-o", str(tmp_path / "p2"))
    # a wrong stream rejects every episode: the run fails (exit 1), and every decision is recorded
    assert r.returncode == 1 and "no episode retained of 3 (t0_field_missing x3)" in r.stderr, r.stderr
    rows = pq.read_table(tmp_path / "p2" / "meta" / "manifest.parquet").to_pylist()
    assert {x["reason"] for x in rows} == {"t0_field_missing"}
    f = json.loads(rows[0]["findings"])[0]
    assert "obs/left_joint_position" in f["message"]


def test_an_engine_failure_on_one_episode_is_recorded_and_the_run_goes_on(src, tmp_path, monkeypatch):
    import dataengine.episode.pipeline as pipeline

    real = pipeline.canonicalize

    def flaky(lc, se, *a, **k):
        if se.episode_id == "episode_002":
            raise ZeroDivisionError("simulated bug")
        return real(lc, se, *a, **k)

    monkeypatch.setattr(pipeline, "canonicalize", flaky)
    s = plan(src / "contract.yaml", tmp_path / "p", workers=1)
    rows = pq.read_table(tmp_path / "p" / "meta" / "manifest.parquet").to_pylist()
    bad = next(r for r in rows if r["episode_key"] == "episode_002")
    assert bad["status"] == "rejected" and bad["reason"] == "t0_engine_error"
    assert "ZeroDivisionError: simulated bug" in json.loads(bad["findings"])[0]["message"]
    assert s["retained"] == 5


def _retained(out):
    return [
        r for r in pq.read_table(out / "meta" / "manifest.parquet").to_pylist() if r["status"] == "retained"
    ]


def test_relative_source_paths_convert_from_any_directory(src, converted, tmp_path):
    keys = [r["episode_key"] for r in _retained(converted)][:2]
    r = _cli("convert", "contract.yaml", *[f"source/{k}" for k in keys], "-o", str(tmp_path / "rel"), cwd=src)
    assert r.returncode == 0, r.stderr
    assert [x["episode_key"] for x in _retained(tmp_path / "rel")] == keys
    r = _cli("write", str(tmp_path / "rel"), cwd=tmp_path)  # pass 2 from elsewhere finds the same sources
    assert r.returncode == 0 and "0 episode(s), 2 already done" in r.stdout, r.stdout + r.stderr


def test_bad_calls_leave_nothing_behind(src, tmp_path):
    r = _cli("convert", str(src / "contract.yaml"), str(src / "nofile.mcap"), "-o", str(tmp_path / "o1"))
    assert (
        r.returncode == 2 and "nofile.mcap: no such source file" in r.stderr and "Traceback" not in r.stderr
    )
    assert not (tmp_path / "o1").exists()
    theirs = tmp_path / "theirs"
    (theirs / "data").mkdir(parents=True)
    (theirs / "data" / "keep.txt").write_text("not ours")
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(theirs))
    assert r.returncode == 2 and "not empty and not a dataset of ours" in r.stderr
    assert (theirs / "data" / "keep.txt").read_text() == "not ours"


def test_a_reused_dataset_directory_ends_as_a_fresh_conversion(src, converted, tmp_path):
    """Converting a subset (or after editing the contract) into an existing dataset rewrites what moved,
    removes what no episode owns, and validates; nothing stale survives."""
    from validator.core import validate

    keys = [r["episode_key"] for r in _retained(converted)]
    out = tmp_path / "reuse"
    shutil.copytree(converted, out)
    r = _cli("convert", str(src / "contract.yaml"), str(src / "source" / keys[2]), "-o", str(out))
    assert r.returncode == 0, r.stderr
    fresh = tmp_path / "fresh"
    assert (
        _cli(
            "convert", str(src / "contract.yaml"), str(src / "source" / keys[2]), "-o", str(fresh)
        ).returncode
        == 0
    )
    assert _outputs_digest(out) == _outputs_digest(fresh)
    assert validate([out], workers=1).ok
    # an edited contract is another plan: the episodes are written again, not kept as "already done", and
    # since this edit changes no value, from the previous output (passes.reuse), not from their source
    edited = src / "edited.yaml"  # beside the original: its URDF is found relative to it
    edited.write_text((src / "contract.yaml").read_text() + "\n# edited\n")
    try:
        r = _cli("convert", str(edited), str(src / "source" / keys[2]), "-o", str(out))
    finally:
        edited.unlink()
    said = "wrote 0 episode(s) from their source, 1 from the previous output (unchanged), 0 already done"
    assert r.returncode == 0 and said in r.stdout, r.stdout + r.stderr


def test_a_source_video_unreadable_in_pass_2_rejects_that_episode_only(tmp_path):
    """Pass 1 decodes no image, so a truncated source video is found while writing: that episode becomes
    t0_unreadable in the manifest, the others are renumbered and written, the dataset is complete."""
    from validator.core import validate

    src = tmp_path / "lr"
    write_synthetic(src, SynthConfig(fmt="lerobot", episodes=4, seed=0))
    videos = sorted((src / "source").rglob("*.mp4"))
    victim = videos[1]
    victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 3])
    out = tmp_path / "o"
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "rejected in pass 2: " in r.stdout and victim.name in r.stdout.replace("\n", "")
    rows = pq.read_table(out / "meta" / "manifest.parquet").to_pylist()
    bad = [x for x in rows if x["reason"] == "t0_unreadable"]
    assert len(bad) == 1 and bad[0]["status"] == "rejected" and "found in pass 2" in bad[0]["findings"]
    kept = _retained(out)
    assert [x["episode_index"] for x in kept] == list(range(len(kept))) and len(kept) == 3
    assert not (out / "staging").exists()  # the failed episode's staged files are gone
    assert sum(e["length"] for e in ondisk.episodes(out)) == sum(
        x["retained_stop"] - x["retained_start"] for x in kept
    )
    assert validate([out], workers=1).ok


def test_a_configuration_error_in_pass_2_stops_the_run_and_rejects_nothing(tmp_path):
    """A URDF gone between the passes is the setup's fault, not the data's: the run stops with one line,
    the manifest keeps its decisions, and once the URDF is back the write completes."""
    src = tmp_path / "h"
    write_synthetic(src, SynthConfig(fmt="hdf5", episodes=2, seed=1))
    out = tmp_path / "o"
    assert _cli("plan", str(src / "contract.yaml"), "-o", str(out)).returncode == 0
    before = pq.read_table(out / "meta" / "manifest.parquet").to_pylist()
    (src / "robot.urdf").rename(tmp_path / "away.urdf")
    r = _cli("write", str(out))
    assert r.returncode == 2 and "URDF" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert pq.read_table(out / "meta" / "manifest.parquet").to_pylist() == before
    (tmp_path / "away.urdf").rename(src / "robot.urdf")
    r = _cli("write", str(out))
    assert (
        r.returncode == 0 and f"wrote {sum(x['status'] == 'retained' for x in before)} episode(s)" in r.stdout
    )


def test_the_dataset_card_says_what_the_dataset_is(src, converted):
    card = (converted / "README.md").read_text()
    rows = pq.read_table(converted / "meta" / "manifest.parquet").to_pylist()
    kept = sum(r["status"] == "retained" for r in rows)
    sha = (converted / "meta" / "contract.sha256").read_text().strip()
    assert f"{kept} retained of {len(rows)}" in card and sha in card and "embodiment" in card
    assert "rejected by reason" in card and "dataengine-validate" in card


def test_the_dataset_card_states_the_real_verdict(converted, tmp_path):
    """A dataset that fails validation: its card says invalid and exit 1, nowhere that it passed."""
    from dataengine.dataset.lerobot_meta import write_card_verdict
    from validator.core import validate

    ds = tmp_path / "ds"
    shutil.copytree(converted, ds)
    info = json.loads((ds / "meta" / "info.json").read_text())
    info["total_frames"] += 1
    (ds / "meta" / "info.json").write_text(json.dumps(info))
    rep = validate([ds], workers=1)
    assert not rep.ok
    write_card_verdict(ds, rep.to_dict())
    card = (ds / "README.md").read_text()
    assert "**invalid** (exit 1)" in card and "Failed: `schema.counts`" in card
    assert "every check passed" not in card and "**valid**" not in card
