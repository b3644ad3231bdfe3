"""Real fixtures convert with the shipped example contracts; every decision is explained."""

import json
import subprocess
import sys

import numpy as np
import ondisk
import pyarrow.parquet as pq
import pytest

from dataengine.base.paths import contracts_dir
from dataengine.contract import check_contract_file


def _convert(name: str, out, *extra):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(contracts_dir() / f"{name}.yaml"),
            "-o",
            str(out),
            "--workers",
            "2",
            *extra,
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return pq.read_table(out / "meta" / "manifest.parquet").to_pylist(), json.loads(
        (out / "meta" / "info.json").read_text()
    )


def test_real_contracts_pass_check(shared_data):
    for name in (
        "so101_follower_v30",
        "unitree_g1_inspire_v21",
        "robosuite_lift_panda",
        "husky_base_odometry",
    ):
        assert check_contract_file(contracts_dir() / f"{name}.yaml") == [], name


@pytest.mark.slow
def test_so101_v30_joint_states_never_move(shared_data, tmp_path):
    """The SO-101 fixture's observation.state is constant in every episode (min == max in its own stats):
    the engine rejects all six as stationary instead of training on frozen states."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(contracts_dir() / "so101_follower_v30.yaml"),
            "-o",
            str(tmp_path / "refused"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and "no episode retained of 6 (t3_stationary x6)" in r.stderr, r.stderr
    rows, info = _convert("so101_follower_v30", tmp_path / "so101", "--allow-empty")
    assert len(rows) == 6 and {r["reason"] for r in rows} == {"t3_stationary"}
    assert info["total_episodes"] == 0


@pytest.mark.slow
def test_g1_v21_subset(shared_data, tmp_path):
    rows, info = _convert("unitree_g1_inspire_v21", tmp_path / "g1")
    kept = [r for r in rows if r["status"] == "retained"]
    assert len(rows) == 100 and {r["episode_key"] for r in kept} == {"episode_000029", "episode_000030"}
    assert {r["reason"] for r in rows if r["status"] != "retained"} == {"t0_unreadable"}  # data files absent
    assert info["total_episodes"] == 2
    for k, e in enumerate(ondisk.episodes(tmp_path / "g1")):
        data = ondisk.episode_table(tmp_path / "g1", k)
        st = ondisk.vectors(data, "observation.state")
        mask = np.array(data.column("observation.state_mask")[0].as_py())
        assert mask.sum() == 26 and np.isfinite(st).all()
        key = "observation.images.primary"
        frames, codec = ondisk.episode_frames(tmp_path / "g1", k, "primary")
        assert len(frames) == e["length"] == data.num_rows and codec in ("libdav1d", "av1")
        assert info["features"][key]["shape"] == [480, 640, 3]
    # episode 29's cut (frame 8) is on a keyframe; episode 30's (frame 1) is not, so its start moves on to
    # frame 2 (t3_keyframe_start): both copy their AV1 packets from the source, and info.json says so
    src = shared_data / "lerobot/unitree_g1_inspire_v21_subset/videos/chunk-000/observation.images.cam_high"
    cuts = {r["episode_index"]: (r["episode_key"], r["retained_start"]) for r in kept}
    vi = info["features"]["observation.images.primary"]["info"]
    assert (vi["video.codec"], vi["video.pix_fmt"], vi.get("video.copied")) == ("av1", "yuv420p", True)
    assert not any(k in vi for k in ("video.g", "video.crf", "video.preset", "video.files")), vi
    for k, (name, a) in cuts.items():
        ours = _packets(
            ondisk.video_file(tmp_path / "g1", k, "primary"), ondisk.span(tmp_path / "g1", k, "primary")
        )
        assert (
            a == (8 if name == "episode_000029" else 2)
            and ours == _packets(src / f"{name}.mp4")[a : a + len(ours)]
        )
    (moved,) = [r for r in kept if r["episode_key"] == "episode_000030"]
    assert [f["value"] for f in json.loads(moved["findings"]) if f["code"] == "t3_keyframe_start"] == [1.0]
    # with the start kept exact, episode 30 is encoded: info.json then says per file which is which, and
    # what the encoder ran
    text = (
        (contracts_dir() / "unitree_g1_inspire_v21.yaml")
        .read_text()
        .replace("../../shared/data", str(shared_data))
    )
    assert "\ntiers:" not in text
    (tmp_path / "exact.yaml").write_text(text + "\ntiers:\n  keyframe_shift_max_frames: 0\n")
    r = subprocess.run([sys.executable, "-m", "dataengine.cli", "convert", str(tmp_path / "exact.yaml"), "-o",
                        str(tmp_path / "exact"), "--workers", "2"], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((tmp_path / "exact/meta/info.json").read_text())
    vi = info["features"]["observation.images.primary"]["info"]
    rows = pq.read_table(tmp_path / "exact/meta/manifest.parquet").to_pylist()
    for row in (r for r in rows if r["status"] == "retained"):
        rel = ondisk.video_file(tmp_path / "exact", row["episode_index"], "primary").relative_to(
            tmp_path / "exact"
        )
        own = vi["video.files"][rel.as_posix()]
        if row["episode_key"] == "episode_000029":
            assert own == {"video.copied": True}
        else:
            assert row["retained_start"] == 1 and (own["video.g"], own["video.crf"]) == (2, 30), own
            assert isinstance(own["video.preset"], int) and own["video.svt_av1"] and own["video.pyav"], own


def _packets(path, span: tuple[float, float] | None = None) -> list[bytes]:
    """The file's packets, or those presented in [from, to) of a packed file's episode."""
    import av

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        return [
            bytes(p)
            for p in c.demux(s)
            if p.size and (span is None or span[0] - 1e-4 <= float(p.pts * s.time_base) < span[1] - 1e-4)
        ]


def test_robosuite_lift_eef_from_fk_and_delta_actions(shared_data, tmp_path):
    rows, info = _convert("robosuite_lift_panda", tmp_path / "lift")
    (r,) = rows
    assert r["status"] == "retained" and r["retained_stop"] - r["retained_start"] > 300
    data = pq.read_table(tmp_path / "lift" / info["data_path"].format(chunk_index=0, file_index=0))
    st = np.stack(data.column("observation.state").to_numpy(zero_copy_only=False))
    ac = np.stack(data.column("action").to_numpy(zero_copy_only=False))
    amask = np.array(data.column("action_mask")[0].as_py())
    assert amask[36:45].all() and not amask[29:36].any()  # EEF-controlled: joints do not supervise
    # a delta target stays within one controller step (<= 0.05 m * sqrt(3)) of the current TCP
    step = np.linalg.norm(ac[:, 36:39] - st[:, 36:39], axis=1)
    assert step.max() <= 0.05 * np.sqrt(3) + 1e-6 and step.mean() > 1e-4
    assert 0.2 < np.linalg.norm(st[0, 36:39]) < 1.0  # a plausible Panda TCP from FK


@pytest.mark.slow
def test_husky_base_only_drive_is_kept_whole(shared_data, tmp_path):
    """The Husky odometry has two isolated intervals of about 2x its 10 Hz period (dropped messages) and
    nothing near the 3x gap factor: the 200 s drive is kept whole, only stationary ends trimmed."""
    from adapters import ros
    from adapters.types import EpisodeRef, FieldRequest, StreamRequest

    bag = shared_data / "rosbag1/robot_localization_husky/test1.bag"
    topic = "/husky_velocity_controller/odom"
    ep = ros.read(
        EpisodeRef("ros1", bag, "test1"), [StreamRequest(topic, (FieldRequest("v", "twist.twist.linear"),))]
    )
    dt = np.diff(ep.streams[topic].header_ns) / 1e9
    nominal = np.median(dt)
    assert 1.9 < dt.max() / nominal < 3.0 and (dt > 1.5 * nominal).sum() == 2  # the ground truth
    rows, info = _convert("husky_base_odometry", tmp_path / "husky")
    (r,) = rows
    codes = {f["code"] for f in json.loads(r["findings"])}
    assert not codes & {"t2_gap", "t2_jitter"}, codes
    assert r["status"] == "retained"
    assert (
        r["retained_start"] == r["trim_prefix"]
        and r["retained_stop"] >= r["source_frames"] - r["trim_suffix"] - 1
    )
    assert r["retained_stop"] - r["retained_start"] > 0.95 * r["source_frames"]
    data = pq.read_table(tmp_path / "husky" / info["data_path"].format(chunk_index=0, file_index=0))
    st = np.stack(data.column("observation.state").to_numpy(zero_copy_only=False))
    np.testing.assert_allclose(st[0, 61:64], 0.0, atol=1e-6)  # base pose relative to the first retained frame
    assert np.abs(st[:, 58]).max() > 0.1  # it drives
    amask = np.array(data.column("action_mask")[0].as_py())
    assert amask[58:61].all() and amask.sum() == 6  # base twist and pose from the next state


@pytest.mark.parametrize("name", ["mm30_dual_piper", "panda_robomimic_lift"])
def test_template_contracts_without_local_data_still_check(name):
    # these describe sources that are not in ../shared/data; they must at least be valid contracts
    issues = check_contract_file(contracts_dir() / f"{name}.yaml")
    assert issues == [] or all("URDF not found" in i.message for i in issues)
