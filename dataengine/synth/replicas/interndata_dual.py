"""InternData-A1's simulated dual-arm subsets (HF `InternRobotics/InternData-A1`,
`sim/<suite>/{genie1,lift2,split_aloha}/<task>`), as ../shared/CORPUS-SOURCES.md §6 describes them.

Layout [D, HF card; shapes C]: LeRobot v2.1, one dataset per robot and task, 30 fps, split keys per arm:
`states.{left,right}_joint.position` (7 for genie1, 6 for lift2 and split_aloha),
`states.{left,right}_gripper.position` [1], `states.{left,right}_tcp_to_robot_pose` [7] = xyz + quaternion;
`actions.*` mirrors every `states.*` key; cameras `images.rgb.{head, hand_left, hand_right}`. The card gives
no per-value names and no image size: the replica writes none and 224 x 224 [I].

Quirks reproduced:
- `quat_wxyz`: the TCP pose's quaternion is w, x, y, z [I: the generator writes the identity as
  [1, 0, 0, 0]]. The shipped contracts read it so, and the FK check (t1_fk_disagreement) holds them to it.
- `gripper_per_robot`: one key, three encodings: genie1 about 0.4 = closed .. 1.0 = open; split_aloha (Piper)
  0 .. 0.10 m; lift2 (ARX R5A) 0 .. 0.088 m [C: InternDataEngine code and data stats]. A contract copied
  from another robot's reads the wrong range (t1_gripper_range).
- `actions_mirror_states`: the actions hold the TCP pose too; the contracts read the joint targets.

Not documented, and so [I] here and in the contracts: the TCP is the gripper's centre link where the URDF has
one (genie1: `gripper_*_center_link`, 0.143 m past the flange; lift2: ARX5 X5's `eef_link`, 0.145 m), the
Piper's flange (`link6`) otherwise; "robot" in `tcp_to_robot_pose` is genie1's `base_link` with its two body
joints at 0, and each arm's own base for the two-arm rigs, whose bases stand at y = +-0.3 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
SIDES = ("left", "right")
CAMERAS = [
    Camera("images.rgb.head", 224, 224, "primary"),
    Camera("images.rgb.hand_left", 224, 224, "wrist_left"),
    Camera("images.rgb.hand_right", 224, 224, "wrist_right"),
]
TASK = "hand over the cup from the left hand to the right"


@dataclass(frozen=True)
class Robot:
    robot_type: str
    urdf: str
    joints: dict[str, list[str]]  # side -> URDF joint names, in the data's order
    tcp_link: dict[str, str]  # side -> the link whose pose `tcp_to_robot_pose` records [I]
    arm_bases: dict[str, tuple[float, float, float]] | None  # one URDF per arm: where each base stands [I]
    grip_closed: float
    grip_open: float


ROBOTS = {
    "genie1": Robot(
        "genie1",
        "agibot_g1/G1_omnipicker.urdf",
        {s: [f"idx{k}{j}_arm_{s[0]}_joint{j}" for j in range(1, 8)] for s, k in (("left", 2), ("right", 6))},
        {s: f"gripper_{s[0]}_center_link" for s in SIDES},
        None,
        0.4,
        1.0,
    ),
    "lift2": Robot(
        "lift2",
        "arx5/X5.urdf",
        {s: [f"joint{j}" for j in range(1, 7)] for s in SIDES},
        {s: "eef_link" for s in SIDES},
        {"left": (0.0, 0.3, 0.0), "right": (0.0, -0.3, 0.0)},
        0.0,
        0.088,
    ),
    "split_aloha": Robot(
        "split_aloha",
        "piper/piper_description.urdf",
        {s: [f"joint{j}" for j in range(1, 7)] for s in SIDES},
        {s: "link6" for s in SIDES},
        {"left": (0.0, 0.3, 0.0), "right": (0.0, -0.3, 0.0)},
        0.0,
        0.10,
    ),
}


def layout_of(robot: str):
    r = ROBOTS[robot]

    def layout() -> ReplicaLayout:
        vec = lambda n: {"dtype": "float32", "shape": [n], "names": None}  # noqa: E731
        video = {"dtype": "video", "shape": [224, 224, 3], "names": ["height", "width", "channels"]}
        scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
        n = len(r.joints["left"])
        feats = {}
        for kind in ("states", "actions"):
            for s in SIDES:
                feats[f"{kind}.{s}_joint.position"] = vec(n)
                feats[f"{kind}.{s}_gripper.position"] = vec(1)
                feats[f"{kind}.{s}_tcp_to_robot_pose"] = vec(7)
        feats.update({c.key: video for c in CAMERAS})
        feats["timestamp"] = scalar("float32")
        for k in ("frame_index", "episode_index", "index", "task_index"):
            feats[k] = scalar("int64")
        return ReplicaLayout(robot_type=r.robot_type, fps=FPS, features=feats, cameras=CAMERAS)

    return layout


def _pose_wxyz(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(poses[:, :3, :3]).as_quat()
    return np.c_[poses[:, :3, 3], xyzw[:, 3], xyzw[:, :3]]


def episode_of(robot: str):
    r = ROBOTS[robot]

    def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
        path = motion.urdf(r.urdf)
        n = int(round(duration_s * FPS))
        t = np.arange(n + 1) / FPS
        rng = np.random.default_rng([seed, e, 6, len(robot)])
        frac = motion.gripper_open_fraction(t)
        grip = r.grip_closed + frac * (r.grip_open - r.grip_closed)
        cols, truth = {}, {}
        s, a = slice(0, n), slice(1, n + 1)  # the targets lead the state by one frame
        for side in SIDES:
            q = motion.joint_motion(path, r.joints[side], t, rng)
            tcp = motion.fk(path, r.joints[side], q, r.tcp_link[side])  # in the URDF's root
            canon = motion.placed(tcp, r.arm_bases[side]) if r.arm_bases else tcp
            for kind, rows in (("states", s), ("actions", a)):
                cols[f"{kind}.{side}_joint.position"] = q[rows]
                cols[f"{kind}.{side}_gripper.position"] = grip[rows, None]
                cols[f"{kind}.{side}_tcp_to_robot_pose"] = _pose_wxyz(tcp[rows])
            truth[f"{side}.joints"] = q[s].tolist()
            truth[f"{side}.gripper"] = frac[s].tolist()
            truth[f"{side}.eef_pos"] = canon[s, :3, 3].tolist()
            truth[f"{side}.eef_rot6d"] = motion.rot6d(canon[s]).tolist()
            truth[f"action:{side}.joints"] = q[a].tolist()
        quirks = ["quat_wxyz", "gripper_per_robot", "actions_mirror_states"]
        return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK}

    return episode
