"""AgiBot World Beta (HF `agibot-world/AgiBotWorld-Beta`, AgiBot Genie-1, robot_type `a2d`), as
../shared/CORPUS-SOURCES.md §5 describes the release: webdataset tars that unpack to

- `proprio_stats/<task>/<episode>/proprio_stats.h5`: one episode per file, datasets at its root;
- `observations/<task>/<episode>/videos/<camera>.mp4` (AV1, 30 fps);
- `task_info/task_<task>.json`: a list of episode records with `episode_id`, `task_name` and
  `label_info.action_config` (start and end frame, action text, skill per sub-task).

HDF5 keys [D, HF card; shapes C]: `timestamp` int64 ns; `state/joint/position` [N, 14] (left arm 7, right 7);
`state/end/position` [N, 2, 3] and `state/end/orientation` [N, 2, 4] (the flange, xyzw, in the base with the
waist); `state/effector/position` [N, 2]; `state/head/position` [N, 2] (yaw, pitch); `state/waist/position`
[N, 2] (pitch rad, lift m); `state/robot/{position, orientation}`; and `action/*` alike, with
`action/effector/position` 0 = open .. 1 = closed [D] and `action/robot/velocity` [N, 2] (x, yaw rate).
Cameras here: `head_color`, `hand_left_color`, `hand_right_color` at an eighth of 640 x 480.

Quirks reproduced:
- `per_file_root_layout`, `sidecar_videos_and_language`: as above.
- `waist_pitch_then_lift`: the waist's two values are pitch, then lift: the URDF's `idx02_body_joint2`,
  then `idx01_body_joint1` (the other order in the URDF).
- `end_pose_z_offset`: the recorded flange sits about 0.3 m lower than FK of the URDF says [C, community
  EEF extraction notes, for the G1_120s model]: the replica records it 0.3 m below, and the shipped contract
  reads it in a frame 0.3 m above `base_link` (without it, t1_fk_disagreement).
- `gripper_state_direction_contested`: the state's effector runs 35 = closed .. 120 = open (InternData-A1's
  real `a2d` notes [C]; another analysis says the opposite); the action 0 = open .. 1 = closed [D].
  Read the other way, the state moves against its command (t1_gripper_direction).
- `odometry_all_zeros`: `state/robot/*` is all zeros [C]: not read.
- `action_len_gt_state_len`: the last episode's action arrays have more rows than its state (the "dirty
  tasks" 352, 354, ...): it is rejected naming the key and both counts.
Not reproduced: the fisheye and depth cameras, `parameters/`, the corrupted mp4s of tasks 380, 384, ... (a
sidecar video that does not open rejects its episode naming the file), the 12-D dexterous-hand effector.

Motion: G1_omnipicker.urdf (genie_sim): lift, waist pitch, head, both arms; the flange `arm_*_link7`.
"""

from __future__ import annotations

import json

import numpy as np

from dataengine.synth.replicas import lerobot_tree, motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "agibot_g1/G1_omnipicker.urdf"
TASK_ID = 390
FIRST_EPISODE = 648640
LIFT, PITCH = "idx01_body_joint1", "idx02_body_joint2"
HEAD = ["idx11_head_joint1", "idx12_head_joint2"]
ARM = {s: [f"idx{k}{j}_arm_{s[0]}_joint{j}" for j in range(1, 8)] for s, k in (("left", 2), ("right", 6))}
FLANGE = {s: f"arm_{s[0]}_link7" for s in ("left", "right")}
END_Z_OFFSET = 0.3  # m: the recorded flange is this much below FK [C]
GRIP_CLOSED, GRIP_OPEN = 35.0, 120.0  # state [C]
CAMERAS = [
    Camera("head_color", 80, 60, "primary"),
    Camera("hand_left_color", 80, 60, "wrist_left"),
    Camera("hand_right_color", 80, 60, "wrist_right"),
]
TASK = "Pickup items in the supermarket"
EXTRA_ACTION_ROWS = 5


def layout() -> ReplicaLayout:
    return ReplicaLayout(robot_type="a2d", fps=FPS, features={}, cameras=CAMERAS)


def _xyzw(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(poses[:, :3, :3]).as_quat()


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    extra = EXTRA_ACTION_ROWS if e == episodes - 1 and episodes > 1 else 0
    cols, truth = recorded(e, seed, duration_s, extra)
    quirks = ["per_file_root_layout", "sidecar_videos_and_language", "waist_pitch_then_lift"]
    quirks += ["end_pose_z_offset", "gripper_state_direction_contested", "odometry_all_zeros"]
    quirks += ["action_len_gt_state_len"] if extra else []
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}


