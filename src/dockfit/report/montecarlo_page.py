"""The HTML page of ``dockfit montecarlo --out DIR``: the figure inline, the table, escaped."""

from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.probability.result import MonteCarloResult

__all__ = ["render_montecarlo_page", "write_montecarlo_page"]

_TEMPLATE = "montecarlo.html.j2"
_MAX_ROWS = 500


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def render_montecarlo_page(res: MonteCarloResult) -> str:
    """Render the page of a Monte Carlo study.

    Parameters
    ----------
    res : MonteCarloResult
        The study.

    Returns
    -------
    str
        A self-contained HTML document (the figure as an inline PNG).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from dockfit.probability.sketch import ALPHA
    from dockfit.report import template

    fig = res.plot()
    try:
        png = _png(fig)
    finally:
        plt.close(fig)
    columns = [*res.grid_names, "p_docked", "p_docked_lo", "p_docked_hi", "t_tot_q05",
               "t_tot_q50", "t_tot_q95", "n_valid", "n_failed"]  # fmt: skip
    met = set(res.target_met or [])
    if res.target is not None:
        columns.append("target_met")
    rows = []
    for i in range(min(res.n_points, _MAX_ROWS)):
        p = res.point(i)
        row = [_fmt(p[c]) for c in columns if c != "target_met"]
        if res.target is not None:
            row.append("yes" if i in met else "no")
        rows.append(row)
    from dockfit.probability.result import labelled

    units = {"p_docked": "1", "p_docked_lo": "1", "p_docked_hi": "1", "t_tot_q05": "s",
             "t_tot_q50": "s", "t_tot_q95": "s", "n_valid": "count", "n_failed": "count"}  # fmt: skip
    headers = [
        f"{c} ({units[c]})" if c in units else (labelled(c) if c != "target_met" else c)
        for c in columns
    ]
    answer = res.design_answer() if res.grid_names else []
    answer_cols = list(answer[0]) if answer else []
    answer_rows = [[_fmt(r[c]) if r[c] is not None else "none docks" for c in answer_cols]
                   for r in answer]  # fmt: skip
    answer_headers = [
        "lower 95 % bound of P(docked) (1)"
        if c == "p_docked_lo"
        else (f"largest {labelled(c.removesuffix('_max'))}" if c.endswith("_max") else labelled(c))
        for c in answer_cols
    ]
    return template(_TEMPLATE).render(
        answer_headers=answer_headers,
        answer_rows=answer_rows,
        answer_target=res.target if res.target is not None else 0.95,
        mode=res.mode,
        samples=res.samples,
        seed=res.seed,
        accuracy=f"{ALPHA:g}",
        uncertain=res.uncertain,
        varied=bool(res.grid_names),
        figure=png,
        target=res.target,
        n_met=len(met),
        columns=headers,
        rows=rows,
        truncated=max(0, res.n_points - _MAX_ROWS),
        warnings=res.warnings,
    )


def write_montecarlo_page(res: MonteCarloResult, out_dir: str | Path) -> Path:
    """Write ``out_dir/montecarlo.html`` atomically.

    Parameters
    ----------
    res : MonteCarloResult
        The study.
    out_dir : str or Path
        Output folder (created if needed).

    Returns
    -------
    Path
        The written page.
    """
    from dockfit._atomic import atomic_write_text, ensure_dir

    folder = ensure_dir(out_dir)
    return atomic_write_text(folder / "montecarlo.html", render_montecarlo_page(res))
