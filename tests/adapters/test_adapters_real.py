"""Every real fixture in ../shared/data is read, with the counts and names SOURCES.md lists."""

from pathlib import Path

import numpy as np
import pytest

from adapters import hdf5, lerobot, ros, zarr_store
from adapters.types import EpisodeRef, FieldRequest, ReadOptions, StreamRequest
from adapters.video import VideoReader

UBR1_JOINTS = [
    "base_l_wheel_joint",
    "base_r_wheel_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "head_pan_joint",
    "head_tilt_joint",
    "shoulder_lift_joint",
    "shoulder_pan_joint",
    "torso_lift_joint",
    "bellows_joint",
    "upperarm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
    "left_gripper_joint",
    "right_gripper_joint",
]
TURTLESIM = {
    "/rosout": 10,
    "/turtle1/color_sensor": 1351,
    "/tf_static": 1,
    "/turtle2/color_sensor": 1344,
    "/turtle1/pose": 1344,
    "/turtle2/pose": 1344,
    "/tf": 2688,
    "/turtle2/cmd_vel": 208,
    "/turtle1/cmd_vel": 357,
}


def _ref(fmt, path, key=None):
    return EpisodeRef(fmt, Path(path), Path(path).stem, key)


def _counts(audit):
    return {s["name"]: s["count"] for s in audit["streams"]}


@pytest.mark.slow
def test_husky_bag(shared_data):
    bag = shared_data / "rosbag1/robot_localization_husky/test1.bag"
    a = ros.audit(bag)
    assert _counts(a) == {"/imu/data": 11865, "/husky_velocity_controller/odom": 3952, "/fix": 989}
    assert a["messages"] == 16806 and a["duration_s"] == pytest.approx(395.307, abs=1e-3)
    ep = ros.read(
        _ref("ros1", bag),
        [
            StreamRequest(
                "/husky_velocity_controller/odom",
                (FieldRequest("v", "twist.twist.linear"), FieldRequest("q", "pose.pose.orientation")),
            )
        ],
    )
    assert ep.ok, ep.errors
    s = ep.streams["/husky_velocity_controller/odom"]
    assert s.values["v"].shape == (3952, 3) and s.values["q"].shape == (3952, 4)
    np.testing.assert_allclose(np.linalg.norm(s.values["q"], axis=1), 1.0, atol=1e-6)
    assert s.header_ns is not None and s.header_ns.dtype == np.int64


def test_ubr1_jointstate_by_name_in_all_three_storages(shared_data):
    names = ("shoulder_pan_joint", "elbow_flex_joint", "torso_lift_joint")
    req = [StreamRequest("calibration_joint_states", (FieldRequest("q", "position", names=names),))]
    bag = shared_data / "rosbag1/robot_calibration_ubr1/calibration_poses.bag"
    a = ros.audit(bag)
    (js,) = a["streams"]
    assert js["count"] == 61 and js["joint_names"] == UBR1_JOINTS
    vals = []
    for fmt, p in (
        ("ros1", bag),
        ("ros2-mcap", shared_data / "rosbag2/derived_ubr1_calibration_poses_mcap"),
        ("ros2-sqlite3", shared_data / "rosbag2/derived_ubr1_calibration_poses_sqlite3"),
    ):
        ep = ros.read(_ref(fmt, p), req)
        assert ep.ok, ep.errors
        s = ep.streams["calibration_joint_states"]
        assert s.values["q"].shape == (61, 3) and np.isfinite(s.values["q"]).all()
        vals.append((s.header_ns, s.values["q"]))
    for h, v in vals[1:]:
        np.testing.assert_array_equal(h, vals[0][0])
        np.testing.assert_array_equal(v, vals[0][1])


