"""Figure of one simulation: contact force and controller force (the paper's Fig. 7)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from dockfit.sim.result import SimResult

__all__ = ["plot_forces"]


def plot_forces(
    result: SimResult,
    ax: Any = None,
    *,
    title: str | None = None,
) -> Figure:
    """Plot the contact force ``F_i`` and the controller force ``F_c`` against time.

    Parameters
    ----------
    result : SimResult
        A simulation with dense histories.
    ax : matplotlib Axes, or a sequence of two Axes, optional
        One Axes: both forces on it; two: ``F_i`` on the first, ``F_c`` on the second
        (as Fig. 7). Omitted: a new figure with two stacked panels.
    title : str, optional
        Title (default: mode, closing speed, tip mass and ``t_imp``); the figure's title
        for a new figure, the first axes' title otherwise.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on (the given axes' figure, or the new one; its ``axes`` are
        the panels).
    """
    import matplotlib.pyplot as plt

    t = np.asarray(result.t)
    if ax is None:
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7.0, 5.0), constrained_layout=True)
    elif isinstance(ax, (list, tuple, np.ndarray)):
        axes = np.asarray(ax, dtype=object)
        fig = axes[0].figure
    else:
        axes = np.array([ax, ax], dtype=object)
        fig = ax.figure
    a_i, a_c = axes[0], axes[1]
    a_i.plot(t, result.F_i, color="C0", label="contact force $F_i$")
    a_c.plot(t, result.F_c, color="C1", label="controller force $F_c$")
    for a in {id(a_i): a_i, id(a_c): a_c}.values():
        for t0, t1 in np.asarray(result.contact_intervals).reshape(-1, 2):
            a.axvspan(t0, t1, color="0.9", zorder=0)
        a.set_ylabel("force (N)")
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right")
    a_c.set_xlabel("time since first contact (s)")
    if title is None:
        title = (
            f"{result.mode}: u0 = {result.u0 * 1e3:.1f} mm/s, m_pt = {result.m_pt:g} kg, "
            f"t_imp = {result.t_imp:.3f} s"
        )
    if ax is None:
        fig.suptitle(title)
    else:  # the caller's figure may hold other panels: title the first axes only
        a_i.set_title(title, fontsize="medium")
    return fig
