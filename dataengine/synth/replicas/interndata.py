"""InternData-A1's simulated Franka subsets (HF `InternRobotics/InternData-A1`, `sim/.../franka/<task>`), as
../shared/CORPUS-SOURCES.md §6 describes them.

Layout [D, HF card]: LeRobot v2.1, one dataset per robot and task, 30 fps; `states.joint.position` [7],
`states.gripper.position` [1], `actions.*` the same; cameras `images.rgb.head` and `images.rgb.hand`. The
card gives no per-value names and no image size: the replica writes none and 224 x 224 [I].

Quirk reproduced, `gripper_units_per_episode`: the gripper key holds metres (finger qpos x 2, 0 = closed
.. 0.08 = open) in some episodes and a normalised 0..1 in others [C: InternDataEngine code and data stats].
Here episodes 0 and 2 are in metres, 1 in 0..1, and 3 in 0..1 while barely opening (0 .. 0.03): values
that fit both encodings and span little of either, which no reading can tell apart.

Motion: a Panda (panda.urdf), joints smooth inside their limits; the targets lead the state by one frame.
"""

from __future__ import annotations

import numpy as np

from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = "panda/urdf/panda.urdf"
JOINTS = [f"panda_joint{k}" for k in range(1, 8)]
FLANGE = "panda_link8"
METRES_OPEN = 0.08
CAMERAS = [Camera("images.rgb.head", 224, 224, "primary"), Camera("images.rgb.hand", 224, 224, "wrist_right")]
TASK = "pick up the red block and place it in the bowl"


def layout() -> ReplicaLayout:
    vec = lambda n: {"dtype": "float32", "shape": [n], "names": None}  # noqa: E731
    video = {"dtype": "video", "shape": [224, 224, 3], "names": ["height", "width", "channels"]}
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="franka",
        fps=FPS,
        features={
            "states.joint.position": vec(7),
            "states.gripper.position": vec(1),
            "actions.joint.position": vec(7),
            "actions.gripper.position": vec(1),
            **{c.key: video for c in CAMERAS},
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=CAMERAS,
    )


def _encoding(e: int) -> tuple[str, float]:
    """(the unit episode e records its gripper in, its fully-open raw value)."""
    return {0: ("m", METRES_OPEN), 1: ("1", 1.0), 2: ("m", METRES_OPEN), 3: ("1", 0.03)}[e % 4]


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    path = motion.urdf(URDF)
    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 61])
    q = motion.joint_motion(path, JOINTS, t, rng)
    frac = motion.gripper_open_fraction(t)
    unit, top = _encoding(e)
    raw = frac * top  # 0 = closed in both encodings
    flange = motion.fk(path, JOINTS, q[:n], FLANGE)
    told = e % 4 != 3
    truth = {
        "right.joints": q[:n].tolist(),
        "right.gripper": frac[:n].tolist() if told else None,  # either encoding read right: the fraction
        "right.eef_pos": flange[:, :3, 3].tolist(),
        "action:right.joints": q[1:].tolist(),
    }
    cols = {
        "states.joint.position": q[:n],
        "states.gripper.position": raw[:n, None],
        "actions.joint.position": q[1:],
        "actions.gripper.position": raw[1:, None],
    }
    quirks = ["gripper_units_per_episode"]
    meta = {"gripper_unit": unit, "gripper_told": told}
    return ReplicaEpisode(cols, TASK), {"state": truth, "quirks": quirks, "task": TASK, **meta}
