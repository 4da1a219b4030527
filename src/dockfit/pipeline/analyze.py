"""``dockfit analyze RUN``: open a recording, analyse it, summarise, JSON, HTML page.

The JSON path (``--json``) imports only numpy and the loaders; ``--out DIR`` additionally
imports matplotlib and jinja2 to write ``DIR/<run-stem>.html``.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from dockfit.pipeline import CommandOutput, params_from_args

__all__ = ["run", "safe_stem"]


def safe_stem(path: str) -> str:
    """Output file stem derived from OUR argument (the run path), never from file content.

    Parameters
    ----------
    path : str
        The run file given on the command line.

    Returns
    -------
    str
        The file stem with anything outside ``[A-Za-z0-9._-]`` replaced by ``_`` and no
        leading dots (never empty).
    """
    stem = Path(path).stem
    s = re.sub(r"[^A-Za-z0-9._-]", "_", stem).lstrip(".")
    return s[:120] or "run"


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit analyze``.

    Parameters
    ----------
    args : argparse.Namespace
        ``run``, ``params``, parameter flags, ``chaser_topic``, ``target_topic``,
        ``wrench_topic``, ``json``, ``out``.

    Returns
    -------
    CommandOutput
        The spec's analyze JSON object, a terminal summary and the warnings.
    """
    from dockfit.analysis import analyze, format_table
    from dockfit.io import open_recording

    rec = open_recording(
        args.run,
        chaser_topic=getattr(args, "chaser_topic", None),
        target_topic=getattr(args, "target_topic", None),
        wrench_topic=getattr(args, "wrench_topic", None),
    )
    params = params_from_args(args, embedded=rec.params)
    res = analyze(rec, params)
    data = res.to_dict()
    lines = [f"dockfit analyze: {args.run}", "", format_table(res), "", res.verdict()]
    if res.table_accel is not None:
        lines.append(res.table_accel.sentence())
    out_dir = getattr(args, "out", None)
    if out_dir:
        from dockfit.report.run_page import write_run_page

        page = write_run_page(res, out_dir, stem=safe_stem(args.run), run_label=str(args.run))
        data["report_html"] = str(page)
        lines.append(f"report: {page}")
    return CommandOutput(data=data, text="\n".join(lines), warnings=list(res.warnings))
