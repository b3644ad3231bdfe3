"""Semantic guardrails: a plausible one-line contract mistake on a real fixture must be rejected or flagged
with a message naming the likely mistake, never converted into valid-looking wrong data. The same
detectors find nothing on the correct contracts and on synthetic sources with known ground truth.

Base cases use the Husky bag (wheel odometry: pose and twist of one robot), joint cases robosuite Lift."""

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dataengine.base.paths import contracts_dir
from dataengine.passes.plan import plan

GUARDRAILS = {
    "t1_twist_pose",
    "t1_joint_velocity",
    "t1_spike",
    "t1_action_frozen",
    "t1_action_lag",
    "t1_base_not_planar",
    "t1_joint_limits",
    "t1_implausible",
    "t1_zero_slot",
    "t1_zero_filled",
    "t1_action_range",
    "t1_joint_unit",
    "t1_joint_target_swap",
    "t1_delta_action",
    "t1_delta_direction",
    "t1_gripper_direction",
    "t0_shared_column",
    "t1_saturated",
}


def _contract(name: str, tmp: Path, old: str | None = None, new: str | None = None) -> Path:
    """The shipped contract, its source paths made absolute, with `old` replaced by `new` once."""
    text = (contracts_dir() / f"{name}.yaml").read_text()
    text = text.replace("../../shared/data", str((contracts_dir() / "../../shared/data").resolve()))
    if old is not None:
        assert text.count(old) >= 1, f"{old!r} not in {name}"
        text = text.replace(old, new, 1)
    f = tmp / f"{name}.yaml"
    f.write_text(text)
    return f


def _plan(contract: Path, out: Path) -> list[dict]:
    plan(contract, out, workers=1)
    return pq.read_table(out / "meta" / "manifest.parquet").to_pylist()


def _findings(row: dict, codes=GUARDRAILS) -> list[dict]:
    return [f for f in json.loads(row["findings"]) if f["code"] in codes]


def _why(row: dict) -> str:
    from dataengine.passes.decisions import why

    return why(row)


