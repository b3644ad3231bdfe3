"""The frame contract that describes each synthetic source format.

The conventions are non-canonical on purpose: joints in degrees, flange position in mm, xyzw quaternions
with random sign flips, the EEF recorded at the flange with a rotated TCP offset, arms mounted with a yaw,
an inverted gripper range (raw 1000 = closed, 0 = open), a header-less cmd_vel timed by receive time.
"""

from __future__ import annotations

from dataengine.base.yamlio import dump_yaml
from dataengine.synth import robot
from dataengine.synth.episode import CONTROL_HZ, GRIP_CLOSED_RAW, GRIP_OPEN_RAW, VIEWS
from dataengine.synth.writers import ACTION_LAYOUT, STATE_LAYOUT

ROS_FORMATS = ("ros2-mcap", "ros2-sqlite3", "ros1")
TCP = {
    "xyz": list(robot.TCP_XYZ),
    "unit": "m",
    "rotation": {
        "rotation": {"convention": "euler", "sequence": "xyz", "frame": "extrinsic", "unit": "deg"},
        "value": list(robot.TCP_RPY_DEG),
    },
}
QUAT = {"convention": "quat", "order": "xyzw"}


def _frames() -> list[dict]:
    out = []
    for arm in robot.ARMS:
        xyz, yaw = robot.MOUNTS[arm]
        out.append(
            {
                "name": f"{arm}_arm_base",
                "parent": "base_link",
                "transform": {
                    "xyz": list(xyz),
                    "unit": "m",
                    "rotation": {
                        "rotation": {"convention": "axis_angle", "unit": "rad"},
                        "value": [0.0, 0.0, yaw],
                    },
                },
            }
        )
    return out


def _ros_arm_fields(arm: str) -> list[dict]:
    """One arm's state (joints, flange pose, gripper) and commands (joint and gripper targets)."""
    names = robot.joint_names(arm)
    js, cmd = f"/{arm}_arm/joint_states", f"/{arm}_arm/joint_cmd"
    return [
        {
            "name": f"{arm}_q",
            "kind": "joints",
            "role": "state",
            "stream": js,
            "path": "position",
            "select": {"names": names},
            "unit": "deg",
            "target": f"{arm}.joints",
        },
        {
            "name": f"{arm}_eef",
            "kind": "pose",
            "role": "state",
            "stream": f"/{arm}_arm/flange_pose",
            "target": f"{arm}.eef",
            "position": {"path": "pose.position", "unit": "mm"},
            "orientation": {"path": "pose.orientation", "rotation": QUAT},
            "frame": {"parent": f"{arm}_arm_base", "link": f"{arm}_flange", "tcp": TCP},
        },
        {
            "name": f"{arm}_grip",
            "kind": "gripper",
            "role": "state",
            "stream": js,
            "path": "position",
            "select": {"names": [f"{arm}_gripper"]},
            "unit": "count",
            "closed": GRIP_CLOSED_RAW,
            "open": GRIP_OPEN_RAW,
            "target": f"{arm}.gripper",
        },
        {
            "name": f"{arm}_q_cmd",
            "kind": "joints",
            "role": "action",
            "stream": cmd,
            "path": "position",
            "select": {"names": names},
            "unit": "deg",
            "target": f"{arm}.joints",
            "action": {"type": "joint_target", "delay_steps": 0},
        },
        {
            "name": f"{arm}_grip_cmd",
            "kind": "gripper",
            "role": "action",
            "stream": cmd,
            "path": "position",
            "select": {"names": [f"{arm}_gripper"]},
            "sync": "hold",
            "unit": "count",
            "closed": GRIP_CLOSED_RAW,
            "open": GRIP_OPEN_RAW,
            "target": f"{arm}.gripper",
            "action": {"type": "joint_target"},
        },
    ]


def _ros_fields() -> list[dict]:
    f: list[dict] = []
    for arm in robot.ARMS:
        f += _ros_arm_fields(arm)
    f += [
        {
            "name": "base_twist",
            "kind": "base_velocity",
            "role": "state",
            "stream": "/odom",
            "linear": {"path": "twist.twist.linear", "unit": "m/s"},
            "angular": {"path": "twist.twist.angular", "unit": "rad/s"},
            "frame": "base",
        },
        {
            "name": "base_odom",
            "kind": "base_pose",
            "role": "state",
            "stream": "/odom",
            "position": {"path": "pose.pose.position", "unit": "m"},
            "orientation": {"path": "pose.pose.orientation", "rotation": QUAT},
        },
        {
            "name": "base_cmd",
            "kind": "base_velocity",
            "role": "action",
            "stream": "/cmd_vel",
            "timestamp": "receive",
            "sync": "hold",
            "linear": {"path": "linear", "unit": "m/s"},
            "angular": {"path": "angular", "unit": "rad/s"},
            "action": {"type": "velocity"},
        },
    ]
    return f


