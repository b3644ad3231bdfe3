"""BEHAVIOR-1K 2025 challenge demos (HF `behavior-1k/2025-challenge-demos`), as ../shared/CORPUS-SOURCES.md
§3a and its info.json (../shared/corpus-schemas/behavior-1k/2025-challenge-demos.info.json) lay it out.

Layout [D]: LeRobot v2.1 customised: robot_type `R1Pro`, 30 fps, `chunks_size` 10000 and
`data/task-{episode_chunk:04d}/episode_{episode_index:08d}.parquet` (the chunk is the task: episode
`task * 10000 + k`), `videos/task-{episode_chunk:04d}/{video_key}/...mp4` in **libx265**; `observation.state`
float32[256] and `action` float32[23] without names; `observation.cam_rel_poses` [21]; features list
`timestamp` (float64), `episode_index` and `index` but **no `frame_index` nor `task_index`**. The replica's
cameras are a quarter of 720² / 480², rgb only.

256-value state [D, StanfordVL/BEHAVIOR-1K@031729c4 eval_utils.py PROPRIOCEPTION_INDICES["R1Pro"]]:
`joint_qpos` 0:28 (+ sin 28:56, cos 56:84), `joint_qvel` 84:112, `joint_qeffort` 112:140 (invalid: a replay
artifact), robot pose and velocities 140:158, `arm_left_qpos` 158:165 (+ sin, cos), `arm_left_qvel`
179:186, `eef_left_pos` 186:189, `eef_left_quat` 189:193, `gripper_left_qpos` 193:195 (+ qvel), the right
arm the same at 197:236, `trunk_qpos` 236:240, `trunk_qvel` 240:244, `base_qpos` 244:247 (+ sin, cos),
`base_qvel` 253:256. The action is 2026's (base, torso, arms, grippers).

Quirks reproduced:
- `chunk_is_task`, `no_frame_index_task_index`, `libx265`: as above (the task text from episodes.jsonl).
- `state_by_index_256`, `effort_invalid` (random here: not read), `eef_in_root_xyzw` as in 2026.
- `state_258_variant`: an older copy with `grasp_left`/`grasp_right` (1 each) after 193 shifts everything
  after it [C]: `write_258` writes it, and the 256 contract reading it fails the joint checks.
Not reproduced: depth (yuv420p16le) and instance-id videos, `observation.task_info`, the per-episode
`meta/episodes/task-*/episode_*.json` and `annotations/`.

Motion: 2026's (behavior.py): r1pro.urdf trunk, two 7-DoF arms, one finger; the base drives a slow arc.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import behavior, lerobot_tree, motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = behavior.URDF
TASK_ID = 1
CAMERAS = [
    Camera("observation.images.rgb.head", 180, 180, "primary"),
    Camera("observation.images.rgb.left_wrist", 120, 120, "wrist_left"),
    Camera("observation.images.rgb.right_wrist", 120, 120, "wrist_right"),
]
TASK = "picking up trash"


def layout(width: int = 256) -> ReplicaLayout:
    def video(c: Camera) -> dict:
        return {"dtype": "video", "shape": [c.height, c.width, 3], "names": ["height", "width", "rgb"]}

    vec = lambda n: {"dtype": "float32", "shape": [n], "names": None}  # noqa: E731
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="R1Pro",
        fps=FPS,
        features={
            **{c.key: video(c) for c in CAMERAS},
            "action": vec(23),
            "timestamp": scalar("float64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "observation.cam_rel_poses": vec(21),
            "observation.state": vec(width),
        },
        cameras=CAMERAS,
        codec="hevc",
        data_path="data/task-{episode_chunk:04d}/episode_{episode_index:08d}.parquet",
        video_path="videos/task-{episode_chunk:04d}/{video_key}/episode_{episode_index:08d}.mp4",
        own=("timestamp", "episode_index", "index"),
        first_episode=TASK_ID * 10000,
        chunks_size=10000,
        info_extra={
            "metainfo_path": "meta/episodes/task-{episode_chunk:04d}/episode_{episode_index:08d}.json",
            "annotation_path": "annotations/task-{episode_chunk:04d}/episode_{episode_index:08d}.json",
        },
    )


def _with_sin_cos(q: np.ndarray) -> list[np.ndarray]:
    return [q, np.sin(q), np.cos(q)]


def episode(
    e: int, seed: int, duration_s: float, episodes: int, width: int = 256
) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 2025])
    trunk = motion.joint_motion(path, behavior.TRUNK, t, rng)
    trunk = trunk.mean(0) + 0.3 * (trunk - trunk.mean(0))
    frac = motion.gripper_open_fraction(t)
    vel = lambda x: np.gradient(x, 1 / FPS, axis=0)  # noqa: E731
    twist = behavior.base_twist(t, rng)
    s, a = slice(0, n), slice(1, n + 1)
    arms, truth = {}, {"body.torso": trunk[s].tolist(), "body.base_vel": twist[s].tolist()}
    for side in ("left", "right"):
        q = motion.joint_motion(path, behavior.ARM[side], t, rng)
        eef = motion.fk(path, behavior.TRUNK + behavior.ARM[side], np.c_[trunk, q], behavior.EEF[side])
        arms[side] = (q, eef, np.c_[frac, frac] * behavior.FINGER_OPEN)
        truth[f"{side}.joints"] = q[s].tolist()
        truth[f"{side}.gripper"] = frac[s].tolist()
        truth[f"{side}.eef_pos"] = eef[s, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(eef[s]).tolist()
        truth[f"action:{side}.joints"] = q[a].tolist()
    fingers = np.c_[arms["left"][2], arms["right"][2]]
    joints = np.c_[trunk, arms["left"][0], arms["right"][0], fingers, np.zeros((n + 1, 6))][s]  # 28 [I] order
    yaw = np.cumsum(twist[:, 2]) / FPS
    state = [
        *_with_sin_cos(joints),
        vel(np.c_[trunk, arms["left"][0], arms["right"][0], fingers, np.zeros((n + 1, 6))])[s],
    ]
    state += [rng.normal(0, 5, (n, 28))]  # joint_qeffort: invalid in the release
    state += [
        np.zeros((n, 3)),
        np.cos(np.zeros((n, 3))),
        np.zeros((n, 3)),
        yaw[s, None],
        np.cos(yaw[s, None]),
    ]
    state += [np.sin(yaw[s, None]), twist[s], np.zeros((n, 3))]  # robot pos .. ang_vel: 140:158
    for side in ("left", "right"):
        q, eef, fing = arms[side]
        state += [*_with_sin_cos(q[s]), vel(q)[s], eef[s, :3, 3], behavior.xyzw(eef[s])]
        if width == 258:
            state += [frac[s, None]]  # grasp_{side}: the older copy's extra value
        state += [fing[s], vel(fing)[s]]
    state += [trunk[s], vel(trunk)[s], np.zeros((n, 3)), np.zeros((n, 3)), np.ones((n, 3)), twist[s]]
    full = np.concatenate(state, axis=1)
    assert full.shape[1] == width, full.shape
    action = np.c_[twist[a] / behavior.BASE_SCALE, trunk[a]]
    for side in ("left", "right"):
        action = np.c_[action, arms[side][0][a], 2 * frac[a] - 1]
    cols = {
        "action": action,
        "observation.cam_rel_poses": np.tile(np.r_[[0.1, 0.0, 1.2, 0, 0, 0, 1]], (n, 3)),
        "observation.state": full,
    }
    quirks = ["chunk_is_task", "no_frame_index_task_index", "libx265", "state_by_index_256", "effort_invalid"]
    quirks += ["eef_in_root_xyzw"] + (["state_258_variant"] if width == 258 else [])
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}


def write_258(root, episodes: int = 2, seed: int = 0, duration_s: float = 6.0) -> None:
    """The older 258-value copy (grasp_left and grasp_right after each arm's quaternion), for the test that
    reads it with the 256 contract."""
    made = [episode(e, seed, duration_s, episodes, width=258)[0] for e in range(episodes)]
    lerobot_tree.write_v21(root, layout(258), made)
