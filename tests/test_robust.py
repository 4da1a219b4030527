"""The robust sigma (scaled MAD) against scipy's and against the expression it replaced.

Why this tests an internal: ``dockfit._robust.mad_sigma`` is a hand-written replacement of
scipy.stats.median_abs_deviation, held against it.
"""

import numpy as np
import pytest
from scipy.stats import median_abs_deviation

from dockfit._robust import MAD_SCALE, mad_sigma


@pytest.mark.parametrize("n", [1, 2, 3, 10, 11, 1000, 1001])
def test_mad_sigma_matches_scipy(n):
    rng = np.random.default_rng(n)
    for x in (rng.normal(3.0, 2.0, n), rng.standard_cauchy(n), rng.integers(0, 5, n) * 1.0):
        ref = median_abs_deviation(x, scale=1 / 1.4826)
        assert mad_sigma(x) == pytest.approx(ref, rel=1e-12, abs=0.0)


def test_mad_sigma_is_the_expression_it_replaced_bit_for_bit():
    rng = np.random.default_rng(7)
    for n in (5, 64, 777):
        x = rng.normal(size=n) * 10.0 ** rng.uniform(-9, 3)
        old = float(1.4826 * np.median(np.abs(x - np.median(x))))
        assert mad_sigma(x) == old
    assert MAD_SCALE == 1.4826


def test_mad_sigma_estimates_a_normal_sigma_and_ignores_outliers():
    rng = np.random.default_rng(1)
    x = rng.normal(0.0, 0.5, 200_000)
    assert mad_sigma(x) == pytest.approx(0.5, rel=0.01)
    x[:1000] = 1e6  # 0.5 % gross outliers move it by well under 1 %
    assert mad_sigma(x) == pytest.approx(0.5, rel=0.01)


def test_mad_sigma_edge_cases():
    assert mad_sigma(np.array([])) == 0.0  # empty: no scatter seen, not NaN
    assert mad_sigma([]) == 0.0
    assert mad_sigma([4.2]) == 0.0
    assert mad_sigma(np.full(9, -3.0)) == 0.0
    assert mad_sigma([1, 2, 3, 4, 100]) == pytest.approx(1.4826)  # lists and ints
    assert isinstance(mad_sigma(np.arange(5.0)), float)
