"""The report's tables, one function each: typed inputs in, a :class:`ReportTable` out.

Values stay unrounded and in the units their column names give (the renderers format
them). Nothing here draws, reads or writes.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from dockfit.report._numbers import as_float, docked, fmt_mm, pct_error, scaled, to_mm, yes_no
from dockfit.report.model import ReportTable

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.campaign import Campaign
    from dockfit.identification import CrossValidation, IdentifyResult
    from dockfit.report.predictions import CasePrediction, Predictions
    from dockfit.report.printed import PrintedDifference, PrintedValues

__all__ = [
    "campaign_table",
    "cv_cases_table",
    "cv_errors_table",
    "docking_table",
    "identified_cases_table",
    "identified_springs_table",
    "ours_vs_printed_table",
    "round_trip_table",
    "table1",
    "table2",
    "table3",
]

#: The cross-validated quantities, in table order, with the paper's table of each.
_CV_QUANTITIES = {
    "u_rel_f": "u_rel_f (Table 1)",
    "t_imp": "t_imp (Table 2)",
    "t_tot": "t_tot (Table 3)",
}


def campaign_table(campaign: Campaign) -> ReportTable:
    """The campaign's inputs and measured values (columns nobody gave are left out).

    Parameters
    ----------
    campaign : Campaign
        The campaign.

    Returns
    -------
    ReportTable
        ``campaign``.
    """
    import pandas as pd

    tab = campaign.table
    camp = pd.DataFrame(
        {
            "case": campaign.cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "m_pt (kg)": tab["m_pt"],
            "k_cp (N/m)": tab["k_cp"],
            "k_c (N/m)": tab["k_c"],
            "p (mm)": tab["p"] * 1e3,
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "u_rel_f (mm/s)": tab["u_rel_f"] * 1e3,
            "t_imp (s)": tab["t_imp"],
            "t_tot (s)": tab["t_tot"],
            "d_dc (mm)": tab["d_dc"] * 1e3,
            "t_d (s)": tab["t_d"],
        }
    )
    camp = camp.loc[:, [c for c in camp.columns if c == "case" or camp[c].notna().any()]]
    return ReportTable(
        "campaign", "The campaign", camp, "Inputs and measured values (empty = unknown)."
    )


def table1(
    campaign: Campaign, predictions: Predictions, printed: PrintedValues | None
) -> ReportTable:
    """The paper's Table 1: post-impact relative velocity, simulated against measured.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    predictions : Predictions
        Our model columns.
    printed : PrintedValues or None
        The paper's printed columns (added beside ours when given).

    Returns
    -------
    ReportTable
        ``table1``.
    """
    import pandas as pd

    tab, cases, ours = campaign.table, campaign.cases, predictions.cases
    t1 = pd.DataFrame(
        {
            "case": cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "k_cp (N/m)": tab["k_cp"],
            "k_c (N/m)": tab["k_c"],
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "u_rel_f sim (mm/s)": [ours[c].u_rel_f_sim * 1e3 for c in cases],
            "u_rel_f exp (mm/s)": tab["u_rel_f"] * 1e3,
            "e (%)": [
                pct_error(ours[c].u_rel_f_sim, as_float(u))
                for c, u in zip(cases, tab["u_rel_f"], strict=True)
            ],
        }
    )
    if printed is not None:
        t1["u_rel_f sim printed (mm/s)"] = printed.column(cases, "u_rel_f_sim", 1e3)
        t1["e printed (%)"] = printed.column(cases, "e_u_rel_f_pct")
    return ReportTable(
        "table1",
        "Table 1: post-impact relative velocity u_rel_f",
        t1,
        "sim = our simulator (impedance mode, gains of eq. 12 from the campaign's k_c, b_c of eq. 20, "
        "Kelvin-Voigt contact); e = |sim - exp| / exp as in the paper.",
    )


def table2(
    campaign: Campaign, predictions: Predictions, printed: PrintedValues | None
) -> ReportTable:
    """The paper's Table 2: impact duration, theory (eq. 14) and simulation against measured.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    predictions : Predictions
        Our model columns.
    printed : PrintedValues or None
        The paper's printed columns (added beside ours when given).

    Returns
    -------
    ReportTable
        ``table2``.
    """
    import pandas as pd

    tab, cases, ours = campaign.table, campaign.cases, predictions.cases
    t2 = pd.DataFrame(
        {
            "case": cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "k_c (N/m)": tab["k_c"],
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "t_imp theory (s)": [ours[c].t_imp_theory for c in cases],
            "t_imp exp (s)": tab["t_imp"],
            "t_imp sim (s)": [ours[c].t_imp_sim for c in cases],
            "e th-exp (%)": [
                pct_error(ours[c].t_imp_theory, as_float(t))
                for c, t in zip(cases, tab["t_imp"], strict=True)
            ],
            "e sim-exp (%)": [
                pct_error(ours[c].t_imp_sim, as_float(t))
                for c, t in zip(cases, tab["t_imp"], strict=True)
            ],
        }
    )
    if printed is not None:
        t2["theory printed (s)"] = printed.column(cases, "t_imp_theory")
        t2["sim printed (s)"] = printed.column(cases, "t_imp_sim")
        t2["e th printed (%)"] = printed.column(cases, "e_t_imp_theory_pct")
        t2["e sim printed (%)"] = printed.column(cases, "e_t_imp_sim_pct")
    return ReportTable(
        "table2",
        "Table 2: impact duration t_imp",
        t2,
        "theory = eq. 14 with the campaign's k_c, mu of eq. 22, b_c of eq. 20, rigid contact; "
        "sim = our simulator (first to last instant of non-zero contact force).",
    )


def _table3_d_dc_source(campaign: Campaign, predictions: Predictions) -> str:
    """Where Table 3's cavity length comes from, for its caption."""
    if campaign.table["d_dc"].notna().all():
        return "the campaign's d_dc"
    used = [p.d_dc_used for p in _in_order(campaign, predictions)]
    d_used = sorted({round(d * 1e3, 4) for d in used if math.isfinite(d)})
    return (
        f"d_dc = {', '.join(f'{x:g}' for x in d_used)} mm identified from the measured t_tot, "
        "t_imp and velocities (all cases)"
    )


