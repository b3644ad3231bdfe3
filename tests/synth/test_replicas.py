"""Replicas of the paper corpus's public datasets (`dataengine synth --dataset`): each is written in its
source's published layout, its shipped contract (contracts/corpus/) converts it to the ground truth, and
each documented quirk is tested both ways where the data can tell: handled by the shipped contract, loud
when a contract ignores it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from dataengine.core.layout import canonical_layout
from dataengine.synth.replicas import REPLICAS, write_replica

LAY = canonical_layout()
pytestmark = pytest.mark.slow  # replicas written and converted: make test-fast leaves them out
EPISODES = 4
# seconds per episode: DROID's idle first second trimmed, it still beats min_length_steps
SECONDS = {"abc130k": 6.0, "droid": 10.0, "robocoin_realman": 6.0, "interndata_franka": 6.0, "galaxea": 8.0}
DUAL = ("genie1", "lift2", "split_aloha")  # InternData-A1's simulated two-arm robots
SECONDS.update({f"interndata_{r}": 6.0 for r in DUAL}, behavior_2026=6.0, hiw500=6.0)
# the later replicas are shorter: every second is CPU in `make test`
SECONDS.update({k: 4.0 for k in ("agibot_2026", "realsource", "agibot_beta", "robocoin_split_aloha")})
SECONDS.update({k: 4.0 for k in ("interndata_real_genie1", "behavior_2025", "hy_embodied")})


@pytest.fixture(autouse=True)
def _urdfs(shared_data):
    """The URDFs are in ../shared/data: the shared_data fixture skips with its reason when it is absent."""


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


def _convert(contract: Path, out: Path) -> list[dict]:
    r = _cli("convert", str(contract), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stdout + r.stderr
    return pq.read_table(out / "meta/manifest.parquet").to_pylist()


def _plan_rows(contract: Path, out: Path) -> list[dict]:
    from dataengine.passes.plan import plan

    plan(contract, out, workers=1)
    return pq.read_table(out / "meta/manifest.parquet").to_pylist()


def _codes(row: dict) -> set[str]:
    return {f["code"] for f in json.loads(row["findings"])}


def _findings(row: dict, code: str) -> list[dict]:
    return [f for f in json.loads(row["findings"]) if f["code"] == code]


def _edited(src: Path, old: str, new: str, count: int = -1) -> Path:
    """The replica's contract with `old` replaced by `new` (every occurrence unless `count`)."""
    text = (src / "contract.yaml").read_text()
    assert old in text, old
    p = src / f"edited_{abs(hash((old, new)))}.yaml"
    p.write_text(text.replace(old, new, count))
    return p


