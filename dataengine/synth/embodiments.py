"""Synthetic recordings of the corpus's embodiments, generated from their real URDFs.

Each robot is a `RobotSpec`: its URDF, the joints of each arm (and hand, gripper), torso, lift and head
joints where it has them, its base, control rate, source format and joint unit. An episode moves every
mapped joint smoothly inside its URDF limits (a continuous joint within +-1 rad), opens and closes the
grippers, drives a mobile base, and records one camera whose frames carry their index. The ground truth
is the exact joint trajectory in SI units and every arm's flange pose by FK (pinocchio); the matching
contract maps the joints by name (ROS) or index (HDF5, LeRobot) with `urdf_joints` and takes the EEF from
FK, so a corpus of these robots exercises per-embodiment masks, rates, units and formats end to end.

`piper` is the dual-arm mobile platform of `dataengine synth` (its own generator, with planted defects);
the others are single recordings per robot made here.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from dataengine.base.errors import EngineError
from dataengine.base.yamlio import dump_yaml
from dataengine.synth.pattern import render_frame

SHARED_URDFS = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "urdf"
CAM_W, CAM_H = 64, 48


@dataclass(frozen=True)
class ArmSpec:
    side: str  # left | right
    joints: tuple[str, ...]  # arm joints, base to tip, in slot order
    gripper: str | None = None  # the URDF joint that opens the gripper (its range: closed .. open)
    hand: tuple[str, ...] = ()  # dexterous hand joints -> <side>.hand


@dataclass(frozen=True)
class RobotSpec:
    name: str
    urdf: str  # under ../shared/data/urdf, or an absolute path
    arms: tuple[ArmSpec, ...]
    base: str = "fixed"  # fixed | omni | differential | legged
    torso: tuple[str, ...] = ()
    lift: str | None = None
    head: tuple[str, ...] = ()
    control_hz: float = 30.0
    fmt: str = "lerobot"  # lerobot | hdf5 | ros2-mcap | ros1
    unit: str = "rad"  # how the source records revolute joints: rad or deg
    note: str = ""


def _seq(prefix: str, n: int, start: int = 1) -> tuple[str, ...]:
    return tuple(f"{prefix}{k}" for k in range(start, start + n))


G1_ARM = (
    "shoulder_pitch",
    "shoulder_roll",
    "shoulder_yaw",
    "elbow",
    "wrist_roll",
    "wrist_pitch",
    "wrist_yaw",
)
G1_HAND = (
    "thumb_proximal_yaw",
    "thumb_proximal_pitch",
    "index_proximal",
    "middle_proximal",
    "ring_proximal",
    "pinky_proximal",
)

ROBOTS: dict[str, RobotSpec] = {
    r.name: r
    for r in (
        RobotSpec(
            "yam",
            "i2rt_yam/yam.urdf",
            (ArmSpec("right", _seq("joint", 6), "joint7"),),
            control_hz=30,
            fmt="lerobot",
            note="I2RT YAM (ABC-130k)",
        ),
        RobotSpec(
            "agibot_g1",
            "agibot_g1/G1_omnipicker.urdf",
            (
                ArmSpec("left", tuple(f"idx2{k}_arm_l_joint{k}" for k in range(1, 8))),
                ArmSpec("right", tuple(f"idx6{k}_arm_r_joint{k}" for k in range(1, 8))),
            ),
            base="omni",
            torso=("idx02_body_joint2",),
            lift="idx01_body_joint1",
            head=("idx11_head_joint1", "idx12_head_joint2"),
            control_hz=30,
            fmt="hdf5",
            note="AgiBot G1 (AgiBot World)",
        ),
        RobotSpec(
            "fr3",
            "franka_fr3_DERIVED/fr3_with_hand.urdf",
            (ArmSpec("right", _seq("fr3_joint", 7), "fr3_finger_joint1"),),
            control_hz=15,
            fmt="ros2-mcap",
            note="Franka FR3 (DROID)",
        ),
        RobotSpec(
            "panda",
            "panda/urdf/panda.urdf",
            (ArmSpec("right", _seq("panda_joint", 7), "panda_finger_joint1"),),
            control_hz=20,
            fmt="hdf5",
            unit="deg",
            note="Franka Panda (InternData-A1)",
        ),
        RobotSpec(
            "arx5",
            "arx5/X5.urdf",
            (ArmSpec("right", _seq("joint", 6)),),
            control_hz=50,
            fmt="lerobot",
            unit="deg",
            note="ARX X5 (ARX Lift-2)",
        ),
        RobotSpec(
            "rm65",
            "realman/rm_65.urdf",
            (ArmSpec("right", _seq("joint", 6)),),
            control_hz=10,
            fmt="ros2-mcap",
            note="RealMan RM65 (RoboCOIN)",
        ),
        RobotSpec(
            "rm75",
            "realman/rm_75.urdf",
            (ArmSpec("right", _seq("joint", 7)),),
            control_hz=10,
            fmt="hdf5",
            note="RealMan RM75 (RoboCOIN)",
        ),
        RobotSpec(
            "archer_y6",
            "hexfellow/archer_y6_gr100_full.urdf",
            (ArmSpec("right", _seq("joint_", 6), "grip_joint_1"),),
            control_hz=25,
            fmt="lerobot",
            note="HexFellow Archer Y6",
        ),
        RobotSpec(
            "galaxea_r1",
            "galaxea_r1/r1_robot.urdf",
            (
                ArmSpec("left", _seq("left_arm_joint", 6), "left_gripper_finger_joint1"),
                ArmSpec("right", _seq("right_arm_joint", 6), "right_gripper_finger_joint1"),
            ),
            base="omni",
            torso=_seq("torso_joint", 4),
            control_hz=15,
            fmt="ros2-mcap",
            note="Galaxea R1 (BEHAVIOR-1K)",
        ),
        RobotSpec(
            "galaxea_r1_pro",
            "galaxea_r1/r1pro.urdf",
            (
                ArmSpec("left", _seq("left_arm_joint", 7), "left_gripper_finger_joint1"),
                ArmSpec("right", _seq("right_arm_joint", 7), "right_gripper_finger_joint1"),
            ),
            base="omni",
            torso=_seq("torso_joint", 4),
            control_hz=15,
            fmt="hdf5",
            note="Galaxea R1 Pro",
        ),
        RobotSpec(
            "unitree_g1",
            "unitree_g1/g1_29dof_rev_1_0_with_inspire_hand_DFQ.urdf",
            (
                ArmSpec(
                    "left",
                    tuple(f"left_{j}_joint" for j in G1_ARM),
                    hand=tuple(f"L_{j}_joint" for j in G1_HAND),
                ),
                ArmSpec(
                    "right",
                    tuple(f"right_{j}_joint" for j in G1_ARM),
                    hand=tuple(f"R_{j}_joint" for j in G1_HAND),
                ),
            ),
            base="legged",
            torso=("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"),
            control_hz=30,
            fmt="lerobot",
            note="Unitree G1 + Inspire hands (HIW-500)",
        ),
        RobotSpec(
            "stretch",
            "stretch_se3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf",
            (
                ArmSpec(
                    "right",
                    (
                        "joint_arm_l3",
                        "joint_arm_l2",
                        "joint_arm_l1",
                        "joint_arm_l0",
                        "joint_wrist_yaw",
                        "joint_wrist_pitch",
                        "joint_wrist_roll",
                    ),
                    "joint_gripper_finger_right",
                ),
            ),
            base="differential",
            lift="joint_lift",
            head=("joint_head_pan", "joint_head_tilt"),
            control_hz=10,
            fmt="ros2-mcap",
            note="Hello Robot Stretch SE3",
        ),
        RobotSpec(
            "turtlebot3",
            "turtlebot3/turtlebot3_burger.urdf",
            (),
            base="differential",
            control_hz=5,
            fmt="ros1",
            note="TurtleBot3 Burger (a base, no arm)",
        ),
    )
}


# --- joints and their trajectories --------------------------------------------------------------------------


@dataclass
class JointInfo:
    name: str
    kind: str  # revolute | prismatic | continuous
    lower: float
    upper: float


def urdf_path(spec: RobotSpec) -> Path:
    p = Path(spec.urdf)
    return p if p.is_absolute() else (SHARED_URDFS / p).resolve()


def movable_joints(urdf: Path) -> dict[str, JointInfo]:
    from dataengine.core.kinematics import inspect_urdf

    out = {}
    for j in inspect_urdf(urdf).joints.values():
        if j.type in ("revolute", "prismatic"):
            lo, hi = (
                (j.lower, j.upper)
                if j.lower is not None and j.upper is not None and j.lower < j.upper
                else (-1.0, 1.0)
            )
            out[j.name] = JointInfo(j.name, j.type, float(lo), float(hi))
        elif j.type == "continuous":
            out[j.name] = JointInfo(j.name, "continuous", -1.0, 1.0)
    return out


def smooth_motion(j: JointInfo, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Smooth motion over the middle of the joint's range (never at its limits)."""
    mid, half = (j.lower + j.upper) / 2, (j.upper - j.lower) / 2
    amp = min(0.35 * half, 0.8 if j.kind != "prismatic" else 0.3 * half)
    f = rng.uniform(0.05, 0.2)
    return mid + amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))