@pytest.fixture(scope="module")
def husky_clean(shared_data, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("husky")
    return _plan(_contract("husky_base_odometry", tmp), tmp / "out")


@pytest.fixture(scope="module")
def lift_clean(shared_data, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lift")
    return _plan(_contract("robosuite_lift_panda", tmp), tmp / "out")


def test_clean_real_fixtures_gain_no_guardrail_finding(husky_clean, lift_clean):
    for rows in (husky_clean, lift_clean):
        assert rows and all(r["status"] == "retained" for r in rows), [r["reason"] for r in rows]
        assert [f for r in rows for f in _findings(r)] == []


def test_base_position_in_mm_instead_of_m_is_rejected_naming_the_unit(shared_data, tmp_path):
    c = _contract(
        "husky_base_odometry",
        tmp_path,
        "position: {path: pose.pose.position, unit: m}",
        "position: {path: pose.pose.position, unit: mm}",
    )
    (row,) = _plan(c, tmp_path / "out")
    assert row["status"] == "rejected"
    (f,) = _findings(row, {"t1_twist_pose"})
    assert "position.unit" in f["message"] and "linear.unit" in f["message"], f["message"]
    assert f["value"] == pytest.approx(1e-3, rel=0.2)  # pose path / integrated twist
    assert row["reason"] == "t1_twist_pose" and "position.unit" in _why(row)  # what `plan` prints


def test_base_angular_velocity_in_deg_s_instead_of_rad_s_is_rejected(shared_data, tmp_path):
    c = _contract("husky_base_odometry", tmp_path, "unit: rad/s", "unit: deg/s")
    (row,) = _plan(c, tmp_path / "out")
    assert row["status"] == "rejected"
    (f,) = _findings(row, {"t1_twist_pose"})
    assert row["reason"] == "t1_twist_pose"
    assert (
        "angular.unit" in f["message"] and "heading" in f["message"] and "degrees and radians" in f["message"]
    )
    assert f["value"] == pytest.approx(57.3, rel=0.2)  # yaw turned / integrated wz


def test_quaternion_order_wxyz_on_an_xyzw_source_is_not_planar(shared_data, tmp_path):
    c = _contract("husky_base_odometry", tmp_path, "order: xyzw", "order: wxyz")
    (row,) = _plan(c, tmp_path / "out")
    assert row["status"] == "rejected"
    (f,) = _findings(row, {"t1_base_not_planar"})
    assert row["reason"] == "t1_base_not_planar"
    assert "order" in f["message"] and "differential" in f["message"], f["message"]
    assert f["value"] > 1.0  # tilt in rad: a rotation about a horizontal axis


def test_off_by_one_joint_index_is_outside_the_urdf_limits(shared_data, tmp_path):
    c = _contract(
        "robosuite_lift_panda",
        tmp_path,
        "select: {indices: [1, 2, 3, 4, 5, 6, 7]}",
        "select: {indices: [0, 1, 2, 3, 4, 5, 6]}",
    )
    (row,) = _plan(c, tmp_path / "out")
    (f,) = _findings(row, {"t1_joint_limits"})
    assert "panda_joint1" in f["message"] and "select" in f["message"], f["message"]
    assert f["value"] > 2.8973  # the time column, growing past the limit
    # what is retained is within the limits (the validator would fail anything else)
    if row["status"] == "retained":
        bad = {tuple(i) for i in f["intervals"]}
        assert all(b <= row["retained_start"] or a >= row["retained_stop"] for a, b in bad)


LIFT_QVEL = 'velocity: {path: "", indices: [17, 18, 19, 20, 21, 22, 23], unit: rad/s}'


def test_joint_velocity_in_deg_s_for_rad_s_is_rejected_against_the_positions(shared_data, tmp_path):
    """robosuite records qvel beside qpos: declared in deg/s, the velocities integrate to 1/57 of the travel."""
    c = _contract("robosuite_lift_panda", tmp_path, LIFT_QVEL, LIFT_QVEL.replace("rad/s", "deg/s"))
    (row,) = _plan(c, tmp_path / "out")
    assert row["status"] == "rejected" and row["reason"] == "t1_joint_velocity", _why(row)
    (f,) = _findings(row, {"t1_joint_velocity"})
    assert f["value"] == pytest.approx(57.3, rel=0.1)  # position travel / integrated velocity
    assert "degrees and radians" in f["message"] and "velocity.unit" in f["message"], f["message"]


def test_velocity_indices_off_by_one_disagree_with_the_positions(shared_data, tmp_path):
    """Shifted by one column, the first joint's rate is read from the cube's orientation."""
    c = _contract(
        "robosuite_lift_panda",
        tmp_path,
        LIFT_QVEL,
        LIFT_QVEL.replace("[17, 18, 19, 20, 21, 22, 23]", "[16, 17, 18, 19, 20, 21, 22]"),
    )
    (row,) = _plan(c, tmp_path / "out")
    (f,) = _findings(row, {"t1_joint_velocity"})
    assert "velocity.indices" in f["message"] and f["intervals"], f["message"]


def test_a_velocity_unit_of_the_wrong_dimension_is_a_contract_error(shared_data, tmp_path):
    from dataengine.contract import check_contract_file

    c = _contract("robosuite_lift_panda", tmp_path, LIFT_QVEL, LIFT_QVEL.replace("rad/s", "m/s"))
    (issue,) = check_contract_file(c)
    assert issue.field.endswith("velocity.unit") and "m/s" in issue.message, str(issue)
    assert issue.line is not None  # where to fix it


def test_radians_declared_for_degree_joints_are_outside_the_limits(tmp_path):
    """The synthetic arm records degrees; `unit: rad` makes every moving joint 57x too far."""
    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(
        tmp_path / "src", SynthConfig(fmt="hdf5", episodes=1, seed=5, duration_s=8.0, width=32, height=24)
    )
    c = tmp_path / "src" / "contract.yaml"
    c.write_text(
        c.read_text().replace("unit: deg\n  target: left.joints", "unit: rad\n  target: left.joints", 1)
    )
    (row,) = _plan(c, tmp_path / "out")
    assert row["status"] == "rejected"
    (f,) = _findings(row, {"t1_joint_limits"})
    assert "left_joint" in f["message"] and "unit" in f["message"], f["message"]


G1_LEFT_Q = "unit: rad, target: left.joints"
G1_RIGHT_Q = "unit: rad, target: right.joints"


def _g1(tmp: Path, *edits: tuple[str, str]) -> Path:
    tmp.mkdir(parents=True, exist_ok=True)
    c = _contract("unitree_g1_inspire_v21", tmp)
    text = c.read_text()
    for old, new in edits:
        assert text.count(old) >= 1, old
        text = text.replace(old, new)
    c.write_text(text)
    return c


def _g1_rows(contract: Path, out: Path) -> list[dict]:
    """The subset's two episodes with data (the other 98 are listed in its metadata only)."""
    rows = [r for r in _plan(contract, out) if r["reason"] != "t0_unreadable"]
    assert len(rows) == 2, [r["reason"] for r in rows]
    return rows


def test_arm_joints_declared_deg_that_are_radians_are_rejected(shared_data, tmp_path):
    """G1 records radians. `unit: deg` on both arms divides them by 57.3: inside every URDF limit, no
    velocity stream to disagree with, so only the values' reach gives it away (all 7 joints within 2 pi of
    zero). The right arm does the task; the left one, held still (it moves 0.02-0.05 rad), is not judged:
    a degree arm resting at its zero pose looks the same."""
    clean = _g1_rows(_g1(tmp_path / "clean"), tmp_path / "clean" / "out")
    assert all(r["status"] == "retained" for r in clean) and [f for r in clean for f in _findings(r)] == []
    wrong = _g1(
        tmp_path / "deg",
        (G1_LEFT_Q, G1_LEFT_Q.replace("rad", "deg")),
        (G1_RIGHT_Q, G1_RIGHT_Q.replace("rad", "deg")),
    )
    for row in _g1_rows(wrong, tmp_path / "deg" / "out"):
        assert row["status"] == "rejected" and row["reason"] == "t1_joint_unit"
        fs = _findings(row, {"t1_joint_unit"})  # the state and the targets, both declared deg
        assert sorted(f["message"].split()[0] for f in fs) == ["right_q", "right_q_cmd"], fs
        assert "57.3" in fs[0]["message"] and "right_q's unit" in fs[0]["message"], fs[0]["message"]
        assert 0.5 < fs[0]["value"] <= 2 * np.pi  # the recorded numbers' reach: radians of a moving arm
    # a contract that means it (an arm that never leaves its zero pose by 6 degrees) turns the check off
    off = _g1(
        tmp_path / "off",
        (G1_RIGHT_Q, G1_RIGHT_Q.replace("rad", "deg")),
        ("fields:\n", "tiers: {degree_joints_min_reach: 0}\nfields:\n"),
    )
    assert all(r["status"] == "retained" for r in _g1_rows(off, tmp_path / "off" / "out"))


G1_LEFT_CMD = "select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action"
G1_RIGHT_CMD = "select: {indices: [7, 8, 9, 10, 11, 12, 13]}, action"


@pytest.mark.parametrize(
    "edits, says",
    [
        (  # two of the right arm's target columns in the other order
            [(G1_RIGHT_CMD, G1_RIGHT_CMD.replace("7, 8,", "8, 7,"))],
            "right_q_cmd's target for right.joints.0 follows right.joints.1 (right_q)",
        ),
        (  # the arms' target blocks swapped
            [(G1_LEFT_CMD, "LEFT"), (G1_RIGHT_CMD, G1_LEFT_CMD), ("LEFT", G1_RIGHT_CMD)],
            "check the select of left_q_cmd and right_q_cmd",
        ),
    ],
)
def test_joint_targets_read_from_another_joints_columns_are_rejected(shared_data, tmp_path, edits, says):
    """Every target is in range and moves like a joint, only not like its own: each one that tracks
    another joint's state at least twice as closely (G1's own: within 0.01-0.02 rad) names the select.
    The left arm barely moves (0.02-0.03 rad), so a swap inside it cannot be told; across the arms it can."""
    for row in _g1_rows(_g1(tmp_path, *edits), tmp_path / "out"):
        assert row["status"] == "rejected" and row["reason"] == "t1_joint_target_swap", _why(row)
        (f,) = _findings(row, {"t1_joint_target_swap"})
        assert says in f["message"] and f["value"] < 0.1, f["message"]


def test_a_select_shifted_into_another_fields_indices_is_a_contract_error(shared_data, tmp_path):
    from dataengine.contract import check_contract_file

    hand_cmd = "select: {indices: [14, 15, 16, 17, 18, 19]}, action"
    c = _g1(tmp_path, (hand_cmd, hand_cmd.replace("14, 15, 16, 17, 18, 19", "13, 14, 15, 16, 17, 18")))
    (issue,) = check_contract_file(c)
    assert issue.field == "fields[6].select" and issue.line is not None, str(issue)
    assert "action[13] is also read by 'right_q_cmd'" in issue.message, issue.message


def test_indices_shifted_onto_a_named_joint_reject_every_episode(shared_data, tmp_path):
    """Names meet indices only in the data (the dataset's feature names): Tier 0, before any value."""
    hand = 'unit: "1", target: left.hand,\n     select: {indices: [14, 15, 16, 17, 18, 19]}}'  # the state's, not the action's
    c = _g1(tmp_path, (hand, hand.replace("14, 15, 16, 17, 18, 19", "13, 14, 15, 16, 17, 18")))
    for row in _g1_rows(c, tmp_path / "out"):
        assert row["status"] == "rejected" and row["reason"] == "t0_shared_column", row["reason"]
        assert "left_hand and right_q (state) both read column 13 of observation.state" in _why(row), _why(
            row
        )


BRIDGE_STATE = (
    "position: {unit: m, indices: [0, 1, 2]}\n"
    "    orientation: {rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}, indices: [3, 4, 5]}\n"
    "    frame: {parent: base_link}\n  - {name: grip,"
)


@pytest.mark.parametrize(
    "old, new, factor, part",
    [
        ("unit: m,", "unit: mm,", "1000: mm and m", "position"),
        ("unit: rad}", "unit: deg}", "57.3", "orientation"),
    ],
)
def test_a_state_pose_unit_off_against_its_delta_actions_is_rejected(
    shared_data, tmp_path, old, new, factor, part
):
    """BridgeData's state pose is valid in any unit: mm makes the TCP 1000x slower, deg a 57x smaller rotation.
    Its delta actions, in m and rad, are what give it away (the clean contract: 0.9-1.1x)."""
    clean = _plan(_contract("bridge_widowx_rlds", tmp_path), tmp_path / "clean")
    assert [f for r in clean for f in _findings(r)] == [] and all(r["status"] == "retained" for r in clean)
    rows = _plan(
        _contract("bridge_widowx_rlds", tmp_path, BRIDGE_STATE, BRIDGE_STATE.replace(old, new)),
        tmp_path / "o",
    )
    assert len(rows) == 25 and {r["reason"] for r in rows} == {"t1_delta_action"}
    f = _findings(rows[0], {"t1_delta_action"})[0]
    assert factor in f["message"] and f"the {part} unit" in f["message"], f["message"]
    assert f["message"].startswith("eef ") and "eef_cmd" in f["message"], f["message"]


BRIDGE_CMD = (
    "position: {unit: m, indices: [0, 1, 2]}\n"
    "    orientation: {rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}, indices: [3, 4, 5]}\n"
    "    frame: {parent: base_link}\n    action:"
)


@pytest.mark.parametrize(
    "block, old, new, part",
    [
        (BRIDGE_STATE, "sequence: xyz", "sequence: zyx", "orientation"),  # the state's Euler sequence
        (BRIDGE_CMD, "indices: [0, 1, 2]", "indices: [1, 0, 2]", "position"),  # the command's x and y
    ],
)
def test_a_pose_read_in_the_wrong_directions_is_refused(shared_data, tmp_path, block, old, new, part):
    """Steps of the right size pointing elsewhere: a sum of sizes cannot see them, only their directions
    against the state's can (the clean contract: 0.71-0.97 in every episode). An episode whose steps happen
    to agree is not rejected, but the share that is refuses the plan."""
    c = _contract("bridge_widowx_rlds", tmp_path, block, block.replace(old, new, 1))
    rows = _plan(c, tmp_path / "o")
    rejected = [r for r in rows if r["status"] == "rejected"]
    assert len(rejected) >= 8 and {r["reason"] for r in rejected} == {"t1_delta_direction"}, rows
    f = _findings(rejected[0], {"t1_delta_direction"})[0]
    assert f["value"] < 0.3 and f"check the {part} of both" in f["message"], f["message"]
    assert f["message"].startswith("eef ") and "eef_cmd" in f["message"], f["message"]
    summary = json.loads((tmp_path / "o" / "meta" / "plan_summary.json").read_text())
    assert "t1_delta_direction x" in summary["contract_doubt"], summary["contract_doubt"]


def test_robosuite_rotation_commands_turn_the_tcp_the_other_way(shared_data, tmp_path, lift_clean):
    """The shipped contract reads robosuite's axis-angle commands with scale -0.5 because the demo's TCP
    turns about minus each commanded axis; read as +0.5 (the controller's nominal range), every target
    would turn away from where the arm goes, and the demo is rejected for it."""
    (clean,) = lift_clean
    assert clean["status"] == "retained" and _findings(clean) == []
    scaled = "indices: [3, 4, 5], scale: -0.5}"
    (row,) = _plan(
        _contract("robosuite_lift_panda", tmp_path, scaled, scaled.replace("-0.5", "0.5")), tmp_path / "o"
    )
    assert row["status"] == "rejected" and row["reason"] == "t1_delta_direction", _why(row)
    (f,) = _findings(row, {"t1_delta_direction"})
    assert f["value"] < -0.9 and "check the orientation of both" in f["message"], f["message"]


def test_a_gripper_command_with_closed_and_open_swapped_is_rejected(shared_data, tmp_path):
    """Swapped, grip_cmd still normalises into [0, 1]: only its disagreement with the state shows it. An
    episode whose gripper never opens and closes cannot tell, and is judged by the others."""
    cmd = 'unit: "1", closed: 0.0, open: 1.0, target: right.gripper, action'
    rows = _plan(
        _contract(
            "bridge_widowx_rlds",
            tmp_path,
            cmd,
            cmd.replace("closed: 0.0, open: 1.0", "closed: 1.0, open: 0.0"),
        ),
        tmp_path / "o",
    )
    rejected = [r for r in rows if r["reason"] == "t1_gripper_direction"]
    assert len(rejected) >= 10 and {r["reason"] for r in rows} <= {"t1_gripper_direction", None}, rows
    f = _findings(rejected[0], {"t1_gripper_direction"})[0]
    assert f["value"] < -0.5 and "grip and grip_cmd move opposite ways" in f["message"], f["message"]


@pytest.mark.slow
def test_a_contract_mistake_on_many_episodes_writes_none_of_the_rest(shared_data, tmp_path):
    """The swapped gripper command rejects 17 of 25 episodes; the 8 it cannot judge are swapped too, so
    neither `convert` nor `write` writes them, and the contract's `tiers:` is the one way to insist."""
    cmd = 'unit: "1", closed: 0.0, open: 1.0, target: right.gripper, action'
    c = _contract(
        "bridge_widowx_rlds", tmp_path, cmd, cmd.replace("closed: 0.0, open: 1.0", "closed: 1.0, open: 0.0")
    )
    out = tmp_path / "out"
    r = _cli("convert", str(c), "-o", str(out))
    assert r.returncode == 1, r.stdout + r.stderr
    msg = " ".join(r.stderr.split())
    assert "rejected for a contract mistake (t1_gripper_direction x" in msg and "grip_cmd" in msg, msg
    assert "tiers.contract_mistake_max_share: 1" in msg, msg
    assert not (out / "data").exists() and not (out / "videos").exists()
    assert len(pq.read_table(out / "meta" / "manifest.parquet")) == 25  # every decision recorded
    w = _cli("write", str(out))
    assert w.returncode == 1 and "contract mistake" in w.stderr and not (out / "data").exists(), w.stderr
    c.write_text(c.read_text().replace("tiers:\n", "tiers:\n  contract_mistake_max_share: 1\n", 1))
    assert _cli("convert", str(c), "-o", str(out)).returncode == 0 and (out / "data").exists()


def test_contract_doubt_counts_only_judged_episodes():
    from dataengine.contract.thresholds import TierThresholds
    from dataengine.episode.tiers import contract_doubt

    th = TierThresholds()

    def doubt(retained, **by):
        return contract_doubt({"retained": retained, "rejected_by_reason": by}, th)

    assert doubt(999, t1_twist_pose=1) is None  # one wheel slip in a thousand episodes
    assert doubt(95, t1_twist_pose=5) is None and doubt(94, t1_twist_pose=6) is not None  # 5 % of judged
    assert doubt(8, t1_gripper_direction=17).startswith("17 of 25 judged episodes")
    assert doubt(8, t3_stationary=17, t0_unreadable=90) is None  # episodes' own faults, not the contract's
    assert doubt(0, t1_joint_unit=2) is None  # nothing retained: refused as such, with every reason


@pytest.mark.slow
def test_synthetic_sources_gain_no_guardrail_finding(tmp_path):
    from dataengine.synth import SynthConfig, write_synthetic

    for fmt in ("ros2-mcap", "hdf5"):
        write_synthetic(
            tmp_path / fmt, SynthConfig(fmt=fmt, episodes=3, seed=5, duration_s=8.0, width=32, height=24)
        )
        rows = _plan(tmp_path / fmt / "contract.yaml", tmp_path / f"{fmt}-out")
        assert [f for r in rows for f in _findings(r)] == [], fmt
        assert all(r["status"] == "retained" for r in rows), [r["reason"] for r in rows]


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


@pytest.mark.slow
def test_an_all_rejected_run_exits_1_but_records_every_decision(shared_data, tmp_path):
    c = _contract("husky_base_odometry", tmp_path, "order: xyzw", "order: wxyz")
    out = tmp_path / "out"
    r = _cli("convert", str(c), "-o", str(out), "--workers", "1")
    assert r.returncode == 1, r.stdout + r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "no episode retained" in line and "t1_base_not_planar" in line and "--allow-empty" in line, line
    assert pq.read_table(out / "meta" / "manifest.parquet").num_rows == 1  # the decision is recorded
    assert not (out / "data").exists() and not (out / "meta" / "info.json").exists()  # nothing else written
    r = _cli("write", str(out))
    assert r.returncode == 1 and "no episode retained" in r.stderr, r.stderr
    r = _cli("convert", str(c), "-o", str(out), "--workers", "1", "--allow-empty")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "meta" / "info.json").read_text())["total_episodes"] == 0
    # and the validator does not call an empty dataset valid unless told to
    v = _validate(out)
    assert v.returncode == 1 and "dataset.empty" in v.stdout, v.stdout
    v = _validate(out, "--allow-empty")
    assert v.returncode == 0, v.stdout
    # inspecting it says that nothing was retained, and why
    r = _cli("view", str(out), "--save", str(tmp_path / "x.rrd"))
    assert r.returncode == 2 and "nothing was retained (1 rejected: t1_base_not_planar x1" in r.stderr, (
        r.stderr
    )


