"""The few distribution functions identification needs, in plain Python.

``scipy.stats`` costs 0.7 s to import; identification needs the normal and Student-t
quantiles (outlier thresholds), no more. The Student-t distribution is computed from the regularised incomplete beta function
(continued fraction, Numerical Recipes section 6.4); quantiles by Brent's method.
Checked against scipy in ``tests/test_identify_stats.py``.
"""

from __future__ import annotations

import math

from dockfit._optimize import brent_root

__all__ = ["norm_cdf", "norm_ppf", "student_t_cdf", "student_t_ppf", "t_widening"]


def norm_cdf(x: float) -> float:
    """Standard normal distribution function.

    Parameters
    ----------
    x : float
        Argument.

    Returns
    -------
    float
        ``P(Z <= x)``.
    """
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def norm_ppf(q: float) -> float:
    """Standard normal quantile.

    Parameters
    ----------
    q : float
        Probability in (0, 1).

    Returns
    -------
    float
        ``x`` with ``norm_cdf(x) = q``.
    """
    if not 0.0 < q < 1.0:
        raise ValueError("q must lie in (0, 1)")
    return brent_root(lambda x: norm_cdf(x) - q, -40.0, 40.0, xtol=1e-13)


def _betacf(a: float, b: float, x: float) -> float:
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 400):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        de = d * c
        h *= de
        if abs(de - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function ``I_x(a, b)``."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    lbt = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x)
    lbt += b * math.log1p(-x)
    bt = math.exp(lbt)
    if x < (a + 1.0) / (a + b + 2.0):
        return bt * _betacf(a, b, x) / a
    return 1.0 - bt * _betacf(b, a, 1.0 - x) / b


def student_t_cdf(x: float, dof: float) -> float:
    """Student-t distribution function.

    Parameters
    ----------
    x : float
        Argument.
    dof : float
        Degrees of freedom (> 0).

    Returns
    -------
    float
        ``P(T <= x)``.
    """
    if dof <= 0:
        raise ValueError("dof must be positive")
    tail = 0.5 * _betainc(0.5 * dof, 0.5, dof / (dof + x * x))
    return 1.0 - tail if x > 0 else tail


def student_t_ppf(q: float, dof: float) -> float:
    """Student-t quantile.

    Parameters
    ----------
    q : float
        Probability in (0, 1).
    dof : float
        Degrees of freedom (> 0).

    Returns
    -------
    float
        ``x`` with ``student_t_cdf(x, dof) = q``.
    """
    if not 0.0 < q < 1.0:
        raise ValueError("q must lie in (0, 1)")
    hi = 10.0
    while student_t_cdf(hi, dof) < q:
        hi *= 10.0
    lo = -hi
    while student_t_cdf(lo, dof) > q:
        lo *= 10.0
    return brent_root(lambda x: student_t_cdf(x, dof) - q, lo, hi, xtol=1e-12)


def t_widening(dof: float, sigmas: float = 2.0) -> float:
    """Widening of a standard error whose error scale was estimated with ``dof`` degrees of freedom.

    The factor ``t_{dof}(Phi(sigmas)) / sigmas``: with it, ``+- sigmas`` widened standard
    errors is the Student-t interval of the normal ``+- sigmas`` coverage (95.45 % at 2), so
    ``|estimate - truth| < 2 stderr`` holds at the nominal rate however few the degrees of
    freedom. It tends to 1 as ``dof`` grows (1.02 at 100, 1.15 at 8, 1.43 at 4).

    Parameters
    ----------
    dof : float
        Degrees of freedom of the scale estimate (> 0; may be fractional).
    sigmas : float, optional
        The interval's half-width in standard errors (default 2).

    Returns
    -------
    float
        The factor (>= 1); NaN when ``dof <= 0``.
    """
    if not dof > 0:
        return math.nan
    return max(1.0, student_t_ppf(norm_cdf(sigmas), dof) / sigmas)
