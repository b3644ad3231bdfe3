"""ROS sources beyond the typestores: message types defined only in the bag, camera encodings the engine
cannot decode (one clear per-camera error, never a crash or a black video), and raw sensor_msgs/Image in
rgb8, bgr8 and mono8 (converted) and 16UC1 depth (refused, said so)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

H, W, N = 24, 32, 100
ARM = "std_msgs/Header header\nfloat64[] joint_pos\nstring label\n"


def _t(k: int) -> int:
    return 1_700_000_000_000_000_000 + k * 40_000_000


def _header(T, k: int, ros1: bool):
    st = T["builtin_interfaces/msg/Time"](sec=_t(k) // 10**9, nanosec=_t(k) % 10**9)
    kw = {"seq": k} if ros1 else {}
    return T["std_msgs/msg/Header"](**kw, stamp=st, frame_id="cam")


def _custom_bag(path: Path, ros1: bool) -> None:
    """acme_msgs/msg/ArmState, a vendor type no typestore knows: its definition travels in the bag only."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(ARM, "acme_msgs/msg/ArmState"))
    T = store.types
    if ros1:
        from rosbags.rosbag1 import Writer

        w = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = w.add_connection("/arm/state", "acme_msgs/msg/ArmState", typestore=store)
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    for k in range(N):
        m = T["acme_msgs/msg/ArmState"](
            header=_header(T, k, ros1), joint_pos=np.sin(np.arange(6) + 0.05 * k), label="a"
        )
        w.write(conn, _t(k), ser(m, "acme_msgs/msg/ArmState"))
    w.close()


def _contract(tmp: Path, fmt: str, src: str, fields: str, cameras: str = "[]") -> Path:
    p = tmp / "c.yaml"
    p.write_text(
        f"""contract_version: 1
name: edge
source:
  format: {fmt}
  files: ["{src}"]
  revision: test
  control_hz: 25
  robot: {{name: acme, embodiment: acme_arm}}
canonical_frame: base_link
cameras: {cameras}
language: {{source: constant, value: move}}
control: {{supervision: joint, action_source: next_state}}
fields:
{fields}
tiers: {{min_length_steps: 10}}
"""
    )
    return p


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


@pytest.mark.slow
@pytest.mark.parametrize("ros1", [True, False], ids=["ros1-bag", "ros2-mcap"])
def test_a_message_type_defined_only_in_the_bag_reads_without_a_hook(tmp_path, ros1):
    src = tmp_path / ("arm.bag" if ros1 else "arm")
    _custom_bag(src, ros1)
    c = _contract(
        tmp_path,
        "ros1" if ros1 else "ros2-mcap",
        src.name,
        "  - {name: q, kind: joints, role: state, stream: /arm/state, path: joint_pos,\n"
        "     select: {indices: [0, 1, 2, 3, 4, 5]}, unit: rad, target: right.joints}",
    )
    r = _cli("convert", str(c), "-o", str(tmp_path / "out"), "--workers", "1")
    assert r.returncode == 0, r.stderr
    import ondisk

    from dataengine.core.layout import canonical_layout

    st = ondisk.vectors(ondisk.episode_table(tmp_path / "out", 0), "observation.state")
    rows = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    a = rows[0]["retained_start"]
    k = np.arange(a, a + len(st))  # the 25 Hz grid on the 25 Hz messages: step k is message k
    expect = np.sin(np.arange(6)[None, :] + 0.05 * k[:, None])
    np.testing.assert_allclose(st[:, canonical_layout().slice("right.joints")][:, :6], expect, atol=1e-6)