def _grid_src(
    lerobot: bool, hdf5_key: str, state_cols: list[str] | None, unit: str, action: bool = False
) -> dict:
    """Where a quantity sits: its own HDF5 dataset, or columns of LeRobot's state / action vector."""
    if not lerobot:
        return {"stream": hdf5_key}
    layout = ACTION_LAYOUT if action else STATE_LAYOUT
    return {
        "stream": "action" if action else "observation.state",
        "indices": [layout.index(c) for c in state_cols],
    }


def _grid_arm_state_fields(lerobot: bool, arm: str) -> list[dict]:
    q = _grid_src(lerobot, f"obs/{arm}_joint_pos", [f"{arm}_joint{i + 1}.deg" for i in range(6)], "deg")
    g = _grid_src(lerobot, f"obs/{arm}_gripper", [f"{arm}_gripper.raw"], "count")
    pos = _grid_src(lerobot, f"obs/{arm}_flange_pos", [f"{arm}_flange.{c}_mm" for c in "xyz"], "mm")
    quat = _grid_src(lerobot, f"obs/{arm}_flange_quat", [f"{arm}_flange.q{c}" for c in "xyzw"], "1")
    return [
        {
            "name": f"{arm}_q",
            "kind": "joints",
            "role": "state",
            "stream": q["stream"],
            "path": "",
            "select": {"indices": q.get("indices", list(range(6)))},
            "unit": "deg",
            "target": f"{arm}.joints",
            "urdf_joints": robot.joint_names(arm),
        },
        {
            "name": f"{arm}_eef",
            "kind": "pose",
            "role": "state",
            "stream": pos["stream"],
            "target": f"{arm}.eef",
            "position": {"unit": "mm", **({"indices": pos["indices"]} if lerobot else {})},
            "orientation": {
                "rotation": QUAT,
                **({"indices": quat["indices"]} if lerobot else {"stream": quat["stream"]}),
            },
            "frame": {"parent": f"{arm}_arm_base", "link": f"{arm}_flange", "tcp": TCP},
        },
        {
            "name": f"{arm}_grip",
            "kind": "gripper",
            "role": "state",
            "stream": g["stream"],
            "path": "",
            "select": {"indices": g.get("indices", [0])},
            "unit": "count",
            "closed": GRIP_CLOSED_RAW,
            "open": GRIP_OPEN_RAW,
            "target": f"{arm}.gripper",
        },
    ]


def _grid_arm_action_fields(lerobot: bool, k: int, arm: str) -> list[dict]:
    """Arm k's joint and gripper targets: named action columns (LeRobot), or 7 per arm in `actions` (HDF5)."""
    cmd_cols = [f"{arm}_joint{i + 1}_cmd.deg" for i in range(6)]
    qc = (
        {"stream": "action", "indices": [ACTION_LAYOUT.index(c) for c in cmd_cols]}
        if lerobot
        else {"stream": "actions", "indices": list(range(7 * k, 7 * k + 6))}
    )
    gc = (
        {"stream": "action", "indices": [ACTION_LAYOUT.index(f"{arm}_gripper_cmd.raw")]}
        if lerobot
        else {"stream": "actions", "indices": [7 * k + 6]}
    )
    return [
        {
            "name": f"{arm}_q_cmd",
            "kind": "joints",
            "role": "action",
            "stream": qc["stream"],
            "path": "",
            "select": {"indices": qc["indices"]},
            "unit": "deg",
            "target": f"{arm}.joints",
            "action": {"type": "joint_target", "delay_steps": 0},
        },
        {
            "name": f"{arm}_grip_cmd",
            "kind": "gripper",
            "role": "action",
            "stream": gc["stream"],
            "path": "",
            "select": {"indices": gc["indices"]},
            "sync": "hold",
            "unit": "count",
            "closed": GRIP_CLOSED_RAW,
            "open": GRIP_OPEN_RAW,
            "target": f"{arm}.gripper",
            "action": {"type": "joint_target"},
        },
    ]


