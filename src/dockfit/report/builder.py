"""Assemble a campaign report from its steps.

:func:`build_report` identifies the campaign (unless given the result), computes our
model columns (:mod:`~dockfit.report.predictions`), builds the tables
(:mod:`~dockfit.report.tables`), compares with the paper's printed values
(:mod:`~dockfit.report.printed`), writes the paragraphs (:mod:`~dockfit.report.notes`) and
the key figures (:mod:`~dockfit.report.summary`), then draws the figures
(:mod:`~dockfit.report.figures`). Writing the folder is :func:`dockfit.report.writer.write_report`.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
from typing import TYPE_CHECKING

from dockfit.report.model import Report, ReportTable
from dockfit.warn import collect, warn_all

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.campaign import Campaign
    from dockfit.identification import IdentifyResult
    from dockfit.report.predictions import Predictions
    from dockfit.report.printed import PrintedDifference, PrintedValues

__all__ = ["build_report"]


def _tables(
    campaign: Campaign,
    result: IdentifyResult,
    predictions: Predictions,
    printed: PrintedValues | None,
    diffs: list[PrintedDifference] | None,
) -> list[ReportTable]:
    """Every table of the report, in order."""
    from dockfit.report import tables as tb

    out = [
        tb.campaign_table(campaign),
        tb.table1(campaign, predictions, printed),
        tb.table2(campaign, predictions, printed),
        tb.table3(campaign, predictions, printed),
        tb.docking_table(campaign, predictions, printed),
        tb.identified_springs_table(result),
        tb.identified_cases_table(result),
        tb.round_trip_table(result),
        tb.cv_errors_table(result.cv),
    ]
    if result.cv is not None and result.cv.cases:
        out.append(tb.cv_cases_table(result.cv))
    if diffs is not None:
        out.append(tb.ours_vs_printed_table(diffs))
    return out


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
        The report; its ``warnings`` hold the identification's and those of this build.
    """
    from dockfit.identification import identify_campaign
    from dockfit.report.figures import figure_specs, report_figures
    from dockfit.report.notes import report_notes
    from dockfit.report.predictions import predict_cases
    from dockfit.report.printed import compare_with_printed, printed_for
    from dockfit.report.summary import report_summary

    if result is None:
        result = identify_campaign(campaign, simulate=simulate)
    source = campaign.source.name if campaign.source is not None else "campaign"
    rep = Report(
        title=f"dockfit campaign report: {source}", source=source, created=_created_stamp()
    )
    pv = printed_for(campaign, printed)
    with collect() as msgs:
        warn_all(result.warnings)
        preds = predict_cases(campaign, result, simulate=simulate)
        diffs = compare_with_printed(preds, pv) if pv is not None else None
        rep.tables = _tables(campaign, result, preds, pv, diffs)
        rep.notes = report_notes(source, len(campaign), result, diffs)
        if figures:
            rep.figures = report_figures(figure_specs(campaign, result, preds))
    rep.warnings = list(msgs)
    rep.summary = report_summary(source, result, rep.tables, rep.figures if figures else None)
    return rep


def _created_stamp() -> str:
    """The report's creation time, UTC; ``SOURCE_DATE_EPOCH`` (reproducible builds) wins."""
    import os

    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    when = _dt.datetime.now(_dt.UTC)
    if epoch:
        with contextlib.suppress(ValueError, OverflowError, OSError):
            when = _dt.datetime.fromtimestamp(int(epoch), _dt.UTC)
    return when.strftime("%Y-%m-%d %H:%M UTC")
