"""CapNorm mixture: exact water-filling, its properties, a worked example by hand, and mixture.json."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dataengine.corpus.mixture import MixtureError, build, capnorm

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(0.01, 1e5), min_size=5, max_size=40),
    st.floats(0.2, 1.0),
    st.floats(0.1, 1.0),
)
def test_capnorm_properties(hours, cap, alpha):
    w = np.asarray(hours) ** alpha
    p, capped = capnorm(w, cap)
    assert abs(p.sum() - 1) < 1e-9
    assert (p <= cap + 1e-12).all()
    assert np.allclose(p[capped], cap)
    free = ~capped
    if free.sum() > 1:  # uncapped profiles keep the order (and the ratios) of their weights
        ratio = p[free] / w[free]
        assert np.allclose(ratio, ratio[0], rtol=1e-9)
    if capped.any() and free.any():  # nobody uncapped would have been above a capped one
        assert w[free].max() <= w[capped].min() * (1 + 1e-12)
    p2, c2 = capnorm(p, cap)  # idempotent: capped probabilities are a fixed point
    assert np.allclose(p2, p, atol=1e-12)


def test_worked_example_shaped_like_the_paper():
    """Twelve profiles: one of 3,553 h (like ABC-130k), several of 300-900 h, small subsets down to 30 h
    (like MM-30). Hand computation, alpha = 0.4, cap = 0.2:

    w = h ** 0.4       = 26.317103, 15.194871, 13.741661, 12.011244, 10.414231, 9.791484,
                          6.786916,  5.770800,  5.143521,  4.781762,  4.373448, 3.898060
    sum w              = 118.225101
    w / sum w          = 0.222602 for the first: above 0.2, so it is capped at 0.2
    the other eleven share 1 - 0.2 = 0.8 in proportion to w: sum of their w = 91.907998
    p_i = 0.8 * w_i / 91.907998; the largest is 0.8 * 15.194871 / 91.907998 = 0.132262 <= 0.2: done.
    """
    h = np.array([3553, 900, 700, 500, 350, 300, 120, 80, 60, 50, 40, 30.0])
    p, capped = capnorm(h**0.4, 0.2)
    hand = [0.2] + [
        0.8 * w / 91.907998
        for w in (
            15.194871,
            13.741661,
            12.011244,
            10.414231,
            9.791484,
            6.786916,
            5.770800,
            5.143521,
            4.781762,
            4.373448,
            3.898060,
        )
    ]
    np.testing.assert_allclose(p, hand, atol=1e-6)
    assert capped.tolist() == [True] + [False] * 11
    np.testing.assert_allclose(p[1], 0.132262, atol=1e-6)


def test_water_filling_caps_in_rounds():
    """Capping the largest pushes the next one over the cap: 0.5, 0.3, 0.1, 0.1 at cap 0.3 ->
    0.3, then 0.3 for the second (0.7 * 0.3 / 0.5 = 0.42 > 0.3), the two last share 0.4 equally."""
    p, capped = capnorm([0.5, 0.3, 0.1, 0.1], 0.3)
    np.testing.assert_allclose(p, [0.3, 0.3, 0.2, 0.2])
    assert capped.tolist() == [True, True, False, False]


def test_infeasible_cap_is_a_usage_error():
    with pytest.raises(MixtureError, match="infeasible for 4 profile"):
        capnorm([1, 2, 3, 4], 0.2)
    np.testing.assert_allclose(capnorm([1, 2, 3, 4, 5], 0.2)[0], 0.2)  # exactly feasible: all at the cap


def test_mixture_json_from_datasets(synth_dataset, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    shutil.copytree(synth_dataset, a)
    shutil.copytree(synth_dataset, b)
    doc = build([a], cap=1.0)
    q = doc["profiles"][0]
    info = json.loads((a / "meta/info.json").read_text())
    assert q["frames"] == info["total_frames"] == 730 and q["episodes"] == 5
    assert q["hours"] == pytest.approx(730 / 25 / 3600) and q["probability"] == 1.0
    assert q["stats"].endswith("meta/stats.json") and len(q["contract_sha256"]) == 64
    assert build([a], cap=1.0)["sha256"] == doc["sha256"]  # deterministic
    with pytest.raises(MixtureError, match="appears twice"):
        build([a, b], cap=1.0)
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "mix", str(a), "-o", str(tmp_path / "m.json")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "infeasible for 1 profile" in r.stderr  # default cap 0.2 needs 5 profiles
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "mix", str(a), "--cap", "1", "-o", str(tmp_path / "m.json")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "m.json").read_text())["sha256"] == doc["sha256"]
