"""MCAP recordings with JSON or protobuf messages (the Foxglove convention), written with the `mcap` writer,
with their ground truth: one 6-joint arm with a gripper and a camera, like a raw ABC-130k episode.

Protobuf classes are built here from FileDescriptorProtos (no .proto compiler); the file carries them as a
FileDescriptorSet per schema, as Foxglove's writer does. JSON messages carry a JSON Schema.

Topics (stamps are {sec, nsec} / google.protobuf.Timestamp at `timestamp`; log time 1 ms later):
- /right-arm-state   abc.ArmState {timestamp, name[6], position[6], velocity[6]}, rad, at `hz`
- /bimanual-action   abc.Bimanual {timestamp, arms: [ArmState left, ArmState right]}: the commanded joints
                     (state of the next step), the right arm at `arms[1].position`
- /right-ee-state    abc.Gripper {timestamp, position[1]}: opening fraction (1 = open)
- /right-ee-pose     foxglove.PoseInFrame {timestamp, frame_id, pose {position, orientation}}
- /calibration       abc.Calibration {offsets[2]}: one static message, logged at time 0
- /top-camera        foxglove.CompressedImage {timestamp, frame_id, data, format}: JPEG at hz / 5
- /episode-start     abc.Marker {timestamp}: at the steps `marks` names (an episode split), none by default
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

T0 = 1_717_171_717 * 1_000_000_000  # 2024: wall-clock log times
LAG_NS = 1_000_000  # log time = stamp + 1 ms
JOINTS = [f"joint{k}" for k in range(1, 7)]
CALIBRATION = [0.25, -0.5]


def trajectory(n: int, hz: float, t0: int = T0) -> dict:
    t = np.arange(n) / hz
    q = np.stack([0.4 * np.sin(2 * np.pi * 0.3 * t + k) + 0.1 * k for k in range(6)], axis=1)
    qd = np.stack([0.4 * 2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * t + k) for k in range(6)], axis=1)
    grip = 0.5 + 0.5 * np.cos(2 * np.pi * 0.2 * t)
    stamps = t0 + np.round(t * 1e9).astype(np.int64)
    return {"t": t, "q": q, "qd": qd, "grip": grip, "stamps": stamps}


def _jpeg(k: int) -> bytes:
    import cv2

    img = np.zeros((48, 64, 3), dtype=np.uint8)
    img[:, :, 1] = np.linspace(40, 200, 64, dtype=np.uint8)[
        None, :
    ]  # never flat (pass 2 refuses flat frames)
    cv2.putText(img, str(k), (4, 36), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (255, 255, 255), 2)
    ok, buf = cv2.imencode(".jpg", img)
    assert ok
    return buf.tobytes()


# --- protobuf ---------------------------------------------------------------------------------------------


def proto_files():
    """FileDescriptorProtos of abc/robot.proto and foxglove/*.proto, plus google/protobuf/timestamp.proto."""
    from google.protobuf import descriptor_pb2, timestamp_pb2

    F = descriptor_pb2.FieldDescriptorProto
    ts = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(ts)

    def msg(fdp, name, fields):
        m = fdp.message_type.add(name=name)
        for k, (fname, ftype, label, tname) in enumerate(fields, 1):
            f = m.field.add(name=fname, number=k, type=ftype, label=label)
            if tname:
                f.type_name = tname

    opt, rep = F.LABEL_OPTIONAL, F.LABEL_REPEATED
    stamp = ("timestamp", F.TYPE_MESSAGE, opt, ".google.protobuf.Timestamp")
    robot = descriptor_pb2.FileDescriptorProto(
        name="abc/robot.proto", package="abc", syntax="proto3", dependency=["google/protobuf/timestamp.proto"]
    )
    msg(robot, "ArmState", [stamp, ("name", F.TYPE_STRING, rep, None), ("position", F.TYPE_DOUBLE, rep, None),
                            ("velocity", F.TYPE_DOUBLE, rep, None)])  # fmt: skip
    msg(robot, "Bimanual", [stamp, ("arms", F.TYPE_MESSAGE, rep, ".abc.ArmState")])
    msg(robot, "Gripper", [stamp, ("position", F.TYPE_DOUBLE, rep, None)])
    msg(robot, "Calibration", [("offsets", F.TYPE_DOUBLE, rep, None)])
    msg(robot, "Marker", [stamp])
    fox = descriptor_pb2.FileDescriptorProto(
        name="foxglove/geometry.proto", package="foxglove", syntax="proto3",
        dependency=["google/protobuf/timestamp.proto"],
    )  # fmt: skip
    d = F.TYPE_DOUBLE
    msg(fox, "Vector3", [("x", d, opt, None), ("y", d, opt, None), ("z", d, opt, None)])
    msg(
        fox,
        "Quaternion",
        [("x", d, opt, None), ("y", d, opt, None), ("z", d, opt, None), ("w", d, opt, None)],
    )
    msg(fox, "Pose", [("position", F.TYPE_MESSAGE, opt, ".foxglove.Vector3"),
                      ("orientation", F.TYPE_MESSAGE, opt, ".foxglove.Quaternion")])  # fmt: skip
    msg(fox, "PoseInFrame", [stamp, ("frame_id", F.TYPE_STRING, opt, None),
                             ("pose", F.TYPE_MESSAGE, opt, ".foxglove.Pose")])  # fmt: skip
    msg(fox, "CompressedImage", [stamp, ("frame_id", F.TYPE_STRING, opt, None), ("data", F.TYPE_BYTES, opt, None),
                                 ("format", F.TYPE_STRING, opt, None)])  # fmt: skip
    return ts, robot, fox


def proto_classes() -> dict[str, type]:
    from google.protobuf import message_factory

    return message_factory.GetMessages(list(proto_files()))


def descriptor_set(type_name: str) -> bytes:
    from google.protobuf import descriptor_pb2

    ts, robot, fox = proto_files()
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.extend([ts, robot if type_name.startswith("abc.") else fox])
    return fds.SerializeToString()


# --- the recording ----------------------------------------------------------------------------------------


def _messages(tr: dict, hz: float, camera: bool, marks=()):
    """(topic, type, log_ns, plain dict) in log-time order; stamps as {sec, nsec}."""
    n = len(tr["t"])
    out = [("/calibration", "abc.Calibration", 0, {"offsets": CALIBRATION})]

    def stamp(ns):
        return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}

    for k in range(n):
        st = int(tr["stamps"][k])
        log = st + LAG_NS
        if k in marks:  # an episode starts here (source.episodes: {mode: topic})
            out.append(("/episode-start", "abc.Marker", log, {"timestamp": stamp(st)}))
        q, qd = tr["q"][k].tolist(), tr["qd"][k].tolist()
        out.append(("/right-arm-state", "abc.ArmState", log,
                    {"timestamp": stamp(st), "name": JOINTS, "position": q, "velocity": qd}))  # fmt: skip
        target = tr["q"][min(k + 1, n - 1)].tolist()
        left = {"timestamp": stamp(st), "name": [], "position": [0.0] * 6, "velocity": []}
        right = {"timestamp": stamp(st), "name": [], "position": target, "velocity": []}
        out.append(("/bimanual-action", "abc.Bimanual", log, {"timestamp": stamp(st), "arms": [left, right]}))
        out.append(
            ("/right-ee-state", "abc.Gripper", log, {"timestamp": stamp(st), "position": [tr["grip"][k]]})
        )
        pose = {"position": {"x": 0.3 + 0.05 * np.sin(tr["t"][k]), "y": 0.0, "z": 0.2},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}  # fmt: skip
        out.append(("/right-ee-pose", "foxglove.PoseInFrame", log,
                    {"timestamp": stamp(st), "frame_id": "base", "pose": pose}))  # fmt: skip
        if camera and k % 5 == 0:
            out.append(("/top-camera", "foxglove.CompressedImage", log,
                        {"timestamp": stamp(st), "frame_id": "cam", "data": _jpeg(k), "format": "jpeg"}))  # fmt: skip
    return out


def _json_schema(plain: dict) -> dict:
    def of(v):
        if isinstance(v, bool):
            return {"type": "boolean"}
        if isinstance(v, (int, float)):
            return {"type": "number"}
        if isinstance(v, (str, bytes)):
            return {"type": "string", **({"contentEncoding": "base64"} if isinstance(v, bytes) else {})}
        if isinstance(v, list):
            return {"type": "array", "items": of(v[0]) if v else {}}
        return {"type": "object", "properties": {k: of(x) for k, x in v.items()}}

    return of(plain)


def _to_json(v):
    if isinstance(v, bytes):
        return base64.b64encode(v).decode()
    if isinstance(v, dict):
        return {k: _to_json(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_to_json(x) for x in v]
    return v


def _fill(m, plain: dict):
    """A protobuf message filled from its plain form."""
    for k, v in plain.items():
        if k == "timestamp":
            m.timestamp.seconds, m.timestamp.nanos = v["sec"], v["nsec"]
        elif isinstance(v, dict):
            _fill(getattr(m, k), v)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for x in v:
                _fill(getattr(m, k).add(), x)
        elif isinstance(v, list):
            getattr(m, k).extend(v)
        else:
            setattr(m, k, v)
    return m


def write(
    path: Path,
    encoding: str = "protobuf",
    seconds: float = 4.0,
    hz: float = 50.0,
    camera: bool = True,
    chunk_size: int = 64 * 1024,
    use_index: bool = True,
    marks: tuple[int, ...] = (),
    t0: int = T0,
) -> dict:
    """Write the recording in `encoding` (protobuf or json); returns its ground truth. `marks`: steps at
    which a message on /episode-start begins an episode; `t0`: the first stamp (0: simulated time)."""
    from mcap.writer import IndexType, Writer

    tr = trajectory(int(seconds * hz), hz, t0)
    msgs = _messages(tr, hz, camera, marks)
    classes = proto_classes() if encoding == "protobuf" else {}
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, index_types=IndexType.ALL if use_index else IndexType.NONE,
                   use_summary_offsets=use_index)  # fmt: skip
        w.start(profile="", library="tests/support/foxglove_mcap.py")
        channels: dict[str, int] = {}
        for topic, tname, log, plain in msgs:
            if topic not in channels:
                if encoding == "protobuf":
                    sid = w.register_schema(tname, "protobuf", descriptor_set(tname))
                else:
                    sid = w.register_schema(tname, "jsonschema", json.dumps(_json_schema(plain)).encode())
                channels[topic] = w.register_channel(topic, encoding, sid)
            if encoding == "protobuf":
                data = _fill(classes[tname](), plain).SerializeToString()
            else:
                data = json.dumps(_to_json(plain)).encode()
            w.add_message(channels[topic], log_time=log, publish_time=log, data=data)
        w.finish()
    return tr
