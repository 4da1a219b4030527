"""The report's figures: what to draw (:class:`FigureSpec`), drawn and encoded as PNG.

Every plot function the report calls returns a :class:`matplotlib.figure.Figure` (the
project's one plot return type). A figure that cannot be drawn is left out with a
warning (:func:`dockfit.warn.warn`); it never stops the report. Nothing here writes files.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from dockfit.report._numbers import as_float, fmt_mm
from dockfit.report.model import ReportFigure
from dockfit.report.predictions import simulate_case
from dockfit.warn import collect, warn

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

    from dockfit.campaign import Campaign
    from dockfit.identification import CrossValidation, IdentifyResult
    from dockfit.report.predictions import Predictions

__all__ = [
    "FigureSpec",
    "design_map_figure",
    "figure_png",
    "figure_specs",
    "render_figure",
    "report_figures",
    "run_stems",
]

#: Resolution of the report's PNG figures, dots per inch.
DPI = 110


@dataclass(frozen=True)
class FigureSpec:
    """One figure to draw.

    Attributes
    ----------
    name : str
        File stem.
    title : str
        Heading.
    draw : callable
        ``draw() -> matplotlib.figure.Figure``, called once when the figure is rendered.
    caption : str
        Explanation.
    """

    name: str
    title: str
    draw: Callable[[], Figure]
    caption: str = ""


def figure_png(fig: Figure) -> bytes:
    """Encode a figure as PNG (at :data:`DPI`) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.

    Returns
    -------
    bytes
        The PNG image.

    Raises
    ------
    TypeError
        When ``fig`` is not a matplotlib Figure (a plot function broke the rule).
    """
    import io

    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    if not isinstance(fig, Figure):
        raise TypeError(f"a plot function returned {type(fig).__name__}, not a matplotlib Figure")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Keep plotting chatter (Python and dockfit warnings) from reaching the user."""
    import warnings

    with warnings.catch_warnings(), collect():
        warnings.simplefilter("ignore")
        yield


def render_figure(spec: FigureSpec) -> ReportFigure | None:
    """Draw one figure and encode it as PNG.

    Parameters
    ----------
    spec : FigureSpec
        What to draw.

    Returns
    -------
    ReportFigure or None
        The figure; None (with a warning) when it could not be drawn.
    """
    try:
        with _quiet():
            png = figure_png(spec.draw())
    except Exception as exc:  # a figure must not kill the report
        warn(f"figure {spec.name!r} could not be drawn ({type(exc).__name__}: {exc})")
        return None
    return ReportFigure(spec.name, spec.title, png, spec.caption)


def report_figures(specs: Iterable[FigureSpec]) -> list[ReportFigure]:
    """Render figures in order, leaving out (with a warning) those that cannot be drawn.

    Parameters
    ----------
    specs : iterable of FigureSpec
        What to draw (for example :func:`figure_specs`).

    Returns
    -------
    list of ReportFigure
        The figures drawn.
    """
    return [f for f in map(render_figure, specs) if f is not None]


def _mass_effect(tab: pd.DataFrame) -> FigureSpec:
    from dockfit.plotting import campaign as P  # noqa: N812

    pts = [(str(r["case"]), float(r["m_c"]), float(r["m_t"])) for r in tab.to_dict("records")]
    return FigureSpec(
        "fig3_mass_effect",
        "Fig. 3: effect of the masses on the impact duration",
        lambda: P.plot_mass_effect(points=pts),
        "pi sqrt(mu) (eq. 22) over Chaser and Target mass; campaign masses marked.",
    )


def _forces(tab: pd.DataFrame, predictions: Predictions) -> Iterator[FigureSpec]:
    """Fig. 7: the simulated forces of the case whose k_c is lowest, and with a 3 kg tip."""
    # the paper's Fig. 7 uses k_c = 147 N/m, the lowest of its campaign
    kc = tab["k_c"].to_numpy(dtype=float)
    idx = int(np.nanargmin(kc)) if np.isfinite(kc).any() else 0
    row0 = {str(k): v for k, v in tab.iloc[idx].to_dict().items()}
    c = str(row0["case"])
    d_use = predictions.cases[c].d_dc_used
    d_use_o = d_use if math.isfinite(d_use) else None
    if c in predictions.sims:
        sim = predictions.sims[c]
        yield FigureSpec(
            "fig7_forces",
            f"Fig. 7 (a, d): simulated forces, case {c}, m_pt = {row0['m_pt']:g} kg",
            sim.plot,
            "Contact force and impedance-controller force (our simulator).",
        )
    yield FigureSpec(
        "fig7_forces_mpt3",
        f"Fig. 7 (b, c): simulated forces, case {c} with m_pt = 3 kg",
        lambda: simulate_case(row0, d_use_o, m_pt=3.0).plot(),
        "A heavy probe tip: contact and controller forces differ.",
    )


def _predicted_vs_measured(cv: CrossValidation) -> FigureSpec:
    from dockfit.plotting import campaign as P  # noqa: N812

    return FigureSpec(
        "predicted_vs_measured",
        "Predicted against measured",
        lambda: P.plot_predicted_vs_measured(cv),
        "Leave-one-out predictions of the identified model beside the paper's model.",
    )


def _identified_model(result: IdentifyResult) -> FigureSpec:
    from dockfit.plotting import campaign as P  # noqa: N812

    return FigureSpec(
        "identified_model",
        "The identified pretensioned spring against the measurements",
        lambda: P.plot_round_trip(result),
        "t_imp and restitution against u_rel_0: measured (1 sigma), the slow-mode closed form with the "
        "identified p and b_c (lines) and the simulator at them (black dots, the round trip).",
    )


