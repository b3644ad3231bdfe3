"""Rotations: every source convention to and from SO(3), plus the canonical 6-D form.

scipy's `Rotation` handles quaternions, Euler angles, axis-angle and matrices. This module adds what it
lacks: the 6-D representation (Zhou et al. 2019) in row or column layout with Gram-Schmidt decoding,
SVD projection of noisy matrices onto SO(3), quaternion hemisphere continuity, Euler unwrapping over
time, and relative/delta rotations. Everything is vectorised over a leading batch axis, float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Convention = Literal["quat", "euler", "axis_angle", "matrix", "rot6d"]

# Components each convention stores per sample.
WIDTH = {"quat": 4, "euler": 3, "axis_angle": 3, "matrix": 9, "rot6d": 6}


@dataclass(frozen=True)
class RotationConvention:
    """How a source stores an orientation. Only the fields of its `kind` matter."""

    kind: Convention
    quat_order: Literal["wxyz", "xyzw"] = "xyzw"
    euler_seq: str = "xyz"  # axis order, lowercase
    euler_intrinsic: bool = False  # scipy: uppercase sequence = intrinsic
    degrees: bool = False  # Euler and axis-angle angle unit
    layout: Literal["rows", "columns"] = "columns"  # 6-D: first two rows or columns; matrix: row/col-major

    @property
    def width(self) -> int:
        return WIDTH[self.kind]


CANONICAL_6D = RotationConvention("rot6d", layout="columns")


# --- SO(3) projection and the 6-D form --------------------------------------------------------------


ALREADY_ROTATION = 1e-12  # max |R^T R - I| and |det R - 1| under which a matrix is kept as it is


def project_to_so3(m: np.ndarray) -> np.ndarray:
    """Nearest rotation (Frobenius) to each 3x3 matrix, by SVD with the determinant fixed to +1.

    A matrix that is already a rotation to ALREADY_ROTATION (every one made from a quaternion or by FK)
    is returned as it is: the SVD would move it by less than that, and the batched SVD was the largest
    single cost of canonicalising a pose stream."""
    m = np.asarray(m, dtype=np.float64)
    if m.ndim == 2:
        return project_to_so3(m[None])[0]
    out = m.copy()
    err, det = orthonormality_error(m)
    need = ~((err <= ALREADY_ROTATION) & (det <= ALREADY_ROTATION))  # NaN entries are projected too
    if need.any():
        out[need] = _svd_project(m[need])
    return out


def _svd_project(m: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt


def matrix_to_rot6d(r: np.ndarray, layout: Literal["rows", "columns"] = "columns") -> np.ndarray:
    """(..., 3, 3) -> (..., 6): the first two columns (or rows), each as a contiguous 3-vector."""
    r = np.asarray(r, dtype=np.float64)
    if layout == "columns":
        return np.concatenate([r[..., :, 0], r[..., :, 1]], axis=-1)
    return np.concatenate([r[..., 0, :], r[..., 1, :]], axis=-1)


def rot6d_to_matrix(x: np.ndarray, layout: Literal["rows", "columns"] = "columns") -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (re-orthogonalised). Degenerate inputs (zero or parallel vectors) give NaN."""
    x = np.asarray(x, dtype=np.float64)
    a1, a2 = x[..., 0:3], x[..., 3:6]
    with np.errstate(invalid="ignore", divide="ignore"):
        n1 = np.linalg.norm(a1, axis=-1, keepdims=True)
        b1 = a1 / n1
        a2p = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
        # a second pass ("twice is enough") keeps b2 orthogonal to b1 when a2 is nearly parallel to a1
        a2p = a2p - np.sum(b1 * a2p, axis=-1, keepdims=True) * b1
        n2 = np.linalg.norm(a2p, axis=-1, keepdims=True)
        b2 = a2p / n2
        # relative degeneracy: a2 (almost) parallel to a1 carries no second axis
        bad = (n1[..., 0] <= 1e-12) | (n2[..., 0] <= 1e-12 * np.maximum(1.0, np.linalg.norm(a2, axis=-1)))
    b3 = np.cross(b1, b2)
    r = np.stack([b1, b2, b3], axis=-1)  # columns
    if layout == "rows":
        r = np.swapaxes(r, -1, -2)
    r[bad] = np.nan
    return r


