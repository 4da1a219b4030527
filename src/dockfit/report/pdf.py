"""Render a :class:`~dockfit.report.model.Report` as PDF with reportlab (pure pip).

Without reportlab, :func:`render_pdf` raises :class:`~dockfit.errors.FeatureUnavailableError`
and the caller still writes the HTML. All text is XML-escaped before it reaches
reportlab's paragraph markup.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

from dockfit.errors import FeatureUnavailableError

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.report.model import Report

__all__ = ["render_pdf"]


def _esc(s: str) -> str:
    from xml.sax.saxutils import escape

    return escape(str(s))


def render_pdf(report: Report) -> bytes:
    """Render the report as PDF bytes (landscape A4, same content as the HTML).

    Parameters
    ----------
    report : Report
        The report.

    Returns
    -------
    bytes
        The PDF document.

    Raises
    ------
    FeatureUnavailableError
        When reportlab is not installed.
    """
    try:
        from reportlab.lib import colors
        from reportlab.lib.pagesizes import A4, landscape
        from reportlab.lib.styles import getSampleStyleSheet
        from reportlab.lib.units import mm
        from reportlab.platypus import (
            Image,
            KeepTogether,
            PageBreak,
            Paragraph,
            SimpleDocTemplate,
            Spacer,
            Table,
            TableStyle,
        )
    except ImportError:
        raise FeatureUnavailableError(
            "PDF output needs reportlab, which is not installed; run 'pip install reportlab' "
            "(report.html was still written)"
        ) from None
    from dockfit.report import format_cell

    buf = io.BytesIO()
    page = landscape(A4)
    doc = SimpleDocTemplate(
        buf,
        pagesize=page,
        leftMargin=12 * mm,
        rightMargin=12 * mm,
        topMargin=12 * mm,
        bottomMargin=12 * mm,
        title=report.title,
        author="dockfit",
    )
    ss = getSampleStyleSheet()
    small = ss["BodyText"].clone("small", fontSize=7.5, leading=9)
    cellst = ss["BodyText"].clone("cell", fontSize=6.5, leading=7.5)
    head = ss["BodyText"].clone("head", fontSize=6.5, leading=7.5, fontName="Helvetica-Bold")
    width = page[0] - 24 * mm
    story: list[Any] = [Paragraph(_esc(report.title), ss["Title"])]
    story.append(
        Paragraph(_esc(f"Source: {report.source}; generated {report.created} by dockfit."), small)
    )
    story.append(Paragraph("Summary", ss["Heading2"]))
    for note in report.notes:
        story.append(Paragraph(_esc(note), ss["BodyText"]))
    if report.warnings:
        story.append(Paragraph("Warnings", ss["Heading2"]))
        for w in report.warnings:
            story.append(Paragraph("&bull; " + _esc(w), small))
    for t in report.tables:
        cols = [str(c) for c in t.frame.columns]
        data = [[Paragraph(_esc(c), head) for c in cols]]
        for row in t.frame.itertuples(index=False):
            data.append([Paragraph(_esc(format_cell(v)), cellst) for v in row])
        n = max(len(cols), 1)
        first = float(min(0.16 * width, 60 * mm)) if n > 1 else float(width)
        widths: list[float] = (
            [first] + [(width - first) / (n - 1)] * (n - 1) if n > 1 else [float(width)]
        )
        if t.name in ("identified_cases", "ours_vs_printed", "identified_springs"):
            # wide free-text last column
            last = 0.3 * width
            rest = (width - first - last) / max(n - 2, 1)
            widths = [first] + [rest] * (n - 2) + [last] if n > 2 else widths
        tbl = Table(data, colWidths=widths, repeatRows=1)
        tbl.setStyle(
            TableStyle(
                [
                    ("LINEABOVE", (0, 0), (-1, 0), 0.8, colors.black),
                    ("LINEBELOW", (0, 0), (-1, 0), 0.5, colors.black),
                    ("LINEBELOW", (0, -1), (-1, -1), 0.8, colors.black),
                    ("VALIGN", (0, 0), (-1, -1), "TOP"),
                    ("TOPPADDING", (0, 0), (-1, -1), 1),
                    ("BOTTOMPADDING", (0, 0), (-1, -1), 1),
                ]
            )
        )
        story.append(KeepTogether([Paragraph(_esc(t.title), ss["Heading3"]), tbl]))
        if t.caption:
            story.append(Paragraph(_esc(t.caption), small))
        story.append(Spacer(1, 4 * mm))
    story.append(PageBreak())
    story.append(Paragraph("Figures", ss["Heading2"]))
    from reportlab.lib.utils import ImageReader

    max_h = page[1] - 45 * mm
    for f in report.figures:
        ir = ImageReader(io.BytesIO(f.png))
        iw, ih = ir.getSize()
        scale = min(width / iw, max_h / ih, 1.0 * mm * 0.35)
        img = Image(io.BytesIO(f.png), width=iw * scale, height=ih * scale)
        parts = [Paragraph(_esc(f.title), ss["Heading3"]), img]
        if f.caption:
            parts.append(Paragraph(_esc(f.caption), small))
        story.append(KeepTogether(parts))
    doc.build(story)
    return buf.getvalue()
