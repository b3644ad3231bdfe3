"""ABC-130k's raw release (`XDOF/ABC-130k`, MCAP with protobuf messages), as ../shared/CORPUS-SOURCES.md §1
describes it: the same episodes as the LeRobot port's replica (`abc130k.episode`, same seed, same numbers)
before the exporter resampled them, so that both paths can be held against each other.

Layout [D, HF card; amazon-far/abc@e5e1fbc6 export_mcap.py]:
`data/train/task=<task>/episode_<uuid>/episode.mcap` and `annotation.mcap` beside it. episode.mcap holds
`/{left,right}-arm-state` (6 joints, rad), `/{left,right}-ee-state` (the gripper, 1 value),
`/{left,right}-arm-action`, `/{left,right}-ee-action` (the commands), every one read at its field
`position`, and the cameras `/top-camera`, `/left-wrist-camera`, `/right-wrist-camera`; the per-session
`session-metadata` is an MCAP metadata record. annotation.mcap holds `/instruction` and
`/subtask-annotation`.

Not published, and chosen here [I]: the message types (`abc.JointState {timestamp, position[]}`; the
cameras as `foxglove.CompressedVideo`, H.264 with no B-frames, one access unit per message, which is what
"H.264 chunks" reads as), each topic's own rate (90 Hz for the arms and grippers, 30 Hz for the cameras),
the instruction's field (`abc.Instruction.text`), and the camera sizes (the mono top camera at its
documented 640 x 480; the wrists at 320 x 240). Stereo episodes (their 1920 x 1200 pair) are not
reproduced.

Quirks reproduced:
- `streams_at_their_own_rates`: every topic at its own jittered clock; the exporter's port takes, at each
  tick of a fixed 30 Hz clock, the last sample at or before it (`fixed_clock_30hz_causal`). The sample just
  before each tick holds the port's value, so an as-of read of the raw topics gives the port's numbers.
- `topic_missing`: the episode whose port copy is zero-filled (`abc130k.ZERO_FILLED_EPISODE`) has no
  `/right-arm-state` at all: the raw file says what the port hides.
- `language_in_annotation_mcap`: the instruction is in the sidecar file, not in episode.mcap.
- `h264_chunks`: the cameras are H.264 streams split into messages, decodable only from their start.
- `gripper_overshoot`: as the port (the measured gripper reads 1.03 open).
"""

from __future__ import annotations

import hashlib
import uuid
from fractions import Fraction
from pathlib import Path

import numpy as np

from dataengine.synth.replicas import abc130k
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout, frame

URDF = abc130k.URDF
FPS = abc130k.FPS
TICK_NS = 33_333_333  # the exporter's clock (export_mcap.py)
SUBSTEPS = 3  # the arm and gripper topics sample three times per tick: 90 Hz
T0 = 1_750_000_000 * 1_000_000_000  # 2025: wall-clock stamps
CAMERAS = [
    Camera("/top-camera", 640, 480, "primary"),
    Camera("/left-wrist-camera", 320, 240, "wrist_left"),
    Camera("/right-wrist-camera", 320, 240, "wrist_right"),
]
# topic -> (port column, first index, width)
TOPICS = {
    "/left-arm-state": ("observation.state", 0, 6),
    "/left-ee-state": ("observation.state", 6, 1),
    "/right-arm-state": ("observation.state", 7, 6),
    "/right-ee-state": ("observation.state", 13, 1),
    "/left-arm-action": ("action", 0, 6),
    "/left-ee-action": ("action", 6, 1),
    "/right-arm-action": ("action", 7, 6),
    "/right-ee-action": ("action", 13, 1),
}
MISSING = "/right-arm-state"  # in the zero-filled episode


def layout() -> ReplicaLayout:
    return ReplicaLayout(robot_type="yam_bimanual", fps=FPS, features={}, cameras=CAMERAS)


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    ep, truth = abc130k.episode(e, seed, duration_s, episodes)
    eid = str(uuid.UUID(bytes=hashlib.sha1(f"abc130k {seed} {e}".encode()).digest()[:16]))
    quirks = ["streams_at_their_own_rates", "language_in_annotation_mcap", "h264_chunks", "gripper_overshoot"]
    missing = MISSING if "zero_filled_topic" in truth["quirks"] else ""
    if missing:
        quirks.append("topic_missing")
    task = truth["task"]
    rel = f"data/train/task={task.replace(' ', '_')}/episode_{eid}/episode.mcap"
    cols = {**ep.columns, "episode_id": eid, "missing_topic": missing, "file": rel}
    return ReplicaEpisode(cols, ep.task), {**truth, "quirks": quirks, "file": rel, "missing_topic": missing}