def _gripper(j: JointInfo, t: np.ndarray) -> np.ndarray:
    """Open, close over the middle third of the episode, open again: range fraction 1 -> 0 -> 1."""
    u = t / max(t[-1], 1e-9)
    g = np.clip(np.abs(u - 0.5) * 6 - 0.5, 0.0, 1.0)
    return j.lower + (j.upper - j.lower) * g


@dataclass
class Recording:
    """One episode of one robot, in SI units on the control grid."""

    t_ns: np.ndarray
    joints: dict[str, np.ndarray]  # URDF joint -> (T,) rad or m
    base_twist: np.ndarray | None = None  # (T, 3) vx, vy, wz in the base frame
    base_pose: np.ndarray | None = None  # (T, 3) x, y, yaw in the odometry frame
    flange: dict[str, np.ndarray] = field(default_factory=dict)  # side -> (T, 4, 4) by FK


def mapped_joints(spec: RobotSpec) -> list[str]:
    out = list(spec.torso) + ([spec.lift] if spec.lift else []) + list(spec.head)
    for a in spec.arms:
        out += list(a.joints) + ([a.gripper] if a.gripper else []) + list(a.hand)
    return out


def record(spec: RobotSpec, episode: int, seed: int, duration_s: float) -> Recording:
    from dataengine.core.kinematics import KinematicModel

    urdf = urdf_path(spec)
    info = movable_joints(urdf)
    missing = [j for j in mapped_joints(spec) if j not in info]
    if missing:
        raise EngineError(f"synth --robot {spec.name}: {urdf.name} has no movable joint {', '.join(missing)}")
    rng = np.random.default_rng([seed, episode, sum(map(ord, spec.name))])
    n = int(round(duration_s * spec.control_hz))
    t = np.arange(n) / spec.control_hz
    grippers = {a.gripper for a in spec.arms if a.gripper}
    joints = {
        j: (_gripper(info[j], t) if j in grippers else smooth_motion(info[j], t, rng))
        for j in mapped_joints(spec)
    }
    rec = Recording(
        (1_700_000_000_000_000_000 + episode * 10**12 + np.round(t * 1e9)).astype(np.int64), joints
    )
    if spec.base in ("omni", "differential"):
        vx = 0.3 * np.sin(2 * np.pi * 0.1 * t + rng.uniform(0, 6)) + 0.1
        vy = 0.15 * np.sin(2 * np.pi * 0.07 * t) if spec.base == "omni" else np.zeros(n)
        wz = 0.4 * np.sin(2 * np.pi * 0.05 * t + rng.uniform(0, 6))
        yaw = np.r_[0.0, np.cumsum(wz[:-1]) / spec.control_hz]
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = (c * vx - s * vy) / spec.control_hz, (s * vx + c * vy) / spec.control_hz
        rec.base_twist = np.c_[vx, vy, wz]
        rec.base_pose = np.c_[np.r_[0.0, np.cumsum(dx[:-1])], np.r_[0.0, np.cumsum(dy[:-1])], yaw]
    if spec.arms:
        km = KinematicModel(urdf)
        names = [j for j in mapped_joints(spec)]
        vals = np.stack([joints[j] for j in names], axis=1)
        tips = {a.side: _child_link(urdf, a.joints[-1]) for a in spec.arms}
        fk = km.fk(names, vals, list(tips.values()))
        rec.flange = {side: fk[link] for side, link in tips.items()}
    return rec