def _in_order(campaign: Campaign, predictions: Predictions) -> list[CasePrediction]:
    """The cases' predictions in campaign order."""
    return [predictions.cases[c] for c in campaign.cases]


def table3(
    campaign: Campaign, predictions: Predictions, printed: PrintedValues | None
) -> ReportTable:
    """The paper's Table 3: total available docking time, our estimate against measured.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    predictions : Predictions
        Our model columns (the estimate is the simulated ``t_tot``, else the theory's).
    printed : PrintedValues or None
        The paper's printed columns (added beside ours when given).

    Returns
    -------
    ReportTable
        ``table3``.
    """
    import pandas as pd

    tab, cases = campaign.table, campaign.cases
    t3 = pd.DataFrame(
        {
            "case": cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "k_cp (N/m)": tab["k_cp"],
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "t_tot estimate (s)": [p.t_tot_estimate for p in _in_order(campaign, predictions)],
            "t_tot exp (s)": tab["t_tot"],
        }
    )
    t3["e (%)"] = [
        pct_error(as_float(a), as_float(b))
        for a, b in zip(t3["t_tot estimate (s)"], tab["t_tot"], strict=True)
    ]
    if printed is not None:
        t3["estimate printed (s)"] = printed.column(cases, "t_tot_estimate")
        t3["e printed (%)"] = printed.column(cases, "e_t_tot_pct")
    return ReportTable(
        "table3",
        "Table 3: total available docking time t_tot",
        t3,
        "estimate = eqs. 1, 3, 24 with the simulated t_imp and u_rel_f and "
        f"{_table3_d_dc_source(campaign, predictions)}.",
    )


