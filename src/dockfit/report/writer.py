"""Write a :class:`~dockfit.report.model.Report` into a folder, atomically.

The folder holds ``report.html``, ``report.pdf``, ``summary.json``, every table as
``<name>.csv`` and ``<name>.tex`` and every figure as ``figures/<name>.png``. It is built
in a temporary folder beside the target, which then takes the target's place in one step
(:func:`dockfit._atomic.atomic_folder`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from dockfit.errors import FeatureUnavailableError, OutputError

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.report.model import Report

__all__ = ["write_report"]

_REPORT_FILES = frozenset({"report.html", "report.pdf", "summary.json"})


def _foreign_entries(folder: Path) -> list[str]:
    """Entries of an existing output folder that a dockfit report would not have written."""
    out: list[str] = []
    for e in sorted(folder.iterdir()):
        if e.name == "figures" and e.is_dir() and not e.is_symlink():
            out += [
                f"figures/{x.name}" for x in e.iterdir() if not (x.is_file() and x.suffix == ".png")
            ]
        elif (
            e.is_file()
            and not e.is_symlink()
            and (e.suffix in (".csv", ".tex") or e.name in _REPORT_FILES)
        ):
            continue
        else:
            out.append(e.name)
    return out


def _refuse_foreign(out: Path) -> None:
    """Refuse an existing output folder that holds files a report would not have written."""
    if out.is_dir() and not out.is_symlink():
        foreign = _foreign_entries(out)
        if foreign:
            raise OutputError(
                f"output folder {str(out)!r} holds files that are not part of a dockfit report "
                f"({', '.join(foreign[:3])}); choose an empty or new folder, or a previous report's"
            )


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    from dockfit._atomic import exchange_paths

    return exchange_paths(a, b)


def _write_tables(report: Report, tmp: Path) -> list[str]:
    """Every table as CSV (6 significant digits) and LaTeX."""
    from dockfit._atomic import atomic_write_text
    from dockfit.report.latex import table_to_latex

    names: list[str] = []
    for t in report.tables:
        atomic_write_text(tmp / f"{t.name}.csv", t.frame.to_csv(index=False, float_format="%.6g"))
        atomic_write_text(tmp / f"{t.name}.tex", table_to_latex(t))
        names += [f"{t.name}.csv", f"{t.name}.tex"]
    return names


def _write_figures(report: Report, tmp: Path) -> list[str]:
    """Every figure as ``figures/<name>.png`` (the folder exists even without figures)."""
    from dockfit._atomic import atomic_write_bytes

    (tmp / "figures").mkdir()
    names: list[str] = []
    for f in report.figures:
        atomic_write_bytes(tmp / "figures" / f"{f.name}.png", f.png)
        names.append(f"figures/{f.name}.png")
    return names


def _write_pdf(report: Report, tmp: Path) -> list[str]:
    """``report.pdf``; without reportlab none, and a warning appended to ``report.warnings``."""
    from dockfit._atomic import atomic_write_bytes

    try:
        from dockfit.report.pdf import render_pdf

        atomic_write_bytes(tmp / "report.pdf", render_pdf(report))
    except FeatureUnavailableError as exc:
        report.warnings.append(exc.message)
        return []
    return ["report.pdf"]


def _write_summary_and_html(report: Report, tmp: Path) -> list[str]:
    """``summary.json`` (the key figures and every warning, the PDF's included) and the HTML."""
    from dockfit._atomic import atomic_write_text
    from dockfit._jsonutil import dumps
    from dockfit.report.html import render_html

    atomic_write_text(tmp / "summary.json", dumps(report.to_dict()) + "\n")
    atomic_write_text(tmp / "report.html", render_html(report))
    return ["summary.json", "report.html"]


def write_report(
    report: Report, out_dir: str | os.PathLike[str], *, pdf: bool = True
) -> list[Path]:
    """Write the report folder atomically: HTML, PDF, tables as CSV and LaTeX, figures as PNG.

    The whole report is built in a temporary folder beside ``out_dir``, which then takes the
    place of ``out_dir`` in one step: a rename when ``out_dir`` does not exist, an atomic
    exchange (``renameat2``) with the previous report otherwise. An interrupted run
    therefore leaves the old report or the new one (or none), never a mixture or a partial
    file. An existing ``out_dir`` may only hold a previous report (no other files: they
    would be lost).

    Parameters
    ----------
    report : Report
        What to write.
    out_dir : path-like
        The output folder (created if needed).
    pdf : bool, optional
        Write ``report.pdf`` (default True). Without reportlab the PDF is skipped with a
        warning appended to ``report.warnings`` (the HTML is still written).

    Returns
    -------
    list of Path
        The files written (final paths).

    Raises
    ------
    OutputError
        When ``out_dir`` is a file, or a folder holding files that are not a report's.
    """
    from dockfit._atomic import atomic_folder

    out = Path(out_dir)
    _refuse_foreign(out)
    # late lookup of _exchange: the crash tests patch it to count the swap as a step
    with atomic_folder(out, exchange=_exchange) as tmp:
        names = _write_tables(report, tmp) + _write_figures(report, tmp)
        if pdf:
            names += _write_pdf(report, tmp)
        names += _write_summary_and_html(report, tmp)
    return [out / n for n in names]