@pytest.mark.parametrize("name", ["example.bag", "example-lz4.bag", "example-bz2.bag"])
def test_turtlesim_bags_every_compression(shared_data, name):
    bag = shared_data / "rosbag1/rosbag_js_turtlesim" / name
    a = ros.audit(bag)
    assert _counts(a) == TURTLESIM and a["messages"] == 8647
    ep = ros.read(
        _ref("ros1", bag),
        [
            StreamRequest(
                "/turtle1/pose",
                (
                    FieldRequest(
                        "xy",
                        "",
                    ),
                    FieldRequest("theta", "theta"),
                ),
            )
        ],
    )
    assert ep.ok, ep.errors
    s = ep.streams["/turtle1/pose"]
    assert s.header_ns is None  # turtlesim Pose has no header: only receive time
    assert s.values["xy"].shape == (1344, 3) and s.values["theta"].shape == (1344, 1)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_talker_bags_rosbags_iterates_none_and_we_recover_all(shared_data, storage):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = shared_data / f"rosbag2/rosbag2_talker_{storage}"
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        assert r.message_count == 20 and sum(1 for _ in r.messages()) == 0  # the upstream quirk
    requests = [
        StreamRequest("/topic", (FieldRequest("text", "data", text=True),)),
        StreamRequest("/rosout", (FieldRequest("level", "level"),)),
    ]
    # rosbags only (for MCAP the indexed reader is turned off): the fallback reader recovers the messages
    ep = ros.read(_ref(f"ros2-{storage}", path), requests, ReadOptions(indexed_mcap=False))
    assert ep.ok, ep.errors
    texts = list(ep.streams["/topic"].values["text"])
    assert texts == [f"Hello, world! {i}" for i in range(10)]
    assert len(ep.streams["/rosout"]) == 10
    assert "rosbags iterated /rosout: 0 of 10, /topic: 0 of 10" in ep.metadata["reader"]
    if storage == "mcap":  # the default path reads the file's message indexes and never meets the quirk
        fast = ros.read(_ref("ros2-mcap", path), requests)
        assert fast.ok and fast.metadata["reader"] == "mcap-index"
        assert list(fast.streams["/topic"].values["text"]) == texts
        assert np.array_equal(fast.streams["/rosout"].values["level"], ep.streams["/rosout"].values["level"])
    a = ros.audit(path)
    assert _counts(a) == {"/topic": 10, "/rosout": 10, "/parameter_events": 0} and a["notes"]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_cdr_test_bags_with_nonstandard_types(shared_data, storage):
    path = shared_data / f"rosbag2/rosbag2_cdr_test_{storage}"
    assert _counts(ros.audit(path)) == {"/array_topic": 4, "/test_topic": 3}
    ep = ros.read(
        _ref(f"ros2-{storage}", path), [StreamRequest("/test_topic", (FieldRequest("f", "float64_value"),))]
    )
    assert ep.ok, ep.errors
    assert ep.streams["/test_topic"].values["f"].shape == (3, 1)


def test_so101_lerobot_v3(shared_data):
    root = shared_data / "lerobot/so101_v30"
    refs = lerobot.episodes(root)
    assert [r.key["length"] for r in refs] == [383, 386, 379, 382, 90, 162]
    assert lerobot.dataset_problems(root) == []
    reqs = [
        StreamRequest(
            "observation.state",
            (FieldRequest("q", indices=(0, 1, 2, 3, 4, 5)), FieldRequest("j2", names=("j2",))),
        ),
        StreamRequest("observation.images.wrist", image=True),
    ]
    total = 0
    for r in refs:
        ep = lerobot.read(r, reqs, ReadOptions(control_hz=30))
        assert ep.ok, ep.errors
        n = r.key["length"]
        assert ep.streams["observation.state"].values["q"].shape == (n, 6)
        np.testing.assert_array_equal(
            ep.streams["observation.state"].values["j2"][:, 0],
            ep.streams["observation.state"].values["q"][:, 2],
        )
        assert len(ep.images["observation.images.wrist"]) == n and ep.metadata["task"] == "pick and place"
        total += n
    assert total == 1782
    video = root / "videos/observation.images.wrist/chunk-000/file-000.mp4"
    with VideoReader(video) as v:
        assert v.frame_count == 1782 and v.size == (640, 360) and v.codec in ("libdav1d", "av1")
        last = refs[-1]
        t0 = last.key["videos/observation.images.wrist/from_timestamp"]
        img = v.frame_at(10, from_timestamp_s=t0, fps=30)
        assert img.shape == (360, 640, 3)


