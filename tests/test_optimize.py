"""The hand-written optimisers (root finder, 1-D minimiser, Levenberg-Marquardt) against scipy's.

Why this tests an internal: ``dockfit._optimize`` replaces scipy.optimize in the fits; the
replacement itself is held against the library it replaces.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, least_squares, minimize_scalar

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


def _lm_problems():
    """Least-squares problems ``(name, residuals, start)`` with scipy's ``lm`` as reference."""
    rng = np.random.default_rng(11)
    A = rng.normal(size=(20, 3))
    b = rng.normal(size=20)
    t = np.linspace(0.0, 2.0, 60)
    y = 2.5 * np.exp(-1.3 * t) + 0.3 + rng.normal(0.0, 0.02, t.size)
    t5 = np.linspace(0.0, 4.0, 80)
    y5 = (
        1.5 * np.exp(-0.7 * t5) + 0.8 * np.exp(-3.0 * t5) * np.cos(2.2 * t5) + 0.1
        + rng.normal(0.0, 0.01, t5.size)
    )  # fmt: skip

    def rosenbrock(x):
        return np.concatenate([10.0 * (x[1::2] - x[::2] ** 2), 1.0 - x[::2]])

    def decay(x):
        return x[0] * np.exp(-x[1] * t) + x[2] - y

    return [
        ("linear", lambda x: A @ x - b, np.zeros(3)),
        ("rosenbrock", rosenbrock, np.array([-1.2, 1.0])),
        ("rosenbrock-6", rosenbrock, np.tile([-1.2, 1.0], 3)),
        ("exp-decay-noise", decay, np.array([1.0, 0.5, 0.0])),
        (
            "five-parameters",
            lambda x: x[0] * np.exp(-x[1] * t5) + x[2] * np.exp(-x[3] * t5) * np.cos(2.2 * t5)
            + x[4] - y5,
            np.array([1.0, 0.5, 1.0, 2.0, 0.0]),
        ),
    ]  # fmt: skip


@pytest.mark.parametrize(("name", "fun", "x0"), _lm_problems(), ids=[p[0] for p in _lm_problems()])
def test_levenberg_marquardt_matches_scipy_least_squares(name, fun, x0):
    x, J, cost, ok = levenberg_marquardt(fun, x0, steps=np.full(x0.size, 1e-7), max_iter=200)
    ref = least_squares(fun, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    ref_cost = float(ref.fun @ ref.fun)  # scipy's cost is half of it
    assert ok, name
    assert cost == pytest.approx(ref_cost, rel=1e-9, abs=1e-20)
    assert np.allclose(x, ref.x, rtol=1e-6, atol=1e-6)
    r = fun(x)
    assert cost == float(r @ r)
    assert J.shape == (r.size, x0.size)
    assert np.allclose(J, ref.jac, rtol=1e-4, atol=1e-4 * float(np.abs(ref.jac).max()))


def test_levenberg_marquardt_stall_is_not_convergence():
    """At a kink no step lowers the cost, but the (forward-difference) gradient is not zero
    and the linear model promises a decrease: a stall, reported as not converged (it was
    reported converged before); the best point found is returned."""

    def kink(x):
        return np.array([1.0 + abs(x[0])])

    x, _, cost, ok = levenberg_marquardt(kink, np.array([0.0]), steps=np.array([1e-3]))
    assert not ok
    assert x[0] == 0.0 and cost == 1.0


def test_levenberg_marquardt_iteration_limit_is_not_convergence():
    fun = _lm_problems()[1][1]
    x0 = np.array([-1.2, 1.0])
    x, _, cost, ok = levenberg_marquardt(fun, x0, steps=np.full(2, 1e-7), max_iter=3)
    assert not ok
    assert cost == float(fun(x) @ fun(x)) < float(fun(x0) @ fun(x0))  # the best point so far


def test_levenberg_marquardt_minimum_to_rounding_is_convergence():
    """Where no step lowers the cost because the minimum is reached to rounding (a zero
    residual to 1e-15, or a start at scipy's solution), the flag says converged."""

    def root2(x):
        return np.array([x[0] ** 2 - 2.0, 3.0 * (x[0] ** 2 - 2.0)])

    x, _, cost, ok = levenberg_marquardt(root2, np.array([1.0]), steps=np.array([1e-8]))
    assert ok and cost < 1e-28 and x[0] == pytest.approx(math.sqrt(2.0), rel=1e-15)
    _, fun, x0 = _lm_problems()[3]
    ref = least_squares(fun, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    x, _, cost, ok = levenberg_marquardt(fun, ref.x, steps=np.full(3, 1e-7))
    assert ok and cost <= float(ref.fun @ ref.fun) * (1 + 1e-12)
    assert np.allclose(x, ref.x, rtol=1e-9, atol=1e-12)
    _, _, cost0, ok0 = levenberg_marquardt(lambda v: fun(v) * 0.0, x0, steps=np.full(3, 1e-7))
    assert ok0 and cost0 == 0.0  # a zero residual from the start