# --- protobuf types, from FileDescriptorProtos (no .proto compiler) ----------------------------------------


def _files():
    from google.protobuf import descriptor_pb2, timestamp_pb2

    F = descriptor_pb2.FieldDescriptorProto
    ts = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(ts)
    stamp = ("timestamp", F.TYPE_MESSAGE, F.LABEL_OPTIONAL, ".google.protobuf.Timestamp")

    def message(fdp, name, fields):
        m = fdp.message_type.add(name=name)
        for k, (fname, ftype, label, tname) in enumerate(fields, 1):
            f = m.field.add(name=fname, number=k, type=ftype, label=label)
            if tname:
                f.type_name = tname

    opt, rep = F.LABEL_OPTIONAL, F.LABEL_REPEATED
    abc = descriptor_pb2.FileDescriptorProto(
        name="abc/robot.proto", package="abc", syntax="proto3", dependency=["google/protobuf/timestamp.proto"]
    )
    message(abc, "JointState", [stamp, ("position", F.TYPE_DOUBLE, rep, None)])
    message(abc, "Instruction", [stamp, ("text", F.TYPE_STRING, opt, None)])
    message(abc, "Subtask", [stamp, ("start", F.TYPE_MESSAGE, opt, ".google.protobuf.Timestamp"),
                             ("end", F.TYPE_MESSAGE, opt, ".google.protobuf.Timestamp"),
                             ("text", F.TYPE_STRING, opt, None)])  # fmt: skip
    fox = descriptor_pb2.FileDescriptorProto(
        name="foxglove/CompressedVideo.proto", package="foxglove", syntax="proto3",
        dependency=["google/protobuf/timestamp.proto"],
    )  # fmt: skip
    # field numbers as foxglove's schema: timestamp 1, frame_id 2, data 3, format 4
    message(fox, "CompressedVideo", [stamp, ("frame_id", F.TYPE_STRING, opt, None),
                                     ("data", F.TYPE_BYTES, opt, None), ("format", F.TYPE_STRING, opt, None)])  # fmt: skip
    return ts, abc, fox


def _schemas() -> tuple[dict[str, type], dict[str, bytes]]:
    """Message classes and each type's FileDescriptorSet (as Foxglove's writer stores a schema)."""
    from google.protobuf import descriptor_pb2, message_factory

    ts, abc, fox = _files()
    classes = message_factory.GetMessages([ts, abc, fox])
    sets = {}
    for name in classes:
        fds = descriptor_pb2.FileDescriptorSet()
        fds.file.extend([ts, abc if name.startswith("abc.") else fox])
        sets[name] = fds.SerializeToString()
    return classes, sets


# --- what is recorded --------------------------------------------------------------------------------------


