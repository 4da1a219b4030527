"""The paper's describing-function pretension ``p_eq13`` (eq. 13, the spec's amplitude).

Eq. 13 replaces the pretensioned spring by an equivalent linear spring
``k_c = k_cp + 4 k_cp p / (pi A)`` with ``A = 2 u_rel_0 sqrt(mu / k_c)``. Its ``p`` is not the
physical preload length that ``simulate`` takes (at the paper's amplitudes about twice it,
see :func:`dockfit.theory.pretensioned_impact_time_undamped`); it is reported beside the
physical ``p`` under its own name, from two sources:

* the campaign's ``k_c`` column, where given (the paper computed its Table 1 ``k_c`` from its
  design ``p``): eq. 13 fitted to that column per spring (``p_eq13_k_c``);
* the measured ``t_imp``: eq. 13 with eq. 14 (and eqs. 15-20 for its small damping term)
  fitted to the impact times (``p_eq13_t_imp``), i.e. eq. 13 fitted to the ``k_c`` that eq. 14
  inverted gives.

``p_eq13`` is the first where the campaign has ``k_c``, else the second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dockfit import theory as T  # noqa: N812
from dockfit._robust import mad_sigma
from dockfit.identification._stats import t_widening
from dockfit.identification.data import CampaignArrays
from dockfit.identification.solver import parameter_names, solve_groups

__all__ = [
    "Eq13Fit",
    "fit_eq13_k_c",
    "fit_eq13_t_imp",
    "implied_stiffness",
    "paper_impact_time",
    "paper_zeta",
]

FArr = NDArray[np.float64]
BArr = NDArray[np.bool_]

_OUTLIER = 3.0


@dataclass
class Eq13Fit:
    """Eq. 13's pretension of each spring from one source.

    Attributes
    ----------
    value : ndarray
        ``p_eq13`` per spring, m (NaN where the source has no data).
    stderr : ndarray
        Its standard error, m (NaN where it cannot be estimated).
    outliers : list of list of int
        Per spring, the cases left out as outliers of that source.
    per_case : ndarray
        Eq. 13 inverted case by case, m.
    """

    value: FArr
    stderr: FArr
    outliers: list[list[int]] = field(default_factory=list)
    per_case: FArr = field(default_factory=lambda: np.zeros(0))


def _contact(d: CampaignArrays, rows: NDArray[np.intp]) -> tuple[FArr, FArr]:
    """Contact stiffness and damping of the paper's theory: given, else rigid (eq. 18-19)."""
    k_i = np.where(np.isfinite(d.k_i[rows]), d.k_i[rows], np.inf)
    b_i = d.b_i[rows]
    frac = d.b_i_frac[rows]
    crit = np.asarray(T.contact_critical_damping(d.mu[rows], k_i), dtype=float)
    b_i = np.where(np.isfinite(b_i), b_i, np.where(np.isfinite(frac), frac * crit, np.inf))
    return k_i, b_i


def paper_zeta(d: CampaignArrays, rows: NDArray[np.intp], k_c: FArr) -> FArr:
    """Damping ratio of the paper's model (eq. 17 with eqs. 18-20) at the stiffness ``k_c``.

    Parameters
    ----------
    d : CampaignArrays
        The campaign.
    rows : ndarray of int
        Cases.
    k_c : ndarray
        Probe stiffness per case, N/m.

    Returns
    -------
    ndarray
        ``zeta``: ``b = series(b_c, b_i)`` with ``b_c`` given or eq. 20, over
        ``2 sqrt(k mu)`` with ``k = series(k_c, k_i)``.
    """
    k_i, b_i = _contact(d, rows)
    b_c = np.where(
        np.isfinite(d.b_c[rows]), d.b_c[rows], np.asarray(T.tip_critical_damping(d.m_pt[rows], k_c))
    )
    b = np.asarray(T.series_damping(b_c, b_i), dtype=float)
    k = np.asarray(T.series_stiffness(k_c, k_i), dtype=float)
    return np.asarray(T.damping_ratio(b, k, d.mu[rows]), dtype=float)


def paper_impact_time(d: CampaignArrays, rows: NDArray[np.intp], k_c: FArr) -> FArr:
    """Eq. 14's impact time ``pi / omega_d`` of the paper's model at the stiffness ``k_c``.

    Parameters
    ----------
    d : CampaignArrays
        The campaign.
    rows : ndarray of int
        Cases.
    k_c : ndarray
        Probe stiffness per case, N/m.

    Returns
    -------
    ndarray
        ``t_imp``, s.
    """
    k_i, _ = _contact(d, rows)
    k = np.asarray(T.series_stiffness(k_c, k_i), dtype=float)
    zeta = paper_zeta(d, rows, k_c)
    w_d = np.asarray(T.damped_frequency(zeta, T.natural_frequency(k, d.mu[rows])), dtype=float)
    return np.asarray(T.impact_time(w_d), dtype=float)


def implied_stiffness(d: CampaignArrays, i: int) -> float:
    """The ``k_c`` that case ``i``'s measured ``t_imp`` implies by eq. 14 (paper's damping).

    Parameters
    ----------
    d : CampaignArrays
        The campaign.
    i : int
        Case.

    Returns
    -------
    float
        N/m (NaN without ``t_imp``).
    """
    t = float(d.t_imp[i])
    rows = np.array([i])
    k_i, _ = _contact(d, rows)
    k_c = T.stiffness_from_impact_time(t, float(d.mu[i]), 0.0, float(k_i[0]))
    for _ in range(20):
        if not math.isfinite(k_c):
            return math.nan
        z = float(paper_zeta(d, rows, np.array([k_c]))[0])
        new = T.stiffness_from_impact_time(t, float(d.mu[i]), z, float(k_i[0]))
        if abs(new - k_c) <= 1e-12 * abs(k_c):
            return new
        k_c = new
    return k_c


