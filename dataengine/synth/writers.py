"""Serialise synthetic episodes in each source format, the way real robots write them.

- ROS 1 `.bag`, ROS 2 bag directories (sqlite3 or MCAP storage): rosbags writers, sensor-rate streams,
  JPEG CompressedImage cameras, messages in receive-time order.
- HDF5: one file per episode in the robomimic layout (`data/demo_0/obs/...`, `actions`), on the grid.
- LeRobot v2.1: per-episode parquet and H.264 MP4 per camera, `meta/info.json`, `episodes.jsonl`,
  `tasks.jsonl`.

Every writer is deterministic for a given episode (fixed encoder settings, no wall-clock metadata).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from dataengine.synth import robot
from dataengine.synth.episode import CONTROL_HZ, VIEWS, Episode
from dataengine.synth.pattern import render_frame

JPEG_QUALITY = 90
ARM_JOINTS = {arm: robot.joint_names(arm) + [f"{arm}_gripper"] for arm in robot.ARMS}


def _sec_nsec(ns: int) -> tuple[int, int]:
    return int(ns // 1_000_000_000), int(ns % 1_000_000_000)


class RosMessages:
    """Builds rosbags message objects for one typestore (ROS 1 headers carry `seq`)."""

    def __init__(self, ros1: bool):
        from rosbags.typesys import Stores, get_typestore

        self.ros1 = ros1
        self.ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        self.T = self.ts.types

    def header(self, ns: int, frame_id: str, seq: int):
        s, n = _sec_nsec(ns)
        stamp = self.T["builtin_interfaces/msg/Time"](sec=s, nanosec=n)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def vec3(self, v):
        return self.T["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def point(self, v):
        return self.T["geometry_msgs/msg/Point"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quat(self, q):
        return self.T["geometry_msgs/msg/Quaternion"](
            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
        )

    def serialize(self, msg, msgtype: str) -> bytes:
        return self.ts.serialize_ros1(msg, msgtype) if self.ros1 else self.ts.serialize_cdr(msg, msgtype)


def _ros_records(ep: Episode, m: RosMessages, width: int, height: int):
    """(recv_ns, topic, msgtype, bytes) for every message of the episode, unsorted."""
    T = m.T
    for topic, s in ep.streams.items():
        n = len(s.recv_ns)
        if topic.endswith("/joint_states") or topic.endswith("/joint_cmd"):
            arm = topic.split("/")[1].removesuffix("_arm")
            mt = "sensor_msgs/msg/JointState"
            for k in range(n):
                msg = T[mt](
                    header=m.header(int(s.header_ns[k]), f"{arm}_arm_base", k),
                    name=ARM_JOINTS[arm],
                    position=s.values["position"][k].astype(np.float64),
                    velocity=np.zeros(0),
                    effort=np.zeros(0),
                )
                yield int(s.recv_ns[k]), topic, mt, m.serialize(msg, mt)
        elif topic.endswith("/flange_pose"):
            arm = topic.split("/")[1].removesuffix("_arm")
            mt = "geometry_msgs/msg/PoseStamped"
            for k in range(n):
                pose = T["geometry_msgs/msg/Pose"](
                    position=m.point(s.values["position"][k]), orientation=m.quat(s.values["orientation"][k])
                )
                msg = T[mt](header=m.header(int(s.header_ns[k]), f"{arm}_arm_base", k), pose=pose)
                yield int(s.recv_ns[k]), topic, mt, m.serialize(msg, mt)
        elif topic == "/odom":
            mt = "nav_msgs/msg/Odometry"
            cov = np.zeros(36)
            for k in range(n):
                pose = T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=m.point(s.values["position"][k]),
                        orientation=m.quat(s.values["orientation"][k]),
                    ),
                    covariance=cov,
                )
                twist = T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=m.vec3(s.values["linear"][k]), angular=m.vec3(s.values["angular"][k])
                    ),
                    covariance=cov,
                )
                msg = T[mt](
                    header=m.header(int(s.header_ns[k]), "odom", k),
                    child_frame_id="base_link",
                    pose=pose,
                    twist=twist,
                )
                yield int(s.recv_ns[k]), topic, mt, m.serialize(msg, mt)
        elif topic == "/cmd_vel":
            mt = "geometry_msgs/msg/Twist"
            for k in range(n):
                msg = T[mt](linear=m.vec3(s.values["linear"][k]), angular=m.vec3(s.values["angular"][k]))
                yield int(s.recv_ns[k]), topic, mt, m.serialize(msg, mt)
        elif topic.startswith("/cam_"):
            view = topic.split("/")[1].removeprefix("cam_")
            mt = "sensor_msgs/msg/CompressedImage"
            for k in range(n):
                img = render_frame(int(s.values["frame"][k]), width, height, view)
                ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
                msg = T[mt](
                    header=m.header(int(s.header_ns[k]), f"cam_{view}", k),
                    format="jpeg",
                    data=np.frombuffer(buf.tobytes(), dtype=np.uint8),
                )
                yield int(s.recv_ns[k]), topic, mt, m.serialize(msg, mt)
        elif topic == "/task/instruction":
            mt = "std_msgs/msg/String"
            yield int(s.recv_ns[0]), topic, mt, m.serialize(T[mt](data=str(s.values["data"][0])), mt)


def write_ros(ep: Episode, path: Path, fmt: str, width: int, height: int) -> list[Path]:
    """One episode as a ROS 1 bag file or a ROS 2 bag directory; returns the files written."""
    ros1 = fmt == "ros1"
    m = RosMessages(ros1)
    records = sorted(_ros_records(ep, m, width, height), key=lambda r: (r[0], r[1]))
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(path) as w:
            conns = {}
            for t, topic, mt, raw in records:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, mt, typestore=m.ts)
                w.write(conns[topic], t, raw)
        return [path]
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for t, topic, mt, raw in records:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, mt, typestore=m.ts)
            w.write(conns[topic], t, raw)
    return sorted(p for p in path.iterdir() if p.is_file())


# --- grid formats ---------------------------------------------------------------------------------------


def _grid(ep: Episode) -> dict[str, np.ndarray]:
    """The episode's streams as aligned control-rate arrays (grid writers record every stream per step)."""
    js = {arm: ep.streams[f"/{arm}_arm/joint_states"] for arm in robot.ARMS}
    out = {"timestamp_ns": js["left"].header_ns.astype(np.int64)}
    for arm in robot.ARMS:
        out[f"{arm}_joint_pos"] = js[arm].values["position"][:, :6]
        out[f"{arm}_gripper"] = js[arm].values["position"][:, 6:7]
        fl = ep.streams[f"/{arm}_arm/flange_pose"].values
        out[f"{arm}_flange_pos"] = fl["position"]
        out[f"{arm}_flange_quat"] = fl["orientation"]
        out[f"{arm}_joint_cmd"] = ep.streams[f"/{arm}_arm/joint_cmd"].values["position"]
    od = ep.streams["/odom"].values
    out["base_pos"] = od["position"]
    out["base_quat"] = od["orientation"]
    out["base_twist"] = np.c_[od["linear"][:, :2], od["angular"][:, 2:]]
    cv = ep.streams["/cmd_vel"].values
    out["base_cmd"] = np.c_[cv["linear"][:, :2], cv["angular"][:, 2:]]
    for view in VIEWS:
        out[f"{view}_frame"] = ep.streams[f"/cam_{view}/image/compressed"].values["frame"]
    lens = {k: len(v) for k, v in out.items()}
    if len(set(lens.values())) != 1:
        raise AssertionError(f"grid streams disagree in length: {lens}")
    return out


