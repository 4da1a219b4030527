"""The entry point: identify a campaign and assemble the typed result."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dockfit import theory as T  # noqa: N812
from dockfit._progress import DELAY_S, Progress
from dockfit.errors import AnalysisError
from dockfit.identification.bounds import profile_bound
from dockfit.identification.cavity import CavityFit, fit_cavity
from dockfit.identification.crossval import cross_validate_arrays
from dockfit.identification.data import CampaignArrays, spring_groups
from dockfit.identification.eq13 import Eq13Fit, fit_eq13_k_c, fit_eq13_t_imp, implied_stiffness
from dockfit.identification.fit import (
    OUTLIER_SIGMA,
    QUANTITIES,
    PassiveFit,
    add_report,
    fit_passive,
)
from dockfit.identification.model import (
    IDX_B_C,
    IDX_K_CP,
    IDX_LOSS,
    IDX_P,
    LOSS_MODELS,
    param_names,
)
from dockfit.identification.result import (
    CaseFit,
    CrossValidation,
    IdentifyResult,
    LossChoice,
    NoiseModel,
    ParameterEstimate,
    RoundTrip,
    SpringFit,
)
from dockfit.warn import collect, warn

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.campaign import Campaign

__all__ = ["LOSS_RULE", "MODEL", "OUTLIER_RULE", "cross_validate", "identify_campaign"]

FArr = NDArray[np.float64]

#: The model, in words (the JSON's ``model``).
MODEL = (
    "passive pretensioned spring, as `simulate --mode passive --p P --k-cp K --b-c B` solves it: "
    "exact slow-mode closed form (massless tip, rigid contact) corrected by the simulator at the "
    "estimate until converged; p, b_c (and k_cp with --free-k-cp) per spring from t_imp and u_rel_f; "
    "d_dc from t_tot, t_imp, u_rel_0, u_rel_f (eqs. 1, 3, 24). p_eq13: the paper's describing function."
)
#: The same with the friction loss model.
MODEL_FRICTION = MODEL.replace("--b-c B", "--b-c 0 --f-cp F").replace(
    "p, b_c (and", "p, the guide's Coulomb friction f_cp (and"
)
#: How the loss model is chosen, in words.
LOSS_RULE = (
    "each spring's losses are either the viscous probe damper b_c or the Coulomb friction f_cp "
    "of the probe's guide (one parameter per spring either way); both are fitted and the one "
    "with the smaller chi-square at the viscous fit's error scale (over the measurements both "
    "keep) is used: equal parameter counts, so this is the likelihood (and AIC) comparison. "
    "Viscous damping gives a restitution that does not rise with the closing speed; friction "
    "takes a fixed share of a small impact's energy, so its restitution rises with speed"
)
#: The outlier rule, in words.
OUTLIER_RULE = (
    f"deletion residual beyond {OUTLIER_SIGMA:g} sigma with given standard errors, or beyond the "
    "Student-t quantile of the same tail probability when the scale is estimated from the "
    "campaign's scatter; flagged one at a time per spring and quantity (at most a minority, >= 3 "
    "left), and left out of the final fit; d_dc likewise about a weighted median"
)

_UNITS = {"p": "m", "b_c": "N s/m", "f_cp": "N", "k_cp": "N/m"}


def _f(v: Any) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _estimate(pf: PassiveFit, s: int, j: int, free_k_cp: bool) -> ParameterEstimate:
    name = param_names(pf.loss)[j]
    fric = pf.loss == "friction"
    unit = _UNITS[name]
    val = float(pf.x[s, j])
    k = pf.k_cp_nominal[s]
    if j == IDX_K_CP and not pf.vary[s, j]:
        note = "k_cp needs t_imp at two or more speeds" if free_k_cp else ""
        return ParameterEstimate(name, val, None, "given", unit, note=note)
    if not pf.vary[s, j]:
        if j == IDX_P:
            return ParameterEstimate(
                name, None, None, "not identifiable", unit,
                note="no measured t_imp for this spring",
            )  # fmt: skip
        return ParameterEstimate(
            name, val, None, "not identifiable", unit,
            note="no measured u_rel_f for this spring; "
            + ("no friction (and no damper) was assumed" if fric
               else "eq. 20's b_c (simulate's default) was used"),
        )  # fmt: skip
    if pf.lsq.at_lower[s, j]:
        bound = _f(profile_bound(pf, s, j))
        why = {
            IDX_P: "the measured t_imp are at or beyond what an unpretensioned spring gives",
            IDX_B_C: "the measured restitution is at or above what "
            + ("a frictionless" if fric else "an undamped")
            + " probe gives",
            IDX_K_CP: "k_cp at the lower limit of the fit",
        }[j]
        sc, u_txt = (1e3, "mm") if j == IDX_P else (1.0, unit)
        warn(
            f"spring k_cp = {k:g} N/m: {name} is at its lower limit {pf.lower[s, j] * sc:g} {u_txt} "
            f"({why}); only a one-sided 95 % upper bound is given"
            + (f": {name} <= {bound * sc:.3g} {u_txt}" if bound is not None else "")
        )
        return ParameterEstimate(
            name, float(pf.lower[s, j]), None, "bound", unit, bound, "upper", why
        )
    if pf.lsq.at_upper[s, j]:
        why = {
            IDX_P: "p at the upper limit of the fit",
            IDX_B_C: "the measured losses exceed what the probe damper produces below 90 % of the "
            "slow mode's critical damping"
            if not fric
            else "the measured losses exceed what a guide friction below 90 % of the peak spring "
            "force produces",
            IDX_K_CP: "k_cp at the upper limit of the fit",
        }[j]
        warn(f"spring k_cp = {k:g} N/m: {why}; {name} is a lower bound")
        return ParameterEstimate(
            name, float(pf.upper[s, j]), None, "bound", unit, float(pf.upper[s, j]), "lower", why
        )
    se = pf.stderr(s, j)
    if not math.isfinite(se):
        return ParameterEstimate(
            name, val, None, "not identifiable", unit,
            note="the data fix this value but not its uncertainty (no standard errors given and "
            "no degrees of freedom left)",
        )  # fmt: skip
    return ParameterEstimate(name, val, se, "identified", unit)


def _covariance(
    pf: PassiveFit, s: int, ests: list[ParameterEstimate], cav: CavityFit
) -> tuple[list[str], list[list[float]]]:
    idx = [
        j for j, e in zip((IDX_P, IDX_B_C, IDX_K_CP), ests, strict=True) if e.status == "identified"
    ]
    names = [param_names(pf.loss)[j] for j in idx]
    f = np.array([pf.widening(j) for j in idx])  # the stderrs' Student-t widening
    cov = np.asarray(pf.lsq.cov[s], dtype=float)[np.ix_(idx, idx)] * np.outer(f, f)
    d_ok = cav.identifiable and math.isfinite(cav.stderr)
    if d_ok:
        c = cav.cross.get(s, np.zeros(3))[idx] * f * cav.widening if idx else np.zeros(0)
        full = np.zeros((len(idx) + 1, len(idx) + 1))
        full[: len(idx), : len(idx)] = cov
        full[-1, -1] = cav.stderr**2
        full[: len(idx), -1] = full[-1, : len(idx)] = c
        for _ in range(30):  # keep it a covariance (the cross terms are propagated)
            if len(full) < 2 or float(np.min(np.linalg.eigvalsh(full))) >= -1e-15 * float(
                np.max(np.diag(full))
            ):
                break
            full[: len(idx), -1] *= 0.7
            full[-1, : len(idx)] *= 0.7
        names, cov = [*names, "d_dc"], full
    return names, [[float(v) for v in row] for row in cov]


def _campaign_p(
    d: CampaignArrays, idx: list[int], k: float, p: ParameterEstimate, p_eq13: float | None
) -> float | None:
    """The spring's ``p`` as the campaign states it; a warning when the data contradict it."""
    vals = d.p[idx]
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return None
    if float(np.ptp(vals)) > 1e-9:
        warn(
            f"spring k_cp = {k:g} N/m: the campaign's p column differs between its cases "
            f"({', '.join(f'{1e3 * v:g}' for v in np.unique(vals))} mm); it is not compared "
            "with the identified p"
        )
        return None
    given = float(vals[0])
    if p.status == "identified" and p.stderr and p.value is not None:
        off = abs(given - p.value) / p.stderr
        far = off > 3.0
        how = f"{off:.1f} standard errors from"
    elif p.status == "bound" and p.bound is not None:
        far = given > p.bound if p.bound_side == "upper" else given < p.bound
        how = "outside the one-sided 95 % bound of"
    else:
        return given
    if far:
        eq = (
            f"; eq. 13's describing-function p_eq13 = {1e3 * p_eq13:.3g} mm is the one it matches"
            if p_eq13 is not None and abs(p_eq13 - given) <= 0.1 * max(given, 1e-4)
            else ""
        )
        warn(
            f"spring k_cp = {k:g} N/m: the campaign's p = {1e3 * given:.3g} mm is {how} the "
            f"physical pretension the measurements give ({p.labelled(1e3, 'mm')}){eq}; "
            "simulate with the identified p"
            + (" (in a parameter file: p for the spring, p_eq13 for eq. 13)" if eq else "")
        )
    return given


