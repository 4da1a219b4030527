"""``dockfit analyze RUN``: open a recording, analyse it, summarise, JSON, HTML page.

The JSON path (``--json``) imports only numpy and the loaders; ``--out DIR`` additionally
imports matplotlib and jinja2 to write ``DIR/<run-stem>.html``.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from dockfit.pipeline import CommandOutput, params_from_args

__all__ = ["BIG_INPUT_BYTES", "run", "safe_stem", "write_impacts_csv"]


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
        ``wrench_topic``, ``impact``, ``json``, ``out``, ``csv``.

    Returns
    -------
    CommandOutput
        The spec's analyze JSON object (one impact's keys at the top level; ``n_impacts``
        and ``impacts`` for a session), a terminal summary and the warnings.
    """
    from dockfit._progress import Progress
    from dockfit.analysis import format_table
    from dockfit.analysis.session import analyze_session, plan_session, select_impacts
    from dockfit.io import open_recording

    impact = getattr(args, "impact", None)
    # one bar for the whole command (on a terminal): reading, the search, the impacts; at
    # once for a long recording, else only after a second of work
    big = _input_bytes(args.run) >= BIG_INPUT_BYTES
    with Progress(
        2, description=f"reading {Path(args.run).name}", delay_s=0.0 if big else 1.0
    ) as bar:
        rec = open_recording(
            args.run,
            chaser_topic=getattr(args, "chaser_topic", None),
            target_topic=getattr(args, "target_topic", None),
            wrench_topic=getattr(args, "wrench_topic", None),
        )
        params = params_from_args(args, embedded=rec.params)
        bar.describe("finding the impacts")
        bar.advance()
        plan = plan_session(rec)
        if plan.n_impacts:
            select_impacts(plan, impact)  # a wrong number fails before any analysis
        n = max(plan.n_impacts, 1)  # a session's impacts are all analysed (all listed)
        bar.total = 2 + n
        bar.describe("analysing the impacts" if n > 1 else "analysing the impact")
        bar.advance()
        session = analyze_session(
            rec, params, impact=impact, plan=plan, progress=lambda done, total: bar.advance()
        )
    data = session.to_dict()
    res = session.top
    lines = [f"dockfit analyze: {args.run}", ""]
    if session.listed:
        lines += [f"{session.plan.n_impacts} impacts found (* the one detailed below):"]
        lines += [*session.lines(), "", f"impact {session.chosen}:"]
    lines += [format_table(res), "", res.verdict()]
    if res.table_accel is not None:
        lines.append(res.table_accel.sentence())
    if res.momentum is not None:
        lines.append(res.momentum.sentence())
    stem = safe_stem(args.run)
    out_dir = getattr(args, "out", None)
    if out_dir:
        from dockfit.report.run_page import write_run_page

        if session.listed:
            from dockfit.report.session_page import write_session_page

            pages = {
                k: write_run_page(
                    r, out_dir, stem=f"{stem}-impact{k}", run_label=f"{args.run} #{k}"
                )
                for k, r in zip(session.numbers, session.runs, strict=True)
            }
            page = write_session_page(
                session, out_dir, stem=stem, run_label=str(args.run), pages=pages
            )
            data["report_html"] = str(page)
            data["impact_pages"] = {str(k): str(v) for k, v in pages.items()}
            lines.append(f"report: {page} (and one page per impact)")
        else:
            page = write_run_page(res, out_dir, stem=stem, run_label=str(args.run))
            data["report_html"] = str(page)
            lines.append(f"report: {page}")
    csv_path = getattr(args, "csv", None)
    if csv_path:
        write_impacts_csv(session, csv_path, stem=stem, params=params)
        lines.append(f"campaign rows: {csv_path}")
    return CommandOutput(data=data, text="\n".join(lines), warnings=list(session.warnings))


#: An input at least this large (bytes) shows its progress bar from the start.
BIG_INPUT_BYTES = 50_000_000


def _input_bytes(path: str) -> int:
    """Size of the input: a file's, or the files' directly in a folder (a bag)."""
    p = Path(path)
    try:
        if p.is_dir():
            return sum(f.stat().st_size for f in p.iterdir() if f.is_file())
        return p.stat().st_size
    except OSError:
        return 0


def write_impacts_csv(session: Any, path: str, *, stem: str, params: Any) -> None:
    """Write the analysed impacts as campaign-CSV rows (``case`` = ``<stem>#<K>``), atomically.

    Parameters
    ----------
    session : SessionAnalysis
        The analysed impacts.
    path : str
        The CSV file.
    stem : str
        The run's stem (the cases' label).
    params : Params
        The parameters of the analysis (the rows' inputs when an analysis has none).
    """
    import csv
    import io

    from dockfit._atomic import atomic_write_text
    from dockfit.campaign import COLUMNS, campaign_row
    from dockfit.warn import collect

    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=list(COLUMNS), extrasaction="ignore", lineterminator="\n")
    wr.writeheader()
    with collect():  # the rows' warnings are the analyses' own, reported already
        for k, r in zip(session.numbers, session.runs, strict=True):
            row = campaign_row(f"{stem}#{k}", r, params)
            wr.writerow({c: _cell(row.get(c)) for c in COLUMNS})
    atomic_write_text(path, buf.getvalue())


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if v != v or v in (float("inf"), float("-inf")) else f"{v:.10g}"
    return str(v)
