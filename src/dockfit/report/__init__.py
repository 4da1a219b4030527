"""Campaign reports: HTML, PDF, and every table as CSV and LaTeX.

:func:`build_report` computes a :class:`Report`; :func:`write_report` writes it into a
folder atomically. (The per-run page of ``dockfit analyze --out`` is
:mod:`dockfit.report.run_page`.)
"""

from __future__ import annotations

from typing import Any

__all__ = ["Report", "ReportFigure", "ReportTable", "build_report", "format_cell", "write_report"]


def format_cell(v: Any) -> str:
    """Format a table cell for display: 4 significant digits, empty for unknown.

    Parameters
    ----------
    v : object
        The value.

    Returns
    -------
    str
        Display text (not escaped).
    """
    import math

    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)) or hasattr(v, "__float__"):
        try:
            f = float(v)
        except (TypeError, ValueError):
            return str(v)
        if not math.isfinite(f):
            return ""
        if f == int(f) and abs(f) < 1e6:
            return str(int(f))
        return f"{f:.4g}"
    return str(v)


def __getattr__(name: str) -> Any:
    if name in {"Report", "ReportFigure", "ReportTable", "build_report", "write_report"}:
        from dockfit.report import builder

        return getattr(builder, name)
    raise AttributeError(f"module 'dockfit.report' has no attribute {name!r}")
