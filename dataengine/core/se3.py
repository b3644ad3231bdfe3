"""SE(3) helpers: homogeneous transforms, batched over a leading axis, float64.

Naming: `T_a_b` is the pose of frame b expressed in frame a (it maps points from b to a), so
`T_a_c = T_a_b @ T_b_c`. The engine uses this to bring a recorded pose from its parent frame into the
canonical parent frame and to move from the recorded link (e.g. the flange) to the TCP.
"""

from __future__ import annotations

import numpy as np


def make(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(..., 3, 3) and (..., 3) -> (..., 4, 4)."""
    rot = np.asarray(rot, dtype=np.float64)
    pos = np.asarray(pos, dtype=np.float64)
    shape = np.broadcast_shapes(rot.shape[:-2], pos.shape[:-1])
    t = np.zeros(shape + (4, 4))
    t[..., :3, :3] = rot
    t[..., :3, 3] = pos
    t[..., 3, 3] = 1.0
    return t


def identity(n: int | None = None) -> np.ndarray:
    return np.eye(4) if n is None else np.tile(np.eye(4), (n, 1, 1))


def inv(t: np.ndarray) -> np.ndarray:
    """Closed-form inverse of rigid transforms (no general matrix inverse)."""
    t = np.asarray(t, dtype=np.float64)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    return make(rt, -np.einsum("...ij,...j->...i", rt, t[..., :3, 3]))


def compose(*ts: np.ndarray) -> np.ndarray:
    """T_0 @ T_1 @ ... with broadcasting over the batch axis."""
    out = np.asarray(ts[0], dtype=np.float64)
    for t in ts[1:]:
        out = out @ np.asarray(t, dtype=np.float64)
    return out


def transform_points(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", t[..., :3, :3], p) + t[..., :3, 3]


def express_in_parent(t_canon_parent: np.ndarray, t_parent_pose: np.ndarray) -> np.ndarray:
    """A pose recorded in frame `parent`, expressed in the canonical frame: T_canon_parent @ T_parent_pose."""
    return compose(t_canon_parent, t_parent_pose)


def apply_tcp(t_parent_link: np.ndarray, t_link_tcp: np.ndarray) -> np.ndarray:
    """TCP pose from the recorded link pose and the fixed link->TCP offset: T_parent_link @ T_link_tcp."""
    return compose(t_parent_link, t_link_tcp)


def planar(x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Planar poses (x, y, yaw) as SE(3) transforms about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    n = np.broadcast(x, y, yaw).shape
    r = np.zeros(n + (3, 3))
    r[..., 0, 0], r[..., 0, 1], r[..., 1, 0], r[..., 1, 1], r[..., 2, 2] = c, -s, s, c, 1.0
    return make(r, np.stack(np.broadcast_arrays(x, y, np.zeros(n)), axis=-1))
