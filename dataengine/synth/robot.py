"""The synthetic robot: a dual-arm mobile manipulator with two 6-DoF arms on an omnidirectional base.

Its kinematics are defined here as data, written out as a URDF for the engine (pinocchio) and evaluated
here independently with plain NumPy/scipy products of joint transforms, so the ground truth does not
share code with the FK under test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

ARMS = ("left", "right")
N_ARM_JOINTS = 6


@dataclass(frozen=True)
class ChainJoint:
    name: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float


# Joint origins are in the parent link frame; one joint has a non-zero rpy to exercise rotated origins.
ARM_CHAIN = (
    ChainJoint("joint1", (0.0, 0.0, 0.12), (0.0, 0.0, 0.0), (0, 0, 1), -2.6, 2.6),
    ChainJoint("joint2", (0.0, 0.0, 0.05), (0.0, 0.0, 0.0), (0, 1, 0), -1.5, 1.5),
    ChainJoint("joint3", (0.28, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 1, 0), -2.5, 2.5),
    ChainJoint("joint4", (0.25, 0.0, 0.0), (0.1, 0.0, 0.0), (1, 0, 0), -1.8, 1.8),
    ChainJoint("joint5", (0.05, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 1, 0), -1.2, 1.2),
    ChainJoint("joint6", (0.06, 0.0, 0.0), (0.0, 0.0, 0.0), (1, 0, 0), -3.1, 3.1),
)
FLANGE_XYZ = (0.03, 0.0, 0.0)

# Arm mounts on the base (xyz m, yaw rad) and the TCP offset from the flange.
MOUNTS = {"left": ((0.05, 0.22, 0.75), 0.2), "right": ((0.05, -0.22, 0.75), -0.2)}
TCP_XYZ = (0.10, 0.0, 0.0)
TCP_RPY_DEG = (0.0, 90.0, 0.0)  # extrinsic xyz, degrees


def _tf(xyz, rot: np.ndarray) -> np.ndarray:
    t = np.zeros(rot.shape[:-2] + (4, 4))
    t[..., :3, :3] = rot
    t[..., :3, 3] = xyz
    t[..., 3, 3] = 1.0
    return t


def mount_transform(arm: str) -> np.ndarray:
    xyz, yaw = MOUNTS[arm]
    return _tf(np.array(xyz), Rotation.from_euler("z", yaw).as_matrix())


def tcp_transform() -> np.ndarray:
    return _tf(np.array(TCP_XYZ), Rotation.from_euler("xyz", TCP_RPY_DEG, degrees=True).as_matrix())


def flange_in_arm_base(q: np.ndarray) -> np.ndarray:
    """(N, 6) joint angles (rad) -> (N, 4, 4) flange poses in the arm's mounting frame."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    t = np.tile(np.eye(4), (len(q), 1, 1))
    for k, j in enumerate(ARM_CHAIN):
        origin = _tf(np.array(j.xyz), Rotation.from_euler("xyz", j.rpy).as_matrix())
        motion = _tf(np.zeros(3), Rotation.from_rotvec(np.outer(q[:, k], j.axis)).as_matrix())
        t = t @ origin @ motion
    return t @ _tf(np.array(FLANGE_XYZ), np.eye(3))


def joint_names(arm: str) -> list[str]:
    return [f"{arm}_{j.name}" for j in ARM_CHAIN]


def urdf_text() -> str:
    """The robot as a URDF: base_link -> {left,right}_arm_base (fixed) -> 6 revolute -> flange, plus a
    prismatic finger and a mimic finger per arm (pinocchio keeps mimic joints as joints: a real case)."""

    def f(v) -> str:
        return " ".join(repr(float(x)) for x in v)

    lines = ['<?xml version="1.0"?>', '<robot name="synth_dual_arm_mobile">', '  <link name="base_link"/>']
    for arm in ARMS:
        xyz, yaw = MOUNTS[arm]
        lines += [
            f'  <link name="{arm}_arm_base"/>',
            f'  <joint name="{arm}_mount" type="fixed"><parent link="base_link"/>'
            f'<child link="{arm}_arm_base"/><origin xyz="{f(xyz)}" rpy="0 0 {yaw!r}"/></joint>',
        ]
        parent = f"{arm}_arm_base"
        for k, j in enumerate(ARM_CHAIN):
            link = f"{arm}_link{k + 1}"
            lines += [
                f'  <link name="{link}"/>',
                f'  <joint name="{arm}_{j.name}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{link}"/><origin xyz="{f(j.xyz)}" rpy="{f(j.rpy)}"/>'
                f'<axis xyz="{f(j.axis)}"/><limit lower="{j.lower!r}" upper="{j.upper!r}" effort="10" '
                f'velocity="3"/></joint>',
            ]
            parent = link
        lines += [
            f'  <link name="{arm}_flange"/>',
            f'  <joint name="{arm}_flange_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{arm}_flange"/><origin xyz="{f(FLANGE_XYZ)}" rpy="0 0 0"/></joint>',
        ]
        for side, mult in (("a", None), ("b", -1.0)):
            lines += [
                f'  <link name="{arm}_finger_{side}"/>',
                f'  <joint name="{arm}_finger_{side}_joint" type="prismatic"><parent link="{arm}_flange"/>'
                f'<child link="{arm}_finger_{side}"/><origin xyz="0.02 0 0" rpy="0 0 0"/>'
                f'<axis xyz="0 1 0"/><limit lower="-0.04" upper="0.04" effort="5" velocity="0.1"/>'
                + (
                    f'<mimic joint="{arm}_finger_a_joint" multiplier="{mult!r}" offset="0.0"/>'
                    if mult
                    else ""
                )
                + "</joint>",
            ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
