"""Replicas of the paper corpus's public datasets (`dataengine synth --dataset`): each is written in its
source's published layout, its shipped contract (contracts/corpus/) converts it to the ground truth, and
each documented quirk is tested both ways where the data can tell: handled by the shipped contract, loud
when a contract ignores it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import ondisk
import pyarrow.parquet as pq
import pytest
from replica_checks import DUAL, EPISODES, LAY, SECONDS, cli, codes, convert, converted, findings, plan_rows

from dataengine.synth.replicas import REPLICAS, corpus_replicas, write_replica

pytestmark = pytest.mark.slow  # replicas written and converted: make test-fast leaves them out


@pytest.fixture(autouse=True)
def _urdfs(shared_data):
    """The URDFs are in ../shared/data: the shared_data fixture skips with its reason when it is absent."""


def _edited(src, old: str, new: str, count: int = -1):
    """The replica's contract with `old` replaced by `new` (every occurrence unless `count`)."""
    text = (src / "contract.yaml").read_text()
    assert old in text, old
    p = src / f"edited_{abs(hash((old, new)))}.yaml"
    p.write_text(text.replace(old, new, count))
    return p


@pytest.fixture(scope="module")
def abc(tmp_path_factory):
    return converted(tmp_path_factory, "abc130k", EPISODES, 1)


@pytest.fixture(scope="module")
def droid(tmp_path_factory):
    return converted(tmp_path_factory, "droid", EPISODES, 2)


def _state(out: Path, episode: int) -> np.ndarray:
    return ondisk.vectors(ondisk.episode_table(out, episode), "observation.state")


def _assert_truth(out: Path, rows: list[dict], truth: dict, e: int, slots: list[str], atol=1e-5):
    """Source episode e's written state against its truth over the retained frames (manifest rows are in
    source order; `episode_index` is the written one)."""
    ep, row = truth["episodes"][e], rows[e]
    assert row["episode_key"] == f"episode_{e:06d}" and row["status"] == "retained", row
    a, b = row["retained_start"], row["retained_stop"]
    st = _state(out, row["episode_index"])
    for slot in slots:
        want = np.asarray(ep["state"][slot], dtype=np.float64)[a:b]
        got = st[:, LAY.slice(slot)][:, : (want.shape[1] if want.ndim == 2 else 1)]
        np.testing.assert_allclose(got.reshape(want.shape), want, atol=atol, err_msg=f"episode {e} {slot}")


def test_list_datasets_and_a_wrong_name(tmp_path):
    r = cli("synth", "--list-datasets")
    assert r.returncode == 0, r.stderr
    for name in REPLICAS:
        assert name in r.stdout
    bad = cli("synth", str(tmp_path / "x"), "--dataset", "open_x")
    assert bad.returncode == 2 and "unknown dataset 'open_x'" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "x").exists()


