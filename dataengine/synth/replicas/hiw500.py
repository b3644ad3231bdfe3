"""HIW-500, Humanoids In-the-Wild (HF `BitRobot/HIW-500-LeRobot`), as ../shared/CORPUS-SOURCES.md §11
describes its LeRobot v3.0 `meta/info.json`: a Unitree G1 (29 DoF) under whole-body VR teleoperation.

Layout [D]: LeRobot v3.0, 30 fps, robot_type `unitree_g1`; `observation.state` float32[29] named by the G1's
motor order with a `.q` suffix (`kLeftHipPitch.q` .. `kRightWristYaw.q`); `observation.state.wbc` and
`action` float32[23] with the whole-body controller's names (`pivot_vx, pivot_vy, pivot_vyaw, pivot_roll,
pivot_pitch, pivot_yaw, pivot_height`, two EE poses as xyz + roll, pitch, yaw, four VR trigger and squeeze
values); cameras `observation.images.head` (a stereo pair packed side by side, 480 x 1280) and
`observation.images.{left,right}_wrist` (480 x 640), AV1; `language_persistent` and `language_events` of
LeRobot's `language` dtype. The replica's cameras are a quarter of the published sizes.

Quirks reproduced:
- `packed_stereo_head`: the head view holds the left and the right image side by side; the shipped contract
  keeps the left half (`cameras[].crop`). The right image here is the left one shifted by 2 % of the width
  (a disparity): a crop of the wrong half is seen, and a contract without the crop fails
  t0_camera_stereo_pair.
- `joint_name_typo`: the released names spell `kLeftWristyaw.q` (not `kLeftWristYaw.q`).
- `wbc_action`: the action is a whole-body-controller command, not joint targets; its EE frames, handedness
  and Euler order are undocumented (HF discussion #3). The contract takes the next state's joints as the
  action and reads nothing of the WBC vector.
- `language_dtype`: two per-frame text features of the `language` dtype.
Not reproduced: the 50-D schema of the IKEA-challenge subset; the aborted short episodes.

Motion: g1_29dof_rev_1_0.urdf; the legs, waist and arms move smoothly (the legs are recorded, not mapped:
the canonical layout has no legs); the WBC vector is written with plausible values but carries no truth.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "unitree_g1/g1_29dof_rev_1_0.urdf"
_LEG = ["HipPitch", "HipRoll", "HipYaw", "Knee", "AnklePitch", "AnkleRoll"]
_ARM = ["ShoulderPitch", "ShoulderRoll", "ShoulderYaw", "Elbow", "WristRoll", "WristPitch", "WristYaw"]
NAMES = (
    [f"kLeft{j}.q" for j in _LEG]
    + [f"kRight{j}.q" for j in _LEG]
    + ["kWaistYaw.q", "kWaistRoll.q", "kWaistPitch.q"]
    + [f"kLeft{j}.q" for j in _ARM[:-1]]
    + ["kLeftWristyaw.q"]  # [sic], as released
    + [f"kRight{j}.q" for j in _ARM]
)
_SNAKE = {
    "HipPitch": "hip_pitch",
    "HipRoll": "hip_roll",
    "HipYaw": "hip_yaw",
    "Knee": "knee",
    "AnklePitch": "ankle_pitch",
    "AnkleRoll": "ankle_roll",
    "ShoulderPitch": "shoulder_pitch",
    "ShoulderRoll": "shoulder_roll",
    "ShoulderYaw": "shoulder_yaw",
    "Elbow": "elbow",
    "WristRoll": "wrist_roll",
    "WristPitch": "wrist_pitch",
    "WristYaw": "wrist_yaw",
}
URDF_JOINTS = (
    [f"left_{_SNAKE[j]}_joint" for j in _LEG]
    + [f"right_{_SNAKE[j]}_joint" for j in _LEG]
    + ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]
    + [f"left_{_SNAKE[j]}_joint" for j in _ARM]
    + [f"right_{_SNAKE[j]}_joint" for j in _ARM]
)
WAIST = slice(12, 15)
ARMS = {"left": slice(15, 22), "right": slice(22, 29)}
HAND = {s: f"{s}_wrist_yaw_link" for s in ("left", "right")}  # the EEF slots: the wrist, no TCP [I]
WBC = ["pivot_vx", "pivot_vy", "pivot_vyaw", "pivot_roll", "pivot_pitch", "pivot_yaw", "pivot_height"] + [
    f"{s}_ee_{a}" for s in ("left", "right") for a in ("x", "y", "z", "roll", "pitch", "yaw")
]
WBC += ["left_trigger", "left_squeeze", "right_trigger", "right_squeeze"]
CAMERAS = [
    Camera("observation.images.head", 320, 120, "primary", packed_stereo=True),
    Camera("observation.images.left_wrist", 160, 120, "wrist_left"),
    Camera("observation.images.right_wrist", 160, 120, "wrist_right"),
]
TASKS = ["Clean up the room", "Hang the hanger"]


def layout() -> ReplicaLayout:
    def video(c: Camera) -> dict:
        return {"dtype": "video", "shape": [c.height, c.width, 3], "names": ["height", "width", "channels"]}

    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="unitree_g1",
        fps=FPS,
        features={
            **{c.key: video(c) for c in CAMERAS},
            "observation.state": {"dtype": "float32", "shape": [29], "names": NAMES},
            "observation.state.wbc": {"dtype": "float32", "shape": [23], "names": WBC},
            "action": {"dtype": "float32", "shape": [23], "names": WBC},
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
            "language_persistent": scalar("language"),
            "language_events": scalar("language"),
        },
        cameras=CAMERAS,
    )


def _wbc(n: int, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(n, 23) a slow walk and a standing height; the EE poses and triggers only plausible, no truth."""
    w = np.zeros((n, 23))
    w[:, 0] = 0.2 * np.sin(np.pi * t[:n] / t[n - 1])
    w[:, 2] = 0.1 * np.sin(2 * np.pi * t[:n] / t[n - 1])
    w[:, 6] = 0.74  # LeRobot's GR00T WBC default height
    w[:, 7:19] = rng.normal(0, 0.05, 12) + np.array([0.3, 0.2, 0.1, 0, 0, 0, 0.3, -0.2, 0.1, 0, 0, 0])
    w[:, 19:] = np.clip(np.sin(np.pi * t[:n, None] / t[n - 1]), 0, 1)
    return w


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 500])
    q = motion.joint_motion(path, URDF_JOINTS, t, rng)
    q[:, :12] = q[:, :12].mean(0) + 0.2 * (q[:, :12] - q[:, :12].mean(0))  # standing: the legs barely move
    s, a = slice(0, n), slice(1, n + 1)
    truth = {"body.torso": q[s, WAIST].tolist()}
    for side in ("left", "right"):
        chain = [*URDF_JOINTS[WAIST], *URDF_JOINTS[ARMS[side]]]
        hand = motion.fk(path, chain, np.c_[q[:, WAIST], q[:, ARMS[side]]], HAND[side])  # in the pelvis
        truth[f"{side}.joints"] = q[s, ARMS[side]].tolist()
        truth[f"{side}.eef_pos"] = hand[s, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(hand[s]).tolist()
        truth[f"action:{side}.joints"] = q[a, ARMS[side]].tolist()
    wbc = _wbc(n + 1, t, rng)
    task = TASKS[e % len(TASKS)]
    events = ["" if k % 90 else f"subtask {k // 90}" for k in range(n)]
    cols = {
        "observation.state": q[s],
        "observation.state.wbc": wbc[s],
        "action": wbc[a],
        "language_persistent": task,
        "language_events": np.array(events, dtype=object),
    }
    quirks = ["packed_stereo_head", "joint_name_typo", "wbc_action", "language_dtype"]
    return ReplicaEpisode(cols, task), {"state": truth, "quirks": quirks, "task": task}


def adapt_contract(doc: dict) -> str:
    """The shipped crop is the published head's left half (640 x 480); the replica's head is a quarter."""
    head = CAMERAS[0]
    for cam in doc["cameras"]:
        if cam["stream"] == head.key:
            cam["crop"] = {"x": 0, "y": 0, "width": head.width // 2, "height": head.height}
    return f"the head's crop scaled to the replica's {head.width} x {head.height} pair"
