"""`dataengine audit` on real and synthetic sources, and contract drafts that pass once filled in."""

import json
import subprocess
import sys
from pathlib import Path

import drafts
import handmade
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from dataengine.audit import AuditError, audit_source, detect_format, draft_contract, draft_yaml
from dataengine.contract import check_contract_file
from dataengine.passes.plan import plan
from dataengine.synth import SynthConfig, write_synthetic


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def synth_mcap(tmp_path_factory):
    d = tmp_path_factory.mktemp("audit") / "s"
    write_synthetic(d, SynthConfig(fmt="ros2-mcap", episodes=1, seed=5))
    return d / "source" / "episode_000"


@pytest.mark.slow
def test_audit_husky_bag(shared_data):
    bag = shared_data / "rosbag1/robot_localization_husky/test1.bag"
    r = _cli("audit", str(bag), "--json")
    assert r.returncode == 0, r.stderr
    (a,) = json.loads(r.stdout)
    s = {x["name"]: x for x in a["streams"]}
    assert a["format"] == "ros1" and a["messages"] == 16806
    assert s["/imu/data"]["count"] == 11865 and s["/imu/data"]["rate_hz"] == pytest.approx(30, rel=0.02)
    assert s["/husky_velocity_controller/odom"]["rate_hz"] == pytest.approx(10, rel=0.05)
    assert s["/fix"]["type"] == "sensor_msgs/msg/NavSatFix"
    assert s["/imu/data"]["span_s"] == pytest.approx(395.3, abs=0.5)
    assert s["/imu/data"]["dt_p5_s"] <= s["/imu/data"]["dt_p95_s"]
    table = _cli("audit", str(bag))
    assert (
        table.returncode == 0
        and "/husky_velocity_controller/odom" in table.stdout
        and "11865" in table.stdout
    )


def test_audit_so101_v3(shared_data):
    a = audit_source(shared_data / "lerobot/so101_v30")
    assert a["format"] == "lerobot" and a["codebase_version"] == "v3.0" and a["fps"] == 30
    assert a["episodes"] == 6 and a["lengths"] == [383, 386, 379, 382, 90, 162] and a["rows_on_disk"] == 1782
    feats = {f["name"]: f for f in a["streams"]}
    assert feats["observation.images.wrist"]["type"] == "video"
    assert feats["observation.images.wrist"]["info"]["video.codec"] == "av1"
    assert (
        feats["observation.state"]["shape"] == [6]
        and a["tasks"] == ["pick and place"]
        and a["problems"] == []
    )
    doc, notes = draft_contract(a, shared_data)
    assert doc["source"]["control_hz"] == 30.0 and doc["cameras"][0]["view"] == "primary"


def test_audit_synthetic_mcap(synth_mcap):
    a = audit_source(synth_mcap)
    s = {x["name"]: x for x in a["streams"]}
    assert a["format"] == "ros2-mcap"
    assert s["/left_arm/joint_states"]["joint_names"] == [f"left_joint{i}" for i in range(1, 7)] + [
        "left_gripper"
    ]
    assert s["/left_arm/joint_states"]["rate_hz"] == pytest.approx(100, rel=0.02)
    assert s["/odom"]["rate_hz"] == pytest.approx(50, rel=0.02)
    cam = s["/cam_primary/image/compressed"]
    assert cam["resolution"] == [160, 120] and cam["encoding"] == "jpeg"
    assert cam["rate_hz"] == pytest.approx(15, rel=0.05)
    assert s["/cmd_vel"]["has_header"] is False and s["/odom"]["has_header"] is True
    assert a["duration_s"] == pytest.approx(10, abs=0.05)


def _fill(text: str) -> str:
    """Answer what only the engineer who knows this robot can; take the draft's suggestion for the rest."""
    views = iter(["primary", "wrist_left", "wrist_right"])
    return drafts.fill(
        text,
        [
            (r"control rate in Hz|header clock", "25"),
            (r"robot name|profile id", "synth"),
            (r"^m \(REP 103\) \| mm", "mm"),  # poses: the synthetic flanges are in mm
            (r"^differential \| omni", "omni"),
            (r"^primary \| wrist_left", lambda: next(views)),
        ],
    )