def test_reachy2_missing_video_and_inconsistent_counts(shared_data):
    root = shared_data / "lerobot/reachy2_apple_storage_v30"
    problems = {p.field: p for p in lerobot.dataset_problems(root)}
    assert "info.json declares 14983 frames, the episodes sum to 899" in problems["total_frames"].message
    assert "0:50" in problems["splits.train"].message
    assert problems["observation.image"].code == "missing_video"
    refs = lerobot.episodes(root)
    assert [r.key["length"] for r in refs] == [299, 300, 300]
    ep = lerobot.read(
        refs[0],
        [
            StreamRequest("observation.state", (FieldRequest("s"),)),
            StreamRequest("observation.image", image=True),
        ],
        ReadOptions(control_hz=30),
    )
    assert ep.streams["observation.state"].values["s"].shape == (299, 19)
    (e,) = [e for e in ep.errors if e.code == "missing_video"]
    assert (
        "observation.image" in str(e) and "episode_000000" in str(e) and "file-000.mp4 is missing" in str(e)
    )


def test_unitree_g1_v21_subset_tolerates_missing_episodes(shared_data):
    root = shared_data / "lerobot/unitree_g1_inspire_v21_subset"
    refs = lerobot.episodes(root)
    assert len(refs) == 100
    problems = lerobot.dataset_problems(root)
    assert any(p.code == "missing_data" and "98 of 100" in p.message for p in problems)
    req = [
        StreamRequest("observation.state", (FieldRequest("l", names=("kLeftShoulderPitch", "kLeftElbow")),)),
        StreamRequest("observation.images.cam_high", image=True),
    ]
    lengths = {}
    for r in refs:
        ep = lerobot.read(r, req, ReadOptions(control_hz=30))
        if ep.ok:
            lengths[r.key["episode_index"]] = len(ep.streams["observation.state"])
        else:
            assert ep.errors[0].code == "missing_data"
    assert lengths == {29: 221, 30: 277}
    with VideoReader(root / "videos/chunk-000/observation.images.cam_high/episode_000029.mp4") as v:
        assert v.frame_count == 221 and v.size == (640, 480)


def test_robosuite_raw_hdf5(shared_data):
    path = shared_data / "hdf5/robosuite_v1_lift_panda/demo.hdf5"
    (ref,) = hdf5.episodes(path)
    ep = hdf5.read(
        ref,
        [
            StreamRequest("states", (FieldRequest("s"),)),
            StreamRequest("actions", (FieldRequest("a", indices=(0, 1, 2, 6)),)),
        ],
        ReadOptions(control_hz=20),
    )
    assert ep.ok, ep.errors
    assert ep.streams["states"].values["s"].shape == (412, 32)
    assert ep.streams["actions"].values["a"].shape == (412, 4)
    assert ep.metadata["env"] == "Lift" and ep.metadata["env_info.robots"] == "Panda"
    assert ep.metadata["env_info.controller_configs.type"] == "OSC_POSE"
    t = ep.streams["states"].recv_ns
    assert t[1] - t[0] == 50_000_000  # no time column: index / control_hz


def test_pusht_zarr_replay_buffer(shared_data):
    root = shared_data / "zarr/pusht_cchi_v7_replay_lowdim/pusht_cchi_v7_replay.zarr"
    refs = zarr_store.episodes(root)
    assert len(refs) == 206 and refs[-1].key[1] == 25650 and refs[0].key == (0, 161)
    ep = zarr_store.read(
        refs[1],
        [
            StreamRequest("data/state", (FieldRequest("s"),)),
            StreamRequest("keypoint", (FieldRequest("k", indices=(0, 1)),)),
            StreamRequest("data/img", image=True),
        ],
        ReadOptions(control_hz=10),
    )
    assert ep.streams["data/state"].values["s"].shape == (118, 5)
    assert ep.streams["keypoint"].values["k"].shape == (118, 2)
    (e,) = ep.errors
    assert e.code == "missing_stream" and "data/img" in str(e) and "episode_000001" in str(e)
