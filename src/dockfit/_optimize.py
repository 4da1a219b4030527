"""Scalar root finding and bounded minimisation in plain Python.

The simulator and the design search need a bracketed root (Brent's method) and a bounded
1-D maximum many times, but not the rest of :mod:`scipy.optimize`, whose import alone costs
0.3-0.5 s of every ``dockfit simulate`` / ``design`` / ``sweep`` start-up. These are the
classic algorithms (Brent 1973, "Algorithms for Minimization without Derivatives"), tested
against scipy in ``tests/test_optimize.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["brent_root", "golden_minimize"]


def brent_root(
    f: Callable[[float], float],
    a: float,
    b: float,
    *,
    xtol: float = 1e-14,
    rtol: float = 1e-15,
    maxiter: int = 200,
) -> float:
    """Find a root of ``f`` in ``[a, b]`` by Brent's method (as ``scipy.optimize.brentq``).

    Parameters
    ----------
    f : callable
        Continuous function with ``f(a)`` and ``f(b)`` of opposite signs (or one zero).
    a, b : float
        The bracket.
    xtol, rtol : float, optional
        Absolute and relative tolerance on the root.
    maxiter : int, optional
        Iteration limit.

    Returns
    -------
    float
        The root, within ``xtol + rtol * |root|``.

    Raises
    ------
    ValueError
        If ``f(a)`` and ``f(b)`` have the same sign.
    """
    fa, fb = f(a), f(b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa > 0) == (fb > 0):
        raise ValueError("f(a) and f(b) must have opposite signs")
    c, fc = a, fa
    d = e = b - a
    for _ in range(maxiter):
        if (fb > 0) == (fc > 0):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = 2.0 * rtol * abs(b) + 0.5 * xtol
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            return b
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:  # secant
                p = 2.0 * m * s
                q = 1.0 - s
            else:  # inverse quadratic interpolation
                q = fa / fc
                r = fb / fc
                p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * m * q - abs(tol * q), abs(e * q)):
                e, d = d, p / q
            else:
                d = e = m
        else:
            d = e = m
        a, fa = b, fb
        b = b + (d if abs(d) > tol else math.copysign(tol, m))
        fb = f(b)
    return b


def golden_minimize(
    f: Callable[[float], float], lo: float, hi: float, *, xatol: float = 1e-12
) -> float:
    """Minimise a unimodal ``f`` on ``[lo, hi]`` by golden-section search.

    Parameters
    ----------
    f : callable
        Function, unimodal on the interval.
    lo, hi : float
        The interval (``lo < hi``).
    xatol : float, optional
        Absolute tolerance on the minimiser.

    Returns
    -------
    float
        The minimiser, within ``xatol``.
    """
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c = b - invphi * (b - a)
    d = a + invphi * (b - a)
    fc, fd = f(c), f(d)
    while b - a > xatol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - invphi * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + invphi * (b - a)
            fd = f(d)
    return 0.5 * (a + b)
