"""The report's key figures, JSON-able: ``summary.json`` and the ``report`` command's JSON."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.identification import IdentifyResult, SpringFit
    from dockfit.report.model import ReportFigure, ReportTable

__all__ = ["report_summary"]


def _spring(sp: SpringFit) -> dict[str, Any]:
    """One spring's identified values (SI)."""
    return {
        "k_cp": sp.k_cp_nominal,
        "p": sp.p.value,
        "p_stderr": sp.p.stderr,
        "p_status": sp.p.status,
        "p_bound": sp.p.bound,
        "p_eq13": sp.p_eq13,
        "p_eq13_source": sp.p_eq13_source,
        "b_c": sp.b_c.value,
        "b_c_stderr": sp.b_c.stderr,
        "f_cp": sp.f_cp.value if sp.f_cp is not None else None,
        "f_cp_stderr": sp.f_cp.stderr if sp.f_cp is not None else None,
    }


def report_summary(
    source: str,
    result: IdentifyResult,
    tables: list[ReportTable],
    figures: list[ReportFigure] | None,
) -> dict[str, Any]:
    """The report's key figures: the identified values, the cross-validated errors, the contents.

    Parameters
    ----------
    source : str
        Campaign file name.
    result : IdentifyResult
        The identification.
    tables : list of ReportTable
        The report's tables (their names are listed).
    figures : list of ReportFigure or None
        The report's figures (their names are listed); None when figures were not drawn.

    Returns
    -------
    dict
        ``source, d_dc, d_dc_stderr, cv_errors, springs, round_trip, paper_mean_errors,
        tables`` and, with figures, ``figures`` (SI units).
    """
    from dockfit.identification import PAPER_MEAN_ERRORS

    out: dict[str, Any] = {
        "source": source,
        "d_dc": result.d_dc,
        "d_dc_stderr": result.d_dc_stderr,
        "cv_errors": (result.cv.to_dict()["errors"] if result.cv is not None else {}),
        "springs": [_spring(sp) for sp in result.springs],
        "round_trip": {q: r.to_dict() for q, r in result.round_trip.items()},
        "paper_mean_errors": PAPER_MEAN_ERRORS,
        "tables": [t.name for t in tables],
    }
    if figures is not None:
        out["figures"] = [f.name for f in figures]
    return out
