"""The few distribution functions identification needs, from ``scipy.special``.

Identification imports :mod:`scipy.optimize`, which loads :mod:`scipy.special`; its ``ndtri``,
``stdtr`` and ``stdtrit`` (Cephes) are therefore free, where :mod:`scipy.stats` would cost
0.7 s to import. These wrappers give them the scalar signatures and argument checks the
identification uses; ``tests/test_identify_stats.py`` holds them against ``scipy.stats``.
"""

from __future__ import annotations

import math

from scipy.special import ndtri, stdtr, stdtrit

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
    return float(ndtri(q))


def student_t_cdf(x: float, dof: float) -> float:
    """Student-t distribution function.

    Parameters
    ----------
    x : float
        Argument.
    dof : float
        Degrees of freedom (> 0; may be fractional).

    Returns
    -------
    float
        ``P(T <= x)``.
    """
    if dof <= 0:
        raise ValueError("dof must be positive")
    return float(stdtr(dof, x))


def student_t_ppf(q: float, dof: float) -> float:
    """Student-t quantile.

    Parameters
    ----------
    q : float
        Probability in (0, 1).
    dof : float
        Degrees of freedom (> 0; may be fractional).

    Returns
    -------
    float
        ``x`` with ``student_t_cdf(x, dof) = q``.
    """
    if not 0.0 < q < 1.0:
        raise ValueError("q must lie in (0, 1)")
    if dof <= 0:
        raise ValueError("dof must be positive")
    return float(stdtrit(dof, q))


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