def _springs(
    d: CampaignArrays, pf: PassiveFit, cav: CavityFit, eq_k: Eq13Fit, eq_t: Eq13Fit, free_k_cp: bool
) -> list[SpringFit]:
    out: list[SpringFit] = []
    m = pf.meas
    for s, (k, idx) in enumerate(zip(pf.k_cp_nominal, pf.cases, strict=True)):
        ests = [_estimate(pf, s, j, free_k_cp) for j in (IDX_P, IDX_LOSS, IDX_K_CP)]
        names, cov = _covariance(pf, s, ests, cav)
        if pf.loss == "friction":
            b_c, f_cp = _held("b_c", "friction"), ests[1]
        else:
            b_c, f_cp = ests[1], _held("f_cp", "viscous")
        sel = m.spring == s
        use = sel & pf.inlier
        r = pf.lsq.residual[pf.lsq_groups == s]
        n_par = int(pf.lsq.free[s].sum())
        kc_val, kc_se = _f(eq_k.value[s]), _f(eq_k.stderr[s])
        t_val, t_se = _f(eq_t.value[s]), _f(eq_t.stderr[s])
        src = "campaign k_c" if kc_val is not None else ("t_imp" if t_val is not None else None)
        out.append(
            SpringFit(
                k_cp_nominal=k,
                cases=[d.case[i] for i in idx],
                k_cp=ests[2],
                p=ests[0],
                b_c=b_c,
                f_cp=f_cp,
                p_eq13=kc_val if kc_val is not None else t_val,
                p_eq13_stderr=kc_se if kc_val is not None else t_se,
                p_eq13_source=src,
                p_eq13_k_c=kc_val,
                p_eq13_k_c_stderr=kc_se,
                p_eq13_k_c_outliers=[d.case[i] for i in eq_k.outliers[s]],
                p_eq13_t_imp=t_val,
                p_eq13_t_imp_stderr=t_se,
                p_campaign=_campaign_p(d, idx, k, ests[0], kc_val if kc_val is not None else t_val),
                covariance_names=names,
                covariance=cov,
                outliers=sorted({d.case[int(i)] for i in m.case[sel & ~pf.inlier]}),
                n_t_imp=int((use & (m.kind == 0)).sum()),
                n_u_rel_f=int((use & (m.kind == 1)).sum()),
                chi2=float(np.sum(r**2)) if r.size else None,
                dof=float(r.size - n_par) if r.size else None,
                lmfit_names=dict(zip(param_names(pf.loss), pf.lsq.names[s], strict=True))
                if pf.lsq.names
                else {},
            )
        )
    return out


