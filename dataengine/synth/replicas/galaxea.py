"""The Galaxea Open-World Dataset's LeRobot release (HF `OpenGalaxea/Open-Galaxea-Dataset`, one v2.1 dataset
per task archive), as ../shared/CORPUS-SOURCES.md §8 describes it (GalaxeaVLA docs/dataset.md @de4599e1).

Layout [D]: LeRobot v2.1, **15 fps**, every numeric feature **float64**, split keys:
`observation.state.{left,right}_arm` [7] (+ `.velocities` [7]), `.torso` [4] (+ `.velocities`),
`.{left,right}_gripper` [1], `.{left,right}_ee_pose` [7] (xyz + xyzw), `.chassis` [10] (the chassis IMU);
`action.{left,right}_arm` [6] (absolute joint targets), `action.{left,right}_gripper` [1],
`action.chassis.velocities` [3]; a stereo head pair `head_rgb` / `head_right_rgb` and two wrist cameras,
AV1; `coarse_task_index`, `coarse_quality_index`, `quality_index` beside `task_index`.
The cameras here are 180 x 320, a quarter of the published 720 x 1280 (the one departure, to keep the replica
small; info.json declares what the files hold). No per-value names are published: none are written.

Quirks reproduced:
- `arm_state_7_of_6`: the state arm holds 7 values for a 6-DoF arm; the maintainers' loader reads 0:6
  [D, GalaxeaVLA configs/data/r1lite.yaml]. The 7th is the gripper reading here [I].
- `float64`: every numeric column.
- `gripper_0_100`: the gripper in 0 = closed .. 100 = open [I, from the RLDS release's documented scale].
Motion: R1 Lite has no public URDF; the Galaxea R1 (r1_robot.urdf: 4 torso joints, 2 x 6-DoF arms) stands
in for it [I]. The torso moves too, so each TCP by FK goes through it.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 15
URDF = "galaxea_r1/r1_robot.urdf"
TORSO = [f"torso_joint{k}" for k in range(1, 5)]
ARM = {side: [f"{side}_arm_joint{k}" for k in range(1, 7)] for side in ("left", "right")}
FLANGE = {side: f"{side}_arm_link6" for side in ("left", "right")}
CAMERAS = [
    Camera("observation.images.head_rgb", 320, 180, "primary"),
    Camera("observation.images.head_right_rgb", 320, 180, "primary"),
    Camera("observation.images.left_wrist_rgb", 320, 180, "wrist_left"),
    Camera("observation.images.right_wrist_rgb", 320, 180, "wrist_right"),
]
TASK = "pick up the cup and put it on the shelf"


def layout() -> ReplicaLayout:
    vec = lambda n: {"dtype": "float64", "shape": [n], "names": None}  # noqa: E731
    video = {"dtype": "video", "shape": [180, 320, 3], "names": ["height", "width", "channels"]}
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    feats = {}
    for side in ("left", "right"):
        feats[f"observation.state.{side}_arm"] = vec(7)
        feats[f"observation.state.{side}_arm.velocities"] = vec(7)
    feats["observation.state.chassis"] = vec(10)
    feats["observation.state.torso"] = vec(4)
    feats["observation.state.torso.velocities"] = vec(4)
    for side in ("left", "right"):
        feats[f"observation.state.{side}_gripper"] = vec(1)
        feats[f"observation.state.{side}_ee_pose"] = vec(7)
    for side in ("left", "right"):
        feats[f"action.{side}_gripper"] = vec(1)
        feats[f"action.{side}_arm"] = vec(6)
    feats["action.chassis.velocities"] = vec(3)
    feats.update({c.key: video for c in CAMERAS})
    for k in ("coarse_task_index", "coarse_quality_index", "quality_index"):
        feats[k] = scalar("int64")
    feats["timestamp"] = scalar("float32")
    for k in ("frame_index", "episode_index", "index", "task_index"):
        feats[k] = scalar("int64")
    return ReplicaLayout(robot_type="R1Lite", fps=FPS, features=feats, cameras=CAMERAS)


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    from scipy.spatial.transform import Rotation

    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 8])
    torso = motion.joint_motion(path, TORSO, t, rng)
    grip = 100.0 * motion.gripper_open_fraction(t)
    cols, truth = {}, {"body.torso": torso[:n].tolist()}
    s, a = slice(0, n), slice(1, n + 1)
    for side in ("left", "right"):
        q = motion.joint_motion(path, ARM[side], t, rng)
        tcp = motion.fk(path, TORSO + ARM[side], np.c_[torso, q], FLANGE[side])
        qd = np.gradient(q, 1 / FPS, axis=0)
        cols[f"observation.state.{side}_arm"] = np.c_[q[s], grip[s]]  # the 7th: the gripper reading [I]
        cols[f"observation.state.{side}_arm.velocities"] = np.c_[qd[s], np.gradient(grip, 1 / FPS)[s]]
        cols[f"observation.state.{side}_gripper"] = grip[s, None]
        quat = Rotation.from_matrix(tcp[s, :3, :3]).as_quat()
        cols[f"observation.state.{side}_ee_pose"] = np.c_[tcp[s, :3, 3], quat]
        cols[f"action.{side}_gripper"] = grip[a, None]
        cols[f"action.{side}_arm"] = q[a]
        truth[f"{side}.joints"] = q[s].tolist()
        truth[f"{side}.gripper"] = (grip[s] / 100.0).tolist()
        truth[f"{side}.eef_pos"] = tcp[s, :3, 3].tolist()
        truth[f"action:{side}.joints"] = q[a].tolist()
    cols["observation.state.chassis"] = np.c_[np.zeros((n, 3)), np.ones(n), np.zeros((n, 6))]  # IMU, level
    cols["observation.state.torso"] = torso[s]
    cols["observation.state.torso.velocities"] = np.gradient(torso, 1 / FPS, axis=0)[s]
    cols["action.chassis.velocities"] = np.zeros((n, 3))
    for k in ("coarse_task_index", "coarse_quality_index", "quality_index"):
        cols[k] = np.zeros(n, dtype=np.int64)
    quirks = ["arm_state_7_of_6", "float64", "gripper_0_100"]
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}
