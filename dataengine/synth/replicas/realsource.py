"""RealSource World (HF `RealSourceData/RealSource-World`, RealSource RS-02), as ../shared/CORPUS-SOURCES.md
§7 describes it: per-task folders, each a LeRobot v2.1 dataset [I from the layout], 30 fps, head and two
hand cameras at 720 x 1280, AV1 [C]. The replica's cameras are an eighth of that.

Vectors [C, a third-party converter; consistent with the card's 57-D and 17-D]:
- `action` [17]: `LeftLeaderArm_Joint1..7.pos, LeftGripper.pos, RightLeaderArm_Joint1..7.pos,
  RightGripper.pos, Lift.command` (the leader arm's joint readings; the lift 1 = up, 0 = hold, -1 = down);
- `observation.state` [57]: the follower arms' joints and grippers (16), `Lift.position`, the wrist forces
  (12), the joint velocities (14), `LeftEnd_{X,Y,Z,Qw,Qx,Qy,Qz}` and `RightEnd_...` (14).

Quirks reproduced:
- `state_width_per_copy`: another copy declares a 71-D state with the same first 17 entries [C]; the
  second task folder here has 14 more values after the forces (named `LeftJoint_Cur1..7`,
  `RightJoint_Cur1..7` here [I]: their real names are not published), so everything after them moves by 14.
  The shipped contract reads by name; positions taken from the 57-D copy fail on the 71-D one.
- `quat_wxyz`: the end poses' quaternion is w, x, y, z [C, names].
- `joints_in_degrees`: joints in degrees and velocities in deg/s, as the RealMan SDK reports by default
  [D for the SDK; I for this dataset].
- `leader_arm_action`: the action is the leader arm's joints (here the follower's next frame, exactly).
- `lift_command_discrete`: `Lift.command` is -1/0/1, not a target: not read.
Assumed [I], and the contract says so: the end pose is the flange (`Link7` of the RealMan RM75, standing in
for the RS-02's arm, which has no public URDF) in its arm's base, in metres; the arm bases stand at
y = +-0.3 m on the lift's carriage; the grippers run 0 = closed .. 1000 = open (the RealMan gripper's
position range); `Lift.position` is in mm.
Not reproduced: `meta/camera.json` (the calibration), the forces' real values (plausible noise here).
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import lerobot_tree, motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "realman/rm_75.urdf"
JOINTS = [f"joint{k}" for k in range(1, 8)]
FLANGE = "Link7"
ARM_BASES = {"left": (0.0, 0.3, 0.0), "right": (0.0, -0.3, 0.0)}  # [I] on the carriage
GRIP_OPEN = 1000.0  # [I]
SIDES = {"left": "Left", "right": "Right"}
CAMERAS = [
    Camera("observation.images.head", 160, 90, "primary"),
    Camera("observation.images.left_hand", 160, 90, "wrist_left"),
    Camera("observation.images.right_hand", 160, 90, "wrist_right"),
]
TASKS = ["Arrange_the_flowers", "Fold_the_towel"]


def _state_names(extra: bool) -> list[str]:
    names = []
    for s in SIDES.values():
        names += [f"{s}FollowerArm_Joint{k}.pos" for k in range(1, 8)] + [f"{s}Gripper.pos"]
    names.append("Lift.position")
    names += [f"{s}Force_{a}" for s in SIDES.values() for a in ("fx", "fy", "fz", "mx", "my", "mz")]
    if extra:  # the 71-D copy's 14 more values [I: names not published]
        names += [f"{s}Joint_Cur{k}" for s in SIDES.values() for k in range(1, 8)]
    names += [f"{s}Joint_Vel{k}" for s in SIDES.values() for k in range(1, 8)]
    names += [f"{s}End_{a}" for s in SIDES.values() for a in ("X", "Y", "Z", "Qw", "Qx", "Qy", "Qz")]
    return names


ACTION_NAMES = [
    *[f"LeftLeaderArm_Joint{k}.pos" for k in range(1, 8)],
    "LeftGripper.pos",
    *[f"RightLeaderArm_Joint{k}.pos" for k in range(1, 8)],
    "RightGripper.pos",
    "Lift.command",
]


def layout(task: int = 0) -> ReplicaLayout:
    video = {"dtype": "video", "shape": [90, 160, 3], "names": ["height", "width", "channels"]}
    state = _state_names(extra=task == 1)
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="RS-02",
        fps=FPS,
        features={
            "observation.state": {"dtype": "float32", "shape": [len(state)], "names": state},
            "action": {"dtype": "float32", "shape": [17], "names": ACTION_NAMES},
            **{c.key: video for c in CAMERAS},
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=CAMERAS,
    )


def _wxyz(poses: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return np.roll(Rotation.from_matrix(poses[:, :3, :3]).as_quat(), 1, axis=1)  # scipy's xyzw -> wxyz


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 57])
    grip = GRIP_OPEN * motion.gripper_open_fraction(t)
    lift_mm = 300 + 40 * np.sin(np.pi * t / t[-1])
    lift_cmd = np.sign(np.round(np.gradient(lift_mm, 1 / FPS) / 20))  # up, hold, down as the lift moves
    vals, truth = {}, {"body.lift": (lift_mm[:n, None] / 1000).tolist()}
    for side, s in SIDES.items():
        q = motion.joint_motion(path, JOINTS, t, rng)
        flange = motion.fk(path, JOINTS, q, FLANGE)  # in the arm's base
        deg, deg_s = np.degrees(q), np.degrees(np.gradient(q, 1 / FPS, axis=0))
        vals |= {f"{s}FollowerArm_Joint{k + 1}.pos": deg[:, k] for k in range(7)}
        vals |= {f"{s}LeaderArm_Joint{k + 1}.pos": deg[:, k] for k in range(7)}
        vals |= {f"{s}Joint_Vel{k + 1}": deg_s[:, k] for k in range(7)}
        vals |= {f"{s}Joint_Cur{k + 1}": rng.normal(0.5, 0.1, n + 1) for k in range(7)}
        vals |= {f"{s}Force_{a}": rng.normal(0, 1.0, n + 1) for a in ("fx", "fy", "fz", "mx", "my", "mz")}
        end = np.c_[flange[:, :3, 3], _wxyz(flange)]
        vals |= {f"{s}End_{a}": end[:, k] for k, a in enumerate(("X", "Y", "Z", "Qw", "Qx", "Qy", "Qz"))}
        vals[f"{s}Gripper.pos"] = grip
        placed = motion.placed(flange[:n], ARM_BASES[side])
        truth[f"{side}.joints"] = q[:n].tolist()
        truth[f"{side}.gripper"] = (grip[:n] / GRIP_OPEN).tolist()
        truth[f"{side}.eef_pos"] = placed[:, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(placed).tolist()
        truth[f"action:{side}.joints"] = q[1:].tolist()
    vals["Lift.position"], vals["Lift.command"] = lift_mm, lift_cmd
    task = TASKS[0] if e < (episodes + 1) // 2 else TASKS[1]
    quirks = ["quat_wxyz", "joints_in_degrees", "leader_arm_action", "lift_command_discrete"]
    quirks += ["state_width_per_copy"] if task == TASKS[1] else []
    return ReplicaEpisode({k: v for k, v in vals.items()}, task), {
        "state": truth,
        "quirks": quirks,
        "task": task,
    }


def _assembled(ep: ReplicaEpisode, lay: ReplicaLayout) -> ReplicaEpisode:
    """The named values in this copy's order: the state at its own width, the action after it."""
    n = ep.frames - 1
    cols = {
        "observation.state": np.stack(
            [ep.columns[k][:n] for k in lay.features["observation.state"]["names"]], 1
        ),
        "action": np.stack([ep.columns[k][1:] for k in ACTION_NAMES], 1),
    }
    return ReplicaEpisode(cols, ep.task)


def write_tasks(root, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list:
    """One v2.1 dataset per task folder, the first half of the episodes in the 57-D one, the rest in a
    71-D copy (`lay` is the first's; the second's is `layout(1)`)."""
    files = []
    for k, task in enumerate(TASKS):
        eps = [e for e in episodes if e.task == task]
        if eps:
            shard = layout(k)
            files += lerobot_tree.write_v21(root / task, shard, [_assembled(e, shard) for e in eps])
    return files


def adapt_contract(doc: dict) -> str:
    doc["source"]["files"] = ["source/*"]
    return "its two task folders as the sources"