def docking_table(
    campaign: Campaign, predictions: Predictions, printed: PrintedValues | None
) -> ReportTable:
    """Docking success by eq. 2 (``t_tot >= t_d``): measured, our estimate, the printed one.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    predictions : Predictions
        Our model columns (Table 3's estimate).
    printed : PrintedValues or None
        The paper's printed columns (the printed estimate is classified too when given).

    Returns
    -------
    ReportTable
        ``docking``.
    """
    import pandas as pd

    tab, cases = campaign.table, campaign.cases
    t_d = tab["t_d"]
    model = [p.t_tot_estimate for p in _in_order(campaign, predictions)]
    dock = pd.DataFrame({"case": cases, "t_d (s)": t_d, "t_tot exp (s)": tab["t_tot"]})
    dock["docked exp"] = [docked(a, b) for a, b in zip(tab["t_tot"], t_d, strict=True)]
    dock["t_tot model (s)"] = model
    dock["docked model"] = [docked(a, b) for a, b in zip(model, t_d, strict=True)]
    if printed is not None:
        est = printed.column(cases, "t_tot_estimate")
        dock["t_tot printed (s)"] = est
        dock["docked printed"] = [docked(a, b) for a, b in zip(est, t_d, strict=True)]
    dock["agree"] = [
        yes_no(a == b) if a and b else ""
        for a, b in zip(dock["docked exp"], dock["docked model"], strict=True)
    ]
    return ReportTable(
        "docking",
        "Docking success, eq. 2 (t_tot >= t_d)",
        dock,
        "By experiment, by our model (Table 3's estimate) and by the printed estimate.",
    )


def identified_springs_table(result: IdentifyResult) -> ReportTable:
    """The identified parameters per spring: ``p``, ``b_c`` (and ``k_cp``), and eq. 13's ``p_eq13``.

    Parameters
    ----------
    result : IdentifyResult
        The identification.

    Returns
    -------
    ReportTable
        ``identified_springs`` (the ``k_cp`` standard error only when ``k_cp`` was fitted).
    """
    import pandas as pd

    sp = pd.DataFrame(
        [
            {
                "k_cp (N/m)": s.k_cp.value,
                "k_cp stderr (N/m)": s.k_cp.stderr,
                "cases": ", ".join(s.cases),
                "p (mm)": to_mm(s.p.value),
                "p stderr (mm)": to_mm(s.p.stderr),
                "p status": s.p.status,
                "p bound (mm)": to_mm(s.p.bound),
                "b_c (N·s/m)": s.b_c.value,
                "b_c stderr (N·s/m)": s.b_c.stderr,
                "b_c status": s.b_c.status,
                "f_cp (N)": s.f_cp.value if s.f_cp is not None else None,
                "f_cp stderr (N)": s.f_cp.stderr if s.f_cp is not None else None,
                "f_cp status": s.f_cp.status if s.f_cp is not None else "",
                "p_eq13 (mm)": to_mm(s.p_eq13),
                "p_eq13 stderr (mm)": to_mm(s.p_eq13_stderr),
                "p_eq13 source": s.p_eq13_source or "",
                "p_eq13 from t_imp (mm)": to_mm(s.p_eq13_t_imp),
                "outliers": ", ".join(s.outliers),
                "k_c outliers of eq. 13": ", ".join(s.p_eq13_k_c_outliers),
            }
            for s in result.springs
        ]
    )
    if not result.free_k_cp:
        sp = sp.drop(columns=["k_cp stderr (N/m)"])
    return ReportTable(
        "identified_springs",
        "Identified parameters per spring",
        sp,
        "p: the physical pretension (the preload length that simulate --mode passive --p takes), "
        "b_c: the probe damping (simulate's --b-c) or f_cp: the Coulomb friction of the probe's guide "
        f"(simulate's --f-cp; loss model: {_loss_text(result)}), fitted jointly to the measured t_imp "
        "and u_rel_f "
        "with the exact model of the pretensioned spring (bound: only the one-sided 95 % bound is "
        "known). p_eq13: the paper's describing-function value (eq. 13, the spec's amplitude), fitted "
        "to the campaign's k_c column where given, else to the measured t_imp; 'p_eq13 from t_imp' "
        f"always from the measured t_imp. d_dc = {fmt_mm(result.d_dc, result.d_dc_stderr)}. "
        f"Outliers: {result.outlier_rule}.{_widening_note(result)}",
    )


def _loss_text(result: IdentifyResult) -> str:
    """The loss model in a few words (the other model's loss is held at 0)."""
    lm = result.loss_model
    return "viscous" if lm is None else lm.text()


