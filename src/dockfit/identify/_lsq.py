"""Bounded Levenberg-Marquardt for many small independent least-squares problems at once.

Identification fits a few parameters per spring (the pretension, the damping and perhaps
``k_cp``) to that spring's cases, for every spring of a campaign and again for every fold of
the cross-validation. The problems are independent, so they are solved in lockstep: one call
of the residual function evaluates every spring, the Jacobian of all springs comes from one
perturbation per parameter kind (each residual depends on its own group's parameters only),
and the normal equations are small batched ``P x P`` systems. numpy only (no scipy, no
lmfit import on the command's start-up path).

Bounds are handled by projection with an active set: a parameter on its bound whose
gradient pushes it outwards is held there (and reported as such).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["GroupFit", "solve_groups"]

FArr = NDArray[np.float64]
BArr = NDArray[np.bool_]
IArr = NDArray[np.intp]

#: ``fun(X, rows) -> r``: whitened residuals for the parameters X (G, P): all M of them when
#: ``rows`` is None, else only the residuals ``rows`` (an index array into the M).
Residuals = Callable[[FArr, IArr | None], FArr]


@dataclass
class GroupFit:
    """Solution of :func:`solve_groups`.

    Attributes
    ----------
    x : ndarray (G, P)
        Parameters.
    residual : ndarray (M,)
        Whitened residuals at ``x``.
    jac : ndarray (M, P)
        Jacobian of each residual with respect to its own group's parameters.
    cost : ndarray (G,)
        Sum of squared residuals per group.
    free : ndarray of bool (G, P)
        Parameters that were varied and did not end on a bound.
    at_lower, at_upper : ndarray of bool (G, P)
        Varied parameters held on their lower / upper bound.
    cov : ndarray (G, P, P)
        Covariance of the free parameters (``(J^T J)^-1`` of the whitened problem), zero
        rows and columns elsewhere; NaN where the free block is singular.
    singular : ndarray of bool (G,)
        Groups whose free block could not be inverted (parameters not identifiable).
    nfev : int
        Residual evaluations (all groups at once count as one).
    """

    x: FArr
    residual: FArr
    jac: FArr
    cost: FArr
    free: BArr
    at_lower: BArr
    at_upper: BArr
    cov: FArr
    singular: BArr
    nfev: int


def _cost(r: FArr, group: IArr, n_groups: int) -> FArr:
    c = np.bincount(group, weights=np.where(np.isfinite(r), r * r, np.inf), minlength=n_groups)
    return np.asarray(c, dtype=float)


def _jacobian(
    fun: Residuals, x: FArr, r0: FArr, group: IArr, vary: BArr, step: FArr, rows: IArr
) -> tuple[FArr, int]:
    """Forward differences, one evaluation per parameter kind for all groups (rows only)."""
    n_par = x.shape[1]
    jac = np.zeros((r0.size, n_par))
    nfev = 0
    for j in range(n_par):
        if not vary[:, j].any():
            continue
        h = np.where(vary[:, j], step[:, j], 0.0)
        xp = x.copy()
        xp[:, j] += h
        rp = fun(xp, rows)
        nfev += 1
        hm = h[group[rows]]
        with np.errstate(divide="ignore", invalid="ignore"):
            jac[rows, j] = np.where(hm != 0, (rp - r0[rows]) / np.where(hm != 0, hm, 1.0), 0.0)
    return np.where(np.isfinite(jac), jac, 0.0), nfev


def _normal(jac: FArr, r: FArr, group: IArr, n_groups: int) -> tuple[FArr, FArr]:
    n_par = jac.shape[1]
    outer = jac[:, :, None] * jac[:, None, :]
    a = np.zeros((n_groups, n_par, n_par))
    np.add.at(a, group, outer)
    g = np.zeros((n_groups, n_par))
    np.add.at(g, group, jac * np.where(np.isfinite(r), r, 0.0)[:, None])
    return a, g


def _solve_free(a: FArr, rhs: FArr, free: BArr) -> FArr:
    """Solve ``a d = rhs`` on each group's free parameters (zeros elsewhere)."""
    n_par = a.shape[1]
    eye = np.eye(n_par)
    fm = free[:, :, None] & free[:, None, :]
    aa = np.where(fm, a, 0.0) + np.where(free[:, :, None], 0.0, eye)
    bb = np.where(free, rhs, 0.0)
    try:
        d = np.linalg.solve(aa, bb[..., None])[..., 0]
    except np.linalg.LinAlgError:
        d = np.einsum("gij,gj->gi", np.linalg.pinv(aa), bb)
    return np.where(free, d, 0.0)