def grid_actions(g: dict[str, np.ndarray]) -> np.ndarray:
    """robomimic-style flat action rows: left q cmd (6, deg), left gripper (1, raw), right (7), base (3)."""
    return np.concatenate([g["left_joint_cmd"], g["right_joint_cmd"], g["base_cmd"]], axis=1)


def write_hdf5(ep: Episode, path: Path, width: int, height: int) -> list[Path]:
    import h5py

    g = _grid(ep)
    with h5py.File(path, "w", track_order=False) as f:
        data = f.create_group("data")
        demo = data.create_group("demo_0")
        demo.attrs["num_samples"] = len(g["timestamp_ns"])
        if ep.language is not None:
            demo.attrs["language_instruction"] = ep.language
        kw = {"track_times": False}
        demo.create_dataset("timestamp_ns", data=g["timestamp_ns"], **kw)
        demo.create_dataset("actions", data=grid_actions(g), **kw)
        obs = demo.create_group("obs")
        for key in (
            "left_joint_pos",
            "left_gripper",
            "left_flange_pos",
            "left_flange_quat",
            "right_joint_pos",
            "right_gripper",
            "right_flange_pos",
            "right_flange_quat",
            "base_pos",
            "base_quat",
            "base_twist",
        ):
            obs.create_dataset(key, data=g[key], **kw)
        for view in VIEWS:
            imgs = np.stack(
                [render_frame(int(i), width, height, view)[..., ::-1] for i in g[f"{view}_frame"]]
            )
            obs.create_dataset(
                f"{view}_image",
                data=imgs,
                chunks=(1, height, width, 3),
                compression="gzip",
                compression_opts=4,
                **kw,
            )
    return [path]