def _validate(*args):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "validator.cli", *map(str, args)], capture_output=True, text=True
    )


def test_a_declared_format_that_is_not_the_files_is_refused(shared_data, tmp_path):
    c = _contract("husky_base_odometry", tmp_path, "format: ros1", "format: ros2-mcap")
    r = _cli("plan", str(c), "-o", str(tmp_path / "out"))
    assert r.returncode != 0
    (line,) = r.stderr.strip().splitlines()
    assert "test1.bag" in line and "ros2-mcap" in line and "ROS 1 bag" in line and "format: ros1" in line, (
        line
    )
    assert not (tmp_path / "out").exists()


def test_no_negative_zero_is_written(shared_data, tmp_path):
    """robosuite's gripper command +1 (closed) normalises to -0.0 with an inverted range: written as +0.0."""
    import numpy as np

    out = tmp_path / "lift"
    r = _cli("convert", str(_contract("robosuite_lift_panda", tmp_path)), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    t = pq.read_table(next((out / "data").rglob("*.parquet")))
    for col in ("observation.state", "action"):
        x = np.asarray(t[col].to_pylist(), dtype=np.float32)
        assert not (np.signbit(x) & (x == 0)).any(), col


def test_interpolating_between_equal_neighbours_invents_no_motion():
    """A joint that holds its value must come out exactly equal, not 1e-16 apart (the frozen and stationary
    detectors would read float noise as motion)."""
    import numpy as np

    from dataengine.episode.sync import resample

    stamps = np.array([0, 13_000_000, 31_000_000, 47_000_000, 80_000_000])
    v = np.full((5, 3), [0.1, -2.7, 1.3])
    grid = np.arange(0, 80_000_000, 7_000_000)
    r = resample(stamps, v, grid, "interp", 0.1)
    assert r.valid.all() and (r.values == v[0]).all()
    rot = np.repeat(np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0.0], [0.48, 0.64, 0.6]])[None], 5, axis=0)
    r = resample(stamps, rot, grid, "interp", 0.1, rotation=True)
    assert (r.values == rot[0]).all()


