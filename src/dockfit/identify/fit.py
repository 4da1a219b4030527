"""Fit the passive pretensioned spring per spring: ``p``, ``b_c`` (and ``k_cp``) with errors.

Per spring (one distinct nominal ``k_cp``) the parameters ``p`` and ``b_c`` (and ``k_cp`` with
``free_k_cp``) are fitted jointly to the spring's measured ``t_imp`` and ``u_rel_f`` with the
model of :mod:`dockfit.identify.model`; all springs are solved in lockstep
(:func:`dockfit.identify._lsq.solve_groups`).

Noise model, per measured quantity (``t_imp``, ``u_rel_f``): the campaign's ``*_stderr`` column
where given, scaled up by the campaign's scale factor ``S = max(1, sqrt(chi2 / nu))`` when the
scatter about the model exceeds it (the Particle Data Group's rule); where not given, one
absolute error common to the campaign, estimated from the scatter of the residuals
(``nu = sum(1 - h)``, ``h`` the leverages). A given ``u_rel_0_stderr`` is propagated into each
residual (effective variance). Outliers: deletion residuals ``r / sqrt(1 - h)`` beyond 3 sigma
(known errors) or the Student-t quantile of the same tail probability (scale from the
scatter), flagged one at a time per spring and quantity, a minority at most; flagged
measurements are left out of the final fit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dockfit import theory as T  # noqa: N812
from dockfit.identify._lsq import GroupFit, solve_groups
from dockfit.identify._stats import norm_cdf, student_t_ppf
from dockfit.identify.data import CampaignArrays, spring_groups
from dockfit.identify.model import IDX_B_C, IDX_P, Defect, PassiveModel, damping_limit
from dockfit.warn import warn

__all__ = [
    "OUTLIER_SIGMA",
    "QUANTITIES",
    "Measurements",
    "NoiseEstimate",
    "PassiveFit",
    "fit_passive",
]

FArr = NDArray[np.float64]
BArr = NDArray[np.bool_]
IArr = NDArray[np.intp]

#: Residual (in sigma) beyond which a measurement is an outlier (known errors).
OUTLIER_SIGMA: float = 3.0
#: The measured quantities the spring fit uses (kind 0 and 1 of :class:`Measurements`).
QUANTITIES: tuple[str, str] = ("t_imp", "u_rel_f")
_P_MAX = 0.1  # m
_DEFECT_ROUNDS = 6
_DEFECT_TOL = 1e-2  # parameter change (in standard errors) that ends the defect rounds


@dataclass
class Measurements:
    """The measured values a spring fit uses, one row per (case, quantity).

    Attributes
    ----------
    case : ndarray of int
        Case of each measurement.
    kind : ndarray of int
        0 = ``t_imp``, 1 = ``u_rel_f``.
    y : ndarray
        Measured values (s, m/s).
    se : ndarray
        Given standard errors (NaN where not given).
    spring : ndarray of int
        Spring of each measurement.
    """

    case: IArr
    kind: IArr
    y: FArr
    se: FArr
    spring: IArr

    @classmethod
    def of(cls, d: CampaignArrays, spring_of_case: IArr) -> Measurements:
        """Collect the finite ``t_imp`` and ``u_rel_f`` of a campaign.

        Parameters
        ----------
        d : CampaignArrays
            The campaign.
        spring_of_case : ndarray of int
            Spring of each case.

        Returns
        -------
        Measurements
            Ordered by case, ``t_imp`` before ``u_rel_f``.
        """
        case, kind, y, se = [], [], [], []
        for i in range(len(d)):
            for k, (v, s) in enumerate(((d.t_imp[i], d.se_t_imp[i]), (d.uf[i], d.se_uf[i]))):
                if math.isfinite(float(v)):
                    case.append(i)
                    kind.append(k)
                    y.append(float(v))
                    se.append(float(s) if math.isfinite(float(s)) and s > 0 else math.nan)
        c = np.asarray(case, dtype=np.intp)
        return cls(
            case=c,
            kind=np.asarray(kind, dtype=np.intp),
            y=np.asarray(y, dtype=float),
            se=np.asarray(se, dtype=float),
            spring=np.asarray(spring_of_case, dtype=np.intp)[c] if c.size else c,
        )

    def __len__(self) -> int:
        return int(self.case.size)


@dataclass
class NoiseEstimate:
    """The measurement-error model of one quantity.

    Attributes
    ----------
    source : str
        ``"stderr"`` (the campaign's columns), ``"scatter"`` (estimated from the residuals),
        ``"stderr + scatter"`` (both), or ``"unknown"`` (too few degrees of freedom).
    scale : float
        The common absolute error where estimated (s or m/s), NaN otherwise.
    factor : float
        The scale factor applied to the given standard errors (1 when they explain the
        scatter).
    dof : float
        Degrees of freedom of the scatter, ``sum(1 - h)`` over the inliers.
    chi2 : float
        Sum of squared whitened residuals of the inliers.
    """

    source: str
    scale: float = math.nan
    factor: float = 1.0
    dof: float = 0.0
    chi2: float = math.nan

    @property
    def known(self) -> bool:
        """Whether the errors of this quantity are known (given or estimable).

        Returns
        -------
        bool
            False for ``"unknown"``.
        """
        return self.source != "unknown"


@dataclass
class PassiveFit:
    """Result of :func:`fit_passive`.

    Attributes
    ----------
    k_cp_nominal : list of float
        Nominal ``k_cp`` of each spring (row of ``x``).
    cases : list of list of int
        Cases of each spring.
    x : ndarray (n_springs, 3)
        ``p``, ``b_c``, ``k_cp``.
    vary : ndarray of bool (n_springs, 3)
        Parameters that the data could determine (fitted).
    lower, upper : ndarray (n_springs, 3)
        Bounds.
    lsq : GroupFit
        The final least-squares solution (residuals, Jacobian, covariance).
    meas : Measurements
        The measurements.
    sigma : ndarray
        One-sigma error of each measurement used in the final fit (effective variance).
    inlier : ndarray of bool
        Measurements used in the final fit (False: flagged outliers).
    z_deletion : ndarray
        Deletion residuals (sigma) of every measurement against the final fit (outliers:
        against the fit without them).
    noise : dict of str to NoiseEstimate
        Per quantity.
    defect : Defect
        Simulator minus closed form at ``x``.
    t_sim, u_sim : ndarray
        The simulator's impact time and separation speed of every case at ``x`` (the round
        trip); NaN without simulation.
    model : PassiveModel
        The model.
    simulated : bool
        Whether the simulator corrected the closed form.
    """

    k_cp_nominal: list[float]
    cases: list[list[int]]
    x: FArr
    vary: BArr
    lower: FArr
    upper: FArr
    lsq: GroupFit
    meas: Measurements
    sigma: FArr
    inlier: BArr
    z_deletion: FArr
    noise: dict[str, NoiseEstimate]
    defect: Defect
    t_sim: FArr
    u_sim: FArr
    model: PassiveModel
    simulated: bool
    fitted_prediction: tuple[FArr, FArr]
    problem: _Problem = field(repr=False)

    @property
    def lsq_groups(self) -> IArr:
        """Spring of each residual of :attr:`lsq` (the inlier measurements).

        Returns
        -------
        ndarray of int
            One entry per row of ``lsq.jac``.
        """
        return np.asarray(self.meas.spring[self.inlier], dtype=np.intp)

    def stderr(self, s: int, j: int) -> float:
        """Standard error of parameter ``j`` of spring ``s`` (NaN where not free or unknown).

        Parameters
        ----------
        s : int
            Spring.
        j : int
            Parameter column.

        Returns
        -------
        float
            The standard error.
        """
        if not self.lsq.free[s, j] or self.lsq.singular[s]:
            return math.nan
        q = "u_rel_f" if j == IDX_B_C else "t_imp"
        if not self.noise[q].known:
            return math.nan
        v = float(self.lsq.cov[s, j, j])
        return math.sqrt(v) if math.isfinite(v) and v > 0 else math.nan


# --- helpers --------------------------------------------------------------------------------


def _initial(d: CampaignArrays, idx: list[int], k_cp: float) -> tuple[float, float]:
    t = d.t_imp[idx]
    ok = np.isfinite(t)
    p0 = 1e-3
    if ok.any():
        ps = np.asarray(
            T.pretension_from_impact_time(t[ok], k_cp, d.u0[idx][ok], d.mu_slow[idx][ok]),
            dtype=float,
        )
        ps = ps[np.isfinite(ps)]
        if ps.size:
            p0 = float(np.clip(np.median(ps), 0.0, 0.05))
    e = d.uf[idx] / d.u0[idx]
    e = e[np.isfinite(e) & (e > 0)]
    # the logarithmic decrement of a half cycle: a start good enough for the fit
    le = np.log(np.clip(e, 1e-6, 1.0))
    zs = -le / np.sqrt(np.pi**2 + le**2)
    mu = d.mu_slow[idx]
    b_lim = damping_limit(k_cp, mu)
    b0 = float(np.median(T.tip_critical_damping(d.m_pt[idx], k_cp)))
    zs = zs[np.isfinite(zs)]
    if zs.size:
        b0 = float(np.median(2.0 * zs * np.sqrt(k_cp * float(np.median(mu)))))
    return p0, float(np.clip(b0, 0.0, 0.5 * b_lim))


@dataclass
class _Problem:
    """Everything fixed during one least-squares solve."""

    model: PassiveModel
    meas: Measurements
    use: BArr
    sigma: FArr
    defect_m: FArr
    x0: FArr
    lower: FArr
    upper: FArr
    vary: BArr
    scale: FArr

    def predict(self, X: FArr) -> FArr:
        t, u = self.model.closed_form(X)
        m = self.meas
        return np.where(m.kind == 0, t[m.case], u[m.case]) + self.defect_m

    def solve(self, x0: FArr | None = None) -> GroupFit:
        m = self.meas
        sel = np.flatnonzero(self.use)
        y, sig, grp = m.y[sel], self.sigma[sel], m.spring[sel]
        has = np.zeros(self.x0.shape[0], dtype=bool)
        has[grp] = True
        vary = self.vary & has[:, None]

        def fun(X: FArr) -> FArr:
            return np.asarray((y - self.predict(X)[sel]) / sig, dtype=float)

        return solve_groups(
            fun,
            self.x0 if x0 is None else x0,
            group=grp,
            lower=self.lower,
            upper=self.upper,
            vary=vary,
            scale=self.scale,
        )


def _hat(fit: GroupFit, grp: IArr) -> FArr:
    """Leverage of each residual of a fit: ``h = J_m C J_m^T`` (whitened)."""
    cov = np.where(np.isfinite(fit.cov), fit.cov, 0.0)
    h = np.einsum("mi,mij,mj->m", fit.jac, cov[grp], fit.jac)
    return np.asarray(np.clip(h, 0.0, 1.0), dtype=float)


def _deletion_z(prob: _Problem, fit: GroupFit) -> tuple[FArr, FArr]:
    """Deletion residuals and leverages of every measurement (NaN where undefined).

    For a measurement outside the fit (an outlier) the residual is against the fit without
    it, and its variance includes the prediction's: ``z = r / sqrt(1 + J C J^T)``.
    """
    m = prob.meas
    r_all = (m.y - prob.predict(fit.x)) / prob.sigma
    sel = np.flatnonzero(prob.use)
    h_in = _hat(fit, m.spring[sel])
    z = np.full(len(m), np.nan)
    h = np.full(len(m), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        z[sel] = np.where(h_in < 1 - 1e-9, r_all[sel] / np.sqrt(1.0 - h_in), np.nan)
    h[sel] = h_in
    out = np.flatnonzero(~prob.use)
    if out.size:
        # Jacobian of the left-out predictions
        jac = _jac_of(prob, fit.x, out)
        cov = np.where(np.isfinite(fit.cov), fit.cov, 0.0)
        v = np.einsum("mi,mij,mj->m", jac, cov[m.spring[out]], jac)
        z[out] = r_all[out] / np.sqrt(1.0 + np.clip(v, 0.0, None))
    return z, h


def _jac_of(prob: _Problem, X: FArr, rows: IArr) -> FArr:
    """Whitened Jacobian of the predictions ``rows`` (finite differences)."""
    base = prob.predict(X)[rows]
    jac = np.zeros((rows.size, X.shape[1]))
    for j in range(X.shape[1]):
        h = 1e-6 * np.maximum(np.abs(X[:, j]), prob.scale[:, j])
        xp = X.copy()
        xp[:, j] += np.where(prob.vary[:, j], h, 0.0)
        hm = np.where(prob.vary[:, j], h, np.inf)[prob.meas.spring[rows]]
        jac[:, j] = (prob.predict(xp)[rows] - base) / hm
    return -jac / prob.sigma[rows, None]


def _effective_sigma(
    model: PassiveModel, meas: Measurements, base: FArr, X: FArr, defect_m: FArr
) -> FArr:
    """Add the propagated error of the measured ``u_rel_0`` to each measurement's error."""
    d = model.d
    se0 = d.se_u0[meas.case]
    if not np.isfinite(se0).any():
        return base
    h = 1e-6 * d.u0
    tp, up = model.closed_form(X, d.u0 + h)
    tm, um = model.closed_form(X, d.u0 - h)
    dt, du = (tp - tm) / (2 * h), (up - um) / (2 * h)
    g = np.where(meas.kind == 0, dt[meas.case], du[meas.case])
    extra = np.where(np.isfinite(se0) & np.isfinite(g), g * se0, 0.0)
    return np.asarray(np.sqrt(base**2 + extra**2), dtype=float)


