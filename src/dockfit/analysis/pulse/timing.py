"""The edge times' posterior: start, end and duration of a fitted model with their variances.

Each edge's exact sampled likelihood on a grid (:func:`_edge_support`); for the spring
models Monte Carlo draws of the shape and of the start (``*_draws``), each draw's physical
end spread by the model error and weighed by the end's own samples (:func:`_end_posterior`),
and the log Occam factor of the drawn force parameters (:func:`_log_occam`); for the pedestal
the edge samples alone (:func:`_pedestal_timing`). Results as :class:`_Timing`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dockfit.analysis.pulse.fit import _FrictionFit, _SpringFit, _zeta_residual
from dockfit.analysis.pulse.models import (
    _edge_weight,
    _force_zero,
    _friction_durations,
    _friction_end,
    _friction_shape,
    _model_friction,
    _model_pedestal,
    _model_spring,
    _shape,
    _spring_coeffs,
    _spring_end,
    _spring_shape,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Model error of the physical end time (the slow-mode closed form against the full
#: tip-and-contact dynamics, fitted to the same pulse): absolute s, and relative to t_imp.
SPRING_END_ERR_S = 1.0e-4
SPRING_END_ERR_REL = 2.0e-4
#: Monte Carlo draws of the shape for the distribution of the physical end.
N_DRAWS = 1500
#: Edge posteriors: grid step in sample intervals, at most this many points, over the
#: positions whose own log-likelihood is within this of the best.
EDGE_GRID_STEP = 0.25
EDGE_GRID_MAX = 1000
EDGE_LOGLIK_SPAN = 40.0
#: Model error of each edge time (the contact compliance rounds the jumps: the lift-off
#: after the contact force has built up to the preload, the short contact after landing), s.
EDGE_MODEL_ERR_S = 4.0e-5
#: Seed of the (reproducible) Monte Carlo draws of the shape.
_DRAW_SEED = 20261201


@dataclass(frozen=True)
class _Timing:
    """Posterior means and variances of start, end and duration, s and s²."""

    start: float
    end: float
    v_start: float
    v_end: float
    v_dur: float

    @property
    def duration(self) -> float:
        """``end - start``, s."""
        return self.end - self.start


def _edge_cost(
    t: FloatArray, y: FloatArray, g: FloatArray, grid: FloatArray, rising: bool
) -> FloatArray:
    """Cost ``sum(outside y**2) + sum(inside (y - g)**2)`` for an edge at each grid time."""
    out = np.concatenate([[0.0], np.cumsum(y * y)])
    ins = np.concatenate([[0.0], np.cumsum((y - g) ** 2)])
    j = np.searchsorted(t, grid)  # samples before the edge
    if rising:
        return np.asarray(out[j] + (ins[-1] - ins[j]))
    return np.asarray(ins[j] + (out[-1] - out[j]))


def _edge_support(
    t: FloatArray,
    y: FloatArray,
    g: FloatArray,
    s2: float,
    span: tuple[float, float],
    dt: float,
    rising: bool,
) -> tuple[FloatArray, FloatArray]:
    """Grid of edge positions where the edge's own log-likelihood is within reach of its
    maximum (``EDGE_LOGLIK_SPAN``), and that log-likelihood; the step is at most a quarter
    of ``dt`` (the likelihood is constant between samples)."""
    a, b = span
    if not b > a:
        return np.array([a]), np.zeros(1)
    n = int(min(math.ceil((b - a) / (EDGE_GRID_STEP * dt)), 200_000)) + 1
    grid = np.linspace(a, b, n)
    ll = -0.5 * _edge_cost(t, y, g, grid, rising) / s2
    near = np.flatnonzero(ll >= float(ll.max()) - EDGE_LOGLIK_SPAN)
    lo, hi = int(near[0]), int(near[-1])
    lo, hi = max(lo - 2, 0), min(hi + 2, n - 1)
    sub = max(1, (hi - lo + 1) // EDGE_GRID_MAX)
    idx = np.arange(lo, hi + 1, sub)
    return grid[idx], ll[idx]


def _edge_mean_var(grid: FloatArray, ll: FloatArray) -> tuple[float, float]:
    """Mean and variance of an edge position with log-likelihood ``ll`` on ``grid`` (flat prior)."""
    w = np.exp(ll - float(ll.max()))
    w /= float(w.sum())
    m = float(w @ grid)
    return m, float(w @ (grid - m) ** 2) + _cell_var(grid)


def _cell_var(grid: FloatArray) -> float:
    """Variance of the position within one grid cell (uniform)."""
    return float(grid[1] - grid[0]) ** 2 / 12.0 if grid.size > 1 else 0.0


def _residual_scale(r: FloatArray, n_par: int, noise: float) -> tuple[float, float]:
    """Residual variance (at least the noise) and the inflation for lag-1 correlation."""
    m = r.size
    s2 = max(float(r @ r) / max(m - n_par, 1), noise * noise)
    rho = 0.0
    if m > 10:
        rc = r - r.mean()
        den = float(rc @ rc)
        if den > 0:
            rho = float((rc[1:] @ rc[:-1]) / den)
    infl2 = (1 + rho) / (1 - rho) if 0 < rho < 0.99 else (100.0 if rho >= 0.99 else 1.0)
    return s2, infl2


def _gaussian_draws(x: FloatArray, cov: FloatArray, n: int, seed: int) -> FloatArray:
    """``n`` draws of ``N(x, cov)`` (rows), reproducible (a fixed seed)."""
    ev, V = np.linalg.eigh(0.5 * (cov + cov.T))
    L = V * np.sqrt(np.clip(ev, 0.0, None))
    z = np.random.default_rng(seed).standard_normal((n, x.size))
    return np.asarray(x[None, :] + z @ L.T)


def _shape_covariance(
    model: Callable[[FloatArray], FloatArray], x: FloatArray, steps: FloatArray, s2: float
) -> FloatArray:
    """``s2 (J^T J)^-1`` of a model's values (central differences)."""
    cols = []
    for i, h in enumerate(steps):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        cols.append((model(xp) - model(xm)) / (2.0 * h))
    J = np.stack(cols, axis=1)
    return np.asarray(np.linalg.pinv(J.T @ J) * s2)


