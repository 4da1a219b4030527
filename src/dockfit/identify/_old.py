"""Identification of the model parameters that a campaign determines.

Model (per case ``i`` of spring ``s``; the paper's eqs. 13-22 with the spec's amplitude)::

    k_c,i  = eq. 13 self-consistent (k_cp_s, p_s, u_rel_0,i, mu_i)
    k_i    = series(k_c,i, k_i)                       (eq. 18; k_i from the row or 1e5 N/m)
    zeta_i = b_s / (2 sqrt(k_i mu_i))                 (eq. 17, b_s the effective damping)
    t_imp  = phase(zeta_i) / omega_d,i                 (eqs. 14-16 with the force-zero end)
    u_f    = e(zeta_i) u_rel_0                        (Kelvin-Voigt restitution)
    t_tot  = d_dc / u_rel_0 + t_imp + d_dc / u_f      (eqs. 1, 3, 24)

Per case, the measured ``t_imp`` and restitution are inverted directly (the stiffness
``k_c`` and damping ratio ``zeta`` they imply). The contact ends where the Kelvin-Voigt
force returns to zero (:func:`contact_phase`), consistently with the restitution and with
the simulator; eq. 14's half period is the ``zeta -> 0`` limit. Per spring, ``p`` (and ``k_cp`` with
``free_k_cp``) and ``b`` are fitted across that spring's cases; ``d_dc`` across all cases.

Noise model: a measured column's ``*_stderr`` is used where given (one sigma); where it is
not, a relative error common to the campaign is estimated from the robust residual scatter
of all springs together (stated in ``noise``). Outlier rule: a first fit with the soft-L1
loss (``f_scale`` = 1 sigma); a case whose residual exceeds 3 sigma is flagged and left out
of the final ordinary least-squares fit, whose covariance gives the standard errors (scaled
up by the campaign's robust Birge ratio when given standard errors understate the scatter).

Leave-one-out cross-validation (:func:`cross_validate`) predicts each case from parameters
fitted on the other cases only, beside the paper's model as printed (eq. 14 with the
campaign's ``k_c``, eq. 20 damping, and the simulator).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dockfit import theory as T  # noqa: N812
from dockfit.errors import AnalysisError
from dockfit.params import DEFAULT_K_I

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.campaign import Campaign

__all__ = [
    "OUTLIER_SIGMA",
    "PAPER_DESIGN",
    "PAPER_MEAN_ERRORS",
    "IdentifyResult",
    "cavity_length_from_times",
    "contact_phase",
    "cross_validate",
    "identify_campaign",
    "make_twin_campaign",
    "model_times",
    "series_contact_damping",
    "stiffness_from_impact_time",
    "zeta_from_restitution",
]

#: Residual (in sigma) beyond which a case is flagged as an outlier.
OUTLIER_SIGMA: float = 3.0
#: The paper's own mean errors (%, relative to the experiment), Tables 1-3.
PAPER_MEAN_ERRORS: dict[str, float] = {"u_rel_f": 12.5, "t_imp": 8.7, "t_tot": 10.3}
_ZETA_MAX = 0.999
_MIN_REL_SIGMA = 1e-4
_DEFAULT_REL_SIGMA = 0.05

FArr = NDArray[np.float64]


# --- plain model functions -------------------------------------------------------------


def zeta_from_restitution(e: float) -> float:
    """Invert :func:`dockfit.theory.kelvin_voigt_restitution`: the damping ratio of a restitution.

    Parameters
    ----------
    e : float
        Restitution ``u_rel_f / u_rel_0``, 1.

    Returns
    -------
    float
        ``zeta`` (0 for ``e >= 1``; NaN when ``e`` is not finite, ``<= 0`` or below what
        ``zeta < 0.999`` gives).
    """
    if not math.isfinite(e) or e <= 0:
        return math.nan
    if e >= 1:
        return 0.0
    from scipy.optimize import brentq

    lo = float(T.kelvin_voigt_restitution(_ZETA_MAX))
    if e <= lo:
        return math.nan
    return float(
        brentq(lambda z: float(T.kelvin_voigt_restitution(z)) - e, 0.0, _ZETA_MAX, xtol=1e-14)
    )


def contact_phase(zeta: FArr | float) -> FArr | float:
    """Phase of the damped slow mode at which a Kelvin-Voigt contact force returns to zero.

    ``pi - 2 atan(zeta / sqrt(1 - zeta^2))``: the contact ends before the half period of
    eq. 14 because the damper force cancels the spring force first; ``t_imp = phase / omega_d``.
    For ``zeta -> 0`` this is eq. 14's ``pi``.

    Parameters
    ----------
    zeta : float or ndarray
        Damping ratio, 1 (< 1).

    Returns
    -------
    float or ndarray
        The phase, rad.
    """
    z = np.clip(np.asarray(zeta, dtype=float), 0.0, _ZETA_MAX)
    out = np.pi - 2.0 * np.arctan2(z, np.sqrt(1.0 - z * z))
    return float(out) if out.ndim == 0 else out


def stiffness_from_impact_time(
    t_imp: float, mu: float, zeta: float = 0.0, k_i: float = math.inf
) -> float:
    """Invert eqs. 14-18: the probe stiffness ``k_c`` that a measured impact time implies.

    ``omega_d = phase(zeta) / t_imp`` (:func:`contact_phase`; eq. 14's ``pi`` for
    ``zeta = 0``), ``k = mu (omega_d / sqrt(1 - zeta^2))^2`` and eq. 18 solved
    for ``k_c = k k_i / (k_i - k)``.

    Parameters
    ----------
    t_imp : float
        Impact time, s.
    mu : float
        Two-body mass (eq. 22), kg.
    zeta : float, optional
        Damping ratio of the slow mode, 1.
    k_i : float, optional
        Contact stiffness, N/m (``inf`` = rigid).

    Returns
    -------
    float
        ``k_c``, N/m (NaN if the inputs cannot give one, e.g. ``k >= k_i``).
    """
    if not (math.isfinite(t_imp) and t_imp > 0 and math.isfinite(zeta) and 0 <= zeta < 1):
        return math.nan
    k = mu * (float(contact_phase(zeta)) / t_imp) ** 2 / (1.0 - zeta * zeta)
    if math.isinf(k_i):
        return k
    if k >= k_i:
        return math.nan
    return k * k_i / (k_i - k)


def series_contact_damping(b: float, b_c: float) -> float:
    """Invert eq. 19 for the contact damping: ``b_i = b b_c / (b_c - b)``.

    Parameters
    ----------
    b : float
        Effective (series) damping, N·s/m.
    b_c : float
        Probe damping, N·s/m.

    Returns
    -------
    float
        ``b_i``, N·s/m; NaN where ``b >= b_c`` (eq. 19 only gives ``b < b_c``: the losses
        exceed what the probe damper allows).
    """
    if not (math.isfinite(b) and math.isfinite(b_c)) or b < 0 or b >= b_c:
        return math.nan
    return b * b_c / (b_c - b)


def model_times(
    *,
    k_cp: FArr | float,
    p: FArr | float,
    b: FArr | float,
    u_rel_0: FArr,
    mu: FArr,
    k_i: FArr | float = math.inf,
) -> tuple[FArr, FArr, FArr, FArr]:
    """The identification model: eq. 13 stiffness, eqs. 14-18 impact time, restitution.

    Parameters
    ----------
    k_cp : float or ndarray
        Spring stiffness, N/m.
    p : float or ndarray
        Pretension, m.
    b : float or ndarray
        Effective damping of the slow mode (eq. 19's ``b``), N·s/m.
    u_rel_0 : ndarray
        Closing speeds, m/s.
    mu : ndarray
        Two-body masses, kg.
    k_i : float or ndarray, optional
        Contact stiffness, N/m.

    Returns
    -------
    k_c, zeta, t_imp, u_rel_f : ndarray
        N/m, 1, s, m/s.
    """
    k_c = np.asarray(T.equivalent_stiffness_self_consistent(k_cp, p, u_rel_0, mu), dtype=float)
    k = np.asarray(T.series_stiffness(k_c, k_i), dtype=float)
    zeta = np.asarray(T.damping_ratio(b, k, mu), dtype=float)
    zc = np.clip(zeta, 0.0, _ZETA_MAX)
    w_d = np.sqrt(k / mu) * np.sqrt(1.0 - zc * zc)
    t_imp = contact_phase(zc) / w_d
    e = np.asarray(T.kelvin_voigt_restitution(zc), dtype=float)
    return k_c, zeta, t_imp, e * np.asarray(u_rel_0, dtype=float)


def cavity_length_from_times(t_tot: float, t_imp: float, u_rel_0: float, u_rel_f: float) -> float:
    """Solve eqs. 1, 3 and 24 for the cavity length: ``d_dc = (t_tot - t_imp)/(1/u0 + 1/u_f)``.

    Parameters
    ----------
    t_tot, t_imp : float
        Total and impact times, s.
    u_rel_0, u_rel_f : float
        Closing and separation speeds, m/s.

    Returns
    -------
    float
        ``d_dc``, m (NaN if any input is missing or non-positive).
    """
    vals = (t_tot, t_imp, u_rel_0, u_rel_f)
    if not all(math.isfinite(v) for v in vals) or u_rel_0 <= 0 or u_rel_f <= 0:
        return math.nan
    return (t_tot - t_imp) / (1.0 / u_rel_0 + 1.0 / u_rel_f)


# --- data preparation ------------------------------------------------------------------


@dataclass
class _Data:
    case: list[str]
    m_c: FArr
    m_t: FArr
    m_pt: FArr
    k_cp: FArr
    u0: FArr
    uf: FArr
    t_imp: FArr
    t_tot: FArr
    p: FArr
    k_c: FArr
    b_c: FArr
    k_i: FArr
    d_dc: FArr
    t_d: FArr
    b_i: FArr
    b_i_frac: FArr
    se_u0: FArr
    se_uf: FArr
    se_t_imp: FArr
    se_t_tot: FArr
    mu: FArr = field(init=False)

    def __post_init__(self) -> None:
        self.mu = np.asarray(T.two_body_mass(self.m_c, self.m_t), dtype=float)

    @classmethod
    def from_table(cls, t: pd.DataFrame) -> _Data:
        def col(name: str) -> FArr:
            if name not in t:
                return np.full(len(t), np.nan)
            return np.asarray(t[name].to_numpy(dtype=float), dtype=float)

        k_i = col("k_i")
        k_i = np.where(np.isfinite(k_i), k_i, DEFAULT_K_I)
        return cls(
            case=[str(c) for c in t["case"]],
            m_c=col("m_c"),
            m_t=col("m_t"),
            m_pt=col("m_pt"),
            k_cp=col("k_cp"),
            u0=col("u_rel_0"),
            uf=col("u_rel_f"),
            t_imp=col("t_imp"),
            t_tot=col("t_tot"),
            p=col("p"),
            k_c=col("k_c"),
            b_c=col("b_c"),
            k_i=k_i,
            d_dc=col("d_dc"),
            t_d=col("t_d"),
            b_i=col("b_i"),
            b_i_frac=col("b_i_frac"),
            se_u0=col("u_rel_0_stderr"),
            se_uf=col("u_rel_f_stderr"),
            se_t_imp=col("t_imp_stderr"),
            se_t_tot=col("t_tot_stderr"),
        )

    def subset(self, idx: Sequence[int]) -> _Data:
        ix = np.asarray(idx, dtype=int)
        kw: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            if name == "mu":
                continue
            v = getattr(self, name)
            kw[name] = [v[i] for i in ix] if isinstance(v, list) else v[ix]
        return _Data(**kw)

    def __len__(self) -> int:
        return len(self.case)


def _springs(d: _Data) -> list[tuple[float, list[int]]]:
    out: dict[float, list[int]] = {}
    for i, k in enumerate(d.k_cp):
        out.setdefault(float(k), []).append(i)
    return sorted(out.items())


# --- fitting machinery -----------------------------------------------------------------


@dataclass
class _Noise:
    """One-sigma measurement error of a quantity per case."""

    sigma: FArr
    source: str
    scale: float | None
    dof: int = 0
    birge: float = 1.0


def _lm_min(resid: Callable[[Any], FArr], params: Any, *, robust: bool) -> Any:
    import lmfit

    kws: dict[str, Any] = {"loss": "soft_l1", "f_scale": 1.0} if robust else {}
    with np.errstate(all="ignore"):
        return lmfit.minimize(
            resid, params, method="least_squares", scale_covar=False, nan_policy="raise", **kws
        )


@dataclass
class _SpringFit:
    k_cp: float
    cases: list[int]
    p: float = math.nan
    p_stderr: float | None = None
    k_cp_fit: float = math.nan
    k_cp_stderr: float | None = None
    b: float = math.nan
    b_stderr: float | None = None
    outliers_t_imp: list[int] = field(default_factory=list)
    outliers_u_rel_f: list[int] = field(default_factory=list)
    z_t_imp: dict[int, float] = field(default_factory=dict)
    z_u_rel_f: dict[int, float] = field(default_factory=dict)
    redchi_t_imp: float | None = None
    redchi_u_rel_f: float | None = None
    report_t_imp: str = ""
    report_u_rel_f: str = ""
    n_t_imp: int = 0
    n_u_rel_f: int = 0


def _fit_p(
    d: _Data,
    idx: list[int],
    k_cp: float,
    b: float,
    sig: FArr,
    *,
    free_k_cp: bool,
    exclude: set[int],
    robust: bool,
) -> Any:
    import lmfit

    use = [i for i in idx if np.isfinite(d.t_imp[i]) and i not in exclude]
    ix = np.asarray(use, dtype=int)
    pars = lmfit.Parameters()
    # start from the median of the per-case inversions
    k_obs = np.array([stiffness_from_impact_time(d.t_imp[i], d.mu[i], 0.0, d.k_i[i]) for i in use])
    p0s = np.asarray(T.pretension_from_stiffness(k_obs, k_cp, d.u0[ix], d.mu[ix]), dtype=float)
    p0 = float(np.clip(np.nanmedian(p0s), 1e-6, 0.05)) if p0s.size else 1e-3
    pars.add("p", value=p0, min=0.0, max=0.2)
    pars.add("k_cp", value=k_cp, min=1e-3, vary=bool(free_k_cp and len(use) >= 2))

    def resid(pp: Any) -> FArr:
        _, _, t, _ = model_times(
            k_cp=pp["k_cp"].value,
            p=pp["p"].value,
            b=b,
            u_rel_0=d.u0[ix],
            mu=d.mu[ix],
            k_i=d.k_i[ix],
        )
        return np.asarray((t - d.t_imp[ix]) / sig[ix], dtype=float)

    return _lm_min(resid, pars, robust=robust), ix


def _fit_b(
    d: _Data, idx: list[int], k_cp: float, p: float, sig: FArr, *, exclude: set[int], robust: bool
) -> Any:
    import lmfit

    use = [i for i in idx if np.isfinite(d.uf[i]) and i not in exclude]
    ix = np.asarray(use, dtype=int)
    k_c, *_ = model_times(k_cp=k_cp, p=p, b=0.0, u_rel_0=d.u0[ix], mu=d.mu[ix], k_i=d.k_i[ix])
    k = np.asarray(T.series_stiffness(k_c, d.k_i[ix]), dtype=float)
    z0 = np.array([zeta_from_restitution(d.uf[i] / d.u0[i]) for i in use])
    b0s = 2 * z0 * np.sqrt(k * d.mu[ix])
    b0 = float(np.nanmedian(b0s)) if np.isfinite(b0s).any() else 1.0
    pars = lmfit.Parameters()
    pars.add("b", value=max(b0, 1e-6), min=0.0)

    def resid(pp: Any) -> FArr:
        _, _, _, uf = model_times(
            k_cp=k_cp, p=p, b=pp["b"].value, u_rel_0=d.u0[ix], mu=d.mu[ix], k_i=d.k_i[ix]
        )
        return np.asarray((uf - d.uf[ix]) / sig[ix], dtype=float)

    return _lm_min(resid, pars, robust=robust), ix


def _stderr(res: Any, name: str) -> float | None:
    par = res.params[name]
    if not par.vary:
        return None
    se = par.stderr
    if se is None or not math.isfinite(float(se)):
        return None
    return float(se)


def _noise(values: FArr, stderr: FArr, scale: float | None) -> _Noise:
    have = np.isfinite(stderr) & (stderr > 0)
    known = np.isfinite(values)
    if scale is not None:
        r = scale
    else:
        r = _DEFAULT_REL_SIGMA * float(np.median(np.abs(values[known]))) if known.any() else 1.0
    sig = np.where(have, stderr, r)
    sig = np.where(np.isfinite(sig) & (sig > 0), sig, 1.0)
    if known.any() and have[known].all():
        return _Noise(sig, "stderr", None)
    src = "scatter" if scale is not None else "assumed 5 % of the median"
    return _Noise(sig, ("stderr + " + src) if have[known].any() else src, r)


def _robust_scale(resid: list[float], n_par: int) -> float | None:
    """Residual scale: mask points beyond 4 MAD-sigmas, then iterate the RMS (3.5-sigma clip)."""
    r = np.asarray([v for v in resid if math.isfinite(v)], dtype=float)
    if r.size - n_par <= 0:
        return None
    s0 = 1.4826 * float(np.median(np.abs(r - np.median(r))))
    keep = r[np.abs(r) <= 4.0 * s0] if s0 > 0 else r
    s = math.nan
    for _ in range(5):
        dof = keep.size - n_par
        if dof <= 0:
            keep, dof = r, r.size - n_par
        s = math.sqrt(float(np.sum(keep**2)) / dof)
        new = r[np.abs(r) <= 3.5 * s]
        if new.size == keep.size:
            break
        keep = new
    return max(s, 1e-12)


def _threshold(noise: _Noise, dof: int) -> float:
    """Outlier threshold: 3 sigma with known errors; the equal-tail Student-t quantile otherwise."""
    if noise.source == "stderr" or dof <= 0:
        return OUTLIER_SIGMA
    from scipy.stats import norm, t

    return float(t.ppf(norm.cdf(OUTLIER_SIGMA), dof))


_Fit = Callable[[set[int]], tuple[Any, NDArray[np.intp]]]
_Pred = Callable[[Any, int], float]


def _pred_var(res: Any, pred: _Pred, i: int) -> float:
    """Variance of a prediction from the fit's covariance (finite-difference gradient)."""
    names = [n for n, par in res.params.items() if par.vary]
    cov = getattr(res, "covar", None)
    if not names or cov is None:
        return 0.0
    g = np.zeros(len(names))
    base = pred(res.params, i)
    for j, n in enumerate(names):
        pp = res.params.copy()
        h = 1e-6 * max(abs(pp[n].value), 1e-6)
        pp[n].set(value=pp[n].value + h)
        g[j] = (pred(pp, i) - base) / h
    v = float(g @ np.asarray(cov, dtype=float) @ g)
    return v if math.isfinite(v) and v > 0 else 0.0


def _loo_z(
    fit: _Fit, pred: _Pred, idx: list[int], y: FArr, sig: FArr, exclude: set[int]
) -> dict[int, float]:
    """Leave-one-out standardised prediction residuals ``(y_i - yhat_-i) / sqrt(sig_i^2 + var)``."""
    out: dict[int, float] = {}
    use = [i for i in idx if np.isfinite(y[i]) and i not in exclude]
    for i in use:
        res, ix = fit({*exclude, i})
        if ix.size == 0:
            continue
        yh = pred(res.params, i)
        v = _pred_var(res, pred, i)
        out[i] = float((y[i] - yh) / math.sqrt(sig[i] ** 2 + v))
    return out


def _trim_worst(z: dict[int, float]) -> list[float]:
    """Leave-one-out residuals of a spring without its worst one (when >= 3): the scale estimate
    must not be inflated by the outlier it is meant to find."""
    v = sorted(z.values(), key=abs)
    return v[:-1] if len(v) >= 3 else v


def _sequential_outliers(
    fit: _Fit, pred: _Pred, idx: list[int], y: FArr, sig: FArr, thr: float, n_par: int
) -> list[int]:
    """Flag the worst leave-one-out residual beyond ``thr``, one at a time, while >= 3 remain.

    Deleting one case at a time (and a minority at most) keeps a high-leverage outlier from
    hiding by dragging the fit towards itself.
    """
    flagged: list[int] = []
    n = sum(1 for i in idx if np.isfinite(y[i]))
    while n - len(flagged) >= max(3, n_par + 2) and len(flagged) < (n - 1) // 2:
        z = _loo_z(fit, pred, idx, y, sig, set(flagged))
        if not z:
            break
        worst = max(z, key=lambda k: abs(z[k]))
        if abs(z[worst]) <= thr:
            break
        flagged.append(worst)
    return flagged


def _fit_springs(
    d: _Data, *, free_k_cp: bool, warnings: list[str]
) -> tuple[list[_SpringFit], dict[str, _Noise]]:
    springs = [_SpringFit(k_cp=k, cases=idx) for k, idx in _springs(d)]
    have_t = np.isfinite(d.se_t_imp) & (d.se_t_imp > 0)
    have_u = np.isfinite(d.se_uf) & (d.se_uf > 0)
    unit_t = np.where(have_t, d.se_t_imp, 1.0)
    unit_u = np.where(have_u, d.se_uf, 1.0)
    all_t = bool(have_t[np.isfinite(d.t_imp)].all()) and np.isfinite(d.t_imp).any()
    all_u = bool(have_u[np.isfinite(d.uf)].all()) and np.isfinite(d.uf).any()

    def fits(s: _SpringFit, sig_t: FArr, sig_u: FArr, b: float) -> tuple[_Fit, _Pred, _Fit, _Pred]:
        def fit_t(ex: set[int]) -> tuple[Any, NDArray[np.intp]]:
            r: tuple[Any, NDArray[np.intp]] = _fit_p(
                d, s.cases, s.k_cp, b, sig_t, free_k_cp=free_k_cp, exclude=ex, robust=False
            )
            return r

        def pred_t(pp: Any, i: int) -> float:
            _, _, t, _ = model_times(
                k_cp=pp["k_cp"].value,
                p=pp["p"].value,
                b=b,
                u_rel_0=d.u0[i : i + 1],
                mu=d.mu[i : i + 1],
                k_i=d.k_i[i : i + 1],
            )
            return float(t[0])

        kcp = s.k_cp_fit if math.isfinite(s.k_cp_fit) else s.k_cp
        p = s.p if math.isfinite(s.p) else 0.0

        def fit_u(ex: set[int]) -> tuple[Any, NDArray[np.intp]]:
            r: tuple[Any, NDArray[np.intp]] = _fit_b(
                d, s.cases, kcp, p, sig_u, exclude=ex, robust=False
            )
            return r

        def pred_u(pp: Any, i: int) -> float:
            _, _, _, uf = model_times(
                k_cp=kcp,
                p=p,
                b=pp["b"].value,
                u_rel_0=d.u0[i : i + 1],
                mu=d.mu[i : i + 1],
                k_i=d.k_i[i : i + 1],
            )
            return float(uf[0])

        return fit_t, pred_t, fit_u, pred_u

    def fit_all(
        sig_t: FArr, sig_u: FArr, out_t: dict[float, list[int]], out_u: dict[float, list[int]]
    ) -> None:
        for s in springs:
            for _ in range(2):  # p and b are nearly decoupled: alternate twice
                ft, _, fu, _ = fits(s, sig_t, sig_u, s.b if math.isfinite(s.b) else 0.0)
                rt, ix = ft(set(out_t.get(s.k_cp, [])))
                s.n_t_imp = int(ix.size)
                if ix.size:
                    s.p, s.k_cp_fit = float(rt.params["p"].value), float(rt.params["k_cp"].value)
                    s._rt = rt  # type: ignore[attr-defined]
                else:
                    s.p, s.k_cp_fit = math.nan, s.k_cp
                _, _, fu, _ = fits(s, sig_t, sig_u, s.b if math.isfinite(s.b) else 0.0)
                ru, jx = fu(set(out_u.get(s.k_cp, [])))
                s.n_u_rel_f = int(jx.size)
                if jx.size:
                    s.b = float(ru.params["b"].value)
                    s._ru = ru  # type: ignore[attr-defined]

    # 1. first fits with the given errors (unit weights where none are given)
    fit_all(unit_t, unit_u, {}, {})
    # 2. the scale of each quantity from leave-one-out residuals (robust to a minority of outliers)
    z_t: list[float] = []
    z_u: list[float] = []
    npar_t = npar_u = 0
    for s in springs:
        ft, pt, fu, pu = fits(s, unit_t, unit_u, s.b if math.isfinite(s.b) else 0.0)
        if s.n_t_imp >= 2 + int(free_k_cp):
            z_t += _trim_worst(_loo_z(ft, pt, s.cases, d.t_imp, unit_t, set()))
        npar_t += (1 + int(free_k_cp and s.n_t_imp >= 2)) if s.n_t_imp else 0
        if s.n_u_rel_f >= 2:
            z_u += _trim_worst(_loo_z(fu, pu, s.cases, d.uf, unit_u, set()))
        npar_u += 1 if s.n_u_rel_f else 0
    noise: dict[str, _Noise] = {}
    for q, zs, npar, all_given, unit, vals in (
        ("t_imp", z_t, npar_t, all_t, unit_t, d.t_imp),
        ("u_rel_f", z_u, npar_u, all_u, unit_u, d.uf),
    ):
        n_q = int(np.isfinite(vals).sum())
        zz = np.abs(np.asarray([z for z in zs if math.isfinite(z)]))
        robust = 1.4826 * float(np.median(zz)) if zz.size >= 3 else None
        if all_given:
            birge = max(1.0, robust) if robust is not None else 1.0
            noise[q] = _Noise(unit * birge, "stderr", None, n_q - npar, birge)
            if birge > 2.0:
                warnings.append(
                    f"the given standard errors of {q} understate its scatter about the model by a "
                    f"factor {birge:.3g}; they were inflated by it"
                )
        elif robust is not None and robust > 0 and n_q - npar > 0:
            noise[q] = _Noise(np.full(len(d), robust), "scatter", robust, n_q - npar)
        else:
            r = _DEFAULT_REL_SIGMA * float(np.nanmedian(np.abs(vals))) if n_q else 1.0
            noise[q] = _Noise(np.full(len(d), r), "assumed 5 % of the median", r, 0)
            if n_q:
                warnings.append(
                    f"too few cases to estimate the scatter of {q}; an error of "
                    f"{100 * _DEFAULT_REL_SIGMA:.0f} % of its median was assumed for its standard errors"
                )
    # 3./4. outliers by sequential leave-one-out deletion per spring; in scatter mode the scale
    # is then re-estimated from the inliers' residuals (more efficient than the MAD) and the
    # flags are redone with it, until they settle
    out_t: dict[float, list[int]] = {}
    out_u: dict[float, list[int]] = {}
    for _round in range(3):
        thr_t = _threshold(noise["t_imp"], noise["t_imp"].dof)
        thr_u = _threshold(noise["u_rel_f"], noise["u_rel_f"].dof)
        new_t: dict[float, list[int]] = {}
        new_u: dict[float, list[int]] = {}
        for s in springs:
            ft, pt, fu, pu = fits(
                s, noise["t_imp"].sigma, noise["u_rel_f"].sigma, s.b if math.isfinite(s.b) else 0.0
            )
            new_t[s.k_cp] = _sequential_outliers(
                ft, pt, s.cases, d.t_imp, noise["t_imp"].sigma, thr_t, 1 + int(free_k_cp)
            )
            new_u[s.k_cp] = _sequential_outliers(
                fu, pu, s.cases, d.uf, noise["u_rel_f"].sigma, thr_u, 1
            )
        settled = new_t == out_t and new_u == out_u
        out_t, out_u = new_t, new_u
        for s in springs:
            s.outliers_t_imp = out_t[s.k_cp]
            s.outliers_u_rel_f = out_u[s.k_cp]
            s.b = math.nan
        fit_all(noise["t_imp"].sigma, noise["u_rel_f"].sigma, out_t, out_u)
        if settled or all(noise[q].source != "scatter" for q in ("t_imp", "u_rel_f")):
            break
        for q, attr in (("t_imp", "_rt"), ("u_rel_f", "_ru")):
            nz = noise[q]
            if nz.source != "scatter":
                continue
            r2 = 0.0
            n_in = npar = 0
            for s in springs:
                res = getattr(s, attr, None)
                if res is None:
                    continue
                r2 += float(np.sum(np.asarray(res.residual) ** 2)) * float(nz.scale or 1.0) ** 2
                n_in += int(np.asarray(res.residual).size)
                npar += int(sum(1 for par in res.params.values() if par.vary))
            if n_in - npar > 0:
                sc = max(math.sqrt(r2 / (n_in - npar)), 1e-12)
                nz.sigma = np.full(len(d), sc)
                nz.scale = sc
                nz.dof = n_in - npar
        fit_all(noise["t_imp"].sigma, noise["u_rel_f"].sigma, out_t, out_u)
    # 5. results
    for s in springs:
        rt = getattr(s, "_rt", None)
        if rt is not None and s.n_t_imp:
            if s.p < 1e-9:
                s.p = 0.0
                warnings.append(
                    f"spring k_cp = {s.k_cp:g} N/m: the fitted pretension is at its bound p = 0 (the measured "
                    f"t_imp imply k_c <= k_cp); its standard error is one-sided"
                )
            s.p_stderr = _stderr(rt, "p")
            s.k_cp_stderr = _stderr(rt, "k_cp")
            nfree = 1 + int(rt.params["k_cp"].vary)
            dof = s.n_t_imp - nfree
            s.redchi_t_imp = float(np.sum(np.asarray(rt.residual) ** 2)) / dof if dof > 0 else None
            if free_k_cp and not rt.params["k_cp"].vary:
                warnings.append(
                    f"spring k_cp = {s.k_cp:g} N/m: too few cases to free k_cp; kept fixed"
                )
            if free_k_cp and s.n_t_imp == 2 and rt.params["k_cp"].vary:
                warnings.append(
                    f"spring k_cp = {s.k_cp:g} N/m: k_cp and p fitted to 2 cases exactly; no standard errors"
                )
            ix = [i for i in s.cases if np.isfinite(d.t_imp[i]) and i not in s.outliers_t_imp]
            for i, zz in zip(ix, np.asarray(rt.residual), strict=True):
                s.z_t_imp[int(i)] = float(-zz)
            s.report_t_imp = _report(rt)
        else:
            s.p, s.k_cp_fit = math.nan, s.k_cp
            warnings.append(
                f"spring k_cp = {s.k_cp:g} N/m has no measured t_imp; its pretension p is unknown"
            )
        ru = getattr(s, "_ru", None)
        if ru is not None and s.n_u_rel_f:
            if s.b < 1e-9:
                s.b = 0.0
            s.b_stderr = _stderr(ru, "b")
            dof = s.n_u_rel_f - 1
            s.redchi_u_rel_f = (
                float(np.sum(np.asarray(ru.residual) ** 2)) / dof if dof > 0 else None
            )
            jx = [i for i in s.cases if np.isfinite(d.uf[i]) and i not in s.outliers_u_rel_f]
            for i, zz in zip(jx, np.asarray(ru.residual), strict=True):
                s.z_u_rel_f[int(i)] = float(-zz)
            s.report_u_rel_f = _report(ru)
        else:
            s.b = math.nan
        # outlier residuals: their leave-one-out z against the final fit
        for i in s.outliers_t_imp:
            ft, pt, _, _ = fits(
                s, noise["t_imp"].sigma, noise["u_rel_f"].sigma, s.b if math.isfinite(s.b) else 0.0
            )
            res, _ = ft(set(s.outliers_t_imp))
            s.z_t_imp[i] = float((d.t_imp[i] - pt(res.params, i)) / noise["t_imp"].sigma[i])
    return springs, noise


def _report(res: Any) -> str:
    import lmfit

    txt: str = lmfit.fit_report(res)
    return txt


def _robust_mean(
    x: FArr, sig: FArr, *, flag: bool = True, threshold: float = OUTLIER_SIGMA
) -> tuple[float, float | None, list[int], float | None]:
    """Weighted mean with soft-L1 first pass and 3-sigma rejection; returns mean, se, outliers, redchi."""
    import lmfit

    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(sig) & (sig > 0))
    if ok.size == 0:
        return math.nan, None, [], None

    def fit(ix: NDArray[np.intp], robust: bool) -> Any:
        pars = lmfit.Parameters()
        pars.add("m", value=float(np.median(x[ix])))
        return _lm_min(
            lambda pp: np.asarray((x[ix] - pp["m"].value) / sig[ix], dtype=float),
            pars,
            robust=robust,
        )

    out: list[int] = []
    if flag and ok.size >= 3:
        r = fit(ok, True)
        m = r.params["m"].value
        out = [int(i) for i in ok if abs((x[i] - m) / sig[i]) > threshold]
    keep = np.asarray([i for i in ok if i not in out], dtype=int)
    r = fit(keep, False)
    m = float(r.params["m"].value)
    se = _stderr(r, "m")
    dof = keep.size - 1
    redchi = float(np.sum(np.asarray(r.residual) ** 2)) / dof if dof > 0 else None
    return m, se, out, redchi


