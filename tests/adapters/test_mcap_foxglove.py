"""MCAP with JSON or protobuf messages (the Foxglove convention; ABC-130k's raw release): read from the file's
own schemas with fields addressed by path as for ROS messages, audited (topics, schemas, rates, ranges, the
real span), drafted, converted to the values written, and refused in one line when the input is wrong. Static
messages logged at time 0 hold from the start, here and on the ROS 2 MCAP path."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import foxglove_mcap as fm
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from adapters import mcap_msgs
from adapters.types import EpisodeRef, FieldRequest, ReadOptions, StreamRequest
from dataengine.core.layout import canonical_layout

ENCODINGS = ["protobuf", "json"]
REQUESTS = [
    StreamRequest(
        "/right-arm-state",
        (
            FieldRequest("q", "position", names=tuple(fm.JOINTS[::-1])),
            FieldRequest("qd", "velocity", indices=(0, 2)),
        ),
    ),
    StreamRequest("/bimanual-action", (FieldRequest("a", "arms[1].position"),)),
    StreamRequest("/right-ee-state", (FieldRequest("g", "position[0]"),)),
    StreamRequest(
        "/right-ee-pose", (FieldRequest("p", "pose.position"), FieldRequest("o", "pose.orientation"))
    ),
    StreamRequest("/calibration", (FieldRequest("c", "offsets"),)),
    StreamRequest("/top-camera", image=True),
]


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "dataengine.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd
    )


@pytest.fixture(scope="module", params=ENCODINGS)
def recording(request, tmp_path_factory):
    path = tmp_path_factory.mktemp(f"fox_{request.param}") / "episode.mcap"
    return request.param, path, fm.write(path, request.param, seconds=2)


def _read(path, requests=REQUESTS, **opts):
    return mcap_msgs.read(EpisodeRef("mcap", path, path.stem), requests, ReadOptions(**opts))


def test_values_are_read_by_path_from_the_files_own_schemas(recording):
    enc, path, tr = recording
    ep = _read(path)
    assert ep.ok, ep.errors
    assert ep.metadata["reader"] == f"mcap-{enc}"
    s = ep.streams["/right-arm-state"]
    assert s.msgtype == "abc.ArmState"
    np.testing.assert_array_equal(s.values["q"], tr["q"][:, ::-1])  # by the message's own name list
    np.testing.assert_array_equal(s.values["qd"], tr["qd"][:, [0, 2]])
    np.testing.assert_array_equal(s.header_ns, tr["stamps"])  # the message's `timestamp`, not its log time
    np.testing.assert_array_equal(s.recv_ns, tr["stamps"] + fm.LAG_NS)
    act = ep.streams["/bimanual-action"].values["a"]  # a repeated sub-message, by index
    np.testing.assert_array_equal(act[:-1], tr["q"][1:])
    np.testing.assert_array_equal(ep.streams["/right-ee-state"].values["g"][:, 0], tr["grip"])
    pose = ep.streams["/right-ee-pose"]
    assert pose.values["p"].shape == (len(tr["t"]), 3) and (pose.values["o"] == [0, 0, 0, 1]).all()
    cam = ep.images["/top-camera"]
    assert len(cam) == len(tr["t"]) // 5 and {f.encoding for f in cam.frames} == {"jpeg"}
    assert all(f.data is None for f in cam.frames)  # pass 1 keeps no pixels
    np.testing.assert_array_equal(cam.header_ns, tr["stamps"][::5])
    # the static message (log time 0 in a 2024 recording) is valid from the recording's start
    calib = ep.streams["/calibration"]
    assert calib.values["c"].tolist() == [fm.CALIBRATION] and calib.header_ns is None
    assert calib.recv_ns.tolist() == [tr["stamps"][0] + fm.LAG_NS]
    assert ep.metadata["static_messages"] == {"/calibration": 1}
    pass2 = _read(path, [StreamRequest("/top-camera", image=True)], keep_image_bytes=True)
    assert all(f.data[:3] == b"\xff\xd8\xff" for f in pass2.images["/top-camera"].frames)


def test_a_file_without_index_reads_the_same(recording, tmp_path):
    enc, _, _ = recording
    plain = tmp_path / "plain.mcap"
    tr = fm.write(plain, enc, seconds=2, use_index=False)
    ep = _read(plain)
    assert ep.ok, ep.errors
    np.testing.assert_array_equal(ep.streams["/right-arm-state"].values["q"], tr["q"][:, ::-1])
    np.testing.assert_array_equal(ep.streams["/right-arm-state"].header_ns, tr["stamps"])
    assert ep.metadata["static_messages"] == {"/calibration": 1}


def test_a_contract_chosen_stamp_path(recording):
    _, path, tr = recording
    req = [StreamRequest("/bimanual-action", (FieldRequest("a", "arms[1].position"),))]
    ep = _read(path, req, stamp_paths=(("/bimanual-action", "arms[1].timestamp"),))
    np.testing.assert_array_equal(ep.streams["/bimanual-action"].header_ns, tr["stamps"])
    ep = _read(path, req, stamp_paths=(("/bimanual-action", "arms[1].stamp"),))
    assert [e.code for e in ep.errors] == ["bad_stamp"] and "no field 'stamp'" in str(ep.errors[0])


@pytest.mark.slow
def test_audit_lists_topics_schemas_rates_ranges_and_the_real_span(recording):
    enc, path, tr = recording
    r = _cli("audit", path, "--json")
    assert r.returncode == 0, r.stderr
    a = json.loads(r.stdout)[0]
    assert a["format"] == "mcap"
    assert abs(a["duration_s"] - (len(tr["t"]) - 1) / 50) < 0.01  # not 55 years
    assert any("/calibration: 1 static message" in n for n in a["notes"])
    by = {s["name"]: s for s in a["streams"]}
    assert set(by) == {"/right-arm-state", "/bimanual-action", "/right-ee-state", "/right-ee-pose",
                       "/calibration", "/top-camera"}  # fmt: skip
    arm = by["/right-arm-state"]
    assert (arm["type"], arm["message_encoding"], arm["count"]) == ("abc.ArmState", enc, len(tr["t"]))
    assert abs(arm["rate_hz"] - 50) < 1e-6 and abs(arm["header_rate_hz"] - 50) < 1e-6
    assert arm["joint_names"] == fm.JOINTS and arm["stamp_path"] == "timestamp"
    assert {"position", "velocity", "name"} <= {f["path"] for f in arm["fields"]}  # from the schema
    pos = next(g for g in arm["ranges"] if g["path"] == "position")
    np.testing.assert_allclose(pos["min"], tr["q"].min(axis=0))
    np.testing.assert_allclose(pos["max"], tr["q"].max(axis=0))
    assert by["/calibration"]["static"] == 1
    assert by["/top-camera"]["resolution"] == [64, 48]
    assert {g["path"] for g in by["/bimanual-action"]["ranges"]} == {"arms[0].position", "arms[1].position"}
    table = _cli("audit", path)
    assert f"abc.ArmState ({enc})" in table.stdout and "static message" in table.stdout


def _contract(root: Path, files: str = "*.mcap", **changes) -> Path:
    doc = {
        "contract_version": 1,
        "name": "abc-yam-right",
        "source": {"format": "mcap", "files": [files], "revision": "test", "control_hz": 50,
                   "robot": {"name": "yam", "embodiment": "yam_test"}},  # fmt: skip
        "cameras": [{"view": "primary", "stream": "/top-camera", "encoding": "jpeg"}],
        "language": {"source": "constant", "value": "move the arm"},
        "control": {"supervision": "joint"},
        "fields": [
            {"name": "arm", "kind": "joints", "role": "state", "stream": "/right-arm-state", "path": "position",
             "select": {"names": fm.JOINTS}, "unit": "rad", "target": "right.joints",
             "velocity": {"path": "velocity", "unit": "rad/s"}},
            {"name": "arm_cmd", "kind": "joints", "role": "action", "stream": "/bimanual-action",
             "path": "arms[1].position", "select": {"indices": [0, 1, 2, 3, 4, 5]}, "unit": "rad",
             "target": "right.joints", "action": {"type": "joint_target"}},
            {"name": "grip", "kind": "gripper", "role": "state", "stream": "/right-ee-state", "path": "position[0]",
             "unit": "1", "closed": 0, "open": 1, "target": "right.gripper"},
            {"name": "calib", "kind": "scalar", "role": "state", "stream": "/calibration", "path": "offsets",
             "select": {"indices": [0, 1]}, "unit": "1", "target": "body.aux", "labels": ["c0", "c1"]},
        ],
    }  # fmt: skip
    for k, v in changes.items():
        doc[k] = v
    p = root / "contract.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


@pytest.mark.slow
@pytest.mark.parametrize("enc", ENCODINGS)
def test_convert_gives_the_values_written_and_validates(tmp_path, enc):
    truths = [fm.write(tmp_path / f"ep{k}.mcap", enc, seconds=s) for k, s in enumerate((3, 2))]
    c = _contract(tmp_path)
    assert _cli("contract", "check", c).returncode == 0
    r = _cli("convert", c, "-o", tmp_path / "ds", "--workers", "1")
    assert r.returncode == 0, r.stderr + r.stdout
    import ondisk

    v = subprocess.run(
        [sys.executable, "-m", "validator.cli", str(tmp_path / "ds")], capture_output=True, text=True
    )
    assert v.returncode == 0 and v.stdout.strip().splitlines()[-1] == "valid", v.stdout[-3000:]
    lay = canonical_layout()
    rows = {r["episode_key"]: r for r in pq.read_table(tmp_path / "ds/meta/manifest.parquet").to_pylist()}
    for k, tr in enumerate(truths):
        row = rows[f"ep{k}"]
        assert row["status"] == "retained", row
        a = row["retained_start"]
        data = ondisk.episode_table(tmp_path / "ds", k)
        n = data.num_rows
        st, act = ondisk.vectors(data, "observation.state"), ondisk.vectors(data, "action")
        # the 50 Hz grid on the 50 Hz header stamps: step j is message a + j
        np.testing.assert_allclose(st[:, lay.slice("right.joints")][:, :6], tr["q"][a : a + n], atol=2e-6)
        np.testing.assert_allclose(st[:, lay.slice("right.gripper")][:, 0], tr["grip"][a : a + n], atol=2e-6)
        target = np.vstack([tr["q"][1:], tr["q"][-1:]])  # the command is the next step's state
        np.testing.assert_allclose(act[:, lay.slice("right.joints")][:, :6], target[a : a + n], atol=2e-6)
        np.testing.assert_allclose(st[:, lay.slice("body.aux")][:, :2], [fm.CALIBRATION] * n, atol=1e-7)
        np.testing.assert_array_equal(data.column("source_timestamp_ns").to_numpy(), tr["stamps"][a : a + n])
        frames, _ = ondisk.episode_frames(tmp_path / "ds", k, "primary")
        assert len(frames) == n


@pytest.mark.slow
def test_the_draft_maps_joints_by_name_and_index_and_converts(tmp_path):
    import drafts

    fm.write(tmp_path / "ep0.mcap", "protobuf", seconds=3)
    r = _cli("audit", tmp_path / "ep0.mcap", "--draft-contract", tmp_path / "draft.yaml")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "draft.yaml").read_text()
    doc = yaml.safe_load(text)
    assert doc["source"]["format"] == "mcap" and doc["source"]["control_hz"].startswith("TODO: 50 ")
    by = {f["stream"] + ":" + f.get("path", "pose"): f for f in doc["fields"]}
    assert by["/right-arm-state:position"]["select"] == {"names": fm.JOINTS}
    assert by["/right-arm-state:position"]["velocity"]["path"] == "velocity"
    assert by["/right-arm-state:position"]["target"] == "right.joints"
    cmd = by["/bimanual-action:arms[1].position"]
    assert cmd["role"] == "action" and cmd["select"] == {"indices": [0, 1, 2, 3, 4, 5]}
    assert by["/right-ee-pose:pose"]["position"]["path"] == "pose.position"
    assert doc["cameras"] == [{"view": "primary", "stream": "/top-camera", "encoding": "jpeg"}]
    assert "note: /right-ee-state" in text and "TODO:" in text
    # take each suggestion; the left arm's all-zero command and the pose are left out (one arm, joint control)
    doc["fields"] = [f for f in doc["fields"] if f.get("path") not in ("arms[0].position", None)]
    filled = drafts.fill(yaml.safe_dump(doc, sort_keys=False), [("robot name", "yam"), ("profile id", "yam_test"),
                                                                 ("instruction", "move")])  # fmt: skip
    (tmp_path / "draft.yaml").write_text(filled)
    r = _cli("convert", tmp_path / "draft.yaml", "-o", tmp_path / "ds", "--workers", "1")
    assert r.returncode == 0, r.stderr + r.stdout
    rows = pq.read_table(tmp_path / "ds/meta/manifest.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["retained"]


# --- wrong inputs -----------------------------------------------------------------------------------------


def _one_error(ep, code):
    assert [e.code for e in ep.errors] == [code], ep.errors
    line = str(ep.errors[0])
    assert "\n" not in line and line.startswith(f"{ep.source}: episode ")
    return line


def test_a_path_not_in_the_message_names_file_topic_and_path(recording):
    _, path, _ = recording
    ep = _read(path, [StreamRequest("/right-arm-state", (FieldRequest("q", "positions"),))])
    line = _one_error(ep, "bad_path")
    assert "/right-arm-state: no field 'positions' in abc.ArmState (path 'positions'" in line
    assert "fields there: timestamp, name, position, velocity" in line
    ep = _read(path, [StreamRequest("/bimanual-action", (FieldRequest("a", "arms[2].position"),))])
    assert "index [2] out of range in abc.Bimanual" in _one_error(ep, "bad_path")
    ep = _read(path, [StreamRequest("/right-arm-state", (FieldRequest("q", "position", names=("elbow",)),))])
    assert "joint(s) elbow not in the message's name list" in _one_error(ep, "missing_joint")


def test_an_absent_topic_names_the_topics_there(recording):
    _, path, _ = recording
    ep = _read(path, [StreamRequest("/left-arm-state", (FieldRequest("q", "position"),))])
    line = _one_error(ep, "missing_stream")
    assert "topic '/left-arm-state' is not in the file (topics: /bimanual-action, /calibration" in line


def _odd_file(path: Path, encoding: str, schema_encoding: str, schema: bytes, data: bytes) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="tests")
        sid = w.register_schema("abc.ArmState", schema_encoding, schema)
        ch = w.register_channel("/right-arm-state", encoding, sid)
        for k in range(5):
            w.add_message(ch, log_time=fm.T0 + k * 20_000_000, publish_time=fm.T0, data=data)
        w.finish()


def test_an_encoding_neither_json_nor_protobuf_nor_ros2_is_refused_in_one_line(tmp_path):
    path = tmp_path / "cbor.mcap"
    _odd_file(path, "cbor", "", b"", b"\xa0")
    ep = _read(path, [StreamRequest("/right-arm-state", (FieldRequest("q", "position"),))])
    line = _one_error(ep, "unsupported_encoding")
    assert (
        "/right-arm-state: message encoding 'cbor' is not one this engine reads (json, protobuf, cdr)" in line
    )
    a = mcap_msgs.audit(path)
    assert a["streams"][0]["message_encoding"] == "cbor" and any("'cbor'" in n for n in a["notes"])


def test_a_corrupt_schema_or_message_is_one_line(tmp_path):
    good = fm.proto_classes()["abc.ArmState"](position=[1.0, 2.0]).SerializeToString()
    path = tmp_path / "bad_schema.mcap"
    _odd_file(path, "protobuf", "protobuf", b"\x0a\xff\xff not a descriptor set", good)
    ep = _read(path, [StreamRequest("/right-arm-state", (FieldRequest("q", "position"),))])
    line = _one_error(ep, "unknown_type")
    assert "/right-arm-state: schema 'abc.ArmState' is not a usable FileDescriptorSet" in line
    path = tmp_path / "other_type.mcap"
    _odd_file(path, "protobuf", "protobuf", fm.descriptor_set("foxglove.Pose"), good)
    line = _one_error(
        _read(path, [StreamRequest("/right-arm-state", (FieldRequest("q", "position"),))]), "unknown_type"
    )
    assert "does not define abc.ArmState" in line
    path = tmp_path / "bad_json.mcap"
    _odd_file(path, "json", "jsonschema", b"{not json", b'{"position": [1, 2')
    line = _one_error(
        _read(path, [StreamRequest("/right-arm-state", (FieldRequest("q", "position"),))]), "unknown_type"
    )
    assert "/right-arm-state: message 0 is not JSON" in line
    a = mcap_msgs.audit(path)  # the audit still lists the topic and says what is wrong
    assert a["streams"][0]["count"] == 5 and any("is not JSON" in n for n in a["notes"])


def test_the_plan_rejects_a_wrong_path_with_its_reason(tmp_path):
    fm.write(tmp_path / "ep0.mcap", "json", seconds=2, camera=False)
    c = _contract(tmp_path, cameras=[])
    doc = yaml.safe_load(c.read_text())
    doc["fields"][0]["path"] = "joint_positions"
    c.write_text(yaml.safe_dump(doc))
    r = _cli("plan", c, "-o", tmp_path / "plan")
    assert r.returncode == 1
    assert "no field 'joint_positions' in abc.ArmState" in r.stdout + r.stderr


# --- static messages on the ROS 2 MCAP path ---------------------------------------------------------------


def _ros2_with_static(path: Path, n: int = 100, marks: tuple[int, ...] = ()) -> np.ndarray:
    """A rosbag2 MCAP: JointState at 50 Hz in 2024 and one latched Float64MultiArray logged at time 0;
    `marks`: steps at which a std_msgs/Empty on /episode-start begins an episode."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    js = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
    cal = w.add_connection("/calibration", "std_msgs/msg/Float64MultiArray", typestore=store)
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    m = T["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array(fm.CALIBRATION))
    w.write(cal, 0, store.serialize_cdr(m, "std_msgs/msg/Float64MultiArray"))
    q = np.stack([0.4 * np.sin(np.arange(n) / 50 + k) for k in range(6)], axis=1)
    split = w.add_connection("/episode-start", "std_msgs/msg/Empty", typestore=store)
    for k in range(n):
        t = fm.T0 + k * 20_000_000
        if k in marks:
            w.write(split, t, store.serialize_cdr(T["std_msgs/msg/Empty"](), "std_msgs/msg/Empty"))
        st = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
        msg = T["sensor_msgs/msg/JointState"](
            header=T["std_msgs/msg/Header"](stamp=st, frame_id=""), name=fm.JOINTS, position=q[k],
            velocity=np.zeros(0), effort=np.zeros(0),
        )  # fmt: skip
        w.write(js, t, store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    w.close()
    return q


@pytest.mark.slow
@pytest.mark.parametrize("split", [False, True], ids=["per_file", "split_by_topic"])
def test_static_messages_in_a_ros2_mcap_hold_from_the_start(tmp_path, split):
    src = tmp_path / "bag"
    q = _ros2_with_static(src, n=150, marks=(0, 75) if split else ())
    r = _cli("audit", src, "--json")
    a = json.loads(r.stdout)[0]
    assert abs(a["duration_s"] - 149 / 50) < 0.01 and a["start_ns"] == fm.T0  # not from 1970
    assert any("/calibration: 1 static message" in n for n in a["notes"])
    episodes = {"mode": "topic", "topic": "/episode-start"} if split else {"mode": "per_file"}
    c = _contract(
        tmp_path,
        "bag",
        cameras=[],
        source={"format": "ros2-mcap", "files": ["bag"], "revision": "test", "control_hz": 50,
                "robot": {"name": "yam", "embodiment": "yam_test"}, "episodes": episodes},  # fmt: skip
        control={"supervision": "joint", "action_source": "next_state"},
        tiers={"min_length_steps": 10},
        fields=[
            {"name": "arm", "kind": "joints", "role": "state", "stream": "/joint_states", "path": "position",
             "select": {"names": fm.JOINTS}, "unit": "rad", "target": "right.joints"},
            {"name": "calib", "kind": "scalar", "role": "state", "stream": "/calibration", "path": "data",
             "select": {"indices": [0, 1]}, "unit": "1", "target": "body.aux", "labels": ["c0", "c1"]},
        ],
    )  # fmt: skip
    r = _cli("convert", c, "-o", tmp_path / "ds", "--workers", "1")
    assert r.returncode == 0, r.stderr + r.stdout

    _check_static_episodes(tmp_path / "ds", q, [0, 75] if split else [0])


def _check_static_episodes(ds: Path, q: np.ndarray, firsts: list[int]) -> None:
    """Every episode retained, its joints the values written from its first step, the latched calibration
    in every frame of every episode."""
    import ondisk

    lay = canonical_layout()
    rows = pq.read_table(ds / "meta/manifest.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["retained"] * len(firsts), rows
    for k, (row, first) in enumerate(zip(rows, firsts, strict=True)):
        st = ondisk.vectors(ondisk.episode_table(ds, k), "observation.state")
        a = first + row["retained_start"]
        np.testing.assert_allclose(st[:, lay.slice("right.joints")][:, :6], q[a : a + len(st)], atol=2e-6)
        np.testing.assert_allclose(st[:, lay.slice("body.aux")][:, :2], [fm.CALIBRATION] * len(st), atol=1e-7)


def test_static_messages_hold_in_every_episode_of_a_split_recording(tmp_path):
    tr = fm.write(tmp_path / "ep.mcap", "protobuf", seconds=3, camera=False, marks=(0, 75))
    source = {"format": "mcap", "files": ["*.mcap"], "revision": "test", "control_hz": 50,
              "robot": {"name": "yam", "embodiment": "yam_test"},
              "episodes": {"mode": "topic", "topic": "/episode-start"}}  # fmt: skip
    c = _contract(tmp_path, cameras=[], source=source, tiers={"min_length_steps": 10})
    r = _cli("convert", c, "-o", tmp_path / "ds", "--workers", "1")
    assert r.returncode == 0, r.stderr + r.stdout
    _check_static_episodes(tmp_path / "ds", tr["q"], [0, 75])


@pytest.mark.slow
def test_protobuf_channels_need_the_protobuf_extra_and_json_needs_none(tmp_path):
    from hidden_extras import run_hidden

    for enc in ENCODINGS:
        (tmp_path / enc).mkdir()
        fm.write(tmp_path / enc / "ep0.mcap", enc, seconds=2, camera=False)
        _contract(tmp_path / enc, cameras=[])
    r = run_hidden(tmp_path, "plan", tmp_path / "protobuf/contract.yaml", "-o", tmp_path / "out")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert (
        "ep0.mcap: reading its protobuf channels needs google.protobuf, from the [protobuf] extra" in lines[0]
    )
    assert not (tmp_path / "out").exists()
    r = run_hidden(tmp_path, "audit", tmp_path / "protobuf/ep0.mcap")
    assert r.returncode == 2 and "[protobuf] extra" in r.stderr and "Traceback" not in r.stderr
    r = run_hidden(tmp_path, "plan", tmp_path / "json/contract.yaml", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr[-2000:]


def test_format_ros2_mcap_for_a_protobuf_mcap_is_refused_in_one_line(tmp_path):
    fm.write(tmp_path / "ep0.mcap", "protobuf", seconds=2, camera=False)
    source = {"format": "ros2-mcap", "files": ["*.mcap"], "revision": "test", "control_hz": 50,
              "robot": {"name": "yam", "embodiment": "yam_test"}}  # fmt: skip
    r = _cli("plan", _contract(tmp_path, cameras=[], source=source), "-o", tmp_path / "plan")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert (
        "ep0.mcap: the contract declares format ros2-mcap, but this is an MCAP file with protobuf channels"
        in lines[0]
    )
    assert "(format: mcap)" in lines[0] and not (tmp_path / "plan").exists()


@pytest.mark.parametrize("enc", ENCODINGS)
def test_damaged_files_give_episode_errors_never_an_exception(tmp_path, enc):
    """Byte flips and truncations anywhere in a small JSON or protobuf MCAP."""
    good = tmp_path / "good.mcap"
    fm.write(good, enc, seconds=1, camera=False, chunk_size=2048)
    assert mcap_msgs.read(EpisodeRef("mcap", good, "good"), REQUESTS[:5], ReadOptions()).ok
    data = good.read_bytes()
    rng = np.random.default_rng(7)
    bad = tmp_path / "bad.mcap"
    for case in range(25):
        b = bytearray(data)
        if case % 5 == 4:
            b = b[: int(rng.integers(8, len(b)))]
        else:
            for at in rng.integers(0, len(b), size=8):
                b[at] ^= 0xFF
        bad.write_bytes(bytes(b))
        ep = mcap_msgs.read(EpisodeRef("mcap", bad, "bad"), REQUESTS[:5], ReadOptions())
        assert all("\n" not in str(e) for e in ep.errors)
        try:
            mcap_msgs.audit(bad)
        except Exception as e:  # an unreadable file is one AdapterError line
            assert type(e).__name__ == "AdapterError" and "\n" not in str(e), repr(e)


def test_a_damaged_summary_reads_through_the_data_section(recording, tmp_path):
    import struct

    enc, path, tr = recording
    data = bytearray(path.read_bytes())
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 4 - 8 - 8)[0]
    assert 0 < summary_start < len(data) - 37
    for at in range(summary_start + 1, len(data) - 37, 7):  # the footer and magic stay
        data[at] ^= 0x5A
    bad = tmp_path / "bad_summary.mcap"
    bad.write_bytes(bytes(data))
    ep = _read(bad)
    assert ep.ok, ep.errors
    np.testing.assert_array_equal(ep.streams["/right-arm-state"].values["q"], tr["q"][:, ::-1])
    assert len(ep.images["/top-camera"]) == len(tr["t"]) // 5
    assert ep.metadata["static_messages"] == {"/calibration": 1}


def test_a_recording_in_simulated_time_has_no_static_messages(tmp_path):
    """Log times from 0 (a simulator's clock): time 0 is the first step, not a latched message."""
    path = tmp_path / "sim.mcap"
    tr = fm.write(path, "json", seconds=2, camera=False, t0=0)
    ep = _read(path, REQUESTS[:5])
    assert ep.ok and "static_messages" not in ep.metadata
    assert ep.streams["/calibration"].recv_ns.tolist() == [0]
    np.testing.assert_array_equal(ep.streams["/right-arm-state"].header_ns, tr["stamps"])
    a = mcap_msgs.audit(path)
    assert (
        not any("static" in n for n in a["notes"])
        and abs(a["duration_s"] - (len(tr["t"]) - 1) / 50 - 1e-3) < 1e-6
    )


def test_the_decoders_plug_into_the_mcap_reader(recording):
    """MessageDecoders is an `mcap` DecoderFactory: any mcap reader decodes the file's JSON/protobuf with it."""
    from mcap.reader import make_reader

    from adapters.mcap_decode import MessageDecoders

    enc, path, tr = recording
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[MessageDecoders()])
        msgs = [m for _, _, _, m in r.iter_decoded_messages(topics=["/right-arm-state"])]
    pos = [list(m["position"] if enc == "json" else m.position) for m in msgs]
    np.testing.assert_array_equal(pos, tr["q"])
    assert MessageDecoders().decoder_for("flatbuffer", None) is None  # not ours: the next factory's


def test_a_file_mixing_ros2_and_protobuf_channels_reads_both(tmp_path):
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    cls = fm.proto_classes()["abc.Gripper"]
    path = tmp_path / "mixed.mcap"
    js_def = (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    )
    q = np.stack([np.linspace(0, 1, 20) + k for k in range(6)], axis=1)
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="tests")
        ros_ch = w.register_channel(
            "/joint_states",
            "cdr",
            w.register_schema("sensor_msgs/msg/JointState", "ros2msg", js_def.encode()),
        )
        pb_ch = w.register_channel(
            "/gripper",
            "protobuf",
            w.register_schema("abc.Gripper", "protobuf", fm.descriptor_set("abc.Gripper")),
        )
        for k in range(20):
            t = fm.T0 + k * 20_000_000
            st = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
            m = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](stamp=st, frame_id=""),
                name=fm.JOINTS,
                position=q[k],
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            w.add_message(
                ros_ch, log_time=t, publish_time=t, data=store.serialize_cdr(m, "sensor_msgs/msg/JointState")
            )
            g = cls(position=[k / 20])
            g.timestamp.seconds, g.timestamp.nanos = t // 10**9, t % 10**9
            w.add_message(pb_ch, log_time=t, publish_time=t, data=g.SerializeToString())
        w.finish()  # fmt: skip
    assert not mcap_msgs.is_ros2(path)
    ep = _read(path, [StreamRequest("/joint_states", (FieldRequest("q", "position", names=tuple(fm.JOINTS)),)),
                      StreamRequest("/gripper", (FieldRequest("g", "position[0]"),))])  # fmt: skip
    assert ep.ok, ep.errors
    assert ep.metadata["reader"] == "mcap-cdr+protobuf"
    np.testing.assert_array_equal(ep.streams["/joint_states"].values["q"], q)
    np.testing.assert_array_equal(ep.streams["/joint_states"].header_ns, ep.streams["/gripper"].header_ns)
    np.testing.assert_allclose(ep.streams["/gripper"].values["g"][:, 0], np.arange(20) / 20)
