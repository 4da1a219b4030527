"""Assemble a campaign report: tables (DataFrames), figures (PNG bytes) and notes.

:func:`build_report` computes everything (identification, cross-validation, the
paper's Tables 1-3 with our theory and simulation columns, figures); :func:`write_report`
writes ``report.html``, ``report.pdf`` and every table as CSV and LaTeX into a folder,
atomically (built in a temporary folder beside it, then moved in file by file).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import io
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dockfit import theory as T  # noqa: N812
from dockfit.errors import FeatureUnavailableError, OutputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.campaign import Campaign
    from dockfit.identify import IdentifyResult

__all__ = [
    "Report",
    "ReportFigure",
    "ReportTable",
    "build_report",
    "load_printed",
    "write_report",
]

#: Half a unit of the last printed digit: differences below this are rounding.
_ROUNDING = {"u_rel_f": 0.005e-3, "t_imp": 0.005, "t_tot": 0.005}


@dataclass
class ReportTable:
    """One table of the report.

    Attributes
    ----------
    name : str
        File stem (``<name>.csv``, ``<name>.tex``).
    title : str
        Heading.
    frame : pandas.DataFrame
        The values (numbers unrounded; units in the column names).
    caption : str
        Explanation under the table.
    """

    name: str
    title: str
    frame: pd.DataFrame
    caption: str = ""


@dataclass
class ReportFigure:
    """One figure: PNG bytes with a title and caption.

    Attributes
    ----------
    name : str
        File stem.
    title : str
        Heading.
    png : bytes
        The PNG image.
    caption : str
        Explanation.
    """

    name: str
    title: str
    png: bytes
    caption: str = ""


@dataclass
class Report:
    """A campaign report, ready to render.

    Attributes
    ----------
    title : str
        Report title.
    source : str
        Campaign file name.
    created : str
        UTC time stamp.
    tables : list of ReportTable
        Tables in order.
    figures : list of ReportFigure
        Figures in order.
    notes : list of str
        Paragraphs (plain text; escaped by the renderers).
    warnings : list of str
        Warnings from reading, identification and simulation.
    summary : dict
        Key figures (cross-validated errors, d_dc, ...), JSON-able.
    """

    title: str
    source: str
    created: str
    tables: list[ReportTable] = field(default_factory=list)
    figures: list[ReportFigure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)

    def table(self, name: str) -> ReportTable:
        """Return the table called ``name``.

        Parameters
        ----------
        name : str
            Table name.

        Returns
        -------
        ReportTable
            The table.
        """
        for t in self.tables:
            if t.name == name:
                return t
        raise KeyError(name)


def load_printed(campaign_path: str | Path | None) -> pd.DataFrame | None:
    """Load the companion ``<stem>_printed.csv`` of a campaign CSV (printed model columns).

    Parameters
    ----------
    campaign_path : path-like or None
        The campaign file.

    Returns
    -------
    pandas.DataFrame or None
        Indexed by ``case``; None when there is no companion file.
    """
    import pandas as pd

    if campaign_path is None:
        return None
    p = Path(campaign_path)
    comp = p.with_name(f"{p.stem}_printed.csv")
    if not comp.is_file():
        return None
    try:
        df = pd.read_csv(comp, dtype={"case": str})
    except (OSError, ValueError):
        return None
    if "case" not in df:
        return None
    return df.set_index("case")


def _png(fig: Any) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _figure_of(obj: Any) -> Any:
    if hasattr(obj, "savefig"):
        return obj
    if hasattr(obj, "figure"):
        return obj.figure
    if isinstance(obj, (list, tuple, np.ndarray)):
        first = np.ravel(np.asarray(obj, dtype=object))[0]
        return first.figure
    raise TypeError("not a matplotlib object")


def _v(x: Any) -> float:
    try:
        f = float(x)
    except (TypeError, ValueError):
        return math.nan
    return f


def _pct(pred: float, meas: float) -> float:
    if not (math.isfinite(pred) and math.isfinite(meas)) or meas == 0:
        return math.nan
    return 100.0 * abs(pred - meas) / abs(meas)


def _sim_case(row: dict[str, Any], d_dc: float | None, m_pt: float | None = None) -> Any:
    from dockfit.params import Params
    from dockfit.sim import simulate

    k_c = _v(row.get("k_c"))
    mu = float(T.two_body_mass(row["m_c"], row["m_t"]))
    if not math.isfinite(k_c):
        p = _v(row.get("p"))
        k_c = float(
            T.equivalent_stiffness_self_consistent(
                row["k_cp"], p if math.isfinite(p) else 0.0, row["u_rel_0"], mu
            )
        )
    opt = {k: _v(row.get(k)) for k in ("b_c", "k_i", "b_i", "b_i_frac", "t_d")}
    prm = Params(
        m_c=float(row["m_c"]),
        m_t=float(row["m_t"]),
        m_pt=float(m_pt if m_pt is not None else row["m_pt"]),
        k_cp=float(row["k_cp"]),
        k_c=k_c,
        d_dc=d_dc,
        **{k: v for k, v in opt.items() if math.isfinite(v)},
    )
    return simulate(prm, float(row["u_rel_0"]), mode="impedance")


def build_report(
    campaign: Campaign,
    *,
    result: IdentifyResult | None = None,
    printed: pd.DataFrame | None = None,
    figures: bool = True,
    simulate: bool = True,
) -> Report:
    """Compute every table and figure of the campaign report.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    result : IdentifyResult, optional
        Identification (with ``cv``); computed when omitted.
    printed : pandas.DataFrame, optional
        Printed model columns indexed by case (default: the campaign's companion
        ``<stem>_printed.csv`` when there is one).
    figures : bool, optional
        Draw the figures (default True).
    simulate : bool, optional
        Use the simulator for the "sim." columns (default True, when available).

    Returns
    -------
    Report
        The report.
    """
    import pandas as pd

    from dockfit.identify import PAPER_MEAN_ERRORS, identify_campaign

    if result is None:
        result = identify_campaign(campaign, simulate=simulate)
    if printed is None and campaign.source is not None and campaign.source.suffix.lower() == ".csv":
        printed = load_printed(campaign.source)
    tab = campaign.table
    warnings = list(result.warnings)
    source = campaign.source.name if campaign.source is not None else "campaign"
    rep = Report(
        title=f"dockfit campaign report: {source}",
        source=source,
        created=_created_stamp(),
    )
    cvrows = {r.case: r for r in (result.cv.cases if result.cv is not None else [])}
    d_dc_id = result.d_dc
    # --- per-case model values (ours) -----------------------------------------------
    sim_ok = simulate
    if simulate:
        try:
            from dockfit.sim import simulate as _s  # noqa: F401
        except ImportError:
            sim_ok = False
    ours: dict[str, dict[str, float]] = {}
    sims: dict[str, Any] = {}
    for rec in tab.to_dict("records"):
        row = {str(k): v for k, v in rec.items()}
        c = str(row["case"])
        cv = cvrows.get(c)
        d_case = _v(row.get("d_dc"))
        d_use = d_case if math.isfinite(d_case) else (d_dc_id if d_dc_id is not None else None)
        o = {
            "t_imp_theory": _v(cv.t_imp_theory if cv is not None else None),
            "u_rel_f_theory": _v(cv.u_rel_f_theory if cv is not None else None),
            "t_imp_sim": math.nan,
            "u_rel_f_sim": math.nan,
            "t_tot_sim": math.nan,
            "t_tot_theory": math.nan,
            "d_dc_used": _v(d_use),
        }
        if d_use is not None:
            o["t_tot_theory"] = (
                _v(
                    T.total_time(
                        T.entering_time(d_use, row["u_rel_0"]),
                        o["t_imp_theory"],
                        T.exiting_time(d_use, o["u_rel_f_theory"]),
                    )
                )
                if math.isfinite(o["t_imp_theory"])
                else math.nan
            )
        if sim_ok:
            try:
                r = _sim_case(row, d_use)
                sims[c] = r
                o["t_imp_sim"], o["u_rel_f_sim"] = float(r.t_imp), float(r.u_rel_f)
                o["t_tot_sim"] = _v(r.t_tot)
            except Exception as exc:  # another engineer's simulator must not kill the report
                warnings.append(f"{c}: simulation failed ({type(exc).__name__}: {exc})")
        ours[c] = o
    if simulate and not sim_ok:
        warnings.append("the simulator (dockfit.sim) is not available: the sim. columns are empty")

    def pr(c: str, col: str) -> float:
        if printed is None or c not in printed.index or col not in printed.columns:
            return math.nan
        return _v(printed.loc[c, col])

    cases = [str(c) for c in tab["case"]]
    has_printed = printed is not None
    # --- campaign table -------------------------------------------------------------------
    camp = pd.DataFrame(
        {
            "case": cases,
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
    rep.tables.append(
        ReportTable(
            "campaign", "The campaign", camp, "Inputs and measured values (empty = unknown)."
        )
    )
    # --- Table 1 ------------------------------------------------------------------------
    t1 = pd.DataFrame(
        {
            "case": cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "k_cp (N/m)": tab["k_cp"],
            "k_c (N/m)": tab["k_c"],
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "u_rel_f sim (mm/s)": [ours[c]["u_rel_f_sim"] * 1e3 for c in cases],
            "u_rel_f exp (mm/s)": tab["u_rel_f"] * 1e3,
            "e (%)": [
                _pct(ours[c]["u_rel_f_sim"], _v(u))
                for c, u in zip(cases, tab["u_rel_f"], strict=True)
            ],
        }
    )
    if has_printed:
        t1["u_rel_f sim printed (mm/s)"] = [pr(c, "u_rel_f_sim") * 1e3 for c in cases]
        t1["e printed (%)"] = [pr(c, "e_u_rel_f_pct") for c in cases]
    rep.tables.append(
        ReportTable(
            "table1",
            "Table 1: post-impact relative velocity u_rel_f",
            t1,
            "sim = our simulator (impedance mode, gains of eq. 12 from the campaign's k_c, b_c of eq. 20, "
            "Kelvin-Voigt contact); e = |sim - exp| / exp as in the paper.",
        )
    )
    # --- Table 2 ------------------------------------------------------------------------
    t2 = pd.DataFrame(
        {
            "case": cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "k_c (N/m)": tab["k_c"],
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "t_imp theory (s)": [ours[c]["t_imp_theory"] for c in cases],
            "t_imp exp (s)": tab["t_imp"],
            "t_imp sim (s)": [ours[c]["t_imp_sim"] for c in cases],
            "e th-exp (%)": [
                _pct(ours[c]["t_imp_theory"], _v(t))
                for c, t in zip(cases, tab["t_imp"], strict=True)
            ],
            "e sim-exp (%)": [
                _pct(ours[c]["t_imp_sim"], _v(t)) for c, t in zip(cases, tab["t_imp"], strict=True)
            ],
        }
    )
    if has_printed:
        t2["theory printed (s)"] = [pr(c, "t_imp_theory") for c in cases]
        t2["sim printed (s)"] = [pr(c, "t_imp_sim") for c in cases]
        t2["e th printed (%)"] = [pr(c, "e_t_imp_theory_pct") for c in cases]
        t2["e sim printed (%)"] = [pr(c, "e_t_imp_sim_pct") for c in cases]
    rep.tables.append(
        ReportTable(
            "table2",
            "Table 2: impact duration t_imp",
            t2,
            "theory = eq. 14 with the campaign's k_c, mu of eq. 22, b_c of eq. 20, rigid contact; "
            "sim = our simulator (first to last instant of non-zero contact force).",
        )
    )
    # --- Table 3 ------------------------------------------------------------------------
    d_used = sorted(
        {round(ours[c]["d_dc_used"] * 1e3, 4) for c in cases if math.isfinite(ours[c]["d_dc_used"])}
    )
    t3 = pd.DataFrame(
        {
            "case": cases,
            "m_c (kg)": tab["m_c"],
            "m_t (kg)": tab["m_t"],
            "k_cp (N/m)": tab["k_cp"],
            "u_rel_0 (mm/s)": tab["u_rel_0"] * 1e3,
            "t_tot estimate (s)": [
                ours[c]["t_tot_sim"]
                if math.isfinite(ours[c]["t_tot_sim"])
                else ours[c]["t_tot_theory"]
                for c in cases
            ],
            "t_tot exp (s)": tab["t_tot"],
        }
    )
    t3["e (%)"] = [
        _pct(_v(a), _v(b)) for a, b in zip(t3["t_tot estimate (s)"], tab["t_tot"], strict=True)
    ]
    if has_printed:
        t3["estimate printed (s)"] = [pr(c, "t_tot_estimate") for c in cases]
        t3["e printed (%)"] = [pr(c, "e_t_tot_pct") for c in cases]
    d_src = (
        "the campaign's d_dc"
        if tab["d_dc"].notna().all()
        else f"d_dc = {', '.join(f'{x:g}' for x in d_used)} mm identified from the measured t_tot, t_imp and velocities (all cases)"
    )
    rep.tables.append(
        ReportTable(
            "table3",
            "Table 3: total available docking time t_tot",
            t3,
            f"estimate = eqs. 1, 3, 24 with the simulated t_imp and u_rel_f and {d_src}.",
        )
    )
    # --- docking success -----------------------------------------------------------------
    t_d = tab["t_d"]
    dock = pd.DataFrame({"case": cases, "t_d (s)": t_d, "t_tot exp (s)": tab["t_tot"]})
    dock["docked exp"] = [
        _yn(_v(a) >= _v(b)) if math.isfinite(_v(a)) and math.isfinite(_v(b)) else ""
        for a, b in zip(tab["t_tot"], t_d, strict=True)
    ]
    dock["t_tot model (s)"] = t3["t_tot estimate (s)"]
    dock["docked model"] = [
        _yn(_v(a) >= _v(b)) if math.isfinite(_v(a)) and math.isfinite(_v(b)) else ""
        for a, b in zip(t3["t_tot estimate (s)"], t_d, strict=True)
    ]
    if has_printed:
        dock["t_tot printed (s)"] = t3["estimate printed (s)"]
        dock["docked printed"] = [
            _yn(_v(a) >= _v(b)) if math.isfinite(_v(a)) and math.isfinite(_v(b)) else ""
            for a, b in zip(t3["estimate printed (s)"], t_d, strict=True)
        ]
    dock["agree"] = [
        _yn(a == b) if a and b else ""
        for a, b in zip(dock["docked exp"], dock["docked model"], strict=True)
    ]
    rep.tables.append(
        ReportTable(
            "docking",
            "Docking success, eq. 2 (t_tot >= t_d)",
            dock,
            "By experiment, by our model (Table 3's estimate) and by the printed estimate.",
        )
    )
    # --- identification ------------------------------------------------------------------
    _identification_tables(rep, result)
    # --- cross-validation ------------------------------------------------------------------
    cvs = result.cv.errors if result.cv is not None else {}
    names = {"u_rel_f": "u_rel_f (Table 1)", "t_imp": "t_imp (Table 2)", "t_tot": "t_tot (Table 3)"}

    def _cv(q: str, m: str, attr: str) -> Any:
        e = cvs.get(q, {}).get(m)
        return getattr(e, attr) if e is not None else None

    cvt = pd.DataFrame(
        [
            {
                "quantity": names[q],
                "paper printed mean (%)": PAPER_MEAN_ERRORS[q],
                "paper model, eq. 14/20 (%)": _cv(q, "theory", "mean_abs_pct"),
                "paper model, simulation (%)": _cv(q, "sim", "mean_abs_pct"),
                "identified, leave-one-out (%)": _cv(q, "identified", "mean_abs_pct"),
                "n": _cv(q, "identified", "n"),
            }
            for q in ("u_rel_f", "t_imp", "t_tot")
        ]
    )
    rep.tables.append(
        ReportTable(
            "cv_errors",
            "Cross-validated prediction errors (mean |pred - meas| / meas)",
            cvt,
            result.cv.method if result.cv is not None else "no cross-validation",
        )
    )
    if cvrows:
        cvc = pd.DataFrame(
            [
                {
                    "case": r.case,
                    "t_imp exp (s)": r.t_imp,
                    "t_imp LOO (s)": r.t_imp_identified,
                    "u_rel_f exp (mm/s)": _scale(r.u_rel_f, 1e3),
                    "u_rel_f LOO (mm/s)": _scale(r.u_rel_f_identified, 1e3),
                    "t_tot exp (s)": r.t_tot,
                    "t_tot LOO (s)": r.t_tot_identified,
                    "d_dc train (mm)": _mm(r.d_dc_train),
                }
                for r in cvrows.values()
            ]
        )
        rep.tables.append(
            ReportTable(
                "cv_cases",
                "Leave-one-out predictions per case",
                cvc,
                "Each case simulated (passive mode) with the parameters identified on the other cases.",
            )
        )
    # --- ours vs printed -----------------------------------------------------------------
    if has_printed:
        diffs = []
        for c in cases:
            for q, col_p, ours_key, why in (
                (
                    "u_rel_f sim (mm/s)",
                    "u_rel_f_sim",
                    "u_rel_f_sim",
                    "our simulator vs the paper's Simulink model",
                ),
                (
                    "t_imp theory (s)",
                    "t_imp_theory",
                    "t_imp_theory",
                    "eq. 14 with the printed k_c does not give the printed value (data/paper/README.md, item 2)",
                ),
                (
                    "t_imp sim (s)",
                    "t_imp_sim",
                    "t_imp_sim",
                    "contact model and k_i, b_i of the paper's simulation are not given; ours ends the contact when the force returns to zero",
                ),
                (
                    "t_tot estimate (s)",
                    "t_tot_estimate",
                    "t_tot_sim",
                    "d_dc is not printed: ours is identified from the experiments; the printed estimates imply 10.2-10.5 mm (README item 5)",
                ),
            ):
                a = pr(c, col_p)
                b = ours[c][ours_key]
                if not math.isfinite(b) and ours_key == "t_tot_sim":
                    b = ours[c]["t_tot_theory"]
                if not (math.isfinite(a) and math.isfinite(b)):
                    continue
                scale = 1e3 if "mm/s" in q else 1.0
                base = q.split()[0]
                tol = _ROUNDING.get(base, 0.005)
                beyond = abs(a - b) > tol
                diffs.append(
                    {
                        "case": c,
                        "quantity": q,
                        "printed": a * scale,
                        "ours": b * scale,
                        "difference (%)": 100 * (b - a) / a if a else math.nan,
                        "beyond rounding": _yn(beyond),
                        "why": why if beyond else "",
                    }
                )
        dd = pd.DataFrame(diffs)
        rep.tables.append(
            ReportTable(
                "ours_vs_printed",
                "Where our computed values differ from the printed ones",
                dd,
                "Rounding = half a unit of the printed last digit. The campaign's inputs were never adjusted to "
                "match the printed values.",
            )
        )
        n_beyond = int((dd["beyond rounding"] == "yes").sum()) if len(dd) else 0
        rep.notes.append(
            f"{n_beyond} of {len(dd)} printed model values differ from ours by more than their rounding. "
            "Table 1's simulated u_rel_f is reproduced (it is the Kelvin-Voigt restitution of eq. 20's b_c); "
            "Table 2's theory column does not follow from eq. 14 with Table 1's k_c (the paper's "
            "C-1/C-2 values look swapped and C-2's k_c = 398 N/m contradicts eq. 13); Table 3's estimates "
            "depend on a cavity length the paper does not print. See data/paper/README.md for every "
            "inconsistency found in the printed tables."
        )
    # --- notes / summary -------------------------------------------------------------------
    rep.notes.insert(
        0,
        f"Campaign {source}: {len(cases)} cases over {len(result.springs)} springs. Identified cavity length "
        f"d_dc = {_fmt_mm(result.d_dc, result.d_dc_stderr)}.",
    )
    rep.notes.insert(1, _pretension_note(result))
    rep.notes.insert(2, _round_trip_note(result))
    cvline = []
    for q in ("u_rel_f", "t_imp", "t_tot"):
        cvline.append(
            f"{q}: identified {_pc(_cv(q, 'identified', 'mean_abs_pct'))}, paper model "
            f"{_pc(_cv(q, 'theory', 'mean_abs_pct'))} (eq. 14/20) / "
            f"{_pc(_cv(q, 'sim', 'mean_abs_pct'))} (sim), paper printed {PAPER_MEAN_ERRORS[q]:g} %"
        )
    rep.notes.insert(3, "Leave-one-out mean errors: " + "; ".join(cvline) + ".")
    rep.warnings = list(dict.fromkeys(warnings))
    rep.summary = {
        "source": source,
        "d_dc": result.d_dc,
        "d_dc_stderr": result.d_dc_stderr,
        "cv_errors": (result.cv.to_dict()["errors"] if result.cv is not None else {}),
        "springs": [
            {
                "k_cp": sp.k_cp_nominal,
                "p": sp.p.value,
                "p_stderr": sp.p.stderr,
                "p_status": sp.p.status,
                "p_bound": sp.p.bound,
                "p_eq13": sp.p_eq13,
                "p_eq13_source": sp.p_eq13_source,
                "b_c": sp.b_c.value,
                "b_c_stderr": sp.b_c.stderr,
            }
            for sp in result.springs
        ],
        "round_trip": {q: r.to_dict() for q, r in result.round_trip.items()},
        "paper_mean_errors": PAPER_MEAN_ERRORS,
        "tables": [t.name for t in rep.tables],
    }
    if figures:
        rep.figures = _figures(campaign, result, sims, ours, sim_ok, rep.warnings)
        rep.summary["figures"] = [f.name for f in rep.figures]
    return rep


def _identification_tables(rep: Report, result: IdentifyResult) -> None:
    """The identified springs, the per-case inversions and the round trip."""
    import pandas as pd

    sp = pd.DataFrame(
        [
            {
                "k_cp (N/m)": s.k_cp.value,
                "k_cp stderr (N/m)": s.k_cp.stderr,
                "cases": ", ".join(s.cases),
                "p (mm)": _mm(s.p.value),
                "p stderr (mm)": _mm(s.p.stderr),
                "p status": s.p.status,
                "p bound (mm)": _mm(s.p.bound),
                "b_c (N s/m)": s.b_c.value,
                "b_c stderr (N s/m)": s.b_c.stderr,
                "b_c status": s.b_c.status,
                "p_eq13 (mm)": _mm(s.p_eq13),
                "p_eq13 stderr (mm)": _mm(s.p_eq13_stderr),
                "p_eq13 source": s.p_eq13_source or "",
                "p_eq13 from t_imp (mm)": _mm(s.p_eq13_t_imp),
                "outliers": ", ".join(s.outliers),
                "k_c outliers of eq. 13": ", ".join(s.p_eq13_k_c_outliers),
            }
            for s in result.springs
        ]
    )
    if not result.free_k_cp:
        sp = sp.drop(columns=["k_cp stderr (N/m)"])
    rep.tables.append(
        ReportTable(
            "identified_springs",
            "Identified parameters per spring",
            sp,
            "p: the physical pretension (the preload length that simulate --mode passive --p takes), "
            "b_c: the probe damping (simulate's --b-c), fitted jointly to the measured t_imp and u_rel_f "
            "with the exact model of the pretensioned spring (bound: only the one-sided 95 % bound is "
            "known). p_eq13: the paper's describing-function value (eq. 13, the spec's amplitude), fitted "
            "to the campaign's k_c column where given, else to the measured t_imp; 'p_eq13 from t_imp' "
            f"always from the measured t_imp. d_dc = {_fmt_mm(result.d_dc, result.d_dc_stderr)}. "
            f"Outliers: {_rule(result)}.",
        )
    )
    cs = pd.DataFrame(
        [
            {
                "case": c.case,
                "k_c from t_imp (N/m)": c.k_c,
                "stderr (N/m)": c.k_c_stderr,
                "k_c eq. 13 at p_eq13 (N/m)": c.k_c_eq13,
                "k_c campaign (N/m)": c.k_c_given,
                "zeta": c.zeta,
                "b needed, eq. 19 (N s/m)": c.b_eq19,
                "b_c eq. 20 (N s/m)": c.b_c_eq20,
                "b_i eq. 19 (N s/m)": c.b_i_eq19,
                "d_dc (mm)": _mm(c.d_dc),
                "outlier": _yn(c.outlier) + ("*" if c.outlier_k_c else ""),
                "why": "; ".join(
                    c.outlier_reasons
                    + (["campaign k_c off its spring's eq. 13"] if c.outlier_k_c else [])
                ),
            }
            for c in result.cases
        ]
    )
    rep.tables.append(
        ReportTable(
            "identified_cases",
            "Per-case inversions of the paper's model",
            cs,
            "k_c from t_imp: eq. 14 inverted (eqs. 15-20 damping); zeta from the measured restitution "
            "(Kelvin-Voigt); b_i from eq. 19 where the needed b is below eq. 20's b_c (empty: eq. 19's "
            "dampers in series cannot produce the losses). outlier '*' = the campaign's k_c is an outlier "
            "of its spring's eq. 13 fit.",
        )
    )
    rt = pd.DataFrame(
        [
            {
                "case": c.case,
                "t_imp exp (s)": c.t_imp,
                "t_imp sim (s)": c.t_imp_sim,
                "sigma t_imp (s)": c.t_imp_sigma,
                "z t_imp": c.z_t_imp,
                "u_rel_f exp (mm/s)": _scale(c.u_rel_f, 1e3),
                "u_rel_f sim (mm/s)": _scale(c.u_rel_f_sim, 1e3),
                "sigma u_rel_f (mm/s)": _scale(c.u_rel_f_sigma, 1e3),
                "z u_rel_f": c.z_u_rel_f,
                "outlier": _yn(c.outlier),
            }
            for c in result.cases
        ]
    )
    what = "simulated" if result.simulated else "computed with the slow-mode closed form"
    rep.tables.append(
        ReportTable(
            "round_trip",
            "Round trip: the identified parameters simulated against the measurements",
            rt,
            f"Each case {what} (simulate --mode passive with its spring's identified p, b_c and k_cp, and "
            "the campaign's masses and contact parameters); z = (measured - simulated) / sigma, sigma the "
            "measurement error the identification used. "
            + "; ".join(
                f"{q}: {r.n_within_2_sigma} of {r.n} inliers within 2 sigma"
                for q, r in result.round_trip.items()
            )
            + ".",
        )
    )


def _pretension_note(result: IdentifyResult) -> str:
    """The paragraph that explains p beside p_eq13."""
    parts = []
    ratios = []
    for s in result.springs:
        txt = f"k_cp = {s.k_cp_nominal:g} N/m: {s.p.labelled(1e3, 'mm')}"
        if s.p_eq13 is not None:
            txt += f", p_eq13 = {1e3 * s.p_eq13:.3g} mm (from {s.p_eq13_source})"
        if s.p_eq13_t_imp is not None and s.p_eq13_source != "t_imp":
            txt += f", {1e3 * s.p_eq13_t_imp:.3g} mm from the measured t_imp"
        parts.append(txt)
        if s.p.status == "identified" and s.p.value and s.p_eq13_t_imp is not None:
            ratios.append(s.p_eq13_t_imp / s.p.value)
    ratio = (
        f" On this campaign the eq. 13 value fitted to the same measured t_imp is "
        f"{', '.join(f'{r:.2g}' for r in ratios)} times the physical one."
        if ratios
        else ""
    )
    return (
        "Pretension. p is the physical pretension: the preload length that simulate --mode passive "
        "--p takes, identified with the exact model of the preloaded spring against its stop, so that "
        "simulating it reproduces the measurements (the round-trip table). p_eq13 is the paper's "
        "describing-function value: eq. 13 replaces the preloaded spring by an equivalent linear "
        "spring k_c = k_cp + 4 k_cp p / (pi A) with the amplitude A = 2 u_rel_0 sqrt(mu/k_c), and it "
        "reproduces the paper's k_c column. The two are different quantities: for a preload small "
        "against the amplitude, the exact impact time is pi/omega - 2 p / u_rel_0 while eq. 13's is "
        "pi/omega - p / u_rel_0, so eq. 13 needs about twice the pretension to shorten the impact "
        f"equally. Use p (never p_eq13) with simulate, design and montecarlo.{ratio} "
        + "; ".join(parts)
        + "."
    )


def _round_trip_note(result: IdentifyResult) -> str:
    """One sentence: does simulating the identified parameters reproduce the measurements."""
    rt = "; ".join(
        f"{q}: {r.n_within_2_sigma} of {r.n} within 2 sigma"
        + (f" (largest |z| {r.max_abs_z:.2g})" if r.max_abs_z is not None else "")
        for q, r in result.round_trip.items()
    )
    how = "simulated" if result.simulated else "computed with the closed form"
    return (
        f"Round trip: each case {how} with the identified parameters against its measurement: {rt}."
    )


def _figures(
    campaign: Campaign,
    result: IdentifyResult,
    sims: dict[str, Any],
    ours: dict[str, dict[str, float]],
    sim_ok: bool,
    warnings: list[str],
) -> list[ReportFigure]:
    from dockfit.plotting import campaign as P  # noqa: N812

    tab = campaign.table
    figs: list[ReportFigure] = []

    def add(name: str, title: str, make: Callable[[], Any], caption: str = "") -> None:
        import warnings as _w

        try:
            with _w.catch_warnings():
                _w.simplefilter("ignore")  # plotting chatter must not reach the user
                figs.append(ReportFigure(name, title, _png(_figure_of(make())), caption))
        except Exception as exc:  # a figure must not kill the report
            warnings.append(f"figure {name!r} could not be drawn ({type(exc).__name__}: {exc})")

    pts = [(str(r["case"]), float(r["m_c"]), float(r["m_t"])) for r in tab.to_dict("records")]
    add(
        "fig3_mass_effect",
        "Fig. 3: effect of the masses on the impact duration",
        lambda: P.plot_mass_effect(points=pts),
        "pi sqrt(mu) (eq. 22) over Chaser and Target mass; campaign masses marked.",
    )
    if sim_ok and len(tab):
        # the case whose k_c is lowest (the paper's Fig. 7 uses k_c = 147 N/m)
        kc = tab["k_c"].to_numpy(dtype=float)
        idx = int(np.nanargmin(kc)) if np.isfinite(kc).any() else 0
        row0 = {str(k): v for k, v in tab.iloc[idx].to_dict().items()}
        c = str(row0["case"])
        d_use = ours[c]["d_dc_used"]
        d_use_o = d_use if math.isfinite(d_use) else None
        if c in sims:
            add(
                "fig7_forces",
                f"Fig. 7 (a, d): simulated forces, case {c}, m_pt = {row0['m_pt']:g} kg",
                lambda: sims[c].plot(),
                "Contact force and impedance-controller force (our simulator).",
            )
        add(
            "fig7_forces_mpt3",
            f"Fig. 7 (b, c): simulated forces, case {c} with m_pt = 3 kg",
            lambda: _sim_case(row0, d_use_o, m_pt=3.0).plot(),
            "A heavy probe tip: contact and controller forces differ.",
        )
    cv = result.cv
    if cv is not None:
        add(
            "predicted_vs_measured",
            "Predicted against measured",
            lambda: P.plot_predicted_vs_measured(cv),
            "Leave-one-out predictions of the identified model beside the paper's model.",
        )
    add(
        "identified_model",
        "The identified pretensioned spring against the measurements",
        lambda: P.plot_round_trip(result),
        "t_imp and restitution against u_rel_0: measured (1 sigma), the slow-mode closed form with the "
        "identified p and b_c (lines) and the simulator at them (black dots, the round trip).",
    )
    add(
        "identified_stiffness",
        "Eq. 13 view: stiffness implied by the measured impact times",
        lambda: P.plot_identified_stiffness(result),
        "k_c from the measured t_imp by eq. 14 against u_rel_0, with eq. 13 at each spring's p_eq13; "
        "open squares: the campaign's k_c column.",
    )
    if len(tab):
        _design_map(add, tab, result, warnings)
    stems = _run_stems(list(campaign.runs))
    for case, ana in campaign.runs.items():
        stem = stems[case]
        for kind, fn, lab in (
            ("pose", "plot_pose", "Fig. 5: Chaser/Target pose"),
            ("force", "plot_force", "Fig. 6: F/T force"),
        ):
            meth = getattr(ana, fn, None)
            if meth is None:
                continue
            add(f"{stem}_{kind}", f"{lab}, run {case}", meth)
    return figs


def _design_map_inputs(
    tab: pd.DataFrame, result: IdentifyResult
) -> tuple[float | None, str, float | None]:
    """The design map's d_dc (and where it comes from) and t_d.

    The campaign's ``d_dc`` column where given, else the ``d_dc`` that identification found;
    ``t_d`` from the campaign.
    """
    dcol = tab["d_dc"].to_numpy(dtype=float)
    if np.isfinite(dcol).any():
        d_dc: float | None = float(np.nanmedian(dcol))
        src = "the campaign's d_dc"
    elif result.d_dc_status == "identified" and result.d_dc is not None:
        d_dc = result.d_dc
        src = (
            f"d_dc identified from the measured t_tot ({_fmt_mm(result.d_dc, result.d_dc_stderr)})"
        )
    else:
        d_dc, src = None, ""
    tdc = tab["t_d"].to_numpy(dtype=float)
    t_d = float(np.nanmedian(tdc)) if np.isfinite(tdc).any() else None
    return d_dc, src, t_d


def _design_map(
    add: Callable[..., None], tab: pd.DataFrame, result: IdentifyResult, warnings: list[str]
) -> None:
    from dockfit.plotting import campaign as P  # noqa: N812

    d_dc, src, t_d = _design_map_inputs(tab, result)
    if d_dc is None or t_d is None:
        missing = [
            *(
                ["d_dc (the campaign gives none and no case has t_tot to identify it)"]
                if d_dc is None
                else []
            ),
            *(["t_d (the campaign has no t_d column)"] if t_d is None else []),
        ]
        warnings.append(f"design map skipped: it needs {' and '.join(missing)}")
        return
    r0 = tab.iloc[0].to_dict()
    implied = {c.case: c.k_c for c in result.cases}
    sel = tab[(tab["m_c"] == r0["m_c"]) & (tab["m_t"] == r0["m_t"])]
    kc_pts = []
    for r in sel.to_dict("records"):
        kc_r = _v(r.get("k_c"))
        if not math.isfinite(kc_r):
            kc_r = _v(implied.get(str(r["case"])))
        if not math.isfinite(kc_r):
            continue
        tt = _v(r.get("t_tot"))
        kc_pts.append(
            (str(r["case"]), kc_r, float(r["u_rel_0"]), (tt >= t_d) if math.isfinite(tt) else None)
        )
    dd = float(d_dc)
    add(
        "design_map",
        "Design map: t_tot over k_c and u_rel_0",
        lambda: P.plot_design_map(
            m_c=float(r0["m_c"]),
            m_t=float(r0["m_t"]),
            m_pt=float(r0["m_pt"]),
            d_dc=dd,
            t_d=t_d,
            points=kc_pts,
        ),
        f"Closed-form t_tot (eqs. 1, 3, 14-20, 24) with {src}, d_dc = {1e3 * dd:.3g} mm; the cyan line "
        f"is t_tot = t_d = {t_d:g} s; cases of these masses marked at their campaign k_c (else the k_c "
        "their t_imp implies; filled: docked in the experiment).",
    )


def _run_stems(cases: list[str]) -> dict[str, str]:
    """Unique figure-name stems ``run_<label>`` of the runs, one per (distinct) label.

    A label is sanitised to letters, digits, ``-`` and ``_``; labels that sanitise alike
    ('A/1', 'A:1') get a short hash of the label appended (then the run index, should even
    that collide), so no run's figures overwrite another's.

    Parameters
    ----------
    cases : list of str
        The run labels, in campaign order (distinct).

    Returns
    -------
    dict
        Label -> stem.
    """
    import hashlib

    safe = {c: f"run_{_safe(c)}" for c in cases}
    count: dict[str, int] = {}
    for v in safe.values():
        count[v] = count.get(v, 0) + 1
    used: set[str] = set()
    out: dict[str, str] = {}
    for i, c in enumerate(cases, start=1):
        stem = safe[c]
        if count[stem] > 1:
            stem += "_" + hashlib.sha1(c.encode("utf-8")).hexdigest()[:8]
        base, k = stem, i
        while stem in used:
            stem = f"{base}_{k}"
            k += 1
        used.add(stem)
        out[c] = stem
    return out


def _safe(s: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in s)[:60] or "run"


def _yn(b: Any) -> str:
    return "yes" if bool(b) else "no"


def _mm(v: Any) -> float:
    f = _v(v)
    return f * 1e3 if math.isfinite(f) else math.nan


def _scale(v: Any, s: float) -> float:
    f = _v(v)
    return f * s if math.isfinite(f) else math.nan


def _pc(v: Any) -> str:
    f = _v(v)
    return f"{f:.1f} %" if math.isfinite(f) else "n/a"


def _fmt_mm(v: Any, se: Any) -> str:
    f = _v(v)
    if not math.isfinite(f):
        return "unknown"
    s = _v(se)
    return f"{1e3 * f:.3g} ± {1e3 * s:.2g} mm" if math.isfinite(s) else f"{1e3 * f:.3g} mm"


def _rule(result: IdentifyResult) -> str:
    return result.outlier_rule


# --- writing ---------------------------------------------------------------------------


_REPORT_FILES = frozenset({"report.html", "report.pdf", "summary.json"})


def _foreign_entries(folder: Path) -> list[str]:
    """Entries of an existing output folder that a dockfit report would not have written."""
    out: list[str] = []
    for e in sorted(folder.iterdir()):
        if e.name == "figures" and e.is_dir() and not e.is_symlink():
            out += [
                f"figures/{x.name}" for x in e.iterdir() if not (x.is_file() and x.suffix == ".png")
            ]
        elif (
            e.is_file()
            and not e.is_symlink()
            and (e.suffix in (".csv", ".tex") or e.name in _REPORT_FILES)
        ):
            continue
        else:
            out.append(e.name)
    return out


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    from dockfit._atomic import exchange_paths

    return exchange_paths(a, b)


def write_report(
    report: Report, out_dir: str | os.PathLike[str], *, pdf: bool = True
) -> list[Path]:
    """Write the report folder atomically: HTML, PDF, tables as CSV and LaTeX, figures as PNG.

    The whole report is built in a temporary folder beside ``out_dir``, which then takes the
    place of ``out_dir`` in one step: a rename when ``out_dir`` does not exist, an atomic
    exchange (``renameat2``) with the previous report otherwise. An interrupted run
    therefore leaves the old report or the new one (or none), never a mixture or a partial
    file. An existing ``out_dir`` may only hold a previous report (no other files: they
    would be lost).

    Parameters
    ----------
    report : Report
        What to write.
    out_dir : path-like
        The output folder (created if needed).
    pdf : bool, optional
        Write ``report.pdf`` (default True). Without reportlab the PDF is skipped with a
        warning appended to ``report.warnings`` (the HTML is still written).

    Returns
    -------
    list of Path
        The files written (final paths).
    """
    from dockfit._atomic import atomic_folder, atomic_write_bytes, atomic_write_text
    from dockfit.report.html import render_html
    from dockfit.report.latex import table_to_latex

    out = Path(out_dir)
    if out.is_dir() and not out.is_symlink():
        foreign = _foreign_entries(out)
        if foreign:
            raise OutputError(
                f"output folder {str(out)!r} holds files that are not part of a dockfit report "
                f"({', '.join(foreign[:3])}); choose an empty or new folder, or a previous report's"
            )
    names: list[str] = []
    # late lookup of _exchange: the crash tests patch it to count the swap as a step
    with atomic_folder(out, exchange=_exchange) as tmp:
        for t in report.tables:
            atomic_write_text(
                tmp / f"{t.name}.csv", t.frame.to_csv(index=False, float_format="%.6g")
            )
            atomic_write_text(tmp / f"{t.name}.tex", table_to_latex(t))
            names += [f"{t.name}.csv", f"{t.name}.tex"]
        (tmp / "figures").mkdir()
        for f in report.figures:
            atomic_write_bytes(tmp / "figures" / f"{f.name}.png", f.png)
            names.append(f"figures/{f.name}.png")
        if pdf:
            try:
                from dockfit.report.pdf import render_pdf

                atomic_write_bytes(tmp / "report.pdf", render_pdf(report))
                names.append("report.pdf")
            except FeatureUnavailableError as exc:
                report.warnings.append(exc.message)
        from dockfit._jsonutil import dumps

        atomic_write_text(
            tmp / "summary.json", dumps({**report.summary, "warnings": report.warnings}) + "\n"
        )
        names.append("summary.json")
        atomic_write_text(tmp / "report.html", render_html(report))
        names.append("report.html")
    return [out / n for n in names]


def _created_stamp() -> str:
    """The report's creation time, UTC; ``SOURCE_DATE_EPOCH`` (reproducible builds) wins."""
    import os

    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    when = _dt.datetime.now(_dt.UTC)
    if epoch:
        with contextlib.suppress(ValueError, OverflowError, OSError):
            when = _dt.datetime.fromtimestamp(int(epoch), _dt.UTC)
    return when.strftime("%Y-%m-%d %H:%M UTC")