def _child_link(urdf: Path, joint: str) -> str:
    from dataengine.core.kinematics import inspect_urdf

    return inspect_urdf(urdf).joints[joint].child


# --- contracts ---------------------------------------------------------------------------------------------


def _revolute(info: dict[str, JointInfo], names) -> list[str]:
    return [n for n in names if info[n].kind != "prismatic"]


def _groups(info: dict[str, JointInfo], names: tuple[str, ...]) -> list[tuple[int, list[str], str]]:
    """(slot offset, joints, SI unit) runs of one kind: a field holds one unit (Stretch's telescoping arm is
    prismatic, its wrist revolute)."""
    out: list[tuple[int, list[str], str]] = []
    for k, n in enumerate(names):
        unit = "m" if info[n].kind == "prismatic" else "rad"
        if out and out[-1][2] == unit:
            out[-1][1].append(n)
        else:
            out.append((k, [n], unit))
    return out


def _columns(spec: RobotSpec, info: dict[str, JointInfo]) -> list[str]:
    """Grid formats: every mapped joint in one state vector, in this order."""
    return mapped_joints(spec)


@dataclass(frozen=True)
class _JointSource:
    """Where a robot's joint readings sit in its recording: by name in the ROS JointState stream, or by
    index into the grid formats' state vector (`_columns`)."""

    spec: RobotSpec
    ros: bool
    cols: list[str]

    def select(self, names: list[str]) -> dict:
        if self.ros:
            return {"stream": "/joint_states", "path": "position", "select": {"names": names}}
        return {
            "stream": _state_stream(self.spec),
            "path": "",
            "select": {"indices": [self.cols.index(n) for n in names]},
        }


