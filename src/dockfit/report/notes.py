"""The report's paragraphs (plain text; the renderers escape them).

:func:`report_notes` gives them in report order: the campaign, the pretension (``p``
beside eq. 13's ``p_eq13``), the losses, the round trip, the cross-validated errors and, when the
campaign has printed values, how ours compare with them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dockfit.report._numbers import fmt_mm, fmt_pct
from dockfit.report.tables import cv_stat

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.identification import CrossValidation, IdentifyResult
    from dockfit.report.printed import PrintedDifference

__all__ = [
    "campaign_note",
    "cross_validation_note",
    "loss_note",
    "pretension_note",
    "printed_note",
    "report_notes",
    "round_trip_note",
]


def campaign_note(source: str, n_cases: int, result: IdentifyResult) -> str:
    """The opening sentence: the campaign's size and the identified cavity length.

    Parameters
    ----------
    source : str
        Campaign file name.
    n_cases : int
        Number of cases.
    result : IdentifyResult
        The identification.

    Returns
    -------
    str
        The paragraph.
    """
    return (
        f"Campaign {source}: {n_cases} cases over {len(result.springs)} springs. Identified cavity "
        f"length d_dc = {fmt_mm(result.d_dc, result.d_dc_stderr)}."
    )


def _spring_pretensions(result: IdentifyResult) -> tuple[list[str], list[float]]:
    """Per spring: its ``p`` and ``p_eq13`` in words, and ``p_eq13(t_imp) / p`` where both exist."""
    parts = []
    ratios = []
    for s in result.springs:
        txt = f"k_cp = {s.k_cp_nominal:g} N/m: {s.p.labelled(1e3, 'mm')}"
        if s.p_eq13 is not None:
            txt += f", p_eq13 = {1e3 * s.p_eq13:.3g} mm (from {s.p_eq13_source})"
        if s.p_eq13_t_imp is not None and s.p_eq13_source != "t_imp":
            txt += f", {1e3 * s.p_eq13_t_imp:.3g} mm from the measured t_imp"
        if s.p_campaign is not None:
            txt += f" (the campaign states p = {1e3 * s.p_campaign:.3g} mm)"
        parts.append(txt)
        if s.p.status == "identified" and s.p.value and s.p_eq13_t_imp is not None:
            ratios.append(s.p_eq13_t_imp / s.p.value)
    return parts, ratios


def pretension_note(result: IdentifyResult) -> str:
    """The paragraph that explains the physical ``p`` beside eq. 13's ``p_eq13``.

    Parameters
    ----------
    result : IdentifyResult
        The identification.

    Returns
    -------
    str
        The paragraph, with each spring's values.
    """
    parts, ratios = _spring_pretensions(result)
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
        "equally. Give each where it belongs: p (--p) to the passive simulation (simulate --mode "
        "passive, montecarlo --identified), p_eq13 (--p-eq13) to eq. 13 (the theory, design, and "
        f"simulate's impedance mode when no k_c is given), which falls back on p.{ratio} "
        + "; ".join(parts)
        + "."
    )


def loss_note(result: IdentifyResult) -> str:
    """The paragraph on the springs' losses: viscous damper or guide friction, and why.

    Parameters
    ----------
    result : IdentifyResult
        The identification.

    Returns
    -------
    str
        The paragraph, with each spring's loss parameter.
    """
    lm = result.loss_model
    sel = lm.selected if lm is not None else "viscous"
    per = "; ".join(
        f"k_cp = {s.k_cp_nominal:g} N/m: "
        + (
            s.f_cp.labelled(1.0, "N")
            if sel == "friction" and s.f_cp is not None
            else s.b_c.labelled(1.0, "N s/m")
        )
        for s in result.springs
    )
    if lm is None:
        return f"Losses: the viscous probe damper b_c. {per}."
    chi = ", ".join(f"{k} {v:.4g}" for k, v in lm.chi2.items())
    how = (
        f"Both were fitted and the better fit kept (chi-square at the viscous fit's error scale: {chi})"
        if lm.how == "auto"
        else f"The {sel} model was asked for (identify --loss-model {sel})"
    )
    return (
        "Losses. A spring's losses are one parameter: either the viscous probe damper b_c "
        "(simulate --b-c), whose restitution does not rise with the closing speed, or the Coulomb "
        "friction f_cp of the probe's guide (simulate --f-cp, with b_c = 0), which takes a fixed "
        "share of a small impact's energy, so that its restitution rises with speed. "
        f"{how}: {sel}. The other model's loss is held at 0 in the output, so that simulate, design "
        f"and montecarlo --identified take the same physics back. {per}."
    )


def round_trip_note(result: IdentifyResult) -> str:
    """One sentence: does simulating the identified parameters reproduce the measurements.

    Parameters
    ----------
    result : IdentifyResult
        The identification.

    Returns
    -------
    str
        The sentence.
    """
    rt = "; ".join(
        f"{q}: {r.n_within_2_sigma} of {r.n} within 2 sigma"
        + (f" (largest |z| {r.max_abs_z:.2g})" if r.max_abs_z is not None else "")
        for q, r in result.round_trip.items()
    )
    how = "simulated" if result.simulated else "computed with the closed form"
    return (
        f"Round trip: each case {how} with the identified parameters against its measurement: {rt}."
    )


def cross_validation_note(cv: CrossValidation | None) -> str:
    """The leave-one-out mean errors of the identified and the paper's model, beside the paper's.

    Parameters
    ----------
    cv : CrossValidation or None
        The cross-validation (None: every error is "n/a").

    Returns
    -------
    str
        The sentence.
    """
    from dockfit.identification import PAPER_MEAN_ERRORS

    parts = [
        f"{q}: identified {fmt_pct(cv_stat(cv, q, 'identified', 'mean_abs_pct'))}, paper model "
        f"{fmt_pct(cv_stat(cv, q, 'theory', 'mean_abs_pct'))} (eq. 14/20) / "
        f"{fmt_pct(cv_stat(cv, q, 'sim', 'mean_abs_pct'))} (sim), paper printed "
        f"{PAPER_MEAN_ERRORS[q]:g} %"
        for q in ("u_rel_f", "t_imp", "t_tot")
    ]
    return "Leave-one-out mean errors: " + "; ".join(parts) + "."


def printed_note(diffs: list[PrintedDifference]) -> str:
    """How many printed model values ours reproduce, and why the others differ.

    Parameters
    ----------
    diffs : list of PrintedDifference
        From :func:`dockfit.report.printed.compare_with_printed`.

    Returns
    -------
    str
        The paragraph.
    """
    n_beyond = sum(1 for d in diffs if d.beyond_rounding)
    return (
        f"{n_beyond} of {len(diffs)} printed model values differ from ours by more than their "
        "rounding. Table 1's simulated u_rel_f is reproduced (it is the Kelvin-Voigt restitution of "
        "eq. 20's b_c); Table 2's theory column does not follow from eq. 14 with Table 1's k_c (the "
        "paper's C-1/C-2 values look swapped and C-2's k_c = 398 N/m contradicts eq. 13); Table 3's "
        "estimates depend on a cavity length the paper does not print. See data/paper/README.md for "
        "every inconsistency found in the printed tables."
    )


def report_notes(
    source: str,
    n_cases: int,
    result: IdentifyResult,
    diffs: list[PrintedDifference] | None,
) -> list[str]:
    """Every paragraph of the report, in order.

    Parameters
    ----------
    source : str
        Campaign file name.
    n_cases : int
        Number of cases.
    result : IdentifyResult
        The identification.
    diffs : list of PrintedDifference or None
        The comparison with the printed values (None: the campaign has none).

    Returns
    -------
    list of str
        Campaign, pretension, losses, round trip, cross-validation, then the printed comparison.
    """
    notes = [
        campaign_note(source, n_cases, result),
        pretension_note(result),
        loss_note(result),
        round_trip_note(result),
        cross_validation_note(result.cv),
    ]
    if diffs is not None:
        notes.append(printed_note(diffs))
    return notes