def recorded(e: int, seed: int, duration_s: float, extra: int = 0) -> tuple[dict, dict]:
    """One episode of the a2d platform: its recorded arrays by the HDF5 keys (`extra` more action rows than
    state rows), and the canonical truth."""
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 390])
    body = motion.joint_motion(path, [LIFT, PITCH], t, rng)
    body = body.mean(0) + 0.2 * (body - body.mean(0))  # the waist carries both arms: it moves slowly
    head = motion.joint_motion(path, HEAD, t, rng)
    frac = motion.gripper_open_fraction(t)
    arms, ends, truth = {}, {}, {"body.lift": body[:n, :1].tolist(), "body.torso": body[:n, 1:].tolist()}
    for side in ("left", "right"):
        q = motion.joint_motion(path, ARM[side], t, rng)
        flange = motion.fk(path, [LIFT, PITCH, *ARM[side]], np.c_[body, q], FLANGE[side])  # in base_link
        arms[side], ends[side] = q, flange
        truth[f"{side}.joints"] = q[:n].tolist()
        truth[f"{side}.gripper"] = frac[:n].tolist()
        truth[f"{side}.eef_pos"] = flange[:n, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(flange[:n]).tolist()
        truth[f"action:{side}.joints"] = q[1:].tolist()
    truth["body.head"] = head[:n].tolist()
    recorded = {s: ends[s][:, :3, 3] - [0.0, 0.0, END_Z_OFFSET] for s in ends}
    cmd = np.c_[0.1 * np.sin(np.pi * t / t[-1]), 0.1 * np.sin(2 * np.pi * t / t[-1])]
    truth["action:body.base_vel"] = np.c_[cmd[1:, :1], np.zeros(n), cmd[1:, 1:]].tolist()
    grip_state = GRIP_CLOSED + (GRIP_OPEN - GRIP_CLOSED) * frac
    s, a = slice(0, n), slice(1, n + 1)
    a_rows = lambda x: np.concatenate([x[a], np.repeat(x[-1:], extra, axis=0)]) if extra else x[a]  # noqa: E731
    both = lambda f: np.stack([f("left"), f("right")], axis=1)  # noqa: E731 - [N, 2, ...] as released
    cols = {
        "timestamp": (1_726_000_000_000_000_000 + np.round(t[s] * 1e9)).astype(np.int64),
        "state/joint/position": np.c_[arms["left"][s], arms["right"][s]],
        "state/joint/current_value": rng.normal(0.0, 0.3, (n, 14)),
        "state/end/position": both(lambda d: recorded[d][s]),
        "state/end/orientation": both(lambda d: _xyzw(ends[d][s])),
        "state/effector/position": np.c_[grip_state[s], grip_state[s]],
        "state/head/position": head[s],
        "state/waist/position": body[s][:, ::-1],  # pitch, then lift
        "state/robot/position": np.zeros((n, 3)),
        "state/robot/orientation": np.zeros((n, 4)),
        "action/joint/position": a_rows(np.c_[arms["left"], arms["right"]]),
        "action/end/position": a_rows(both(lambda d: recorded[d])),
        "action/end/orientation": a_rows(both(lambda d: _xyzw(ends[d]))),
        "action/effector/position": a_rows(np.c_[1 - frac, 1 - frac]),  # 0 = open .. 1 = closed
        "action/head/position": a_rows(head),
        "action/waist/position": a_rows(body[:, ::-1]),
        "action/robot/velocity": a_rows(cmd),
    }
    return cols, truth


def episode_id(e: int) -> int:
    return FIRST_EPISODE + e


def write_release(root, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list:
    """The three unpacked trees: proprio_stats (HDF5), observations (videos), task_info (JSON)."""
    import h5py

    files, records = [], []
    for e, ep in enumerate(episodes):
        eid = episode_id(e)
        h5 = root / f"proprio_stats/{TASK_ID}/{eid}/proprio_stats.h5"
        h5.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(h5, "w") as f:
            for key, v in ep.columns.items():
                f.create_dataset(key, data=v if key == "timestamp" else np.asarray(v, dtype=np.float32))
        n = len(ep.columns["timestamp"])
        for cam in lay.cameras:
            video = root / f"observations/{TASK_ID}/{eid}/videos/{cam.key}.mp4"
            lerobot_tree.encode(video, [n], cam, lay.fps)
            files.append(video)
        third = n // 3
        records.append(
            {
                "episode_id": eid,
                "task_id": TASK_ID,
                "task_name": ep.task,
                "init_scene_text": "The robot stands in front of a supermarket shelf.",
                "label_info": {
                    "action_config": [
                        {
                            "start_frame": 0,
                            "end_frame": third,
                            "action_text": "Reach the item",
                            "skill": "Reach",
                        },
                        {
                            "start_frame": third,
                            "end_frame": n,
                            "action_text": "Pick the item",
                            "skill": "Pick",
                        },
                    ]
                },
            }
        )
        files.append(h5)
    info = root / f"task_info/task_{TASK_ID}.json"
    info.parent.mkdir(parents=True, exist_ok=True)
    info.write_text(json.dumps(records, indent=4) + "\n")
    return [*files, info]


def adapt_contract(doc: dict) -> str:
    doc["source"]["files"] = ["source/proprio_stats/*/*/proprio_stats.h5"]
    return "its unpacked proprio_stats tree as the sources"
