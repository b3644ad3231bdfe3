"""Rotation conventions, the 6-D form and continuity fixes, checked with hypothesis properties."""

import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from dataengine.core import rotations as R
from dataengine.core.rotations import RotationConvention as C

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
quat_raw = arrays(np.float64, 4, elements=st.floats(-1, 1, allow_nan=False))


def _rot(q):
    assume(np.linalg.norm(q) > 1e-3)
    return Rotation.from_quat(q).as_matrix()


CONVENTIONS = [
    C("quat", quat_order="xyzw"),
    C("quat", quat_order="wxyz"),
    C("euler", euler_seq="xyz", euler_intrinsic=False),
    C("euler", euler_seq="zyx", euler_intrinsic=True),
    C("euler", euler_seq="zyz", euler_intrinsic=True, degrees=True),
    C("euler", euler_seq="yxz", degrees=True),
    C("axis_angle"),
    C("axis_angle", degrees=True),
    C("matrix", layout="rows"),
    C("matrix", layout="columns"),
    C("rot6d", layout="rows"),
    C("rot6d", layout="columns"),
]


def _near_gimbal_lock(m, c):
    """Euler angles are singular at gimbal lock; scipy then fixes one angle and the round trip loses
    precision proportionally to the distance from the singularity (about 1e-9 at 1e-9 rad)."""
    if c.kind != "euler":
        return False
    ang = Rotation.from_matrix(m).as_euler(c.euler_seq.upper() if c.euler_intrinsic else c.euler_seq)
    mid = ang[1]
    symmetric = c.euler_seq[0] == c.euler_seq[2]
    dist = min(abs(mid), abs(abs(mid) - np.pi)) if symmetric else abs(abs(mid) - np.pi / 2)
    return dist < 1e-5


