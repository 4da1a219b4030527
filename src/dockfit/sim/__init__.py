"""Simulation of the 1-D Chaser / probe tip / Target impact (eqs. 4-7).

:func:`simulate` runs one impact (exact piecewise solution, or the ``solve_ivp``
reference), :func:`sweep` evaluates a grid of them, :class:`SimResult` holds one result.

The modules form floors, each importing only those below it (never this package):
``model`` (parameters -> linear model) < ``core`` (exact solver) < ``reference``
(solve_ivp), ``batch`` (vectorised exact solver) < ``result`` < ``single`` (one run) <
``grid`` (sweeps). Physics only: nothing here reads or writes files, and nothing here imports
``io``, ``twin``, ``campaign`` or anything above them (the testbed twin, which turns
simulations into recordings, is :mod:`dockfit.twin`).
"""

from __future__ import annotations

from dockfit.sim.grid import sweep
from dockfit.sim.result import SimResult
from dockfit.sim.single import simulate

__all__ = ["SimResult", "simulate", "sweep"]