def _widening_note(result: IdentifyResult) -> str:
    """A sentence on the standard errors that rest on a scale estimated from the scatter."""
    wide = [
        f"{q} x{n.widening:.2f} ({n.dof:.3g} degrees of freedom)"
        for q, n in result.noise.items()
        if n.widening is not None and n.widening > 1.0
    ]
    if not wide:
        return ""
    return (
        " Where the campaign gives no standard errors, the errors' scale comes from the scatter "
        "and the standard errors resting on it are widened by the Student-t factor of its degrees "
        "of freedom, so that two of them are a 95 % interval: " + ", ".join(wide) + "."
    )


def identified_cases_table(result: IdentifyResult) -> ReportTable:
    """The per-case inversions of the paper's model (eq. 14 for ``k_c``, eqs. 19-20 damping).

    Parameters
    ----------
    result : IdentifyResult
        The identification.

    Returns
    -------
    ReportTable
        ``identified_cases``.
    """
    import pandas as pd

    cs = pd.DataFrame(
        [
            {
                "case": c.case,
                "k_c from t_imp (N/m)": c.k_c,
                "stderr (N/m)": c.k_c_stderr,
                "k_c eq. 13 at p_eq13 (N/m)": c.k_c_eq13,
                "k_c campaign (N/m)": c.k_c_given,
                "zeta (1)": c.zeta,
                "b needed, eq. 19 (N·s/m)": c.b_eq19,
                "b_c eq. 20 (N·s/m)": c.b_c_eq20,
                "b_i eq. 19 (N·s/m)": c.b_i_eq19,
                "d_dc (mm)": to_mm(c.d_dc),
                "outlier": yes_no(c.outlier) + ("*" if c.outlier_k_c else ""),
                "why": "; ".join(
                    c.outlier_reasons
                    + (["campaign k_c off its spring's eq. 13"] if c.outlier_k_c else [])
                ),
            }
            for c in result.cases
        ]
    )
    return ReportTable(
        "identified_cases",
        "Per-case inversions of the paper's model",
        cs,
        "k_c from t_imp: eq. 14 inverted (eqs. 15-20 damping); zeta from the measured restitution "
        "(Kelvin-Voigt); b_i from eq. 19 where the needed b is below eq. 20's b_c (empty: eq. 19's "
        "dampers in series cannot produce the losses). outlier '*' = the campaign's k_c is an outlier "
        "of its spring's eq. 13 fit.",
    )


def round_trip_table(result: IdentifyResult) -> ReportTable:
    """The round trip: each case simulated with the identified parameters, against its measurement.

    Parameters
    ----------
    result : IdentifyResult
        The identification (its per-case simulated values and z-scores).

    Returns
    -------
    ReportTable
        ``round_trip``.
    """
    import pandas as pd

    rt = pd.DataFrame(
        [
            {
                "case": c.case,
                "t_imp exp (s)": c.t_imp,
                "t_imp sim (s)": c.t_imp_sim,
                "sigma t_imp (s)": c.t_imp_sigma,
                "z t_imp (1)": c.z_t_imp,
                "u_rel_f exp (mm/s)": scaled(c.u_rel_f, 1e3),
                "u_rel_f sim (mm/s)": scaled(c.u_rel_f_sim, 1e3),
                "sigma u_rel_f (mm/s)": scaled(c.u_rel_f_sigma, 1e3),
                "z u_rel_f (1)": c.z_u_rel_f,
                "outlier": yes_no(c.outlier),
            }
            for c in result.cases
        ]
    )
    what = "simulated" if result.simulated else "computed with the slow-mode closed form"
    within = "; ".join(
        f"{q}: {r.n_within_2_sigma} of {r.n} inliers within 2 sigma"
        for q, r in result.round_trip.items()
    )
    return ReportTable(
        "round_trip",
        "Round trip: the identified parameters simulated against the measurements",
        rt,
        f"Each case {what} (simulate --mode passive with its spring's identified p, b_c and k_cp, and "
        "the campaign's masses and contact parameters); z = (measured - simulated) / sigma, sigma the "
        f"measurement error the identification used. {within}.",
    )