def _fit(
    d: CampaignArrays,
    springs: list[tuple[float, list[int]]],
    use: BArr,
    target: FArr,
    sigma: FArr,
    model: str,
) -> tuple[FArr, FArr, FArr]:
    """Least squares of eq. 13 per spring: value, stderr (from ``sigma``), residual cost."""
    rows = np.flatnonzero(use)
    grp = np.zeros(len(d), dtype=np.intp)
    for s, (_, idx) in enumerate(springs):
        grp[idx] = s
    n_s = len(springs)
    k_cp = np.array([k for k, _ in springs])
    vary = np.zeros((n_s, 1), dtype=bool)
    vary[np.unique(grp[rows]), 0] = True

    def fun(X: FArr, sub: NDArray[np.intp] | None) -> FArr:
        r = rows if sub is None else rows[sub]
        p = X[grp[r], 0]
        k_c = np.asarray(
            T.equivalent_stiffness_self_consistent(k_cp[grp[r]], p, d.u0[r], d.mu[r]),
            dtype=float,
        )
        pred = k_c if model == "k_c" else paper_impact_time(d, r, k_c)
        return np.asarray((target[r] - pred) / sigma[r], dtype=float)

    fit = solve_groups(
        fun,
        np.full((n_s, 1), 1e-3),
        group=grp[rows],
        lower=np.zeros((n_s, 1)),
        upper=np.full((n_s, 1), 0.2),
        vary=vary,
        scale=np.full((n_s, 1), 1e-3),
        names=parameter_names(("p_eq13",), [k for k, _ in springs]),
    )
    val = np.where(vary[:, 0], fit.x[:, 0], np.nan)
    se = np.sqrt(np.where(fit.free[:, 0], fit.cov[:, 0, 0], np.nan))
    return val, se, fit.cost


def fit_eq13_k_c(d: CampaignArrays, springs: list[tuple[float, list[int]]]) -> Eq13Fit:
    """Eq. 13 fitted to the campaign's ``k_c`` column, per spring.

    Cases whose eq. 13 inversion lies more than 3 robust scales
    (``max(1.4826 MAD, 10 % of the median)``) from the spring's median are outliers. The
    error of the column is estimated from its scatter about the fit (``n - 1`` degrees of
    freedom; the standard error widened by their Student-t factor,
    :func:`dockfit.identification._stats.t_widening`); one case gives ``p_eq13`` without a standard
    error.

    Parameters
    ----------
    d : CampaignArrays
        The campaign.
    springs : list of (float, list of int)
        The springs.

    Returns
    -------
    Eq13Fit
        Per spring.
    """
    per_case = np.asarray(T.pretension_from_stiffness(d.k_c, d.k_cp, d.u0, d.mu), dtype=float)
    use = np.isfinite(per_case)
    outliers: list[list[int]] = []
    for _, idx in springs:
        pc = per_case[idx]
        ok = np.isfinite(pc)
        out: list[int] = []
        if ok.sum() >= 3:
            med = float(np.median(pc[ok]))
            sc = max(mad_sigma(pc[ok]), 0.1 * abs(med), 1e-6)
            out = [
                i
                for i, v in zip(idx, pc, strict=True)
                if math.isfinite(v) and abs(v - med) > _OUTLIER * sc
            ]
        outliers.append(out)
        use[out] = False
    val, se_unit, cost = _fit(d, springs, use, d.k_c, np.ones(len(d)), "k_c")
    se = np.full(len(springs), np.nan)
    for s, (_, idx) in enumerate(springs):
        n = int(use[idx].sum())
        if n >= 2 and math.isfinite(val[s]):
            se[s] = se_unit[s] * math.sqrt(float(cost[s]) / (n - 1)) * t_widening(n - 1)
    return Eq13Fit(val, se, outliers, per_case)


def fit_eq13_t_imp(
    d: CampaignArrays,
    springs: list[tuple[float, list[int]]],
    use: BArr,
    sigma: FArr,
    *,
    widening: float = 1.0,
) -> Eq13Fit:
    """Eq. 13 with eq. 14 fitted to the measured ``t_imp``, per spring.

    Parameters
    ----------
    d : CampaignArrays
        The campaign.
    springs : list of (float, list of int)
        The springs.
    use : ndarray of bool
        Cases whose ``t_imp`` enters (the physical fit's inliers).
    sigma : ndarray
        One-sigma error of each case's ``t_imp``, s (NaN: unknown, no standard error).
    widening : float, optional
        Factor on the standard errors (the Student-t widening of an estimated ``sigma``).

    Returns
    -------
    Eq13Fit
        Per spring.
    """
    ok = use & np.isfinite(d.t_imp)
    known = np.isfinite(sigma)
    val, se, _ = _fit(d, springs, ok, d.t_imp, np.where(known, sigma, 1.0), "t_imp")
    se = se * widening
    for s, (_, idx) in enumerate(springs):
        if not known[[i for i in idx if ok[i]]].all():
            se[s] = math.nan
    k_c = np.array([implied_stiffness(d, i) for i in range(len(d))])
    per_case = np.asarray(T.pretension_from_stiffness(k_c, d.k_cp, d.u0, d.mu), dtype=float)
    return Eq13Fit(val, se, [[] for _ in springs], per_case)