def test_a_still_robot_with_float_noise_is_stationary_not_frozen():
    import numpy as np

    from dataengine.contract.thresholds import TierThresholds
    from dataengine.core.layout import canonical_layout
    from dataengine.episode.canonicalize import CanonicalEpisode
    from dataengine.episode.tiers import tier1

    lay = canonical_layout()
    T = 300
    st = np.zeros((T, 80))
    mask = np.zeros(80, dtype=bool)
    sl = lay.slice("right.joints")
    mask[sl] = True
    st[:, sl] = np.linspace(-1, 1, sl.stop - sl.start)  # a still arm...
    st[::7, sl.start + 1] += 1e-16 * 4  # ...whose interpolated values wobble in the last bit
    st[150:, sl.start] = 0.3  # one joint moved once, long ago: a channel that does change

    class C:
        class source:
            control_hz = 25.0

        class control:
            action_source = "next_state"

        @staticmethod
        def fields_by_role(role):
            return []

    ce = CanonicalEpisode(
        "x",
        np.arange(T) * 40_000_000,
        st,
        np.zeros_like(st),
        mask,
        np.zeros(80, dtype=bool),
        np.zeros(T, dtype=bool),
    )
    assert [f.code for f in tier1(C, ce, TierThresholds(), lay)] == []


