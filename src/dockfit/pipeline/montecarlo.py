"""``dockfit montecarlo``: P(docked) under uncertainty (``--dist``, ``--identified``, ``--vary``)."""

from __future__ import annotations

import argparse
from typing import Any

from dockfit.pipeline import CommandOutput, params_from_args

__all__ = ["run"]


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit montecarlo``.

    Parameters
    ----------
    args : argparse.Namespace
        Parameter flags, ``u0``, ``mode``, ``k_f/b_f/m_f``, ``dist``, ``identified``,
        ``samples``, ``seed``, ``vary``, ``target``, ``csv``, ``out``, ``samples_out``,
        ``workers``, ``scheduler``.

    Returns
    -------
    CommandOutput
        The spec's JSON (``samples, seed, p_docked, p_docked_lo, p_docked_hi, t_tot_q05,
        t_tot_q50, t_tot_q95``, or ``rows`` and ``target_met`` with a grid) and a summary.
    """
    import os

    from dockfit._atomic import atomic_write_text, protect_inputs
    from dockfit.pipeline.sweep import parse_vary
    from dockfit.probability import montecarlo

    protect_inputs(getattr(args, "identified", None))
    params = params_from_args(args)
    if getattr(args, "identified", None):
        params = _identified_over_file(params, args)
    axes = parse_vary(list(getattr(args, "vary", []) or []))
    res = montecarlo(
        params,
        list(getattr(args, "dist", []) or []),
        samples=args.samples,
        seed=args.seed,
        mode=getattr(args, "mode", None),
        u0=getattr(args, "u0", None),
        grid=axes or None,
        target=getattr(args, "target", None),
        identified=getattr(args, "identified", None),
        k_f=getattr(args, "k_f", None),
        b_f=getattr(args, "b_f", None),
        m_f=getattr(args, "m_f", None),
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
        samples_out=getattr(args, "samples_out", None),
    )
    lines = [res.fit_report()]
    csv_path = getattr(args, "csv", None)
    if csv_path:
        atomic_write_text(csv_path, res.to_pandas().to_csv(index=False, float_format="%.10g"))
        lines.append(f"  table written to {csv_path}")
    out = getattr(args, "out", None)
    if out:
        os.environ.setdefault("MPLBACKEND", "Agg")
        from dockfit.report.montecarlo_page import write_montecarlo_page

        page = write_montecarlo_page(res, out)
        lines.append(f"  page written to {page}")
    if getattr(args, "samples_out", None):
        lines.append(f"  every draw written to {args.samples_out}")
    return CommandOutput(data=res.to_dict(), text="\n".join(lines), warnings=list(res.warnings))


#: The keys ``identify`` determines for a spring (what ``--identified`` provides).
IDENTIFIED_KEYS: tuple[str, ...] = ("p", "p_eq13", "b_c", "f_cp", "d_dc")


def _identified_over_file(params: Any, args: argparse.Namespace) -> Any:
    """One precedence for every command: the identified spring over ``--params``, flags over both.

    ``simulate`` / ``design --identified`` merge the spring's values between the parameter
    file and the flags; so here the keys the identification determines are cleared from
    the file's parameters (a flag keeps its value), and ``montecarlo`` samples them from
    the identified spring (a friction spring's ``b_c`` is its identified 0, not the file's).
    """
    from dataclasses import replace

    flagged = {k for k in IDENTIFIED_KEYS if getattr(args, k, None) is not None}
    return replace(params, **{k: None for k in IDENTIFIED_KEYS if k not in flagged})
