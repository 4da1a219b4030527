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


#: Cell padding, left and right, points.
_PAD = 2.5
#: Widest a free-text column gets before its text wraps (at spaces only), points.
_TEXT_MAX = 200.0
#: Widest a header gets before it wraps (at spaces only), points.
_HEAD_MAX = 60.0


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
    # splitLongWords=0: a cell wraps between words only, never inside a number or a word
    cellst = ss["BodyText"].clone("cell", fontSize=6.5, leading=7.5, splitLongWords=0)
    head = ss["BodyText"].clone(
        "head", fontSize=6.5, leading=7.5, fontName="Helvetica-Bold", splitLongWords=0
    )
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


def _text_width(text: str, style: Any) -> tuple[float, float]:
    """Width of ``text`` in ``style``'s font: (whole, on one line; its longest word), points."""
    from reportlab.pdfbase.pdfmetrics import stringWidth

    font, size = style.fontName, style.fontSize
    words = text.split() or [""]
    return stringWidth(text, font, size), max(stringWidth(w, font, size) for w in words)


def _natural_widths(cells: list[list[str]], lay: _Layout) -> tuple[list[float], list[float]]:
    """Per column: the least width (its longest word, header included) and the natural one.

    Numbers hold no spaces, so a column is never narrower than its widest number: a number is
    never broken. Headers may wrap between words (natural width capped at :data:`_HEAD_MAX`),
    free text too (capped at :data:`_TEXT_MAX`).
    """
    n = len(cells[0])
    least, natural = [0.0] * n, [0.0] * n
    for r, row in enumerate(cells):
        style = lay.head if r == 0 else lay.cell
        for j, text in enumerate(row):
            whole, word = _text_width(text, style)
            least[j] = max(least[j], word + 2 * _PAD)
            cap = _HEAD_MAX if r == 0 else _TEXT_MAX
            natural[j] = max(natural[j], min(whole, cap) + 2 * _PAD)
    return least, [max(a, b) for a, b in zip(least, natural, strict=True)]


def _fit(least: list[float], natural: list[float], width: float) -> list[float] | None:
    """Column widths that fit ``width``, each between its least and natural width; or None."""
    lo, hi = sum(least), sum(natural)
    if lo > width:
        return None
    if hi <= width:
        return natural
    f = (width - lo) / (hi - lo)
    return [a + f * (b - a) for a, b in zip(least, natural, strict=True)]


def _transposed(cells: list[list[str]]) -> list[list[str]]:
    """One row per quantity (the column headers, with their units), one column per row."""
    return [list(col) for col in zip(*cells, strict=True)]


def _chunks(
    cells: list[list[str]], lay: _Layout
) -> tuple[list[tuple[list[list[str]], list[float]]], bool]:
    """The table as blocks that fit the page: whole, else transposed, else split by columns.

    A table wider than the page is transposed when it has fewer rows than columns (one row
    per quantity, as the identified springs: 3 springs by 18 quantities); what is still too
    wide is split into blocks of columns, each repeating the first (label) column.
    """
    least, natural = _natural_widths(cells, lay)
    widths = _fit(least, natural, lay.width)
    if widths is not None:
        return [(cells, widths)], False
    transposed = len(cells) < len(cells[0])
    if transposed:
        cells = _transposed(cells)
        least, natural = _natural_widths(cells, lay)
        widths = _fit(least, natural, lay.width)
        if widths is not None:
            return [(cells, widths)], True
    blocks: list[tuple[list[list[str]], list[float]]] = []
    cols: list[int] = []
    for j in range(1, len(cells[0])):
        trial = [0, *cols, j]
        if cols and _fit([least[k] for k in trial], [natural[k] for k in trial], lay.width) is None:
            blocks.append(_block(cells, [0, *cols], least, natural, lay.width))
            cols = []
        cols.append(j)
    blocks.append(_block(cells, [0, *cols], least, natural, lay.width))
    return blocks, transposed


def _block(
    cells: list[list[str]], keep: list[int], least: list[float], natural: list[float], width: float
) -> tuple[list[list[str]], list[float]]:
    """The columns ``keep`` of ``cells`` with their fitted widths (least widths if none fit)."""
    lo, hi = [least[k] for k in keep], [natural[k] for k in keep]
    return [[row[k] for k in keep] for row in cells], _fit(lo, hi, width) or lo


def _table(t: ReportTable, lay: _Layout) -> list[Any]:
    """One table with its title, caption and the space after it, laid out to fit the page."""
    from reportlab.lib import colors
    from reportlab.lib.units import mm
    from reportlab.platypus import KeepTogether, Paragraph, Spacer, Table, TableStyle

    from dockfit.report import format_cell

    cells = [[str(c) for c in t.frame.columns]]
    cells += [[format_cell(v) for v in row] for row in t.frame.itertuples(index=False)]
    out: list[Any] = []
    blocks, transposed = _chunks(cells, lay)
    for i, (block, widths) in enumerate(blocks):
        data = [
            [
                Paragraph(_esc(c), lay.head if r == 0 or (transposed and j == 0) else lay.cell)
                for j, c in enumerate(row)
            ]
            for r, row in enumerate(block)
        ]
        tbl = Table(data, colWidths=widths, repeatRows=1, hAlign="LEFT")
        tbl.setStyle(
            TableStyle(
                [
                    ("LINEABOVE", (0, 0), (-1, 0), 0.8, colors.black),
                    ("LINEBELOW", (0, 0), (-1, 0), 0.5, colors.black),
                    ("LINEBELOW", (0, -1), (-1, -1), 0.8, colors.black),
                    ("VALIGN", (0, 0), (-1, -1), "TOP"),
                    ("TOPPADDING", (0, 0), (-1, -1), 1),
                    ("BOTTOMPADDING", (0, 0), (-1, -1), 1),
                    ("LEFTPADDING", (0, 0), (-1, -1), _PAD),
                    ("RIGHTPADDING", (0, 0), (-1, -1), _PAD),
                ]
            )
        )
        title = t.title + (f" ({i + 1} of {len(blocks)})" if len(blocks) > 1 else "")
        out.append(KeepTogether([Paragraph(_esc(title), lay.styles["Heading3"]), tbl]))
    if t.caption:
        out.append(Paragraph(_esc(t.caption), lay.small))
    out.append(Spacer(1, 4 * mm))
    return out


def _figure(f: ReportFigure, lay: _Layout, heading: str | None = None) -> Any:
    """One figure, scaled into the page, with its title and caption (and a section heading
    before it, when given) kept together."""
    from reportlab.lib.units import mm
    from reportlab.lib.utils import ImageReader
    from reportlab.platypus import Image, KeepTogether, Paragraph

    ir = ImageReader(io.BytesIO(f.png))
    iw, ih = ir.getSize()
    scale = min(lay.width / iw, lay.max_height / ih, 1.0 * mm * 0.35)
    img = Image(io.BytesIO(f.png), width=iw * scale, height=ih * scale)
    parts = [Paragraph(_esc(f.title), lay.styles["Heading3"]), img]
    if heading:
        parts.insert(0, Paragraph(_esc(heading), lay.styles["Heading2"]))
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
    from reportlab.platypus import PageBreak, SimpleDocTemplate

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
    story.append(PageBreak())
    story += [_figure(f, lay, "Figures" if i == 0 else None) for i, f in enumerate(report.figures)]
    doc.build(story)
    return buf.getvalue()