def _robust_scale(z: FArr, groups: list[FArr]) -> float | None:
    """1.4826 median |z| of the deletion residuals, each group without its worst when >= 3."""
    vals: list[float] = []
    for g in groups:
        g = g[np.isfinite(g)]
        if g.size >= 3:
            g = g[np.argsort(np.abs(g))][:-1]
        vals += [float(v) for v in g]
    if len(vals) < 2:
        return None
    return max(1.4826 * float(np.median(np.abs(vals))), 1e-12)


def _threshold(nz: NoiseEstimate) -> float:
    """Outlier threshold in sigma: 3 for known errors, the Student-t quantile otherwise."""
    if nz.source == "stderr" or nz.dof < 1:
        return OUTLIER_SIGMA
    return student_t_ppf(norm_cdf(OUTLIER_SIGMA), nz.dof)


# --- the fit --------------------------------------------------------------------------------


class _Fitter:
    """One identification of the passive spring (all springs), with its noise model."""

    def __init__(
        self,
        d: CampaignArrays,
        *,
        free_k_cp: bool,
        defect: Defect | None,
        simulate: bool,
        on_sim: Callable[[], None] | None,
        start: dict[float, FArr] | None = None,
    ) -> None:
        self.d = d
        self.start = start or {}
        self.free_k_cp = free_k_cp
        self.simulate = simulate
        self.on_sim = on_sim
        groups = spring_groups(d)
        self.k_nom = [k for k, _ in groups]
        self.cases = [idx for _, idx in groups]
        spring = np.zeros(len(d), dtype=np.intp)
        for s, idx in enumerate(self.cases):
            spring[idx] = s
        self.model = PassiveModel(d, spring)
        self.meas = Measurements.of(d, spring)
        self.defect = defect if defect is not None else Defect.zero(len(d))
        self._setup_parameters()
        self._setup_noise()

    # -- set-up ---------------------------------------------------------------------------

    def _setup_parameters(self) -> None:
        n_s = len(self.k_nom)
        d, m = self.d, self.meas
        x0 = np.zeros((n_s, 3))
        lo = np.zeros((n_s, 3))
        hi = np.zeros((n_s, 3))
        vary = np.zeros((n_s, 3), dtype=bool)
        scale = np.zeros((n_s, 3))
        for s, (k, idx) in enumerate(zip(self.k_nom, self.cases, strict=True)):
            if k in self.start:
                p0, b0 = float(self.start[k][IDX_P]), float(self.start[k][IDX_B_C])
            else:
                p0, b0 = _initial(d, idx, k)
            has_t = bool(np.any((m.spring == s) & (m.kind == 0)))
            has_u = bool(np.any((m.spring == s) & (m.kind == 1)))
            speeds = {round(float(d.u0[i]), 9) for i in idx if math.isfinite(d.t_imp[i])}
            free_k = self.free_k_cp and has_t and len(speeds) >= 2
            if self.free_k_cp and not free_k:
                warn(
                    f"spring k_cp = {k:g} N/m: k_cp and p need t_imp at two or more speeds; "
                    "k_cp kept at its nominal value"
                )
            k_lo = k / 3.0 if free_k else k
            b_lim = damping_limit(k_lo, d.mu_slow[idx])
            if not has_u:
                b0 = float(np.median(T.tip_critical_damping(d.m_pt[idx], k)))
            x0[s] = (p0 if has_t else 0.0, min(b0, b_lim), k)
            if k in self.start:
                x0[s] = np.clip(
                    self.start[k], (0.0, 0.0, k_lo), (_P_MAX, b_lim, 3.0 * k if free_k else k)
                )
            lo[s] = (0.0, 0.0, k_lo)
            hi[s] = (_P_MAX, b_lim, 3.0 * k if free_k else k)
            vary[s] = (has_t, has_u, free_k)
            scale[s] = (1e-3, max(1.0, b0), k)
        self.x0, self.lower, self.upper, self.vary, self.scale = x0, lo, hi, vary, scale

    def _setup_noise(self) -> None:
        m = self.meas
        self.noise: dict[str, NoiseEstimate] = {}
        self.sig_base = np.zeros(len(m))
        for k, q in enumerate(QUANTITIES):
            sel = m.kind == k
            given = sel & np.isfinite(m.se)
            if not sel.any():
                self.noise[q] = NoiseEstimate("unknown")
                continue
            if given[sel].all():
                src = "stderr"
            elif given.any():
                src = "stderr + scatter"
            else:
                src = "scatter"
            guess = 0.02 * float(np.median(np.abs(m.y[sel])))
            self.noise[q] = NoiseEstimate(src, scale=guess if src != "stderr" else math.nan)
        self._apply_noise()

    def _apply_noise(self) -> None:
        m = self.meas
        sig = np.ones(len(m))
        for k, q in enumerate(QUANTITIES):
            nz = self.noise[q]
            sel = m.kind == k
            given = sel & np.isfinite(m.se)
            sig = np.where(given, m.se * nz.factor, sig)
            fill = nz.scale if math.isfinite(nz.scale) else 1.0
            sig = np.where(sel & ~given, fill, sig)
        self.sig_base = sig

    # -- solving --------------------------------------------------------------------------

    def problem(self, use: BArr, x: FArr) -> _Problem:
        m = self.meas
        defect_m = np.where(m.kind == 0, self.defect.t_imp[m.case], self.defect.u_rel_f[m.case])
        sigma = _effective_sigma(self.model, m, self.sig_base, x, defect_m)
        return _Problem(
            self.model, m, use, sigma, defect_m, x, self.lower, self.upper, self.vary, self.scale
        )

    def solve(self, use: BArr, x: FArr) -> tuple[_Problem, GroupFit]:
        prob = self.problem(use, x)
        return prob, prob.solve()

    def defect_rounds(
        self, use: BArr, x: FArr, rounds: int = _DEFECT_ROUNDS
    ) -> tuple[_Problem, GroupFit]:
        """Refit with the simulator's defect until the estimate stops moving."""
        prob, fit = self.solve(use, x)
        if not self.simulate:
            return prob, fit
        for _ in range(rounds):
            self.defect, self.t_sim, self.u_sim = self.model.defect(fit.x, on_case=self.on_sim)
            self.x_sim = fit.x.copy()
            new_prob, new_fit = self.solve(use, fit.x)
            se = np.sqrt(np.clip(np.einsum("gii->gi", np.nan_to_num(new_fit.cov)), 0.0, None))
            move = np.abs(new_fit.x - fit.x) / np.where(se > 0, se, self.scale)
            prob, fit = new_prob, new_fit
            if float(np.max(move, initial=0.0)) < _DEFECT_TOL:
                break
        return prob, fit

    # -- noise and outliers ---------------------------------------------------------------

    def _estimate_scale(self, prob: _Problem, fit: GroupFit, *, robust: bool) -> None:
        m = self.meas
        z, h = _deletion_z(prob, fit)
        r = (m.y - prob.predict(fit.x)) / prob.sigma
        for k, q in enumerate(QUANTITIES):
            nz = self.noise[q]
            if nz.source == "unknown":
                continue
            sel = (m.kind == k) & prob.use
            given = np.isfinite(m.se)
            dof = float(np.sum(1.0 - h[sel])) if sel.any() else 0.0
            chi2 = float(np.sum(r[sel] ** 2))
            nz.dof, nz.chi2 = dof, chi2
            if nz.source == "stderr":
                if robust:
                    groups = [z[sel & (m.spring == s)] for s in range(len(self.k_nom))]
                    rho = _robust_scale(z[sel], groups)
                    f = rho if rho is not None else 1.0
                else:
                    f = math.sqrt(chi2 / dof) if dof >= 1 else 1.0
                nz.factor = max(1.0, nz.factor * f)
                continue
            est = sel & ~given
            dof_e = float(np.sum(1.0 - h[est])) if est.any() else 0.0
            if robust:
                groups = [z[est & (m.spring == s)] for s in range(len(self.k_nom))]
                rho = _robust_scale(z[est], groups) if dof_e >= 1 else None
            else:
                rho = math.sqrt(float(np.sum(r[est] ** 2)) / dof_e) if dof_e >= 1 else None
            if rho is None:
                if nz.source == "stderr + scatter":
                    nz.scale = float(np.median(m.se[(m.kind == k) & given]))
                    warn(
                        f"too few measurements of {q} without a standard error to estimate their "
                        f"scatter; the median given standard error ({nz.scale:.3g}) was assumed"
                    )
                else:
                    nz.source = "unknown"
                    nz.scale = math.nan
                    warn(
                        f"{q}: no standard errors given and too few measurements to estimate their "
                        "scatter; the parameters that rest on it have no standard error "
                        "(not identifiable)"
                    )
                continue
            nz.scale = nz.scale * rho
            nz.dof = dof_e
        self._apply_noise()

    def _screen(self, use: BArr, x: FArr) -> tuple[BArr, _Problem, GroupFit]:
        """Flag outliers one at a time per spring and quantity; return the inliers."""
        m = self.meas
        use = use.copy()
        prob, fit = self.solve(use, x)
        n_par = {0: 1 + int(self.free_k_cp), 1: 1}
        thr = {k: _threshold(self.noise[q]) for k, q in enumerate(QUANTITIES)}
        for _ in range(len(m)):
            z, _h = _deletion_z(prob, fit)
            new = False
            for s in range(len(self.k_nom)):
                for k in (0, 1):
                    grp = (m.spring == s) & (m.kind == k)
                    n_all = int(grp.sum())
                    n_out = int((grp & ~use).sum())
                    if n_all - n_out < max(3, n_par[k] + 2) or n_out >= (n_all - 1) // 2:
                        continue
                    cand = np.flatnonzero(grp & use & np.isfinite(z))
                    if cand.size == 0:
                        continue
                    worst = cand[np.argmax(np.abs(z[cand]))]
                    if abs(z[worst]) > thr[k]:
                        use[worst] = False
                        new = True
            if not new:
                break
            prob, fit = self.solve(use, fit.x)
        return use, prob, fit

    def run(self) -> PassiveFit:
        m = self.meas
        use = np.ones(len(m), dtype=bool)
        self.t_sim = np.full(len(self.d), np.nan)
        self.u_sim = np.full(len(self.d), np.nan)
        self.x_sim = self.x0.copy()
        # two rounds suffice for the noise model and the outliers; the final fit converges
        prob, fit = self.defect_rounds(use, self.x0, rounds=2)
        self._estimate_scale(prob, fit, robust=True)
        x = fit.x
        for _ in range(4):
            new_use, prob, fit = self._screen(np.ones(len(m), dtype=bool), x)
            self._estimate_scale(prob, fit, robust=False)
            settled = bool(np.array_equal(new_use, use))
            use, x = new_use, fit.x
            if settled:
                break
        prob, fit = self.defect_rounds(use, x)
        if self.simulate and not np.array_equal(self.x_sim, fit.x):
            # the round trip: the simulator at exactly the reported parameters
            self.defect, self.t_sim, self.u_sim = self.model.defect(fit.x, on_case=self.on_sim)
            prob = self.problem(use, fit.x)
        z, _ = _deletion_z(prob, fit)
        t_c, u_c = self.model.closed_form(fit.x)
        return PassiveFit(
            k_cp_nominal=self.k_nom,
            cases=self.cases,
            x=fit.x,
            vary=prob.vary,
            lower=self.lower,
            upper=self.upper,
            lsq=fit,
            meas=m,
            sigma=prob.sigma,
            inlier=use,
            z_deletion=z,
            noise=self.noise,
            defect=self.defect,
            t_sim=self.t_sim,
            u_sim=self.u_sim,
            model=self.model,
            simulated=self.simulate,
            fitted_prediction=(t_c + self.defect.t_imp, u_c + self.defect.u_rel_f),
            problem=prob,
        )


