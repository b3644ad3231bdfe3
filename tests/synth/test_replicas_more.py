"""Replicas of RealSource World, RoboCOIN's current release, BEHAVIOR-1K 2025 and Hy-Embodied
(tests/synth/test_replicas.py has the others and says what every replica test checks)."""

import json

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
def realsource(tmp_path_factory):
    return converted(tmp_path_factory, "realsource", EPISODES, 8)


def test_the_realsource_replica_has_a_57_and_a_71_value_copy(realsource):
    tasks = ("Arrange_the_flowers", "Fold_the_towel")
    infos = [json.loads((realsource[0] / "source" / t / "meta/info.json").read_text()) for t in tasks]
    states = [i["features"]["observation.state"] for i in infos]
    assert [s["shape"] for s in states] == [[57], [71]]
    assert states[0]["names"][:17] == states[1]["names"][:17] and states[0]["names"][16] == "Lift.position"
    assert states[0]["names"][-4:] == ["RightEnd_Qw", "RightEnd_Qx", "RightEnd_Qy", "RightEnd_Qz"]
    assert infos[0]["features"]["action"]["names"][-1] == "Lift.command" and infos[0]["fps"] == 30


def test_the_shipped_realsource_contract_reads_both_copies_to_the_truth(realsource):
    """Joints from degrees, the wxyz flange pose agreeing with FK of the stand-in RM75 in each arm's base,
    the grippers' 0..1000, the lift from mm; both state widths alike; not one finding."""
    _, out, rows, truth = realsource
    assert [r["status"] for r in rows] == ["retained"] * EPISODES
    assert not any(json.loads(r["findings"]) for r in rows), [r["findings"] for r in rows]
    assert_all_truth(out, rows, truth, atol=1e-5)


def _in_radians(doc):
    for f in doc["fields"]:
        if f.get("unit") == "deg":
            f["unit"] = "rad"
        if f.get("velocity"):  # the velocities too, so their ratio to the positions holds
            f["velocity"]["unit"] = "rad/s"


def _as_xyzw(doc):
    for f in doc["fields"]:
        if f["kind"] == "pose":
            f["orientation"]["rotation"]["order"] = "xyzw"


@pytest.mark.parametrize(
    "edit, expected",
    [(_in_radians, {"t1_joint_limits", "t1_fk_disagreement"}), (_as_xyzw, {"t1_fk_disagreement"})],
    ids=["radians", "xyzw"],
)
def test_a_realsource_contract_that_misreads_a_quirk_rejects_every_episode(
    realsource, tmp_path, edit, expected
):
    """Degrees read as radians break the URDF limits and FK; the quaternion read as xyzw breaks FK on every
    frame, and a rejection for the segment left too short names the finding that cut it."""
    rows = plan_rows(yaml_edited(realsource[0], tmp_path, edit, "source/*"), tmp_path / "o")
    for r in rows:
        assert r["status"] == "rejected" and expected <= codes(r), (r["reason"], codes(r))
        if r["reason"] == "seg_too_short":
            assert "t1_fk_disagreement flags" in findings(r, "seg_too_short")[0]["message"], r["findings"]


def test_realsource_positions_from_the_57_value_copy_fail_on_the_71_value_one(realsource, tmp_path):
    """Indices taken from the 57-D copy read the 71-D copy's velocities and end poses 14 values early."""
    by_index = names_to_indices(realsource[0] / "source/Arrange_the_flowers")
    rows = plan_rows(yaml_edited(realsource[0], tmp_path, by_index, "source/*"), tmp_path / "o")
    assert [r["status"] for r in rows] == ["retained", "retained", "rejected", "rejected"]
    for r in rows[2:]:
        assert "t1_fk_disagreement" in codes(r), r["findings"]


@pytest.fixture(scope="module")
def split_aloha(tmp_path_factory):
    return converted(tmp_path_factory, "robocoin_split_aloha", 3, 10)


def test_the_shipped_robocoin_split_aloha_contract_converts_its_replica_to_the_truth(split_aloha):
    """The current release's unit-suffixed names, the SDK's extrinsic-xyz Euler flange pose agreeing with
    FK in each arm's base, the 0..1 gripper; the annotation features beside them are not read."""
    src, out, rows, truth = split_aloha
    info = json.loads((src / "source/meta/info.json").read_text())
    assert info["robot_type"] == "Split_aloha" and info["features"]["subtask_annotation"]["dtype"] == "int32"
    assert info["features"]["observation.state"]["names"][6] == "left_gripper_open"
    assert [r["status"] for r in rows] == ["retained"] * 3 and not any(
        json.loads(r["findings"]) for r in rows
    )
    assert_all_truth(out, rows, truth, atol=1e-5)


def test_a_robocoin_split_aloha_contract_with_intrinsic_euler_fails_the_fk_check(split_aloha, tmp_path):
    def intrinsic(doc):
        for f in doc["fields"]:
            if f["kind"] == "pose":
                f["orientation"]["rotation"]["frame"] = "intrinsic"

    for r in plan_rows(yaml_edited(split_aloha[0], tmp_path, intrinsic, "source"), tmp_path / "o"):
        assert r["status"] == "rejected" and "t1_fk_disagreement" in codes(r), r