def test_the_abc_replica_has_the_published_layout(abc):
    from adapters.video import file_codec

    src = abc[0] / "source"
    info = json.loads((src / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 30 and info["total_episodes"] == EPISODES
    names = info["features"]["observation.state"]["names"]
    assert names[6] == "left_gripper" and names[13] == "right_gripper" and len(names) == 14
    assert info["features"]["action"]["names"] == names
    views = [k for k, v in info["features"].items() if v["dtype"] == "video"]
    assert views == [
        "observation.images.top",
        "observation.images.left_wrist",
        "observation.images.right_wrist",
    ]
    for v in views:
        f = src / f"videos/{v}/chunk-000/file-000.mp4"
        assert file_codec(f)[0] == "av1" and info["features"][v]["shape"] == [224, 224, 3]
    eps = pq.read_table(src / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["length"] for e in eps] == [int(SECONDS["abc130k"] * 30)] * EPISODES
    assert eps[1]["videos/observation.images.top/from_timestamp"] == pytest.approx(SECONDS["abc130k"])
    assert pq.read_table(src / "meta/tasks.parquet").column_names == ["task_index", "__index_level_0__"]


def test_the_shipped_abc_contract_converts_its_replica_to_the_truth(abc):
    """Joints by the port's own names, both arms' TCP by FK (flange + 0.1347 m) in their placed bases,
    the gripper as 0 = closed .. 1 = open with its overshoot clipped; no gripper finding anywhere."""
    _, out, rows, truth = abc
    slots = ["left.joints", "right.joints", "left.gripper", "right.gripper", "left.eef_pos", "right.eef_pos"]
    for e in (0, 1, 3):
        assert rows[e]["status"] == "retained", rows[e]
        assert rows[e]["retained_stop"] - rows[e]["retained_start"] >= int(SECONDS["abc130k"] * 30) - 2
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)
        assert "t1_gripper_range" not in codes(rows[e])


def test_abc_zero_filled_arm_state_is_found_and_masked(abc):
    """The exporter's zero fill of a missing /right-arm-state: the right arm's state slots are masked for
    that episode with a finding naming the field, the rest of the episode is kept."""
    _, out, rows, truth = abc
    e = 2
    assert "zero_filled_topic" in truth["episodes"][e]["quirks"]
    (f,) = findings(rows[e], "t1_zero_filled")
    assert "right_q" in f["message"] and "exactly 0" in f["message"], f["message"]
    assert rows[e]["status"] == "retained", rows[e]
    t = ondisk.episode_table(out, rows[e]["episode_index"])
    mask = np.asarray(t.column("observation.state_mask")[0].as_py(), dtype=bool)
    assert not mask[LAY.slice("right.joints")].any() and not mask[LAY.slice("right.eef_pos")].any()
    assert mask[LAY.slice("left.joints")][:6].all()
    _assert_truth(out, rows, truth, e, ["left.joints", "left.eef_pos"], atol=2e-5)
    for k in (0, 1, 3):
        assert "t1_zero_filled" not in codes(rows[k])
    summary = json.loads((out / "meta/plan_summary.json").read_text())
    assert summary["masked_by_detector"] == {"t1_zero_filled": 1}  # episodes, not the 15 slots masked


def test_abc_gripper_overshoot_is_flagged_without_its_tolerance(abc, tmp_path):
    """Ignoring the overshoot (the default 2 % tolerance) flags the open frames of every episode."""
    src = abc[0]
    rows = plan_rows(_edited(src, "  tolerance: 0.05\n", ""), tmp_path / "o")
    for r in rows:
        (f, *_) = findings(r, "t1_gripper_range")
        assert "1.03" in f["message"] and "tolerance" in f["message"], f["message"]


def test_the_shipped_droid_contract_converts_its_replica_to_the_truth(droid):
    """Joints by the port's `axes` names onto the Panda's URDF joints, the flange pose from
    cartesian_position (extrinsic xyz Euler) agreeing with FK, the gripper inverted (1 = closed), and the
    idle prefix trimmed by Tier 3."""
    _, out, rows, truth = droid
    for e, row in enumerate(rows):
        assert row["status"] == "retained", row
        idle = truth["episodes"][e]["idle_frames"]
        assert idle - 2 <= row["retained_start"] <= idle + 1, (row["retained_start"], idle)
        assert "t1_fk_disagreement" not in codes(row)
        _assert_truth(out, rows, truth, e, ["right.joints", "right.gripper", "right.eef_pos"], atol=2e-5)
        _assert_truth(out, rows, truth, e, ["right.eef_rot6d"], atol=2e-5)


@pytest.mark.parametrize(
    "old, new, what",
    [
        ("frame: extrinsic", "frame: intrinsic", "the Euler angles read as intrinsic XYZ"),
        (
            "link: panda_link8",
            "link: panda_link7",
            "the pose taken for the last joint's link, not the flange",
        ),
    ],
)
def test_a_droid_contract_that_ignores_the_pose_convention_fails_the_fk_check(
    droid, tmp_path, old, new, what
):
    rows = plan_rows(_edited(droid[0], old, new), tmp_path / "o")
    hit = [r for r in rows if findings(r, "t1_fk_disagreement")]
    assert len(hit) == len(rows), (what, [codes(r) for r in rows])


def test_a_start_between_keyframes_moves_to_the_next_one_so_the_views_are_copied(droid, tmp_path):
    """DROID's idle second trimmed ends on frame 15, between the AV1 keyframes (g = 2): the start moves one
    frame on (t3_keyframe_start, in the manifest) and every view is stream-copied, not re-encoded. With
    the shift bounded to 0 the start stays and the views are encoded, as before."""
    src, out, rows, _ = droid
    for r in rows:
        (f,) = findings(r, "t3_keyframe_start")
        assert r["retained_start"] % 2 == 0 and f["value"] == 1 and "stream-copied" in f["message"], r
    info = json.loads((out / "meta/info.json").read_text())
    views = [f["info"] for f in info["features"].values() if f["dtype"] == "video"]
    assert views and all(v.get("video.copied") is True and "video.g" not in v for v in views), views
    text = (src / "contract.yaml").read_text() + "tiers:\n  keyframe_shift_max_frames: 0\n"
    (src / "no_shift.yaml").write_text(text)
    rows0 = convert(src / "no_shift.yaml", tmp_path / "o")
    assert [r["retained_start"] for r in rows0] == [r["retained_start"] - 1 for r in rows]
    assert not any(findings(r, "t3_keyframe_start") for r in rows0)
    info = json.loads((tmp_path / "o/meta/info.json").read_text())
    assert all(f["info"].get("video.g") == 2 for f in info["features"].values() if f["dtype"] == "video")
    for ds in (out, tmp_path / "o"):
        r = subprocess.run([sys.executable, "-m", "validator.cli", str(ds)], capture_output=True, text=True)
        assert r.returncode == 0, r.stdout[-2000:]


@pytest.fixture(scope="module")
def robocoin(tmp_path_factory):
    return converted(tmp_path_factory, "robocoin_realman", EPISODES, 3)


def test_the_robocoin_replica_keeps_the_early_releases_spelling(robocoin):
    """`states`/`actions` and their `name` key, right arm first, as the verbatim info.json in
    ../shared/corpus-schemas/robocoin has them; per-episode files of v2.1, H.264."""
    from adapters.video import file_codec

    src = robocoin[0] / "source"
    info = json.loads((src / "meta/info.json").read_text())
    published = json.loads(
        (
            Path(__file__).parents[2] / "../shared/corpus-schemas/robocoin/example_dataset_1/meta/info.json"
        ).read_text()
    )
    for key in ("codebase_version", "robot_type", "fps", "data_path", "video_path"):
        assert info[key] == published[key], key
    assert list(info["features"]) == list(published["features"])
    for key in ("states", "actions"):
        assert info["features"][key]["name"] == published["features"][key]["name"]
        assert "names" not in info["features"][key]
    assert file_codec(src / "videos/chunk-000/observation.images.cam_high/episode_000000.mp4")[0] == "h264"
    assert len((src / "meta/episodes.jsonl").read_text().splitlines()) == EPISODES


def test_the_shipped_robocoin_contract_converts_its_replica_to_the_truth(robocoin):
    """Both arms by the `name` list (right first in the file), the recorded xyzw flange pose agreeing with
    FK in each arm's base, the gripper joint's 0..0.8 rad onto 0..1."""
    _, out, rows, truth = robocoin
    slots = ["left.joints", "right.joints", "left.gripper", "right.gripper", "left.eef_pos", "right.eef_pos"]
    for e in range(EPISODES):
        assert "t1_fk_disagreement" not in codes(rows[e]) and "t1_zero_slot" not in codes(rows[e])
        _assert_truth(out, rows, truth, e, slots + ["left.eef_rot6d", "right.eef_rot6d"], atol=2e-5)


def test_a_robocoin_contract_reading_the_quaternion_as_wxyz_fails_the_fk_check(robocoin, tmp_path):
    rows = plan_rows(_edited(robocoin[0], "order: xyzw", "order: wxyz"), tmp_path / "o")  # both arms
    assert all(findings(r, "t1_fk_disagreement") for r in rows), [codes(r) for r in rows]


def test_reading_the_padded_seventh_joint_as_an_rm75_is_loud(robocoin, tmp_path):
    """The metadata lists 7 joints per arm of an RM65-B (6-DoF): a contract that believes it and maps
    joint 7 onto an RM75 gets t1_zero_slot (the joint never leaves 0) and t1_fk_disagreement (the recorded
    flange is not an RM75's)."""
    from dataengine.synth.replicas.motion import urdf

    src = robocoin[0]
    text = (
        (src / "contract.yaml").read_text().replace("urdf: robot.urdf", f"urdf: {urdf('realman/rm_75.urdf')}")
    )
    for side in ("right", "left"):
        old = f"    - {side}_arm_joint_6\n  urdf_joints:\n  - joint1\n  - joint2\n  - joint3\n  - joint4\n  - joint5\n  - joint6\n"
        assert old in text, old
        text = text.replace(
            old, old.replace("_6\n  urdf", f"_6\n    - {side}_arm_joint_7\n  urdf") + "  - joint7\n"
        )
    p = src / "rm75.yaml"
    p.write_text(text)
    rows = plan_rows(p, tmp_path / "o")
    for r in rows:
        zero = findings(r, "t1_zero_slot")
        assert zero and "joints.6" in zero[0]["message"], codes(r)
        assert findings(r, "t1_fk_disagreement"), codes(r)


@pytest.fixture(scope="module")
def interndata(tmp_path_factory):
    return converted(tmp_path_factory, "interndata_franka", EPISODES, 4)


def test_interndata_gripper_units_are_told_per_episode(interndata):
    """Metres in episodes 0 and 2, 0..1 in 1 (recorded as its alternative), and 3, which fits both and
    opens 3 % of 0..1 (or 38 % of 0.08 m), masked: every other slot of it kept."""
    _, out, rows, truth = interndata
    for e in (0, 1, 2):
        _assert_truth(out, rows, truth, e, ["right.joints", "right.gripper", "right.eef_pos"], atol=2e-5)
    assert not findings(rows[0], "t1_gripper_encoding") and not findings(rows[2], "t1_gripper_encoding")
    (alt, *_) = findings(rows[1], "t1_gripper_encoding")
    assert "read as its alternative 1 0..1" in alt["message"], alt["message"]
    masked = findings(rows[3], "t1_gripper_encoding")
    assert {m["masked"][0][0] for m in masked} == {"state", "action"}, masked
    assert "cannot be told" in masked[0]["message"] and "m 0..0.08, 1 0..1" in masked[0]["message"]
    t = ondisk.episode_table(out, rows[3]["episode_index"])
    mask = np.asarray(t.column("observation.state_mask")[0].as_py(), dtype=bool)
    assert not mask[LAY.slice("right.gripper")].any() and mask[LAY.slice("right.joints")][:7].all()
    _assert_truth(out, rows, truth, 3, ["right.joints", "right.eef_pos"], atol=2e-5)


def test_an_interndata_contract_with_one_gripper_unit_is_loud(interndata, tmp_path):
    """Without the alternative, the 0..1 episode leaves the 0..0.08 m range by far more than a tolerance."""
    rows = plan_rows(_edited(interndata[0], "  alternatives:\n  - unit: '1'\n    closed: 0.0\n    open: 1.0\n", ""),
                      tmp_path / "o")  # fmt: skip
    (f, *_) = findings(rows[1], "t1_gripper_range")
    assert "a likely unit or range error" in f["message"], f["message"]
    assert not findings(rows[0], "t1_gripper_range")


def test_a_corpus_of_every_replica_builds_validates_mixes_and_reports(tmp_path):
    """`synth --dataset all` and `corpus build`, as `make demo-paper-corpus` runs them: each profile read
    by its shipped contract, validated, mixed, and one row per embodiment in the report."""
    r = cli("synth", str(tmp_path / "p"), "--dataset", "all", "--episodes", "1", "--duration", "8")
    assert r.returncode == 0, r.stderr
    r = cli("corpus", "build", str(tmp_path / "p" / "corpus.yaml"))
    assert r.returncode == 0, r.stdout + r.stderr
    corpus = tmp_path / "p" / "corpus"
    mix = json.loads((corpus / "mixture.json").read_text())
    assert (
        len(mix["profiles"])
        == len(corpus_replicas())
        == len(REPLICAS) - 2  # the raw releases (ABC-130k MCAP, DROID RLDS) left out
        and abs(sum(p["probability"] for p in mix["profiles"]) - 1) < 1e-9
    )
    for name in (q["profile"] for q in mix["profiles"]):  # each contract's name
        report = json.loads((corpus / "validation" / f"{name}.json").read_text())
        assert report["ok"] and report["episodes_checked"] == 1, (name, report["failures"])
    page = (corpus / "report" / "index.html").read_text()
    for emb in (
        "abc_yam_bimanual",
        "droid_franka",
        "robocoin_realman",
        "interndata_franka",
        *(f"interndata_{r}" for r in DUAL),
        "behavior_r1_pro",
        "hiw500_g1",
        "galaxea_r1_lite",
        "agibot_g2",
        "agibot_g1",
        "realsource_rs02",
        "robocoin_split_aloha",
        "interndata_real_genie1",
    ):
        assert emb in page.split("<h2>Embodiments</h2>")[1].split("<h2>")[0], emb


def test_the_paper_corpus_recipe_names_shipped_contracts_and_waits_for_the_downloads():
    """contracts/corpora/mmabc.yaml: every contract it names exists; what is missing is the data, said
    one line per source."""
    from dataengine.base.errors import ContractError
    from dataengine.base.paths import contracts_dir
    from dataengine.corpus.spec import load_corpus

    with pytest.raises(ContractError) as e:
        load_corpus(contracts_dir() / "corpora" / "mmabc.yaml")
    lines = str(e.value).splitlines()
    assert lines and all("no such source" in line for line in lines), lines


@pytest.fixture(scope="module")
def galaxea(tmp_path_factory):
    return converted(tmp_path_factory, "galaxea", 3, 5)


def test_the_shipped_galaxea_contract_converts_its_replica_to_the_truth(galaxea):
    """float64 split keys at 15 fps; the state arm's first 6 of 7 values; the torso in the FK chain of both
    TCPs; the 0..100 gripper onto 0..1; the velocities agree with the positions (t1_joint_velocity)."""
    src, out, rows, truth = galaxea
    schema = pq.read_schema(src / "source/data/chunk-000/episode_000000.parquet")
    assert str(schema.field("observation.state.left_arm").type) == "fixed_size_list<element: double>[7]"
    assert json.loads((src / "source/meta/info.json").read_text())["fps"] == 15
    slots = [
        "left.joints",
        "right.joints",
        "body.torso",
        "left.gripper",
        "right.gripper",
        "left.eef_pos",
        "right.eef_pos",
    ]
    for e in range(3):
        assert not {"t1_joint_velocity", "t1_gripper_range", "t1_joint_limits"} & codes(rows[e]), codes(
            rows[e]
        )
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)


