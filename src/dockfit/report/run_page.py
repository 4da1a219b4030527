"""The per-run HTML page of ``dockfit analyze --out DIR``.

Self-contained (figures inline as base64 PNG), rendered by jinja2 with autoescaping on,
so no topic name, frame id or metadata string from the recording can inject markup. The
file name is chosen by the caller from the run file's (sanitised) stem.
"""

from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from dockfit.analysis.result import RunAnalysis

__all__ = ["render_run_page", "write_run_page"]

_TEMPLATE = "run.html.j2"


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _figures(res: RunAnalysis) -> dict[str, str]:
    """The page's figures as base64 PNG (the force-deflection one when the run has it)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    makers: list[tuple[str, str]] = [("pose", "pose"), ("cross", "cross_axis"), ("force", "force")]
    if res.force_deflection is not None:
        makers.append(("force_deflection", "force_deflection"))
    out = {}
    for key, kind in makers:
        _, ax = plt.subplots(figsize=(8, 4.2))
        fig = res.plot(kind, ax=ax)
        try:
            out[key] = _png(fig)
        finally:
            plt.close(fig)
    return out


#: SI unit of each theory key shown on the page (eqs. 1-24; ``1`` for ratios).
THEORY_UNITS: dict[str, str] = {
    "t_imp": "s", "u_rel_f": "m/s", "restitution": "1", "t_en": "s", "t_ex": "s",
    "t_tot": "s", "k_c": "N/m", "b_c": "N·s/m", "k_i": "N/m", "b_i": "N·s/m", "k": "N/m",
    "b": "N·s/m", "zeta": "1", "omega_0": "rad/s", "omega_d": "rad/s", "mu": "kg",
    "u_rel_0_used": "m/s", "p_eq13": "m", "A": "m", "mu_c_ef": "kg",
}  # fmt: skip


def render_run_page(res: RunAnalysis, *, run_label: str = "") -> str:
    """Render the HTML page of one analysed run.

    Parameters
    ----------
    res : RunAnalysis
        The analysis.
    run_label : str, optional
        Name of the run shown in the title (escaped).

    Returns
    -------
    str
        The HTML document.
    """
    from dockfit.report import template

    rec = res.recording
    topics = []
    if rec is not None:
        for role, s in (("Chaser", rec.chaser), ("Target", rec.target), ("F/T", rec.wrench)):
            topics.append((role, s.topic, s.frame_id, len(s)))
    from dockfit.params import PARAM_UNITS

    params = [
        (k, v, PARAM_UNITS.get(k, "")) for k, v in res.params.to_dict().items() if v is not None
    ]
    theo = [
        (k, v, THEORY_UNITS.get(k, ""))
        for k, v in res.theory.to_dict().items()
        if k != "missing" and isinstance(v, (int, float)) and not isinstance(v, bool)
    ]
    contact_start_s, contact_end_s = res.contact_s
    fd = res.force_deflection
    return template(_TEMPLATE).render(
        run_label=run_label,
        rows=res.table_rows(),
        verdict=res.verdict(),
        docked=res.measured.docked,
        warnings=res.warnings,
        figures=_figures(res),
        topics=topics,
        params=params,
        theory=theo,
        theory_missing=None if res.theory.missing is None else list(res.theory.missing),
        fit_report=res.fit_report(),
        impact_start_ns=res.measured.impact_start_ns,
        impact_end_ns=res.measured.impact_end_ns,
        contact_start_s=contact_start_s,
        contact_end_s=contact_end_s,
        clock_offset_ns=res.clock_offset_ns,
        force_deflection=None if fd is None else fd.summary(),
        force_deflection_error=res.force_deflection_error,
        table_accel=None if res.table_accel is None else res.table_accel.sentence(),
        table_accel_significant=res.table_accel is not None and res.table_accel.significant,
        momentum=None if res.momentum is None else res.momentum.sentence(),
        momentum_fails=res.momentum is not None and not res.momentum.consistent,
    )


def write_run_page(
    res: RunAnalysis, out_dir: str | Path, *, stem: str, run_label: str = ""
) -> Path:
    """Write ``out_dir/<stem>.html`` atomically.

    Parameters
    ----------
    res : RunAnalysis
        The analysis.
    out_dir : str or Path
        Output folder (created if needed).
    stem : str
        File stem, already sanitised by the caller (from the run path, not file content).
    run_label : str, optional
        Title label (escaped in the page).

    Returns
    -------
    Path
        The written page.
    """
    from dockfit._atomic import atomic_write_text, ensure_dir

    folder = ensure_dir(out_dir)
    html = render_run_page(res, run_label=run_label)
    return atomic_write_text(folder / f"{stem}.html", html)