def fit_passive(
    d: CampaignArrays,
    *,
    free_k_cp: bool = False,
    defect: Defect | None = None,
    simulate: bool = True,
    on_sim: Callable[[], None] | None = None,
    start: dict[float, FArr] | None = None,
) -> PassiveFit:
    """Identify ``p``, ``b_c`` (and ``k_cp``) of every spring of a campaign.

    Parameters
    ----------
    d : CampaignArrays
        The campaign.
    free_k_cp : bool, optional
        Fit ``k_cp`` too (springs with ``t_imp`` at two or more speeds).
    defect : Defect, optional
        A fixed simulator correction (cross-validation folds reuse the full fit's); default
        none, computed by simulation when ``simulate``.
    simulate : bool, optional
        Correct the closed form by the simulator (default True).
    on_sim : callable, optional
        Called after each simulation (progress).
    start : dict, optional
        ``{k_cp: (p, b_c, k_cp)}``: where to start the fit of a spring (cross-validation folds
        start from the full fit; the optimum does not depend on it).

    Returns
    -------
    PassiveFit
        The solution with its noise model, outliers and round trip.
    """
    return _Fitter(
        d, free_k_cp=free_k_cp, defect=defect, simulate=simulate, on_sim=on_sim, start=start
    ).run()


#: chi-square rise of a one-sided 95 % bound (1.645 ** 2).
ONE_SIDED_95 = 1.6448536269514722**2


def profile_bound(pf: PassiveFit, s: int, j: int) -> float:
    """One-sided 95 % bound of a parameter that ended on its lower bound.

    The value above the bound where the profile chi-square (the other parameters of the
    spring re-fitted) rises by ``1.645**2`` above its minimum on the bound: an upper bound that
    the data set on the parameter.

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
    from dockfit._roots import brent_root

    prob = pf.problem
    c0 = float(pf.lsq.cost[s])
    lo, hi = float(pf.lower[s, j]), float(pf.upper[s, j])
    vary = np.zeros_like(prob.vary)
    vary[s] = prob.vary[s]
    vary[s, j] = False
    sub = _Problem(
        prob.model, prob.meas, prob.use, prob.sigma, prob.defect_m, pf.x, prob.lower,
        prob.upper, vary, prob.scale,
    )  # fmt: skip

    def rise(v: float) -> float:
        x = pf.x.copy()
        x[s, j] = v
        fit = sub.solve(x)
        return float(fit.cost[s]) - c0 - ONE_SIDED_95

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