def _held(name: str, loss: str) -> ParameterEstimate:
    """The loss parameter the chosen loss model does not have: held at 0."""
    note = (
        "the friction model: the losses are the guide's friction f_cp, no viscous damper"
        if loss == "friction"
        else "the viscous model: the losses are the damper b_c, no guide friction"
    )
    return ParameterEstimate(name, 0.0, None, "given", _UNITS[name], note=note)


def _fit_losses(
    d: CampaignArrays, loss: str, *, free_k_cp: bool, simulate: bool, on_sim: Any
) -> tuple[PassiveFit, LossChoice]:
    """Fit the loss model(s) asked for; with ``"auto"`` both, and keep the better one."""
    if loss != "auto":
        if loss not in LOSS_MODELS:
            raise AnalysisError(f"loss model {loss!r} is unknown; use auto, viscous or friction")
        pf = fit_passive(d, free_k_cp=free_k_cp, simulate=simulate, on_sim=on_sim, loss=loss)
        return pf, LossChoice(loss, "given", {loss: _chi2(pf, pf)}, LOSS_RULE)
    # lmfit's record of the fit with bound parameters held: only for the model kept
    with collect() as w_v:
        pf_v = fit_passive(d, free_k_cp=free_k_cp, simulate=simulate, on_sim=on_sim, report=False)
    with collect() as w_f:
        pf_f = fit_passive(
            d, free_k_cp=free_k_cp, simulate=simulate, on_sim=on_sim, loss="friction",
            report=False,
        )  # fmt: skip
    chi2 = {"viscous": _chi2(pf_v, pf_v), "friction": _chi2(pf_f, pf_v)}
    both = pf_v.meas.kind.size > 0 and all(math.isfinite(v) for v in chi2.values())
    pick = "friction" if both and chi2["friction"] < chi2["viscous"] else "viscous"
    pf, msgs = (pf_f, w_f) if pick == "friction" else (pf_v, w_v)
    with collect() as w_r:
        add_report(pf.lsq, pf.problem)
    for msg in [*msgs, *w_r]:
        warn(msg)
    return pf, LossChoice(pick, "auto", chi2, LOSS_RULE)