def _joints_field(
    src: _JointSource, name: str, target: str, names: list[str], si: str, offset: int = 0
) -> dict:
    unit = src.spec.unit if si == "rad" else "m"
    f = {
        "name": name,
        "kind": "joints",
        "role": "state",
        "target": target,
        "unit": unit,
        "urdf_joints": names,
    }
    if offset:
        f["offset"] = offset
    f.update(src.select(names))
    return f


def _arm_fields(src: _JointSource, info: dict[str, JointInfo], a: ArmSpec) -> list[dict]:
    """One arm: its joint groups (one per unit), gripper, hand, and the EEF by FK."""
    spec = src.spec
    fields = [
        _joints_field(src, f"{a.side}_q{k if k else ''}", f"{a.side}.joints", names, si, off)
        for k, (off, names, si) in enumerate(_groups(info, a.joints))
    ]
    if a.gripper:
        g = info[a.gripper]
        f = {
            "name": f"{a.side}_grip",
            "kind": "gripper",
            "role": "state",
            "target": f"{a.side}.gripper",
            "unit": "m" if g.kind == "prismatic" else spec.unit,
            "closed": _in_unit(g.lower, g, spec),
            "open": _in_unit(g.upper, g, spec),
        }
        f.update(src.select([a.gripper]))
        fields.append(f)
    if a.hand:
        fields.append(_joints_field(src, f"{a.side}_hand", f"{a.side}.hand", list(a.hand), "rad"))
    fields.append(
        {
            "name": f"{a.side}_eef",
            "kind": "fk_pose",
            "role": "state",
            "target": f"{a.side}.eef",
            "joints": f"{a.side}_q",
            "link": _child_link(urdf_path(spec), a.joints[-1]),
            "parent": _root(spec),
        }
    )
    return fields


def _base_fields(spec: RobotSpec, ros: bool) -> list[dict]:
    """A wheeled base's twist and odometry pose: the Odometry message's fields, or the grid formats' base
    vectors (twist vx, vy, wz; pose xyz + quaternion xyzw)."""
    if ros:
        return [
            {
                "name": "base_twist",
                "kind": "base_velocity",
                "role": "state",
                "stream": "/odom",
                "frame": "base",
                "linear": {"path": "twist.twist.linear", "unit": "m/s"},
                "angular": {"path": "twist.twist.angular", "unit": "rad/s"},
            },
            {
                "name": "base_odom",
                "kind": "base_pose",
                "role": "state",
                "stream": "/odom",
                "position": {"path": "pose.pose.position", "unit": "m"},
                "orientation": {
                    "path": "pose.pose.orientation",
                    "rotation": {"convention": "quat", "order": "xyzw"},
                },
            },
        ]
    return [
        {
            "name": "base_twist",
            "kind": "base_velocity",
            "role": "state",
            "stream": _base_stream(spec),
            "frame": "base",
            "linear": {"path": "", "unit": "m/s", "indices": [0, 1]},
            "angular": {"path": "", "unit": "rad/s", "indices": [2]},
        },
        {
            "name": "base_odom",
            "kind": "base_pose",
            "role": "state",
            "stream": _base_stream(spec, pose=True),
            "position": {"path": "", "unit": "m", "indices": [0, 1, 2]},
            "orientation": {
                "path": "",
                "indices": [3, 4, 5, 6],
                "rotation": {"convention": "quat", "order": "xyzw"},
            },
        },
    ]