@pytest.fixture(scope="module")
def abc(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("abc")
    write_replica(tmp / "src", "abc130k", EPISODES, seed=1, duration_s=SECONDS["abc130k"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


@pytest.fixture(scope="module")
def droid(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("droid")
    write_replica(tmp / "src", "droid", EPISODES, seed=2, duration_s=SECONDS["droid"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def _state(out: Path, episode: int) -> np.ndarray:
    import ondisk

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
    r = _cli("synth", "--list-datasets")
    assert r.returncode == 0, r.stderr
    for name in REPLICAS:
        assert name in r.stdout
    bad = _cli("synth", str(tmp_path / "x"), "--dataset", "open_x")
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
        assert "t1_gripper_range" not in _codes(rows[e])


def test_abc_zero_filled_arm_state_is_found_and_masked(abc):
    """The exporter's zero fill of a missing /right-arm-state: the right arm's state slots are masked for
    that episode with a finding naming the field, the rest of the episode is kept."""
    _, out, rows, truth = abc
    e = 2
    assert "zero_filled_topic" in truth["episodes"][e]["quirks"]
    (f,) = _findings(rows[e], "t1_zero_filled")
    assert "right_q" in f["message"] and "exactly 0" in f["message"], f["message"]
    assert rows[e]["status"] == "retained", rows[e]
    import ondisk

    t = ondisk.episode_table(out, rows[e]["episode_index"])
    mask = np.asarray(t.column("observation.state_mask")[0].as_py(), dtype=bool)
    assert not mask[LAY.slice("right.joints")].any() and not mask[LAY.slice("right.eef_pos")].any()
    assert mask[LAY.slice("left.joints")][:6].all()
    _assert_truth(out, rows, truth, e, ["left.joints", "left.eef_pos"], atol=2e-5)
    for k in (0, 1, 3):
        assert "t1_zero_filled" not in _codes(rows[k])
    summary = json.loads((out / "meta/plan_summary.json").read_text())
    assert summary["masked_by_detector"] == {"t1_zero_filled": 1}  # episodes, not the 15 slots masked


def test_abc_gripper_overshoot_is_flagged_without_its_tolerance(abc, tmp_path):
    """Ignoring the overshoot (the default 2 % tolerance) flags the open frames of every episode."""
    src = abc[0]
    rows = _plan_rows(_edited(src, "  tolerance: 0.05\n", ""), tmp_path / "o")
    for r in rows:
        (f, *_) = _findings(r, "t1_gripper_range")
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
        assert "t1_fk_disagreement" not in _codes(row)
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
    rows = _plan_rows(_edited(droid[0], old, new), tmp_path / "o")
    hit = [r for r in rows if _findings(r, "t1_fk_disagreement")]
    assert len(hit) == len(rows), (what, [_codes(r) for r in rows])


@pytest.fixture(scope="module")
def robocoin(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("robocoin")
    write_replica(tmp / "src", "robocoin_realman", EPISODES, seed=3, duration_s=SECONDS["robocoin_realman"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
        assert "t1_fk_disagreement" not in _codes(rows[e]) and "t1_zero_slot" not in _codes(rows[e])
        _assert_truth(out, rows, truth, e, slots + ["left.eef_rot6d", "right.eef_rot6d"], atol=2e-5)


def test_a_robocoin_contract_reading_the_quaternion_as_wxyz_fails_the_fk_check(robocoin, tmp_path):
    rows = _plan_rows(_edited(robocoin[0], "order: xyzw", "order: wxyz"), tmp_path / "o")  # both arms
    assert all(_findings(r, "t1_fk_disagreement") for r in rows), [_codes(r) for r in rows]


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
    rows = _plan_rows(p, tmp_path / "o")
    for r in rows:
        zero = _findings(r, "t1_zero_slot")
        assert zero and "joints.6" in zero[0]["message"], _codes(r)
        assert _findings(r, "t1_fk_disagreement"), _codes(r)


@pytest.fixture(scope="module")
def interndata(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("interndata")
    write_replica(tmp / "src", "interndata_franka", EPISODES, seed=4, duration_s=SECONDS["interndata_franka"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def test_interndata_gripper_units_are_told_per_episode(interndata):
    """Metres in episodes 0 and 2, 0..1 in 1 (recorded as its alternative), and 3, which fits both and
    opens 3 % of 0..1 (or 38 % of 0.08 m), masked: every other slot of it kept."""
    _, out, rows, truth = interndata
    for e in (0, 1, 2):
        _assert_truth(out, rows, truth, e, ["right.joints", "right.gripper", "right.eef_pos"], atol=2e-5)
    assert not _findings(rows[0], "t1_gripper_encoding") and not _findings(rows[2], "t1_gripper_encoding")
    (alt, *_) = _findings(rows[1], "t1_gripper_encoding")
    assert "read as its alternative 1 0..1" in alt["message"], alt["message"]
    masked = _findings(rows[3], "t1_gripper_encoding")
    assert {m["masked"][0][0] for m in masked} == {"state", "action"}, masked
    assert "cannot be told" in masked[0]["message"] and "m 0..0.08, 1 0..1" in masked[0]["message"]
    import ondisk

    t = ondisk.episode_table(out, rows[3]["episode_index"])
    mask = np.asarray(t.column("observation.state_mask")[0].as_py(), dtype=bool)
    assert not mask[LAY.slice("right.gripper")].any() and mask[LAY.slice("right.joints")][:7].all()
    _assert_truth(out, rows, truth, 3, ["right.joints", "right.eef_pos"], atol=2e-5)


def test_an_interndata_contract_with_one_gripper_unit_is_loud(interndata, tmp_path):
    """Without the alternative, the 0..1 episode leaves the 0..0.08 m range by far more than a tolerance."""
    rows = _plan_rows(_edited(interndata[0], "  alternatives:\n  - unit: '1'\n    closed: 0.0\n    open: 1.0\n", ""),
                      tmp_path / "o")  # fmt: skip
    (f, *_) = _findings(rows[1], "t1_gripper_range")
    assert "a likely unit or range error" in f["message"], f["message"]
    assert not _findings(rows[0], "t1_gripper_range")


def test_a_corpus_of_every_replica_builds_validates_mixes_and_reports(tmp_path):
    """`synth --dataset all` and `corpus build`, as `make demo-paper-corpus` runs them: each profile read
    by its shipped contract, validated, mixed, and one row per embodiment in the report."""
    r = _cli("synth", str(tmp_path / "p"), "--dataset", "all", "--episodes", "1", "--duration", "8")
    assert r.returncode == 0, r.stderr
    r = _cli("corpus", "build", str(tmp_path / "p" / "corpus.yaml"))
    assert r.returncode == 0, r.stdout + r.stderr
    corpus = tmp_path / "p" / "corpus"
    mix = json.loads((corpus / "mixture.json").read_text())
    assert (
        len(mix["profiles"]) == len(REPLICAS)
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
    tmp = tmp_path_factory.mktemp("galaxea")
    write_replica(tmp / "src", "galaxea", 3, seed=5, duration_s=SECONDS["galaxea"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
        assert not {"t1_joint_velocity", "t1_gripper_range", "t1_joint_limits"} & _codes(rows[e]), _codes(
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
    rows = _plan_rows(_edited(galaxea[0], old, new), tmp_path / "o")
    assert all(_findings(r, code) for r in rows), [_codes(r) for r in rows]


@pytest.fixture(scope="module", params=DUAL)
def dual(request, tmp_path_factory):
    name = f"interndata_{request.param}"
    tmp = tmp_path_factory.mktemp(name)
    write_replica(tmp / "src", name, 3, seed=6, duration_s=SECONDS[name])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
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
        assert not _codes(row), (robot, _codes(row))  # clean data: not one finding
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)


def test_an_interndata_dual_arm_contract_reading_the_quaternion_as_xyzw_fails_the_fk_check(dual, tmp_path):
    rows = _plan_rows(_edited(dual[1], "order: wxyz", "order: xyzw"), tmp_path / "o")  # both arms
    assert all(_findings(r, "t1_fk_disagreement") for r in rows), [_codes(r) for r in rows]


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
    rows = _plan_rows(_edited(src, old, new), tmp_path / "o")
    for r in rows:
        hits = _findings(r, "t1_gripper_range")
        assert bool(hits) == loud, (robot, _codes(r))
        assert all("leave the declared closed" in f["message"] for f in hits), hits


@pytest.fixture(scope="module")
def behavior(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("behavior")
    write_replica(tmp / "src", "behavior_2026", 3, seed=8, duration_s=SECONDS["behavior_2026"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
        assert not _codes(row), _codes(row)  # clean data: not one finding
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)


def test_the_behavior_base_command_is_scaled_to_metres_per_second(behavior):
    """action[t] = the twist of state t + 1: vx, vy at 0.75 m/s per unit command, wz at 1 rad/s."""
    import ondisk

    _, out, rows, truth = behavior
    row = rows[0]
    a, b = row["retained_start"], row["retained_stop"]
    act = ondisk.vectors(ondisk.episode_table(out, row["episode_index"]), "action")
    want = np.asarray(truth["episodes"][0]["state"]["body.base_vel"])[a + 1 : b]
    np.testing.assert_allclose(act[: len(want), LAY.slice("body.base_vel")], want, atol=2e-6)


def test_a_behavior_contract_reading_the_quaternion_as_wxyz_fails_the_fk_check(behavior, tmp_path):
    rows = _plan_rows(_edited(behavior[0], "order: xyzw", "order: wxyz"), tmp_path / "o")  # both arms
    assert all(_findings(r, "t1_fk_disagreement") for r in rows), [_codes(r) for r in rows]


def test_a_behavior_select_one_block_off_is_refused_by_contract_check(behavior):
    """The arm's qvel block (10:17) read as its positions: two fields on the same 7 values, refused when
    the contract is loaded, one line per overlap naming the file, the line and both fields."""
    old = "select:\n    indices:\n    - 3\n    - 4\n    - 5\n    - 6\n    - 7\n    - 8\n    - 9\n"
    new = "select:\n    indices:\n" + "".join(f"    - {k}\n" for k in range(10, 17))
    p = _edited(behavior[0], old, new, 1)
    r = _cli("contract", "check", str(p))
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
    rows = _plan_rows(src / "contract.yaml", tmp_path / "o")
    seen = set()
    for r in rows:
        names = {m["message"].split(" positions travel")[0] for m in _findings(r, "t1_joint_velocity")}
        assert r["reason"] == "t1_joint_velocity" and names <= {"trunk", "left_q", "right_q"}, (names, r)
        seen |= names
    assert {"left_q", "right_q"} <= seen, seen


def test_the_2025_state_layout_on_2026_data_is_one_clear_error(behavior, tmp_path):
    """The 2025 release's 256-value indices (arm_left_qpos 158:165) on a 61-value state: every episode
    rejected, naming the field and the width, and nothing written."""
    old = "    - 3\n    - 4\n    - 5\n    - 6\n    - 7\n    - 8\n    - 9\n"
    new = "".join(f"    - {k}\n" for k in range(158, 165))
    rows = _plan_rows(_edited(behavior[0], old, new, 1), tmp_path / "o")
    for r in rows:
        assert r["status"] == "rejected", r
        msg = " ".join(f["message"] for f in json.loads(r["findings"]))
        assert "left_q" in msg and "61" in msg, msg


@pytest.fixture(scope="module")
def hiw(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hiw500")
    write_replica(tmp / "src", "hiw500", 2, seed=9, duration_s=SECONDS["hiw500"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
    import ondisk

    _, out, rows, truth = hiw
    slots = ["body.torso"] + [
        f"{s}.{k}" for s in ("left", "right") for k in ("joints", "eef_pos", "eef_rot6d")
    ]
    for e, row in enumerate(rows):
        assert row["status"] == "retained" and _codes(row) <= {"t2_unsynced"}, (row, _codes(row))
        n = len(truth["episodes"][e]["state"]["left.joints"])
        assert (row["retained_start"], row["retained_stop"]) == (0, n - 1)
        _assert_truth(out, rows, truth, e, slots, atol=2e-5)
        act = ondisk.vectors(ondisk.episode_table(out, row["episode_index"]), "action")
        want = np.asarray(truth["episodes"][e]["state"]["left.joints"])[1:n]
        np.testing.assert_allclose(act[:, LAY.slice("left.joints")], want, atol=2e-5)


def test_the_hiw500_primary_view_is_the_left_image_of_the_pair(hiw):
    """The crop keeps the left half: each written frame is nearer the left image than the right one."""
    import ondisk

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
    r = _cli("convert", str(p), "-o", str(tmp_path / "o"), "--workers", "1")
    assert r.returncode == 1 and "no episode retained" in r.stderr and "Traceback" not in r.stderr, r.stderr
    rows = pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist()
    for row in rows:
        assert row["status"] == "rejected", row
        assert any(message in f["message"] for f in json.loads(row["findings"])), row["findings"]


def test_a_hiw500_crop_off_the_frame_is_refused_before_anything_is_written(hiw, tmp_path):
    """The shipped crop (the published 640 x 480 half) on the replica's quarter-size head: info.json gives
    the frame size, so the plan refuses it in one line, exit 2, nothing written."""
    from dataengine.synth.replicas import contract_path

    r = _cli("convert", str(contract_path("hiw500")), str(hiw[0] / "source"), "-o", str(tmp_path / "o"))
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
    r = _cli("convert", str(p), "-o", str(tmp_path / "o"), "--workers", "1")
    assert r.returncode == 1 and "no episode retained" in r.stderr, r.stdout + r.stderr
    for row in pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist():
        assert row["status"] == "rejected" and row["reason"] == "t0_unreadable", row
        assert "crop x 200..360, y 0..120 leaves its 320 x 120 frames" in row["findings"]


@pytest.fixture(scope="module")
def agibot(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("agibot")
    write_replica(tmp / "src", "agibot_2026", EPISODES, seed=7, duration_s=SECONDS["agibot_2026"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def _yaml_edited(src: Path, tmp_path: Path, edit, sources: str) -> Path:
    """The replica's contract edited as a document (`edit(doc)`), reading `src/sources` from anywhere."""
    import yaml

    doc = yaml.safe_load((src / "contract.yaml").read_text())
    doc["source"]["files"] = [str(src / sources)]
    if doc["source"]["robot"].get("urdf"):
        doc["source"]["robot"]["urdf"] = str(src / "robot.urdf")
    edit(doc)
    p = tmp_path / "edited.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def _names_to_indices(dataset: Path):
    """An edit that turns every selection by name into the positions those names have in `dataset`."""
    from adapters.lerobot import feature_names

    info = json.loads((dataset / "meta/info.json").read_text())
    at = {
        s: {n: k for k, n in enumerate(feature_names(info["features"][s]))}
        for s in ("observation.state", "action")
    }

    def by_index(node, stream=None):
        if isinstance(node, dict):
            stream = node.get("stream", stream)
            names = node.get("names")
            if isinstance(names, list) and stream in at and all(n in at[stream] for n in names):
                node["indices"] = [at[stream][n] for n in node.pop("names")]
            for v in node.values():
                by_index(v, stream)
        elif isinstance(node, list):
            for v in node:
                by_index(v, stream)

    return by_index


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
    import ondisk

    _, out, rows, truth = agibot
    assert [(Path(r["source"]).name, r["episode_key"], r["status"]) for r in rows] == [
        (s, f"episode_{k:06d}", "retained") for s in ("0_1", "2_3") for k in (0, 1)
    ]
    for e, row in enumerate(rows):
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=1e-5, err_msg=f"episode {e} {slot}")
    info = json.loads((out / "meta/info.json").read_text())
    wrist = info["features"]["observation.images.wrist_left"]
    assert wrist["shape"] == [132, 160, 3]
    files = sorted(wrist["info"]["video.files"].items())
    assert [f.get("video.copied", False) for _, f in files] == [True, False], files


def test_an_agibot_2026_contract_with_one_shards_indices_is_loud_on_the_other(agibot, tmp_path):
    """Fixed positions taken from the first shard's map read the second shard's velocities as positions:
    the first shard's episodes pass, the second's are rejected by the joint checks (which of them fires
    first depends on the motion: the velocities' integral, the targets' range, or whose joint they follow)."""
    by_index = _names_to_indices(agibot[0] / "source/task_1001/0_1")
    rows = _plan_rows(_yaml_edited(agibot[0], tmp_path, by_index, "source/task_*/*_*"), tmp_path / "o")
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

    rows = _plan_rows(_yaml_edited(agibot[0], tmp_path, betas, "source/task_*/*_*"), tmp_path / "o")
    for r in rows:  # the out-of-range frames are cut, and what is left of a 4 s episode is too short
        assert r["status"] == "rejected" and r["reason"] in ("t1_gripper_range", "seg_too_short"), r
        assert (
            "raw values -0.91..-0 leave the declared closed 0 / open 1"
            in _findings(r, "t1_gripper_range")[0]["message"]
        )


def test_an_agibot_2026_contract_without_camera_sizes_is_refused_at_plan(agibot, tmp_path):
    """The shards' hand cameras differ in size: without `cameras[].size` the plan refuses in one line,
    naming both shards and the fix, before anything is written."""

    def no_size(doc):
        for cam in doc["cameras"]:
            cam.pop("size")

    p = _yaml_edited(agibot[0], tmp_path, no_size, "source/task_*/*_*")
    r = _cli("convert", str(p), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert (
        "cameras[1] (observation.images.hand_left) is 160 x 132 in" in line and "0_1 but 320 x 264 in" in line
    )
    assert "set cameras[1].size, e.g. {width: 160, height: 132}" in line
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def realsource(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("realsource")
    write_replica(tmp / "src", "realsource", EPISODES, seed=8, duration_s=SECONDS["realsource"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
    import ondisk

    _, out, rows, truth = realsource
    assert [r["status"] for r in rows] == ["retained"] * EPISODES
    assert not any(json.loads(r["findings"]) for r in rows), [r["findings"] for r in rows]
    for e, row in enumerate(rows):
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=1e-5, err_msg=f"episode {e} {slot}")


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
    "edit, codes",
    [(_in_radians, {"t1_joint_limits", "t1_fk_disagreement"}), (_as_xyzw, {"t1_fk_disagreement"})],
    ids=["radians", "xyzw"],
)
def test_a_realsource_contract_that_misreads_a_quirk_rejects_every_episode(realsource, tmp_path, edit, codes):
    """Degrees read as radians break the URDF limits and FK; the quaternion read as xyzw breaks FK on every
    frame, and a rejection for the segment left too short names the finding that cut it."""
    rows = _plan_rows(_yaml_edited(realsource[0], tmp_path, edit, "source/*"), tmp_path / "o")
    for r in rows:
        assert r["status"] == "rejected" and codes <= _codes(r), (r["reason"], _codes(r))
        if r["reason"] == "seg_too_short":
            assert "t1_fk_disagreement flags" in _findings(r, "seg_too_short")[0]["message"], r["findings"]


def test_realsource_positions_from_the_57_value_copy_fail_on_the_71_value_one(realsource, tmp_path):
    """Indices taken from the 57-D copy read the 71-D copy's velocities and end poses 14 values early."""
    by_index = _names_to_indices(realsource[0] / "source/Arrange_the_flowers")
    rows = _plan_rows(_yaml_edited(realsource[0], tmp_path, by_index, "source/*"), tmp_path / "o")
    assert [r["status"] for r in rows] == ["retained", "retained", "rejected", "rejected"]
    for r in rows[2:]:
        assert "t1_fk_disagreement" in _codes(r), r["findings"]


@pytest.fixture(scope="module")
def beta(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("beta")
    write_replica(tmp / "src", "agibot_beta", EPISODES, seed=9, duration_s=SECONDS["agibot_beta"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
    import ondisk

    _, out, rows, truth = beta
    assert [r["status"] for r in rows] == ["retained"] * 3 + ["rejected"]
    assert rows[3]["reason"] == "t0_field_missing" and "has 125 rows, the episode 120" in rows[3]["findings"]
    for e, row in enumerate(rows[:3]):
        assert row["episode_key"] == f"{648640 + e}/proprio_stats" and not json.loads(row["findings"]), row
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=2e-5, err_msg=f"episode {e} {slot}")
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
    rows = _plan_rows(_yaml_edited(beta[0], tmp_path, edit, BETA_FILES), tmp_path / "o")
    for r in rows[:3]:
        assert r["status"] == "rejected", r
        assert any(message in f["message"] for f in _findings(r, code)), (code, r["findings"])


def test_agibot_beta_sidecars_that_are_missing_reject_their_episode_naming_the_file(beta, tmp_path):
    """A task's video deleted, and one episode's record taken out of task_info: each episode concerned is
    rejected with the file in its reason; the others convert."""
    import shutil

    src = tmp_path / "src"
    shutil.copytree(beta[0], src)
    (src / "source/observations/390/648640/videos/head_color.mp4").unlink()
    info = src / "source/task_info/task_390.json"
    info.write_text(json.dumps([r for r in json.loads(info.read_text()) if r["episode_id"] != 648641]))
    rows = _plan_rows(_yaml_edited(src, tmp_path, lambda d: None, BETA_FILES), tmp_path / "o")
    assert [(r["status"], r["reason"]) for r in rows[:3]] == [
        ("rejected", "t0_camera_missing"),
        ("rejected", "t0_unreadable"),
        ("retained", None),
    ]
    assert "videos/head_color.mp4 is missing" in rows[0]["findings"]
    assert "task_390.json: no record with episode_id 648641" in rows[1]["findings"]


@pytest.fixture(scope="module")
def split_aloha(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("robocoin_current")
    write_replica(tmp / "src", "robocoin_split_aloha", 3, seed=10, duration_s=SECONDS["robocoin_split_aloha"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def test_the_shipped_robocoin_split_aloha_contract_converts_its_replica_to_the_truth(split_aloha):
    """The current release's unit-suffixed names, the SDK's extrinsic-xyz Euler flange pose agreeing with
    FK in each arm's base, the 0..1 gripper; the annotation features beside them are not read."""
    import ondisk

    src, out, rows, truth = split_aloha
    info = json.loads((src / "source/meta/info.json").read_text())
    assert info["robot_type"] == "Split_aloha" and info["features"]["subtask_annotation"]["dtype"] == "int32"
    assert info["features"]["observation.state"]["names"][6] == "left_gripper_open"
    assert [r["status"] for r in rows] == ["retained"] * 3 and not any(
        json.loads(r["findings"]) for r in rows
    )
    for e, row in enumerate(rows):
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=1e-5, err_msg=f"episode {e} {slot}")


def test_a_robocoin_split_aloha_contract_with_intrinsic_euler_fails_the_fk_check(split_aloha, tmp_path):
    def intrinsic(doc):
        for f in doc["fields"]:
            if f["kind"] == "pose":
                f["orientation"]["rotation"]["frame"] = "intrinsic"

    for r in _plan_rows(_yaml_edited(split_aloha[0], tmp_path, intrinsic, "source"), tmp_path / "o"):
        assert r["status"] == "rejected" and "t1_fk_disagreement" in _codes(r), r


@pytest.fixture(scope="module")
def real_genie1(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("real_genie1")
    write_replica(
        tmp / "src", "interndata_real_genie1", 3, seed=11, duration_s=SECONDS["interndata_real_genie1"]
    )
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


def test_the_shipped_interndata_real_genie1_contract_reads_the_2d_a2d_features_to_the_truth(real_genie1):
    """The a2d keys as LeRobot features, the end pose's [2, 3] and [2, 4] lists of lists read in their
    flattened order; the flange 0.3 m below FK, the waist as pitch then lift, the two gripper encodings."""
    import ondisk

    src, out, rows, truth = real_genie1
    schema = pq.read_schema(src / "source/data/chunk-000/episode_000000.parquet")
    kind = schema.field("observation.states.end.orientation").type
    assert (kind.list_size, kind.value_type.list_size) == (2, 4)
    assert [r["status"] for r in rows] == ["retained"] * 3 and not any(
        json.loads(r["findings"]) for r in rows
    )
    for e, row in enumerate(rows):
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=2e-5, err_msg=f"episode {e} {slot}")


def test_an_interndata_real_genie1_contract_reading_the_wrong_arm_rows_fails_the_fk_check(
    real_genie1, tmp_path
):
    """The [2, 4] orientation's rows swapped (the right arm's quaternion for the left) breaks FK."""

    def swapped(doc):
        for f in doc["fields"]:
            if f["kind"] == "pose":
                idx = f["orientation"]["indices"]
                f["orientation"]["indices"] = [(k + 4) % 8 for k in idx]

    for r in _plan_rows(_yaml_edited(real_genie1[0], tmp_path, swapped, "source"), tmp_path / "o"):
        assert r["status"] == "rejected" and "t1_fk_disagreement" in _codes(r), r


@pytest.fixture(scope="module")
def behavior_2025(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("behavior_2025")
    write_replica(tmp / "src", "behavior_2025", 3, seed=12, duration_s=SECONDS["behavior_2025"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
    import ondisk

    _, out, rows, truth = behavior_2025
    assert [r["episode_key"] for r in rows] == ["episode_010000", "episode_010001", "episode_010002"]
    assert [r["status"] for r in rows] == ["retained"] * 3 and not any(
        json.loads(r["findings"]) for r in rows
    )
    for e, row in enumerate(rows):
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "action" if slot.startswith("action:") else "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot.split(":")[-1])][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=1e-5, err_msg=f"episode {e} {slot}")
    info = json.loads((out / "meta/info.json").read_text())
    assert info["features"]["observation.images.primary"]["info"]["video.codec"] == "av1"


def test_the_older_258_value_copy_read_with_the_256_contract_is_loud(tmp_path):
    """grasp_left/grasp_right shift everything after 193: the 256 indices then read the wrong blocks, and
    every episode fails FK (and more)."""
    from dataengine.synth.replicas import contract_path
    from dataengine.synth.replicas.behavior_2025 import write_258

    write_258(tmp_path / "src", 2, seed=3, duration_s=4.0)
    r = _cli("plan", str(contract_path("behavior_2025")), str(tmp_path / "src"), "-o", str(tmp_path / "o"))
    assert r.returncode == 1 and "no episode retained of 2" in r.stderr, r.stderr
    for row in pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist():
        assert row["status"] == "rejected" and "t1_fk_disagreement" in _codes(row), row


@pytest.fixture(scope="module")
def hy(tmp_path_factory):
    pytest.importorskip("lance", reason="the [lance] extra is not installed")
    tmp = tmp_path_factory.mktemp("hy")
    write_replica(tmp / "src", "hy_embodied", 3, seed=13, duration_s=SECONDS["hy_embodied"])
    rows = _convert(tmp / "src" / "contract.yaml", tmp / "out")
    return tmp / "src", tmp / "out", rows, json.loads((tmp / "src" / "truth.json").read_text())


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
    import ondisk

    _, out, rows, truth = hy
    assert [r["status"] for r in rows] == ["retained"] * 3
    for row in rows:  # only the last frame (no next state) and stationary end frames are cut
        assert _codes(row) <= {"t2_unsynced", "t3_trim_prefix", "t3_trim_suffix"}, row["findings"]
    for e, row in enumerate(rows):
        a, b = row["retained_start"], row["retained_stop"]
        table = ondisk.episode_table(out, row["episode_index"])
        for slot, want in truth["episodes"][e]["state"].items():
            got = ondisk.vectors(table, "observation.state")
            want = np.asarray(want, dtype=np.float64)[a:b].reshape(b - a, -1)
            got = got[:, LAY.slice(slot)][:, : want.shape[1]]
            np.testing.assert_allclose(got, want, atol=1e-5, err_msg=f"episode {e} {slot}")
    info = json.loads((out / "meta/info.json").read_text())
    assert info["features"]["observation.images.wrist_left"]["shape"] == [60, 106, 3]


def test_a_hy_embodied_contract_reading_the_gripper_in_metres_is_loud(hy, tmp_path):
    def metres(doc):
        for f in doc["fields"]:
            if f["kind"] == "gripper":
                f["unit"], f["closed"] = "m", 0.09

    for r in _plan_rows(_yaml_edited(hy[0], tmp_path, metres, "source/table_000"), tmp_path / "o"):
        assert r["status"] == "rejected" and "t1_gripper_range" in _codes(r), r
