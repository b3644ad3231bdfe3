"""The 6-D rotation representation, re-implemented from its definition (Zhou et al., 2019; paper Sec. 4.1):
the first two columns of R, stored column-major (r00, r10, r20, r01, r11, r21). Decoding is Gram-Schmidt;
the third column is their cross product. Written here, not imported, so the checker does not share the
engine's bugs."""

from __future__ import annotations

import numpy as np


def columns(six: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    six = np.asarray(six, dtype=np.float64)
    return six[..., 0:3], six[..., 3:6]


def to_matrix(six: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt."""
    a1, a2 = columns(six)
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    a2p = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = a2p / np.linalg.norm(a2p, axis=-1, keepdims=True)
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-1)


def from_matrix(r: np.ndarray) -> np.ndarray:
    return np.concatenate([r[..., :, 0], r[..., :, 1]], axis=-1)


def orthonormality_error(six: np.ndarray) -> np.ndarray:
    """Largest deviation per frame: | |a1| - 1 |, | |a2| - 1 |, |a1 . a2|, |det[a1 a2 a1 x a2] - 1|."""
    a1, a2 = columns(six)
    n1, n2 = np.linalg.norm(a1, axis=-1), np.linalg.norm(a2, axis=-1)
    dot = np.sum(a1 * a2, axis=-1)
    det = np.linalg.det(np.stack([a1, a2, np.cross(a1, a2)], axis=-1))
    return np.max(np.abs(np.stack([n1 - 1, n2 - 1, dot, det - 1])), axis=0)


def step_angles(r: np.ndarray) -> np.ndarray:
    """Geodesic angle (rad) between consecutive rotation matrices (N, 3, 3) -> (N - 1,)."""
    if len(r) < 2:
        return np.zeros(0)
    rel = np.einsum("nji,njk->nik", r[:-1], r[1:])  # R_n^T R_{n+1}
    cos = (np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))
