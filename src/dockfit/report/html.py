"""Render a :class:`~dockfit.report.model.Report` as one self-contained HTML file.

Figures are inlined as base64 PNG data URIs; no scripts, fonts or styles are fetched.
The jinja2 environment autoescapes every value, so a case label, topic name or metadata
string cannot inject markup.
"""

from __future__ import annotations

import base64
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.report.model import Report

__all__ = ["render_html"]


def _numeric(v: object) -> bool:
    return isinstance(v, (int, float)) or hasattr(v, "__float__")


def render_html(report: Report) -> str:
    """Render the report as HTML text.

    Parameters
    ----------
    report : Report
        The report.

    Returns
    -------
    str
        The HTML document.
    """
    from dockfit.report import format_cell, template

    tpl = template("report.html.j2")
    tables = [
        {
            "name": t.name,
            "title": t.title,
            "caption": t.caption,
            "columns": [str(c) for c in t.frame.columns],
            "rows": [
                [(format_cell(v), not _numeric(v)) for v in row]
                for row in t.frame.itertuples(index=False)
            ],
        }
        for t in report.tables
    ]
    figures = [
        {
            "name": f.name,
            "title": f.title,
            "caption": f.caption,
            "src": "data:image/png;base64," + base64.b64encode(f.png).decode("ascii"),
        }
        for f in report.figures
    ]
    return tpl.render(report=report, tables=tables, figures=figures)