def cv_stat(cv: CrossValidation | None, quantity: str, model: str, attr: str) -> Any:
    """One statistic of the cross-validated errors (None when not computed).

    Parameters
    ----------
    cv : CrossValidation or None
        The cross-validation.
    quantity : str
        ``u_rel_f``, ``t_imp`` or ``t_tot``.
    model : str
        ``theory``, ``sim`` or ``identified``.
    attr : str
        ``mean_abs_pct`` (%) or ``n`` (cases).

    Returns
    -------
    object
        The value, or None.
    """
    e = cv.errors.get(quantity, {}).get(model) if cv is not None else None
    return getattr(e, attr) if e is not None else None


def cv_errors_table(cv: CrossValidation | None) -> ReportTable:
    """Cross-validated mean errors of the paper's model and the identified one, per quantity.

    Parameters
    ----------
    cv : CrossValidation or None
        The cross-validation (None: the error columns are empty).

    Returns
    -------
    ReportTable
        ``cv_errors``, with the paper's printed mean errors beside ours.
    """
    import pandas as pd

    from dockfit.identification import PAPER_MEAN_ERRORS

    cvt = pd.DataFrame(
        [
            {
                "quantity": label,
                "paper printed mean (%)": PAPER_MEAN_ERRORS[q],
                "paper model, eq. 14/20 (%)": cv_stat(cv, q, "theory", "mean_abs_pct"),
                "paper model, simulation (%)": cv_stat(cv, q, "sim", "mean_abs_pct"),
                "identified, leave-one-out (%)": cv_stat(cv, q, "identified", "mean_abs_pct"),
                "n": cv_stat(cv, q, "identified", "n"),
            }
            for q, label in _CV_QUANTITIES.items()
        ]
    )
    return ReportTable(
        "cv_errors",
        "Cross-validated prediction errors (mean |pred - meas| / meas)",
        cvt,
        cv.method if cv is not None else "no cross-validation",
    )


def cv_cases_table(cv: CrossValidation) -> ReportTable:
    """The leave-one-out predictions per case beside the measurements.

    Parameters
    ----------
    cv : CrossValidation
        The cross-validation.

    Returns
    -------
    ReportTable
        ``cv_cases``.
    """
    import pandas as pd

    cvc = pd.DataFrame(
        [
            {
                "case": r.case,
                "t_imp exp (s)": r.t_imp,
                "t_imp LOO (s)": r.t_imp_identified,
                "u_rel_f exp (mm/s)": scaled(r.u_rel_f, 1e3),
                "u_rel_f LOO (mm/s)": scaled(r.u_rel_f_identified, 1e3),
                "t_tot exp (s)": r.t_tot,
                "t_tot LOO (s)": r.t_tot_identified,
                "d_dc train (mm)": to_mm(r.d_dc_train),
            }
            for r in cv.cases
        ]
    )
    return ReportTable(
        "cv_cases",
        "Leave-one-out predictions per case",
        cvc,
        "Each case simulated (passive mode) with the parameters identified on the other cases.",
    )


def ours_vs_printed_table(diffs: list[PrintedDifference]) -> ReportTable:
    """Our model values beside the paper's printed ones, with why they differ.

    Parameters
    ----------
    diffs : list of PrintedDifference
        From :func:`dockfit.report.printed.compare_with_printed`.

    Returns
    -------
    ReportTable
        ``ours_vs_printed`` (values in the quantities' display units).
    """
    import pandas as pd

    dd = pd.DataFrame(
        [
            {
                "case": d.case,
                "quantity": d.quantity,
                "printed (unit of the quantity)": d.printed * d.scale,
                "ours (unit of the quantity)": d.ours * d.scale,
                "difference (%)": d.difference_pct,
                "beyond rounding": yes_no(d.beyond_rounding),
                "why": d.why,
            }
            for d in diffs
        ]
    )
    return ReportTable(
        "ours_vs_printed",
        "Where our computed values differ from the printed ones",
        dd,
        "Rounding = half a unit of the printed last digit. The campaign's inputs were never adjusted to "
        "match the printed values.",
    )