def _stamps(n: int, rng: np.random.Generator, per_tick: int) -> tuple[np.ndarray, np.ndarray]:
    """(stamp ns, tick) of a topic's samples: at each tick k one sample up to 3 ms before it (exactly at
    the first), then per_tick - 1 more before the next tick."""
    ticks = T0 + np.arange(n, dtype=np.int64) * TICK_NS
    first = ticks - np.r_[0, rng.integers(200_000, 3_000_000, n - 1)]
    out, tick = [first], [np.arange(n)]
    for j in range(1, per_tick):
        out.append(ticks + j * TICK_NS // per_tick + rng.integers(-1_000_000, 1_000_000, n))
        tick.append(np.arange(n) + j / per_tick)
    st, tk = np.concatenate(out), np.concatenate(tick)
    order = np.argsort(st, kind="stable")
    return st[order], tk[order]


def _values(port: np.ndarray, tick: np.ndarray) -> np.ndarray:
    """The signal at fractional ticks: the port's value at whole ones, linear between (held after the last)."""
    k = np.minimum(np.floor(tick).astype(int), len(port) - 1)
    nxt = np.minimum(k + 1, len(port) - 1)
    w = (tick - np.floor(tick))[:, None]
    return port[k] * (1 - w) + port[nxt] * w


def _h264(cam: Camera, n: int) -> list[bytes]:
    """n frames as H.264 access units (Annex B, no B-frames, parameter sets at every keyframe)."""
    import av

    cc = av.CodecContext.create("libx264", "w")
    cc.width, cc.height, cc.pix_fmt = cam.width, cam.height, "yuv420p"
    cc.time_base, cc.gop_size = Fraction(1, FPS), FPS
    cc.options = {
        "preset": "veryfast",
        "crf": "23",
        "threads": "1",
        "x264-params": "bframes=0:repeat-headers=1",
    }
    out = []
    for k in range(n):
        vf = av.VideoFrame.from_ndarray(frame(k, cam), format="bgr24").reformat(format="yuv420p")
        vf.pts = k
        out += [bytes(p) for p in cc.encode(vf)]
    out += [bytes(p) for p in cc.encode(None)]
    assert len(out) == n, (len(out), n)
    return out


def _messages(ep: ReplicaEpisode, rng: np.random.Generator) -> list[tuple[str, str, int, dict]]:
    """(topic, type, stamp ns, fields) of episode.mcap, in stamp order."""
    n, c = ep.frames, ep.columns
    out = []
    for topic, (col, a, w) in TOPICS.items():
        if topic == c["missing_topic"]:
            continue
        st, tick = _stamps(n, rng, SUBSTEPS)
        vals = _values(np.asarray(c[col], dtype=np.float64)[:, a : a + w], tick)
        out += [
            (topic, "abc.JointState", int(s), {"position": v.tolist()}) for s, v in zip(st, vals, strict=True)
        ]
    for cam in CAMERAS:
        st, _ = _stamps(n, rng, 1)
        chunks = _h264(cam, n)
        out += [(cam.key, "foxglove.CompressedVideo", int(s),
                 {"frame_id": cam.key.strip("/"), "data": d, "format": "h264"})
                for s, d in zip(st, chunks, strict=True)]  # fmt: skip
    return sorted(out, key=lambda m: m[2])


def _fill(cls, stamp_ns: int, fields: dict):
    m = cls()
    m.timestamp.seconds, m.timestamp.nanos = divmod(stamp_ns, 1_000_000_000)
    for k, v in fields.items():
        if isinstance(v, list):
            getattr(m, k).extend(v)
        elif isinstance(v, dict):
            getattr(m, k).seconds, getattr(m, k).nanos = divmod(v["ns"], 1_000_000_000)
        else:
            setattr(m, k, v)
    return m.SerializeToString()


def _write_mcap(path: Path, msgs, classes, sets, metadata: dict | None = None) -> None:
    from mcap.writer import Writer

    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="dataengine synth --dataset abc130k_mcap")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for topic, tname, stamp, fields in msgs:
            if tname not in schemas:
                schemas[tname] = w.register_schema(tname, "protobuf", sets[tname])
            if topic not in channels:
                channels[topic] = w.register_channel(topic, "protobuf", schemas[tname])
            log = stamp + 1_500_000  # received 1.5 ms after it was stamped
            w.add_message(
                channels[topic], log_time=log, publish_time=log, data=_fill(classes[tname], stamp, fields)
            )
        if metadata:
            w.add_metadata("session-metadata", metadata)
        w.finish()


def write_release(root: Path, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list[Path]:
    """Every episode's folder: episode.mcap (its topics, session-metadata) and annotation.mcap."""
    classes, sets = _schemas()
    written = []
    for e, ep in enumerate(episodes):
        c = ep.columns
        rng = np.random.default_rng([e, 1300])
        path = Path(root) / str(c["file"])
        meta = {
            "episode_id": str(c["episode_id"]),
            "robot": "yam_bimanual",
            "stereo": "false",
            "task": ep.task,
        }
        _write_mcap(path, _messages(ep, rng), classes, sets, meta)
        end = T0 + (ep.frames - 1) * TICK_NS
        notes = [
            ("/instruction", "abc.Instruction", T0, {"text": ep.task}),
            (
                "/subtask-annotation",
                "abc.Subtask",
                T0,
                {"start": {"ns": T0}, "end": {"ns": end}, "text": ep.task},
            ),
        ]
        _write_mcap(path.parent / "annotation.mcap", notes, classes, sets)
        written += [path, path.parent / "annotation.mcap"]
    return written


def adapt_contract(doc: dict) -> str:
    doc["source"]["files"] = ["source/data/train/task=*/episode_*/episode.mcap"]
    return "source.files pointed at the replica's episode files"
