"""Ground-truth motion for the replicas: joint trajectories inside a URDF's limits, the flange or TCP pose
by FK (pinocchio, as the engine computes it), and the open-close-open gripper every replica shares."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dataengine.synth.embodiments import SHARED_URDFS, JointInfo, movable_joints, smooth_motion


def urdf(rel: str) -> Path:
    return (SHARED_URDFS / rel).resolve()


def joint_motion(path: Path, names: list[str], t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(T, len(names)) smooth joint positions over the middle of each joint's URDF range."""
    info: dict[str, JointInfo] = movable_joints(path)
    return np.stack([smooth_motion(info[n], t, rng) for n in names], axis=1)


def gripper_open_fraction(t: np.ndarray) -> np.ndarray:
    """1 = open at both ends, 0 = closed over the middle third: a grasp and a release."""
    u = t / max(t[-1], 1e-9)
    return np.clip(np.abs(u - 0.5) * 6 - 0.5, 0.0, 1.0)


def fk(path: Path, names: list[str], q: np.ndarray, link: str, tcp_z: float = 0.0) -> np.ndarray:
    """(T, 4, 4) pose of `link` (then `tcp_z` m along its z axis) in the URDF root frame."""
    from dataengine.core.kinematics import KinematicModel

    poses = KinematicModel(path).fk_frame(names, q, link)
    if tcp_z:
        off = np.eye(4)
        off[2, 3] = tcp_z
        poses = poses @ off
    return poses


def placed(poses: np.ndarray, xyz: tuple[float, float, float]) -> np.ndarray:
    """Poses of an arm whose base sits at `xyz` (no rotation) in the canonical frame."""
    out = poses.copy()
    out[:, :3, 3] += np.asarray(xyz)
    return out


def rot6d(poses: np.ndarray) -> np.ndarray:
    """The canonical orientation: the first two columns of R (Zhou et al.), as the 80-D layout stores it."""
    r = poses[:, :3, :3]
    return np.concatenate([r[:, :, 0], r[:, :, 1]], axis=1)