STATE_LAYOUT = [  # LeRobot observation.state columns, in order, with their source units
    *(f"left_joint{i + 1}.deg" for i in range(6)),
    "left_gripper.raw",
    *(f"right_joint{i + 1}.deg" for i in range(6)),
    "right_gripper.raw",
    "left_flange.x_mm",
    "left_flange.y_mm",
    "left_flange.z_mm",
    "left_flange.qx",
    "left_flange.qy",
    "left_flange.qz",
    "left_flange.qw",
    "right_flange.x_mm",
    "right_flange.y_mm",
    "right_flange.z_mm",
    "right_flange.qx",
    "right_flange.qy",
    "right_flange.qz",
    "right_flange.qw",
    "base.vx",
    "base.vy",
    "base.wz",
    "odom.x",
    "odom.y",
    "odom.z",
    "odom.qx",
    "odom.qy",
    "odom.qz",
    "odom.qw",
]
ACTION_LAYOUT = [
    *(f"left_joint{i + 1}_cmd.deg" for i in range(6)),
    "left_gripper_cmd.raw",
    *(f"right_joint{i + 1}_cmd.deg" for i in range(6)),
    "right_gripper_cmd.raw",
    "base_cmd.vx",
    "base_cmd.vy",
    "base_cmd.wz",
]


