"""The report's types: :class:`Report`, its tables (:class:`ReportTable`) and figures.

Plain data: the steps in :mod:`dockfit.report.tables`, :mod:`~dockfit.report.figures`,
:mod:`~dockfit.report.notes` and :mod:`~dockfit.report.summary` fill them,
:func:`dockfit.report.builder.build_report` assembles them and
:func:`dockfit.report.writer.write_report` writes them.
"""

from __future__ import annotations

import html as _html
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["Report", "ReportFigure", "ReportTable"]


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
        The values (units in the column names), rounded to 12 significant digits on
        construction so that floating point's last bits never flip a printed digit.
    caption : str
        Explanation under the table.
    """

    name: str
    title: str
    frame: pd.DataFrame
    caption: str = ""

    def __post_init__(self) -> None:
        from dockfit.report.rounding import stable_frame

        self.frame = stable_frame(self.frame)

    def to_pandas(self) -> pd.DataFrame:
        """The table's values as a new DataFrame (a copy; units in the column names).

        Returns
        -------
        pandas.DataFrame
            A copy of :attr:`frame`.
        """
        return self.frame.copy()

    def _repr_html_(self) -> str:
        head = f"<h4>{_html.escape(self.title)}</h4>"
        cap = f"<p>{_html.escape(self.caption)}</p>" if self.caption else ""
        return head + str(self.frame.to_html(index=False, na_rep="")) + cap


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

    def to_dict(self) -> dict[str, Any]:
        """The report's ``summary.json``: :attr:`summary` and the warnings.

        Returns
        -------
        dict
            JSON-able (``source, d_dc, ..., tables, figures, warnings``).
        """
        from dockfit.report.rounding import stable

        out: dict[str, Any] = stable({**self.summary, "warnings": self.warnings})
        return out

    def to_pandas(self) -> dict[str, pd.DataFrame]:
        """Every table as a DataFrame (copies), by table name, in report order.

        Returns
        -------
        dict
            Table name -> DataFrame.
        """
        return {t.name: t.to_pandas() for t in self.tables}

    def _repr_html_(self) -> str:
        notes = "".join(f"<p>{_html.escape(n)}</p>" for n in self.notes)
        warns = "".join(f"<li>{_html.escape(w)}</li>" for w in self.warnings)
        names = ", ".join(_html.escape(t.name) for t in self.tables)
        figs = ", ".join(_html.escape(f.name) for f in self.figures)
        return (
            f"<h3>{_html.escape(self.title)}</h3>{notes}"
            + (f"<p>Warnings:</p><ul>{warns}</ul>" if warns else "")
            + f"<p>Tables: {names}</p><p>Figures: {figs or 'none'}</p>"
        )