# --- the result ------------------------------------------------------------------------


@dataclass
class IdentifyResult:
    """What :func:`identify_campaign` found.

    Attributes
    ----------
    springs : list of dict
        One per distinct ``k_cp``: ``k_cp`` (N/m; fitted with ``free_k_cp``), ``k_cp_stderr``,
        ``p``, ``p_stderr`` (m), ``b``, ``b_stderr`` (effective damping, N·s/m), ``cases``,
        ``outliers``, ``p_given_k_c`` (eq. 13 inverted from the campaign's own ``k_c``
        column, robust mean, m) with its stderr and outliers.
    cases : list of dict
        Per case: ``case, k_c`` (the stiffness the measured t_imp implies, N/m) and its
        stderr, ``k_c_model`` (eq. 13 with the spring's fitted p), ``zeta`` (from the
        measured restitution), ``b, b_c, b_i``, ``d_dc`` (this case's), ``outlier`` and
        ``outlier_reasons``, residuals in sigma.
    d_dc, d_dc_stderr : float or None
        Cavity length fitted across cases, m.
    noise : dict
        The measurement-error model used per quantity.
    warnings : list of str
        Plain statements of what the data cannot explain or determine.
    cv : dict or None
        Leave-one-out cross-validated errors (see :func:`cross_validate`).
    """

    springs: list[dict[str, Any]]
    cases: list[dict[str, Any]]
    d_dc: float | None
    d_dc_stderr: float | None
    noise: dict[str, dict[str, Any]]
    warnings: list[str]
    cv: dict[str, Any] | None = None
    free_k_cp: bool = False
    reports: dict[str, str] = field(default_factory=dict, repr=False)
    d_dc_outliers: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """JSON-able summary (the ``identify --json`` object of the spec).

        Returns
        -------
        dict
            Keys ``springs, cases, d_dc, d_dc_stderr, d_dc_outliers, noise, warnings, cv``.
        """
        from dockfit._jsonutil import to_jsonable

        out: dict[str, Any] = to_jsonable(
            {
                "springs": self.springs,
                "cases": self.cases,
                "d_dc": self.d_dc,
                "d_dc_stderr": self.d_dc_stderr,
                "d_dc_outliers": self.d_dc_outliers,
                "free_k_cp": self.free_k_cp,
                "noise": self.noise,
                "outlier_rule": (
                    f"soft-L1 fit, then |residual| > {OUTLIER_SIGMA:g} sigma with given standard errors, or "
                    f"beyond the Student-t quantile of the same tail probability when the scale is estimated "
                    f"from the campaign's scatter (springs and d_dc with >= 3 cases); flagged cases are left "
                    f"out of the final least-squares fit"
                ),
                "warnings": self.warnings,
                "cv": self.cv,
            }
        )
        return out

    def to_dict(self) -> dict[str, Any]:
        """Same as :meth:`summary`.

        Returns
        -------
        dict
            The JSON-able summary.
        """
        return self.summary()

    def fit_report(self) -> str:
        """Text report: per spring the lmfit reports, then d_dc and the warnings.

        Returns
        -------
        str
            Multi-line text.
        """
        lines: list[str] = []
        for s in self.springs:
            lines.append(
                f"== spring k_cp = {s['k_cp_nominal']:g} N/m, cases {', '.join(s['cases'])}"
            )
            lines.append(
                f"   p = {_fmt(s['p'], 1e3, 'mm', s['p_stderr'])}; b = {_fmt(s['b'], 1, 'N s/m', s['b_stderr'])}"
            )
            if s["outliers"]:
                lines.append(f"   outliers: {', '.join(s['outliers'])}")
            for key in ("t_imp", "u_rel_f"):
                rep = self.reports.get(f"{s['k_cp_nominal']:g}:{key}")
                if rep:
                    lines.append(f"   -- fit of {key}:")
                    lines.extend("      " + ln for ln in rep.splitlines())
        lines.append(f"== d_dc = {_fmt(self.d_dc, 1e3, 'mm', self.d_dc_stderr)}")
        if self.d_dc_outliers:
            lines.append(f"   d_dc outliers: {', '.join(self.d_dc_outliers)}")
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)

    def cases_frame(self) -> pd.DataFrame:
        """Per-case quantities as a DataFrame.

        Returns
        -------
        pandas.DataFrame
            One row per case.
        """
        import pandas as pd

        rows = [{k: v for k, v in c.items() if not isinstance(v, list)} for c in self.cases]
        return pd.DataFrame(rows)

    def springs_frame(self) -> pd.DataFrame:
        """Per-spring parameters as a DataFrame.

        Returns
        -------
        pandas.DataFrame
            One row per spring.
        """
        import pandas as pd

        rows = [
            {k: (", ".join(v) if isinstance(v, list) else v) for k, v in s.items()}
            for s in self.springs
        ]
        return pd.DataFrame(rows)

    def _repr_html_(self) -> str:
        import html as _html

        parts = ["<h4>Springs</h4>", self.springs_frame().to_html(index=False, na_rep="")]
        parts.append(f"<p>d_dc = {_html.escape(_fmt(self.d_dc, 1e3, 'mm', self.d_dc_stderr))}</p>")
        parts += [
            "<h4>Cases</h4>",
            self.cases_frame().to_html(index=False, na_rep="", float_format=lambda v: f"{v:.4g}"),
        ]
        if self.warnings:
            parts.append(
                "<ul>" + "".join(f"<li>{_html.escape(w)}</li>" for w in self.warnings) + "</ul>"
            )
        return "\n".join(parts)

    def plot_stiffness(self, ax: Any = None) -> Any:
        """Plot the per-case implied ``k_c`` against ``u_rel_0`` with each spring's eq. 13 fit.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from dockfit.plotting.campaign import plot_identified_stiffness

        return plot_identified_stiffness(self, ax=ax)

    def plot_cv(self) -> Any:
        """Plot cross-validated predictions against measured values.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from dockfit.plotting.campaign import plot_predicted_vs_measured

        if self.cv is None:
            raise AnalysisError(
                "no cross-validation in this result; call identify_campaign(..., cv=True)"
            )
        return plot_predicted_vs_measured(self.cv)


