"""RoboCOIN's current release, one platform: Split ALOHA (AgileX Cobot Magic, two Piper arms), as
../shared/CORPUS-SOURCES.md §2 and its transcribed metadata (../shared/corpus-schemas/robocoin/
datamanager_Split_aloha_fold_the_pants/features.EXCERPT.yaml) lay it out.

Layout [D]: LeRobot v2.1, robot_type `Split_aloha`, 30 fps; `observation.state` and `action` float32[26]
named `{left,right}_arm_joint_1..6_rad, {side}_gripper_open, {side}_eef_pos_{x,y,z}_m,
{side}_eef_rot_euler_{x,y,z}_rad`, left arm first; the auto-generated annotation features
(`subtask_annotation` int32[5], `scene_annotation`, `eef_sim_pose_{state,action}` [12],
`eef_{direction,velocity,acc_mag}_*` int32[2], `gripper_{open_scale,mode,activity}_*` [2]); cameras
`observation.images.cam_high_rgb` 720 x 1280 and `cam_{left,right}_wrist_rgb` 480 x 640, AV1 (an eighth of
each here).

Quirks reproduced:
- `suffixed_names`: every name carries its unit (`_rad`, `_m`); the contract reads them by name.
- `gripper_open_0_1`: `{side}_gripper_open` is 0 = closed .. 1 = open [D, README]; `gripper_open_scale_*`
  repeats it [D: "not a physical width", #25].
- `vendor_sdk_euler_pose`: the EEF pose is the Piper SDK's, in each arm's base, as extrinsic x-y-z Euler
  angles [I: the README warns that the SDK frames differ per platform]; the FK check decides on real data.
- `annotation_features`: int32 per-frame features beside the vectors, not read.
- `views_of_two_sizes`: the high camera and the wrists differ in size (each view keeps its own).
- `fps_per_subset`: some AgileX Split ALOHA subsets are recorded at 50 fps, not 30 [D, their info.json]:
  `layout(50)` and `episode(..., fps=50)` write one (`--dataset robocoin_split_aloha_50fps`), read by the
  contract that extends the 30 fps one with `control_hz: 50`.
Not reproduced: `eef_sim_pose_*` holds the unified-frame pose only as the SDK pose again here (its per-
platform origin is not published: not read); `annotations/*.jsonl`.

Motion: piper_description.urdf for both arms, their bases at y = +-0.3 m [I]; the flange `link6`.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "piper/piper_description.urdf"
JOINTS = [f"joint{j}" for j in range(1, 7)]
FLANGE = "link6"
ARM_BASES = {"left": (0.0, 0.3, 0.0), "right": (0.0, -0.3, 0.0)}  # [I]
SIDES = ("left", "right")
CAMERAS = [
    Camera("observation.images.cam_high_rgb", 160, 90, "primary"),
    Camera("observation.images.cam_left_wrist_rgb", 80, 60, "wrist_left"),
    Camera("observation.images.cam_right_wrist_rgb", 80, 60, "wrist_right"),
]
TASKS = ["Fold the pants", "Fold the pants and put them in the basket"]


def names() -> list[str]:
    out = []
    for s in SIDES:
        out += [f"{s}_arm_joint_{j}_rad" for j in range(1, 7)] + [f"{s}_gripper_open"]
        out += [f"{s}_eef_pos_{a}_m" for a in "xyz"] + [f"{s}_eef_rot_euler_{a}_rad" for a in "xyz"]
    return out


def layout(fps: int = FPS) -> ReplicaLayout:
    """The layout at `fps`: 30, or 50 for the AgileX subsets recorded at 50 fps."""

    def video(c: Camera) -> dict:
        return {"dtype": "video", "shape": [c.height, c.width, 3], "names": ["height", "width", "channels"]}

    sim = [f"{s}_eef_{k}_{a}" for s in SIDES for k in ("pos", "ori") for a in "xyz"]
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    feats = {
        **{c.key: video(c) for c in CAMERAS},
        "observation.state": {"dtype": "float32", "shape": [26], "names": names()},
        "action": {"dtype": "float32", "shape": [26], "names": names()},
        "timestamp": scalar("float32"),
        "frame_index": scalar("int64"),
        "episode_index": scalar("int64"),
        "index": scalar("int64"),
        "task_index": scalar("int64"),
        "subtask_annotation": {"names": None, "dtype": "int32", "shape": [5]},
        "scene_annotation": {"names": None, "dtype": "int32", "shape": [1]},
        "eef_sim_pose_state": {"names": sim, "dtype": "float32", "shape": [12]},
        "eef_sim_pose_action": {"names": sim, "dtype": "float32", "shape": [12]},
    }
    for kind, dtype in (("eef_direction", "int32"), ("eef_velocity", "int32"), ("eef_acc_mag", "int32")):
        for role in ("state", "action"):
            feats[f"{kind}_{role}"] = {
                "names": [f"left_{kind}", f"right_{kind}"],
                "dtype": dtype,
                "shape": [2],
            }
    for kind, dtype in (("gripper_open_scale", "float32"), ("gripper_mode", "int32")):
        for role in ("state", "action"):
            feats[f"{kind}_{role}"] = {
                "names": [f"left_{kind}", f"right_{kind}"],
                "dtype": dtype,
                "shape": [2],
            }
    feats["gripper_activity_state"] = {
        "names": ["left_gripper_activity", "right_gripper_activity"],
        "dtype": "int32",
        "shape": [2],
    }
    return ReplicaLayout(robot_type="Split_aloha", fps=fps, features=feats, cameras=CAMERAS)


def _euler_xyz(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(poses[:, :3, :3]).as_euler("xyz")  # scipy: lower case = extrinsic


def episode(
    e: int, seed: int, duration_s: float, episodes: int, fps: int = FPS
) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * fps))
    t = np.arange(n + 1) / float(fps)  # fps may be a Fraction (30000/1001)
    rng = np.random.default_rng([seed, e, 26])
    frac = motion.gripper_open_fraction(t)
    blocks, sim, truth = [], [], {}
    for side in SIDES:
        q = motion.joint_motion(path, JOINTS, t, rng)
        flange = motion.fk(path, JOINTS, q, FLANGE)  # in the arm's base
        pose = np.c_[flange[:, :3, 3], _euler_xyz(flange)]
        blocks.append(np.c_[q, frac, pose])
        sim.append(pose)
        placed = motion.placed(flange[:n], ARM_BASES[side])
        truth[f"{side}.joints"] = q[:n].tolist()
        truth[f"{side}.gripper"] = frac[:n].tolist()
        truth[f"{side}.eef_pos"] = placed[:, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(placed).tolist()
        truth[f"action:{side}.joints"] = q[1:].tolist()
    full, sims = np.concatenate(blocks, axis=1), np.concatenate(sim, axis=1)
    s, a = slice(0, n), slice(1, n + 1)
    ints = lambda k: rng.integers(0, 3, (n, k)).astype(np.int32)  # noqa: E731 - auto annotations
    cols = {
        "observation.state": full[s],
        "action": full[a],
        "subtask_annotation": ints(5),
        "scene_annotation": ints(1),
        "eef_sim_pose_state": sims[s],
        "eef_sim_pose_action": sims[a],
        "gripper_open_scale_state": np.c_[frac[s], frac[s]],
        "gripper_open_scale_action": np.c_[frac[a], frac[a]],
        "gripper_activity_state": ints(2),
    }
    for kind in ("eef_direction", "eef_velocity", "eef_acc_mag", "gripper_mode"):
        for role in ("state", "action"):
            cols[f"{kind}_{role}"] = ints(2)
    task = TASKS[e % len(TASKS)]
    quirks = ["suffixed_names", "gripper_open_0_1", "vendor_sdk_euler_pose", "annotation_features"]
    return ReplicaEpisode(cols, task), {
        "state": truth,
        "quirks": quirks + ["views_of_two_sizes"],
        "task": task,
    }
