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
    return template(_TEMPLATE).render(
        mode=res.mode,
        samples=res.samples,
        seed=res.seed,
        accuracy=f"{ALPHA:g}",
        uncertain=res.uncertain,
        varied=bool(res.grid_names),
        figure=png,
        target=res.target,
        n_met=len(met),
        columns=columns,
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