@pytest.mark.parametrize(
    "old, new, code",
    [
        (  # the velocities read one entry further on
            "    - 0\n    - 1\n    - 2\n    - 3\n    - 4\n    - 5\n    unit: rad/s",
            "    - 1\n    - 2\n    - 3\n    - 4\n    - 5\n    - 6\n    unit: rad/s",
            "t1_joint_velocity",
        ),
        ("open: 100.0", "open: 1.0", "t1_gripper_range"),  # the gripper taken for 0..1
    ],
)
def test_a_galaxea_contract_that_misreads_its_split_keys_is_loud(galaxea, tmp_path, old, new, code):
    rows = plan_rows(_edited(galaxea[0], old, new), tmp_path / "o")
    assert all(findings(r, code) for r in rows), [codes(r) for r in rows]


@pytest.fixture(scope="module", params=DUAL)
def dual(request, tmp_path_factory):
    name = f"interndata_{request.param}"
    tmp = tmp_path_factory.mktemp(name)
    write_replica(tmp / "src", name, 3, seed=6, duration_s=SECONDS[name])
    rows = convert(tmp / "src" / "contract.yaml", tmp / "out")
    return request.param, tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def test_the_interndata_dual_arm_replicas_have_the_cards_keys(dual):
    robot, src, *_ = dual
    info = json.loads((src / "source/meta/info.json").read_text())
    n = 7 if robot == "genie1" else 6
    assert info["codebase_version"] == "v2.1" and info["fps"] == 30 and info["robot_type"] == robot
    for kind in ("states", "actions"):
        for side in ("left", "right"):
            assert info["features"][f"{kind}.{side}_joint.position"]["shape"] == [n]
            assert info["features"][f"{kind}.{side}_tcp_to_robot_pose"]["shape"] == [7]
    views = [k for k, v in info["features"].items() if v["dtype"] == "video"]
    assert views == ["images.rgb.head", "images.rgb.hand_left", "images.rgb.hand_right"]
    first = pq.read_table(src / "source/data/chunk-000/episode_000000.parquet")
    quat = np.asarray(first.column("states.left_tcp_to_robot_pose").to_pylist())[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-6)