def _active(x: FArr, lo: FArr, hi: FArr, grad: FArr, vary: BArr) -> tuple[BArr, BArr]:
    span = np.maximum(np.abs(x), 1.0) * 1e-12
    at_lo = vary & (x <= lo + span) & (grad >= 0)
    at_hi = vary & (x >= hi - span) & (grad <= 0)
    return at_lo, at_hi


def solve_groups(
    fun: Residuals,
    x0: FArr,
    *,
    group: IArr,
    lower: FArr,
    upper: FArr,
    vary: BArr,
    scale: FArr,
    max_iter: int = 60,
    xtol: float = 1e-10,
    ftol: float = 1e-12,
) -> GroupFit:
    """Minimise each group's sum of squared residuals within bounds.

    Parameters
    ----------
    fun : callable
        ``fun(X, rows) -> r``: the whitened residuals for parameters ``X`` (G, P), all ``M``
        for ``rows=None``, else those of the index array ``rows``. Residual ``m`` may depend
        on the parameters of group ``group[m]`` only (groups already solved are not
        evaluated again).
    x0 : ndarray (G, P)
        Start (clipped into the bounds).
    group : ndarray of int (M,)
        Group of each residual.
    lower, upper : ndarray (G, P)
        Bounds.
    vary : ndarray of bool (G, P)
        Parameters to fit (the others stay at ``x0``).
    scale : ndarray (G, P)
        Typical size of each parameter (finite-difference steps and convergence).
    max_iter : int, optional
        Iteration limit.
    xtol, ftol : float, optional
        Convergence on the step (relative to ``scale``), and on the relative cost reduction
        (achieved, or predicted by the Gauss-Newton model).

    Returns
    -------
    GroupFit
        The solution, Jacobian and covariance.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    n_groups = x.shape[0]
    step = 1e-7 * np.maximum(np.abs(x), scale)
    r = fun(x, None)
    nfev = 1
    cost = _cost(r, group, n_groups)
    lam = np.full(n_groups, 1e-3)
    done: BArr = np.asarray(~vary.any(axis=1), dtype=bool)
    for _ in range(max_iter):
        if bool(done.all()):
            break
        step = 1e-7 * np.maximum(np.abs(x), scale)
        rows = np.flatnonzero(~done[group])  # only the groups still being solved
        jac, n = _jacobian(fun, x, r, group, vary & ~done[:, None], step, rows)
        nfev += n
        a, g = _normal(jac, r, group, n_groups)
        at_lo, at_hi = _active(x, lower, upper, g, vary)
        free = vary & ~at_lo & ~at_hi & ~done[:, None]
        diag = np.einsum("gii->gi", a)
        damp = lam[:, None] * np.maximum(diag, 1e-12 * np.max(diag, axis=1, initial=1e-30)[:, None])
        aa = a + np.einsum("gi,ij->gij", damp, np.eye(x.shape[1]))
        d = _solve_free(aa, -g, free)
        x_new = np.clip(x + d, lower, upper)
        # the Gauss-Newton model's reduction of the cost: nothing left to gain -> converged
        dd = x_new - x
        pred = -(2.0 * np.einsum("gi,gi->g", g, dd) + np.einsum("gi,gij,gj->g", dd, a, dd))
        done |= pred <= ftol * np.maximum(cost, 1e-300)
        rows = np.flatnonzero(~done[group])
        r_new = r.copy()
        r_new[rows] = fun(x_new, rows)
        nfev += 1
        cost_new = _cost(r_new, group, n_groups)
        better = (cost_new <= cost) & ~done & np.isfinite(cost_new)
        moved = np.abs(x_new - x) / scale
        small_step = np.all(moved <= xtol, axis=1)
        small_gain = np.abs(cost - cost_new) <= ftol * np.maximum(cost, 1e-300)
        x = np.where(better[:, None], x_new, x)
        keep = better[group]
        r = np.where(keep, r_new, r)
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, np.maximum(lam / 3.0, 1e-12), np.minimum(lam * 4.0, 1e12))
        done |= (
            (better & (small_step | small_gain)) | (~better & (lam >= 1e12)) | (~free.any(axis=1))
        )
        done |= ~better & small_step
    step = 1e-6 * np.maximum(np.abs(x), scale)
    jac = _central_jacobian(fun, x, group, vary, step)
    nfev += 2 * int(vary.any(axis=0).sum())
    a, g = _normal(jac, r, group, n_groups)
    # converged on a bound: held there (any inward gradient left is below the tolerance)
    span = np.maximum(np.abs(x), 1.0) * 1e-12
    at_lo = vary & (x <= lower + span)
    at_hi = vary & (x >= upper - span) & ~at_lo
    free = vary & ~at_lo & ~at_hi
    cov, singular = _covariance(a, free)
    return GroupFit(
        x=x,
        residual=r,
        jac=jac,
        cost=cost,
        free=free,
        at_lower=at_lo,
        at_upper=at_hi,
        cov=cov,
        singular=singular,
        nfev=nfev,
    )


def _central_jacobian(fun: Residuals, x: FArr, group: IArr, vary: BArr, step: FArr) -> FArr:
    """Central differences, all residuals."""
    n_par = x.shape[1]
    jac = np.zeros((group.size, n_par))
    for j in range(n_par):
        if not vary[:, j].any():
            continue
        h = np.where(vary[:, j], step[:, j], 0.0)
        xp, xm = x.copy(), x.copy()
        xp[:, j] += h
        xm[:, j] -= h
        rp, rm = fun(xp, None), fun(xm, None)
        hm = h[group]
        with np.errstate(divide="ignore", invalid="ignore"):
            col = np.where(hm != 0, (rp - rm) / (2.0 * np.where(hm != 0, hm, 1.0)), 0.0)
        jac[:, j] = np.where(np.isfinite(col), col, 0.0)
    return jac


def _covariance(a: FArr, free: BArr) -> tuple[FArr, BArr]:
    """``(J^T J)^-1`` on each group's free block (equilibrated), NaN where singular."""
    n_par = a.shape[1]
    eye = np.eye(n_par)
    fm = free[:, :, None] & free[:, None, :]
    d = np.sqrt(np.clip(np.einsum("gii->gi", a), 0.0, None))
    bad = np.any(free & ~(d > 0), axis=1) | ~np.all(np.isfinite(a), axis=(1, 2))
    dd = np.where(free & (d > 0), d, 1.0)
    corr = np.where(fm, a / (dd[:, :, None] * dd[:, None, :]), 0.0) + np.where(
        free[:, :, None], 0.0, eye
    )
    corr = np.where(np.isfinite(corr), corr, 0.0) + np.where(bad[:, None, None], eye, 0.0)
    cond = np.linalg.cond(corr)
    singular = bad | ~(cond < 1e12)
    safe = np.where(singular[:, None, None], eye, corr)
    inv = np.linalg.inv(safe) / (dd[:, :, None] * dd[:, None, :])
    cov = np.where(fm, inv, 0.0)
    cov = np.where(singular[:, None, None] & fm, np.nan, cov)
    none = ~free.any(axis=1)
    singular &= ~none
    return cov, singular