def _source_section(spec: RobotSpec, source_files: list[str], urdf_rel: str) -> dict:
    source: dict = {
        "format": spec.fmt,
        "files": source_files,
        "revision": f"synth-{spec.name}",
        "control_hz": spec.control_hz,
        "robot": {
            "name": spec.name,
            "embodiment": spec.name,
            "urdf": urdf_rel,
            "base": spec.base,
            "arms": max(1, len(spec.arms)),
        },
    }
    if spec.fmt == "lerobot":
        source.update(time_key="timestamp", schema_version="v2.1", episodes={"mode": "per_group"})
    elif spec.fmt == "hdf5":
        source["episodes"] = {"mode": "per_group"}
    return source


def contract_dict(spec: RobotSpec, source_files: list[str], urdf_rel: str) -> dict:
    info = movable_joints(urdf_path(spec))
    ros = spec.fmt in ("ros1", "ros2-mcap")
    src = _JointSource(spec, ros, _columns(spec, info))
    fields: list[dict] = []
    for a in spec.arms:
        fields += _arm_fields(src, info, a)
    if spec.torso:
        fields.append(_joints_field(src, "torso", "body.torso", list(spec.torso), "rad"))
    if spec.lift:
        fields.append(_joints_field(src, "lift", "body.lift", [spec.lift], "m"))
    if spec.head:
        fields.append(_joints_field(src, "head", "body.head", list(spec.head), "rad"))
    if spec.base in ("omni", "differential"):
        fields += _base_fields(spec, ros)
    cam = {
        "ros1": "/camera/image/compressed",
        "ros2-mcap": "/camera/image/compressed",
        "hdf5": "obs/primary_image",
        "lerobot": "observation.images.primary",
    }[spec.fmt]
    enc = {"ros1": "jpeg", "ros2-mcap": "jpeg", "hdf5": "raw", "lerobot": "video"}[spec.fmt]
    return {
        "contract_version": 1,
        "name": f"synth_{spec.name}",
        "description": f"Synthetic {spec.note or spec.name}, generated from {Path(spec.urdf).name}",
        "source": _source_section(spec, source_files, urdf_rel),
        "canonical_frame": _root(spec),
        "cameras": [{"view": "primary", "stream": cam, "encoding": enc}],
        "language": {"source": "constant", "value": f"move the {spec.name}"},
        "control": {"supervision": "joint", "action_source": "next_state"},
        "fields": fields,
        "tiers": {"min_length_steps": 10},
    }


def _in_unit(v: float, j: JointInfo, spec: RobotSpec) -> float:
    return float(np.degrees(v)) if (j.kind != "prismatic" and spec.unit == "deg") else float(v)


def _root(spec: RobotSpec) -> str:
    from dataengine.core.kinematics import inspect_urdf

    return inspect_urdf(urdf_path(spec)).base_link


def _state_stream(spec: RobotSpec) -> str:
    return "observation.state" if spec.fmt == "lerobot" else "obs/joint_pos"


def _base_stream(spec: RobotSpec, pose: bool = False) -> str:
    if spec.fmt == "lerobot":
        return "observation.base_pose" if pose else "observation.base_twist"
    return "obs/base_pose" if pose else "obs/base_twist"


# --- writers -----------------------------------------------------------------------------------------------


def _recorded(spec: RobotSpec, rec: Recording, info: dict[str, JointInfo]) -> np.ndarray:
    """(T, n) joint values as the source records them (degrees for a `deg` robot's revolute joints)."""
    cols = _columns(spec, info)
    v = np.stack([rec.joints[j] for j in cols], axis=1) if cols else np.zeros((len(rec.t_ns), 0))
    if spec.unit == "deg":
        rev = [k for k, j in enumerate(cols) if info[j].kind != "prismatic"]
        v[:, rev] = np.degrees(v[:, rev])
    return v