def test_the_shipped_interndata_dual_arm_contracts_convert_their_replicas_to_the_truth(dual):
    """Both arms' joints, the wxyz TCP pose agreeing with FK (genie1: through its body at 0; the two-arm
    rigs: each in its placed base), and each robot's own gripper encoding onto 0..1."""
    robot, _, out, rows, truth = dual
    slots = [f"{s}.{k}" for s in ("left", "right") for k in ("joints", "gripper", "eef_pos", "eef_rot6d")]
    for e, row in enumerate(rows):
        assert row["status"] == "retained", row
        assert not codes(row), (robot, codes(row))  # clean data: not one finding
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)


def test_an_interndata_dual_arm_contract_reading_the_quaternion_as_xyzw_fails_the_fk_check(dual, tmp_path):
    rows = plan_rows(_edited(dual[1], "order: wxyz", "order: xyzw"), tmp_path / "o")  # both arms
    assert all(findings(r, "t1_fk_disagreement") for r in rows), [codes(r) for r in rows]


# another robot's gripper encoding under the same key: (old, new, whether the numbers can show it)
SWAPS = {
    "split_aloha": ("open: 0.1", "open: 0.088", True),  # the Lift2's 0.088 m for the Piper's 0.10 m
    "genie1": ("unit: '1'\n  closed: 0.4\n  open: 1.0", "unit: m\n  closed: 0.0\n  open: 0.1", True),
    "lift2": ("open: 0.088", "open: 0.1", False),  # the Piper's 0.10 m: 0..0.088 stays inside it
}


