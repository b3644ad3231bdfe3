"""A draft contract converts as written once its TODOs are filled the way its hints say, for every source
format: `audit --draft-contract`, each TODO answered with its first alternative (the draft's suggestion)
or, where only the dataset's docs know, a given value; then `contract check` and pass 1 retain episodes."""

import json
import subprocess
import sys
from pathlib import Path

import drafts
import h5py
import handmade
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from dataengine.contract import check_contract_file
from dataengine.passes.plan import plan


def _draft(src: Path, out: Path, *extra: str) -> str:
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "audit", str(src), "--draft-contract", str(out), *extra],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return out.read_text()


def _filled(tmp: Path, text: str, answers) -> Path:
    p = tmp / "filled.yaml"
    p.write_text(drafts.fill(text, answers))
    issues = check_contract_file(p)
    assert issues == [], [str(i) for i in issues]
    return p


def _retained(contract: Path, out: Path) -> list[dict]:
    plan(contract, out, workers=1)
    rows = pq.read_table(out / "meta" / "manifest.parquet").to_pylist()
    kept = [r for r in rows if r["status"] == "retained"]
    assert kept, [r["reason"] for r in rows]
    return rows


@pytest.mark.slow
def test_ros1_husky_draft_converts(shared_data, tmp_path):
    text = _draft(shared_data / "rosbag1/robot_localization_husky", tmp_path / "d.yaml")
    doc = yaml.safe_load(text)
    assert doc["source"]["control_hz"].startswith("TODO: 10.1 (the odometry rate")  # its header clock
    assert doc["source"]["robot"]["base"].startswith("TODO: differential")
    rows = _retained(
        _filled(tmp_path, text, [(r"robot name|profile id", "husky"), (r"instruction", "drive around")]),
        tmp_path / "out",
    )
    assert len(rows) == 1


def test_ros2_mcap_draft_of_a_real_joint_state_bag_checks(shared_data, tmp_path):
    """A real ROS 2 JointState bag (UBR-1 calibration poses: 61 snapshots over 617 s, not a demonstration,
    so it is only drafted and checked here; the synthetic ROS 2 source converts in test_audit)."""
    src = shared_data / "rosbag2/derived_ubr1_calibration_poses_mcap"
    text = _draft(src, tmp_path / "d.yaml")
    doc = yaml.safe_load(text)
    (f,) = doc["fields"]
    assert f["unit"].startswith("TODO: rad (") and f["select"]["names"][0] == "elbow_flex_joint"  # no wheel
    assert "base_l_wheel_joint, base_r_wheel_joint, left_gripper_joint" in text
    assert "past an arm's 7 slots" in text and len(f["select"]["names"]) == 7
    _filled(
        tmp_path, text, [(r"robot name|profile id", "ubr1"), (r"instruction", "hold each calibration pose")]
    )


def test_lerobot_draft_converts(shared_data, tmp_path):
    src = shared_data / "lerobot/unitree_g1_inspire_v21_subset"
    text = _draft(src, tmp_path / "d.yaml")
    doc = yaml.safe_load(text)
    assert [c["stream"] for c in doc["cameras"]] == ["observation.images.cam_high"]
    assert "unitree_g1_inspire_v21.yaml is the template" in doc["description"]
    c = _filled(tmp_path, text, [(r"robot name|profile id", "g1"), (r"revision", "d1d3bb45f16a")])
    rows = _retained(c, tmp_path / "out")
    assert {r["episode_key"] for r in rows if r["status"] == "retained"} == {
        "episode_000029",
        "episode_000030",
    }


def test_a_lerobot_video_feature_without_files_is_not_offered_as_a_camera(shared_data, tmp_path):
    text = _draft(shared_data / "lerobot/reachy2_apple_storage_v30", tmp_path / "d.yaml")
    assert yaml.safe_load(text)["cameras"] == []
    assert "observation.image: a video feature with no files on disk" in text


def test_robosuite_hdf5_draft_is_its_template_and_converts_as_written(shared_data, tmp_path):
    src = shared_data / "hdf5/robosuite_v1_lift_panda/demo.hdf5"
    text = _draft(src, tmp_path / "d.yaml")
    assert "TODO:" not in text.split("\n", 2)[2]  # nothing left to answer
    doc = yaml.safe_load(text)
    assert doc["source"]["sha256"] and "revision" not in doc["source"]
    assert "robosuite_lift_panda.yaml" in doc["description"]
    rows = _retained(_filled(tmp_path, text, []), tmp_path / "out")
    assert [json.loads(r["findings"]) for r in rows if r["status"] == "retained"]


def _lift_replay_buffer(shared_data: Path, root: Path) -> Path:
    """robosuite Lift's Panda joints written as a diffusion_policy / UMI zarr replay buffer, split into two
    episodes: joint positions and velocities (rad, rad/s) and the next positions as joint targets."""
    import zarr

    with h5py.File(shared_data / "hdf5/robosuite_v1_lift_panda/demo.hdf5") as f:
        s = f["data/demo_1/states"][()]
    q, qd = s[:, 1:8], s[:, 17:24]
    g = zarr.open_group(str(root), mode="w")
    g.create_array("data/robot_joint", data=q[:-1])
    g.create_array("data/robot_joint_vel", data=qd[:-1])
    g.create_array("data/action", data=q[1:])
    g.create_array("meta/episode_ends", data=np.array([200, len(q) - 1], dtype=np.int64))
    return root


