"""Resampling onto the control grid: no future leakage, holds, slerp on SO(3), gaps never bridged."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from dataengine.episode.sync import control_grid, match_frames, resample

MS = 1_000_000


def _stamps(draw_ms):
    return np.unique(np.asarray(draw_ms, dtype=np.int64)) * MS


stamp_lists = st.lists(st.integers(0, 5000), min_size=2, max_size=80)


def test_control_grid_is_exact_integer_nanoseconds():
    g = control_grid(1_000_000_000, 2_000_000_000, 30.0)
    assert g[0] == 1_000_000_000 and len(g) == 31 and g[-1] == 2_000_000_000
    assert g.dtype == np.int64
    assert (np.diff(control_grid(0, 10**10, 15.0)) - 1e9 / 15).__abs__().max() <= 1


@settings(max_examples=150, deadline=None)
@given(ms=stamp_lists, max_age_ms=st.integers(1, 500))
def test_asof_never_uses_the_future(ms, max_age_ms):
    s = _stamps(ms)
    vals = s.astype(np.float64)[:, None]  # each sample's value is its own time
    grid = control_grid(0, 5_000 * MS, 30.0)
    r = resample(s, vals, grid, "asof", max_age_ms / 1e3)
    got = r.values[r.valid, 0]
    t = grid[r.valid].astype(np.float64)
    assert (got <= t).all(), "a value from the future leaked into the past"
    assert (t - got <= max_age_ms * MS).all()
    # and it is the latest such sample
    for ti, v in zip(grid[r.valid][:20], got[:20], strict=False):
        assert v == s[s <= ti].max()
    assert r.diagnostics.hit_rate == pytest.approx(r.valid.mean())


@settings(max_examples=100, deadline=None)
@given(ms=stamp_lists)
def test_hold_keeps_the_last_value_however_old(ms):
    s = _stamps(ms)
    vals = np.arange(len(s), dtype=np.float64)[:, None]
    grid = control_grid(0, 6_000 * MS, 10.0)
    r = resample(s, vals, grid, "hold", None)
    expect_valid = grid >= s[0]
    np.testing.assert_array_equal(r.valid, expect_valid)
    idx = np.searchsorted(s, grid[expect_valid], side="right") - 1
    np.testing.assert_array_equal(r.values[expect_valid, 0], idx)
    assert np.isnan(r.values[~expect_valid]).all()


@settings(max_examples=100, deadline=None)
@given(ms=stamp_lists, a=st.floats(-5, 5), b=st.floats(-5, 5))
def test_interp_is_exact_for_linear_signals_and_never_bridges_gaps(ms, a, b):
    s = _stamps(ms)
    vals = (a + b * s / 1e9)[:, None]
    grid = control_grid(0, 5_000 * MS, 25.0)
    max_age = 0.1
    r = resample(s, vals, grid, "interp", max_age)
    t = grid[r.valid] / 1e9
    np.testing.assert_allclose(r.values[r.valid, 0], a + b * t, atol=1e-9)
    k0 = np.searchsorted(s, grid, side="right") - 1
    for k in np.flatnonzero(r.valid):
        if s[k0[k]] != grid[k]:
            assert s[k0[k] + 1] - s[k0[k]] <= max_age * 1e9  # bracket no wider than max_age


def test_non_finite_samples_are_never_valid_and_never_filled():
    s = np.arange(0, 1000, 10, dtype=np.int64) * MS
    v = np.ones((len(s), 2))
    v[40:45] = np.nan
    grid = control_grid(0, 990 * MS, 100.0)
    for mode in ("asof", "interp", "hold"):
        r = resample(s, v, grid, mode, 0.05 if mode != "hold" else None)
        bad = (grid >= 400 * MS) & (grid < 450 * MS)
        assert not r.valid[bad].any() and np.isnan(r.values[bad]).all(), mode
        assert r.valid[~bad].all(), mode
        assert r.diagnostics.non_finite == bad.sum()


def test_backward_jump_makes_the_revisited_span_invalid():
    t = np.arange(0, 2000, 10, dtype=np.int64)
    t[100:120] -= 300  # clock glitch: 1.0-1.2 s stamped as 0.7-0.9 s
    s = t * MS
    v = np.arange(len(s), dtype=np.float64)[:, None]
    grid = control_grid(0, 1990 * MS, 50.0)
    r = resample(s, v, grid, "interp", 0.05)
    assert r.diagnostics.backward_jumps == 1
    g = grid / MS
    assert not r.valid[(g >= 700) & (g <= 990)].any()  # ambiguous: two candidate samples per time
    assert not r.valid[(g > 990) & (g < 1200)].any()  # and no sample stamped here
    assert r.valid[g < 690].all() and r.valid[g >= 1200].all()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 30))
def test_slerp_stays_on_so3_and_between_its_endpoints(seed, n):
    rots = Rotation.random(n, random_state=seed).as_matrix()
    s = np.arange(n, dtype=np.int64) * 100 * MS
    grid = control_grid(0, int(s[-1]), 37.0)
    r = resample(s, rots, grid, "interp", 0.2, rotation=True)
    assert r.valid.all()
    m = r.values
    np.testing.assert_allclose(np.swapaxes(m, 1, 2) @ m, np.broadcast_to(np.eye(3), m.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-9)
    k0 = np.clip(np.searchsorted(s, grid, side="right") - 1, 0, n - 2)
    ang = lambda a, b: Rotation.from_matrix(np.swapaxes(a, 1, 2) @ b).magnitude()  # noqa: E731
    total = ang(rots[k0], rots[k0 + 1])
    assert (ang(rots[k0], m) <= total + 1e-9).all() and (ang(m, rots[k0 + 1]) <= total + 1e-9).all()


def test_slerp_midpoint_of_a_quarter_turn():
    rots = Rotation.from_euler("z", [[0], [90]], degrees=True).as_matrix()
    r = resample(np.array([0, 100 * MS]), rots, np.array([50 * MS]), "interp", 1.0, rotation=True)
    np.testing.assert_allclose(
        Rotation.from_matrix(r.values[0]).as_euler("xyz", degrees=True), [0, 0, 45], atol=1e-9
    )


def test_diagnostics_stale_and_p95_age():
    s = np.array([0, 100, 200, 900, 1000], dtype=np.int64) * MS
    grid = control_grid(0, 1000 * MS, 10.0)
    r = resample(s, np.zeros((5, 1)), grid, "asof", 0.15)
    d = r.diagnostics
    assert d.samples == 5 and d.grid_points == 11
    assert d.stale == 5  # 0.4 .. 0.8 s: the last sample (0.2 s) is older than 0.15 s
    assert d.hit_rate == pytest.approx(6 / 11)
    assert d.p95_age_s == pytest.approx(np.percentile([0, 0, 0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0, 0], 95))


@settings(max_examples=50, deadline=None)
@given(ms=stamp_lists)
def test_camera_match_is_asof_with_its_own_max_age(ms):
    s = _stamps(ms)
    grid = control_grid(0, 5_000 * MS, 30.0)
    m = match_frames(s, grid, 0.07)
    for k in np.flatnonzero(m.valid):
        i = m.index[k]
        assert s[i] <= grid[k] and grid[k] - s[i] <= 70 * MS
        assert i == len(s) - 1 or s[i + 1] > grid[k]
    assert (m.index[~m.valid] == -1).all()


def test_empty_stream_is_all_invalid():
    r = resample(np.zeros(0, dtype=np.int64), np.zeros((0, 3)), control_grid(0, 10**9, 10), "interp", 0.1)
    assert not r.valid.any() and r.diagnostics.before_first == 11