def encode_mp4(path: Path, frames: list[int], view: str, width: int, height: int, fps: float) -> None:
    import av

    with av.open(str(path), "w", format="mp4") as c:
        s = c.add_stream("libx264", rate=int(round(fps)))
        s.width, s.height, s.pix_fmt = width, height, "yuv420p"
        s.codec_context.gop_size = 10
        # one thread and fixed options keep the bytes identical run to run
        s.options = {"crf": "18", "preset": "veryfast", "threads": "1", "x264-params": "bframes=0"}
        for i in frames:
            vf = av.VideoFrame.from_ndarray(render_frame(int(i), width, height, view), format="bgr24")
            for p in s.encode(vf):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def write_lerobot_episode(
    ep: Episode, root: Path, tasks: dict[str, int], width: int, height: int
) -> tuple[list[Path], dict]:
    """One episode into a LeRobot v2.1 tree under `root`; returns its files and its episodes.jsonl row."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    g = _grid(ep)
    n = len(g["timestamp_ns"])
    state = np.concatenate(
        [
            g["left_joint_pos"],
            g["left_gripper"],
            g["right_joint_pos"],
            g["right_gripper"],
            g["left_flange_pos"],
            g["left_flange_quat"],
            g["right_flange_pos"],
            g["right_flange_quat"],
            g["base_twist"],
            g["base_pos"],
            g["base_quat"],
        ],
        axis=1,
    )
    assert state.shape[1] == len(STATE_LAYOUT)
    task = ep.language or ""
    task_index = tasks.setdefault(task, len(tasks))
    ts = ((g["timestamp_ns"] - ep.t0_ns) / 1e9).astype(np.float32)
    table = pa.table(
        {
            "observation.state": pa.FixedSizeListArray.from_arrays(
                pa.array(state.astype(np.float32).ravel()), len(STATE_LAYOUT)
            ),
            "action": pa.FixedSizeListArray.from_arrays(
                pa.array(grid_actions(g).astype(np.float32).ravel()), len(ACTION_LAYOUT)
            ),
            "timestamp": pa.array(ts),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "episode_index": pa.array(np.full(n, ep.index, dtype=np.int64)),
            "index": pa.array(np.zeros(n, dtype=np.int64)),  # global index, filled by the dataset writer
            "task_index": pa.array(np.full(n, task_index, dtype=np.int64)),
        }
    )
    files = []
    data = root / "data" / "chunk-000" / f"episode_{ep.index:06d}.parquet"
    data.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, data)
    files.append(data)
    for view in VIEWS:
        vp = root / "videos" / "chunk-000" / f"observation.images.{view}" / f"episode_{ep.index:06d}.mp4"
        vp.parent.mkdir(parents=True, exist_ok=True)
        encode_mp4(vp, list(g[f"{view}_frame"]), view, width, height, CONTROL_HZ)
        files.append(vp)
    return files, {"episode_index": ep.index, "tasks": [task] if task else [], "length": n}


def fix_lerobot_global_index(root: Path, episode_rows: list[dict]) -> None:
    """Rewrite each parquet's `index` column as the dataset-global frame index (LeRobot semantics)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    start = 0
    for row in sorted(episode_rows, key=lambda r: r["episode_index"]):
        p = root / "data" / "chunk-000" / f"episode_{row['episode_index']:06d}.parquet"
        t = pq.ParquetFile(p).read()
        t = t.set_column(
            t.schema.get_field_index("index"),
            "index",
            pa.array(np.arange(start, start + t.num_rows, dtype=np.int64)),
        )
        pq.write_table(t, p)
        start += t.num_rows


def write_lerobot_meta(
    root: Path, episode_rows: list[dict], tasks: dict[str, int], width: int, height: int
) -> list[Path]:
    total = sum(r["length"] for r in episode_rows)
    video = {
        "dtype": "video",
        "shape": [height, width, 3],
        "names": ["height", "width", "channels"],
        "info": {
            "video.fps": CONTROL_HZ,
            "video.height": height,
            "video.width": width,
            "video.codec": "h264",
            "video.pix_fmt": "yuv420p",
            "video.is_depth_map": False,
            "has_audio": False,
        },
    }
    features = {
        "observation.state": {"dtype": "float32", "shape": [len(STATE_LAYOUT)], "names": [STATE_LAYOUT]},
        "action": {"dtype": "float32", "shape": [len(ACTION_LAYOUT)], "names": [ACTION_LAYOUT]},
        **{f"observation.images.{v}": video for v in VIEWS},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }
    info = {
        "codebase_version": "v2.1",
        "robot_type": "synth_dual_arm_mobile",
        "total_episodes": len(episode_rows),
        "total_frames": total,
        "total_tasks": len(tasks),
        "total_videos": len(episode_rows) * len(VIEWS),
        "total_chunks": 1,
        "chunks_size": 1000,
        "fps": CONTROL_HZ,
        "splits": {"train": f"0:{len(episode_rows)}"},
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4",
        "features": features,
    }
    meta = root / "meta"
    meta.mkdir(parents=True, exist_ok=True)
    (meta / "info.json").write_text(json.dumps(info, indent=4) + "\n")
    (meta / "episodes.jsonl").write_text(
        "".join(json.dumps(r) + "\n" for r in sorted(episode_rows, key=lambda r: r["episode_index"]))
    )
    (meta / "tasks.jsonl").write_text(
        "".join(
            json.dumps({"task_index": i, "task": t}) + "\n"
            for t, i in sorted(tasks.items(), key=lambda kv: kv[1])
        )
    )
    return [meta / "info.json", meta / "episodes.jsonl", meta / "tasks.jsonl"]