def test_an_interndata_gripper_encoding_copied_from_another_robot(dual, tmp_path):
    """Read with another robot's encoding, a gripper that leaves the range by more than the tolerance fails
    t1_gripper_range on every episode; one that stays inside it (Lift2 read as the Piper's, as genie1's
    0.4..1.0 would be as 0..1) cannot be seen in the numbers: `dataengine audit` shows the range to check."""
    robot, src = dual[0], dual[1]
    old, new, loud = SWAPS[robot]
    rows = plan_rows(_edited(src, old, new), tmp_path / "o")
    for r in rows:
        hits = findings(r, "t1_gripper_range")
        assert bool(hits) == loud, (robot, codes(r))
        assert all("leave the declared closed" in f["message"] for f in hits), hits


@pytest.fixture(scope="module")
def behavior(tmp_path_factory):
    return converted(tmp_path_factory, "behavior_2026", 3, 8)


def test_the_behavior_replica_has_the_2026_layout(behavior):
    src = behavior[0] / "source"
    info = json.loads((src / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["robot_type"] == "R1Pro" and info["fps"] == 30
    assert info["features"]["observation.state"] == {"dtype": "float32", "shape": [61], "names": None}
    assert info["features"]["action"] == {"dtype": "float32", "shape": [23], "names": None}
    rows = pq.read_table(src / "data/chunk-000/file-000.parquet").slice(0, 5)
    act = np.asarray(rows.column("action").to_pylist())
    assert np.all(np.abs(act[:, :3]) <= 1) and np.all(np.abs(act[:, [14, 22]]) <= 1)  # normalised commands


def test_the_shipped_behavior_contract_converts_its_replica_to_the_truth(behavior):
    """The 61 values by index: trunk and both arms with their measured velocities (t1_joint_velocity
    quiet), the xyzw EEF pose in the root agreeing with FK through the moving trunk, one finger's 0..0.05 m
    onto 0..1, the base twist."""
    _, out, rows, truth = behavior
    slots = ["body.torso", "body.base_vel"] + [
        f"{s}.{k}" for s in ("left", "right") for k in ("joints", "gripper", "eef_pos", "eef_rot6d")
    ]
    for e, row in enumerate(rows):
        assert row["status"] == "retained", row
        assert not codes(row), codes(row)  # clean data: not one finding
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)


def test_the_behavior_base_command_is_scaled_to_metres_per_second(behavior):
    """action[t] = the twist of state t + 1: vx, vy at 0.75 m/s per unit command, wz at 1 rad/s."""
    _, out, rows, truth = behavior
    row = rows[0]
    a, b = row["retained_start"], row["retained_stop"]
    act = ondisk.vectors(ondisk.episode_table(out, row["episode_index"]), "action")
    want = np.asarray(truth["episodes"][0]["state"]["body.base_vel"])[a + 1 : b]
    np.testing.assert_allclose(act[: len(want), LAY.slice("body.base_vel")], want, atol=2e-6)


def test_a_behavior_contract_reading_the_quaternion_as_wxyz_fails_the_fk_check(behavior, tmp_path):
    rows = plan_rows(_edited(behavior[0], "order: xyzw", "order: wxyz"), tmp_path / "o")  # both arms
    assert all(findings(r, "t1_fk_disagreement") for r in rows), [codes(r) for r in rows]


def test_a_behavior_select_one_block_off_is_refused_by_contract_check(behavior):
    """The arm's qvel block (10:17) read as its positions: two fields on the same 7 values, refused when
    the contract is loaded, one line per overlap naming the file, the line and both fields."""
    old = "select:\n    indices:\n    - 3\n    - 4\n    - 5\n    - 6\n    - 7\n    - 8\n    - 9\n"
    new = "select:\n    indices:\n" + "".join(f"    - {k}\n" for k in range(10, 17))
    p = _edited(behavior[0], old, new, 1)
    r = cli("contract", "check", str(p))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stdout + r.stderr
    assert f"{p.name}:" in r.stderr and "is also read by 'left_q'" in r.stderr, r.stderr
    assert "a select shifted into its neighbour's columns" in r.stderr


def test_behavior_data_from_before_the_tag_fails_the_velocity_check(behavior, tmp_path):
    """#2325: before the v3.0 tag the trunk and arm qvel were not velocities. Planted here by writing the
    positions into the velocity slots of a copy: every episode rejected by t1_joint_velocity, naming the
    fields whose positions and "velocities" disagree (both arms among them)."""
    import shutil

    import pyarrow as pa

    src = tmp_path / "src"
    shutil.copytree(behavior[0], src)
    f = src / "source/data/chunk-000/file-000.parquet"
    t = pq.read_table(f)
    st = np.asarray(t.column("observation.state").to_pylist(), dtype=np.float32)
    st[:, 57:61] = st[:, 53:57]  # trunk
    st[:, 10:17] = st[:, 3:10]  # left arm
    st[:, 35:42] = st[:, 28:35]  # right arm
    col = pa.FixedSizeListArray.from_arrays(pa.array(st.ravel()), 61)
    pq.write_table(t.set_column(t.column_names.index("observation.state"), "observation.state", col), f)
    rows = plan_rows(src / "contract.yaml", tmp_path / "o")
    seen = set()
    for r in rows:
        names = {m["message"].split(" positions travel")[0] for m in findings(r, "t1_joint_velocity")}
        assert r["reason"] == "t1_joint_velocity" and names <= {"trunk", "left_q", "right_q"}, (names, r)
        seen |= names
    assert {"left_q", "right_q"} <= seen, seen


def test_the_2025_state_layout_on_2026_data_is_one_clear_error(behavior, tmp_path):
    """The 2025 release's 256-value indices (arm_left_qpos 158:165) on a 61-value state: every episode
    rejected, naming the field and the width, and nothing written."""
    old = "    - 3\n    - 4\n    - 5\n    - 6\n    - 7\n    - 8\n    - 9\n"
    new = "".join(f"    - {k}\n" for k in range(158, 165))
    rows = plan_rows(_edited(behavior[0], old, new, 1), tmp_path / "o")
    for r in rows:
        assert r["status"] == "rejected", r
        msg = " ".join(f["message"] for f in json.loads(r["findings"]))
        assert "left_q" in msg and "61" in msg, msg


@pytest.fixture(scope="module")
def hiw(tmp_path_factory):
    return converted(tmp_path_factory, "hiw500", 2, 9)


def test_the_hiw500_replica_has_the_published_layout(hiw):
    src = hiw[0] / "source"
    info = json.loads((src / "meta/info.json").read_text())
    assert info["robot_type"] == "unitree_g1" and info["codebase_version"] == "v3.0"
    names = info["features"]["observation.state"]["names"]
    assert len(names) == 29 and names[21] == "kLeftWristyaw.q" and names[-1] == "kRightWristYaw.q"
    assert info["features"]["action"]["names"][:3] == ["pivot_vx", "pivot_vy", "pivot_vyaw"]
    assert info["features"]["language_events"]["dtype"] == "language"
    head = info["features"]["observation.images.head"]["shape"]
    assert head[1] == 2 * info["features"]["observation.images.left_wrist"]["shape"][1]  # the packed pair
    events = pq.read_table(src / "data/chunk-000/file-000.parquet").column("language_events").to_pylist()
    assert events[0] == "subtask 0" and events[1] == ""


def test_the_shipped_hiw500_contract_converts_its_replica_to_the_truth(hiw):
    """Waist and arms by the released names (the typo included), both wrists by FK from the pelvis, the
    next frame's joints as the action; the one finding is the last frame, which has no next state."""
    _, out, rows, truth = hiw
    slots = ["body.torso"] + [
        f"{s}.{k}" for s in ("left", "right") for k in ("joints", "eef_pos", "eef_rot6d")
    ]
    for e, row in enumerate(rows):
        assert row["status"] == "retained" and codes(row) <= {"t2_unsynced"}, (row, codes(row))
        n = len(truth["episodes"][e]["state"]["left.joints"])
        assert (row["retained_start"], row["retained_stop"]) == (0, n - 1)
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)
        act = ondisk.vectors(ondisk.episode_table(out, row["episode_index"]), "action")
        want = np.asarray(truth["episodes"][e]["state"]["left.joints"])[1:n]
        np.testing.assert_allclose(act[:, LAY.slice("left.joints")], want, atol=2e-5)