def _chi2(pf: PassiveFit, ref: PassiveFit) -> float:
    """Chi-square of ``pf``'s fit at ``ref``'s error scale, over the inliers of both."""
    m = pf.meas
    use = pf.inlier & ref.inlier
    if not use.any():
        return math.nan
    pred = pf.problem.predict(pf.x)
    r = (m.y - pred) / ref.sigma
    return float(np.sum(r[use] ** 2))


def _paper_damping(d: CampaignArrays, i: int, k_c: float, e: float) -> dict[str, Any]:
    """Eq. 19's reading of the measured restitution (the paper's model, not ``simulate``'s)."""
    zeta = T.damping_ratio_from_restitution(e) if math.isfinite(e) else math.nan
    k_i = d.value("k_i", i)
    k_ser = (
        float(T.series_stiffness(k_c, k_i if k_i is not None else np.inf))
        if math.isfinite(k_c)
        else math.nan
    )
    b = (
        2.0 * zeta * math.sqrt(k_ser * float(d.mu[i]))
        if math.isfinite(zeta) and math.isfinite(k_ser)
        else math.nan
    )
    b_c = d.value("b_c", i)
    if b_c is None and math.isfinite(k_c):
        b_c = float(T.tip_critical_damping(d.m_pt[i], k_c))
    b_i = T.contact_damping_from_series(b, b_c) if b_c is not None else math.nan
    explained = bool(math.isfinite(b_i)) if math.isfinite(b) else None
    note = None
    if explained is False:
        note = (
            f"the measured restitution {e:.3f} needs an effective damping b = {b:.3g} N s/m, more than "
            f"eq. 20's probe damper b_c = {b_c:.3g} N s/m; eq. 19's series contact damper (b < b_c) "
            "cannot explain these losses (the identified b_c of the pretensioned spring can)"
        )
    return {
        "zeta": _f(zeta),
        "b_eq19": _f(b),
        "b_c_eq20": _f(b_c),
        "b_i_eq19": _f(b_i),
        "explained": explained,
        "note": note,
    }


