"""Synthetic sources: every format is written, is deterministic, and its files really hold the ground truth
(read back here with the format's own libraries, independently of the engine)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dataengine.base.errors import EngineError
from dataengine.contract import load_contract
from dataengine.core import rotations, se3
from dataengine.core.gripper import normalize_gripper
from dataengine.core.layout import canonical_layout
from dataengine.synth import FORMATS, SynthConfig, tree_digest, write_synthetic
from dataengine.synth.pattern import decode_frame, render_frame

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

LAY = canonical_layout()


@pytest.fixture(scope="session")
def synth(tmp_path_factory):
    """Each format written once with defects (4 episodes), shared by the read-back tests."""
    root = tmp_path_factory.mktemp("synth")
    out = {}
    for fmt in FORMATS:
        write_synthetic(root / fmt, SynthConfig(fmt=fmt, episodes=4, seed=3, defects=True))
        out[fmt] = root / fmt
    return out


def _truth(d: Path) -> dict:
    return json.loads((d / "truth.json").read_text())


def _arr(rows) -> np.ndarray:
    return np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=np.float64)


@pytest.mark.parametrize("fmt", FORMATS)
def test_synth_is_deterministic(synth, tmp_path, fmt):
    write_synthetic(tmp_path / "again", SynthConfig(fmt=fmt, episodes=4, seed=3, defects=True))
    assert tree_digest(tmp_path / "again") == tree_digest(synth[fmt])
    write_synthetic(tmp_path / "other", SynthConfig(fmt=fmt, episodes=4, seed=4, defects=True))
    assert tree_digest(tmp_path / "other") != tree_digest(synth[fmt])


@pytest.mark.parametrize("fmt", FORMATS)
def test_synth_layout_contract_and_truth(synth, fmt):
    d = synth[fmt]
    assert (d / "contract.yaml").is_file() and (d / "robot.urdf").is_file() and (d / "source").is_dir()
    c = load_contract(d / "contract.yaml").contract  # raises if the generated contract is invalid
    t = _truth(d)
    assert t["format"] == fmt and len(t["episodes"]) == 4
    kinds = {x["kind"] for x in t["defects"]}
    assert kinds == {
        "nan_burst",
        "timestamp_jump_back",
        "gap",
        "frozen_joint",
        "gripper_chatter",
        "stationary_prefix",
        "stationary_suffix",
        "all_stationary",
        "no_language",
        "truncated_file",
    }
    # episode 0 carries every frame-level defect: its longest clean run is too short to keep
    assert [e["expected"]["reason"] for e in t["episodes"]] == [
        "seg_too_short",
        "t3_stationary",
        "t0_language_missing",
        "t0_unreadable",
    ]
    assert t["episodes"][2]["language"] is None and t["episodes"][0]["language"]
    mask = np.array(t["state_mask"])
    assert mask.sum() == 2 * (6 + 3 + 6 + 1) + 3 + 3
    # actions are joint targets for the next step: action[t] == state[t+1] on the joints
    e = t["episodes"][0]
    st, ac, ok = _arr(e["state"]), _arr(e["action"]), np.array(e["valid"])
    js = LAY.slice("right.joints")
    both = ok[:-1] & ok[1:]
    np.testing.assert_allclose(ac[:-1][both, js], st[1:][both, js], atol=1e-12)
    # truth's EEF rotation slots are valid 6-D rotations
    r = rotations.rot6d_to_matrix(st[ok][:, LAY.slice("left.eef_rot6d")])
    assert rotations.orthonormality_error(r)[0].max() < 1e-9
    assert c.source.robot.arms == 2


def test_defects_without_enough_episodes_is_a_clear_error(tmp_path):
    with pytest.raises(EngineError, match="--defects needs --episodes >= 4"):
        write_synthetic(tmp_path / "x", SynthConfig(episodes=3, defects=True))
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "synth", str(tmp_path / "y"), "--format", "zarr"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "unknown --format 'zarr'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "y").exists()  # nothing half-written


def test_existing_output_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "o"
    write_synthetic(out, SynthConfig(fmt="hdf5", episodes=1, duration_s=3.0))
    with pytest.raises(EngineError, match="exists and is not empty"):
        write_synthetic(out, SynthConfig(fmt="hdf5", episodes=1, duration_s=3.0))
    write_synthetic(out, SynthConfig(fmt="hdf5", episodes=2, duration_s=3.0), force=True)
    assert len(_truth(out)["episodes"]) == 2
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp dirs left behind


def test_frame_pattern_survives_jpeg_and_names_the_view():
    import cv2

    for idx in (0, 1, 255, 4097, 65535):
        img = render_frame(idx, 160, 120, "wrist_left")
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 60])
        assert decode_frame(cv2.imdecode(buf, cv2.IMREAD_COLOR)) == idx
    assert not np.array_equal(render_frame(3, 64, 48, "primary"), render_frame(3, 64, 48, "wrist_right"))


# --- read-back of ROS bags with rosbags ------------------------------------------------------------------


def _read_topics(path: Path, topics: set[str], fmt: str) -> dict:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    out: dict[str, list] = {t: [] for t in topics}
    with AnyReader([path], default_typestore=ts) as r:
        conns = [c for c in r.connections if c.topic in topics]
        if not conns:  # rosbags reads every connection when given none
            return out
        for conn, t_ns, raw in r.messages(connections=conns):
            out[conn.topic].append((t_ns, r.deserialize(raw, conn.msgtype)))
    return out


def _stamp(m) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def _at(stamps: np.ndarray, grid: np.ndarray) -> np.ndarray:
    idx = np.searchsorted(stamps, grid)
    assert (stamps[np.clip(idx, 0, len(stamps) - 1)] == grid).all(), "grid times are sample times"
    return idx


def _tcp_canonical(lc, field_name, pos_mm, quat_xyzw):
    """Recorded flange poses -> canonical TCP pose, using only what the contract declares."""
    c = lc.contract
    f = c.field(field_name)
    fr = next(x for x in c.frames if x.name == f.frame.parent)
    mount_rot = rotations.to_matrix(
        np.array([fr.transform.rotation.value]), fr.transform.rotation.rotation.to_convention()
    )[0]
    mount = se3.make(mount_rot, np.array(fr.transform.xyz))
    tcp_rot = rotations.to_matrix(
        np.array([f.frame.tcp.rotation.value]), f.frame.tcp.rotation.rotation.to_convention()
    )[0]
    tcp = se3.make(tcp_rot, np.array(f.frame.tcp.xyz))
    flange = se3.make(rotations.to_matrix(quat_xyzw, f.orientation.rotation.to_convention()), pos_mm / 1000.0)
    return se3.apply_tcp(se3.express_in_parent(mount, flange), tcp)


@pytest.mark.parametrize("fmt", ["ros2-mcap", "ros2-sqlite3", "ros1"])
def test_ros_bags_hold_the_ground_truth(synth, fmt):
    import cv2

    d = synth[fmt]
    t = _truth(d)
    lc = load_contract(d / "contract.yaml")
    e = t["episodes"][0]
    bag = d / e["files"][0] if fmt == "ros1" else (d / e["files"][0]).parent
    topics = {
        "/right_arm/joint_states",
        "/right_arm/flange_pose",
        "/odom",
        "/cmd_vel",
        "/task/instruction",
        "/cam_primary/image/compressed",
        "/left_arm/joint_states",
    }
    msgs = _read_topics(bag, topics, fmt)
    grid = np.array(e["timestamps_ns"])
    st, ac, ok = _arr(e["state"]), _arr(e["action"]), np.array(e["valid"])
    # joints in degrees and the inverted gripper (1000 = closed)
    js = msgs["/right_arm/joint_states"]
    stamps = np.array([_stamp(m) for _, m in js])
    pos = np.array([m.position for _, m in js])
    assert js[0][1].name[:6] == [f"right_joint{i}" for i in range(1, 7)]
    i = _at(stamps, grid[ok])
    np.testing.assert_allclose(
        np.radians(pos[i, :6]), st[ok][:, LAY.slice("right.joints")][:, :6], atol=1e-12
    )
    frac, bad = normalize_gripper(pos[i, 6], closed=1000.0, open=0.0)
    np.testing.assert_allclose(frac, st[ok][:, LAY.slice("right.gripper")][:, 0], atol=1e-12)
    assert not bad.any()
    # flange pose (mm, xyzw, random sign flips) + mount + TCP == canonical EEF
    fp = msgs["/right_arm/flange_pose"]
    fs = np.array([_stamp(m) for _, m in fp])
    p = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in fp])
    q = np.array(
        [
            [m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w]
            for _, m in fp
        ]
    )
    assert (np.einsum("ij,ij->i", q[1:], q[:-1]) < 0).any(), "quaternion sign flips are planted"
    j = _at(fs, grid[ok])
    tcp = _tcp_canonical(lc, "right_eef", p[j], q[j])
    np.testing.assert_allclose(tcp[:, :3, 3], st[ok][:, LAY.slice("right.eef_pos")], atol=1e-12)
    np.testing.assert_allclose(
        rotations.matrix_to_rot6d(tcp[:, :3, :3]), st[ok][:, LAY.slice("right.eef_rot6d")], atol=1e-12
    )
    # base: body twist as recorded, pose relative to the first frame with yaw unwrapped across +-pi
    od = msgs["/odom"]
    os_ = np.array([_stamp(m) for _, m in od])
    k = _at(os_, grid[ok])
    tw = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z] for _, m in od])
    np.testing.assert_allclose(tw[k], st[ok][:, LAY.slice("body.base_vel")], atol=1e-12)
    yaw = rotations.unwrap_angle(
        np.array([2 * np.arctan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w) for _, m in od])
    )
    k0 = _at(os_, grid[:1])[0]
    rel_yaw = yaw[k] - yaw[k0]
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (rel_yaw - st[ok][:, LAY.slice("body.base_pose")][:, 2]))), 0, atol=1e-9
    )
    # cmd_vel has no header: its receive time is the grid time; it is the next step's twist
    cv = msgs["/cmd_vel"]
    cs = np.array([tn for tn, _ in cv])
    c_i = _at(cs, grid[ok])
    cmd = np.array([[m.linear.x, m.linear.y, m.angular.z] for _, m in cv])
    np.testing.assert_allclose(cmd[c_i], ac[ok][:, LAY.slice("body.base_vel")], atol=1e-12)
    # camera frames carry their index; the truth's per-step index is the as-of frame
    cams = msgs["/cam_primary/image/compressed"]
    cam_stamps = np.array([_stamp(m) for _, m in cams])
    for step in (0, 37, 120, 249):
        want = e["camera_frame"]["primary"][step]
        if want < 0:
            continue
        kk = np.searchsorted(cam_stamps, grid[step], side="right") - 1
        img = cv2.imdecode(np.asarray(cams[kk][1].data), cv2.IMREAD_COLOR)
        assert img.shape == (120, 160, 3) and decode_frame(img) == want
    assert msgs["/task/instruction"][0][1].data == e["language"]


@pytest.mark.parametrize("fmt", ["ros2-mcap", "ros1"])
def test_ros_bags_carry_the_planted_defects(synth, fmt):
    d = synth[fmt]
    t = _truth(d)
    e = t["episodes"][0]
    bag = d / e["files"][0] if fmt == "ros1" else (d / e["files"][0]).parent
    msgs = _read_topics(bag, {"/left_arm/joint_states", "/odom"}, fmt)
    by = {x["kind"]: x for x in t["defects"] if x["episode"] == 0}
    js = msgs["/left_arm/joint_states"]
    stamps = np.array([_stamp(m) for _, m in js])
    recv = np.array([tn for tn, _ in js])
    pos = np.array([m.position for _, m in js])
    t0 = e["timestamps_ns"][0]
    rel = (recv - t0) / 1e9
    a, b = by["nan_burst"]["time_range_s"]
    assert np.isnan(pos[(rel >= a) & (rel < b - 1e-3)]).all() and np.isfinite(pos[rel < a - 0.01]).all()
    assert (np.diff(stamps) < 0).sum() == 1, "header stamps jump back exactly once"
    assert (np.diff(recv) > 0).all(), "receive times stay monotonic"
    a, b = by["gap"]["time_range_s"]
    assert not ((rel > a + 0.005) & (rel < b - 0.005)).any()
    assert np.diff(recv).max() > 0.5e9
    a, b = by["frozen_joint"]["time_range_s"]
    frozen = pos[(rel > a + 0.01) & (rel < b - 0.01), 2]
    assert frozen.size > 100 and np.ptp(frozen) == 0.0
    # all-stationary episode: nothing moves
    e1 = t["episodes"][1]
    bag1 = d / e1["files"][0] if fmt == "ros1" else (d / e1["files"][0]).parent
    m1 = _read_topics(bag1, {"/left_arm/joint_states"}, fmt)
    p1 = np.array([m.position for _, m in m1["/left_arm/joint_states"]])
    assert np.ptp(p1, axis=0).max() == 0.0
    # no-language episode has no instruction message; the truncated one cannot be read whole
    e2 = t["episodes"][2]
    bag2 = d / e2["files"][0] if fmt == "ros1" else (d / e2["files"][0]).parent
    assert _read_topics(bag2, {"/task/instruction"}, fmt)["/task/instruction"] == []
    cut = d / by_kind(t, "truncated_file")["stream"]
    full = d / t["episodes"][0]["files"][0]
    assert cut.stat().st_size < 0.7 * full.stat().st_size
    e3 = t["episodes"][3]
    bag3 = d / e3["files"][0] if fmt == "ros1" else (d / e3["files"][0]).parent
    with pytest.raises(Exception):  # noqa: B017 - rosbags raises format-specific errors
        _read_topics(bag3, {"/left_arm/joint_states"}, fmt)


def by_kind(t, kind):
    return next(x for x in t["defects"] if x["kind"] == kind)


# --- read-back of the grid formats -----------------------------------------------------------------------


def test_hdf5_holds_the_ground_truth(synth):
    import h5py

    d = synth["hdf5"]
    t = _truth(d)
    e = t["episodes"][0]
    st, ac, ok = _arr(e["state"]), _arr(e["action"]), np.array(e["valid"])
    with h5py.File(d / e["files"][0], "r") as f:
        demo = f["data/demo_0"]
        assert demo.attrs["language_instruction"] == e["language"]
        ts = demo["timestamp_ns"][:]
        i = _at(ts[np.argsort(ts, kind="stable")], np.array(e["timestamps_ns"])[ok])  # timestamps jump back
        order = np.argsort(ts, kind="stable")
        q = demo["obs/left_joint_pos"][:][order][i]
        np.testing.assert_allclose(np.radians(q), st[ok][:, LAY.slice("left.joints")][:, :6], atol=1e-12)
        acts = demo["actions"][:][order][i]
        np.testing.assert_allclose(
            np.radians(acts[:, 7:13]), ac[ok][:, LAY.slice("right.joints")][:, :6], atol=1e-12
        )
        imgs = demo["obs/wrist_right_image"]
        assert imgs.shape[1:] == (120, 160, 3)
        for row in (0, 10, len(ts) - 1):
            assert decode_frame(imgs[row]) == row + (len(ok) - len(ts) if row > 160 else 0)
    with h5py.File(d / t["episodes"][2]["files"][0], "r") as f:
        assert "language_instruction" not in f["data/demo_0"].attrs


def test_lerobot_v21_holds_the_ground_truth_and_seeks_exactly(synth):
    import av
    import pyarrow.parquet as pq

    d = synth["lerobot"] / "source"
    info = json.loads((d / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v2.1" and info["total_episodes"] == 4 and info["fps"] == 25.0
    t = _truth(synth["lerobot"])
    e = t["episodes"][0]
    st, ok = _arr(e["state"]), np.array(e["valid"])
    tab = pq.read_table(d / "data/chunk-000/episode_000000.parquet")
    names = info["features"]["observation.state"]["names"][0]
    state = np.array(tab.column("observation.state").to_pylist())
    assert state.shape[1] == len(names)
    frame_ok = np.isfinite(state).all(axis=1)
    assert (~frame_ok).sum() == 8  # the NaN burst rows
    # the gap removed rows: the parquet has fewer rows than the grid
    assert tab.num_rows == len(ok) - (by_kind(t, "gap")["frames"][1] - by_kind(t, "gap")["frames"][0])
    first = names.index("right_joint1.deg")
    np.testing.assert_allclose(
        np.radians(state[0, first : first + 6]), st[0, LAY.slice("right.joints")][:6], atol=1e-5
    )
    idx = tab.column("index").to_pylist()
    assert idx == list(range(tab.num_rows))  # global index starts at 0 for episode 0
    video = d / "videos/chunk-000/observation.images.wrist_left/episode_000000.mp4"
    with av.open(str(video)) as c:
        s = c.streams.video[0]
        frames = [decode_frame(f.to_ndarray(format="bgr24")) for f in c.decode(s)]
    assert len(frames) == tab.num_rows
    gap = by_kind(t, "gap")["frames"]
    assert frames[: gap[0]] == list(range(gap[0]))  # content index = original grid step
    assert frames[gap[0]] == gap[1]
    with av.open(str(video)) as c:  # frame-exact seek by timestamp
        s = c.streams.video[0]
        for target_frame in (0, 77, 140):
            pts = round(target_frame / 25.0 / s.time_base)
            c.seek(pts, stream=s, backward=True, any_frame=False)
            fr = next(f for f in c.decode(s) if f.pts >= pts)
            assert decode_frame(fr.to_ndarray(format="bgr24")) == frames[target_frame]
    tasks = [json.loads(x) for x in (d / "meta/tasks.jsonl").read_text().splitlines()]
    assert {"task_index": 1, "task": ""} in tasks or any(x["task"] == "" for x in tasks)
    with pytest.raises(Exception):  # noqa: B017 - the truncated parquet does not open
        pq.read_table(d / "data/chunk-000/episode_000003.parquet")
