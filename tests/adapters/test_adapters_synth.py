"""Synthetic sources read back through the contract: identical across formats, equal to the ground truth
after sync, and every bad input reported as one structured line while the other episodes still read."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from adapters import ros
from adapters.types import EpisodeRef, FieldRequest, ReadOptions, StreamRequest
from dataengine.contract import load_contract
from dataengine.core import se3
from dataengine.core.gripper import normalize_gripper
from dataengine.core.layout import canonical_layout
from dataengine.episode import sources
from dataengine.episode.episode_sync import sync_episode
from dataengine.synth import FORMATS, SynthConfig, write_synthetic

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

LAY = canonical_layout()


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    root = tmp_path_factory.mktemp("adapters_synth")
    for fmt in FORMATS:
        write_synthetic(root / fmt, SynthConfig(fmt=fmt, episodes=4, seed=11, defects=True))
    return root


def _load(synth, fmt):
    lc = load_contract(synth / fmt / "contract.yaml")
    truth = json.loads((synth / fmt / "truth.json").read_text())
    return lc, truth, sources.list_episodes(lc)


def test_ros_formats_give_identical_raw_episodes(synth):
    eps = {}
    for fmt in ("ros1", "ros2-mcap", "ros2-sqlite3"):
        lc, _, listing = _load(synth, fmt)
        eps[fmt] = sources.read_episode(lc, listing.refs[0], keep_image_bytes=True)
    a = eps["ros1"]
    for fmt in ("ros2-mcap", "ros2-sqlite3"):
        b = eps[fmt]
        assert a.streams.keys() == b.streams.keys() and a.images.keys() == b.images.keys()
        for k, s in a.streams.items():
            t = b.streams[k]
            np.testing.assert_array_equal(s.recv_ns, t.recv_ns)
            if s.header_ns is None:
                assert t.header_ns is None
            else:
                np.testing.assert_array_equal(s.header_ns, t.header_ns)
            assert s.values.keys() == t.values.keys()
            for v in s.values:
                if s.values[v].dtype == object:
                    assert list(s.values[v]) == list(t.values[v])
                else:
                    np.testing.assert_array_equal(s.values[v], t.values[v])
        for k, im in a.images.items():
            np.testing.assert_array_equal(im.header_ns, b.images[k].header_ns)
            assert [f.data for f in im.frames] == [f.data for f in b.images[k].frames]


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_format_syncs_to_the_ground_truth(synth, fmt):
    lc, truth, listing = _load(synth, fmt)
    e = truth["episodes"][0]
    se = sync_episode(lc, sources.read_episode(lc, listing.refs[0]))
    grid_truth = np.array(e["timestamps_ns"])
    assert len(se.grid_ns) == len(grid_truth)
    np.testing.assert_array_equal(
        se.grid_ns - se.grid_ns[0], grid_truth - grid_truth[0]
    ) if fmt != "lerobot" else np.testing.assert_allclose(
        se.grid_ns - se.grid_ns[0], grid_truth - grid_truth[0], atol=2e3
    )
    valid = np.array(e["valid"])
    np.testing.assert_array_equal(se.valid(), valid)  # exactly the frames the planted defects invalidate
    st = np.array([[np.nan if v is None else v for v in r] for r in e["state"]])[valid]
    tol = truth["tolerance"]
    c = lc.contract
    for arm in ("left", "right"):
        q = np.radians(se.values[f"{arm}_q"].values[valid])
        np.testing.assert_allclose(q, st[:, LAY.slice(f"{arm}.joints")][:, :6], atol=tol)
        g, _ = normalize_gripper(se.values[f"{arm}_grip"].values[valid, 0], 1000.0, 0.0)
        np.testing.assert_allclose(g, st[:, LAY.slice(f"{arm}.gripper")][:, 0], atol=tol)
        # flange pose (mm + slerped rotation) -> mount -> TCP, all from the contract's declarations
        f = c.field(f"{arm}_eef")
        fr = next(x for x in c.frames if x.name == f.frame.parent)
        from dataengine.core import rotations

        mount = se3.make(
            rotations.to_matrix(
                np.array([fr.transform.rotation.value]), fr.transform.rotation.rotation.to_convention()
            )[0],
            fr.transform.xyz,
        )
        tcp = se3.make(
            rotations.to_matrix(
                np.array([f.frame.tcp.rotation.value]), f.frame.tcp.rotation.rotation.to_convention()
            )[0],
            f.frame.tcp.xyz,
        )
        flange = se3.make(
            se.values[f"{arm}_eef.orientation"].values[valid],
            se.values[f"{arm}_eef.position"].values[valid] / 1000.0,
        )
        world = mount @ flange @ tcp
        np.testing.assert_allclose(world[:, :3, 3], st[:, LAY.slice(f"{arm}.eef_pos")], atol=tol)
        np.testing.assert_allclose(
            world[:, :3, 0], st[:, LAY.slice(f"{arm}.eef_rot6d")][:, :3], atol=10 * tol
        )
    tw = np.c_[
        se.values["base_twist.linear"].values[valid][:, :2],
        se.values["base_twist.angular"].values[valid][:, -1],
    ]
    np.testing.assert_allclose(tw, st[:, LAY.slice("body.base_vel")], atol=tol)
    assert se.language == e["language"]
    assert set(se.cameras) == {"primary", "wrist_left", "wrist_right"}
    assert se.cameras["primary"].valid[valid].all()


def test_camera_frames_match_by_content(synth):
    import cv2

    from dataengine.synth.pattern import decode_frame

    lc, truth, listing = _load(synth, "ros2-mcap")
    raw = sources.read_episode(lc, listing.refs[0], keep_image_bytes=True)
    se = sync_episode(lc, raw)
    want = np.array(truth["episodes"][0]["camera_frame"]["wrist_right"])
    frames = raw.images["/cam_wrist_right/image/compressed"].frames
    m = se.cameras["wrist_right"]
    np.testing.assert_array_equal(m.valid, want >= 0)
    for k in np.flatnonzero(m.valid)[::17]:
        img = cv2.imdecode(np.frombuffer(frames[m.index[k]].data, np.uint8), cv2.IMREAD_COLOR)
        assert decode_frame(img) == want[k]


def test_pass1_reads_no_image_payload(synth):
    lc, _, listing = _load(synth, "ros2-mcap")
    raw = sources.read_episode(lc, listing.refs[0], keep_image_bytes=False)
    frames = raw.images["/cam_primary/image/compressed"].frames
    assert frames and all(f.data is None for f in frames)
    assert raw.images["/cam_primary/image/compressed"].header_ns is not None


def test_lerobot_video_frames_decode_by_index(synth):
    from adapters.video import VideoReader
    from dataengine.synth.pattern import decode_frame

    lc, truth, listing = _load(synth, "lerobot")
    raw = sources.read_episode(lc, listing.refs[0])
    frames = raw.images["observation.images.primary"].frames
    with VideoReader(frames[0].file) as v:
        assert v.frame_count == len(frames)
        picks = [0, 5, 100, len(frames) - 1]
        imgs = v.frames([frames[i].timestamp_s for i in picks], fmt="bgr24")
        single = v.frame_at(100, fmt="bgr24")
    content = [decode_frame(i) for i in imgs]
    gap = next(d for d in truth["defects"] if d["kind"] == "gap" and d["episode"] == 0)["frames"]
    expected = [i if i < gap[0] else i + gap[1] - gap[0] for i in picks]
    assert content == expected and decode_frame(single) == expected[2]


# --- bad input: one line naming file, episode and field; the other episodes still read -----------------


def test_truncated_files_are_episode_errors(synth):
    for fmt in FORMATS:
        lc, truth, listing = _load(synth, fmt)
        eps = [sources.read_episode(lc, r) for r in listing.refs]
        assert len(eps) == 4, fmt
        bad = eps[3]
        assert (
            [e.code for e in bad.errors] == ["unreadable"]
            if fmt != "lerobot"
            else bad.errors[0].code == "unreadable"
        )
        line = str(bad.errors[0])
        assert "episode" in line and "\n" not in line and ("003" in line)
        assert eps[0].ok and eps[1].ok, fmt  # the others still read
        if fmt in ("ros1", "ros2-mcap", "ros2-sqlite3"):  # the contract's language topic is absent
            assert [e.code for e in eps[2].errors] == ["missing_stream"]


def _edited_contract(synth, tmp_path, fmt, edit) -> Path:
    d = tmp_path / fmt
    shutil.copytree(synth / fmt, d)
    doc = yaml.safe_load((d / "contract.yaml").read_text())
    edit(doc)
    (d / "contract.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return d / "contract.yaml"


def test_missing_topic_named_in_the_contract(synth, tmp_path):
    def edit(doc):
        doc["fields"][0]["stream"] = "/left_arm/joint_statez"

    lc = load_contract(_edited_contract(synth, tmp_path, "ros2-mcap", edit))
    listing = sources.list_episodes(lc)
    ep = sources.read_episode(lc, listing.refs[0])
    (e,) = [e for e in ep.errors if e.code == "missing_stream"]
    assert "episode_000" in str(e) and "field /left_arm/joint_statez" in str(e)
    assert "not in the bag" in e.message
    assert "left_eef.position" in ep.streams["/left_arm/flange_pose"].values  # the rest still reads


def test_jointstate_missing_a_named_joint(synth, tmp_path):
    def edit(doc):
        doc["fields"][3]["select"]["names"][2] = "left_joint33"  # the command stream: not FK-checked

    lc = load_contract(_edited_contract(synth, tmp_path, "ros1", edit))
    ep = sources.read_episode(lc, sources.list_episodes(lc).refs[0])
    (e,) = [e for e in ep.errors if e.code == "missing_joint"]
    assert e.field == "left_q_cmd" and "left_joint33" in e.message and "episode_000" in str(e)
    assert np.isnan(ep.streams["/left_arm/joint_cmd"].values["left_q_cmd"]).all()
    assert np.isfinite(ep.streams["/left_arm/joint_cmd"].values["left_grip_cmd"]).all()


def test_unknown_message_type(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "thing.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name="custom_msgs/msg/Thing", encoding="ros2msg", data=b"")
        cid = w.register_channel(topic="/thing", message_encoding="cdr", schema_id=sid)
        for i in range(3):
            w.add_message(
                channel_id=cid, log_time=i * 1000, publish_time=i * 1000, data=b"\x00\x01\x00\x00" + bytes(8)
            )
        w.finish()
    ep = ros.read(EpisodeRef("mcap", p, "thing"), [StreamRequest("/thing", (FieldRequest("x", "x"),))])
    (e,) = ep.errors
    assert e.code == "unknown_type" and "custom_msgs/msg/Thing" in str(e) and "episode thing" in str(e)


def test_hdf5_missing_keys_robomimic_layout(tmp_path, repo):
    """A robomimic-style file (data/demo_N/obs/..., problem_info JSON attr) read through the shipped Panda
    contract; one demo lacks a key."""
    import h5py

    d = tmp_path / "lift"
    d.mkdir()
    shutil.copy(repo / "contracts/panda_robomimic_lift.yaml", d / "contract.yaml")
    rng = np.random.default_rng(0)
    with h5py.File(d / "lift.hdf5", "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps({"env_name": "Lift"})
        for k, n in ((0, 60), (1, 50)):
            g = data.create_group(f"demo_{k}")
            g.attrs["num_samples"] = n
            g.attrs["problem_info"] = json.dumps({"language_instruction": "lift the cube"})
            g.create_dataset("actions", data=rng.uniform(-1, 1, (n, 7)))
            obs = g.create_group("obs")
            obs.create_dataset("robot0_joint_pos", data=rng.normal(size=(n, 7)))
            obs.create_dataset("robot0_eef_pos", data=rng.normal(size=(n, 3)))
            obs.create_dataset("robot0_gripper_qpos", data=rng.uniform(0, 0.04, (n, 2)))
            obs.create_dataset("agentview_image", data=np.zeros((n, 8, 8, 3), np.uint8))
            obs.create_dataset("robot0_eye_in_hand_image", data=np.zeros((n, 8, 8, 3), np.uint8))
            if k == 0:
                q = rng.normal(size=(n, 4))
                obs.create_dataset("robot0_eef_quat", data=q / np.linalg.norm(q, axis=1, keepdims=True))
    lc = load_contract(d / "contract.yaml")
    listing = sources.list_episodes(lc)
    assert [r.episode_id for r in listing.refs] == ["lift/demo_0", "lift/demo_1"]
    good, bad = (sources.read_episode(lc, r) for r in listing.refs)
    assert good.ok, good.errors
    assert good.metadata["problem_info.language_instruction"] == "lift the cube"
    assert good.streams["actions"].values["eef_cmd.position"].shape == (60, 3)
    (e,) = bad.errors
    assert e.code == "missing_stream" and "obs/robot0_eef_quat" in str(e) and "lift/demo_1" in str(e)
    se = sync_episode(lc, good)
    assert se.language == "lift the cube" and len(se.grid_ns) == 60


def test_lerobot_parquet_and_metadata_disagree(synth, tmp_path):
    d = tmp_path / "lr"
    shutil.copytree(synth / "lerobot", d)
    p = d / "source/meta/episodes.jsonl"
    rows = [json.loads(x) for x in p.read_text().splitlines()]
    rows[1]["length"] += 7
    p.write_text("".join(json.dumps(r) + "\n" for r in rows))
    lc = load_contract(d / "contract.yaml")
    listing = sources.list_episodes(lc)
    assert any(pr.field == "total_frames" for pr in listing.problems)
    ep = sources.read_episode(lc, listing.refs[1])
    (e,) = [e for e in ep.errors if e.code == "count_mismatch"]
    assert "metadata says 257 frames, the parquet has 250 rows" in e.message and "episode_000001" in str(e)


def test_empty_episode(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    bag = tmp_path / "empty_bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=ts)
    ep = ros.read(
        EpisodeRef("ros2-mcap", bag, "empty_bag"), [StreamRequest("/joint_states", (FieldRequest("q"),))]
    )
    codes = [e.code for e in ep.errors]
    assert (
        codes == ["empty_stream"]
        and "has no message" in str(ep.errors[0])
        and "empty_bag" in str(ep.errors[0])
    )
    import h5py

    h = tmp_path / "empty.hdf5"
    with h5py.File(h, "w") as f:
        f.create_group("data/demo_0").attrs["num_samples"] = 0
    from adapters import hdf5

    (ref,) = hdf5.episodes(h)
    ep = hdf5.read(ref, [StreamRequest("actions", (FieldRequest("a"),))], ReadOptions())
    assert [e.code for e in ep.errors] == ["empty"]


def test_split_bag_into_episodes_by_marker_topic(tmp_path):
    """One bag, episodes delimited by messages on a marker topic."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    bag = tmp_path / "multi.bag"
    with Writer(bag) as w:
        js = w.add_connection("/js", "sensor_msgs/msg/JointState", typestore=ts)
        mk = w.add_connection("/episode_start", "std_msgs/msg/String", typestore=ts)
        for k in range(300):
            t = 1_000_000_000 + k * 10_000_000
            if k in (100, 200):
                w.write(
                    mk,
                    t - 1,
                    ts.serialize_ros1(T["std_msgs/msg/String"](data="start"), "std_msgs/msg/String"),
                )
            hdr = T["std_msgs/msg/Header"](
                seq=k, stamp=T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9), frame_id=""
            )
            msg = T["sensor_msgs/msg/JointState"](
                header=hdr,
                name=["a"],
                position=np.array([float(k)]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            w.write(js, t, ts.serialize_ros1(msg, "sensor_msgs/msg/JointState"))
    refs = ros.episodes(bag, "ros1", {"mode": "topic", "topic": "/episode_start"})
    assert len(refs) == 3
    lens = [
        len(ros.read(r, [StreamRequest("/js", (FieldRequest("q", names=("a",)),))]).streams["/js"])
        for r in refs
    ]
    assert lens == [100, 100, 100]
    refs = ros.episodes(
        bag, "ros1", {"mode": "marker", "topic": "/episode_start", "path": "data", "value": "start"}
    )
    assert len(refs) == 3