def _identified_stiffness(result: IdentifyResult) -> FigureSpec:
    from dockfit.plotting import campaign as P  # noqa: N812

    return FigureSpec(
        "identified_stiffness",
        "Eq. 13 view: stiffness implied by the measured impact times",
        lambda: P.plot_identified_stiffness(result),
        "k_c from the measured t_imp by eq. 14 against u_rel_0, with eq. 13 at each spring's p_eq13; "
        "open squares: the campaign's k_c column.",
    )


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
        src = f"d_dc identified from the measured t_tot ({fmt_mm(result.d_dc, result.d_dc_stderr)})"
    else:
        d_dc, src = None, ""
    tdc = tab["t_d"].to_numpy(dtype=float)
    t_d = float(np.nanmedian(tdc)) if np.isfinite(tdc).any() else None
    return d_dc, src, t_d


def _design_map_points(
    tab: pd.DataFrame, result: IdentifyResult, t_d: float
) -> list[tuple[str, float, float, bool | None]]:
    """The cases with the first case's masses, at their campaign k_c (else the k_c of their t_imp).

    Each point is ``(case, k_c, u_rel_0, docked in the experiment or None)``.
    """
    r0 = tab.iloc[0].to_dict()
    implied = {c.case: c.k_c for c in result.cases}
    sel = tab[(tab["m_c"] == r0["m_c"]) & (tab["m_t"] == r0["m_t"])]
    pts = []
    for r in sel.to_dict("records"):
        kc_r = as_float(r.get("k_c"))
        if not math.isfinite(kc_r):
            kc_r = as_float(implied.get(str(r["case"])))
        if not math.isfinite(kc_r):
            continue
        tt = as_float(r.get("t_tot"))
        pts.append(
            (str(r["case"]), kc_r, float(r["u_rel_0"]), (tt >= t_d) if math.isfinite(tt) else None)
        )
    return pts


def _design_map_missing(d_dc: float | None, t_d: float | None) -> str:
    """What the design map lacks, in words."""
    missing = []
    if d_dc is None:
        missing.append("d_dc (the campaign gives none and no case has t_tot to identify it)")
    if t_d is None:
        missing.append("t_d (the campaign has no t_d column)")
    return " and ".join(missing)


def design_map_figure(tab: pd.DataFrame, result: IdentifyResult) -> FigureSpec | None:
    """The design map (closed-form ``t_tot`` over ``k_c`` and ``u_rel_0``) with the cases marked.

    Parameters
    ----------
    tab : pandas.DataFrame
        The campaign table (at least one row).
    result : IdentifyResult
        The identification (its ``d_dc`` when the campaign gives none; the ``k_c`` each
        case's ``t_imp`` implies when the campaign has no ``k_c``).

    Returns
    -------
    FigureSpec or None
        None, with a warning, when the campaign gives no ``t_d`` or no ``d_dc`` can be had.
    """
    from dockfit.plotting import campaign as P  # noqa: N812

    d_dc, src, t_d = _design_map_inputs(tab, result)
    if d_dc is None or t_d is None:
        warn(f"design map skipped: it needs {_design_map_missing(d_dc, t_d)}")
        return None
    r0 = tab.iloc[0].to_dict()
    kc_pts = _design_map_points(tab, result, t_d)
    dd, td = float(d_dc), t_d
    return FigureSpec(
        "design_map",
        "Design map: t_tot over k_c and u_rel_0",
        lambda: P.plot_design_map(
            m_c=float(r0["m_c"]),
            m_t=float(r0["m_t"]),
            m_pt=float(r0["m_pt"]),
            d_dc=dd,
            t_d=td,
            points=kc_pts,
        ),
        f"Closed-form t_tot (eqs. 1, 3, 14-20, 24) with {src}, d_dc = {1e3 * dd:.3g} mm; the cyan line "
        f"is t_tot = t_d = {td:g} s; cases of these masses marked at their campaign k_c (else the k_c "
        "their t_imp implies; filled: docked in the experiment).",
    )


def run_stems(cases: list[str]) -> dict[str, str]:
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


def _run_figures(runs: dict[str, Any]) -> Iterator[FigureSpec]:
    """Fig. 5 (pose) and Fig. 6 (force) of each analysed run of a manifest campaign."""
    stems = run_stems(list(runs))
    for case, ana in runs.items():
        for kind, lab in (("pose", "Fig. 5: Chaser/Target pose"), ("force", "Fig. 6: F/T force")):
            yield FigureSpec(f"{stems[case]}_{kind}", f"{lab}, run {case}", partial(ana.plot, kind))


def figure_specs(
    campaign: Campaign, result: IdentifyResult, predictions: Predictions
) -> Iterator[FigureSpec]:
    """The report's figures, in order, as they become known.

    A generator: a figure that cannot be made (the design map without ``t_d``) warns when
    the iteration reaches it, so the warnings keep the figures' order.

    Parameters
    ----------
    campaign : Campaign
        The campaign (its runs' Fig. 5 and Fig. 6 for a manifest campaign).
    result : IdentifyResult
        The identification.
    predictions : Predictions
        Our model columns (the simulations behind Fig. 7).

    Yields
    ------
    FigureSpec
        Fig. 3, Fig. 7 (when simulated), predicted against measured (with cross-validation),
        the identified model, the eq. 13 stiffness view, the design map, the runs' figures.
    """
    tab = campaign.table
    yield _mass_effect(tab)
    if predictions.simulated and len(tab):
        yield from _forces(tab, predictions)
    if result.cv is not None:
        yield _predicted_vs_measured(result.cv)
    yield _identified_model(result)
    yield _identified_stiffness(result)
    if len(tab):
        spec = design_map_figure(tab, result)
        if spec is not None:
            yield spec
    yield from _run_figures(campaign.runs)