def test_the_hiw500_primary_view_is_the_left_image_of_the_pair(hiw):
    """The crop keeps the left half: each written frame is nearer the left image than the right one."""
    from dataengine.synth.pattern import render_frame

    out = hiw[1]
    info = json.loads((out / "meta/info.json").read_text())
    h, w = info["features"]["observation.images.primary"]["shape"][:2]
    assert (h, w) == (120, 160)
    frames, _ = ondisk.episode_frames(out, 0, "primary")
    for k in (0, 50, 150):
        got = frames[k].to_ndarray(format="bgr24").astype(float)
        left = np.abs(got - render_frame(k, w, h, "primary")).mean()
        right = np.abs(got - render_frame(k, w, h, "aux")).mean()
        assert left < 8 and right > 4 * left, (k, left, right)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("kLeftWristyaw.q", "kLeftWristYaw.q", "name(s) kLeftWristYaw.q not in its feature names"),
        (  # no crop: the packed pair itself as the primary view
            "  crop:\n    x: 0\n    y: 0\n    width: 160\n    height: 120\n",
            "",
            "its 320 x 120 frames are two views of one scene side by side",
        ),
    ],
)
def test_a_hiw500_contract_that_misses_a_quirk_rejects_every_episode_saying_why(
    hiw, tmp_path, old, new, message
):
    """The typo "corrected", or no crop (t0_camera_stereo_pair): every episode rejected with one message
    naming the field (or camera) and what to check; `convert` exits 1."""
    p = _edited(hiw[0], old, new, 1)
    r = cli("convert", str(p), "-o", str(tmp_path / "o"), "--workers", "1")
    assert r.returncode == 1 and "no episode retained" in r.stderr and "Traceback" not in r.stderr, r.stderr
    rows = pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist()
    for row in rows:
        assert row["status"] == "rejected", row
        assert any(message in f["message"] for f in json.loads(row["findings"])), row["findings"]


