"""The candidate models of a pulse and their average: :func:`fit_pulse`.

The linear spring, the preloaded spring, the friction model (where the spring fit's
residuals step at the peak deflection) and the free-end pedestal are fitted, timed, and
given a log evidence (:class:`_Candidate`); the timing is their average by posterior
weight, with the spread between them in the variance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dockfit._robust import mad_sigma
from dockfit.analysis.pulse.fit import (
    _fit_friction,
    _fit_linear,
    _fit_pedestal,
    _fit_spring,
    _FrictionFit,
    _spring_from_shape,
    _spring_matching_end,
    _SpringFit,
    _turn_step,
)
from dockfit.analysis.pulse.models import (
    PulseModel,
    _linear_phase,
    _model_friction,
    _model_pedestal,
    _model_spring,
    _shape,
    _spring_coeffs,
)
from dockfit.analysis.pulse.timing import (
    _friction_timing,
    _pedestal_timing,
    _residual_scale,
    _spring_timing,
    _Timing,
)
from dockfit.errors import AnalysisError

__all__ = ["PulseFit", "fit_pulse"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: The free-end pedestal model must beat the spring model by this much BIC, with both edge
#: jumps at least this many noise sigmas (two free edges search the noise).
PEDESTAL_BIC_MARGIN = 20.0
PEDESTAL_MIN_JUMP = 1.5
#: The friction model is fitted where the spring fit's residuals step down across the peak
#: deflection by more than this many standard errors (:func:`_turn_step`).
TURN_STEP_SIGMAS = 2.0


@dataclass(frozen=True)
class PulseFit:
    """The timing of a fitted pulse.

    Attributes
    ----------
    model : PulseModel
        The model used (the more probable one where two were averaged).
    start, end : float
        Contact start and end, s (posterior means).
    start_stderr, end_stderr, t_imp_stderr : float
        Posterior standard deviations, s.
    rms : float
        RMS residual of the model's fit, N.
    weights : dict of str to float
        Posterior weight of each candidate model (``"linear"``, ``"preloaded"``,
        ``"friction"`` where one is found, ``"pedestal"``).
    """

    model: PulseModel
    start: float
    end: float
    start_stderr: float
    end_stderr: float
    t_imp_stderr: float
    rms: float
    weights: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _Candidate:
    """One fitted model with its timing and log evidence (up to a common constant)."""

    name: str
    model: PulseModel
    timing: _Timing
    cost: float
    n: int
    logw: float


def _robust_keep(resid: FloatArray, noise: float) -> BoolArray | None:
    """Samples within 6 robust sigmas of the fit (None when nothing is dropped)."""
    keep = np.abs(resid) <= 6.0 * max(mad_sigma(resid), noise)
    if keep.all() or keep.sum() <= 20:
        return None
    return np.asarray(keep)


def _spring_candidates(
    tw: FloatArray,
    yw: FloatArray,
    dt: float,
    thr: tuple[float, float, float],
    noise: float,
    ped: FloatArray,
    zeta_prior: tuple[float, float] | None,
) -> tuple[list[_Candidate], float]:
    """The linear spring and the preloaded spring, started from the initial fits.

    Both are fitted to the same samples (gross outliers of the first fit dropped). Their log
    evidences: ``-cost / (2 s^2)`` (``s^2`` the preloaded model's residual variance, inflated
    for correlated residuals) plus, for the preloaded one, the Occam factor of ``P``. Also
    returns the preloaded model's BIC (the pedestal is compared with it).
    """
    keep = np.ones(tw.size, dtype=bool)
    t0, om, sg, R = (float(v) for v in _fit_linear(tw, yw, keep, dt, thr))
    phi = _linear_phase(abs(om), sg)
    lin_start = _spring_from_shape(t0, t0, abs(om), sg, R * math.sin(phi), R * math.cos(phi))
    tc, om_p, sg_p, c1, c2, ts, te = (float(v) for v in ped)
    st = _spring_from_shape(ts, tc, abs(om_p), sg_p, c1, c2)
    pre_starts = [lin_start, st, _spring_matching_end(st, te)]
    peak = thr[2]
    # the damping prior (from the restitution of a linear spring) applies to P = 0 only
    fits = {
        False: _fit_spring(tw, yw, keep, dt, [lin_start], peak, True, zeta_prior, noise),
        True: _fit_spring(tw, yw, keep, dt, pre_starts, peak, False, None, noise),
    }
    first = fits[True]
    k2 = _robust_keep(yw - _model_spring(tw, first.th, dt), noise)
    if k2 is not None:
        keep = k2
        fits = {
            pre: _fit_spring(
                tw, yw, keep, dt, [f.th], peak, not pre, zeta_prior if not pre else None, noise
            )
            for pre, f in fits.items()
        }
    m = int(keep.sum())
    ref = fits[True]
    fric = (
        _fit_friction(tw, yw, keep, dt, [ref, fits[False]], peak, (st,))
        if _turn_step(tw, yw, keep, dt, ref, noise) > TURN_STEP_SIGMAS
        else None
    )
    if fric is not None:
        r_ref, n_ref = (yw - _model_friction(tw, fric.th, dt))[keep], int(fric.free.sum())
    else:
        r_ref, n_ref = (yw - _model_spring(tw, ref.th, dt))[keep], int(ref.free.sum())
    s2, infl2 = _residual_scale(r_ref, n_ref, noise)
    out = []
    for pre, fit in fits.items():
        timing, log_occam = _spring_timing(
            fit, tw, yw, keep, dt, noise, None if pre else zeta_prior, peak
        )
        ts_, om_, sg_, P, A = (float(v) for v in fit.th)
        c1_, c2_ = _spring_coeffs(om_, sg_, P, A)
        model = PulseModel(
            kind="preloaded" if pre else "linear",
            start=timing.start, end=timing.end, t_anchor=ts_, omega=om_, sigma=sg_, c1=c1_,
            c2=c2_, dt=dt, preload_n=max(P, 0.0),
        )  # fmt: skip
        logw = -0.5 * fit.cost / (s2 * infl2) + log_occam
        out.append(_Candidate("preloaded" if pre else "linear", model, timing, fit.cost, m, logw))
    if fric is not None:
        out.append(_friction_candidate(fric, tw, yw, keep, dt, noise, peak, s2 * infl2))
    # the pedestal is compared with the best-fitting physical model: the friction model
    # where it fits better than the preloaded spring
    best_fit: _SpringFit | _FrictionFit = fric if fric is not None else ref
    cost, n_free = best_fit.cost, int(best_fit.free.sum())
    bic = m * math.log(max(cost, 1e-300) / m) + n_free * math.log(m)
    return out, bic


def _friction_candidate(
    fit: _FrictionFit,
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    noise: float,
    peak: float,
    s2: float,
) -> _Candidate:
    """The friction model as a candidate: its timing and log evidence at the common ``s2``."""
    timing, log_occam = _friction_timing(fit, tw, yw, keep, dt, noise, peak)
    ts, om, sg, P, A, f, dl = (float(v) for v in fit.th)
    c1, c2 = _spring_coeffs(om, sg, P + f, A)
    model = PulseModel(
        kind="friction", start=timing.start, end=timing.end, t_anchor=ts, omega=om, sigma=sg,
        c1=c1, c2=c2, dt=dt, preload_n=max(P, 0.0), friction_n=f, turn_delay=max(dl, 0.0),
    )  # fmt: skip
    logw = -0.5 * fit.cost / s2 + log_occam
    return _Candidate("friction", model, timing, fit.cost, int(keep.sum()), logw)


def _pedestal_candidate(
    tw: FloatArray, yw: FloatArray, dt: float, thr: tuple[float, float, float], noise: float
) -> tuple[_Candidate, float, FloatArray]:
    """The free-end pedestal, its BIC (with the margin; infinite without both jumps) and
    parameters (its ``logw`` is set against the spring models by :func:`fit_pulse`)."""
    keep = np.ones(tw.size, dtype=bool)
    th, _, cost = _fit_pedestal(tw, yw, keep, dt, thr)
    k2 = _robust_keep(yw - _model_pedestal(tw, th, dt), noise)
    if k2 is not None:
        keep = k2
        th, _, cost = _fit_pedestal(tw, yw, keep, dt, thr)
    tc, om, sg, c1, c2, ts, te = (float(v) for v in th)
    m = int(keep.sum())
    bic = m * math.log(max(cost, 1e-300) / m) + 6 * math.log(m) + PEDESTAL_BIC_MARGIN
    jumps = _shape(np.array([ts, te]) - tc, abs(om), sg, c1, c2)
    if float(jumps.min()) < PEDESTAL_MIN_JUMP * noise:
        bic = math.inf
    timing = (
        _pedestal_timing(th, tw, yw, keep, dt, noise)
        if math.isfinite(bic)
        else _Timing(ts, te, math.inf, math.inf, math.inf)
    )
    model = PulseModel(
        kind="pedestal", start=timing.start, end=timing.end, t_anchor=tc, omega=abs(om),
        sigma=sg, c1=c1, c2=c2, dt=dt,
    )  # fmt: skip
    return _Candidate("pedestal", model, timing, cost, m, -math.inf), bic, th


def fit_pulse(
    tw: FloatArray,
    yw: FloatArray,
    dt: float,
    thr: tuple[float, float, float],
    noise: float,
    zeta_prior: tuple[float, float] | None = None,
) -> PulseFit:
    """Fit the spring and the pedestal models to a bias-removed pulse and time it.

    Parameters
    ----------
    tw : ndarray
        Sample times of the fit window, s (increasing).
    yw : ndarray
        Projected, bias-removed force, N.
    dt : float
        Sample interval, s.
    thr : (float, float, float)
        Threshold-method start and end (s) and the peak force (N): the starts.
    noise : float
        Robust noise of the force, N.
    zeta_prior : (float, float), optional
        Mean and standard deviation of a Gaussian prior on the damping ratio of the slow
        mode of the linear-spring model (the preloaded model is fitted without it).

    Returns
    -------
    PulseFit
        The timing (BIC-weighted over the two models) and the more probable model.

    Raises
    ------
    AnalysisError
        With too few samples, or when no start for the fit is found.
    """
    if tw.size < 20:
        raise AnalysisError("too few F/T samples around the pulse for the model fit")
    ped, bic_ped, ped_th = _pedestal_candidate(tw, yw, dt, thr, noise)
    springs, bic_spring = _spring_candidates(tw, yw, dt, thr, noise, ped_th, zeta_prior)
    # the pedestal against the best spring model: BIC (margin and jump rule included)
    ref = max(springs, key=lambda c: c.logw)
    ped = _Candidate(
        ped.name, ped.model, ped.timing, ped.cost, ped.n, ref.logw - 0.5 * (bic_ped - bic_spring)
    )
    cands = [*springs, ped]
    lw = np.array([c.logw for c in cands])
    w = np.exp(lw - float(np.max(lw)))
    w /= float(w.sum())
    best = cands[int(np.argmax(w))]
    use = [(float(wi), c) for wi, c in zip(w, cands, strict=True) if wi > 1e-9]
    start = sum(wi * c.timing.start for wi, c in use)
    end = sum(wi * c.timing.end for wi, c in use)
    dur = end - start
    v_s = sum(wi * (c.timing.v_start + (c.timing.start - start) ** 2) for wi, c in use)
    v_e = sum(wi * (c.timing.v_end + (c.timing.end - end) ** 2) for wi, c in use)
    v_d = sum(wi * (c.timing.v_dur + (c.timing.duration - dur) ** 2) for wi, c in use)
    return PulseFit(
        model=best.model,
        start=start,
        end=end,
        start_stderr=math.sqrt(v_s),
        end_stderr=math.sqrt(v_e),
        t_imp_stderr=math.sqrt(v_d),
        rms=math.sqrt(best.cost / max(best.n, 1)),
        weights={c.name: float(wi) for wi, c in zip(w, cands, strict=True)},
    )