def test_a_release_at_the_end_is_motion_not_a_stationary_suffix(tmp_path):
    """The last second of the episode is the gripper opening with everything else still: it is the end of
    the task, and must be retained, not trimmed as stationary."""
    import h5py
    import numpy as np

    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(
        tmp_path / "src", SynthConfig(fmt="hdf5", episodes=1, seed=5, duration_s=10.0, width=32, height=24)
    )
    K, R = 200, 25  # hold everything from frame K; the gripper opens over R frames after it
    with h5py.File(tmp_path / "src" / "source" / "episode_000.hdf5", "r+") as f:
        d = f["data/demo_0"]
        for key in d["obs"]:
            if key.endswith("_image") or key.endswith("_gripper"):
                continue
            a = d["obs"][key][...]
            a[K:] = 0.0 if key == "base_twist" else a[K]
            d["obs"][key][...] = a
        g = d["obs/left_gripper"][...]
        end = 0.0 if g[K, 0] > 500 else 1000.0  # open if closed (0 counts), else close: a full stroke
        g[K:, 0] = np.r_[np.linspace(g[K, 0], end, R), np.full(len(g) - K - R, end)]
        d["obs/left_gripper"][...] = g
        gr = d["obs/right_gripper"][...]
        gr[K:] = gr[K]
        d["obs/right_gripper"][...] = gr
        act = d["actions"][...]
        act[K:, 0:6] = d["obs/left_joint_pos"][K]
        act[K:, 7:13] = d["obs/right_joint_pos"][K]
        act[K:, 14:17] = 0.0
        act[K:-1, 6] = g[K + 1 :, 0]
        act[-1, 6] = g[-1, 0]
        act[K:, 13] = gr[K, 0]
        d["actions"][...] = act
    (row,) = _plan(tmp_path / "src" / "contract.yaml", tmp_path / "out")
    assert row["status"] == "retained", _why(row)
    # kept to within the gripper's stillness threshold of fully open (before: cut at the arm's rest, K + 1)
    assert row["retained_stop"] >= K + R - 2, (row["retained_stop"], row["findings"])


R1_TORSO = [f"torso_joint{i}" for i in range(1, 5)]
R1_ARM = [f"left_arm_joint{i}" for i in range(1, 7)]


def _r1_source(tmp: Path, shared_data: Path, with_torso: bool) -> Path:
    """A Galaxea R1 recording (torso and left arm, HDF5, 20 Hz, 8 s) whose torso moves, and its contract."""
    import h5py
    import numpy as np

    T = 160
    t = np.arange(T) / 20.0
    torso = np.c_[
        0.4 + 0.3 * np.sin(0.7 * t),
        -0.5 + 0.4 * np.sin(0.5 * t),
        0.3 * np.sin(0.9 * t),
        0.5 * np.sin(0.3 * t),
    ]
    arm = np.c_[
        0.3 * np.sin(t), 1.2 + 0.4 * np.sin(0.8 * t), -1.0 + 0.3 * np.sin(0.6 * t),
        0.2 * np.sin(1.1 * t), 0.4 * np.sin(0.7 * t), 0.5 * np.sin(0.4 * t),
    ]  # fmt: skip
    src = tmp / "r1.hdf5"
    with h5py.File(src, "w") as f:
        f["data/demo_0/obs/torso"] = torso
        f["data/demo_0/obs/left_arm"] = arm
        f["data/demo_0"].attrs["num_samples"] = T
    urdf = shared_data / "urdf" / "galaxea_r1" / "r1_robot.urdf"
    torso_field = (
        "  - {name: torso, kind: joints, role: state, stream: obs/torso, path: '', select: {indices: [0, 1, 2, 3]},\n"
        f"     urdf_joints: {R1_TORSO}, unit: rad, target: body.torso}}\n"
        if with_torso
        else ""
    )
    c = tmp / ("r1.yaml" if with_torso else "r1_no_torso.yaml")
    c.write_text(
        "contract_version: 1\nname: r1_torso\n"
        f"source: {{format: hdf5, files: [{src}], revision: synthetic, control_hz: 20,\n"
        f"  robot: {{name: r1, embodiment: galaxea_r1, urdf: {urdf}, base: fixed, arms: 2}},\n"
        "  episodes: {mode: per_group}}\n"
        "canonical_frame: base_link\nlanguage: {source: constant, value: reach}\n"
        "control: {supervision: joint, action_source: next_state}\nfields:\n"
        + torso_field
        + "  - {name: q, kind: joints, role: state, stream: obs/left_arm, path: '', select: {indices: [0, 1, 2, 3, 4, 5]},\n"
        f"     urdf_joints: {R1_ARM}, unit: rad, target: left.joints}}\n"
        "  - {name: eef, kind: fk_pose, role: state, target: left.eef, joints: q, link: left_gripper_link, parent: base_link}\n"
        "tiers: {min_length_steps: 40}\n"
    )
    return c


def test_fk_uses_every_mapped_joint_on_the_chain(shared_data, tmp_path):
    """The R1's left arm hangs from a 4-joint torso: its TCP is FK of torso and arm together, not of the
    arm with the torso held at 0 (0.1 m and more away), though another field maps the torso."""
    import h5py
    import numpy as np
    import pinocchio as pin

    from dataengine.contract import load_contract
    from dataengine.core.layout import canonical_layout
    from dataengine.episode.pipeline import process
    from dataengine.episode.sources import list_episodes

    lc = load_contract(_r1_source(tmp_path, shared_data, with_torso=True))
    o = process(lc, list_episodes(lc).refs[0], with_images=False)
    got = o.canonical.state[:, canonical_layout().slice("left.eef_pos")]
    m = pin.buildModelFromUrdf(str(shared_data / "urdf" / "galaxea_r1" / "r1_robot.urdf"))
    d, fid = m.createData(), m.getFrameId("left_gripper_link")
    with h5py.File(tmp_path / "r1.hdf5") as f:
        q = np.c_[f["data/demo_0/obs/torso"][...], f["data/demo_0/obs/left_arm"][...]]
    want, arm_only = [], []
    for row in q:
        for values, out in ((row, want), (np.r_[np.zeros(4), row[4:]], arm_only)):
            full = pin.neutral(m)
            for name, v in zip(R1_TORSO + R1_ARM, values, strict=True):
                full[m.joints[m.getJointId(name)].idx_q] = v
            pin.forwardKinematics(m, d, full)
            out.append(pin.updateFramePlacement(m, d, fid).translation.copy())
    fin = np.isfinite(got).all(axis=1)  # the last frame has no next state for its action: a defect
    assert fin.sum() == len(q) - 1 and np.abs(got[fin] - np.array(want)[fin]).max() < 1e-9
    assert np.linalg.norm(np.array(arm_only) - np.array(want), axis=1).max() > 0.1  # what the bug gave


def test_a_chain_joint_no_field_maps_is_a_plan_note(shared_data, tmp_path):
    c = _r1_source(tmp_path, shared_data, with_torso=False)
    s = plan(c, tmp_path / "out", workers=1)
    notes = [p for p in s["problems"] if "torso_joint1" in p]
    assert notes and "held at 0" in notes[0] and "left_gripper_link" in notes[0], s["problems"]


def test_a_urdf_with_double_dashes_in_comments_loads_as_ros_would(shared_data, tmp_path):
    """`--` inside an XML comment is invalid XML that ROS's parser accepts (real URDFs carry it)."""
    from dataengine.base.errors import EngineError
    from dataengine.core.kinematics import KinematicModel, inspect_urdf
    from validator.contract_view import urdf_limits

    text = (shared_data / "urdf" / "galaxea_r1" / "r1_robot.urdf").read_text()
    quirky = tmp_path / "r1.urdf"
    quirky.write_text(text.replace("<robot", "<!-- generated -- do not edit -->\n<robot", 1))
    assert inspect_urdf(quirky).joints["torso_joint1"].upper == pytest.approx(1.8326)
    assert KinematicModel(quirky).chain_joints("left_gripper_link") == R1_TORSO + R1_ARM
    assert urdf_limits(quirky)["torso_joint1"] == pytest.approx((-1.1345, 1.8326))
    broken = tmp_path / "broken.urdf"
    broken.write_text(text.replace("</robot>", "<joint name='x'></robot>"))
    with pytest.raises(EngineError) as e:
        inspect_urdf(broken)
    assert (
        "broken.urdf" in str(e.value) and "without its comments" in str(e.value) and "\n" not in str(e.value)
    )


