"""identify's distribution functions against scipy, and its lmfit-based solver against plain
scipy least squares and a plain lmfit fit per group.

Why this tests an internal: ``dockfit.identification._stats`` is a hand-written replacement of
scipy.stats (the normal and Student-t functions identify needs), held against scipy.stats.
"""

import numpy as np
import pytest
from scipy import optimize, stats

from dockfit.identification._stats import (
    norm_cdf,
    norm_ppf,
    student_t_cdf,
    student_t_ppf,
)
from dockfit.identification.solver import covariance_agrees, parameter_names, solve_groups


@pytest.mark.parametrize("dof", [1, 2, 3, 4.5, 7, 12.3, 30, 200])
def test_student_t_matches_scipy(dof):
    for x in (-8.0, -2.0, -0.3, 0.0, 0.7, 3.0, 9.0):
        assert student_t_cdf(x, dof) == pytest.approx(stats.t.cdf(x, dof), abs=1e-12)
    for q in (0.01, 0.5, 0.9, 0.975, 0.99865):
        assert student_t_ppf(q, dof) == pytest.approx(stats.t.ppf(q, dof), rel=1e-9, abs=1e-10)


def test_normal_matches_scipy():
    for x in (-5.0, -1.0, 0.0, 2.5):
        assert norm_cdf(x) == pytest.approx(stats.norm.cdf(x), abs=1e-15)
    for q in (1e-6, 0.1, 0.5, 0.975):
        assert norm_ppf(q) == pytest.approx(stats.norm.ppf(q), abs=1e-9)


def _problem(seed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 3, 25)
    truth = np.array([[2.0, 1.3], [0.5, 0.4], [1.0, 2.5]])  # (amplitude, rate) of three groups
    group = np.repeat(np.arange(3), t.size)
    tt = np.tile(t, 3)
    y = truth[group, 0] * np.exp(-truth[group, 1] * tt) + rng.normal(0, 0.02, tt.size)

    def fun(X, rows=None):
        r = (y - X[group, 0] * np.exp(-X[group, 1] * tt)) / 0.02
        return r if rows is None else r[rows]

    return fun, group, tt, y


def test_grouped_lmfit_fit_matches_scipy_least_squares():
    fun, group, tt, y = _problem(1)
    fit = solve_groups(
        fun,
        np.ones((3, 2)),
        group=group,
        lower=np.zeros((3, 2)),
        upper=np.full((3, 2), 10.0),
        vary=np.ones((3, 2), dtype=bool),
        scale=np.ones((3, 2)),
    )
    for g in range(3):
        sel = group == g

        def one(x, sel=sel):
            return (y[sel] - x[0] * np.exp(-x[1] * tt[sel])) / 0.02

        ref = optimize.least_squares(one, np.ones(2), bounds=(0, 10), xtol=1e-14, ftol=1e-14)
        np.testing.assert_allclose(fit.x[g], ref.x, rtol=1e-7)
        cov = np.linalg.inv(ref.jac.T @ ref.jac)
        np.testing.assert_allclose(fit.cov[g], cov, rtol=1e-4)
        assert fit.cost[g] == pytest.approx(2 * ref.cost, rel=1e-9)
    assert fit.free.all() and not fit.singular.any()


def test_grouped_lmfit_fit_matches_lmfit_and_reports_bounds():
    import lmfit

    fun, group, tt, y = _problem(2)
    # group 1's rate is held below its true value by a bound: it must end on it
    upper = np.full((3, 2), 10.0)
    upper[1, 1] = 0.2
    fit = solve_groups(
        fun,
        np.ones((3, 2)) * 0.1,
        group=group,
        lower=np.zeros((3, 2)),
        upper=upper,
        vary=np.ones((3, 2), dtype=bool),
        scale=np.ones((3, 2)),
    )
    assert fit.at_upper[1, 1] and not fit.free[1, 1] and fit.free[1, 0]
    assert fit.x[1, 1] == pytest.approx(0.2)
    sel = group == 0
    pars = lmfit.Parameters()
    pars.add("a", value=1.0, min=0, max=10)
    pars.add("r", value=1.0, min=0, max=10)
    res = lmfit.minimize(
        lambda p: (y[sel] - p["a"].value * np.exp(-p["r"].value * tt[sel])) / 0.02,
        pars,
        scale_covar=False,
    )
    assert fit.x[0, 0] == pytest.approx(res.params["a"].value, rel=1e-6)
    assert np.sqrt(fit.cov[0, 0, 0]) == pytest.approx(res.params["a"].stderr, rel=1e-3)


def test_fixed_and_empty_groups():
    fun, group, _, _ = _problem(3)
    vary = np.ones((3, 2), dtype=bool)
    vary[2] = False
    x0 = np.ones((3, 2))
    fit = solve_groups(
        fun, x0, group=group, lower=np.zeros((3, 2)), upper=np.full((3, 2), 10.0), vary=vary,
        scale=np.ones((3, 2)),
    )  # fmt: skip
    np.testing.assert_array_equal(fit.x[2], x0[2])
    assert not fit.free[2].any() and np.all(fit.cov[2] == 0)


def test_the_fit_is_lmfits_and_names_its_parameters():
    """The solution is an lmfit MinimizerResult over named, bounded Parameters; its covariance
    is the one the groups report; a parameter held on its bound is reported fixed."""
    import lmfit

    fun, group, _, _ = _problem(4)
    upper = np.full((3, 2), 10.0)
    upper[2, 1] = 0.5  # group 2's rate (true 2.5) is held on this bound
    names = parameter_names(("amp", "rate"), [130.0, 220.0, 270.5])
    assert names[2] == ["amp_kcp270_5", "rate_kcp270_5"]
    fit = solve_groups(
        fun, np.ones((3, 2)), group=group, lower=np.zeros((3, 2)), upper=upper,
        vary=np.ones((3, 2), dtype=bool), scale=np.ones((3, 2)), names=names, report=True,
    )  # fmt: skip
    res = fit.result
    assert isinstance(res, lmfit.minimizer.MinimizerResult)
    assert res.method == "least_squares"
    assert fit.at_upper[2, 1] and not res.params["rate_kcp270_5"].vary
    assert res.params["amp_kcp130"].min == 0.0 and res.params["amp_kcp130"].max == 10.0
    for g in range(3):
        for j in range(2):
            assert res.params[names[g][j]].value == pytest.approx(fit.x[g, j], rel=1e-9)
    assert covariance_agrees(fit, rtol=1e-3)
    assert "rate_kcp270_5" in lmfit.fit_report(res)


@pytest.mark.parametrize("dof", [1, 2, 4, 8.83, 30, 1000])
def test_t_widening_is_the_student_t_interval_in_standard_errors(dof):
    from dockfit.identification._stats import t_widening

    want = stats.t.ppf(stats.norm.cdf(2.0), dof) / 2.0
    assert t_widening(dof) == pytest.approx(want, rel=1e-9)
    # +-2 widened standard errors cover what +-2 normal ones would with a known scale
    assert stats.t.cdf(2.0 * t_widening(dof), dof) == pytest.approx(stats.norm.cdf(2.0))


def test_t_widening_limits():
    from dockfit.identification._stats import t_widening

    assert t_widening(1e6) == pytest.approx(1.0, abs=1e-5)
    assert t_widening(4) > t_widening(8) > t_widening(100) > 1.0
    assert np.isnan(t_widening(0.0)) and np.isnan(t_widening(-1.0))