def _fmt(v: float | None, scale: float, unit: str, se: float | None) -> str:
    if v is None or not math.isfinite(v):
        return "unknown"
    s = f"{v * scale:.4g}"
    if se is not None and math.isfinite(se):
        s += f" ± {se * scale:.2g}"
    return f"{s} {unit}"


def _f(v: Any) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


# --- the main entry point --------------------------------------------------------------


def _identify_data(d: _Data, *, free_k_cp: bool) -> IdentifyResult:
    warnings: list[str] = []
    if len(d) == 0:
        raise AnalysisError("the campaign has no cases to identify from")
    springs, noise = _fit_springs(d, free_k_cp=free_k_cp, warnings=warnings)
    by_case = {i: s for s in springs for i in s.cases}
    cases: list[dict[str, Any]] = []
    # per-case direct inversions
    unexplained: list[str] = []
    d_case = np.full(len(d), np.nan)
    d_sig = np.full(len(d), np.nan)
    for i in range(len(d)):
        s = by_case[i]
        mu = float(d.mu[i])
        e = d.uf[i] / d.u0[i] if np.isfinite(d.uf[i]) else math.nan
        zeta = zeta_from_restitution(float(e))
        if math.isfinite(e) and e >= 1:
            warnings.append(
                f"{d.case[i]}: u_rel_f >= u_rel_0 (restitution {e:.3f} >= 1); no damping can be inferred"
            )
        z_for_k = zeta if math.isfinite(zeta) else 0.0
        k_c = stiffness_from_impact_time(float(d.t_imp[i]), mu, z_for_k, float(d.k_i[i]))
        se_t = float(noise["t_imp"].sigma[i]) if np.isfinite(d.t_imp[i]) else math.nan
        k_c_se = 2.0 * k_c * se_t / float(d.t_imp[i]) if math.isfinite(k_c) else math.nan
        k_ser = float(T.series_stiffness(k_c, d.k_i[i])) if math.isfinite(k_c) else math.nan
        # damping: b from zeta with the (implied or modelled) stiffness
        k_model = float(
            T.equivalent_stiffness_self_consistent(
                s.k_cp_fit, s.p if math.isfinite(s.p) else 0.0, d.u0[i], mu
            )
        )
        k_for_b = k_ser if math.isfinite(k_ser) else float(T.series_stiffness(k_model, d.k_i[i]))
        b = 2.0 * zeta * math.sqrt(k_for_b * mu) if math.isfinite(zeta) else math.nan
        kc_for_bc = k_c if math.isfinite(k_c) else k_model
        b_c = (
            float(d.b_c[i])
            if np.isfinite(d.b_c[i])
            else float(T.tip_critical_damping(d.m_pt[i], kc_for_bc))
        )
        b_i = series_contact_damping(b, b_c)
        explained = bool(math.isfinite(b_i)) if math.isfinite(b) else None
        damping_note = None
        if explained is False:
            damping_note = (
                f"the measured restitution {e:.3f} needs a damping b = {b:.3g} N s/m, more than the "
                f"probe damper b_c = {b_c:.3g} N s/m allows; eq. 19's series contact damper (b < b_c) "
                f"cannot explain these losses"
            )
            unexplained.append(d.case[i])
        p_case = (
            float(T.pretension_from_stiffness(k_c, s.k_cp_fit, d.u0[i], mu))
            if math.isfinite(k_c)
            else math.nan
        )
        p_given = (
            float(T.pretension_from_stiffness(d.k_c[i], d.k_cp[i], d.u0[i], mu))
            if np.isfinite(d.k_c[i])
            else math.nan
        )
        dd = cavity_length_from_times(
            float(d.t_tot[i]), float(d.t_imp[i]), float(d.u0[i]), float(d.uf[i])
        )
        d_case[i] = dd
        if math.isfinite(dd):
            x = 1.0 / d.u0[i] + 1.0 / d.uf[i]
            se_tot = d.se_t_tot[i]
            se_ti = d.se_t_imp[i]
            se_u0 = d.se_u0[i]
            se_uf = d.se_uf[i]
            if all(np.isfinite(v) for v in (se_tot, se_ti)):
                var = (se_tot**2 + se_ti**2) / x**2
                var += (dd / x) ** 2 * (
                    (se_u0 / d.u0[i] ** 2 if np.isfinite(se_u0) else 0.0) ** 2
                    + (se_uf / d.uf[i] ** 2 if np.isfinite(se_uf) else 0.0) ** 2
                )
                d_sig[i] = math.sqrt(var)
        outlier_reasons: list[str] = []
        if i in s.outliers_t_imp:
            outlier_reasons.append(
                f"t_imp residual {s.z_t_imp.get(i, math.nan):+.1f} sigma off the spring's eq. 13 fit"
            )
        if i in s.outliers_u_rel_f:
            outlier_reasons.append("u_rel_f off the spring's damping fit")
        cases.append(
            {
                "case": d.case[i],
                "k_cp": float(d.k_cp[i]),
                "u_rel_0": float(d.u0[i]),
                "mu": mu,
                "k_c": _f(k_c),
                "k_c_stderr": _f(k_c_se),
                "k_c_model": _f(k_model),
                "k_c_given": _f(d.k_c[i]),
                "p_case": _f(p_case),
                "p_given_k_c": _f(p_given),
                "restitution": _f(e),
                "zeta": _f(zeta),
                "b": _f(b),
                "b_c": _f(b_c),
                "b_i": _f(b_i),
                "b_i_explained": explained,
                "damping_note": damping_note,
                "d_dc": _f(dd),
                "z_t_imp": _f(s.z_t_imp.get(i)),
                "z_u_rel_f": _f(s.z_u_rel_f.get(i)),
                "outlier": bool(outlier_reasons),
                "outlier_reasons": outlier_reasons,
                "outlier_given_k_c": False,
            }
        )
    if unexplained:
        warnings.append(
            f"in {len(unexplained)} of {len(d)} cases ({', '.join(unexplained)}) the measured losses exceed "
            "what the probe damper allows: the restitution needs a damping b larger than b_c (eq. 20 or "
            "given), and eq. 19's series contact damper can only lower b below b_c; b_i is undefined there "
            "(see each case's damping_note)"
        )
    # d_dc across cases
    have = np.isfinite(d_case)
    d_dc: float | None = None
    d_se: float | None = None
    d_out: list[int] = []
    if have.any():
        if not np.isfinite(d_sig[have]).all():
            # homoscedastic y = t_tot - t_imp = d_dc x, x = 1/u0 + 1/u_f: sigma_d,i = sigma_y / x_i
            x = 1.0 / d.u0 + 1.0 / d.uf
            m0 = float(np.nanmedian(d_case))
            y_res = list(((d_case - m0) * x)[have])
            sy = _robust_scale(y_res, 1)
            if sy is None:
                sy = _DEFAULT_REL_SIGMA * float(np.nanmedian(np.abs(d_case * x)))
                warnings.append(
                    "too few cases to estimate the scatter of t_tot; 5 % was assumed for d_dc's error"
                )
            d_sig = np.where(np.isfinite(d_sig), d_sig, sy / x)
            noise["d_dc"] = _Noise(d_sig, "scatter", sy, int(have.sum()) - 1)
        else:
            noise["d_dc"] = _Noise(d_sig, "stderr", None)
        m, se, d_out, redchi = _robust_mean(
            d_case, d_sig, threshold=_threshold(noise["d_dc"], noise["d_dc"].dof)
        )
        if noise["d_dc"].source == "stderr" and redchi and redchi > 1 and se is not None:
            se *= math.sqrt(redchi)
        d_dc, d_se = _f(m), _f(se)
        for i in d_out:
            cases[i]["outlier"] = True
            cases[i]["outlier_reasons"].append("d_dc implied by t_tot off the campaign's fit")
        spread = (np.nanmin(d_case), np.nanmax(d_case))
        if d_dc is not None and (spread[1] - spread[0]) > 0.2 * d_dc:
            warnings.append(
                f"the cases imply cavity lengths from {1e3 * spread[0]:.2f} to {1e3 * spread[1]:.2f} mm "
                f"(eqs. 1, 3, 24); one d_dc does not explain every t_tot"
            )
    else:
        warnings.append("no case has t_tot, t_imp, u_rel_0 and u_rel_f together; d_dc is unknown")
    # springs for output (+ eq. 13 fitted to the campaign's own k_c column)
    spring_out: list[dict[str, Any]] = []
    for s in springs:
        pg = np.array(
            [
                cases[i]["p_given_k_c"] if cases[i]["p_given_k_c"] is not None else np.nan
                for i in s.cases
            ]
        )
        pg_out: list[int] = []
        pg_m: float | None = None
        pg_se: float | None = None
        if np.isfinite(pg).any():
            med = float(np.nanmedian(pg))
            mad = float(np.nanmedian(np.abs(pg - med)))
            scale = max(1.4826 * mad, 0.1 * abs(med), 1e-6)
            pg_out = [
                s.cases[j]
                for j in range(len(pg))
                if np.isfinite(pg[j]) and abs(pg[j] - med) > OUTLIER_SIGMA * scale
            ]
            keep = [
                pg[j] for j in range(len(pg)) if np.isfinite(pg[j]) and s.cases[j] not in pg_out
            ]
            pg_m = float(np.mean(keep)) if keep else None
            pg_se = float(np.std(keep, ddof=1) / math.sqrt(len(keep))) if len(keep) > 1 else None
            for i in pg_out:
                cases[i]["outlier_given_k_c"] = True
                warnings.append(
                    f"{d.case[i]}: the campaign's k_c = {d.k_c[i]:g} N/m needs p = {1e3 * pg[s.cases.index(i)]:.2f} mm "
                    f"by eq. 13, an outlier of spring k_cp = {s.k_cp:g} N/m (median {1e3 * med:.2f} mm)"
                )
        names = [d.case[i] for i in s.cases]
        outl = sorted({d.case[i] for i in (*s.outliers_t_imp, *s.outliers_u_rel_f)})
        spring_out.append(
            {
                "k_cp": _f(s.k_cp_fit),
                "k_cp_nominal": s.k_cp,
                "k_cp_stderr": _f(s.k_cp_stderr),
                "p": _f(s.p),
                "p_stderr": _f(s.p_stderr),
                "b": _f(s.b),
                "b_stderr": _f(s.b_stderr),
                "cases": names,
                "outliers": outl,
                "n_t_imp": s.n_t_imp,
                "n_u_rel_f": s.n_u_rel_f,
                "redchi_t_imp": _f(s.redchi_t_imp),
                "redchi_u_rel_f": _f(s.redchi_u_rel_f),
                "p_given_k_c": _f(pg_m),
                "p_given_k_c_stderr": _f(pg_se),
                "outliers_given_k_c": [d.case[i] for i in pg_out],
            }
        )
    reports = {}
    for s in springs:
        reports[f"{s.k_cp:g}:t_imp"] = s.report_t_imp
        reports[f"{s.k_cp:g}:u_rel_f"] = s.report_u_rel_f
    noise_out = {
        q: {"source": nz.source, "sigma": _f(nz.scale), "birge_factor": nz.birge}
        for q, nz in noise.items()
    }
    return IdentifyResult(
        springs=spring_out,
        cases=cases,
        d_dc=d_dc,
        d_dc_stderr=d_se,
        noise=noise_out,
        warnings=list(dict.fromkeys(warnings)),
        free_k_cp=free_k_cp,
        reports=reports,
        d_dc_outliers=[d.case[i] for i in d_out],
    )