# --- conventions -------------------------------------------------------------------------------------


def scipy_rotation():
    """scipy's Rotation, imported on first use: scipy.spatial costs ~0.4 s, and a contract check (which
    only needs RotationConvention) never converts a rotation."""
    from scipy.spatial.transform import Rotation

    return Rotation


def _scipy_seq(c: RotationConvention) -> str:
    seq = c.euler_seq.lower()
    return seq.upper() if c.euler_intrinsic else seq


def to_matrix(values: np.ndarray, c: RotationConvention, orthonormalize: bool = True) -> np.ndarray:
    """(N, width) in convention `c` -> (N, 3, 3) rotation matrices.

    Matrices are projected onto SO(3) first when `orthonormalize` is set (sources round and drift);
    quaternions are normalised by scipy. Non-finite rows come out as NaN rather than raising, so a
    burst of bad samples becomes a defect mask upstream instead of an exception.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[None]
    if v.shape[-1] != c.width:
        raise ValueError(f"{c.kind} needs {c.width} components per sample, got {v.shape[-1]}")
    n = v.shape[0]
    out = np.full((n, 3, 3), np.nan)
    ok = np.isfinite(v).all(axis=-1)
    if c.kind == "quat":
        ok &= np.linalg.norm(v, axis=-1) > 1e-12
    vv = v[ok]
    if len(vv) == 0:
        return out
    if c.kind == "quat":
        r = scipy_rotation().from_quat(vv, scalar_first=(c.quat_order == "wxyz")).as_matrix()
    elif c.kind == "euler":
        r = scipy_rotation().from_euler(_scipy_seq(c), vv, degrees=c.degrees).as_matrix()
    elif c.kind == "axis_angle":
        r = scipy_rotation().from_rotvec(vv, degrees=c.degrees).as_matrix()
    elif c.kind == "matrix":
        m = vv.reshape(-1, 3, 3)
        if c.layout == "columns":  # column-major storage
            m = np.swapaxes(m, -1, -2)
        r = project_to_so3(m) if orthonormalize else m
    elif c.kind == "rot6d":
        r = rot6d_to_matrix(vv, c.layout)
    else:  # pragma: no cover - guarded by the Literal
        raise ValueError(f"unknown rotation convention {c.kind!r}")
    out[ok] = r
    return out


def from_matrix(r: np.ndarray, c: RotationConvention) -> np.ndarray:
    """(N, 3, 3) -> (N, width) in convention `c` (inverse of to_matrix)."""
    r = np.asarray(r, dtype=np.float64)
    if r.ndim == 2:
        r = r[None]
    if c.kind == "rot6d":
        return matrix_to_rot6d(r, c.layout)
    if c.kind == "matrix":
        m = np.swapaxes(r, -1, -2) if c.layout == "columns" else r
        return m.reshape(-1, 9)
    rot = scipy_rotation().from_matrix(r)
    if c.kind == "quat":
        return rot.as_quat(scalar_first=(c.quat_order == "wxyz"))
    if c.kind == "euler":
        return rot.as_euler(_scipy_seq(c), degrees=c.degrees)
    if c.kind == "axis_angle":
        return rot.as_rotvec(degrees=c.degrees)
    raise ValueError(f"unknown rotation convention {c.kind!r}")


def to_canonical6d(values: np.ndarray, c: RotationConvention) -> np.ndarray:
    """Any source convention -> canonical 6-D (first two columns of R)."""
    return matrix_to_rot6d(to_matrix(values, c), "columns")


# --- continuity over time -----------------------------------------------------------------------------


def quat_continuity(q: np.ndarray) -> np.ndarray:
    """Flip quaternion signs so consecutive samples lie in the same hemisphere (q and -q are one rotation).

    Works for either component order: the dot product does not care. NaN rows keep the running sign.
    """
    q = np.asarray(q, dtype=np.float64)
    if len(q) < 2:
        return q.copy()
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    step = np.where(dots < 0, -1.0, 1.0)  # NaN compares False -> no flip
    sign = np.concatenate([[1.0], np.cumprod(step)])
    return q * sign[:, None]


def unwrap_euler(angles: np.ndarray, degrees: bool = False) -> np.ndarray:
    """Remove 2*pi (or 360) jumps from each Euler component over time. The rotation is unchanged."""
    a = np.asarray(angles, dtype=np.float64)
    period = 360.0 if degrees else 2 * np.pi
    out = a.copy()
    for j in range(a.shape[1]):
        col = a[:, j]
        ok = np.isfinite(col)
        if ok.sum() > 1:
            out[ok, j] = np.unwrap(col[ok], period=period)
    return out


def unwrap_angle(theta: np.ndarray) -> np.ndarray:
    """Unwrap a 1-D angle series (rad), skipping NaNs."""
    return unwrap_euler(np.asarray(theta, dtype=np.float64)[:, None])[:, 0]


# --- relative and delta rotations ---------------------------------------------------------------------


def relative(r_ref: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotation `r` expressed in the frame of `r_ref`: R_ref^T R."""
    return np.swapaxes(np.asarray(r_ref), -1, -2) @ np.asarray(r)


