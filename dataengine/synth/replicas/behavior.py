"""The BEHAVIOR-1K 2026 challenge demos (HF `behavior-1k/2026-challenge-demos`, tag v3.0 = HF commit
4f50b447), as ../shared/CORPUS-SOURCES.md §3b describes them: a Galaxea R1 Pro in OmniGibson.

Layout [D, card and OmniGibson's eval_utils.py / r1pro.yaml]: LeRobot v3.0, 30 fps, robot_type `R1Pro`;
`observation.state` float32[61] and `action` float32[23], both with `names: null`; cameras
`observation.images.rgb.{head, left_wrist, right_wrist}`. The state by index:

    base_qvel 0:3 | arm_left_qpos 3:10, arm_left_qvel 10:17, eef_left_pos 17:20, eef_left_quat 20:24,
    gripper_left_qpos 24:26, gripper_left_qvel 26:28 | the same for the right arm 28:53 |
    trunk_qpos 53:57, trunk_qvel 57:61

and the action: base 0:3 (vx, vy, wz, normalised to [-1, 1] of 0.75 m/s, 0.75 m/s, 1 rad/s), torso 3:7,
left_arm 7:14, left_gripper 14, right_arm 15:22, right_gripper 22 (arms and torso absolute joint positions).
The cameras here are a quarter of the published 720 x 720 (head) and 480 x 480 (wrists), AV1 [I: the 2026
card does not name the codec; 2025's was libx265].

Quirks reproduced:
- `state_by_index`: no names for the 61 values (BEHAVIOR-1K #2321); the contract selects by index.
- `base_action_normalised`: the base command in [-1, 1] of (0.75, 0.75, 1.0) [C: third-party loaders].
- `gripper_action_minus1_plus1`: -1 = close, +1 = open [I]; the state is two finger positions of
  0 .. 0.05 m each [D, BEHAVIOR-1K PR #1841].
- `eef_in_root_xyzw`: the recorded EEF pose is relative to the robot's root link, quaternion x, y, z, w
  [I: OmniGibson's convention], through the moving trunk.
- `velocities_valid_at_the_tag`: arm, gripper and trunk qvel are true velocities at the pinned tag (#2325 fixed
  them; before it they were not, and t1_joint_velocity says so).
Not reproduced: #2310's per-task renumbering of `episode_index` (one task here).

Motion: r1pro.urdf (4 trunk joints, two 7-DoF arms); the EEF link is `{left,right}_gripper_link` [I: the
OmniGibson asset's `eef` link is not in this URDF]. The trunk moves at 0.3 of the arms' amplitude (its
lever is the whole reach: a demo's TCP stays under about 1.5 m/s); the base drives a slow arc; the targets
lead the state by one frame.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "galaxea_r1/r1pro.urdf"
TRUNK = [f"torso_joint{k}" for k in range(1, 5)]
ARM = {s: [f"{s}_arm_joint{k}" for k in range(1, 8)] for s in ("left", "right")}
EEF = {s: f"{s}_gripper_link" for s in ("left", "right")}
FINGER_OPEN = 0.05  # m, each finger
BASE_SCALE = np.array([0.75, 0.75, 1.0])  # m/s, m/s, rad/s at a command of 1
CAMERAS = [
    Camera("observation.images.rgb.head", 180, 180, "primary"),
    Camera("observation.images.rgb.left_wrist", 120, 120, "wrist_left"),
    Camera("observation.images.rgb.right_wrist", 120, 120, "wrist_right"),
]
TASK = "turning on the radio"


def layout() -> ReplicaLayout:
    def video(n: int) -> dict:
        return {"dtype": "video", "shape": [n, n, 3], "names": ["height", "width", "channels"]}

    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="R1Pro",
        fps=FPS,
        features={
            **{c.key: video(c.height) for c in CAMERAS},
            "action": {"dtype": "float32", "shape": [23], "names": None},
            "observation.state": {"dtype": "float32", "shape": [61], "names": None},
            "timestamp": scalar("float64"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=CAMERAS,
    )


def base_twist(t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(T, 3) a slow drive and turn, inside the command range."""
    v = rng.uniform(0.1, 0.3)
    return np.c_[
        v * np.sin(np.pi * t / t[-1]), 0.05 * np.sin(2 * np.pi * t / t[-1]), 0.2 * np.sin(np.pi * t / t[-1])
    ]


def xyzw(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(poses[:, :3, :3]).as_quat()


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 2026])
    trunk = motion.joint_motion(path, TRUNK, t, rng)
    trunk = trunk.mean(0) + 0.3 * (trunk - trunk.mean(0))  # a slow trunk: it carries both arms' whole reach
    frac = motion.gripper_open_fraction(t)
    vel = lambda x: np.gradient(x, 1 / FPS, axis=0)  # noqa: E731
    twist = base_twist(t, rng)
    s, a = slice(0, n), slice(1, n + 1)
    state, action = [twist[s]], [twist[a] / BASE_SCALE, trunk[a]]
    truth = {"body.torso": trunk[s].tolist(), "body.base_vel": twist[s].tolist()}
    for side in ("left", "right"):
        q = motion.joint_motion(path, ARM[side], t, rng)
        eef = motion.fk(path, TRUNK + ARM[side], np.c_[trunk, q], EEF[side])  # in base_link, the root
        fingers = np.c_[frac, frac] * FINGER_OPEN
        state += [q[s], vel(q)[s], eef[s, :3, 3], xyzw(eef[s]), fingers[s], vel(fingers)[s]]
        action += [q[a], (2 * frac[a] - 1)[:, None]]  # -1 = close, +1 = open
        truth[f"{side}.joints"] = q[s].tolist()
        truth[f"{side}.gripper"] = frac[s].tolist()
        truth[f"{side}.eef_pos"] = eef[s, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(eef[s]).tolist()
        truth[f"action:{side}.joints"] = q[a].tolist()
    state += [trunk[s], vel(trunk)[s]]
    # 61 state values and 23 action values: base, torso, left arm and gripper, right arm and gripper
    cols = {"observation.state": np.concatenate(state, axis=1), "action": np.concatenate(action, axis=1)}
    quirks = [
        "state_by_index",
        "base_action_normalised",
        "gripper_action_minus1_plus1",
        "eef_in_root_xyzw",
        "velocities_valid_at_the_tag",
    ]
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}
