"""Render a :class:`~dockfit.report.model.Report` as PDF with reportlab (pure pip).

Without reportlab, :func:`render_pdf` raises :class:`~dockfit.errors.FeatureUnavailableError`
and the caller still writes the HTML. All text is XML-escaped before it reaches
reportlab's paragraph markup.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from dockfit.errors import FeatureUnavailableError

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.report.model import Report, ReportFigure, ReportTable

__all__ = ["render_pdf"]


#: Tables whose last column is free text (given 30 % of the width).
_WIDE_LAST = ("identified_cases", "ours_vs_printed", "identified_springs")


def _esc(s: str) -> str:
    from xml.sax.saxutils import escape

    return escape(str(s))


def _require_reportlab() -> None:
    """Raise :class:`FeatureUnavailableError` when reportlab cannot be imported."""
    try:
        from reportlab import platypus  # noqa: F401
        from reportlab.lib import colors, pagesizes, styles, units, utils  # noqa: F401
    except ImportError:
        raise FeatureUnavailableError(
            "PDF output needs reportlab, which is not installed; run 'pip install reportlab' "
            "(report.html was still written)"
        ) from None


@dataclass(frozen=True)
class _Layout:
    """Paragraph styles and the usable page size (points)."""

    styles: Any
    small: Any
    cell: Any
    head: Any
    width: float
    max_height: float


def _layout(page: tuple[float, float]) -> _Layout:
    from reportlab.lib.styles import getSampleStyleSheet
    from reportlab.lib.units import mm

    ss = getSampleStyleSheet()
    small = ss["BodyText"].clone("small", fontSize=7.5, leading=9)
    cellst = ss["BodyText"].clone("cell", fontSize=6.5, leading=7.5)
    head = ss["BodyText"].clone("head", fontSize=6.5, leading=7.5, fontName="Helvetica-Bold")
    return _Layout(ss, small, cellst, head, page[0] - 24 * mm, page[1] - 45 * mm)


def _front(report: Report, lay: _Layout) -> list[Any]:
    """Title, source line, the notes and the warnings."""
    from reportlab.platypus import Paragraph

    ss, small = lay.styles, lay.small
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
    return story


def _column_widths(name: str, n_cols: int, width: float) -> list[float]:
    """Column widths (points): a wider first column, a wide last one for free-text tables."""
    from reportlab.lib.units import mm

    n = max(n_cols, 1)
    first = float(min(0.16 * width, 60 * mm)) if n > 1 else float(width)
    widths: list[float] = (
        [first] + [(width - first) / (n - 1)] * (n - 1) if n > 1 else [float(width)]
    )
    if name in _WIDE_LAST:
        last = 0.3 * width
        rest = (width - first - last) / max(n - 2, 1)
        widths = [first] + [rest] * (n - 2) + [last] if n > 2 else widths
    return widths


def _table(t: ReportTable, lay: _Layout) -> list[Any]:
    """One table with its title, caption and the space after it."""
    from reportlab.lib import colors
    from reportlab.lib.units import mm
    from reportlab.platypus import KeepTogether, Paragraph, Spacer, Table, TableStyle

    from dockfit.report import format_cell

    cols = [str(c) for c in t.frame.columns]
    data = [[Paragraph(_esc(c), lay.head) for c in cols]]
    for row in t.frame.itertuples(index=False):
        data.append([Paragraph(_esc(format_cell(v)), lay.cell) for v in row])
    tbl = Table(data, colWidths=_column_widths(t.name, len(cols), lay.width), repeatRows=1)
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
    out: list[Any] = [KeepTogether([Paragraph(_esc(t.title), lay.styles["Heading3"]), tbl])]
    if t.caption:
        out.append(Paragraph(_esc(t.caption), lay.small))
    out.append(Spacer(1, 4 * mm))
    return out


def _figure(f: ReportFigure, lay: _Layout) -> Any:
    """One figure, scaled into the page, with its title and caption kept together."""
    from reportlab.lib.units import mm
    from reportlab.lib.utils import ImageReader
    from reportlab.platypus import Image, KeepTogether, Paragraph

    ir = ImageReader(io.BytesIO(f.png))
    iw, ih = ir.getSize()
    scale = min(lay.width / iw, lay.max_height / ih, 1.0 * mm * 0.35)
    img = Image(io.BytesIO(f.png), width=iw * scale, height=ih * scale)
    parts = [Paragraph(_esc(f.title), lay.styles["Heading3"]), img]
    if f.caption:
        parts.append(Paragraph(_esc(f.caption), lay.small))
    return KeepTogether(parts)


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
    _require_reportlab()
    from reportlab.lib.pagesizes import A4, landscape
    from reportlab.lib.units import mm
    from reportlab.platypus import PageBreak, Paragraph, SimpleDocTemplate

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
        invariant=1,  # no creation date or random id in the file: the same report, the same bytes
    )
    lay = _layout(page)
    story = _front(report, lay)
    for t in report.tables:
        story += _table(t, lay)
    story += [PageBreak(), Paragraph("Figures", lay.styles["Heading2"])]
    story += [_figure(f, lay) for f in report.figures]
    doc.build(story)
    return buf.getvalue()