def test_draft_contract_reports_only_todos_then_passes(synth_mcap, tmp_path):
    draft = tmp_path / "draft.yaml"
    r = _cli("audit", str(synth_mcap), "--draft-contract", str(draft))
    assert r.returncode == 0, r.stderr
    issues = check_contract_file(draft)
    assert issues and all(i.message.startswith("unresolved TODO") for i in issues)
    text = draft.read_text()
    assert len(issues) == text.count("TODO:") - text.count("# Fill every `TODO:`")
    filled = _fill(text)
    assert "TODO:" not in filled.split("\n", 2)[2]
    p = tmp_path / "filled.yaml"
    p.write_text(filled)
    assert check_contract_file(p) == []
    doc = yaml.safe_load(filled)
    kinds = sorted(f["kind"] for f in doc["fields"])
    assert kinds.count("joints") == 4 and kinds.count("pose") == 2 and "base_pose" in kinds
    assert doc["language"] == {"source": "stream", "stream": "/task/instruction"}
    assert {f["target"] for f in doc["fields"] if f["kind"] == "joints"} == {"left.joints", "right.joints"}
    # the synthetic joints are recorded in degrees: the draft's suggestion, read off their ranges
    assert {f["unit"] for f in doc["fields"] if f["kind"] == "joints"} == {"deg"}
    plan(p, tmp_path / "out", workers=1)
    rows = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["retained"], [r["reason"] for r in rows]


def test_draft_of_a_lerobot_dataset_passes_once_filled(shared_data, tmp_path):
    a = audit_source(shared_data / "lerobot/so101_v30")
    doc, notes = draft_contract(a, tmp_path)
    text = draft_yaml(doc, notes)
    p = tmp_path / "so101.yaml"
    p.write_text(text)
    assert all(i.message.startswith("unresolved TODO") for i in check_contract_file(p))
    doc["source"]["revision"] = "4af86b6480a2"
    doc["source"]["robot"] = {"name": "so101", "embodiment": "so101_follower"}
    doc["control"]["supervision"] = "joint"
    for f in doc["fields"]:
        f["unit"], f["target"] = "rad", "right.joints"
        if f["role"] == "action":
            f["action"]["type"] = "joint_target"
    p.write_text(draft_yaml(doc, []))
    assert check_contract_file(p) == []


def test_audit_errors_are_one_line(tmp_path):
    with pytest.raises(AuditError, match="unknown source format"):
        detect_format(tmp_path)
    r = _cli("audit", str(tmp_path / "nope.bag"))
    assert r.returncode == 2 and "no such file" in r.stderr and "Traceback" not in r.stderr
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 50)
    r = _cli("audit", str(bad))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and str(bad) in r.stderr


def _clipped_joints(n: int, bound: float = 100.0) -> np.ndarray:
    """(n, 6) joints in LeRobot's normalised -100..100 that reach their stops: 130 sin clipped to the bound,
    so each column sits at exactly -100 and 100 on about a third of its rows."""
    t = np.arange(n)[:, None] / 25.0
    return np.clip(130 * np.sin(2 * np.pi * 0.25 * t + np.arange(6)[None, :]), -bound, bound)


def test_a_joint_clipping_at_a_round_bound_is_called_normalised_not_degrees(tmp_path):
    """-100..100 reaches past 2 pi, so its size alone says degrees; the clip at exactly +-100 says
    normalised units, in the audit's value ranges and in the draft's unit TODO. Degrees that never clip
    (+-90 peaks) still get `deg`."""
    names = [f"joint{i}" for i in range(6)]
    for name, q in (
        ("clipped", _clipped_joints(400)),
        ("degrees", 90 * np.sin(np.arange(400) / 20)[:, None] * np.ones(6)),
    ):
        handmade.lerobot_v21(
            tmp_path / name, {"observation.state": (q, names), "action": (q, names)}, [200, 200]
        )
    r = _cli("audit", str(tmp_path / "clipped"), "--draft-contract", str(tmp_path / "d.yaml"))
    assert r.returncode == 0, r.stderr
    assert "joint0 saturates at exactly -100 and 100 on" in r.stdout and "normalised units" in r.stdout, (
        r.stdout
    )
    doc = yaml.safe_load((tmp_path / "d.yaml").read_text())
    units = {f["role"]: f["unit"] for f in doc["fields"]}
    assert set(units) == {"state", "action"}
    for u in units.values():
        assert drafts.first_alternative(u[len("TODO: ") :]) == "normalised" and "calibration" in u, u
    r = _cli("audit", str(tmp_path / "degrees"), "--draft-contract", str(tmp_path / "d2.yaml"))
    assert r.returncode == 0 and "saturates" not in r.stdout, r.stdout
    assert all(
        f["unit"].startswith("TODO: deg (")
        for f in yaml.safe_load((tmp_path / "d2.yaml").read_text())["fields"]
    )


