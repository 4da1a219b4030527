"""The plain-Python root finder and minimiser against scipy's."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from dockfit._optimize import brent_root, golden_minimize, levenberg_marquardt

FUNCS = [
    (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: math.exp(-50 * x) - 1e-6, 0.0, 1.0),  # steep, root near the far end of flatness
    (lambda x: math.tanh(1e4 * (x - 0.3)), 0.0, 1.0),  # near-discontinuous
    (lambda x: (x - 1e-9) * (1 + x * x), -1.0, 1.0),
    (lambda x: math.sin(4000 * x) * math.exp(-x) + 0.0, 1e-4, 1.2e-3),
]


@pytest.mark.parametrize(("f", "a", "b"), FUNCS)
def test_brent_root_matches_scipy(f, a, b):
    r = brent_root(f, a, b, xtol=1e-14, rtol=1e-15)
    ref = brentq(f, a, b, xtol=1e-14, rtol=1e-15, maxiter=200)
    assert abs(r - ref) <= 4e-14 + 4e-15 * abs(ref)
    assert a <= r <= b


def test_brent_root_random_brackets():
    rng = np.random.default_rng(3)
    for _ in range(300):
        c = rng.normal(size=4)
        root = rng.uniform(-1, 1)

        def f(x, c=c, root=root):
            return (x - root) * (1.0 + c[0] ** 2 + c[1] ** 2 * x * x) + c[2] * (x - root) ** 3

        a, b = root - rng.uniform(0.01, 2), root + rng.uniform(0.01, 2)
        if (f(a) > 0) == (f(b) > 0):
            continue
        r = brent_root(f, a, b)  # the cubic term may add roots: compare with scipy's choice
        assert r == pytest.approx(brentq(f, a, b, xtol=1e-14, rtol=1e-15), abs=1e-12)
        assert abs(f(r)) < 1e-11


def test_brent_root_endpoints_and_bad_bracket():
    assert brent_root(lambda x: x, 0.0, 1.0) == 0.0
    assert brent_root(lambda x: x - 1.0, 0.0, 1.0) == 1.0
    with pytest.raises(ValueError):
        brent_root(lambda x: x * x + 1, -1.0, 1.0)


@pytest.mark.parametrize(
    ("f", "lo", "hi"),
    [
        (lambda x: (x - 0.3) ** 2, 0.0, 1.0),
        (lambda x: -math.sin(x), 0.0, 3.0),
        (lambda x: -math.exp(-((x - 2e-3) ** 2) / 1e-8), 1e-3, 3e-3),
    ],
)
def test_golden_matches_scipy(f, lo, hi):
    x = golden_minimize(f, lo, hi, xatol=1e-12)
    ref = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}).x
    assert abs(x - ref) < 1e-6 * max(1.0, abs(ref)) or f(x) <= f(ref) + 1e-15
    assert lo <= x <= hi


def test_levenberg_marquardt_exponential():
    t = np.linspace(0, 1, 50)
    y = 2.0 * np.exp(-3.0 * t)

    def f(x):
        return y - x[0] * np.exp(-x[1] * t)

    x, J, cost, ok = levenberg_marquardt(f, np.array([1.0, 1.0]), steps=np.array([1e-6, 1e-6]))
    assert ok and cost < 1e-12
    assert np.allclose(x, [2.0, 3.0], atol=1e-5)
    assert J.shape == (50, 2)
