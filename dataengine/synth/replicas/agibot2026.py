"""AgiBot World 2026 (HF `agibot-world/AgiBotWorld2026`, AgiBot G2), as ../shared/CORPUS-SOURCES.md §10
describes it: every `<start>_<end>.tar.gz` shard of a task is a complete LeRobot v2.1 dataset, here
unpacked as `source/task_1001/<start>_<end>/`.

Layout [D, HF card; C, third-party readers of the per-archive info.json]: robot_type `g2a`, 30 fps,
per-episode parquet; `observation.state` float32[159] and `action` float32[40] with no per-value `names`
but `field_descriptions: {block: {description, dimensions, indices}}`; cameras `observation.images.top_head`
(400 x 640) and `observation.images.hand_{left,right}` (1056 x 1280), AV1. The replica's cameras are an
eighth of the published sizes.

Quirks reproduced:
- `index_map_per_archive`: the second shard lays its state out in another order (joint positions at
  16:30, not 30:44), at the same width, so a contract that reads fixed indices reads velocities as
  positions there, silently but for t1_joint_velocity; the shipped contract reads each archive's map.
- `camera_size_per_archive`: the second shard's hand cameras are twice the size ("2x resolution in some
  shards", [C]); the shipped contract scales every view to the published size (`cameras[].size`), and
  one without it is refused at plan.
- `gripper_negative_closing`: 0 = open .. -0.91 = closed, in the state and the action [C].
- `arm_pose_in_moving_waist_frame`: `end/arm_*` is the flange in `arm_base_link`, which moves with the
  5-joint waist; the shipped contract reads `end/position`/`end/orientation` (the robot base) instead.
- `differential_base_command`: `robot/velocity` is (x_vel, yaw_vel) only.
Not reproduced: the fisheye and depth cameras, `instruction_segments` and the other info.json extras,
the float32 timestamps' microsecond quantisation (the reader snaps timestamps to frames anyway).

Motion: the G2's URDF (AgibotTech/genie_sim) is not among ../shared/data/urdf, so the poses are generated
as poses, the joints as joints: they are each other's truth but not related by FK (no FK check here).
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import lerobot_tree, motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = None  # not in ../shared/data/urdf: see the module's docstring
GRIPPER_CLOSED = -0.91
CAMERAS = [
    Camera("observation.images.top_head", 80, 50, "primary"),
    Camera("observation.images.hand_left", 160, 132, "wrist_left"),
    Camera("observation.images.hand_right", 160, 132, "wrist_right"),
]
EXTRINSICS = [
    f"extrinsic_end_T_{c}_aligned/{part}"
    for c in ("hand_left_rgbd", "hand_right_rgbd", "head_left_fisheye", "head_right_fisheye")
    + ("head_front_rgbd", "head_back_fisheye")
    for part in ("rotation_matrix", "translation_vector")
]
_BLOCK_DIMS = {
    "state/left_effector/position": 1,
    "state/right_effector/position": 1,
    "state/end/position": 6,
    "state/end/orientation": 8,
    "state/end/arm_orientation": 8,
    "state/end/arm_position": 6,
    "state/joint/position": 14,
    "state/joint/effort": 14,
    "state/joint/velocity": 14,
    "state/head/position": 3,
    "state/waist/position": 5,
    "state/robot/position": 3,
    "state/robot/orientation": 4,
    "state/end/wrench": 0,
    "state/end/velocity": 0,
    "state/ee_force": 0,
    **{k: 9 if k.endswith("matrix") else 3 for k in EXTRINSICS},
}
# the published example's order (159 values), and a second shard's: joints before the arm-frame poses
STATE_ORDERS = [
    list(_BLOCK_DIMS),
    [
        *list(_BLOCK_DIMS)[:4],
        "state/joint/position",
        "state/joint/velocity",
        "state/joint/effort",
        "state/head/position",
        "state/waist/position",
        "state/end/arm_orientation",
        "state/end/arm_position",
        *list(_BLOCK_DIMS)[11:],
    ],
]
ACTION_DIMS = {
    "action/left_effector/position": 1,
    "action/right_effector/position": 1,
    "action/end/position": 6,
    "action/end/orientation": 8,
    "action/joint/position": 14,
    "action/head/position": 3,
    "action/waist/position": 5,
    "action/robot/velocity": 2,
}
TASKS = ["Restock the shelf with the bottles", "Put the snacks into the basket"]


def _described(order: list[str], dims: dict[str, int]) -> tuple[dict, int]:
    out, at = {}, 0
    for block in order:
        d = dims[block]
        out[block] = {
            "description": block.replace("/", " "),
            "dimensions": d,
            "indices": list(range(at, at + d)),
        }
        at += d
    return out, at


def layout(archive: int = 0) -> ReplicaLayout:
    def video(c: Camera) -> dict:
        return {"dtype": "video", "shape": [c.height, c.width, 3], "names": ["height", "width", "channels"]}

    state, n_state = _described(STATE_ORDERS[archive], _BLOCK_DIMS)
    action, n_action = _described(list(ACTION_DIMS), ACTION_DIMS)
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    cams = _cameras(archive)
    return ReplicaLayout(
        robot_type="g2a",
        fps=FPS,
        features={
            "observation.state": {
                "dtype": "float32",
                "shape": [n_state],
                "names": None,
                "field_descriptions": state,
            },
            "action": {"dtype": "float32", "shape": [n_action], "names": None, "field_descriptions": action},
            **{c.key: video(c) for c in cams},
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=cams,
    )


def _cameras(archive: int) -> list[Camera]:
    """The second shard's hand cameras at twice the size."""
    if archive == 0:
        return CAMERAS
    return [CAMERAS[0]] + [Camera(c.key, 2 * c.width, 2 * c.height, c.view) for c in CAMERAS[1:]]


