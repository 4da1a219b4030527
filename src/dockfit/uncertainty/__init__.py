"""Docking probability under uncertainty (``dockfit montecarlo``).

:func:`montecarlo` samples uncertain parameters (``--dist`` distributions, or the
identified parameters of a spring with their covariance), simulates every draw with the
vectorised exact solver and returns a :class:`MonteCarloResult`: P(docked) (eq. 2) with
its 95 % Wilson interval and the t_tot quantiles, per point of an optional design grid.

The package is named ``uncertainty`` rather than ``montecarlo`` so that the top-level
function :func:`dockfit.montecarlo` never shares a name with a submodule (a module and a
function of one name would make ``dockfit.montecarlo`` depend on import order).
"""

from __future__ import annotations

from dockfit.uncertainty.dists import Distribution, parse_dist, parse_dists
from dockfit.uncertainty.engine import montecarlo
from dockfit.uncertainty.identified import IdentifiedDistribution, load_identified
from dockfit.uncertainty.result import MonteCarloResult

__all__ = [
    "Distribution",
    "IdentifiedDistribution",
    "MonteCarloResult",
    "load_identified",
    "montecarlo",
    "parse_dist",
    "parse_dists",
]