@pytest.mark.slow
def test_the_source_pin_is_verified_and_each_file_hashed_once(shared_data, tmp_path):
    import hashlib

    bag = shared_data / "rosbag1" / "robot_localization_husky" / "test1.bag"
    c = _contract("husky_base_odometry", tmp_path)
    r = _cli("pin", str(c))
    assert r.returncode == 0, r.stderr
    pin = r.stdout.strip()
    file_sha = hashlib.sha256(bag.read_bytes()).hexdigest()
    assert pin == hashlib.sha256(f"{file_sha}\n".encode()).hexdigest()  # over the sorted file sha256s
    good = _contract("husky_base_odometry", tmp_path, "revision: 1cb953379378", f"sha256: '{pin}'")
    (row,) = _plan(good, tmp_path / "out")
    assert row["source_sha256"] == file_sha
    wrong = _contract("husky_base_odometry", tmp_path, "revision: 1cb953379378", "sha256: '" + "a" * 64 + "'")
    r = _cli("plan", str(wrong), "-o", str(tmp_path / "refused"))
    assert r.returncode == 2
    (line,) = r.stderr.strip().splitlines()
    assert "source.sha256" in line and "not the pinned sources" in line and str(wrong) in line, line
    assert not (tmp_path / "refused").exists()  # refused before anything is written
    # the hashes are cached by size and mtime: a cached value is trusted while they match...
    from dataengine.passes.provenance import cache_path

    cache = cache_path(
        tmp_path / "husky_base_odometry.yaml"
    )  # outside the dataset: its bytes stay mtime-free
    t = pq.read_table(cache).to_pylist()
    assert [x["path"] for x in t] == [str(bag)]
    t[0]["sha256"] = "f" * 64
    import pyarrow as pa

    pq.write_table(pa.Table.from_pylist(t), cache)
    (row,) = _plan(_contract("husky_base_odometry", tmp_path), tmp_path / "out")
    assert row["source_sha256"] == "f" * 64
    # ...and a file whose mtime changed is read again
    t[0]["mtime_ns"] -= 1
    pq.write_table(pa.Table.from_pylist(t), cache)
    (row,) = _plan(_contract("husky_base_odometry", tmp_path), tmp_path / "out")
    assert row["source_sha256"] == file_sha


def test_a_canonical_frame_that_is_not_the_urdf_root_is_an_error_with_the_fix(shared_data, tmp_path):
    """The draft's default `canonical_frame: base_link` on a Panda (root panda_link0): FK would silently put
    the TCP in the root's frame. Both the frame that now dangles and the canonical frame say what to set."""
    c = _contract(
        "robosuite_lift_panda", tmp_path, "canonical_frame: panda_link0", "canonical_frame: base_link"
    )
    r = _cli("contract", "check", str(c))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines() + r.stdout.strip().splitlines()
    frame = next(x for x in lines if "frames[0].parent" in x or "frames.0.parent" in x)
    assert "panda_link0" in frame and "set canonical_frame: panda_link0" in frame, frame
    canon = next(x for x in lines if "'base_link' is not a link of" in x)
    assert "set canonical_frame: panda_link0" in canon and "wrong frame" in canon, canon


def test_a_slot_stuck_at_zero_and_actions_beyond_the_state_range_are_warned_of(tmp_path):
    import h5py

    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(
        tmp_path / "src", SynthConfig(fmt="hdf5", episodes=2, seed=5, duration_s=8.0, width=32, height=24)
    )
    with h5py.File(tmp_path / "src" / "source" / "episode_000.hdf5", "r+") as f:
        f["data/demo_0/obs/left_joint_pos"][:, 2] = 0.0  # a wrong index reading an unused column
    with h5py.File(tmp_path / "src" / "source" / "episode_001.hdf5", "r+") as f:
        a = f["data/demo_0/actions"][...]
        a[:, 7:13] *= 4.0  # right arm targets on another scale than its joint states
        f["data/demo_0/actions"][...] = a
    rows = _plan(tmp_path / "src" / "contract.yaml", tmp_path / "out")
    (zero,) = _findings(rows[0], {"t1_zero_slot"})
    assert "left.joints.2" in zero["message"] and "left_q" in zero["message"] and zero["frames"] == 0
    (act,) = _findings(rows[1], {"t1_action_range"})
    assert "right.joints" in act["message"] and "unit, scale and select" in act["message"], act["message"]
    assert not _findings(rows[1], {"t1_zero_slot"})  # (episode 0's zeroed slot also leaves its targets out)


def test_a_gripper_range_in_the_wrong_unit_says_so(shared_data, tmp_path):
    """robosuite's finger opening reaches 0.04 m; an `open` off by a factor of ten leaves it far outside."""
    c = _contract("robosuite_lift_panda", tmp_path, "closed: 0.0, open: 0.04", "closed: 0.0, open: 0.004")
    (row,) = _plan(c, tmp_path / "out2")
    (f,) = [f for f in json.loads(row["findings"]) if f["code"] == "t1_gripper_range"]
    assert "a likely unit or range error" in f["message"] and "grip: raw values" in f["message"], f["message"]


