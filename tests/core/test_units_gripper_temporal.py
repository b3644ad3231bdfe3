import numpy as np
import pytest

from dataengine.base.errors import UnitError
from dataengine.core import se3
from dataengine.core.gripper import denormalize_gripper, normalize_gripper
from dataengine.core.temporal import action_from_next_state, apply_delay, delay_ns, delay_to_steps
from dataengine.core.units import check_dimension, from_si, get_unit, to_si


@pytest.mark.parametrize(
    "unit, raw, si",
    [
        ("deg", 180.0, np.pi),
        ("rad", 1.5, 1.5),
        ("mm", 250.0, 0.25),
        ("cm", 12.0, 0.12),
        ("m", 2.0, 2.0),
        ("mm/s", 500.0, 0.5),
        ("deg/s", 90.0, np.pi / 2),
        ("ms", 40.0, 0.04),
        ("ns", 1e9, 1.0),
        ("percent", 50, 0.5),
    ],
)
def test_units_convert_to_si_and_back(unit, raw, si):
    assert to_si(raw, unit) == pytest.approx(si, rel=1e-15)
    assert from_si(si, unit) == pytest.approx(raw, rel=1e-15)


def test_unknown_unit_and_wrong_dimension_are_errors():
    with pytest.raises(UnitError, match="unknown unit 'degrees'"):
        get_unit("degrees")
    with pytest.raises(UnitError, match="unit 'mm' is a length, expected one of: angle"):
        check_dimension("mm", {"angle"})
    assert check_dimension("deg", {"angle", "length"}).scale == pytest.approx(np.pi / 180)


def test_gripper_normal_and_inverted_ranges():
    frac, bad = normalize_gripper([0.0, 0.035, 0.07], closed=0.0, open=0.07)
    np.testing.assert_allclose(frac, [0.0, 0.5, 1.0])
    assert not bad.any()
    # inverted device: 1000 counts = closed, 0 = open
    frac, _ = normalize_gripper([1000, 750, 0], closed=1000, open=0)
    np.testing.assert_allclose(frac, [0.0, 0.25, 1.0])
    # robomimic-style command: +1 closed, -1 open
    frac, _ = normalize_gripper([1.0, -1.0, 0.0], closed=1.0, open=-1.0)
    np.testing.assert_allclose(frac, [0.0, 1.0, 0.5])
    np.testing.assert_allclose(denormalize_gripper([0.0, 0.25, 1.0], 1000, 0), [1000, 750, 0])


def test_gripper_out_of_range_is_flagged_and_nan_kept():
    frac, bad = normalize_gripper([-0.01, 0.0705, 0.09, np.nan], closed=0.0, open=0.07)
    assert bad.tolist() == [True, False, True, False]
    assert frac[0] == 0.0 and frac[2] == 1.0 and np.isnan(frac[3])
    with pytest.raises(ValueError, match="must differ"):
        normalize_gripper([0.1], 0.5, 0.5)


def test_delay_shift_and_validity():
    x = np.arange(6.0)[:, None]
    out, ok = apply_delay(x, 2)  # command acted two steps after it was logged
    assert ok.tolist() == [False, False, True, True, True, True]
    np.testing.assert_array_equal(out[2:, 0], [0, 1, 2, 3])
    assert np.isnan(out[:2]).all()
    out, ok = apply_delay(x, -1)
    np.testing.assert_array_equal(out[:5, 0], [1, 2, 3, 4, 5])
    assert ok.tolist() == [True] * 5 + [False]
    out, ok = apply_delay(x, 10)
    assert not ok.any()


def test_delay_in_seconds_must_be_whole_steps():
    assert delay_to_steps(30.0, seconds=0.1) == 3
    assert delay_to_steps(30.0, steps=2) == 2
    assert delay_to_steps(30.0) == 0
    with pytest.raises(ValueError, match="not a whole number of steps"):
        delay_to_steps(30.0, seconds=0.05)
    with pytest.raises(ValueError, match="not both"):
        delay_to_steps(30.0, steps=1, seconds=0.1)
    assert delay_ns(0.0333) == 33_300_000


def test_action_from_next_state():
    s = np.array([[0.0], [1.0], [2.0], [3.0]])
    a, ok = action_from_next_state(s)
    np.testing.assert_array_equal(a[:3, 0], [1, 2, 3])
    assert ok.tolist() == [True, True, True, False]


def test_se3_inverse_compose_and_tcp():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    rots = Rotation.random(10, random_state=1).as_matrix()
    t = se3.make(rots, rng.normal(size=(10, 3)))
    np.testing.assert_allclose(se3.compose(t, se3.inv(t)), np.tile(np.eye(4), (10, 1, 1)), atol=1e-12)
    # a TCP 10 cm along the flange x axis, flange rotated 90 deg about z, mounted 0.8 m up
    mount = se3.make(np.eye(3), [0, 0.25, 0.8])
    flange = se3.make(Rotation.from_euler("z", 90, degrees=True).as_matrix(), [0.3, 0, 0])
    tcp = se3.make(np.eye(3), [0.1, 0, 0])
    world = se3.apply_tcp(se3.express_in_parent(mount, flange), tcp)
    np.testing.assert_allclose(world[:3, 3], [0.3, 0.35, 0.8], atol=1e-12)
    np.testing.assert_allclose(se3.transform_points(world, np.zeros(3)), world[:3, 3])
    p = se3.planar(np.array([1.0]), np.array([2.0]), np.array([np.pi / 2]))[0]
    np.testing.assert_allclose(p[:3, 3], [1, 2, 0])
    np.testing.assert_allclose(p[:2, 0], [0, 1], atol=1e-15)


def test_pick_encoding_reads_each_episode_in_the_range_it_fits_and_spans():
    from dataengine.core.gripper import pick_encoding

    metres, unit = (0.0, 0.08), (0.0, 1.0)
    assert pick_encoding(np.linspace(0, 0.08, 50), [metres, unit])[0] == 0  # fits both, spans all of 0.08 m
    assert pick_encoding(np.linspace(0, 1.0, 50), [metres, unit])[0] == 1  # only 0..1 holds 1.0
    k, fits, cover = pick_encoding(np.linspace(0, 0.03, 50), [metres, unit])
    assert k is None and fits == [True, True] and cover[0] == pytest.approx(0.375)  # cannot be told
    assert pick_encoding(np.linspace(0, 0.03, 50), [metres, unit], min_coverage=0.3)[0] == 0  # retuned
    assert pick_encoding(np.array([0.0, 5.0]), [metres, unit])[:2] == (None, [False, False])  # fits none
    assert pick_encoding(np.array([np.nan]), [metres, unit])[0] is None
    assert (
        pick_encoding(np.array([1.0, 0.4]), [(0.4, 1.0), unit])[0] == 0
    )  # an inverted range, e.g. 0.4 closed