def identify_campaign(
    campaign: Campaign, *, free_k_cp: bool = False, cv: bool = True, simulate: bool = True
) -> IdentifyResult:
    """Identify pretension, damping and cavity length from a campaign, with LOO cross-validation.

    Parameters
    ----------
    campaign : Campaign
        The campaign (see :func:`dockfit.campaign.load_campaign`).
    free_k_cp : bool, optional
        Fit each spring's ``k_cp`` too (default: ``k_cp`` as given).
    cv : bool, optional
        Run the leave-one-out cross-validation (default True).
    simulate : bool, optional
        Include the simulator's predictions (the paper's "sim." columns) in the
        cross-validation when :mod:`dockfit.sim` is available.

    Returns
    -------
    IdentifyResult
        The identified parameters, per-case quantities, warnings and ``cv``.
    """
    d = _Data.from_table(campaign.table)
    res = _identify_data(d, free_k_cp=free_k_cp)
    res.warnings = list(dict.fromkeys([*campaign.warnings, *res.warnings]))
    if cv:
        res.cv = _cross_validate_data(
            d, free_k_cp=free_k_cp, simulate=simulate, warnings=res.warnings
        )
    return res


# --- predictions and cross-validation --------------------------------------------------


def _paper_theory(d: _Data, i: int) -> tuple[float, float]:
    """Eq. 14 t_imp and eq. 20 restitution with the case's own k_c (or eq. 13 from p)."""
    kw = _paper_kwargs(d, i)
    if kw is None:
        return math.nan, math.nan
    pr = T.predict(**kw)
    return pr.t_imp, pr.u_rel_f


