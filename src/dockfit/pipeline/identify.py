"""``dockfit identify CAMPAIGN``: fit the model parameters a campaign determines."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from dockfit.pipeline import CommandOutput

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.identification import IdentifyResult

__all__ = ["format_summary", "run"]


def format_summary(res: IdentifyResult) -> str:
    """Human-readable summary of an identification.

    Parameters
    ----------
    res : IdentifyResult
        The result.

    Returns
    -------
    str
        Text for the terminal.
    """
    lines = []
    for s in res.springs:
        out = f"; outliers {', '.join(s.outliers)}" if s.outliers else ""
        p13 = (
            "eq. 13's p_eq13 unknown (no k_c column and no t_imp)"
            if s.p_eq13 is None
            else f"eq. 13's p_eq13 = {1e3 * s.p_eq13:.3g} mm (from {s.p_eq13_source})"
        )
        loss = (
            s.f_cp.labelled(1.0, "N")
            if s.f_cp is not None and s.f_cp.status != "given"
            else s.b_c.labelled(1.0, "N s/m")
        )
        lines.append(
            f"spring k_cp = {s.k_cp.value:g} N/m ({', '.join(s.cases)}): {s.p.labelled(1e3, 'mm')}, "
            f"{loss}; {p13}{out}"
        )
    if res.loss_model is not None:
        lines.append(f"loss model: {res.loss_model.text()}")
    if res.d_dc_status == "identified" and res.d_dc is not None:
        se = f" ± {1e3 * res.d_dc_stderr:.2g} mm" if res.d_dc_stderr is not None else ""
        lines.append(f"d_dc = {1e3 * res.d_dc:.4g} mm{se}")
    else:
        lines.append("d_dc not identifiable (no case with t_tot)")
    rt = "; ".join(
        f"{q} {r.n_within_2_sigma} of {r.n} within 2 sigma" for q, r in res.round_trip.items()
    )
    lines.append(f"round trip (simulate with the identified parameters): {rt}")
    if res.cv is not None:
        lines.append("leave-one-out mean |error| (%):   theory    sim  identified  (paper printed)")
        for q, per in res.cv.errors.items():
            vals = []
            for m in ("theory", "sim", "identified"):
                v = per[m].mean_abs_pct
                vals.append("     -" if v is None else f"{v:6.2f}")
            from dockfit.identification import PAPER_MEAN_ERRORS

            lines.append(
                f"  {q:8s}                        {'  '.join(vals)}      ({PAPER_MEAN_ERRORS[q]:.1f})"
            )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit identify``.

    Parameters
    ----------
    args : argparse.Namespace
        ``campaign``, ``free_k_cp``, ``loss_model``.

    Returns
    -------
    CommandOutput
        The spec's JSON (``springs, cases, d_dc, d_dc_stderr, warnings``, plus ``cv``).
    """
    from dockfit.identification import identify_campaign
    from dockfit.pipeline.manifest import load_campaign

    camp = load_campaign(
        args.campaign,
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
    )
    res = identify_campaign(
        camp,
        free_k_cp=bool(getattr(args, "free_k_cp", False)),
        loss=str(getattr(args, "loss_model", "auto") or "auto"),
    )
    return CommandOutput(data=res.to_dict(), text=format_summary(res), warnings=list(res.warnings))
