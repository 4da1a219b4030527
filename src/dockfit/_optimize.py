"""The hand-written optimisers: a bracketed root, a bounded 1-D minimum, nonlinear least squares.

:func:`brent_root` (Brent's method, as :func:`scipy.optimize.brentq`) and
:func:`golden_minimize` (golden-section search) serve the simulator, the theory, the design
search and the identification; :func:`levenberg_marquardt` (as
``scipy.optimize.least_squares(method="lm")``, with a forward-difference Jacobian) fits the
force pulse of ``dockfit analyze`` (:mod:`dockfit.analysis.pulse`).

Why by hand: the command-line start-up of ``dockfit simulate`` / ``design`` / ``sweep`` /
``analyze`` imports numpy only, and the import of :mod:`scipy.optimize` alone would add
0.3-0.5 s to each. These are the classic algorithms (Brent 1973, "Algorithms for
Minimization without Derivatives"; Levenberg 1944, Marquardt 1963), and the tests
(``tests/test_optimize.py``) hold each against its scipy counterpart.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["brent_root", "golden_minimize", "levenberg_marquardt"]

FloatArray = NDArray[np.float64]

#: A step below this, relative to ``x`` in the Jacobian's column norms (MINPACK's scaling),
#: does not move ``x`` beyond rounding (the square root of the machine epsilon).
_XTOL = float(np.finfo(float).eps) ** 0.5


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


def levenberg_marquardt(
    fun: Callable[[FloatArray], FloatArray],
    x0: FloatArray,
    *,
    steps: FloatArray,
    max_iter: int = 100,
    tol: float = 1e-10,
) -> tuple[FloatArray, FloatArray, float, bool]:
    """Minimise ``sum(fun(x)**2)`` by Levenberg–Marquardt with a forward-difference Jacobian.

    Each iteration tries up to 12 damped Gauss-Newton steps, raising the damping after each
    one that does not lower the cost, and takes the first that does. It stops when a step
    lowers the cost by less than ``tol`` (relative), when no step tried lowers it (a stall),
    or after ``max_iter`` iterations; in every case it returns the best point found.

    Parameters
    ----------
    fun : callable
        Residual vector as a function of the parameters.
    x0 : ndarray
        Start.
    steps : ndarray
        Forward-difference step per parameter.
    max_iter : int, optional
        Iteration limit.
    tol : float, optional
        Relative cost decrease at which to stop: converged.

    Returns
    -------
    x : ndarray
        Solution.
    J : ndarray
        Jacobian of the residuals at ``x``.
    cost : float
        ``sum(r**2)`` at ``x``.
    converged : bool
        True when a step lowered the cost by less than ``tol`` (relative), or when no step
        lowers it and the linear model promises no more than that either, or its step does
        not move ``x`` beyond rounding (the minimum, to rounding; a zero residual). False when
        ``max_iter`` is reached, and at a stall short of a minimum (no step tried lowers the
        cost although the linear model promises a decrease): a stall is not convergence.
    """

    def jac(x: FloatArray, r0: FloatArray) -> FloatArray:
        # forward differences: one residual evaluation per parameter
        cols = []
        for i, h in enumerate(steps):
            xp = x.copy()
            xp[i] += h
            cols.append((fun(xp) - r0) / h)
        return np.stack(cols, axis=1)

    x = np.asarray(x0, dtype=float).copy()
    r = fun(x)
    cost = float(r @ r)
    lam = 1e-3
    converged = False
    J = jac(x, r)
    for _ in range(max_iter):
        g = J.T @ r
        A = J.T @ J
        d = np.diag(A).copy()
        d[d <= 0] = 1e-12
        improved = False
        promised, tiny = math.nan, False  # what the linear model says of the first step
        for _inner in range(12):
            try:
                delta = np.linalg.solve(A + lam * np.diag(d), -g)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            if math.isnan(promised):
                rl = r + J @ delta
                promised = (cost - float(rl @ rl)) / max(cost, 1e-300)
                D = np.sqrt(d)
                tiny = float(np.linalg.norm(D * delta)) <= _XTOL * float(np.linalg.norm(D * x))
            xn = x + delta
            rn = fun(xn)
            cn = float(rn @ rn)
            if math.isfinite(cn) and cn < cost:
                rel = (cost - cn) / max(cost, 1e-300)
                x, r, cost = xn, rn, cn
                lam = max(lam / 3, 1e-12)
                improved = True
                if rel < tol:
                    converged = True
                break
            lam *= 4
        if not improved:  # a stall: converged only if no decrease or no step was to be had
            converged = promised < tol or tiny
            break
        J = jac(x, r)
        if converged:
            break
    return x, J, cost, converged
