"""``dockfit identify CAMPAIGN``: fit the model parameters a campaign determines."""

from __future__ import annotations

import argparse
import math
from typing import Any

from dockfit.pipeline import CommandOutput

__all__ = ["format_summary", "run"]


def _mm(v: Any) -> str:
    return "unknown" if v is None or not math.isfinite(v) else f"{1e3 * v:.3g} mm"


def format_summary(data: dict[str, Any]) -> str:
    """Human-readable summary of an ``identify`` result.

    Parameters
    ----------
    data : dict
        :meth:`dockfit.identify.IdentifyResult.summary` output.

    Returns
    -------
    str
        Text for the terminal.
    """
    lines = []
    for s in data["springs"]:
        pse = f" ± {_mm(s['p_stderr'])}" if s.get("p_stderr") is not None else ""
        b = s.get("b")
        bse = s.get("b_stderr")
        btxt = "unknown" if b is None else f"{b:.3g}" + (f" ± {bse:.2g}" if bse is not None else "")
        out = f"; outliers {', '.join(s['outliers'])}" if s["outliers"] else ""
        lines.append(
            f"spring k_cp = {s['k_cp']:g} N/m ({', '.join(s['cases'])}): p = {_mm(s['p'])}{pse}, "
            f"b = {btxt} N s/m{out}"
        )
    dd = data.get("d_dc")
    dse = data.get("d_dc_stderr")
    lines.append(f"d_dc = {_mm(dd)}" + (f" ± {_mm(dse)}" if dse is not None else ""))
    cv = data.get("cv")
    if cv:
        lines.append(
            "leave-one-out mean |error| (%): model      theory  sim  identified  (paper printed)"
        )
        for q, e in cv["errors"].items():

            def f(m: str, e: dict[str, Any] = e) -> str:
                v = e[m]["mean_abs_pct"]
                return "   -  " if v is None else f"{v:6.2f}"

            lines.append(
                f"  {q:8s}                         {f('theory')} {f('sim')} {f('identified')}"
                f"      ({e['paper_printed_mean_pct']:.1f})"
            )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit identify``.

    Parameters
    ----------
    args : argparse.Namespace
        ``campaign``, ``free_k_cp``.

    Returns
    -------
    CommandOutput
        The spec's JSON (``springs, cases, d_dc, d_dc_stderr, warnings``, plus ``cv``).
    """
    from dockfit.campaign import load_campaign
    from dockfit.identify import identify_campaign

    camp = load_campaign(
        args.campaign,
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
    )
    res = identify_campaign(camp, free_k_cp=bool(getattr(args, "free_k_cp", False)))
    data = res.summary()
    return CommandOutput(data=data, text=format_summary(data), warnings=list(res.warnings))
