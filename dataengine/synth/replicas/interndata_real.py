"""InternData-A1's real Genie-1 (`real/genie1/<task>`), as ../shared/CORPUS-SOURCES.md §6 and §5 describe it:
a LeRobot v2.1 dataset per task with AgiBot's `a2d` keys, i.e. AgiBot World Beta's HDF5 arrays as LeRobot
features (the community port's spelling: `observation.states.<group>.<key>`, `actions.<group>.<key>`),
cameras `observation.images.{head, hand_left, hand_right}`, 30 fps.

Quirks reproduced:
- `two_d_features`: `end.position` [2, 3] and `end.orientation` [2, 4] (left, right) are 2-D features,
  stored as lists of lists; they are selected in their flattened order.
- `gripper_a2d`: the state 34.85 = closed .. 120 = open, the action 0 = open .. 1 = closed [C].
- and the a2d platform's own, as in AgiBot World Beta (`agibot_beta.py`): the waist as pitch then lift, the
  flange pose about 0.3 m below FK [C], all-zero odometry (not read).
Not reproduced: the depth image feature, the fisheyes.

Motion: AgiBot World Beta's (G1_omnipicker.urdf), on a LeRobot layout.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import agibot_beta
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = agibot_beta.URDF
CAMERAS = [
    Camera("observation.images.head", 80, 60, "primary"),
    Camera("observation.images.hand_left", 80, 60, "wrist_left"),
    Camera("observation.images.hand_right", 80, 60, "wrist_right"),
]
TASK = "Put the cup on the coaster"
# LeRobot feature -> (the a2d HDF5 key it holds, its shape, its names)
STATE = {
    "observation.states.joint.position": ("state/joint/position", [14], None),
    "observation.states.effector.position": ("state/effector/position", [2], ["left", "right"]),
    "observation.states.end.position": ("state/end/position", [2, 3], ["left_xyz", "right_xyz"]),
    "observation.states.end.orientation": ("state/end/orientation", [2, 4], ["left_xyzw", "right_xyzw"]),
    "observation.states.head.position": ("state/head/position", [2], ["yaw", "patch"]),  # [sic], as ported
    "observation.states.waist.position": ("state/waist/position", [2], ["pitch", "lift"]),
    "observation.states.robot.position": ("state/robot/position", [3], None),
    "observation.states.robot.orientation": ("state/robot/orientation", [4], None),
}
ACTION = {
    "actions.joint.position": ("action/joint/position", [14], None),
    "actions.effector.position": ("action/effector/position", [2], ["left", "right"]),
    "actions.head.position": ("action/head/position", [2], ["yaw", "patch"]),
    "actions.waist.position": ("action/waist/position", [2], ["pitch", "lift"]),
    "actions.robot.velocity": ("action/robot/velocity", [2], ["x_vel", "yaw_vel"]),
}


def layout() -> ReplicaLayout:
    video = {"dtype": "video", "shape": [60, 80, 3], "names": ["height", "width", "channels"]}
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    feats = {
        k: {"dtype": "float32", "shape": shape, "names": names}
        for k, (_, shape, names) in {**STATE, **ACTION}.items()
    }
    feats.update({c.key: video for c in CAMERAS})
    feats["timestamp"] = scalar("float32")
    for k in ("frame_index", "episode_index", "index", "task_index"):
        feats[k] = scalar("int64")
    return ReplicaLayout(robot_type="a2d", fps=FPS, features=feats, cameras=CAMERAS)


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    arrays, truth = agibot_beta.recorded(e, seed + 1000, duration_s)
    cols = {k: np.asarray(arrays[key]) for k, (key, _, _) in {**STATE, **ACTION}.items()}
    quirks = [
        "two_d_features",
        "gripper_a2d",
        "waist_pitch_then_lift",
        "end_pose_z_offset",
        "odometry_all_zeros",
    ]
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}
