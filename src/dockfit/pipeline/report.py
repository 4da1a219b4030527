"""``dockfit report CAMPAIGN --out DIR``: the campaign report (HTML, PDF, tables)."""

from __future__ import annotations

import argparse

from dockfit.pipeline import CommandOutput

__all__ = ["run"]


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit report``.

    Parameters
    ----------
    args : argparse.Namespace
        ``campaign``, ``out``, ``no_pdf``.

    Returns
    -------
    CommandOutput
        ``out``, ``files`` (written), ``summary`` (cross-validated errors, d_dc) and
        ``warnings``.
    """
    import os

    os.environ.setdefault("MPLBACKEND", "Agg")
    from dockfit.pipeline.manifest import load_campaign
    from dockfit.report.builder import build_report
    from dockfit.report.writer import write_report

    camp = load_campaign(
        args.campaign,
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
    )
    rep = build_report(camp)
    files = write_report(rep, args.out, pdf=not getattr(args, "no_pdf", False))
    data = {
        "out": str(args.out),
        "files": [str(f) for f in files],
        "summary": rep.summary,
        "warnings": rep.warnings,
    }
    text = f"wrote {len(files)} files to {args.out} (report.html" + (
        ", report.pdf)" if any(f.name == "report.pdf" for f in files) else ")"
    )
    text += "\n" + "\n".join(rep.notes[i] for i in (0, 2, 3) if i < len(rep.notes))
    return CommandOutput(data=data, text=text, warnings=list(rep.warnings))