def _cases(
    d: CampaignArrays, pf: PassiveFit, cav: CavityFit, eq_k: Eq13Fit, springs: list[SpringFit]
) -> list[CaseFit]:
    m = pf.meas
    out: list[CaseFit] = []
    t_fit, u_fit = (pf.t_sim, pf.u_sim) if pf.simulated else pf.fitted_prediction
    unexplained: list[str] = []
    kc_out = {i for o in eq_k.outliers for i in o}
    for i in range(len(d)):
        s = int(pf.model.spring[i])
        sp = springs[s]
        c = CaseFit(
            case=d.case[i],
            k_cp=float(d.k_cp[i]),
            u_rel_0=float(d.u0[i]),
            mu=float(d.mu[i]),
            mu_slow=float(d.mu_slow[i]),
        )
        reasons: list[str] = []
        c.t_imp_sim, c.u_rel_f_sim = _f(t_fit[i]), _f(u_fit[i])
        for k, q in enumerate(QUANTITIES):
            j = np.flatnonzero((m.case == i) & (m.kind == k))
            if j.size == 0:
                continue
            jj = int(j[0])
            y, sig = float(m.y[jj]), float(pf.sigma[jj])
            pred = float((t_fit if k == 0 else u_fit)[i])
            z = (y - pred) / sig if math.isfinite(pred) and sig > 0 else math.nan
            known = pf.noise[q].known
            setattr(c, q, y)
            setattr(c, f"{q}_sigma", sig if known else None)
            setattr(c, f"z_{q}", _f(z) if known else None)
            if not pf.inlier[jj]:
                reasons.append(
                    f"{q} deletion residual {pf.z_deletion[jj]:+.1f} sigma off the spring's fit"
                )
        k_c = implied_stiffness(d, i)
        c.k_c = _f(k_c)
        if c.k_c is not None and c.t_imp_sigma is not None and c.t_imp:
            c.k_c_stderr = 2.0 * k_c * c.t_imp_sigma / c.t_imp
        c.k_c_given = d.value("k_c", i)
        if sp.p_eq13 is not None:
            c.k_c_eq13 = float(
                T.equivalent_stiffness_self_consistent(d.k_cp[i], sp.p_eq13, d.u0[i], d.mu[i])
            )
        e = float(d.uf[i] / d.u0[i]) if math.isfinite(d.uf[i]) else math.nan
        c.restitution = _f(e)
        if math.isfinite(e) and e >= 1:
            warn(
                f"{d.case[i]}: u_rel_f >= u_rel_0 (restitution {e:.3f} >= 1); no damping can be inferred from it"
            )
        k_for_b = (
            k_c
            if math.isfinite(k_c)
            else (c.k_c_eq13 if c.k_c_eq13 is not None else float(d.k_cp[i]))
        )
        pdmp = _paper_damping(d, i, k_for_b, e)
        c.zeta, c.b_eq19, c.b_c_eq20, c.b_i_eq19 = (
            pdmp["zeta"],
            pdmp["b_eq19"],
            pdmp["b_c_eq20"],
            pdmp["b_i_eq19"],
        )
        c.b_i_eq19_explained, c.damping_note = pdmp["explained"], pdmp["note"]
        if pdmp["explained"] is False:
            unexplained.append(d.case[i])
        c.d_dc = _f(cav.per_case[i])
        if i in cav.outliers:
            reasons.append("d_dc implied by t_tot off the campaign's fit")
        c.outlier = bool(reasons)
        c.outlier_reasons = reasons
        c.outlier_k_c = i in kc_out
        out.append(c)
    if unexplained:
        warn(
            f"eq. 19 (the paper's dampers in series with eq. 20's b_c) cannot produce the measured losses in "
            f"{len(unexplained)} of {len(d)} cases ({', '.join(unexplained)}): their restitution needs more "
            "damping than b_c; b_i_eq19 is undefined there. The identified "
            + (
                "friction f_cp (the probe guide's, simulate's --f-cp)"
                if pf.loss == "friction"
                else "b_c (the probe damper of simulate)"
            )
            + " reproduces them (see round_trip)"
        )
    for flagged in eq_k.outliers:
        for i in flagged:
            warn(
                f"{d.case[i]}: the campaign's k_c = {d.k_c[i]:g} N/m needs p_eq13 = "
                f"{1e3 * eq_k.per_case[i]:.2f} mm by eq. 13, an outlier of spring k_cp = {d.k_cp[i]:g} N/m"
            )
    return out


def _round_trip(cases: list[CaseFit], pf: PassiveFit) -> dict[str, RoundTrip]:
    out: dict[str, RoundTrip] = {}
    m = pf.meas
    for k, q in enumerate(QUANTITIES):
        zs = []
        for j in np.flatnonzero((m.kind == k) & pf.inlier):
            z = getattr(cases[int(m.case[j])], f"z_{q}")
            if z is not None:
                zs.append(z)
        a = np.abs(np.asarray(zs, dtype=float))
        out[q] = RoundTrip(
            q,
            int(a.size),
            int(np.sum(a < 2.0)),
            float(a.max()) if a.size else None,
            float(np.sum(a**2)) if a.size else None,
        )
    return out


