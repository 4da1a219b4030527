"""Campaign reports: HTML, PDF, and every table as CSV and LaTeX.

:func:`build_report` computes a :class:`Report` (its steps: ``predictions``, ``tables``,
``printed``, ``notes``, ``summary``, ``figures``); :func:`write_report` (``writer``) writes it
into a folder atomically. (The per-run page of ``dockfit analyze --out`` is
:mod:`dockfit.report.run_page`.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    import jinja2

__all__ = [
    "Report",
    "ReportFigure",
    "ReportTable",
    "build_report",
    "format_cell",
    "load_printed",
    "template",
    "write_report",
]

#: Names of the package resolved on first use, and the module of each.
_LAZY = {
    "Report": "model",
    "ReportFigure": "model",
    "ReportTable": "model",
    "build_report": "builder",
    "load_printed": "printed",
    "write_report": "writer",
}


def template(name: str) -> jinja2.Template:
    """Load a report template from the package, with autoescaping always on.

    The one place where dockfit makes its jinja2 environment, so that no case label,
    topic name or metadata string can ever inject markup into a page.

    Parameters
    ----------
    name : str
        Template file name in ``dockfit/report/templates``.

    Returns
    -------
    jinja2.Template
        The compiled template (undefined variables are errors).
    """
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("dockfit.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
    )
    return env.get_template(name)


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
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"dockfit.report.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'dockfit.report' has no attribute {name!r}")
