"""Replicas of AgiBot's releases (World 2026 and Beta) and of InternData-A1's real Genie-1, which records
AgiBot's a2d keys (tests/synth/test_replicas.py has the others and says what every replica test checks)."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from replica_checks import (
    EPISODES,
    assert_all_truth,
    cli,
    codes,
    converted,
    findings,
    names_to_indices,
    plan_rows,
    yaml_edited,
)

pytestmark = pytest.mark.slow  # replicas written and converted: make test-fast leaves them out


@pytest.fixture(autouse=True)
def _urdfs(shared_data):
    """The URDFs are in ../shared/data: the shared_data fixture skips with its reason when it is absent."""


@pytest.fixture(scope="module")
def agibot(tmp_path_factory):
    return converted(tmp_path_factory, "agibot_2026", EPISODES, 7)


def test_the_agibot_2026_replica_is_two_shards_with_their_own_index_maps(agibot):
    shards = [agibot[0] / "source/task_1001" / s for s in ("0_1", "2_3")]
    infos = [json.loads((s / "meta/info.json").read_text()) for s in shards]
    maps = [i["features"]["observation.state"]["field_descriptions"] for i in infos]
    for i in infos:
        assert i["codebase_version"] == "v2.1" and i["robot_type"] == "g2a" and i["total_episodes"] == 2
        assert i["features"]["observation.state"]["shape"] == [159] and i["features"]["action"]["shape"] == [
            40
        ]
        assert i["features"]["observation.state"]["names"] is None
    assert (
        maps[0]["state/joint/position"]["indices"][0] == 30
        and maps[1]["state/joint/position"]["indices"][0] == 16
    )
    assert maps[0]["state/end/wrench"]["dimensions"] == 0
    hands = [i["features"]["observation.images.hand_left"]["shape"] for i in infos]
    assert hands == [[132, 160, 3], [264, 320, 3]]  # the second shard's hands at twice the size


def test_the_shipped_agibot_2026_contract_reads_each_shards_map_to_the_truth(agibot):
    """Every slot of every episode from both shards, the grippers 0 = open .. -0.91 = closed normalised,
    the base's forward speed and yaw rate; one size per view, the second shard's hands scaled (encoded),
    the first's copied."""
    _, out, rows, truth = agibot
    assert [(Path(r["source"]).name, r["episode_key"], r["status"]) for r in rows] == [
        (s, f"episode_{k:06d}", "retained") for s in ("0_1", "2_3") for k in (0, 1)
    ]
    assert_all_truth(out, rows, truth, atol=1e-5)
    info = json.loads((out / "meta/info.json").read_text())
    wrist = info["features"]["observation.images.wrist_left"]
    assert wrist["shape"] == [132, 160, 3]
    files = sorted(wrist["info"]["video.files"].items())
    assert [f.get("video.copied", False) for _, f in files] == [True, False], files


def test_an_agibot_2026_contract_with_one_shards_indices_is_loud_on_the_other(agibot, tmp_path):
    """Fixed positions taken from the first shard's map read the second shard's velocities as positions:
    the first shard's episodes pass, the second's are rejected by the joint checks (which of them fires
    first depends on the motion: the velocities' integral, the targets' range, or whose joint they follow)."""
    by_index = names_to_indices(agibot[0] / "source/task_1001/0_1")
    rows = plan_rows(yaml_edited(agibot[0], tmp_path, by_index, "source/task_*/*_*"), tmp_path / "o")
    assert [r["status"] for r in rows] == ["retained", "retained", "rejected", "rejected"]
    joint_checks = {"t1_joint_velocity", "t1_action_range", "t1_joint_target_swap"}
    for r in rows[2:]:
        assert r["reason"] in joint_checks and "select" in json.loads(r["findings"])[0]["message"], r