@settings(max_examples=300, deadline=None)
@given(q=quat_raw, k=st.integers(0, len(CONVENTIONS) - 1))
def test_every_convention_round_trips_through_matrix(q, k):
    c = CONVENTIONS[k]
    m = _rot(q)[None]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's gimbal-lock warning
        assume(not _near_gimbal_lock(m[0], c))
        v = R.from_matrix(m, c)
        assert v.shape == (1, c.width)
        back = R.to_matrix(v, c)
    np.testing.assert_allclose(back, m, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(q=quat_raw)
def test_quaternion_values_round_trip_up_to_sign(q):
    assume(np.linalg.norm(q) > 1e-3)
    qn = q / np.linalg.norm(q)
    for c, v in ((C("quat", quat_order="xyzw"), qn), (C("quat", quat_order="wxyz"), np.roll(qn, 1))):
        out = R.from_matrix(R.to_matrix(v[None], c), c)[0]
        assert min(np.abs(out - v).max(), np.abs(out + v).max()) < 1e-9


@settings(max_examples=300, deadline=None)
@given(x=arrays(np.float64, 6, elements=finite), layout=st.sampled_from(["rows", "columns"]))
def test_6d_decode_of_any_input_is_a_rotation(x, layout):
    a1, a2 = x[:3], x[3:]
    n1 = np.linalg.norm(a1)
    assume(n1 > 1e-6 and np.linalg.norm(np.cross(a1 / n1, a2)) > 1e-6)  # non-degenerate: two independent axes
    m = R.rot6d_to_matrix(x[None], layout)[0]
    np.testing.assert_allclose(m.T @ m, np.eye(3), atol=1e-9)
    assert abs(np.linalg.det(m) - 1.0) < 1e-9
    # decoding keeps the first axis' direction (Gram-Schmidt), and encoding a rotation is a fixed point
    first = m[:, 0] if layout == "columns" else m[0, :]
    np.testing.assert_allclose(first, a1 / n1, atol=1e-9)
    np.testing.assert_allclose(
        R.rot6d_to_matrix(R.matrix_to_rot6d(m[None], layout), layout)[0], m, atol=1e-12
    )


def test_6d_degenerate_input_is_nan_not_garbage():
    out = R.rot6d_to_matrix(np.array([[0, 0, 0, 1, 0, 0], [1, 0, 0, 2, 0, 0], [1, 0, 0, 0, 1, 0]], float))
    assert np.isnan(out[0]).all() and np.isnan(out[1]).all()
    np.testing.assert_allclose(out[2], np.eye(3))


def test_canonical_6d_is_first_two_columns():
    m = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    v = R.to_canonical6d(Rotation.from_matrix(m).as_quat()[None], C("quat", quat_order="xyzw"))[0]
    np.testing.assert_allclose(v, np.r_[m[:, 0], m[:, 1]], atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(q=quat_raw, noise=arrays(np.float64, (3, 3), elements=st.floats(-0.05, 0.05)))
def test_svd_projection_gives_nearest_rotation(q, noise):
    m = _rot(q)
    p = R.project_to_so3(m + noise)
    np.testing.assert_allclose(p.T @ p, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(p) - 1) < 1e-12
    # nearest in Frobenius norm: no worse than the true rotation we perturbed
    assert np.linalg.norm(p - (m + noise)) <= np.linalg.norm(m - (m + noise)) + 1e-12
    np.testing.assert_allclose(R.project_to_so3(m), m, atol=1e-12)  # a rotation is its own projection


def test_svd_projection_keeps_rotations_and_projects_only_the_rest():
    rng = np.random.default_rng(3)
    rots = Rotation.random(6, random_state=rng).as_matrix()
    m = rots.copy()
    m[1] += rng.normal(scale=1e-3, size=(3, 3))  # drifted
    m[3] = np.diag([1.0, 1.0, -1.0])  # a reflection
    m[4] *= 1.01  # scaled
    m[5] += 1e-9  # off by more than ALREADY_ROTATION: projected, not kept
    p = R.project_to_so3(m)
    for k in (0, 2):
        assert np.array_equal(p[k], m[k])  # kept bit for bit
    for k in (1, 3, 4, 5):
        assert not np.array_equal(p[k], m[k])
        np.testing.assert_allclose(p[k].T @ p[k], np.eye(3), atol=1e-12)
        assert np.linalg.det(p[k]) > 0
    np.testing.assert_allclose(p[4], rots[4], atol=1e-12)
    np.testing.assert_allclose(p[5], rots[5], atol=1e-8)
    assert np.array_equal(R.project_to_so3(m[0]), m[0])  # one matrix as well as a batch


def test_svd_projection_fixes_reflections():
    p = R.project_to_so3(np.diag([1.0, 1.0, -1.0]))
    assert np.linalg.det(p) > 0


@settings(max_examples=100, deadline=None)
@given(qs=arrays(np.float64, (20, 4), elements=st.floats(-1, 1, allow_nan=False)), flips=arrays(np.bool_, 20))
def test_quat_continuity_never_changes_the_rotation(qs, flips):
    assume((np.linalg.norm(qs, axis=1) > 1e-3).all())
    qs = qs / np.linalg.norm(qs, axis=1, keepdims=True)
    qs[flips] *= -1
    fixed = R.quat_continuity(qs)
    c = C("quat", quat_order="xyzw")
    np.testing.assert_allclose(R.to_matrix(fixed, c), R.to_matrix(qs, c), atol=1e-12)
    assert (np.einsum("ij,ij->i", fixed[1:], fixed[:-1]) >= -1e-12).all()


def test_quat_continuity_on_a_smooth_path_with_sign_flips():
    t = np.linspace(0, 6, 200)
    q = Rotation.from_euler("z", t[:, None] * 1.5).as_quat()  # crosses the hemisphere boundary
    flipped = q * np.where(np.arange(200) % 7 == 0, -1, 1)[:, None]
    fixed = R.quat_continuity(flipped)
    assert np.abs(np.diff(fixed, axis=0)).max() < 0.05  # continuous again


@settings(max_examples=100, deadline=None)
@given(a=arrays(np.float64, (30, 3), elements=st.floats(-np.pi, np.pi)), deg=st.booleans())
def test_euler_unwrap_never_changes_the_rotation(a, deg):
    vals = np.degrees(a) if deg else a
    c = C("euler", euler_seq="zyx", euler_intrinsic=True, degrees=deg)
    un = R.unwrap_euler(vals, degrees=deg)
    np.testing.assert_allclose(R.to_matrix(un, c), R.to_matrix(vals, c), atol=1e-9)
    period = 360.0 if deg else 2 * np.pi
    k = (un - vals) / period
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)  # shifts are whole turns only


def test_unwrap_removes_wraps_of_a_spinning_yaw():
    yaw = np.linspace(0, 12, 300)
    wrapped = np.angle(np.exp(1j * yaw))
    np.testing.assert_allclose(R.unwrap_angle(wrapped), yaw, atol=1e-12)
    with_nan = wrapped.copy()
    with_nan[50:53] = np.nan
    out = R.unwrap_angle(with_nan)
    assert np.isnan(out[50:53]).all()
    np.testing.assert_allclose(out[60:], yaw[60:], atol=1e-12)


@pytest.mark.parametrize("frame", ["body", "world"])
def test_deltas_integrate_back_and_relative(frame):
    rs = Rotation.random(25, random_state=3).as_matrix()
    d = R.deltas(rs, frame)
    np.testing.assert_allclose(R.integrate_deltas(rs[0], d, frame), rs, atol=1e-12)
    np.testing.assert_allclose(R.apply_delta(rs[:-1], d, frame), rs[1:], atol=1e-12)
    rel = R.relative(rs[0], rs)
    np.testing.assert_allclose(rel[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rs[0] @ rel, rs, atol=1e-12)


def test_rotation_angle_and_orthonormality_error():
    for ang in (0.0, 1e-8, 0.5, np.pi - 1e-6, np.pi):
        m = Rotation.from_rotvec([0, ang, 0]).as_matrix()
        assert abs(R.rotation_angle(m) - ang) < 1e-7
    e, d = R.orthonormality_error(np.diag([1.0, 1.0, 1.01]))
    assert e == pytest.approx(0.0201) and d == pytest.approx(0.01)


def test_non_finite_rows_become_nan_not_errors():
    v = np.array([[0, 0, 0, 1], [np.nan, 0, 0, 1], [0, 0, 0, 0]], float)
    m = R.to_matrix(v, C("quat", quat_order="xyzw"))
    np.testing.assert_allclose(m[0], np.eye(3))
    assert np.isnan(m[1]).all() and np.isnan(m[2]).all()
    with pytest.raises(ValueError, match="needs 4 components"):
        R.to_matrix(np.zeros((2, 3)), C("quat"))