def deltas(r: np.ndarray, frame: Literal["body", "world"] = "body") -> np.ndarray:
    """Step-to-step rotations of a series (N-1, 3, 3): body: R_t^T R_{t+1}; world: R_{t+1} R_t^T."""
    r = np.asarray(r, dtype=np.float64)
    a, b = r[:-1], r[1:]
    if frame == "body":
        return np.swapaxes(a, -1, -2) @ b
    return b @ np.swapaxes(a, -1, -2)


def integrate_deltas(r0: np.ndarray, d: np.ndarray, frame: Literal["body", "world"] = "body") -> np.ndarray:
    """Inverse of `deltas`: rebuild the series from its start and its step rotations."""
    out = [np.asarray(r0, dtype=np.float64)]
    for k in range(len(d)):
        out.append(out[-1] @ d[k] if frame == "body" else d[k] @ out[-1])
    return np.stack(out)


def apply_delta(r: np.ndarray, d: np.ndarray, frame: Literal["body", "world"] = "body") -> np.ndarray:
    """Target rotation from a current rotation and a delta (per sample, vectorised)."""
    return r @ d if frame == "body" else d @ r


def axis_sine(r: np.ndarray) -> np.ndarray:
    """sin(angle) x axis of each rotation matrix (the vee of its antisymmetric part): its rotation vector to
    first order, enough to compare the directions of small steps without a logarithm."""
    r = np.asarray(r, dtype=np.float64)
    return 0.5 * np.stack(
        [r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1
    )


def rotation_angle(r: np.ndarray) -> np.ndarray:
    """Geodesic angle (rad) of each rotation matrix, robust near 0 and pi."""
    r = np.asarray(r, dtype=np.float64)
    c = (np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0
    s = (
        np.linalg.norm(
            np.stack(
                [r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1
            ),
            axis=-1,
        )
        / 2.0
    )
    return np.arctan2(s, c)


def orthonormality_error(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max |R^T R - I| entry, |det R - 1|) per matrix; the validator and Tier 1 use the same measure."""
    r = np.asarray(r, dtype=np.float64)
    e = np.abs(np.swapaxes(r, -1, -2) @ r - np.eye(3)).max(axis=(-2, -1))
    return e, np.abs(np.linalg.det(r) - 1.0)