def test_a_hiw500_crop_off_the_frame_is_refused_before_anything_is_written(hiw, tmp_path):
    """The shipped crop (the published 640 x 480 half) on the replica's quarter-size head: info.json gives
    the frame size, so the plan refuses it in one line, exit 2, nothing written."""
    from dataengine.synth.replicas import contract_path

    r = cli("convert", str(contract_path("hiw500")), str(hiw[0] / "source"), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "cameras[0].crop x 0..640, y 0..480 leaves observation.images.head's 320 x 120 frames" in line, (
        line
    )
    assert not (tmp_path / "o").exists()


def test_a_crop_off_the_frame_where_no_size_is_declared_rejects_each_episode_in_pass_2(hiw, tmp_path):
    """Without a declared shape (here info.json's removed from a copy) the plan cannot tell; pass 2 decodes
    the frames and rejects each episode naming the camera and the crop."""
    import shutil

    src = tmp_path / "src"
    shutil.copytree(hiw[0], src)
    info = json.loads((src / "source/meta/info.json").read_text())
    info["features"]["observation.images.head"].pop("shape")
    (src / "source/meta/info.json").write_text(json.dumps(info))
    p = _edited(src, "  crop:\n    x: 0\n", "  crop:\n    x: 200\n", 1)
    r = cli("convert", str(p), "-o", str(tmp_path / "o"), "--workers", "1")
    assert r.returncode == 1 and "no episode retained" in r.stderr, r.stdout + r.stderr
    for row in pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist():
        assert row["status"] == "rejected" and row["reason"] == "t0_unreadable", row
        assert "crop x 200..360, y 0..120 leaves its 320 x 120 frames" in row["findings"]