def test_one_clipping_column_among_joints_is_named_and_the_others_decide_the_unit(tmp_path):
    """Five joints in degrees and a gripper at 0..1 in the last column: the unit is the joints' (the 0..1
    column leaves their typical reach alone) and the hint names the gripper column to map by hand."""
    t = np.arange(400)[:, None] / 25.0
    q = np.c_[90 * np.sin(t + np.arange(5)[None, :]), np.clip(2 * np.sin(t), 0, 1)]
    names = [*(f"joint{i}" for i in range(5)), "gripper"]
    handmade.lerobot_v21(tmp_path / "ds", {"observation.state": (q, names)}, [400])
    doc, _ = draft_contract(audit_source(tmp_path / "ds"), tmp_path)
    (f,) = doc["fields"]
    assert f["unit"].startswith("TODO: deg (the typical joint reaches 90"), f["unit"]
    assert "gripper saturates at exactly 1 on" in f["unit"] and "map it by hand" in f["unit"], f["unit"]


def test_every_header_stamp_0_is_said_and_the_draft_takes_the_receive_clock(tmp_path):
    handmade.joint_state_bag(tmp_path / "zero.bag", zero_stamps=True)
    a = audit_source(tmp_path / "zero.bag")
    assert "every header stamp of /arm/joint_states is 0: use `timestamp: receive`" in " ".join(a["notes"])
    (s,) = a["streams"]
    assert s.get("header_rate_hz") is None and s["rate_hz"] == pytest.approx(100, rel=0.01)
    doc, notes = draft_contract(a, tmp_path)
    assert (
        doc["source"]["control_hz"]
        == "TODO: 100 (the joint states rate on the receive clock; every header stamp is 0)"
    )
    (f,) = doc["fields"]
    assert f["timestamp"] == "receive"
    p = tmp_path / "c.yaml"
    p.write_text(
        drafts.fill(draft_yaml(doc, notes), [(r"robot name|profile id", "arm"), (r"instruction", "wave")])
    )
    assert check_contract_file(p) == []
    plan(p, tmp_path / "out", workers=1)
    (row,) = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    assert row["status"] == "retained" and row["source_frames"] > 300, row["reason"]
    # a bag whose stamps are set keeps the header clock
    handmade.joint_state_bag(tmp_path / "set.bag")
    doc, _ = draft_contract(audit_source(tmp_path / "set.bag"), tmp_path)
    assert "header clock" in doc["source"]["control_hz"] and "timestamp" not in doc["fields"][0]


def test_a_folder_of_recordings_whose_layouts_differ_names_the_ones_that_differ(tmp_path):
    """a.bag carries /arm/joint_states as Float64MultiArray, b.bag and c.bag as JointState: the two stand
    for the folder (the majority, though a.bag is listed first) and the audit and the draft name a.bag."""
    rec = tmp_path / "rec"
    rec.mkdir()
    handmade.float_array_bag(rec / "a.bag")
    for name in ("b.bag", "c.bag"):
        handmade.joint_state_bag(rec / name, n=100)
    (rec / "d.bag").write_bytes((rec / "c.bag").read_bytes()[:3000])  # damaged: its own line, no failure
    r = _cli("audit", str(rec), "--draft-contract", str(tmp_path / "d.yaml"))
    assert r.returncode == 0, r.stderr
    assert "4 recordings in 3 layouts; b.bag stands for the 2 of its layout" in r.stdout, r.stdout
    says = (
        "1 of 4 recordings has another layout than b.bag: a.bag (/arm/joint_states is "
        "std_msgs/msg/Float64MultiArray, not sensor_msgs/msg/JointState)"
    )
    assert says in r.stdout and says in (tmp_path / "d.yaml").read_text()
    assert "1 of 4 recordings cannot be read: d.bag (cannot open bag: " in r.stdout
    doc = yaml.safe_load((tmp_path / "d.yaml").read_text())
    assert doc["fields"][0]["select"]["names"] == handmade.JOINTS  # drafted from b.bag
    a = audit_source(rec)
    groups = [[Path(f).name for f in lay["files"]] for lay in a["layouts"]]
    assert groups == [["b.bag", "c.bag"], ["a.bag"], ["d.bag"]]
    # one layout: nothing to say
    (rec / "a.bag").unlink()
    (rec / "d.bag").unlink()
    r = _cli("audit", str(rec))
    assert (
        "2 recordings in one layout; b.bag stands for them all" in r.stdout
        and "another layout" not in r.stdout
    )