def _quat(yaw: np.ndarray) -> np.ndarray:
    return np.c_[np.zeros(len(yaw)), np.zeros(len(yaw)), np.sin(yaw / 2), np.cos(yaw / 2)]


def _frames(n: int) -> list[np.ndarray]:
    return [render_frame(k, CAM_W, CAM_H) for k in range(n)]  # BGR


def write_ros(spec: RobotSpec, rec: Recording, info, path: Path) -> list[Path]:
    import cv2

    from dataengine.synth.writers import RosMessages

    ros1 = spec.fmt == "ros1"
    m = RosMessages(ros1)
    T = m.T
    cols = _columns(spec, info)
    vals = _recorded(spec, rec, info)
    msgs = []
    for k, t in enumerate(rec.t_ns.tolist()):
        if cols:
            js = T["sensor_msgs/msg/JointState"](
                header=m.header(t, "base", k),
                name=cols,
                position=vals[k].astype(np.float64),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            msgs.append((t, "/joint_states", "sensor_msgs/msg/JointState", js))
        if rec.base_twist is not None:
            tw, ps = rec.base_twist[k], rec.base_pose[k]
            Twist, TwC = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
            Pose, PoC = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseWithCovariance"]
            od = T["nav_msgs/msg/Odometry"](
                header=m.header(t, "odom", k),
                child_frame_id="base_link",
                pose=PoC(
                    pose=Pose(position=m.point([ps[0], ps[1], 0.0]), orientation=m.quat(_quat(ps[2:3])[0])),
                    covariance=np.zeros(36),
                ),
                twist=TwC(
                    twist=Twist(linear=m.vec3([tw[0], tw[1], 0.0]), angular=m.vec3([0.0, 0.0, tw[2]])),
                    covariance=np.zeros(36),
                ),
            )
            msgs.append((t, "/odom", "nav_msgs/msg/Odometry", od))
        jpg = cv2.imencode(".jpg", render_frame(k, CAM_W, CAM_H), [cv2.IMWRITE_JPEG_QUALITY, 90])[1]
        img = T["sensor_msgs/msg/CompressedImage"](
            header=m.header(t, "camera", k), format="jpeg", data=jpg.ravel()
        )
        msgs.append((t, "/camera/image/compressed", "sensor_msgs/msg/CompressedImage", img))
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(path) as w:
            conns = {}
            for t, topic, mt, msg in msgs:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, mt, typestore=m.ts)
                w.write(conns[topic], t, m.serialize(msg, mt))
        return [path]
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for t, topic, mt, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, mt, typestore=m.ts)
            w.write(conns[topic], t, m.serialize(msg, mt))
    return sorted(p for p in path.iterdir() if p.is_file())


def write_hdf5(spec: RobotSpec, rec: Recording, info, path: Path) -> list[Path]:
    import h5py

    with h5py.File(path, "w", track_order=False) as f:
        demo = f.create_group("data/demo_0")
        demo.attrs["num_samples"] = len(rec.t_ns)  # robomimic's episode length
        obs = demo.create_group("obs")
        kw = {"track_times": False}
        obs.create_dataset("joint_pos", data=_recorded(spec, rec, info), **kw)
        if rec.base_twist is not None:
            obs.create_dataset("base_twist", data=rec.base_twist, **kw)
            obs.create_dataset(
                "base_pose",
                data=np.c_[rec.base_pose[:, :2], np.zeros(len(rec.t_ns)), _quat(rec.base_pose[:, 2])],
                **kw,
            )
        imgs = np.stack([fr[..., ::-1] for fr in _frames(len(rec.t_ns))])  # RGB, as robomimic stores them
        obs.create_dataset("primary_image", data=imgs, chunks=(1, CAM_H, CAM_W, 3), compression="gzip", **kw)
    return [path]


