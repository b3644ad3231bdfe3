"""The early RoboCOIN release (RealMan, `RoboCoin-BAAI/robocoin-dataset@6473c4c7` example_dataset_1), as
../shared/CORPUS-SOURCES.md §2 describes it and its metadata (verbatim in ../shared/corpus-schemas/robocoin/)
lays it out.

Layout [D, info.json]: LeRobot v2.1, robot_type `realman`, 25 fps; the state and action keys are `states`
and `actions` (not `observation.state` / `action`), float32[30], and their per-value names sit under the key
`name` (not `names`), **right arm first**: `right_arm_joint_1..7, right_gripper_joint,
right_end_effector_positions_{x,y,z}, right_end_effector_quat_{x,y,z,w}`, then the same for the left arm;
`next.done`; cameras `observation.images.{cam_high, cam_left_wrist, cam_right_wrist}` 480 x 640 H.264.
`device/device_info.json` gives joints and gripper in rad, positions in m, and names both arms RM65-B.

Quirks reproduced:
- `states_actions_keys`, `name_key`, `right_arm_first`: as above; the shipped contract selects by the
  dataset's own names, so neither the key nor the order matters to it.
- `quat_xyzw`: the end-effector quaternion is x, y, z, w [D, names].
- `seventh_joint_padding`: an RM65-B is a 6-DoF arm, yet 7 joint fields are listed; the replica records
  joint 7 as 0.0 throughout [I: the metadata is template-like].
Not documented, and so [I] here and in the contract: the end-effector pose is the flange (`Link6` of
rm_65.urdf) in its arm's base, the arm bases stand at y = +-0.25 m, the gripper joint is 0 rad closed and
0.8 rad open, and the action is the next frame's commanded state.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 25
URDF = "realman/rm_65.urdf"
JOINTS = [f"joint{k}" for k in range(1, 7)]
FLANGE = "Link6"
ARM_BASES = {"right": (0.0, -0.25, 0.0), "left": (0.0, 0.25, 0.0)}  # [I]: the contract says the same
GRIP_OPEN = 0.8  # rad [I]


def _names(side: str) -> list[str]:
    return (
        [f"{side}_arm_joint_{k}" for k in range(1, 8)]
        + [f"{side}_gripper_joint"]
        + [f"{side}_end_effector_positions_{a}" for a in "xyz"]
        + [f"{side}_end_effector_quat_{a}" for a in "xyzw"]
    )


NAMES = _names("right") + _names("left")
CAMERAS = [
    Camera("observation.images.cam_high", 640, 480, "primary"),
    Camera("observation.images.cam_left_wrist", 640, 480, "wrist_left"),
    Camera("observation.images.cam_right_wrist", 640, 480, "wrist_right"),
]
TASK = "build blocks"


def layout() -> ReplicaLayout:
    vec = {"dtype": "float32", "shape": [30], "name": NAMES}  # `name`, as this release spells it
    video = {"dtype": "video", "shape": [480, 640, 3], "names": ["height", "width", "channels"]}
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="realman",
        fps=FPS,
        features={
            **{c.key: video for c in CAMERAS},
            "states": vec,
            "actions": vec,
            "next.done": scalar("bool"),
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=CAMERAS,
        codec="h264",
    )


def _arm(q: np.ndarray, grip: np.ndarray, flange: np.ndarray) -> np.ndarray:
    """One arm's 15 values: 6 joints, the padded 7th, gripper, flange position, quaternion xyzw."""
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(flange[:, :3, :3]).as_quat()  # scipy: x, y, z, w
    return np.c_[q, np.zeros(len(q)), grip, flange[:, :3, 3], quat]


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 65])
    grip = GRIP_OPEN * motion.gripper_open_fraction(t)
    blocks, truth = [], {}
    for side in ("right", "left"):  # the release's order
        q = motion.joint_motion(path, JOINTS, t, rng)
        flange = motion.fk(path, JOINTS, q, FLANGE)
        blocks.append(_arm(q, grip, flange))
        placed = motion.placed(flange[:n], ARM_BASES[side])
        truth[f"{side}.joints"] = q[:n].tolist()
        truth[f"{side}.gripper"] = (grip[:n] / GRIP_OPEN).tolist()
        truth[f"{side}.eef_pos"] = placed[:, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(placed).tolist()
        truth[f"action:{side}.joints"] = q[1:].tolist()
    full = np.concatenate(blocks, axis=1)
    cols = {"states": full[:n], "actions": full[1:], "next.done": np.r_[np.zeros(n - 1, bool), True]}
    quirks = ["states_actions_keys", "name_key", "right_arm_first", "quat_xyzw", "seventh_joint_padding"]
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}