def _paper_kwargs(d: _Data, i: int) -> dict[str, Any] | None:
    k_c = _f(d.k_c[i])
    p = _f(d.p[i])
    if k_c is None and p is None:
        return None
    kw: dict[str, Any] = {
        "m_c": float(d.m_c[i]),
        "m_t": float(d.m_t[i]),
        "m_pt": float(d.m_pt[i]),
        "u_rel_0": float(d.u0[i]),
        "k_c": k_c,
        "k_cp": float(d.k_cp[i]),
        "p": p,
        "b_c": _f(d.b_c[i]),
        "b_i": _f(d.b_i[i]),
    }
    return kw


def _paper_sim(d: _Data, i: int) -> tuple[float, float, float | None]:
    """The simulator in impedance mode (gains of eq. 12) with the case's parameters."""
    from dockfit.params import Params
    from dockfit.sim import simulate

    kw = _paper_kwargs(d, i)
    if kw is None:
        return math.nan, math.nan, None
    k_c = kw["k_c"]
    if k_c is None:
        k_c = float(
            T.equivalent_stiffness_self_consistent(kw["k_cp"], kw["p"], kw["u_rel_0"], d.mu[i])
        )
    prm = Params(
        m_c=kw["m_c"],
        m_t=kw["m_t"],
        m_pt=kw["m_pt"],
        k_cp=kw["k_cp"],
        k_c=k_c,
        b_c=kw["b_c"],
        b_i=kw["b_i"],
        d_dc=_f(d.d_dc[i]),
        t_d=_f(d.t_d[i]),
    )
    r = simulate(prm, float(d.u0[i]), mode="impedance", dense=False)
    return float(r.t_imp), float(r.u_rel_f), _f(getattr(r, "t_tot", None))


