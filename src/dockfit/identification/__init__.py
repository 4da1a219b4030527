"""Identification of the model parameters that a campaign determines.

The model is the passive pretensioned spring that ``dockfit simulate --mode passive`` solves
(:mod:`dockfit.identification.model`): per spring the physical pretension ``p`` (the preload
length ``simulate`` takes), the losses (the probe damping ``b_c``, or the Coulomb friction
``f_cp`` of the probe's guide: the loss model that fits the campaign better) and, with
``free_k_cp``, ``k_cp``; across the campaign the cavity length ``d_dc``. Beside them, the paper's describing-function
pretension ``p_eq13`` (:mod:`dockfit.identification.eq13`) and the paper's eq. 19 reading of the
losses, each under its own name.

Modules: :mod:`~dockfit.identification.data` (the campaign as arrays), :mod:`~dockfit.identification.model`
(closed form + simulator defect), :mod:`~dockfit.identification.noise` (the measurement-error
model), :mod:`~dockfit.identification.problem` (one least-squares problem, deletion residuals),
:mod:`~dockfit.identification.solver` (the fits: lmfit's ``least_squares`` call, its result on demand),
:mod:`~dockfit.identification.fit` (outlier screening and the per-spring fit),
:mod:`~dockfit.identification.bounds` (one-sided bounds), :mod:`~dockfit.identification.cavity` (``d_dc``),
:mod:`~dockfit.identification.eq13`, :mod:`~dockfit.identification.crossval`,
:mod:`~dockfit.identification.result` (typed results), :mod:`~dockfit.identification.run` (the entry point).
"""

from __future__ import annotations

from dockfit.identification.fit import OUTLIER_SIGMA
from dockfit.identification.result import (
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
from dockfit.identification.run import cross_validate, identify_campaign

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