def _lift_state(
    ts: FloatArray, tc: float, om: FloatArray, sg: FloatArray, c1: FloatArray, c2: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(P, A)`` at lift-off times ``ts`` of shapes anchored at ``tc`` (vectorised)."""
    tau = ts - tc
    e = np.exp(-sg * tau)
    cs, sn = np.cos(om * tau), np.sin(om * tau)
    F0 = e * (c1 * cs + c2 * sn)
    dF0 = e * ((-sg * c1 + om * c2) * cs + (-sg * c2 - om * c1) * sn)
    A = (dF0 + 2.0 * sg * F0) / (om * om + sg * sg)
    return np.asarray(F0 - 2.0 * sg * A), np.asarray(A)


def _physical_ends(fit: _SpringFit, draws: FloatArray, ts: FloatArray, tc: float) -> FloatArray:
    """Physical end times of shape draws (rows ``(omega, sigma, c1, c2)`` anchored at ``tc``
    with lift-off at ``ts``; for the linear spring rows ``(ts, omega, sigma, A)``)."""
    from dockfit.theory import pretensioned_spring_impact

    if not fit.preload:
        om, sg = np.abs(draws[:, 1]) + 1e-9, draws[:, 2]
        return np.asarray(draws[:, 0] + (np.pi - 2.0 * np.arctan2(sg, om)) / om)
    om, sg = np.abs(draws[:, 0]) + 1e-9, draws[:, 1]
    P, A = _lift_state(ts, tc, om, sg, draws[:, 2], draws[:, 3])
    w0s = om * om + sg * sg
    res = pretensioned_spring_impact(w0s, np.maximum(P, 0.0) / w0s, 2.0 * sg, np.abs(A), 1.0)
    return np.asarray(ts + np.asarray(res.t_imp, dtype=float))


@dataclass(frozen=True)
class _SpringData:
    """A spring fit's samples and shape, as the timing needs them."""

    tk: FloatArray
    yk: FloatArray
    g: FloatArray
    wfix: FloatArray
    s2: float
    infl2: float
    dt: float
    ts: float
    dur: float

    @property
    def mid(self) -> float:
        """Middle of the pulse, s (the start and end grids stay on their sides)."""
        return self.ts + 0.5 * self.dur


@dataclass(frozen=True)
class _EndDraws:
    """Monte Carlo draws of the start and of the physical end, with their weights."""

    ts: FloatArray
    te: FloatArray
    weight: FloatArray
    log_occam: float = 0.0


def _log_occam(valid: FloatArray, p_range: float, *draws: FloatArray) -> float:
    """Log Occam factor of force parameters drawn from their posterior: per parameter its
    posterior width over ``p_range`` (a uniform prior from 0 to the peak force), times the
    share of physical draws ``valid``."""
    out = math.log(max(float(valid.mean()), 1e-300))
    for q in draws:
        width = math.sqrt(2.0 * math.pi) * float(np.std(q)) / max(p_range, 1e-12)
        out += math.log(max(width, 1e-300))
    return out


def _start_draws(sd: _SpringData) -> FloatArray:
    """Stratified draws of the start from its edge's own posterior (piecewise constant), s."""
    gs, ls = _edge_support(sd.tk, sd.yk, sd.g, sd.s2, (float(sd.tk[0]), sd.mid), sd.dt, True)
    ps = np.exp(ls - ls.max())
    ps /= ps.sum()
    u = (np.arange(N_DRAWS) + 0.5) / N_DRAWS
    step = float(gs[1] - gs[0]) if gs.size > 1 else 0.0
    jitter = np.random.default_rng(_DRAW_SEED + 1).uniform(-0.5, 0.5, N_DRAWS) * step
    return np.asarray(np.interp(u, np.cumsum(ps) - 0.5 * ps, gs) + jitter)


def _preloaded_draws(fit: _SpringFit, sd: _SpringData, p_range: float) -> _EndDraws:
    """The preloaded spring: the shape ``(omega, sigma, c1, c2)`` anchored at the fitted start
    (its covariance from the shape alone) and the start from its edge's own likelihood; the
    draws with ``P < 0`` are unphysical (weight 0). Also the log Occam factor of ``P``: its
    posterior width over ``p_range`` (the prior ``0 <= P <= peak force``) times the share of
    draws with ``P >= 0``."""
    ts, om, sg, P, A = (float(v) for v in fit.th)
    c1, c2 = _spring_coeffs(om, sg, P, A)
    tk = sd.tk

    def shape4(v: FloatArray) -> FloatArray:
        return np.asarray(_shape(tk - ts, abs(v[0]), v[1], v[2], v[3]) * sd.wfix)

    x = np.array([om, sg, c1, c2])
    amp = max(abs(c1), abs(c2), 1e-9)
    steps = np.array([1e-6 * om, 1e-6 * om, 1e-6 * amp, 1e-6 * amp])
    cov = _shape_covariance(shape4, x, steps, sd.s2 * sd.infl2)
    ts_d = _start_draws(sd)
    draws = _gaussian_draws(x, cov, N_DRAWS, _DRAW_SEED)
    te_d = _physical_ends(fit, draws, ts_d, ts)
    P_d, _ = _lift_state(ts_d, ts, np.abs(draws[:, 0]), draws[:, 1], draws[:, 2], draws[:, 3])
    v = (P_d >= 0.0).astype(float)
    return _EndDraws(ts_d, te_d, v, _log_occam(v, p_range, P_d))


def _friction_draws(fit: _FrictionFit, sd: _SpringData, p_range: float) -> _EndDraws:
    """The friction model, as :func:`_preloaded_draws`: the shape ``(w, sigma, c1, c2, f)``
    anchored at the fitted start, the start from its edge; draws with ``P < 0`` or ``f < 0``
    are unphysical. The log Occam factor has one term for ``P`` and one for ``f`` (each a
    uniform prior over ``p_range``)."""
    if not fit.free[3]:
        return _friction_draws_unloaded(fit, sd, p_range)
    ts, om, sg, P, A, f, dl = (float(v) for v in fit.th)
    c1, c2 = _spring_coeffs(om, sg, P + f, A)
    tk = sd.tk

    def state(v: FloatArray, t_start: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(P, A)`` at the starts of shape rows ``v``."""
        Q, A_ = _lift_state(t_start, ts, np.abs(v[:, 0]), v[:, 1], v[:, 2], v[:, 3])
        return np.asarray(Q - v[:, 4]), A_

    def shape6(v: FloatArray) -> FloatArray:
        P_, A_ = state(v[None, :], np.array([ts]))
        th = np.array([ts, abs(v[0]), v[1], float(P_[0]), float(A_[0]), v[4], v[5]])
        return np.asarray(_friction_shape(tk, th, sd.dt) * sd.wfix)

    x = np.array([om, sg, c1, c2, f, dl])
    amp = max(abs(c1), abs(c2), 1e-9)
    steps = np.array([1e-6 * om, 1e-6 * om, 1e-6 * amp, 1e-6 * amp, 1e-6 * amp, 1e-3 * sd.dt])
    cov = _shape_covariance(shape6, x, steps, sd.s2 * sd.infl2)
    ts_d = _start_draws(sd)
    draws = _gaussian_draws(x, cov, N_DRAWS, _DRAW_SEED)
    P_d, A_d = state(draws, ts_d)
    f_d = draws[:, 4]
    om_d, sg_d = np.abs(draws[:, 0]) + 1e-9, draws[:, 1]
    te_d = ts_d + _friction_durations(om_d, sg_d, P_d, A_d, f_d)
    v = ((P_d >= 0.0) & (f_d >= 0.0) & (sg_d >= 0.0)).astype(float)
    return _EndDraws(ts_d, te_d, v, _log_occam(v, p_range, P_d, f_d))


def _friction_draws_unloaded(fit: _FrictionFit, sd: _SpringData, p_range: float) -> _EndDraws:
    """The friction model without preload (``P`` held at 0), as :func:`_linear_draws`: the
    start is tied to the shape (the force there is ``f`` plus the damper's), so ``(ts, w,
    sigma, A, f)`` are drawn together, each weighted by the start edge's own likelihood."""
    ts, om, sg, _, A, f, dl = (float(v) for v in fit.th)

    def shape(v: FloatArray) -> FloatArray:
        th = np.array([v[0], abs(v[1]), v[2], 0.0, v[3], v[4], v[5]])
        return np.asarray(_friction_shape(sd.tk, th, sd.dt) * sd.wfix)

    x = np.array([ts, om, sg, A, f, dl])
    amp = max(abs(f), 1e-6 * max(float(np.max(np.abs(sd.g))), 1e-9))
    steps = np.array([1e-3 * sd.dt, 1e-6 * om, 1e-6 * om, 1e-6 * A, 1e-6 * amp, 1e-3 * sd.dt])
    cov = _shape_covariance(shape, x, steps, sd.s2 * sd.infl2)
    d = _gaussian_draws(x, cov, N_DRAWS, _DRAW_SEED)
    om_d, sg_d, f_d = np.abs(d[:, 1]) + 1e-9, d[:, 2], d[:, 4]
    te_d = d[:, 0] + _friction_durations(om_d, sg_d, np.zeros(N_DRAWS), d[:, 3], f_d)
    ls_d = -0.5 * _edge_cost(sd.tk, sd.yk, sd.g, d[:, 0], True) / sd.s2
    ok = (f_d >= 0.0) & (sg_d >= 0.0)
    weight = np.exp(ls_d - ls_d.max()) * ok
    return _EndDraws(d[:, 0], te_d, weight, _log_occam(ok.astype(float), p_range, f_d))


def _friction_timing(
    fit: _FrictionFit,
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    noise: float,
    p_range: float,
) -> tuple[_Timing, float]:
    """Start, end and duration of the friction model (as :func:`_spring_timing`)."""
    tk, yk = tw[keep], yw[keep]
    ts, om, sg, P, A, f, _ = (float(v) for v in fit.th)
    dur = _friction_end(om, sg, P, A, f)
    s2, infl2 = _residual_scale(yk - _model_friction(tk, fit.th, dt), int(fit.free.sum()), noise)
    wfix = _edge_weight(tk, ts, dt, True) * _edge_weight(tk, ts + dur, dt, False)
    sd = _SpringData(tk, yk, _friction_shape(tk, fit.th, dt), wfix, s2, infl2, dt, ts, dur)
    draws = _friction_draws(fit, sd, p_range)
    timing = _end_posterior(draws, sd, False)
    if timing is None:
        return _Timing(ts, ts + dur, math.inf, math.inf, math.inf), -math.inf
    return timing, draws.log_occam


def _linear_draws(
    fit: _SpringFit, sd: _SpringData, zeta_prior: tuple[float, float] | None, noise: float
) -> _EndDraws:
    """The linear spring (``P = 0``): the start is tied to the shape's phase, so
    ``(ts, omega, sigma, A)`` are drawn together (covariance from the shape alone, with the
    damping prior where given), each weighted by the start edge's own likelihood."""
    ts, om, sg, _, A = (float(v) for v in fit.th)

    def shape_lin(v: FloatArray) -> FloatArray:
        r = _spring_shape(sd.tk, np.array([v[0], v[1], v[2], 0.0, v[3]])) * sd.wfix
        if zeta_prior is None:
            return np.asarray(r)
        zr = _zeta_residual(np.array([0.0, v[1], v[2], 0.0, v[3]]), zeta_prior, noise)
        return np.concatenate([r, [zr]])

    x = np.array([ts, om, sg, A])
    steps = np.array([1e-3 * sd.dt, 1e-6 * om, 1e-6 * om, 1e-6 * A])
    cov = _shape_covariance(shape_lin, x, steps, sd.s2 * sd.infl2)
    draws = _gaussian_draws(x, cov, N_DRAWS, _DRAW_SEED)
    te_d = _physical_ends(fit, draws, draws[:, 0], ts)
    ls_d = -0.5 * _edge_cost(sd.tk, sd.yk, sd.g, draws[:, 0], True) / sd.s2
    return _EndDraws(draws[:, 0], te_d, np.exp(ls_d - ls_d.max()))


def _end_posterior(d: _EndDraws, sd: _SpringData, linear: bool) -> _Timing | None:
    """The posterior of start and end from the draws and the end's own samples.

    Each draw's physical end is spread by the model error of the physics (a Gaussian
    kernel, widened where the draws are sparse) and multiplied by the end edge's exact
    likelihood on a grid; None when no draw is possible.
    """
    ok = np.isfinite(d.te) & (d.weight > 0)
    ts_d, te_d, v = d.ts[ok], d.te[ok], d.weight[ok]
    if ts_d.size == 0:
        return None
    sd_d = float(np.sqrt(np.cov(te_d, aweights=v))) if te_d.size > 1 else 0.0
    h = math.hypot(SPRING_END_ERR_S + SPRING_END_ERR_REL * sd.dur, 1.06 * sd_d * te_d.size**-0.2)
    span = (sd.mid, float(sd.tk[-1]))
    ge, le = _edge_support(sd.tk, sd.yk, sd.g, sd.s2, span, min(sd.dt, 2.0 * h), False)
    w = v[:, None] * np.exp(
        -0.5 * ((ge[None, :] - te_d[:, None]) / h) ** 2 + (le - le.max())[None, :]
    )
    W = float(w.sum())
    if not W > 0:
        return None
    w /= W
    wj, wk = w.sum(axis=1), w.sum(axis=0)
    ms, me = float(wj @ ts_d), float(wk @ ge)
    D = ge[None, :] - ts_d[:, None]
    md = float((w * D).sum())
    cell = _cell_var(ge)
    e2 = EDGE_MODEL_ERR_S**2
    return _Timing(
        start=ms,
        end=me,
        v_start=float(wj @ (ts_d - ms) ** 2) + sd.dt * sd.dt / 12.0 * linear + e2,
        v_end=float(wk @ (ge - me) ** 2) + cell + e2,
        v_dur=float((w * (D - md) ** 2).sum()) + cell + 2.0 * e2,
    )


def _spring_timing(
    fit: _SpringFit,
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    noise: float,
    zeta_prior: tuple[float, float] | None,
    p_range: float,
) -> tuple[_Timing, float]:
    """Start, end and duration of a spring model with their posterior variances.

    The shape alone (edge weights held; the covariance of its parameters from the Jacobian
    and the residual scatter, inflated for correlated residuals) and the physics give the end
    for each start: Monte Carlo draws of the shape and of the start (:func:`_preloaded_draws`,
    :func:`_linear_draws`) give the distribution of the physical end, which the samples at the
    end then weigh exactly (:func:`_end_posterior`). The draws carry the non-linearity of the
    end (the switch between a stop landing and a force zero). Returns the timing and the log
    Occam factor of the preload (0 for the linear spring).
    """
    tk, yk = tw[keep], yw[keep]
    ts, om, sg, P, A = (float(v) for v in fit.th)
    dur = _spring_end(om, sg, P, A)
    s2, infl2 = _residual_scale(yk - _model_spring(tk, fit.th, dt), int(fit.free.sum()), noise)
    c1, c2 = _spring_coeffs(om, sg, P, A)
    wfix = _edge_weight(tk, ts, dt, True) * _edge_weight(tk, ts + dur, dt, False)
    sd = _SpringData(tk, yk, _shape(tk - ts, om, sg, c1, c2), wfix, s2, infl2, dt, ts, dur)
    draws = (
        _preloaded_draws(fit, sd, p_range)
        if fit.preload
        else _linear_draws(fit, sd, zeta_prior, noise)
    )
    timing = _end_posterior(draws, sd, not fit.preload)
    if timing is None:
        return _Timing(ts, ts + dur, math.inf, math.inf, math.inf), -math.inf
    return timing, draws.log_occam


def _pedestal_timing(
    th: FloatArray, tw: FloatArray, yw: FloatArray, keep: BoolArray, dt: float, noise: float
) -> _Timing:
    """Start, end and duration of the pedestal: the edge samples alone (flat prior)."""
    tk, yk = tw[keep], yw[keep]
    tc, om, sg, c1, c2, ts, te = (float(v) for v in th)
    om = abs(om)
    s2, _ = _residual_scale(yk - _model_pedestal(tk, th, dt), 6, noise)
    g = _shape(tk - tc, om, sg, c1, c2)
    e = math.exp(-sg * (ts - tc))
    a1 = e * (c1 * math.cos(om * (ts - tc)) + c2 * math.sin(om * (ts - tc)))
    b1 = e * (c2 * math.cos(om * (ts - tc)) - c1 * math.sin(om * (ts - tc)))
    t_zero = _force_zero(ts, om, sg, a1, b1)
    mid = 0.5 * (ts + te)
    ms, vs = _edge_mean_var(*_edge_support(tk, yk, g, s2, (float(tk[0]), mid), dt, True))
    me, ve = _edge_mean_var(
        *_edge_support(tk, yk, g, s2, (mid, min(t_zero, float(tk[-1]))), dt, False)
    )
    e2 = EDGE_MODEL_ERR_S**2
    return _Timing(ms, me, vs + e2, ve + e2, vs + ve + 2.0 * e2)