def _t_tot(d_dc: float | None, u0: float, t_imp: float, uf: float) -> float:
    if d_dc is None or not all(math.isfinite(v) for v in (u0, t_imp, uf)) or uf <= 0:
        return math.nan
    return float(T.total_time(T.entering_time(d_dc, u0), t_imp, T.exiting_time(d_dc, uf)))


def _predict_identified(train: IdentifyResult, d: _Data, i: int) -> tuple[float, float, float]:
    """Predict case ``i`` from parameters identified on other cases."""
    k_cp = float(d.k_cp[i])
    sp = next((s for s in train.springs if s["k_cp_nominal"] == k_cp), None)
    ps = [s["p"] for s in train.springs if s["p"] is not None]
    bs = [s["b"] for s in train.springs if s["b"] is not None]
    p = sp["p"] if sp is not None and sp["p"] is not None else (float(np.median(ps)) if ps else 0.0)
    kcp = sp["k_cp"] if sp is not None and sp["k_cp"] is not None else k_cp
    if sp is not None and sp["b"] is not None:
        b = sp["b"]
    elif bs:
        # no damping for this spring in training: the pooled damping ratio of the other cases
        zs = [c["zeta"] for c in train.cases if c["zeta"] is not None]
        z = float(np.median(zs)) if zs else 0.0
        k = float(T.equivalent_stiffness_self_consistent(kcp, p, d.u0[i], d.mu[i]))
        b = 2 * z * math.sqrt(k * d.mu[i])
    else:
        b = float(
            T.tip_critical_damping(
                d.m_pt[i], T.equivalent_stiffness_self_consistent(kcp, p, d.u0[i], d.mu[i])
            )
        )
    _, _, t, uf = model_times(
        k_cp=kcp, p=p, b=b, u_rel_0=d.u0[i : i + 1], mu=d.mu[i : i + 1], k_i=d.k_i[i : i + 1]
    )
    d_dc = _f(d.d_dc[i]) if np.isfinite(d.d_dc[i]) else train.d_dc
    return float(t[0]), float(uf[0]), _t_tot(d_dc, float(d.u0[i]), float(t[0]), float(uf[0]))


