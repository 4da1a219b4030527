"""Docking probability under uncertainty (``dockfit montecarlo``).

:func:`montecarlo` samples uncertain parameters (``--dist`` distributions, or the
identified parameters of a spring with their covariance), simulates every draw with the
vectorised exact solver and returns a :class:`MonteCarloResult`: P(docked) (eq. 2) with
its 95 % Wilson interval and the t_tot quantiles, per point of an optional design grid.

The package is named for what it owns, the docking probability; the entry point is named
as the command, :func:`dockfit.montecarlo` (a package and a function of one name would make
``dockfit.montecarlo`` depend on import order).
"""

from __future__ import annotations

from dockfit.probability.dists import Distribution, parse_dist, parse_dists
from dockfit.probability.engine import montecarlo
from dockfit.probability.identified import IdentifiedDistribution, load_identified
from dockfit.probability.result import MonteCarloResult

__all__ = [
    "Distribution",
    "IdentifiedDistribution",
    "MonteCarloResult",
    "load_identified",
    "montecarlo",
    "parse_dist",
    "parse_dists",
]