def test_an_agibot_2026_contract_with_betas_gripper_encoding_is_loud(agibot, tmp_path):
    def betas(doc):
        for f in doc["fields"]:
            if f["kind"] == "gripper":
                f["closed"], f["open"] = (
                    0.0,
                    1.0,
                )  # AgiBot World Beta's action: 0 = open .. 1 = closed, here reversed too

    rows = plan_rows(yaml_edited(agibot[0], tmp_path, betas, "source/task_*/*_*"), tmp_path / "o")
    for r in rows:  # the out-of-range frames are cut, and what is left of a 4 s episode is too short
        assert r["status"] == "rejected" and r["reason"] in ("t1_gripper_range", "seg_too_short"), r
        assert (
            "raw values -0.91..-0 leave the declared closed 0 / open 1"
            in findings(r, "t1_gripper_range")[0]["message"]
        )


def test_an_agibot_2026_contract_without_camera_sizes_is_refused_at_plan(agibot, tmp_path):
    """The shards' hand cameras differ in size: without `cameras[].size` the plan refuses in one line,
    naming both shards and the fix, before anything is written."""

    def no_size(doc):
        for cam in doc["cameras"]:
            cam.pop("size")

    p = yaml_edited(agibot[0], tmp_path, no_size, "source/task_*/*_*")
    r = cli("convert", str(p), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert (
        "cameras[1] (observation.images.hand_left) is 160 x 132 in" in line and "0_1 but 320 x 264 in" in line
    )
    assert "set cameras[1].size, e.g. {width: 160, height: 132}" in line
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def beta(tmp_path_factory):
    return converted(tmp_path_factory, "agibot_beta", EPISODES, 9)


BETA_FILES = "source/proprio_stats/*/*/proprio_stats.h5"


def test_the_agibot_beta_replica_is_the_unpacked_release(beta):
    import h5py

    src = beta[0] / "source"
    with h5py.File(src / "proprio_stats/390/648640/proprio_stats.h5") as f:
        assert "data" not in f and f["timestamp"].dtype == np.int64
        assert f["state/end/position"].shape[1:] == (2, 3) and f["state/end/orientation"].shape[1:] == (2, 4)
        assert f["state/joint/position"].shape[1:] == (14,) and not f["state/robot/position"][()].any()
    assert sorted(p.name for p in (src / "observations/390/648640/videos").iterdir()) == [
        "hand_left_color.mp4",
        "hand_right_color.mp4",
        "head_color.mp4",
    ]
    records = json.loads((src / "task_info/task_390.json").read_text())
    assert [r["episode_id"] for r in records] == [648640, 648641, 648642, 648643]
    assert records[0]["label_info"]["action_config"][0]["skill"] == "Reach"


def test_the_shipped_agibot_beta_contract_converts_the_release_to_the_truth(beta):
    """One episode per HDF5 file, its videos and language from the sidecars, the waist as pitch then lift,
    the flange 0.3 m below FK, the grippers' two encodings; the dirty last episode (more action rows than
    state rows) rejected naming the key and both counts."""
    _, out, rows, truth = beta
    assert [r["status"] for r in rows] == ["retained"] * 3 + ["rejected"]
    assert rows[3]["reason"] == "t0_field_missing" and "has 125 rows, the episode 120" in rows[3]["findings"]
    for e, row in enumerate(rows[:3]):
        assert row["episode_key"] == f"{648640 + e}/proprio_stats" and not json.loads(row["findings"]), row
    assert_all_truth(out, rows, truth, atol=2e-5)
    tasks = pq.read_table(out / "meta/tasks.parquet").to_pylist()
    assert [t.get("task", t.get("__index_level_0__")) for t in tasks] == ["Pickup items in the supermarket"]


def _beta_parent_base(doc):
    for f in doc["fields"]:
        if f["kind"] == "pose":
            f["frame"]["parent"] = "base_link"  # no 0.3 m


def _beta_waist_in_urdf_order(doc):
    for f in doc["fields"]:
        if f["name"] in ("lift", "waist_pitch"):
            f["select"]["indices"] = [1 - f["select"]["indices"][0]]


def _beta_state_gripper_reversed(doc):
    for f in doc["fields"]:
        if f["name"] in ("left_grip", "right_grip"):
            f["closed"], f["open"] = 120.0, 35.0  # the other reading of the contested state


@pytest.mark.parametrize(
    "edit, code, message",
    [
        (_beta_parent_base, "t1_fk_disagreement", "up to 300.0 mm"),
        (_beta_waist_in_urdf_order, "t1_joint_limits", "outside its URDF limits [0, 0.55]"),
        (_beta_state_gripper_reversed, "t1_gripper_direction", "move opposite ways"),
    ],
    ids=["no_z_offset", "waist_order", "gripper_state_direction"],
)
def test_an_agibot_beta_contract_that_misses_a_quirk_rejects_every_episode(
    beta, tmp_path, edit, code, message
):
    rows = plan_rows(yaml_edited(beta[0], tmp_path, edit, BETA_FILES), tmp_path / "o")
    for r in rows[:3]:
        assert r["status"] == "rejected", r
        assert any(message in f["message"] for f in findings(r, code)), (code, r["findings"])


def test_agibot_beta_sidecars_that_are_missing_reject_their_episode_naming_the_file(beta, tmp_path):
    """A task's video deleted, and one episode's record taken out of task_info: each episode concerned is
    rejected with the file in its reason; the others convert."""
    import shutil

    src = tmp_path / "src"
    shutil.copytree(beta[0], src)
    (src / "source/observations/390/648640/videos/head_color.mp4").unlink()
    info = src / "source/task_info/task_390.json"
    info.write_text(json.dumps([r for r in json.loads(info.read_text()) if r["episode_id"] != 648641]))
    rows = plan_rows(yaml_edited(src, tmp_path, lambda d: None, BETA_FILES), tmp_path / "o")
    assert [(r["status"], r["reason"]) for r in rows[:3]] == [
        ("rejected", "t0_camera_missing"),
        ("rejected", "t0_unreadable"),
        ("retained", None),
    ]
    assert "videos/head_color.mp4 is missing" in rows[0]["findings"]
    assert "task_390.json: no record with episode_id 648641" in rows[1]["findings"]


@pytest.fixture(scope="module")
def real_genie1(tmp_path_factory):
    return converted(tmp_path_factory, "interndata_real_genie1", 3, 11)


def test_the_shipped_interndata_real_genie1_contract_reads_the_2d_a2d_features_to_the_truth(real_genie1):
    """The a2d keys as LeRobot features, the end pose's [2, 3] and [2, 4] lists of lists read in their
    flattened order; the flange 0.3 m below FK, the waist as pitch then lift, the two gripper encodings."""
    src, out, rows, truth = real_genie1
    schema = pq.read_schema(src / "source/data/chunk-000/episode_000000.parquet")
    kind = schema.field("observation.states.end.orientation").type
    assert (kind.list_size, kind.value_type.list_size) == (2, 4)
    assert [r["status"] for r in rows] == ["retained"] * 3 and not any(
        json.loads(r["findings"]) for r in rows
    )
    assert_all_truth(out, rows, truth, atol=2e-5)


def test_an_interndata_real_genie1_contract_reading_the_wrong_arm_rows_fails_the_fk_check(
    real_genie1, tmp_path
):
    """The [2, 4] orientation's rows swapped (the right arm's quaternion for the left) breaks FK."""

    def swapped(doc):
        for f in doc["fields"]:
            if f["kind"] == "pose":
                idx = f["orientation"]["indices"]
                f["orientation"]["indices"] = [(k + 4) % 8 for k in idx]

    for r in plan_rows(yaml_edited(real_genie1[0], tmp_path, swapped, "source"), tmp_path / "o"):
        assert r["status"] == "rejected" and "t1_fk_disagreement" in codes(r), r