def _pct(pred: float, meas: float) -> float | None:
    if not (math.isfinite(pred) and math.isfinite(meas)) or meas == 0:
        return None
    return 100.0 * abs(pred - meas) / abs(meas)


def _cross_validate_data(
    d: _Data, *, free_k_cp: bool, simulate: bool, warnings: list[str]
) -> dict[str, Any]:
    n = len(d)
    sim_ok = simulate
    if simulate:
        try:
            from dockfit.sim import simulate as _sim  # noqa: F401
        except ImportError:
            sim_ok = False
            warnings.append(
                "the simulator (dockfit.sim) is not available; the simulation columns are empty"
            )
    rows: list[dict[str, Any]] = []
    for i in range(n):
        others = [j for j in range(n) if j != i]
        train = _identify_data(d.subset(others), free_k_cp=free_k_cp) if others else None
        t_id, u_id, tt_id = (
            _predict_identified(train, d, i) if train is not None else (math.nan,) * 3
        )
        t_th, u_th = _paper_theory(d, i)
        d_dc_paper = _f(d.d_dc[i]) if np.isfinite(d.d_dc[i]) else (train.d_dc if train else None)
        tt_th = _t_tot(d_dc_paper, float(d.u0[i]), t_th, u_th)
        t_sim = u_sim = tt_sim = math.nan
        if sim_ok:
            try:
                t_sim, u_sim, tt_s = _paper_sim(d, i)
                tt_sim = (
                    tt_s
                    if (tt_s is not None and np.isfinite(d.d_dc[i]))
                    else _t_tot(d_dc_paper, float(d.u0[i]), t_sim, u_sim)
                )
            except (
                Exception
            ) as exc:  # the simulator is another engineer's; never let it kill identify
                warnings.append(f"{d.case[i]}: simulation failed ({type(exc).__name__}: {exc})")
        rows.append(
            {
                "case": d.case[i],
                "t_imp": _f(d.t_imp[i]),
                "u_rel_f": _f(d.uf[i]),
                "t_tot": _f(d.t_tot[i]),
                "t_imp_identified": _f(t_id),
                "u_rel_f_identified": _f(u_id),
                "t_tot_identified": _f(tt_id),
                "t_imp_theory": _f(t_th),
                "u_rel_f_theory": _f(u_th),
                "t_tot_theory": _f(tt_th),
                "t_imp_sim": _f(t_sim),
                "u_rel_f_sim": _f(u_sim),
                "t_tot_sim": _f(tt_sim),
                "d_dc_train": train.d_dc if train else None,
            }
        )
    summary: dict[str, Any] = {}
    for q in ("t_imp", "u_rel_f", "t_tot"):
        summary[q] = {}
        for m in ("theory", "sim", "identified"):
            errs = [
                _pct(
                    r[f"{q}_{m}"] if r[f"{q}_{m}"] is not None else math.nan,
                    r[q] if r[q] is not None else math.nan,
                )
                for r in rows
            ]
            for r, e in zip(rows, errs, strict=True):
                r[f"e_{q}_{m}_pct"] = e
            vals = [e for e in errs if e is not None]
            summary[q][m] = {"mean_abs_pct": float(np.mean(vals)) if vals else None, "n": len(vals)}
        summary[q]["paper_printed_mean_pct"] = PAPER_MEAN_ERRORS[q]
    return {
        "method": (
            "leave-one-out: each case predicted from p, b (per spring) and d_dc identified on the other "
            "cases only; 'theory' = eq. 14 and the eq. 20 Kelvin-Voigt restitution with the campaign's k_c; "
            "'sim' = the simulator with the same parameters; t_tot of theory/sim uses the campaign's d_dc, "
            "else the d_dc identified on the other cases. Errors are |pred - meas| / meas, as in the paper."
        ),
        "errors": summary,
        "cases": rows,
    }