def _camera_bag(path: Path) -> None:
    """Joint states plus one camera topic per encoding; each frame's red channel is its index."""
    import cv2
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    CI, IM, JS = (
        T["sensor_msgs/msg/CompressedImage"],
        T["sensor_msgs/msg/Image"],
        T["sensor_msgs/msg/JointState"],
    )
    w = Writer(path)
    w.open()
    cj = w.add_connection("/joint_states", JS.__msgtype__, typestore=store)
    kinds = {
        "jpeg": CI,
        "png": CI,
        "qoi": CI,
        "depthc": CI,
        "rgb8": IM,
        "bgr8": IM,
        "mono8": IM,
        "depth16": IM,
    }
    conns = {n: w.add_connection(f"/cam_{n}", t.__msgtype__, typestore=store) for n, t in kinds.items()}
    for k in range(N):
        h = _header(T, k, True)
        js = JS(
            header=h,
            name=[f"j{i}" for i in range(6)],
            position=np.sin(np.arange(6) * 0.3 + 0.05 * k),
            velocity=np.zeros(0),
            effort=np.zeros(0),
        )
        w.write(cj, _t(k), store.serialize_ros1(js, JS.__msgtype__))
        rgb = np.zeros((H, W, 3), np.uint8)
        ramp = np.linspace(-20, 20, W)[None, :]  # texture: a flat picture is refused as empty
        rgb[..., 0], rgb[..., 1] = np.clip(40 + 2 * k + ramp, 0, 255), 60
        for name, typ in kinds.items():
            if typ is CI:
                fmt = {
                    "jpeg": "rgb8; jpeg compressed bgr8",
                    "png": "png",
                    "qoi": "qoi; rgb8",
                    "depthc": "16UC1; compressedDepth png",
                }[name]
                if name in ("jpeg", "png"):
                    data = cv2.imencode(f".{'jpg' if name == 'jpeg' else 'png'}", rgb[..., ::-1])[1].tobytes()
                else:
                    data = b"\0" * 64
                msg = CI(header=h, format=fmt, data=np.frombuffer(data, np.uint8))
            else:
                px = {
                    "rgb8": rgb,
                    "bgr8": rgb[..., ::-1].copy(),
                    "mono8": rgb[..., 0].copy(),
                    "depth16": np.full((H, W), 1000, np.uint16),
                }[name]
                enc = "16UC1" if name == "depth16" else name
                msg = IM(
                    header=h,
                    height=H,
                    width=W,
                    encoding=enc,
                    is_bigendian=0,
                    step=px.strides[0],
                    data=np.frombuffer(px.tobytes(), np.uint8),
                )
            w.write(conns[name], _t(k), store.serialize_ros1(msg, typ.__msgtype__))
    w.close()


@pytest.fixture(scope="module")
def camera_bag(tmp_path_factory):
    p = tmp_path_factory.mktemp("cams") / "cams.bag"
    _camera_bag(p)
    return p


def _with_camera(tmp: Path, bag: Path, name: str) -> Path:
    enc = "jpeg" if name in ("jpeg", "png", "qoi", "depthc") else "raw"
    return _contract(
        tmp,
        "ros1",
        str(bag),
        "  - {name: q, kind: joints, role: state, stream: /joint_states, select: {names: [j0, j1, j2, j3, j4, j5]},\n"
        "     unit: rad, target: right.joints}",
        f"[{{view: primary, stream: /cam_{name}, encoding: {enc}}}]",
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", ["jpeg", "png", "rgb8", "bgr8", "mono8"])
def test_decodable_cameras_convert_with_the_right_pixels(camera_bag, tmp_path, name):
    import ondisk

    r = _cli(
        "convert", str(_with_camera(tmp_path, camera_bag, name)), "-o", str(tmp_path / "o"), "--workers", "1"
    )
    assert r.returncode == 0, r.stderr
    frames, _ = ondisk.episode_frames(tmp_path / "o", 0, "primary")
    rows = pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist()
    a = rows[0]["retained_start"]
    frames = [f.to_ndarray(format="rgb24") for f in frames]  # the written AV1, decoded
    red = np.array([f[..., 0].mean() for f in frames])
    k = np.arange(a, a + len(frames))
    if name == "mono8":  # grey: every channel is the red value
        assert np.abs(np.array([f[..., 1].mean() for f in frames]) - (40 + 2 * k)).max() < 8
    else:
        assert np.abs(np.array([f[..., 1].mean() for f in frames]) - 60).max() < 8  # green stays 60
    assert np.abs(red - (40 + 2 * k)).max() < 8, (red[:5], 40 + 2 * k[:5])  # not swapped with blue, not black


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, says",
    [
        ("qoi", "CompressedImage format 'qoi; rgb8'"),
        ("depthc", "compressedDepth"),
        ("depth16", "depth image (16UC1)"),
    ],
)
def test_an_encoding_the_engine_cannot_decode_is_a_camera_error_in_pass_1(camera_bag, tmp_path, name, says):
    r = _cli(
        "plan", str(_with_camera(tmp_path, camera_bag, name)), "-o", str(tmp_path / "o"), "--allow-empty"
    )
    assert r.returncode == 0, r.stderr
    (row,) = pq.read_table(tmp_path / "o/meta/manifest.parquet").to_pylist()
    assert row["status"] == "rejected" and row["reason"] == "t0_camera_missing"
    (f,) = [f for f in json.loads(row["findings"]) if f["code"] == "t0_camera_missing"]
    assert f"/cam_{name}" in f["message"] and says in f["message"], f["message"]
    assert "Traceback" not in r.stderr
