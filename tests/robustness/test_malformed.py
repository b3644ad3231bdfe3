"""The malformed-input catalogue: damaged inputs of every format, each a row of CASES. Every one gives a
one-line message naming the file, episode and field, with exit 2 or a rejection reason code, never a
traceback; nothing partial is left in the output, and the other episodes still convert. The README's
catalogue table is these rows."""

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from dataengine.synth import SynthConfig, write_synthetic

N = 3  # episodes in each base source


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


# --- base sources, written once --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    d = tmp_path_factory.mktemp("malformed_bases")
    for fmt in ("ros1", "ros2-mcap", "hdf5", "lerobot"):
        write_synthetic(d / fmt, SynthConfig(fmt=fmt, episodes=N, seed=4, duration_s=4, width=64, height=48))
    _bag(d / "bag" / "source", {})
    _bag_contract(d / "bag")
    return d


# A hand-written ROS 1 bag per episode, for damage no synthetic source plants: joint states at 50 Hz, one
# JPEG camera at 25 Hz, a task string. `damage` changes what one episode records.
def _bag(src: Path, damage: dict, episode: int = 1) -> None:
    import cv2
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    src.mkdir(parents=True, exist_ok=True)
    for e in range(N):
        dmg = damage if e == episode else {}
        path = src / f"episode_{e:03d}.bag"
        path.unlink(missing_ok=True)
        w = Writer(path)
        w.open()
        cj = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        cc = w.add_connection("/camera/image/compressed", "sensor_msgs/msg/CompressedImage", typestore=store)
        ct = w.add_connection("/task", "std_msgs/msg/String", typestore=store)
        w.add_connection("/empty", "sensor_msgs/msg/JointState", typestore=store)  # declared, never written
        t0 = 1_700_000_000_000_000_000 + e * 10**12
        task = dmg.get("task", "move the arm")
        body = task if isinstance(task, bytes) else task.encode()
        raw_task = len(body).to_bytes(4, "little") + body  # a ROS 1 string, bytes as given (maybe not UTF-8)
        w.write(ct, t0, raw_task)
        for k in range(200):
            t = t0 + k * 20_000_000
            stamp_ns = t
            if dmg.get("duplicate") and 50 <= k < 60:
                stamp_ns = t0 + 50 * 20_000_000
            if dmg.get("year") and k == 100:  # ROS time is 32-bit seconds: 2037 is as late as it goes
                stamp_ns = {1970: 5 * 10**9, 2037: 2_114_380_800 * 10**9}[dmg["year"]]
            st = T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
            h = T["std_msgs/msg/Header"](seq=k, stamp=st, frame_id="base")
            q = np.sin(np.arange(6) * 0.3 + 0.02 * k + 0.1 * e)  # episodes differ: no two are copies
            if dmg.get("nan") and 80 <= k < 84:
                q[2] = dmg["nan"]
            names = [f"j{i}" for i in range(6)]
            if dmg.get("rename") and k >= 100:
                names = names[::-1]
                q = q[::-1].copy()
            js = T["sensor_msgs/msg/JointState"](
                header=h, name=names, position=q, velocity=np.zeros(0), effort=np.zeros(0)
            )
            w.write(cj, t, store.serialize_ros1(js, "sensor_msgs/msg/JointState"))
            if k % 2 == 0:
                hw = (48, 64) if not (dmg.get("resize") and k >= 100) else (96, 128)
                img = np.full((*hw, 3), 40 + (k * 3) % 150, np.uint8)
                img[:, : hw[1] // 2] //= 2  # texture: a flat picture is refused as empty
                if dmg.get("black") and 100 <= k < 120:
                    img[:] = 0
                if dmg.get("freeze_cam") and 60 <= k < 150:
                    img = np.full((*hw, 3), 90, np.uint8)
                    img[:, : hw[1] // 2] //= 2
                data = cv2.imencode(".jpg", img)[1].tobytes()
                if dmg.get("corrupt_jpeg") and k == 100:
                    data = data[:20] + b"\x00" * (len(data) - 20)
                msg = T["sensor_msgs/msg/CompressedImage"](
                    header=h, format="jpeg", data=np.frombuffer(data, np.uint8)
                )
                w.write(cc, t, store.serialize_ros1(msg, "sensor_msgs/msg/CompressedImage"))
        w.close()


def _bag_contract(d: Path) -> None:
    (d / "contract.yaml").write_text(
        """contract_version: 1
name: bag
source:
  format: ros1
  files: ["source/*.bag"]
  revision: test
  control_hz: 25
  robot: {name: arm, embodiment: arm}
canonical_frame: base_link
cameras: [{view: primary, stream: /camera/image/compressed, encoding: jpeg}]
language: {source: stream, stream: /task}
control: {supervision: joint, action_source: next_state}
fields:
  - {name: q, kind: joints, role: state, stream: /joint_states, select: {names: [j0, j1, j2, j3, j4, j5]},
     unit: rad, target: right.joints}
tiers: {min_length_steps: 10}
"""
    )


# --- damage ------------------------------------------------------------------------------------------------


def _truncate(f: Path, frac: float) -> None:
    f.write_bytes(f.read_bytes()[: int(f.stat().st_size * frac)])


def _flip(f: Path, at: float, n: int = 16) -> None:
    b = bytearray(f.read_bytes())
    i = int(len(b) * at)
    for k in range(i, min(i + n, len(b))):
        b[k] ^= 0xFF
    f.write_bytes(bytes(b))


def _mcap_without_summary(d: Path) -> None:
    """The same messages in an MCAP with no summary, no index and no chunks (a recorder killed before its
    footer, then closed by hand)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, IndexType, Writer

    f = next(d.glob("*.mcap"))
    with open(f, "rb") as src:
        r = make_reader(src)
        summary = r.get_summary()
        msgs = list(r.iter_messages())
    tmp = f.with_suffix(".new")
    with open(tmp, "wb") as out:
        w = Writer(
            out,
            chunk_size=1 << 30,
            compression=CompressionType.NONE,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_chunking=False,
            use_statistics=False,
            use_summary_offsets=False,
        )
        w.start(profile="ros2", library="test")
        sid, cid = {}, {}
        for s in summary.schemas.values():
            sid[s.id] = w.register_schema(s.name, s.encoding, s.data)
        for c in summary.channels.values():
            cid[c.id] = w.register_channel(c.topic, c.message_encoding, sid[c.schema_id], c.metadata)
        for _s, ch, m in msgs:
            w.add_message(cid[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()
    tmp.replace(f)


def _hdf5(f: Path, key: str, data) -> None:
    import h5py

    with h5py.File(f, "a") as h:
        del h[f"data/demo_0/{key}"]
        if data is not None:
            h[f"data/demo_0/{key}"] = data


def _lerobot_length(root: Path, episode: int, length: int) -> None:
    p = root / "meta/episodes.jsonl"
    rows = [json.loads(x) for x in p.read_text().splitlines()]
    rows[episode]["length"] = length
    p.write_text("".join(json.dumps(r) + "\n" for r in rows))


def _shorter_video(root: Path, episode: int) -> None:
    import av

    f = next(root.glob(f"videos/chunk-000/observation.images.primary/episode_{episode:06d}.mp4"))
    with av.open(str(f)) as c:
        frames = [fr.to_ndarray(format="rgb24") for fr in c.decode(video=0)]
        fps = c.streams.video[0].average_rate
    half = frames[: len(frames) // 2]
    with av.open(str(f), "w", format="mp4") as c:
        s = c.add_stream("libx264", rate=fps)
        s.width, s.height, s.pix_fmt = half[0].shape[1], half[0].shape[0], "yuv420p"
        for a in half:
            for p in s.encode(av.VideoFrame.from_ndarray(a, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def _copyable_video(root: Path, episode: int, picture) -> None:
    """The episode's primary view re-encoded as the synthetic LeRobot writer encodes it (H.264, no B-frames,
    the control rate: pass 2 stream-copies it), every frame `picture(first frame)`."""
    import av

    f = next(root.glob(f"videos/chunk-000/observation.images.primary/episode_{episode:06d}.mp4"))
    with av.open(str(f)) as c:
        frames = [fr.to_ndarray(format="rgb24") for fr in c.decode(video=0)]
        fps = c.streams.video[0].average_rate
    still = picture(frames[0])
    with av.open(str(f), "w", format="mp4") as c:
        s = c.add_stream("libx264", rate=fps)
        s.width, s.height, s.pix_fmt = still.shape[1], still.shape[0], "yuv420p"
        s.codec_context.gop_size = 10
        s.options = {"crf": "18", "preset": "veryfast", "threads": "1", "x264-params": "bframes=0"}
        for _ in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(still, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def _zarr(d: Path, damage: str | None) -> None:
    import zarr

    t = np.arange(300) / 25
    q = np.sin(np.arange(6)[None, :] * 0.3 + t[:, None])
    g = zarr.open_group(str(d / "lift.zarr"), mode="w")
    if damage != "missing_array":
        g.create_array("data/joint_pos", data=q if damage != "short" else q[:250])
    g.create_array("data/other", data=q)
    g.create_array("meta/episode_ends", data=np.array([100, 200, 300], dtype=np.int64))
    (d / "contract.yaml").write_text(
        """contract_version: 1
name: z
source:
  format: zarr
  files: ["lift.zarr"]
  revision: test
  control_hz: 25
  robot: {name: arm, embodiment: arm}
  episodes: {mode: per_group}
canonical_frame: base_link
language: {source: constant, value: move}
control: {supervision: joint, action_source: next_state}
fields:
  - {name: q, kind: joints, role: state, stream: data/joint_pos, path: "", select: {indices: [0, 1, 2, 3, 4, 5]},
     unit: rad, target: right.joints}
tiers: {min_length_steps: 10}
"""
    )


def _contract_text(d: Path, text: str) -> None:
    (d / "contract.yaml").write_text(text)


def _billion_laughs() -> str:
    lines = ["l0: &l0 [ha, ha, ha, ha, ha, ha, ha, ha, ha]"]
    for k in range(1, 10):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    return "\n".join(lines) + "\ncontract_version: 1\n"


# --- the catalogue -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    kind: str
    base: str  # a base source to copy, or "" for a fresh directory
    damage: object  # fn(dir)
    outcome: str  # "exit2", "rejected", "flagged" (retained, with findings), "read" (read as if whole)
    says: str  # in the one-line message (exit2) or the episode's finding
    reasons: tuple[str, ...] = ()  # the damaged episode's accepted reason codes
    pass2: bool = False  # found only when pixels are decoded: convert, not plan
    episode: str = "episode_001"  # the damaged episode's key


B = "source/episode_001"  # the second episode's file stem in the synthetic sources

# fmt: off
CASES = [
    Case("zero-byte bag", "ros1", lambda d: (d / f"{B}.bag").write_bytes(b""), "rejected", "episode_001.bag",
         ("t0_unreadable",)),
    Case("bag truncated at 10%", "ros1", lambda d: _truncate(d / f"{B}.bag", 0.1), "rejected",
         "episode_001.bag: cannot open bag", ("t0_unreadable",)),
    Case("bag truncated at 50%", "ros1", lambda d: _truncate(d / f"{B}.bag", 0.5), "rejected",
         "episode_001.bag: cannot open bag", ("t0_unreadable",)),
    Case("bag truncated at 90%", "ros1", lambda d: _truncate(d / f"{B}.bag", 0.9), "rejected",
         "episode_001.bag: cannot open bag", ("t0_unreadable",)),
    Case("ROS 1 bag index damaged", "ros1", lambda d: _flip(d / f"{B}.bag", 0.995, 64), "rejected",
         "episode_001.bag: cannot open bag", ("t0_unreadable",)),
    Case("MCAP chunk corrupted (bytes flipped)", "ros2-mcap", lambda d: _flip(next((d / B).glob("*.mcap")), 0.4),
         "rejected", "cannot decode", ("t0_field_missing", "t0_unreadable")),
    Case("MCAP without summary or index", "ros2-mcap", lambda d: _mcap_without_summary(d / B), "read", ""),
    # its MCAP file carries its own schemas: read as a bare MCAP (format ros2-mcap accepts one)
    Case("rosbag2 directory without metadata.yaml", "ros2-mcap", lambda d: (d / B / "metadata.yaml").unlink(),
         "read", ""),
    Case("rosbag2 metadata naming a missing file", "ros2-mcap", lambda d: next((d / B).glob("*.mcap")).unlink(),
         "rejected", "episode_001", ("t0_unreadable",)),
    Case("HDF5 missing dataset", "hdf5", lambda d: _hdf5(d / f"{B}.hdf5", "obs/left_joint_pos", None), "rejected",
         "obs/left_joint_pos", ("t0_field_missing",)),
    Case("HDF5 dataset of the wrong shape", "hdf5",
         lambda d: _hdf5(d / f"{B}.hdf5", "obs/left_joint_pos", np.zeros((100, 3))), "rejected", "left_joint_pos",
         ("t0_field_missing", "t0_length_mismatch")),
    Case("HDF5 dataset of the wrong dtype (strings)", "hdf5",
         lambda d: _hdf5(d / f"{B}.hdf5", "obs/left_joint_pos", np.array([b"x"] * 100)), "rejected",
         "obs/left_joint_pos in demo_0: ValueError", ("t0_field_missing",)),
    Case("a source episode copied under a second name", "hdf5",
         lambda d: shutil.copy(d / f"{B}.hdf5", d / "source/episode_009.hdf5"), "rejected",
         "exact copy of episode", ("t0_duplicate_episode",), episode="episode_009"),
    Case("LeRobot missing parquet", "lerobot",
         lambda d: (d / "source/data/chunk-000/episode_000001.parquet").unlink(), "rejected",
         "episode_000001.parquet", ("t0_unreadable",), episode="episode_000001"),
    Case("LeRobot missing video", "lerobot",
         lambda d: (d / "source/videos/chunk-000/observation.images.primary/episode_000001.mp4").unlink(),
         "rejected", "episode_000001.mp4", ("t0_camera_missing", "t0_unreadable"), episode="episode_000001"),
    Case("LeRobot metadata disagreeing with the data", "lerobot", lambda d: _lerobot_length(d / "source", 1, 7),
         "rejected", "metadata says 7 frames, the parquet has 100 rows", ("t0_length_mismatch",),
         episode="episode_000001"),
    Case("LeRobot video shorter than its rows", "lerobot", lambda d: _shorter_video(d / "source", 1), "rejected",
         "found in pass 2", ("t0_unreadable",), pass2=True, episode="episode_000001"),
    Case("LeRobot camera frozen in a video pass 2 stream-copies", "lerobot",
         lambda d: _copyable_video(d / "source", 1, lambda f: f), "rejected",
         "show one picture while the robot moves", ("t0_camera_frozen",), pass2=True, episode="episode_000001"),
    Case("LeRobot camera black in a video pass 2 stream-copies", "lerobot",
         lambda d: _copyable_video(d / "source", 1, np.zeros_like), "rejected", "is black or flat",
         ("t0_camera_black",), pass2=True, episode="episode_000001"),
    Case("zarr missing array", "", lambda d: _zarr(d, "missing_array"), "rejected", "data/joint_pos",
         ("t0_field_missing",), episode="*"),  # the store lacks it: every episode
    Case("zarr episode_ends past the data", "", lambda d: _zarr(d, "short"), "rejected", "episode_ends reaches 300",
         ("t0_field_missing",), episode="episode_000002"),
    Case("corrupt JPEG mid-episode", "bag", lambda d: _bag(d / "source", {"corrupt_jpeg": True}), "rejected",
         "does not decode", ("t0_unreadable",), pass2=True),
    Case("camera resolution changing mid-episode", "bag", lambda d: _bag(d / "source", {"resize": True}),
         "rejected", "resolution changes from 64x48 to 128x96", ("t0_unreadable",), pass2=True),
    Case("black frames from a camera", "bag", lambda d: _bag(d / "source", {"black": True}), "rejected",
         "is black or flat", ("t0_camera_black",), pass2=True),
    Case("a camera frozen while the robot moves", "bag", lambda d: _bag(d / "source", {"freeze_cam": True}),
         "rejected", "show one picture while the robot moves", ("t0_camera_frozen",), pass2=True),
    Case("duplicate timestamps", "bag", lambda d: _bag(d / "source", {"duplicate": True}), "flagged", "t2_"),
    Case("a header stamp from 1970", "bag", lambda d: _bag(d / "source", {"year": 1970}), "flagged", "t2_"),
    Case("a header stamp from 2037 (ROS's last)", "bag", lambda d: _bag(d / "source", {"year": 2037}), "flagged",
         "t2_"),
    Case("a time column jumping to 2200 (HDF5)", "hdf5", lambda d: _hdf5_time(d / f"{B}.hdf5", 2200), "flagged",
         "t2_"),
    Case("a time column starting in 1970 (HDF5)", "hdf5", lambda d: _hdf5_time(d / f"{B}.hdf5", 1970), "flagged",
         "t2_"),
    Case("NaN in a joint", "bag", lambda d: _bag(d / "source", {"nan": np.nan}), "flagged", "t1_non_finite"),
    Case("Inf in a joint", "bag", lambda d: _bag(d / "source", {"nan": np.inf}), "flagged", "t1_non_finite"),
    Case("NaN in a base twist (HDF5)", "hdf5", lambda d: _hdf5_nan(d / f"{B}.hdf5", "obs/base_twist"), "flagged",
         "t1_non_finite"),
    Case("NaN in a quaternion (HDF5)", "hdf5", lambda d: _hdf5_nan(d / f"{B}.hdf5", "obs/left_flange_quat"),
         "flagged", "t1_non_finite"),
    Case("JointState names reordered mid-episode", "bag", lambda d: _bag(d / "source", {"rename": True}), "read", ""),
    Case("a mapped topic with 0 messages", "bag", lambda d: _retarget(d, "/joint_states", "/empty"), "rejected",
         "/empty", ("t0_field_missing", "t0_unreadable", "t0_no_state"), episode="*"),
    Case("a non-UTF-8 string topic (the task)", "bag", lambda d: _bag(d / "source", {"task": b"\xff\xfe move"}),
         "rejected", "'utf-8' codec can't decode", ("t0_language_missing",)),
    Case("a 100 MB string message", "bag", lambda d: _bag(d / "source", {"task": "x" * (100 << 20)}), "read", ""),
    Case("contract: alias bomb (billion laughs)", "", lambda d: _contract_text(d, _billion_laughs()), "exit2",
         "aliases expand to over"),
    Case("contract: 10,000-deep nesting", "", lambda d: _contract_text(d, "x: " + "[" * 10000 + "]" * 10000),
         "exit2", "nesting 10000 levels deep"),
    Case("contract: 50 MB", "", lambda d: _contract_text(d, "a: 1\n#" + "x" * (50 << 20)), "exit2",
         "a contract is at most 1 MB"),
    Case("contract: tab-indented", "", lambda d: _contract_text(d, "contract_version: 1\nsource:\n\tformat: ros1\n"),
         "exit2", "found character '\\t' that cannot start any token"),
    Case("contract: a URDF that is not there", "hdf5",
         lambda d: _edit(d / "contract.yaml", "urdf: robot.urdf", "urdf: gone.urdf"), "exit2", "gone.urdf"),
    Case("RLDS record with a bad checksum", "rlds", lambda d: _flip_record(d, 3), "rejected",
         "data checksum mismatch", ("t0_unreadable",), episode="train-00000-000003"),
]
# fmt: on


def _hdf5_time(f: Path, year: int) -> None:
    """One row of the time column (ns) at another epoch: 2200 mid-episode, or 1970 on the first row."""
    import h5py

    with h5py.File(f, "a") as h:
        t = h["data/demo_0/timestamp_ns"][()]
        if year == 2200:
            t[50] = 7_258_118_400 * 10**9
        else:
            t[0] = 5 * 10**9
        h["data/demo_0/timestamp_ns"][...] = t


def _hdf5_nan(f: Path, key: str) -> None:
    import h5py

    with h5py.File(f, "a") as h:
        a = h[f"data/demo_0/{key}"][()]
        a[40:44] = np.nan
        h[f"data/demo_0/{key}"][...] = a


def _retarget(d: Path, old: str, new: str) -> None:
    _edit(d / "contract.yaml", f"stream: {old}", f"stream: {new}")


def _edit(f: Path, old: str, new: str) -> None:
    text = f.read_text()
    assert old in text, (f, old)
    f.write_text(text.replace(old, new))


def _flip_record(d: Path, k: int) -> None:
    from adapters.tfrecord import list_records

    shard = d / "bridge" / "bridge_dataset-train.tfrecord-00000-of-00001"
    spans, _ = list_records(shard)
    b = bytearray(shard.read_bytes())
    b[spans[k].offset + 200] ^= 0xFF
    shard.write_bytes(bytes(b))


def _base(bases: Path, name: str, d: Path, shared_data: Path) -> None:
    if name == "rlds":
        (d / "bridge").parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(shared_data / "rlds/octo_bridge_debug/bridge_dataset/1.0.0", d / "bridge")
        for f in (d / "bridge").iterdir():
            f.chmod(0o644)
        from dataengine.base.paths import contracts_dir

        text = (contracts_dir() / "bridge_widowx_rlds.yaml").read_text()
        (d / "contract.yaml").write_text(
            text.replace("../../shared/data/rlds/octo_bridge_debug/bridge_dataset/1.0.0/", "bridge/")
        )
    elif name:
        shutil.copytree(bases / name, d, dirs_exist_ok=True)
    else:
        d.mkdir(parents=True, exist_ok=True)


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.kind for c in CASES])
def test_malformed_input(case, bases, tmp_path, request):
    if case.base == "rlds":
        request.getfixturevalue("shared_data")
    shared = Path(__file__).resolve().parents[3] / "shared" / "data"
    d = tmp_path / "src"
    _base(bases, case.base, d, shared)
    case.damage(d)
    out = tmp_path / "out"
    if case.outcome == "exit2":
        r = _cli("plan", str(d / "contract.yaml"), "-o", str(out))
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and case.says in lines[0], lines
        assert not out.exists()  # nothing created for a call that fails
        return
    cmd = "convert" if case.pass2 else "plan"
    r = _cli(cmd, str(d / "contract.yaml"), "-o", str(out), "--workers", "1", "--allow-empty")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    rows = pq.read_table(out / "meta/manifest.parquet").to_pylist()
    damaged = [
        x for x in rows if case.episode in ("*", x["episode_key"]) or case.episode in Path(x["source"]).name
    ]
    assert damaged, [(x["source"], x["episode_key"]) for x in rows]
    others = [x for x in rows if x not in damaged]
    if case.episode != "*":
        assert others and all(x["status"] == "retained" for x in others), [x["reason"] for x in others]
    for row in damaged:
        found = json.loads(row["findings"]) + json.loads(row["errors"])
        text = " ".join(f.get("message", "") + " " + f.get("code", "") for f in found)
        if case.outcome == "rejected":
            assert row["status"] == "rejected" and row["reason"] in case.reasons, (row["reason"], text[:500])
            assert case.says in text, text[:1500]
        elif case.outcome == "flagged":
            assert case.says in text, text[:1500]
        else:  # read as if whole
            assert row["status"] == "retained", (row["reason"], text[:500])
    if case.pass2:  # the rewritten dataset validates without the rejected episode
        v = subprocess.run([sys.executable, "-m", "validator.cli", str(out)], capture_output=True, text=True)
        assert v.returncode == 0, v.stdout[-2000:]
        assert not any(out.rglob(".*.tmp-*"))


def test_joint_state_names_reordered_mid_episode_are_still_read_by_name(tmp_path):
    """ "Read as intact" means the right values: each message's names pick its own entries."""
    from dataengine.contract import load_contract
    from dataengine.episode.sources import list_episodes, read_episode

    _bag(tmp_path / "source", {"rename": True})
    _bag_contract(tmp_path)
    lc = load_contract(tmp_path / "contract.yaml")
    ref = next(r for r in list_episodes(lc).refs if "episode_001" in str(r.source))
    raw = read_episode(lc, ref)
    k = np.arange(200)
    expect = np.sin(np.arange(6)[None, :] * 0.3 + 0.02 * k[:, None] + 0.1)  # episode 1
    assert raw.errors == []
    np.testing.assert_allclose(raw.streams["/joint_states"].values["q"], expect, atol=1e-12)