def cross_validate(
    campaign: Campaign, *, free_k_cp: bool = False, simulate: bool = True
) -> dict[str, Any]:
    """Leave-one-out cross-validated prediction errors of t_imp, u_rel_f and t_tot.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    free_k_cp : bool, optional
        Fit ``k_cp`` too.
    simulate : bool, optional
        Include the simulator's predictions when available.

    Returns
    -------
    dict
        ``method``, ``errors`` (per quantity and model: mean absolute % error and count,
        with the paper's printed mean error) and ``cases`` (per-case predictions/errors).
    """
    d = _Data.from_table(campaign.table)
    w: list[str] = []
    out = _cross_validate_data(d, free_k_cp=free_k_cp, simulate=simulate, warnings=w)
    out["warnings"] = w
    return out


# --- twin campaigns (known truth) ------------------------------------------------------

#: The paper's campaign design: (case, m_c, m_t, k_cp, u_rel_0).
PAPER_DESIGN: tuple[tuple[str, float, float, float, float], ...] = (
    ("A-1", 23.0, 15.1, 130.0, 0.019),
    ("A-2", 23.0, 15.1, 130.0, 0.025),
    ("A-3", 23.0, 15.1, 130.0, 0.038),
    ("B-1", 23.0, 15.1, 220.0, 0.015),
    ("B-2", 23.0, 15.1, 220.0, 0.018),
    ("B-3", 23.0, 15.1, 220.0, 0.038),
    ("C-1", 23.0, 15.1, 270.0, 0.016),
    ("C-2", 23.0, 15.1, 270.0, 0.025),
    ("C-3", 23.0, 15.1, 270.0, 0.029),
    ("D", 19.2, 15.1, 220.0, 0.022),
    ("E", 23.0, 17.15, 220.0, 0.018),
)


def make_twin_campaign(
    *,
    p: dict[float, float],
    b: dict[float, float],
    d_dc: float,
    seed: int = 0,
    design: Sequence[tuple[str, float, float, float, float]] = PAPER_DESIGN,
    m_pt: float = 0.003,
    k_i: float = math.inf,
    sigma_t_imp: float = 0.01,
    sigma_u_rel_f: float = 0.0005,
    sigma_t_tot: float = 0.02,
    with_stderr: bool = True,
    outliers: dict[str, float] | None = None,
    simulator: bool = False,
) -> Campaign:
    """A campaign with known truth: the model's (or the simulator's) values plus Gaussian noise.

    Parameters
    ----------
    p : dict
        True pretension per spring ``{k_cp: p}``, m.
    b : dict
        True effective damping per spring ``{k_cp: b}``, N·s/m (the simulator gets
        ``b_c = b`` and a nearly rigid, undamped-enough contact).
    d_dc : float
        True cavity length, m.
    seed : int, optional
        Random seed.
    design : sequence, optional
        ``(case, m_c, m_t, k_cp, u_rel_0)`` rows (default the paper's 11 cases).
    m_pt : float, optional
        Probe-tip mass, kg.
    k_i : float, optional
        Contact stiffness used by the closed-form twin, N/m.
    sigma_t_imp, sigma_u_rel_f, sigma_t_tot : float, optional
        One-sigma noise of the measured columns (s, m/s, s).
    with_stderr : bool, optional
        Write the ``*_stderr`` columns (the true sigmas).
    outliers : dict, optional
        ``{case: factor}``: multiply that case's measured ``t_imp`` by ``factor`` (planted outlier).
    simulator : bool, optional
        Use :func:`dockfit.sim.simulate` (passive mode with the pretension) instead of the
        closed-form model.

    Returns
    -------
    Campaign
        The noisy campaign (``k_c`` and ``p`` columns left empty: to be identified).
    """
    from dockfit.campaign import campaign_from_rows

    rng = np.random.default_rng(seed)
    rows = []
    for case, m_c, m_t, k_cp, u0 in design:
        mu = float(T.two_body_mass(m_c, m_t))
        if simulator:
            from dockfit.params import Params
            from dockfit.sim import simulate

            k_c_true = float(T.equivalent_stiffness_self_consistent(k_cp, p[k_cp], u0, mu))
            prm = Params(
                m_c=m_c, m_t=m_t, m_pt=m_pt, k_cp=k_cp, k_c=k_c_true, b_c=b[k_cp], d_dc=d_dc
            )
            r = simulate(prm, u0, mode="impedance", dense=False)
            t_imp, uf = float(r.t_imp), float(r.u_rel_f)
            t_tot = _t_tot(d_dc, u0, t_imp, uf)
        else:
            _, _, t, u = model_times(
                k_cp=k_cp, p=p[k_cp], b=b[k_cp], u_rel_0=np.array([u0]), mu=np.array([mu]), k_i=k_i
            )
            t_imp, uf = float(t[0]), float(u[0])
            t_tot = _t_tot(d_dc, u0, t_imp, uf)
        row: dict[str, Any] = {
            "case": case,
            "m_c": m_c,
            "m_t": m_t,
            "m_pt": m_pt,
            "k_cp": k_cp,
            "u_rel_0": u0,
            "t_imp": t_imp + rng.normal(0, sigma_t_imp),
            "u_rel_f": uf + rng.normal(0, sigma_u_rel_f),
            "t_tot": t_tot + rng.normal(0, sigma_t_tot),
            "t_d": 1.5,
        }
        if not math.isinf(k_i):
            row["k_i"] = k_i
        if outliers and case in outliers:
            row["t_imp"] *= outliers[case]
        if with_stderr:
            row.update(
                t_imp_stderr=sigma_t_imp, u_rel_f_stderr=sigma_u_rel_f, t_tot_stderr=sigma_t_tot
            )
        rows.append(row)
    return campaign_from_rows(rows, source="twin campaign")
