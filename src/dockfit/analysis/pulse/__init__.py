"""The model-based fit of the contact force pulse and the edge times with their errors."""

from __future__ import annotations

from dockfit.analysis.pulse.fit import PulseFit, PulseModel, fit_pulse

__all__ = ["PulseFit", "PulseModel", "fit_pulse"]