@pytest.mark.slow
def test_a_folder_of_bags_is_audited_and_converted_as_its_recordings(shared_data, tmp_path):
    import re

    import yaml

    rec = tmp_path / "recordings"
    rec.mkdir()
    bag = shared_data / "rosbag1" / "robot_localization_husky" / "test1.bag"
    for name in ("drive_a.bag", "drive_b.bag"):
        (rec / name).write_bytes(bag.read_bytes())
    draft = tmp_path / "draft.yaml"
    r = _cli("audit", str(rec), "--draft-contract", str(draft))
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load(draft.read_text())
    assert doc["source"]["format"] == "ros1" and doc["source"]["files"] == ["recordings/*.bag"]
    n = int(re.search(r"(\d+) TODO value", r.stderr).group(1))
    assert (
        n == len(re.findall(r"TODO:(?!`)", draft.read_text())) and n == draft.read_text().count("TODO:") - 1
    )
    c = _contract("husky_base_odometry", tmp_path)
    r = _cli("plan", str(c), str(rec), "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    rows = pq.read_table(tmp_path / "out" / "meta" / "manifest.parquet").to_pylist()
    assert [x["episode_key"] for x in rows] == ["drive_a", "drive_b"] and rows[0]["status"] == "retained"


def test_a_stream_a_little_faster_than_the_control_grid_is_a_plan_note(shared_data, tmp_path):
    """The Husky odometry is 10 Hz; on a 9 Hz grid it is silently resampled unless the plan says so."""
    c = _contract("husky_base_odometry", tmp_path, "control_hz: 10", "control_hz: 9")
    s = plan(c, tmp_path / "out", workers=1)
    (note,) = [p for p in s["problems"] if "/husky_velocity_controller/odom" in p]
    assert "9 Hz control grid" in note and "control_hz should be its rate" in note, note
    clean = plan(_contract("husky_base_odometry", tmp_path), tmp_path / "clean", workers=1)
    assert not [p for p in clean["problems"] if "control grid" in p]


@pytest.mark.slow
def test_the_audit_lists_a_topic_once_and_shows_the_header_clock(shared_data, tmp_path):
    """A bag's /tf recorded over several connections is one stream; the odometry's header rate is shown."""
    from dataengine.audit import audit_source

    a = audit_source(shared_data / "rosbag1" / "robot_localization_husky" / "test1.bag")
    names = [s["name"] for s in a["streams"]]
    assert len(names) == len(set(names))
    odom = next(s for s in a["streams"] if s["name"] == "/husky_velocity_controller/odom")
    assert odom["header_rate_hz"] == pytest.approx(10.0, rel=0.05) and odom["count"] == odom["declared"]


def _g1_with_offset(shared_data: Path, tmp: Path, offset_s: float) -> Path:
    """The G1 LeRobot v2.1 subset with its row timestamps shifted against the videos (GR00T-style sets
    start their timestamps at 0.05 s while the video starts at 0.0)."""
    root = tmp / "g1"
    shutil.copytree(shared_data / "lerobot/unitree_g1_inspire_v21_subset", root)
    for f in sorted((root / "data").rglob("*.parquet")):
        t = pq.read_table(f)
        i = t.column_names.index("timestamp")
        ts = pa.array(t.column("timestamp").to_numpy() + np.float32(offset_s), pa.float32())
        pq.write_table(t.set_column(i, "timestamp", ts), f)
    return root


def _g1_contract(tmp: Path, root: Path, pairing: str | None) -> Path:
    text = (contracts_dir() / "unitree_g1_inspire_v21.yaml").read_text()
    text = text.replace(
        'files: ["../../shared/data/lerobot/unitree_g1_inspire_v21_subset"]', f'files: ["{root}"]'
    )
    if pairing:
        text = text.replace("  time_key: timestamp\n", f"  time_key: timestamp\n  video_pairing: {pairing}\n")
    p = tmp / f"g1_{pairing}.yaml"
    p.write_text(text)
    return p


def test_a_lerobot_timestamp_offset_is_measured_reported_and_paired_by_rule(shared_data, tmp_path):
    from dataengine.audit import audit_source
    from dataengine.contract import load_contract
    from dataengine.episode.episode_sync import sync_episode
    from dataengine.episode.sources import list_episodes, read_episode

    root = _g1_with_offset(shared_data, tmp_path, 2 / 30)  # two frames at 30 fps
    a = audit_source(root)
    assert a["video_offset_s"] == pytest.approx(2 / 30, abs=1e-4)
    assert any("+0.067 s off the video clock" in n and "video_pairing" in n for n in a["notes"]), a["notes"]
    first = {}
    for pairing in ("timestamp", "index"):
        c = _g1_contract(tmp_path, root, pairing)
        lc = load_contract(c)
        ref = next(r for r in list_episodes(lc).refs if r.episode_id == "episode_000029")
        se = sync_episode(lc, read_episode(lc, ref))
        first[pairing] = se.cameras["primary"].index[:3].tolist()
        rows = _plan(c, tmp_path / f"out_{pairing}")
        kept = [r for r in rows if r["status"] == "retained"]
        assert len(kept) == 2 and all(r["video_offset_s"] == pytest.approx(2 / 30, abs=1e-4) for r in kept)
        problems = json.loads((tmp_path / f"out_{pairing}/meta/plan_summary.json").read_text())["problems"]
        assert any("+0.067 s off the video clock" in p and pairing in p for p in problems), problems
    # the first row (t = 0.067 s) meets the video frame at 0.067 s, LeRobot's rule; by index, frame 0
    assert first == {"timestamp": [2, 3, 4], "index": [0, 1, 2]}


def test_lerobot_sources_without_an_offset_pair_identically_either_way(shared_data, tmp_path):
    from dataengine.contract import load_contract
    from dataengine.episode.episode_sync import sync_episode
    from dataengine.episode.sources import list_episodes, read_episode

    root = shared_data / "lerobot/unitree_g1_inspire_v21_subset"
    got = []
    for pairing in ("timestamp", "index"):
        lc = load_contract(_g1_contract(tmp_path, root, pairing))
        ref = next(r for r in list_episodes(lc).refs if r.episode_id == "episode_000030")
        se = sync_episode(lc, read_episode(lc, ref))
        got.append(se.cameras["primary"].index)
        assert read_episode(lc, ref).metadata["video_offset_s"] == pytest.approx(0.0, abs=1e-6)
    assert np.array_equal(got[0], got[1]) and (got[0] >= 0).all()


def _synth_hdf5(tmp: Path, edit) -> list[dict]:
    """A clean synthetic HDF5 source (joint commands lead the state by one step) with `edit(h5file)` applied
    to episode 1, planned."""
    import h5py

    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp / "s", SynthConfig(fmt="hdf5", episodes=3, seed=8, duration_s=6, width=32, height=32))
    with h5py.File(tmp / "s/source/episode_001.hdf5", "a") as h:
        edit(h["data/demo_0"])
    return _plan(tmp / "s/contract.yaml", tmp / "out")


def _row(rows, name="episode_001"):
    return next(r for r in rows if name in r["source"])


def test_a_one_frame_spike_is_flagged_and_cut_out(tmp_path):
    def spike(demo):
        q = demo["obs/left_joint_pos"][()]
        q[25, 1] += 30.0  # degrees: inside the limits, out and straight back
        demo["obs/left_joint_pos"][...] = q

    rows = _synth_hdf5(tmp_path, spike)
    row = _row(rows)
    (f,) = _findings(row, {"t1_spike"})
    assert [25, 26] in f["intervals"] and "left.joints.1" in f["message"] and "straight back" in f["message"]
    assert row["status"] == "retained" and not (row["retained_start"] <= 25 < row["retained_stop"]), _why(row)
    assert all(not _findings(r, {"t1_spike"}) for r in rows if r is not row)


