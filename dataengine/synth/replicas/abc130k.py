"""ABC-130k's LeRobot v3.0 port (`lerobot/abc_130k_v3_*`), as ../shared/CORPUS-SOURCES.md §1 describes it.

Layout [D, HF card]: 30 fps; `observation.state` and `action` float32[14] named
`[left_joint_1..6, left_gripper, right_joint_1..6, right_gripper]` (joints in rad, action = the leader arm's
commanded joints); cameras `observation.images.{top, left_wrist, right_wrist}` 224 x 224 AV1; tasks from
`/instruction`. Two I2RT YAM arms (6 joints + gripper each), static.

Quirks reproduced:
- `gripper_overshoot`: the gripper is 0 = closed, 1 = open (finger opening / 0.0475 m), and the measured
  state overshoots 1 when open [C: OpenWAM]; the command stays in [0, 1]. Here the open state reads 1.03.
- `zero_filled_topic`: the exporter fills a missing topic with zeros [D, export_mcap.py]. One episode
  (the third, when there are at least three) lost `/right-arm-state`: its six right-arm joint states are 0.0
  on every frame while the right arm's commands move.

Motion: each arm's joints move smoothly inside yam.urdf's limits; the command leads the state by one
frame (action[t] = state[t + 1]). The TCP is the `gripper` link (the flange) + 0.1347 m along its z axis
[C: OpenWAM yam_kinematics.py]. Where the arms stand is not published: the replica and the contract put
their bases at y = +-0.3 m [I] (`ARM_BASES`).
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "i2rt_yam/yam.urdf"
JOINTS = [f"joint{k}" for k in range(1, 7)]
FLANGE, TCP_Z = "gripper", 0.1347
ARM_BASES = {"left": (0.0, 0.3, 0.0), "right": (0.0, -0.3, 0.0)}  # [I]: the contract says the same
OVERSHOOT = 1.03
ZERO_FILLED_EPISODE = 2
NAMES = (
    [f"left_joint_{k}" for k in range(1, 7)]
    + ["left_gripper"]
    + [f"right_joint_{k}" for k in range(1, 7)]
    + ["right_gripper"]
)
CAMERAS = [
    Camera("observation.images.top", 224, 224, "primary"),
    Camera("observation.images.left_wrist", 224, 224, "wrist_left"),
    Camera("observation.images.right_wrist", 224, 224, "wrist_right"),
]
TASKS = ["put the bottles in the box", "fold the towel", "stack the cups"]


def layout() -> ReplicaLayout:
    vec = {"dtype": "float32", "shape": [14], "names": NAMES}
    video = {"dtype": "video", "shape": [224, 224, 3], "names": ["height", "width", "channels"]}
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="yam_bimanual",  # [I]: the port's robot_type is not in the card
        fps=FPS,
        features={
            "observation.state": vec,
            "action": vec,
            **{c.key: video for c in CAMERAS},
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=CAMERAS,
    )


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    """One episode's columns and its truth (canonical slot values, quirks)."""
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS  # one frame more: the last command is the state after the episode
    rng = np.random.default_rng([seed, e, 130])
    grip = motion.gripper_open_fraction(t)
    state, action, truth, quirks = [], [], {}, []
    for side in ("left", "right"):
        q = motion.joint_motion(path, JOINTS, t, rng)
        g_state = np.minimum(grip * OVERSHOOT, OVERSHOOT)
        state.append(np.c_[q[:n], g_state[:n]])
        action.append(np.c_[q[1:], grip[1:]])
        tcp = motion.placed(motion.fk(path, JOINTS, q[:n], FLANGE, TCP_Z), ARM_BASES[side])
        truth[f"{side}.joints"] = q[:n].tolist()
        truth[f"{side}.gripper"] = np.clip(g_state[:n], 0.0, 1.0).tolist()
        truth[f"{side}.eef_pos"] = tcp[:, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(tcp).tolist()
        truth[f"action:{side}.joints"] = q[1:].tolist()
    quirks.append("gripper_overshoot")
    st = np.concatenate(state, axis=1)
    if e == ZERO_FILLED_EPISODE and episodes > ZERO_FILLED_EPISODE:
        st[:, 7:13] = 0.0  # /right-arm-state missing: the exporter's np.zeros
        quirks.append("zero_filled_topic")
    cols = {"observation.state": st, "action": np.concatenate(action, axis=1)}
    task = TASKS[e % len(TASKS)]
    return ReplicaEpisode(cols, task), {"state": truth, "quirks": quirks, "task": task}