def _grid_base_fields(lerobot: bool) -> list[dict]:
    tw = _grid_src(lerobot, "obs/base_twist", ["base.vx", "base.vy", "base.wz"], "m/s")
    bp = _grid_src(lerobot, "obs/base_pos", ["odom.x", "odom.y", "odom.z"], "m")
    bq = _grid_src(lerobot, "obs/base_quat", ["odom.qx", "odom.qy", "odom.qz", "odom.qw"], "1")
    tw_i = tw.get("indices", [0, 1, 2])
    base_cmd = (
        [ACTION_LAYOUT.index(c) for c in ("base_cmd.vx", "base_cmd.vy", "base_cmd.wz")]
        if lerobot
        else [14, 15, 16]
    )
    return [
        {
            "name": "base_twist",
            "kind": "base_velocity",
            "role": "state",
            "stream": tw["stream"],
            "linear": {"unit": "m/s", "indices": tw_i[:2]},
            "angular": {"unit": "rad/s", "indices": tw_i[2:]},
            "frame": "base",
        },
        {
            "name": "base_odom",
            "kind": "base_pose",
            "role": "state",
            "stream": bp["stream"],
            "position": {"unit": "m", **({"indices": bp["indices"]} if lerobot else {})},
            "orientation": {
                "rotation": QUAT,
                **({"indices": bq["indices"]} if lerobot else {"stream": bq["stream"]}),
            },
        },
        {
            "name": "base_cmd",
            "kind": "base_velocity",
            "role": "action",
            "stream": "action" if lerobot else "actions",
            "sync": "hold",
            "linear": {"unit": "m/s", "indices": base_cmd[:2]},
            "angular": {"unit": "rad/s", "indices": base_cmd[2:]},
            "action": {"type": "velocity"},
        },
    ]


def _grid_fields(fmt: str) -> list[dict]:
    """HDF5 keeps one dataset per quantity; LeRobot packs them into observation.state / action vectors."""
    lerobot = fmt == "lerobot"
    f: list[dict] = []
    for k, arm in enumerate(robot.ARMS):
        f += _grid_arm_state_fields(lerobot, arm) + _grid_arm_action_fields(lerobot, k, arm)
    return f + _grid_base_fields(lerobot)


def contract_dict(fmt: str, seed: int) -> dict:
    ros = fmt in ROS_FORMATS
    files = {
        "ros1": ["source/*.bag"],
        "ros2-mcap": ["source/*"],
        "ros2-sqlite3": ["source/*"],
        "hdf5": ["source/*.hdf5"],
        "lerobot": ["source"],
    }[fmt]
    source = {
        "format": fmt,
        "files": files,
        "revision": f"synthetic-seed-{seed}",
        "control_hz": CONTROL_HZ,
        "robot": {
            "name": "synth_dual_arm_mobile",
            "embodiment": "synth_dual_arm_mobile",
            "urdf": "robot.urdf",
            "base": "omni",
            "arms": 2,
        },
        "episodes": {"mode": "per_group" if fmt == "lerobot" else "per_file"},
    }
    if fmt == "hdf5":
        source.update(time_key="timestamp_ns", time_unit="ns")
    if fmt == "lerobot":
        source.update(time_key="timestamp", time_unit="s", schema_version="v2.1")
    if ros:
        cameras = [{"view": v, "stream": f"/cam_{v}/image/compressed", "encoding": "jpeg"} for v in VIEWS]
        language = {"source": "stream", "stream": "/task/instruction"}
    elif fmt == "hdf5":
        cameras = [{"view": v, "stream": f"obs/{v}_image", "encoding": "raw"} for v in VIEWS]
        language = {"source": "metadata", "key": "language_instruction"}
    else:
        cameras = [{"view": v, "stream": f"observation.images.{v}", "encoding": "video"} for v in VIEWS]
        language = {"source": "metadata", "key": "task"}
    return {
        "contract_version": 1,
        "name": f"synth_{fmt.replace('-', '_')}",
        "description": "Synthetic dual-arm mobile manipulator with known ground truth (dataengine synth).",
        "source": source,
        "canonical_frame": "base_link",
        "frames": _frames(),
        "cameras": cameras,
        "language": language,
        "control": {"supervision": "joint", "action_source": "stream"},
        "fields": _ros_fields() if ros else _grid_fields(fmt),
        # noise-free synthetic data: stillness is exact, so the stationary thresholds can be tight
        "tiers": {
            "stationary_joint_eps_rad": 1e-4,
            "stationary_eef_eps_m": 1e-4,
            "stationary_base_eps_m": 1e-4,
        },
    }


def contract_yaml(fmt: str, seed: int) -> str:
    header = (
        "# Generated by `dataengine synth`; describes the synthetic source next to it.\n"
        "# Non-canonical on purpose: degrees, mm, xyzw quaternions, flange + TCP offset, inverted gripper.\n"
    )
    return header + dump_yaml(contract_dict(fmt, seed))