def _identify(
    d: CampaignArrays,
    *,
    free_k_cp: bool,
    cv: bool,
    simulate: bool,
    progress: bool | None,
    loss: str = "auto",
) -> IdentifyResult:
    n = len(d)
    if n == 0:
        raise AnalysisError("the campaign has no cases to identify from")
    groups = spring_groups(d)
    n_fits = 2 if loss == "auto" else 1
    total = (7 * n * n_fits if simulate else 0) + (2 * n if cv else 0)
    with Progress(total, enabled=progress, description="identifying", delay_s=DELAY_S) as bar:
        bar.describe("identifying: simulating the cases")
        pf, choice = _fit_losses(
            d, loss, free_k_cp=free_k_cp, simulate=simulate, on_sim=bar.advance
        )
        cav = fit_cavity(d, pf)
        eq_k = fit_eq13_k_c(d, groups)
        sig_t = np.full(n, np.nan)
        use_t = np.zeros(n, dtype=bool)
        m = pf.meas
        for j in np.flatnonzero(m.kind == 0):
            i = int(m.case[j])
            use_t[i] = bool(pf.inlier[j])
            if pf.noise["t_imp"].known:
                sig_t[i] = pf.sigma[j]
        eq_t = fit_eq13_t_imp(d, groups, use_t, sig_t, widening=pf.noise["t_imp"].widening)
        springs = _springs(d, pf, cav, eq_k, eq_t, free_k_cp)
        cases = _cases(d, pf, cav, eq_k, springs)
        cvres: CrossValidation | None = None
        if cv:
            bar.describe("identifying: cross-validation")
            bar.total = bar.done + 2 * n
            cvres = cross_validate_arrays(
                d,
                free_k_cp=free_k_cp,
                defect=pf.defect if simulate else None,
                simulate=simulate,
                on_fold=lambda: bar.advance(2),
                start={k: pf.x[s] for s, k in enumerate(pf.k_cp_nominal)},
                loss=pf.loss,
            )
    noise = {
        q: NoiseModel(q, nz.source, _f(nz.scale), nz.factor, nz.dof, _f(nz.widening))
        for q, nz in pf.noise.items()
    }
    noise["d_dc"] = NoiseModel(
        "d_dc", cav.source, None, cav.factor, float(max(np.isfinite(cav.per_case).sum() - 1, 0)),
        _f(cav.widening),
    )  # fmt: skip
    for q, nz in pf.noise.items():
        if nz.factor > 2.0:
            warn(
                f"the given standard errors of {q} understate its scatter about the model by a factor "
                f"{nz.factor:.3g}; they were scaled up by it"
            )
    return IdentifyResult(
        springs=springs,
        cases=cases,
        d_dc=_f(cav.d_dc),
        d_dc_stderr=_f(cav.stderr),
        d_dc_status="identified" if cav.identifiable else "not identifiable",
        d_dc_outliers=[d.case[i] for i in cav.outliers],
        noise=noise,
        round_trip=_round_trip(cases, pf),
        warnings=[],
        cv=cvres,
        free_k_cp=free_k_cp,
        simulated=simulate,
        model=MODEL_FRICTION if pf.loss == "friction" else MODEL,
        outlier_rule=OUTLIER_RULE,
        fit_record=pf.lsq.record,
        loss_model=choice,
    )


def identify_campaign(
    campaign: Campaign,
    *,
    free_k_cp: bool = False,
    cv: bool = True,
    simulate: bool = True,
    progress: bool | None = None,
    loss: str = "auto",
) -> IdentifyResult:
    """Identify the pretension, damping and cavity length of a campaign, with LOO cross-validation.

    Parameters
    ----------
    campaign : Campaign
        The campaign (see :func:`dockfit.pipeline.manifest.load_campaign`).
    free_k_cp : bool, optional
        Fit each spring's ``k_cp`` too (default: ``k_cp`` as given).
    cv : bool, optional
        Run the leave-one-out cross-validation (default True).
    simulate : bool, optional
        Correct the closed form by the simulator, make the round trip and the paper's
        simulation columns (default True; False: closed form only).
    progress : bool, optional
        Progress bar on stderr for runs longer than 2 s (default: when stderr is a terminal).
    loss : {"auto", "viscous", "friction"}, optional
        The springs' loss model: the probe damper ``b_c``, the guide's Coulomb friction
        ``f_cp``, or (default) whichever fits the campaign better (:data:`LOSS_RULE`).

    Returns
    -------
    IdentifyResult
        Springs, cases, ``d_dc``, the round trip, warnings and ``cv``.
    """
    with collect() as msgs:
        for w in campaign.warnings:
            warn(w)
        d = CampaignArrays.from_campaign(campaign)
        res = _identify(
            d, free_k_cp=free_k_cp, cv=cv, simulate=simulate, progress=progress, loss=loss
        )
    res.warnings = list(msgs)
    return res


def cross_validate(
    campaign: Campaign, *, free_k_cp: bool = False, simulate: bool = True, loss: str = "viscous"
) -> CrossValidation:
    """Leave-one-out cross-validated prediction errors of ``t_imp``, ``u_rel_f`` and ``t_tot``.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    free_k_cp : bool, optional
        Fit ``k_cp`` too.
    simulate : bool, optional
        Simulate (each fold's defect correction, the held-out case, the paper's model).
    loss : {"viscous", "friction"}, optional
        The loss model every fold fits.

    Returns
    -------
    CrossValidation
        Errors per quantity and model, and per-case predictions.
    """
    with collect():
        d = CampaignArrays.from_campaign(campaign)
        return cross_validate_arrays(d, free_k_cp=free_k_cp, simulate=simulate, loss=loss)
