"""Figures of dockfit (matplotlib is imported only inside the plotting functions).

:func:`plot_result` is the one place every result's ``plot(kind=...)`` forwards to: the
table :data:`PLOTS` names, per result type and figure kind, the function that draws it (as
``"module:function"``, imported when called).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["PLOTS", "plot_kinds", "plot_result"]

#: Result type name -> figure kind -> (plotting function, name of its axes argument).
#: The first kind of each type is its default.
PLOTS: dict[str, dict[str, tuple[str, str]]] = {
    "RunAnalysis": {
        "pose": ("dockfit.plotting.run:plot_pose", "ax"),
        "force": ("dockfit.plotting.run:plot_force", "ax"),
        "cross_axis": ("dockfit.plotting.run:plot_cross_axis", "ax"),
        "force_deflection": ("dockfit.plotting.run:plot_run_force_deflection", "ax"),
    },
    "IdentifyResult": {
        "stiffness": ("dockfit.plotting.campaign:plot_identified_stiffness", "ax"),
        "round_trip": ("dockfit.plotting.campaign:plot_round_trip", "axes"),
        "cv": ("dockfit.plotting.campaign:plot_identify_cv", "axes"),
    },
    "SimResult": {"forces": ("dockfit.plotting.sim:plot_forces", "ax")},
    "MonteCarloResult": {
        "auto": ("dockfit.plotting.montecarlo:plot_montecarlo", "ax"),
        "p_docked": ("dockfit.plotting.montecarlo:plot_p_docked", "ax"),
        "t_tot": ("dockfit.plotting.montecarlo:plot_t_tot", "ax"),
    },
}


def plot_kinds(type_name: str) -> tuple[str, ...]:
    """Return the figure kinds of a result type, the default first.

    Parameters
    ----------
    type_name : str
        The result's class name (``"RunAnalysis"``, ...).

    Returns
    -------
    tuple of str
        The kinds (empty for a type without figures).
    """
    return tuple(PLOTS.get(type_name, {}))


def plot_result(result: Any, kind: str | None = None, ax: Any = None, **kwargs: Any) -> Figure:
    """Draw one figure of a result.

    Parameters
    ----------
    result : object
        A dockfit result (RunAnalysis, IdentifyResult, SimResult, MonteCarloResult).
    kind : str, optional
        The figure (default: the type's first kind).
    ax : matplotlib Axes or sequence of Axes, optional
        Where to draw; a new figure when omitted.
    **kwargs
        Passed to the plotting function.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn into.

    Raises
    ------
    ValueError
        For a kind the type does not draw.
    """
    import importlib

    name = type(result).__name__
    kinds = PLOTS.get(name, {})
    if not kinds:
        raise ValueError(f"{name} has no figures")
    chosen = next(iter(kinds)) if kind is None else kind
    if chosen not in kinds:
        raise ValueError(
            f"unknown plot kind {chosen!r} of {name}; choose one of {', '.join(kinds)}"
        )
    target, ax_name = kinds[chosen]
    module, func = target.split(":")
    fn = getattr(importlib.import_module(module), func)
    fig: Figure = fn(result, **{ax_name: ax}, **kwargs)
    return fig