def test_the_50fps_split_aloha_subset_converts_with_the_contract_that_extends_the_30fps_one(
    split_aloha, tmp_path_factory
):
    """A subset contract of two changed keys (`extends`): the 50 fps replica to its truth at 50 Hz. Read
    with the other one's rate, either way, the plan says in a note that the stream and the grid differ."""
    src, out, rows, truth = converted(tmp_path_factory, "robocoin_split_aloha_50fps", 2, 11)
    assert json.loads((src / "source/meta/info.json").read_text())["fps"] == 50
    assert [r["status"] for r in rows] == ["retained"] * 2 and rows[0]["retained_stop"] == 200  # 4 s
    assert_all_truth(out, rows, truth, atol=1e-5)
    tmp = tmp_path_factory.mktemp("swapped")
    notes = [
        json.loads((tmp / k / "meta/plan_summary.json").read_text())["problems"]
        for k, contract, data in (("a", split_aloha[0], src), ("b", src, split_aloha[0]))
        if cli("plan", str(contract / "contract.yaml"), str(data / "source"), "-o", str(tmp / k)).returncode
        == 0
    ]
    assert len(notes) == 2, notes
    assert any("about 50.0 Hz on the 30 Hz control grid" in n for n in notes[0]), notes[0]
    assert any(
        "about 30.0 Hz on the 50 Hz control grid" in n or "about 30.2 Hz on the 50 Hz" in n for n in notes[1]
    ), notes[1]


@pytest.fixture(scope="module")
def behavior_2025(tmp_path_factory):
    return converted(tmp_path_factory, "behavior_2025", 3, 12)


def test_the_behavior_2025_replica_keeps_the_customised_v21_layout(behavior_2025):
    from adapters.video import file_codec

    src = behavior_2025[0] / "source"
    info = json.loads((src / "meta/info.json").read_text())
    assert info["data_path"] == "data/task-{episode_chunk:04d}/episode_{episode_index:08d}.parquet"
    assert info["chunks_size"] == 10000 and info["features"]["observation.state"]["shape"] == [256]
    assert "frame_index" not in info["features"] and "task_index" not in info["features"]
    assert info["features"]["observation.images.rgb.head"]["info"]["video.codec"] == "libx265"
    names = pq.read_schema(src / "data/task-0001/episode_00010000.parquet").names
    assert "frame_index" not in names and "task_index" not in names and "episode_index" in names
    assert file_codec(src / "videos/task-0001/observation.images.rgb.head/episode_00010002.mp4")[0] == "hevc"


def test_the_shipped_behavior_2025_contract_converts_its_replica_to_the_truth(behavior_2025):
    """The 256 values by the maintainers' indices (the effort block not read), rows paired with the HEVC
    frames in order without a frame_index, the videos re-encoded to AV1 (HEVC is not copied)."""
    _, out, rows, truth = behavior_2025
    assert [r["episode_key"] for r in rows] == ["episode_010000", "episode_010001", "episode_010002"]
    assert [r["status"] for r in rows] == ["retained"] * 3 and not any(
        json.loads(r["findings"]) for r in rows
    )
    assert_all_truth(out, rows, truth, atol=1e-5)
    info = json.loads((out / "meta/info.json").read_text())
    assert info["features"]["observation.images.primary"]["info"]["video.codec"] == "av1"


def test_the_older_258_value_copy_read_with_the_256_contract_is_loud(tmp_path):
    """grasp_left/grasp_right shift everything after 193: the 256 indices then read the wrong blocks, and
    every episode fails FK (and more)."""
    from dataengine.synth.replicas import contract_path
    from dataengine.synth.replicas.behavior_2025 import write_258

    write_258(tmp_path / "src", 2, seed=3, duration_s=4.0)
    r = cli("plan", str(contract_path("behavior_2025")), str(tmp_path / "src"), "-o", str(tmp_path / "o"))
    assert r.returncode == 1 and "no episode retained of 2" in r.stderr, r.stderr
    for row in pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist():
        assert row["status"] == "rejected" and "t1_fk_disagreement" in codes(row), row


@pytest.fixture(scope="module")
def hy(tmp_path_factory):
    pytest.importorskip("lance", reason="the [lance] extra is not installed")
    return converted(tmp_path_factory, "hy_embodied", 3, 13)


def test_the_hy_embodied_replica_is_a_lance_table_with_its_metadata_beside_it(hy):
    import lance

    table = hy[0] / "source/table_000"
    ds = lance.dataset(str(table))
    assert "observation_state" in ds.schema.names and "observation_images_cam_high" in ds.schema.names
    first = ds.take([0], columns=["observation_images_cam_high"]).column(0)[0].as_py()
    assert first[:2] == b"\xff\xd8"  # JPEG bytes, not a video
    info = json.loads((table / "table_000_meta/info.json").read_text())
    assert info["features"]["observation.state"]["shape"] == [16] and info["features"]["action"]["shape"] == [
        2
    ]


def test_the_shipped_hy_embodied_contract_converts_its_replica_to_the_truth(hy):
    """Both fingertips' xyzw poses in the UMI frame, the 0 = open .. 90 mm = closed grippers, the JPEG
    columns as views; the action from the next state (the recorded gripper targets are not read)."""
    _, out, rows, truth = hy
    assert [r["status"] for r in rows] == ["retained"] * 3
    for row in rows:  # only the last frame (no next state) and stationary end frames are cut
        assert codes(row) <= {"t2_unsynced", "t3_trim_prefix", "t3_trim_suffix"}, row["findings"]
    assert_all_truth(out, rows, truth, atol=1e-5)
    info = json.loads((out / "meta/info.json").read_text())
    assert info["features"]["observation.images.wrist_left"]["shape"] == [60, 106, 3]


def test_a_hy_embodied_contract_reading_the_gripper_in_metres_is_loud(hy, tmp_path):
    def metres(doc):
        for f in doc["fields"]:
            if f["kind"] == "gripper":
                f["unit"], f["closed"] = "m", 0.09

    for r in plan_rows(yaml_edited(hy[0], tmp_path, metres, "source/table_000"), tmp_path / "o"):
        assert r["status"] == "rejected" and "t1_gripper_range" in codes(r), r
