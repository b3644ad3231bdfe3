"""dataengine.core.quantiles equals NumPy's percentile (linear) and median bit for bit."""

import warnings

import numpy as np
import pytest

from dataengine.core.quantiles import median, nanmedian_columns, percentile


def _arrays(rng, trials):
    for k in range(trials):
        n = int(rng.integers(1, 400))
        yield [
            rng.normal(size=n),
            rng.integers(-(10**18), 10**18, n),  # header stamps: int64 near its range
            np.round(rng.normal(size=n) * 3),  # ties
            np.sort(rng.integers(0, 3 * 10**9, n)).astype(np.float64),
        ][k % 4]


@pytest.mark.slow
def test_percentile_and_median_equal_numpy():
    rng = np.random.default_rng(0)
    for a in _arrays(rng, 4000):
        for q in (0, 2, 5, 50, 95, 98, 100, float(rng.uniform(0, 100))):
            assert percentile(a, q) == float(np.percentile(a, q)), (a, q)
        assert median(a) == float(np.median(a)), a


def test_the_input_is_not_reordered():
    a = np.array([5.0, 1.0, 4.0, 2.0, 3.0])
    percentile(a, 50)
    median(a)
    assert a.tolist() == [5.0, 1.0, 4.0, 2.0, 3.0]


def test_an_empty_array_or_a_wrong_q_is_refused():
    with pytest.raises(ValueError, match="empty"):
        percentile(np.array([]), 50)
    with pytest.raises(ValueError, match="empty"):
        median(np.array([], dtype=np.int64))
    with pytest.raises(ValueError, match="outside"):
        percentile(np.arange(3), 101)


def test_column_nanmedian_equals_numpy():
    rng = np.random.default_rng(1)
    for t in range(1500):
        a = rng.normal(size=(int(rng.integers(1, 300)), int(rng.integers(1, 40))))
        if t % 2:
            a[rng.random(a.shape) < rng.random()] = np.nan
        if t % 5 == 0:
            a[:, 0] = np.nan  # a column of NaN only: NaN
        if t % 7 == 0:
            a[0, -1] = np.inf  # inf is a value, not a gap
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ref = np.nanmedian(a, axis=0)
        assert np.array_equal(nanmedian_columns(a), ref, equal_nan=True)
    assert np.isnan(nanmedian_columns(np.empty((0, 3)))).all()
