"""One-sided bounds of parameters that the fit left on a limit (profile chi-square)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from dockfit._optimize import brent_root
from dockfit.identification._stats import student_t_ppf
from dockfit.identification.problem import Problem

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.identification.fit import PassiveFit

__all__ = ["ONE_SIDED_95", "profile_bound"]

#: chi-square rise of a one-sided 95 % bound (1.645 ** 2).
ONE_SIDED_95 = 1.6448536269514722**2


def profile_bound(pf: PassiveFit, s: int, j: int) -> float:
    """One-sided 95 % bound of a parameter that ended on its lower bound.

    The value above the bound where the profile chi-square (the other parameters of the
    spring re-fitted) rises by ``1.645**2`` above its minimum on the bound: an upper bound that
    the data set on the parameter. With an error scale estimated from the scatter the rise is
    the square of the one-sided 95 % Student-t quantile of its degrees of freedom.

    Parameters
    ----------
    pf : PassiveFit
        The fit.
    s : int
        Spring.
    j : int
        Parameter column.

    Returns
    -------
    float
        The bound (NaN if the chi-square never rises that much within the allowed range).
    """
    prob = pf.problem
    c0 = float(pf.lsq.cost[s])
    nz = pf.noise[pf.quantity(j)]
    rise_95 = (
        ONE_SIDED_95
        if nz.source == "stderr" or not nz.dof > 0
        else student_t_ppf(0.95, nz.dof) ** 2
    )
    lo, hi = float(pf.lower[s, j]), float(pf.upper[s, j])
    vary = np.zeros_like(prob.vary)
    vary[s] = prob.vary[s]
    vary[s, j] = False
    sub = Problem(
        prob.model, prob.meas, prob.use, prob.sigma, prob.defect_m, pf.x, prob.lower,
        prob.upper, vary, prob.scale, prob.names,
    )  # fmt: skip

    def rise(v: float) -> float:
        x = pf.x.copy()
        x[s, j] = v
        fit = sub.solve(x)
        return float(fit.cost[s]) - c0 - rise_95

    jac = pf.lsq.jac[pf.lsq_groups == s, j] if pf.lsq_groups.size else np.zeros(0)
    a = float(np.sum(jac**2))
    step = 1.0 / math.sqrt(a) if a > 0 else float(prob.scale[s, j])
    v = lo + min(step, hi - lo)
    for _ in range(60):
        if rise(v) > 0:
            break
        if v >= hi:
            return math.nan
        v = min(lo + 2.0 * (v - lo), hi)
    else:
        return math.nan
    return brent_root(rise, lo, v, xtol=1e-3 * max(step, 1e-12), rtol=1e-4)