def test_zarr_replay_buffer_draft_converts_with_its_velocity_check(shared_data, tmp_path):
    src = _lift_replay_buffer(shared_data, tmp_path / "lift.zarr")
    text = _draft(src, tmp_path / "d.yaml")
    doc = yaml.safe_load(text)
    (q,) = [f for f in doc["fields"] if f["role"] == "state"]
    assert q["stream"] == "data/robot_joint" and q["velocity"]["stream"] == "data/robot_joint_vel"
    assert q["unit"].startswith("TODO: rad (")
    c = _filled(
        tmp_path,
        text,
        [(r"control rate", "20"), (r"robot name|profile id", "panda"), (r"instruction", "lift the cube")],
    )
    rows = _retained(c, tmp_path / "out")
    assert len(rows) == 2
    assert not [f for r in rows for f in json.loads(r["findings"]) if f["code"] == "t1_joint_velocity"]


@pytest.mark.slow
@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_the_draft_suggests_the_joint_unit_from_the_urdf_limits(shared_data, tmp_path, unit):
    """The Lift joints, written in radians or in degrees: the Panda URDF's limits fit only one."""
    import zarr

    with h5py.File(shared_data / "hdf5/robosuite_v1_lift_panda/demo.hdf5") as f:
        q = f["data/demo_1/states"][()][:, 1:8]
    g = zarr.open_group(str(tmp_path / "s.zarr"), mode="w")
    g.create_array("data/joint_pos", data=np.degrees(q) if unit == "deg" else q)
    g.create_array("meta/episode_ends", data=np.array([len(q)], dtype=np.int64))
    from dataengine.core.kinematics import resolve_urdf

    urdf = resolve_urdf("example-robot-data://panda_description/urdf/panda.urdf")
    text = _draft(tmp_path / "s.zarr", tmp_path / "d.yaml", "--urdf", str(urdf))
    doc = yaml.safe_load(text)
    (f,) = doc["fields"]
    assert f["unit"].startswith(f"TODO: {unit} (") and "URDF limits of 7 joint(s)" in f["unit"], f["unit"]
    assert "panda_joint1..panda_joint7 in URDF order" in f["unit"]
    assert doc["canonical_frame"] == "panda_link0" and doc["source"]["robot"]["urdf"].endswith("panda.urdf")


def test_a_lerobot_draft_finds_state_and_action_under_other_names_and_converts(tmp_path):
    """`state` and `actions` (and a wider `observation.qpos` beside them): the state as wide as the action
    is its pair, the other is named in a note."""
    q = handmade.joint_positions(300, 25.0)
    names = [f"j{i}" for i in range(6)]
    src = handmade.lerobot_v21(
        tmp_path / "ds",
        {
            "state": (q, names),
            "actions": (np.roll(q, -1, axis=0), names),
            "observation.qpos": (np.c_[q, np.zeros((300, 3))], [*names, "a", "b", "c"]),
        },
        [150, 150],
    )
    text = _draft(src, tmp_path / "d.yaml")
    doc = yaml.safe_load(text)
    assert {f["stream"]: f["role"] for f in doc["fields"]} == {"state": "state", "actions": "action"}
    assert "observation.qpos (float32 [9]): named like a state, as is state, which the draft maps" in text
    c = _filled(tmp_path, text, [(r"robot name|profile id", "arm"), (r"revision", "v1")])
    rows = _retained(c, tmp_path / "out")
    assert [r["status"] for r in rows] == ["retained", "retained"], [r["reason"] for r in rows]


def test_a_commands_only_bag_is_drafted_with_its_commands_as_the_state_and_converts(shared_data, tmp_path):
    """The WidowX 250 puppet bag holds only the republished joint and gripper commands, in vendor message
    types: the draft maps the 5 arm values (rad by the URDF's limits, in URDF order) and the gripper's finger
    separation as the state, action from the next state, and says why."""
    urdf = shared_data / "urdf/interbotix_xsarm/wx250_DERIVED.urdf"
    text = _draft(
        shared_data / "rosbag1/interbotix_xsarm/duck_dunk.bag", tmp_path / "d.yaml", "--urdf", str(urdf)
    )
    doc = yaml.safe_load(text)
    assert "the commands are mapped as the state, with control.action_source: next_state" in text
    assert doc["control"]["action_source"] == "next_state"
    arm, grip = doc["fields"]
    assert (arm["stream"], arm["path"], arm["role"], arm["timestamp"]) == (
        "/wx250/commands/joint_group",
        "cmd",
        "state",
        "receive",
    )
    assert arm["unit"].startswith("TODO: rad (") and "waist..wrist_rotate in URDF order" in arm["unit"]
    assert (grip["kind"], grip["stream"], grip["role"]) == (
        "gripper",
        "/wx250/commands/joint_single",
        "state",
    )
    assert doc["source"]["control_hz"].startswith("TODO: 50 (the commands rate on the receive clock")
    c = _filled(tmp_path, text, [(r"robot name|profile id", "wx250"), (r"instruction", "dunk the duck")])
    (row,) = _retained(c, tmp_path / "out")
    assert row["retained_stop"] - row["retained_start"] > 500