def write_lerobot(spec: RobotSpec, recs: list[Recording], info, root: Path) -> list[Path]:
    """A LeRobot v2.1 tree: one parquet and one H.264 MP4 per episode."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from dataengine.synth.writers import encode_mp4

    cols = _columns(spec, info)
    files, rows, index = [], [], 0
    for e, rec in enumerate(recs):
        n = len(rec.t_ns)
        data = root / f"data/chunk-000/episode_{e:06d}.parquet"
        data.parent.mkdir(parents=True, exist_ok=True)
        state = _recorded(spec, rec, info).astype(np.float32)
        table = {
            "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(state.ravel()), len(cols)),
            "timestamp": pa.array((np.arange(n) / spec.control_hz).astype(np.float32)),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "episode_index": pa.array(np.full(n, e, dtype=np.int64)),
            "index": pa.array(np.arange(index, index + n, dtype=np.int64)),
            "task_index": pa.array(np.zeros(n, dtype=np.int64)),
        }
        if rec.base_twist is not None:
            table["observation.base_twist"] = pa.FixedSizeListArray.from_arrays(
                pa.array(rec.base_twist.astype(np.float32).ravel()), 3
            )
            pose = np.c_[rec.base_pose[:, :2], np.zeros(n), _quat(rec.base_pose[:, 2])].astype(np.float32)
            table["observation.base_pose"] = pa.FixedSizeListArray.from_arrays(pa.array(pose.ravel()), 7)
        pq.write_table(pa.table(table), data)
        video = root / f"videos/chunk-000/observation.images.primary/episode_{e:06d}.mp4"
        video.parent.mkdir(parents=True, exist_ok=True)
        encode_mp4(video, list(range(n)), "primary", CAM_W, CAM_H, spec.control_hz)
        files += [data, video]
        rows.append({"episode_index": e, "tasks": [f"move the {spec.name}"], "length": n})
        index += n
    vec = lambda k, names: {"dtype": "float32", "shape": [k], "names": names}  # noqa: E731
    features = {
        "observation.state": vec(len(cols), cols),
        "observation.images.primary": {
            "dtype": "video",
            "shape": [CAM_H, CAM_W, 3],
            "names": ["height", "width", "channels"],
            "info": {
                "video.fps": spec.control_hz,
                "video.codec": "h264",
                "video.height": CAM_H,
                "video.width": CAM_W,
            },
        },
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }
    if recs and recs[0].base_twist is not None:
        features["observation.base_twist"] = vec(3, ["vx", "vy", "wz"])
        features["observation.base_pose"] = vec(7, ["x", "y", "z", "qx", "qy", "qz", "qw"])
    info_json = {
        "codebase_version": "v2.1",
        "robot_type": spec.name,
        "total_episodes": len(recs),
        "total_frames": index,
        "total_tasks": 1,
        "total_videos": len(recs),
        "total_chunks": 1,
        "chunks_size": 1000,
        "fps": spec.control_hz,
        "splits": {"train": f"0:{len(recs)}"},
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4",
        "features": features,
    }
    meta = root / "meta"
    meta.mkdir(parents=True, exist_ok=True)
    (meta / "info.json").write_text(json.dumps(info_json, indent=2) + "\n")
    (meta / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (meta / "tasks.jsonl").write_text(json.dumps({"task_index": 0, "task": f"move the {spec.name}"}) + "\n")
    return files + [meta / "info.json", meta / "episodes.jsonl", meta / "tasks.jsonl"]


# --- the robot's source, contract and truth ------------------------------------------------------------------


def write_robot(
    out: Path, spec: RobotSpec, episodes: int = 3, seed: int = 0, duration_s: float = 8.0
) -> dict:
    """OUT/source (the recordings), OUT/contract.yaml, OUT/robot.urdf (a copy, so the folder stands alone)
    and OUT/truth.json; written to a temporary sibling and renamed, so a failure leaves nothing."""
    urdf = urdf_path(spec)
    if not urdf.is_file():
        raise EngineError(
            f"synth --robot {spec.name}: its URDF {urdf} is not here (the corpus URDFs live in ../shared/data/urdf)"
        )
    info = movable_joints(urdf)
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    src = tmp / "source"
    src.mkdir(parents=True)
    try:
        recs = [record(spec, e, seed, duration_s) for e in range(episodes)]
        if spec.fmt == "lerobot":
            write_lerobot(spec, recs, info, src)
            files = ["source"]
        elif spec.fmt == "hdf5":
            for e, rec in enumerate(recs):
                write_hdf5(spec, rec, info, src / f"episode_{e:03d}.hdf5")
            files = ["source/*.hdf5"]
        else:
            for e, rec in enumerate(recs):
                write_ros(
                    spec, rec, info, src / (f"episode_{e:03d}" + (".bag" if spec.fmt == "ros1" else ""))
                )
            files = ["source/*.bag"] if spec.fmt == "ros1" else ["source/episode_*"]
        shutil.copy(urdf, tmp / "robot.urdf")
        doc = contract_dict(spec, files, "robot.urdf")
        (tmp / "contract.yaml").write_text(
            f"# Synthetic {spec.name}: `dataengine synth --robot {spec.name}`\n" + dump_yaml(doc)
        )
        truth = {
            "robot": asdict(spec),
            "episodes": [
                {
                    "frames": len(r.t_ns),
                    "joints": {j: v.tolist() for j, v in r.joints.items()},
                    "flange_pos": {s: f[:, :3, 3].tolist() for s, f in r.flange.items()},
                    "base_pose": r.base_pose.tolist() if r.base_pose is not None else None,
                }
                for r in recs
            ],
        }
        (tmp / "truth.json").write_text(json.dumps(truth, separators=(",", ":")) + "\n")
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {
        "robot": spec.name,
        "episodes": episodes,
        "format": spec.fmt,
        "control_hz": spec.control_hz,
        "out": str(out),
    }


def robot_from_urdf(urdf: Path, arms: int, fmt: str = "lerobot", control_hz: float = 30.0) -> RobotSpec:
    """A spec for any URDF: the first `arms` runs of up to 7 revolute joints (not grippers, fingers or
    wheels, not mimic), in URDF order; a prismatic or revolute joint named like a gripper or finger after
    each run is its gripper. A starting point, not a substitute for a curated spec."""
    from dataengine.core.kinematics import inspect_urdf

    ui = inspect_urdf(urdf)
    movable = [j for j in ui.joints.values() if j.type in ("revolute", "prismatic") and not j.mimic_of]
    is_grip = lambda n: any(w in n.lower() for w in ("grip", "finger"))  # noqa: E731
    runs: list[list[str]] = []
    for j in movable:
        if is_grip(j.name) or "wheel" in j.name.lower() or j.type != "revolute":
            continue
        if not runs or len(runs[-1]) == 7:
            runs.append([])
        runs[-1].append(j.name)
    if len(runs) < arms:
        raise EngineError(f"synth --urdf {urdf}: found {len(runs)} arm(s) of revolute joints, not {arms}")
    grips = [j.name for j in movable if is_grip(j.name)]
    sides = ["right"] if arms == 1 else ["left", "right"]
    specs = tuple(
        ArmSpec(side, tuple(runs[k]), grips[k] if k < len(grips) else None) for k, side in enumerate(sides)
    )
    return RobotSpec(Path(urdf).stem, str(Path(urdf).resolve()), specs, control_hz=control_hz, fmt=fmt)


def write_corpus(
    out: Path, names: list[str], episodes: int = 3, seed: int = 0, duration_s: float = 8.0
) -> Path:
    """Each robot's source under OUT/<robot>/ and OUT/corpus.yaml, a corpus of all of them for
    `dataengine corpus build` (output: OUT/corpus)."""
    unknown = [n for n in names if n not in ROBOTS]
    if unknown:
        raise EngineError(
            f"synth: unknown robot(s) {', '.join(unknown)}; `dataengine synth --list-robots` lists them"
        )
    out.mkdir(parents=True, exist_ok=True)
    for n in names:
        write_robot(out / n, ROBOTS[n], episodes, seed, duration_s)
    cap = max(0.2, round(1.5 / len(names), 2))  # CapNorm's cap must leave room for every profile
    doc = {
        "name": "embodiments",
        "output": "corpus",
        "profiles": [{"contract": f"{n}/contract.yaml"} for n in names],
        "mixture": {"alpha": 0.4, "cap": min(cap, 1.0)},
        "packing": {"data_file_mb": 100, "video_file_mb": 500},
        "executor": {"kind": "local", "workers": 2},
    }
    spec = out / "corpus.yaml"
    spec.write_text("# Synthetic corpus of the robots of `dataengine synth --robot all`\n" + dump_yaml(doc))
    return spec