def _smooth(t: np.ndarray, rng: np.random.Generator, k: int, amp: float) -> np.ndarray:
    f = rng.uniform(0.05, 0.2, k)
    return amp * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 2 * np.pi, k)) + rng.uniform(-0.3, 0.3, k)


def _poses(t: np.ndarray, rng: np.random.Generator, side: str) -> np.ndarray:
    """(T, 4, 4) a flange moving through a box in front of the robot, tilting slowly."""
    from scipy.spatial.transform import Rotation

    y = 0.25 if side == "left" else -0.25
    p = np.c_[0.5 + 0.08 * np.sin(t * 0.9), y + 0.06 * np.sin(t * 1.3), 0.95 + 0.05 * np.cos(t * 0.7)]
    tilt = np.c_[0.3 * np.sin(t * 0.5 + rng.uniform(0, 6)), 0.2 * np.cos(t * 0.6), 0.25 * np.sin(t * 0.4)]
    rot = Rotation.from_euler("y", 90, degrees=True) * Rotation.from_rotvec(tilt)
    out = np.tile(np.eye(4), (len(t), 1, 1))
    out[:, :3, :3], out[:, :3, 3] = rot.as_matrix(), p
    return out


def _xyzw(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(poses[:, :3, :3]).as_quat()  # scipy's order is x, y, z, w


def _base(t: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2) the (x_vel, yaw_vel) command of a slow drive, and (T, 3) the odometry it integrates to."""
    cmd = np.c_[rng.uniform(0.05, 0.2) * np.sin(np.pi * t / t[-1]), 0.15 * np.sin(2 * np.pi * t / t[-1])]
    yaw = np.cumsum(cmd[:, 1]) / FPS
    xy = np.cumsum(cmd[:, :1] * np.c_[np.cos(yaw), np.sin(yaw)], axis=0) / FPS
    return cmd, np.c_[xy, yaw]


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    from scipy.spatial.transform import Rotation

    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 2026, 2])
    vel = lambda x: np.gradient(x, 1 / FPS, axis=0)  # noqa: E731
    q, head, waist = _smooth(t, rng, 14, 0.5), _smooth(t, rng, 3, 0.2), _smooth(t, rng, 5, 0.1)
    grip = GRIPPER_CLOSED * (1 - motion.gripper_open_fraction(t))
    poses = {s: _poses(t, rng, s) for s in ("left", "right")}
    arm_base = np.c_[np.zeros(n + 1), np.zeros(n + 1), 0.6 + 0.1 * waist[:, 1]]  # moves with the waist
    cmd, odom = _base(t, rng)
    s, a = slice(0, n), slice(1, n + 1)
    blocks = {
        "state/left_effector/position": grip[s, None],
        "state/right_effector/position": grip[s, None],
        "state/end/position": np.c_[poses["left"][s, :3, 3], poses["right"][s, :3, 3]],
        "state/end/orientation": np.c_[_xyzw(poses["left"][s]), _xyzw(poses["right"][s])],
        "state/end/arm_orientation": np.c_[_xyzw(poses["left"][s]), _xyzw(poses["right"][s])],
        "state/end/arm_position": np.c_[poses["left"][s, :3, 3], poses["right"][s, :3, 3]]
        - np.tile(arm_base[s], 2),
        "state/joint/position": q[s],
        "state/joint/effort": rng.normal(0, 2.0, (n, 14)),
        "state/joint/velocity": vel(q)[s],
        "state/head/position": head[s],
        "state/waist/position": waist[s],
        "state/robot/position": np.c_[odom[s, :2], np.zeros(n)],
        "state/robot/orientation": Rotation.from_euler("z", odom[s, 2:3]).as_quat(),
        **{
            k: np.tile(np.eye(3).ravel() if k.endswith("matrix") else [0.05, 0.0, 0.1], (n, 1))
            for k in EXTRINSICS
        },
        "action/left_effector/position": grip[a, None],
        "action/right_effector/position": grip[a, None],
        "action/end/position": np.c_[poses["left"][a, :3, 3], poses["right"][a, :3, 3]],
        "action/end/orientation": np.c_[_xyzw(poses["left"][a]), _xyzw(poses["right"][a])],
        "action/joint/position": q[a],
        "action/head/position": head[a],
        "action/waist/position": waist[a],
        "action/robot/velocity": cmd[a],
    }
    truth = {
        "body.head": head[s].tolist(),
        "action:body.base_vel": np.c_[cmd[a, :1], np.zeros(n), cmd[a, 1:]].tolist(),
    }
    for side, cols in (("left", slice(0, 7)), ("right", slice(7, 14))):
        truth[f"{side}.joints"] = q[s, cols].tolist()
        truth[f"{side}.gripper"] = motion.gripper_open_fraction(t)[s].tolist()
        truth[f"{side}.eef_pos"] = poses[side][s, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(poses[side][s]).tolist()
        truth[f"action:{side}.joints"] = q[a, cols].tolist()
    task = TASKS[e % len(TASKS)]
    quirks = ["index_map_per_archive", "gripper_negative_closing", "arm_pose_in_moving_waist_frame"]
    quirks += ["differential_base_command"]
    if e >= (episodes + 1) // 2:
        quirks += ["camera_size_per_archive"]
    return ReplicaEpisode(blocks, task), {"state": truth, "quirks": quirks, "task": task}


def _assembled(ep: ReplicaEpisode, lay: ReplicaLayout) -> ReplicaEpisode:
    """The episode's blocks laid out as this archive's `field_descriptions` say."""
    cols = {}
    for key in ("observation.state", "action"):
        blocks = lay.features[key]["field_descriptions"]
        out = np.zeros((ep.frames, lay.features[key]["shape"][0]))
        for name, d in blocks.items():
            if d["dimensions"]:
                out[:, d["indices"]] = ep.columns[name]
        cols[key] = out
    return ReplicaEpisode(cols, ep.task)


def archive_name(k: int, episodes: int) -> str:
    half = (episodes + 1) // 2
    a, b = (0, half - 1) if k == 0 else (half, episodes - 1)
    return f"task_1001/{a}_{b}"


def write_archives(root, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list:
    """Two shards of one task, the first half of the episodes in the first: each a v2.1 dataset with its
    own index map and camera sizes (`lay` is the first's; the second's is `layout(1)`)."""
    half = (len(episodes) + 1) // 2
    files = []
    for k, eps in enumerate((episodes[:half], episodes[half:])):
        if not eps:
            continue
        shard = layout(k)
        files += lerobot_tree.write_v21(
            root / archive_name(k, len(episodes)), shard, [_assembled(e, shard) for e in eps]
        )
    return files


def adapt_contract(doc: dict) -> str:
    """The shipped size is the published hand cameras' (1280 x 1056) and head's; the replica's are an eighth."""
    for cam in doc["cameras"]:
        c = next(x for x in CAMERAS if x.key == cam["stream"])
        cam["size"] = {"width": c.width, "height": c.height}
    doc["source"]["files"] = ["source/task_*/*_*"]
    return "the cameras' sizes scaled to the replica's (an eighth), its two shards as the sources"
