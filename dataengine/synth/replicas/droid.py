"""DROID's LeRobot v3.0 port (`lerobot/droid_1.0.1`), as ../shared/CORPUS-SOURCES.md §9 describes it.

Layout [D, HF card; C, huggingface/lerobot examples/port_datasets/port_droid.py]: 15 fps, robot_type
`Franka`; `observation.state.{joint_position[7], cartesian_position[6], gripper_position[1]}` and
`observation.state`[8] = joints + gripper; `action.{joint_position, cartesian_position, gripper_position,
joint_velocity, cartesian_velocity, gripper_velocity}`, `action.original`[7] and `action`[8] = joint
targets + gripper; the RLDS step flags, three language instructions, the episode's building, collector,
date, camera extrinsics and `is_episode_successful` on every row; cameras
`observation.images.{wrist_left, exterior_1_left, exterior_2_left}` 180 x 320. The port's feature
`names` are `{"axes": [...]}` dicts.

Quirks reproduced:
- `flange_not_tcp`: `cartesian_position` is the wrist (flange) pose, `panda_link8`, not the TCP [D, DROID
  issue #2].
- `euler_xyz`: its orientation is roll, pitch, yaw, extrinsic xyz (scipy "xyz") [I: DROID's code].
- `gripper_closes_up`: `gripper_position` is 0 = open, 1 = closed [I].
- `idle_prefix`: the first IDLE_S seconds the robot stands still (DROID's many idle steps [D, openpi]).
- `task_category_is_building`: the port fills `task_category` from `building` [D, port_droid.py].
- `failure_included`: the last episode (when there are two or more) is a failure,
  `is_episode_successful` false.

Motion: a Panda (panda.urdf, `panda_joint1..7`), joints smooth inside their limits after the idle prefix;
the joint targets lead the state by one frame.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 15
URDF = "panda/urdf/panda.urdf"
JOINTS = [f"panda_joint{k}" for k in range(1, 8)]
FLANGE = "panda_link8"
IDLE_S = 1.0
AXES6 = ["x", "y", "z", "roll", "pitch", "yaw"]
JOINT_AXES = [f"joint_{k}" for k in range(7)]
CAMERAS = [
    Camera("observation.images.wrist_left", 320, 180, "wrist_right"),
    Camera("observation.images.exterior_1_left", 320, 180, "primary"),
    Camera("observation.images.exterior_2_left", 320, 180, "wrist_left"),
]
TASKS = ["put the marker in the cup", "close the drawer", "wipe the table"]
BUILDINGS = ["ILIAD", "RAIL", "AUTOLab"]


def _f(shape: int, axes: list[str] | None = None, dtype: str = "float32") -> dict:
    return {"dtype": dtype, "shape": [shape], "names": {"axes": axes} if axes else None}


def layout() -> ReplicaLayout:
    video = {"dtype": "video", "shape": [180, 320, 3], "names": ["height", "width", "channels"]}
    feats = {
        "is_first": _f(1, dtype="bool"),
        "is_last": _f(1, dtype="bool"),
        "is_terminal": _f(1, dtype="bool"),
        "language_instruction": _f(1, dtype="string"),
        "language_instruction_2": _f(1, dtype="string"),
        "language_instruction_3": _f(1, dtype="string"),
        "observation.state.gripper_position": _f(1, ["gripper"]),
        "observation.state.cartesian_position": _f(6, AXES6),
        "observation.state.joint_position": _f(7, JOINT_AXES),
        "observation.state": _f(8, JOINT_AXES + ["gripper"]),
        **{c.key: video for c in CAMERAS},
        "action.gripper_position": _f(1, ["gripper"]),
        "action.gripper_velocity": _f(1, ["gripper"]),
        "action.cartesian_position": _f(6, AXES6),
        "action.cartesian_velocity": _f(6, AXES6),
        "action.joint_position": _f(7, JOINT_AXES),
        "action.joint_velocity": _f(7, JOINT_AXES),
        "action.original": _f(7, AXES6 + ["gripper"]),
        "action": _f(8, JOINT_AXES + ["gripper"]),
        "discount": _f(1),
        "reward": _f(1),
        "task_category": _f(1, dtype="string"),
        "building": _f(1, dtype="string"),
        "collector_id": _f(1, dtype="string"),
        "date": _f(1, dtype="string"),
        **{f"camera_extrinsics.{c.key.split('.')[-1]}": _f(6, AXES6) for c in CAMERAS},
        "is_episode_successful": _f(1, dtype="bool"),
        "timestamp": _f(1),
        "frame_index": _f(1, dtype="int64"),
        "episode_index": _f(1, dtype="int64"),
        "index": _f(1, dtype="int64"),
        "task_index": _f(1, dtype="int64"),
    }
    return ReplicaLayout(robot_type="Franka", fps=FPS, features=feats, cameras=CAMERAS)


def _euler_xyz(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return np.c_[poses[:, :3, 3], Rotation.from_matrix(poses[:, :3, :3]).as_euler("xyz")]


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 15])
    idle = int(round(IDLE_S * FPS))
    moving = np.maximum(t - t[idle], 0.0)  # the motion starts after the idle prefix
    q = motion.joint_motion(path, JOINTS, moving, rng)
    open_frac = np.ones(n + 1)
    open_frac[idle:] = motion.gripper_open_fraction(moving[idle:])
    grip = 1.0 - open_frac  # DROID: 0 = open, 1 = closed
    flange = motion.fk(path, JOINTS, q, FLANGE)
    cart = _euler_xyz(flange)
    unwrapped = np.c_[cart[:, :3], np.unwrap(cart[:, 3:], axis=0)]  # no velocity spike where roll wraps at pi
    qd, cd, gd = (np.gradient(x, 1 / FPS, axis=0) for x in (q, unwrapped, grip[:, None]))
    success = not (e == episodes - 1 and episodes > 1)
    task = TASKS[e % len(TASKS)]
    building = BUILDINGS[e % len(BUILDINGS)]
    s, a = slice(0, n), slice(1, n + 1)  # the state now, the target one frame ahead
    flags = np.zeros(n, dtype=bool)
    cols = {
        "is_first": np.r_[True, flags[1:]],
        "is_last": np.r_[flags[1:], True],
        "is_terminal": np.r_[flags[1:], True],
        "language_instruction": task,
        "language_instruction_2": "",
        "language_instruction_3": "",
        "observation.state.gripper_position": grip[s, None],
        "observation.state.cartesian_position": cart[s],
        "observation.state.joint_position": q[s],
        "observation.state": np.c_[q[s], grip[s]],
        "action.gripper_position": grip[a, None],
        "action.gripper_velocity": gd[a],
        "action.cartesian_position": cart[a],
        "action.cartesian_velocity": cd[a],
        "action.joint_position": q[a],
        "action.joint_velocity": qd[a],
        "action.original": np.c_[cd[a], grip[a]],
        "action": np.c_[q[a], grip[a]],
        "discount": np.ones(n),
        "reward": np.r_[np.zeros(n - 1), float(success)],
        "task_category": building,  # the port's bug, reproduced
        "building": building,
        "collector_id": f"collector_{e % 4}",
        "date": "2023-06-01",
        **{f"camera_extrinsics.{c.key.split('.')[-1]}": np.tile(rng.normal(size=6), (n, 1)) for c in CAMERAS},
        "is_episode_successful": np.full(n, success),
    }
    quirks = ["flange_not_tcp", "euler_xyz", "gripper_closes_up", "idle_prefix", "task_category_is_building"]
    if not success:
        quirks.append("failure_included")
    truth = {
        "right.joints": q[s].tolist(),
        "right.gripper": open_frac[s].tolist(),
        "right.eef_pos": flange[s, :3, 3].tolist(),
        "right.eef_rot6d": motion.rot6d(flange[s]).tolist(),
        "action:right.joints": q[a].tolist(),
    }
    meta = {"idle_frames": idle, "success": success, "building": building}
    return ReplicaEpisode(cols, task), {"state": truth, "quirks": quirks, "task": task, **meta}