def test_a_command_channel_frozen_for_the_whole_episode_is_masked_and_a_frozen_stream_rejected(tmp_path):
    """One channel of left_q_cmd constant while its joint moves: that action slot is masked for the episode
    (the manifest says so); every channel of it constant is a stale command stream."""
    from dataengine.core.layout import canonical_layout

    def freeze(cols):
        def edit(demo):
            a = demo["actions"][()]
            a[:, cols] = a[0, cols]
            demo["actions"][...] = a

        return edit

    row = _row(_synth_hdf5(tmp_path / "one", freeze([2])))
    assert row["status"] == "retained", _why(row)
    slot = canonical_layout().slice("left.joints").start + 2
    assert json.loads(row["masked_slots"]) == [
        {"feature": "action", "slot": slot, "name": "left.joints.2", "code": "t1_action_frozen"}
    ]
    (f,) = _findings(row, {"t1_action_frozen"})
    assert "stuck command channel" in f["message"] and f["masked"] == [["action", slot]] and not f["frames"]
    row = _row(_synth_hdf5(tmp_path / "all", freeze(list(range(6)))))
    assert row["status"] == "rejected" and row["reason"] == "t1_action_frozen", _why(row)
    assert "stale command stream" in _why(row) and "left_q_cmd" in _why(row)


def test_joint_targets_trailing_the_state_are_rejected(tmp_path):
    def delay(demo):
        a = demo["actions"][()]
        a[6:, :14] = a[:-6, :14].copy()  # commands that led by one step now trail by five
        demo["actions"][...] = a

    row = _row(_synth_hdf5(tmp_path, delay))
    assert row["status"] == "rejected" and row["reason"] == "t1_action_lag", _why(row)
    assert "state[t-5]" in _why(row), _why(row)


def _arm_contract(tmp: Path, files: str, fmt: str, fields: str, extra: str = "") -> Path:
    """A one-arm contract around hand-written fields (no URDF)."""
    p = tmp / "arm.yaml"
    p.write_text(
        f"""contract_version: 1
name: arm
source:
  format: {fmt}
  files: ["{files}"]
  revision: test
  control_hz: {extra or 25}
  robot: {{name: arm, embodiment: arm}}
language: {{source: constant, value: swing the waist}}
control: {{supervision: joint, action_source: next_state}}
fields:
{fields}
"""
    )
    return p


WAIST = (
    "  - {name: q, kind: joints, role: state, stream: /wx200/joint_states, select: {names: [waist, shoulder, "
    "elbow, wrist_angle, wrist_rotate]}, unit: rad, target: right.joints}\n"
)
WAIST_CMD = (
    "  - {name: q_cmd, kind: joints, role: action, stream: /wx200/commands/joint_singl, timestamp: receive,"
    " sync: hold, path: cmd, select: {indices: [0]}, unit: rad, target: right.joints,"
    " action: {type: joint_target}}\n"
)


def test_a_misspelt_command_topic_is_a_missing_field_without_a_numpy_warning(shared_data, tmp_path):
    """The WidowX 200 waist commands under a wrong topic: the episode's slots are all NaN, and the action
    lag detector's nanmax of them warned `All-NaN slice encountered` on stderr."""
    import warnings

    from dataengine.contract import load_contract
    from dataengine.episode.pipeline import process
    from dataengine.episode.sources import list_episodes

    bag = shared_data / "rosbag1/interbotix_xsarm/waist_diagnostics.bag"
    c = _arm_contract(tmp_path, str(bag), "ros1", WAIST + WAIST_CMD, "100")
    c.write_text(c.read_text().replace("action_source: next_state", "action_source: stream"))
    lc = load_contract(c)
    (ref,) = list_episodes(lc, None).refs
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        o = process(lc, ref)
    assert (
        o.decision.reason == "t0_field_missing"
        and "/wx200/commands/joint_singl" in o.decision.findings[0].message
    )


def test_a_misspelt_state_topic_keeps_the_constant_language(shared_data, tmp_path):
    """With no state samples there is no grid; the instruction is still the contract's, and the episode is
    not also said to lack one."""
    bag = shared_data / "rosbag1/interbotix_xsarm/waist_diagnostics.bag"
    c = _arm_contract(tmp_path, str(bag), "ros1", WAIST.replace("/wx200/joint_states", "/wx200/joint_state"))
    r = _cli("plan", str(c), "-o", str(tmp_path / "out"))
    assert r.returncode == 1 and "t0_field_missing x1" in r.stderr, r.stderr
    (row,) = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    assert row["language"] == "swing the waist"
    assert [f["code"] for f in json.loads(row["findings"])] == ["t0_field_missing", "t0_too_short"]


def test_every_header_stamp_0_is_the_reason_with_the_way_out(tmp_path):
    """A driver that never sets header.stamp: on the header clock the episode is one control step; the plan
    says why and what to write instead."""
    import handmade

    handmade.joint_state_bag(tmp_path / "zero.bag", zero_stamps=True)
    q = (
        "  - {name: q, kind: joints, role: state, stream: /arm/joint_states, select: {names: [joint1, joint2,"
        " joint3, joint4, joint5, joint6]}, unit: rad, target: right.joints}\n"
    )
    c = _arm_contract(tmp_path, "zero.bag", "ros1", q, "100")
    r = _cli("plan", str(c), "-o", str(tmp_path / "out"))
    assert r.returncode == 1 and "t0_zero_stamps x1" in r.stderr, r.stderr
    assert "every header stamp of /arm/joint_states is 0: use `timestamp: receive`" in r.stdout + r.stderr
    (row,) = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    assert row["reason"] == "t0_zero_stamps"
    c.write_text(
        c.read_text().replace("stream: /arm/joint_states,", "stream: /arm/joint_states, timestamp: receive,")
    )
    (row,) = _plan(c, tmp_path / "out2")
    assert row["status"] == "retained", row["reason"]


def test_joints_declared_in_degrees_that_clip_at_100_are_a_plan_note(tmp_path):
    """LeRobot's normalised -100..100 declared `deg` passes every check of sizes (no URDF here); the clip at
    exactly +-100 does not happen to degrees, and the plan says so once. Degrees that peak at 90 do not."""
    import handmade

    names = [f"joint{i}" for i in range(6)]
    t = np.arange(400)[:, None] / 25.0
    wave = np.sin(2 * np.pi * 0.25 * t + np.arange(6)[None, :])
    fields = (
        "  - {name: q, kind: joints, role: state, stream: observation.state, path: '', select: {indices: [0, 1, 2,"
        " 3, 4, 5]}, unit: deg, target: right.joints}\n"
    )
    notes = {}
    for name, q in (("clipped", np.clip(130 * wave, -100, 100)), ("degrees", 90 * wave)):
        handmade.lerobot_v21(tmp_path / name, {"observation.state": (q, names)}, [200, 200])
        c = _arm_contract(tmp_path, name, "lerobot", fields)
        c.write_text(c.read_text().replace("revision: test", "revision: test\n  episodes: {mode: per_group}"))
        s = plan(c, tmp_path / f"out_{name}", workers=1)
        notes[name] = [p for p in s["problems"] if "t1_saturated" in p]
    (note,) = notes["clipped"]
    assert note.startswith(
        "t1_saturated in 2 of 2 episodes, e.g. episode_000000: right.joints.0 (and 5 more) of q (declared deg)"
    )
    assert "saturates at exactly -100 and 100" in note and "normalised units or raw counts" in note, note
    assert notes["degrees"] == []
