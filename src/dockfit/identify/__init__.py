"""Identification of the model parameters that a campaign determines.

The model is the passive pretensioned spring that ``dockfit simulate --mode passive`` solves
(:mod:`dockfit.identify.model`): per spring the physical pretension ``p`` (the preload
length ``simulate`` takes), the losses (the probe damping ``b_c``, or the Coulomb friction
``f_cp`` of the probe's guide: the loss model that fits the campaign better) and, with
``free_k_cp``, ``k_cp``; across the campaign the cavity length ``d_dc``. Beside them, the paper's describing-function
pretension ``p_eq13`` (:mod:`dockfit.identify.eq13`) and the paper's eq. 19 reading of the
losses, each under its own name.

Modules: :mod:`~dockfit.identify.data` (the campaign as arrays), :mod:`~dockfit.identify.model`
(closed form + simulator defect), :mod:`~dockfit.identify.noise` (the measurement-error
model), :mod:`~dockfit.identify.problem` (one least-squares problem, deletion residuals),
:mod:`~dockfit.identify.solver` (the fits: lmfit's ``least_squares`` call, its result on demand),
:mod:`~dockfit.identify.fit` (outlier screening and the per-spring fit),
:mod:`~dockfit.identify.bounds` (one-sided bounds), :mod:`~dockfit.identify.cavity` (``d_dc``),
:mod:`~dockfit.identify.eq13`, :mod:`~dockfit.identify.crossval`,
:mod:`~dockfit.identify.result` (typed results), :mod:`~dockfit.identify.run` (the entry point).
"""

from __future__ import annotations

from dockfit.identify.fit import OUTLIER_SIGMA
from dockfit.identify.result import (
    PAPER_MEAN_ERRORS,
    CaseFit,
    CrossValidation,
    CVCase,
    ErrorSummary,
    IdentifyResult,
    LossChoice,
    NoiseModel,
    ParameterEstimate,
    RoundTrip,
    SpringFit,
)
from dockfit.identify.run import cross_validate, identify_campaign

__all__ = [
    "OUTLIER_SIGMA",
    "PAPER_MEAN_ERRORS",
    "CVCase",
    "CaseFit",
    "CrossValidation",
    "ErrorSummary",
    "IdentifyResult",
    "LossChoice",
    "NoiseModel",
    "ParameterEstimate",
    "RoundTrip",
    "SpringFit",
    "cross_validate",
    "identify_campaign",
]
