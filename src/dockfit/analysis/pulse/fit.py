"""The model-based fit of the contact force pulse and the edge times with their errors.

§IV of the paper treats the contact as half a period of the slow two-body mode. With the
spring deflection ``y`` and ``Y = mu y``, the probe force of the pretensioned spring is
``F = P + k y + b y'`` with ``Y'' + 2 sigma Y' + w0^2 Y = -P``, ``Y(0) = 0``, ``Y'(0) = A``
(``P = k_cp p`` the preload, ``A = mu u_rel_0``), so during the contact
``F(tau) = exp(-sigma tau) (c1 cos w tau + c2 sin w tau)`` with ``c1 = P + 2 sigma A`` (the
jump at lift-off) and ``c2 = (w0^2 A - sigma c1) / w``. The contact ends where the physics ends
it: the tip lands back on its stop (``y = 0``: a jump of ``P + b y'``) or the force returns to
zero first (large damping or small preload: a smooth end), whichever comes first
(:func:`dockfit.theory.pretensioned_spring_impact` with ``mu = 1``). ``P = 0`` is the linear
spring. This ``"spring"`` model has five parameters ``(ts, w, sigma, P, A)``; the end follows
from them, so a small end jump or a smooth end is timed by the shape of the whole pulse, not
by a few samples near the noise. A ``"friction"`` model adds the Coulomb friction ``f`` of the
probe's guide (``simulate --f-cp``): the compression is the spring model's with ``P + f`` for
``P``, at the peak deflection the force drops by ``2 f`` (a ramp ``TURN_EDGE_S`` wide), and the
extension is the free damped oscillator from rest, ending on the stop or at the force zero
(:func:`dockfit.theory.pretensioned_spring_impact` with ``f_cp``); it is fitted from a grid of
starts around the spring fits and enters with the Occam factor of ``f``. A ``"pedestal"``
model with a free end time (no physics at the end) is the fallback for pulses the physics
does not describe; it must beat the spring
model clearly (BIC) and show both edge jumps.

Both are fitted by Levenberg–Marquardt (numpy only, :func:`dockfit._optimize.levenberg_marquardt`) with soft
edges one sample interval wide, from several starts (the linear-spring and the pedestal fits,
and a scan over ``P / A`` at fixed ``(ts, w, sigma)``, which finds the right end when two
ends, a stop landing and a force zero, fit nearly as well).

Errors of the edge times: the edges are jumps on a sampled trace, so near them the cost is
neither smooth nor quadratic (a soft edge would lend them a sub-sample precision they do not
have; with a jump near the noise the profile is a random walk several ms wide). The
posterior of ``(start, end)`` is therefore evaluated on a grid: the exact likelihood of the
samples around each edge as a function of its position (the shape held at the fit), times
the Gaussian information that the rest of the pulse gives about the two edges through the
physics (the Jacobian of the shape alone, edge weights held fixed, residual scatter inflated
for serially correlated residuals, plus a small model error of the physical end). ``t_imp``
is the posterior mean of ``end - start`` and its standard error the posterior standard
deviation; where the two models both fit, their estimates are averaged with BIC weights and
their spread enters the variance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dockfit._optimize import levenberg_marquardt
from dockfit.errors import AnalysisError

__all__ = ["PulseFit", "PulseModel", "fit_pulse"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Width of the (small) start edge of the linear-spring start grid, s.
LINEAR_EDGE_S = 0.004
#: The free-end pedestal model must beat the spring model by this much BIC, with both edge
#: jumps at least this many noise sigmas (two free edges search the noise).
PEDESTAL_BIC_MARGIN = 20.0
PEDESTAL_MIN_JUMP = 1.5
#: Model error of the physical end time (the slow-mode closed form against the full
#: tip-and-contact dynamics, fitted to the same pulse): absolute s, and relative to t_imp.
SPRING_END_ERR_S = 1.0e-4
SPRING_END_ERR_REL = 2.0e-4
#: Monte Carlo draws of the shape for the distribution of the physical end.
N_DRAWS = 1500
#: Points of the scan over ``P / A``.
R_SCAN_POINTS = 1200
#: Edge posteriors: grid step in sample intervals, at most this many points, over the
#: positions whose own log-likelihood is within this of the best.
EDGE_GRID_STEP = 0.25
EDGE_GRID_MAX = 1000
EDGE_LOGLIK_SPAN = 40.0
#: Width of the friction model's force drop at the peak deflection, s: the drop is spread
#: over the probe's stick (and the contact's compliance) in the physics, and a ramp keeps the
#: cost smooth in the turn time (centred, so unbiased).
TURN_EDGE_S = 0.003
#: The friction model is fitted where the spring fit's residuals step down across the peak
#: deflection by more than this many standard errors (:func:`_turn_step`).
TURN_STEP_SIGMAS = 2.0
#: Model error of each edge time (the contact compliance rounds the jumps: the lift-off
#: after the contact force has built up to the preload, the short contact after landing), s.
EDGE_MODEL_ERR_S = 4.0e-5


@dataclass(frozen=True)
class PulseModel:
    """The fitted force pulse (bias removed, along the dominant axis).

    ``F(t) = exp(-sigma (t - t_anchor)) (c1 cos w (t - t_anchor) + c2 sin w (t - t_anchor))``
    for ``start <= t <= end`` and 0 outside.

    Attributes
    ----------
    kind : str
        ``"linear"`` (linear spring: ``F = k x + b x'`` of a damped oscillator released from
        ``x = 0``; the pulse ends where the force returns to zero), ``"preloaded"``
        (pretensioned spring: a jump of the preload plus the damper force at lift-off; the
        end where the tip lands on its stop or the force returns to zero, from the same
        physics), ``"friction"`` (the preloaded spring with the Coulomb friction of the
        probe's guide: the force drops by ``2 f`` at the peak deflection) or ``"pedestal"``
        (jumps at both edges, edge times free).
    start, end : float
        Contact start and end, s (relative to the trace reference).
    t_anchor : float
        Time origin of the shape, s.
    omega : float
        Damped angular frequency of the slow mode, rad/s.
    sigma : float
        Decay rate, 1/s.
    c1, c2 : float
        Cosine and sine amplitudes at ``t_anchor``, N.
    dt : float
        Width of the soft edges, s (the sample interval).
    preload_n : float
        The preload ``P = k_cp p`` of the spring models, N (NaN for the pedestal).
    friction_n : float
        The Coulomb friction ``f`` of the probe's guide of the ``"friction"`` model, N (0
        for the others): the shape is ``c1, c2`` (with ``P + f`` for ``P``) up to the peak
        deflection, where the force drops by ``2 f``.
    turn_delay : float
        The friction model's delay of that drop after the peak deflection, s (the probe's
        stick: the contact's compliance unloads by ``2 f`` before the tip slides back).
    """

    kind: str
    start: float
    end: float
    t_anchor: float
    omega: float
    sigma: float
    c1: float
    c2: float
    dt: float
    preload_n: float = math.nan
    friction_n: float = 0.0
    turn_delay: float = 0.0

    def __call__(self, t: FloatArray) -> FloatArray:
        """Model force at times ``t`` (s), N.

        Parameters
        ----------
        t : ndarray
            Times, s, same reference as ``start``.

        Returns
        -------
        ndarray
            Force along the dominant axis, N (bias removed).
        """
        tt = np.asarray(t, dtype=float)
        if self.kind == "friction":
            om, sg = self.omega, self.sigma
            A = (self.c2 * om + sg * self.c1) / (om * om + sg * sg)
            th = np.array(
                [self.t_anchor, om, sg, self.preload_n, A, self.friction_n, self.turn_delay]
            )
            f = _friction_shape(tt, th, self.dt)
        else:
            f = _shape(tt - self.t_anchor, self.omega, self.sigma, self.c1, self.c2)
        w = _edge_weight(tt, self.start, self.dt, True) * _edge_weight(tt, self.end, self.dt, False)
        return np.asarray(f * w)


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


# --- shapes -----------------------------------------------------------------------------


def _edge_weight(t: FloatArray, edge: float, dt: float, rising: bool) -> FloatArray:
    """Fraction of each sample interval ``[t - dt/2, t + dt/2]`` on the pulse side of ``edge``."""
    if rising:
        return np.clip((t - edge) / dt + 0.5, 0.0, 1.0)
    return np.clip((edge - t) / dt + 0.5, 0.0, 1.0)


def _shape(tau: FloatArray, omega: float, sigma: float, c1: float, c2: float) -> FloatArray:
    wt = omega * tau
    return np.asarray(np.exp(-sigma * tau) * (c1 * np.cos(wt) + c2 * np.sin(wt)))


def _linear_phase(omega: float, sigma: float) -> float:
    """Start phase of ``F = k x + b x'`` for a free damped oscillator released from ``x = 0``.

    With ``x = (u/w) exp(-s tau) sin(w tau)``, ``k = mu (w**2 + s**2)`` and ``b = 2 mu s``,
    ``F = R exp(-s tau) sin(w tau + phi)`` with ``phi = 2 atan(s / w)``.
    """
    return 2.0 * math.atan2(sigma, omega)


def _model_linear(t: FloatArray, th: FloatArray, dt: float) -> FloatArray:
    """Linear spring: ``th = (t0, omega, sigma, R)``; the pulse ends where F returns to 0.

    Used for the start grid of the spring fit: its start jump (``b u``) is about the noise, so
    a ramp of a few ms (centred, so unbiased) keeps the cost smooth in ``t0``.
    """
    t0, omega, sigma, R = (float(v) for v in th)
    omega = abs(omega) + 1e-9
    phi = _linear_phase(omega, sigma)
    end = t0 + (math.pi - phi) / omega
    f = _shape(t - t0, omega, sigma, R * math.sin(phi), R * math.cos(phi))
    w = _edge_weight(t, t0, max(dt, LINEAR_EDGE_S), True) * (t <= end)
    return np.asarray(f * w)


def _model_pedestal(t: FloatArray, th: FloatArray, dt: float) -> FloatArray:
    """Pedestal: ``th = (tc, omega, sigma, c1, c2, ts, te)``, jumps at ts and te.

    ``tc`` is a fixed anchor of the shape (not fitted).
    """
    tc, omega, sigma, c1, c2, ts, te = (float(v) for v in th)
    f = _shape(t - tc, abs(omega), sigma, c1, c2)
    w = _edge_weight(t, ts, dt, True) * _edge_weight(t, te, dt, False)
    return np.asarray(f * w)


def _spring_coeffs(omega: float, sigma: float, P: float, A: float) -> tuple[float, float]:
    """``(c1, c2)`` of the spring model at lift-off (see the module docstring)."""
    w0s = omega * omega + sigma * sigma
    c1 = P + 2.0 * sigma * A
    return c1, (w0s * A - sigma * c1) / omega


def _spring_durations(omega: float, sigma: float, r: FloatArray) -> FloatArray:
    """Contact durations of the spring model for preload-to-momentum ratios ``r = P / A``, s."""
    from dockfit.theory import pretensioned_spring_impact

    w0s = omega * omega + sigma * sigma
    rr = np.maximum(np.asarray(r, dtype=float), 0.0)
    res = pretensioned_spring_impact(w0s, rr / w0s, 2.0 * sigma, 1.0, 1.0)
    return np.asarray(res.t_imp, dtype=float)


def _spring_end(omega: float, sigma: float, P: float, A: float) -> float:
    """Contact duration of the spring model: tip back on its stop or force zero, s.

    The scalar form of :func:`dockfit.theory.pretensioned_spring_impact` with ``mu = 1``
    (``k = w0^2``, ``b = 2 sigma``, ``p = P / w0^2``, ``u_rel_0 = A``), the same formulas: the
    force zero in closed form, the stop by a safeguarded Newton iteration on the falling
    branch after the peak deflection.
    """
    w0s = omega * omega + sigma * sigma
    a = max(P, 0.0) / w0s
    u0 = max(abs(A), 1e-300)
    lam = sigma / omega
    c = (u0 + sigma * a) / omega
    d = (sigma * u0 + w0s * a) / omega
    th_f = 0.5 * math.pi + math.atan2(w0s * c - 2.0 * sigma * d, w0s * a + 2.0 * sigma * u0)

    def gap(th: float) -> float:
        return math.exp(-lam * th) * (a * math.cos(th) + c * math.sin(th)) - a

    if not (a > 0 and gap(th_f) < 0):
        return th_f / omega
    lo, hi = math.atan2(u0, d), th_f

    def slope(th: float) -> float:
        e = math.exp(-lam * th)
        return e * ((c - lam * a) * math.cos(th) - (lam * c + a) * math.sin(th))

    th0 = min(max(2.0 * math.atan2(c, a), lo), hi)
    return _falling_root(gap, slope, lo, hi, th0) / omega


def _falling_root(
    g: Callable[[float], float], gp: Callable[[float], float], lo: float, hi: float, x0: float
) -> float:
    """The root of ``g`` on ``[lo, hi]`` where it falls through zero: safeguarded Newton
    (a bisection step wherever Newton would leave the bracket)."""
    x = x0
    for _ in range(100):
        gx = g(x)
        if gx > 0:
            lo = x
        else:
            hi = x
        d = gp(x)
        new = x - gx / (d if d != 0 else -1.0)
        if not lo <= new <= hi:
            new = 0.5 * (lo + hi)
        step = abs(new - x)
        x = new
        if step <= 1e-13:
            break
    return x


def _spring_shape(t: FloatArray, th: FloatArray) -> FloatArray:
    """The spring model's force shape (no edges), ``th = (ts, omega, sigma, P, A)``."""
    ts, omega, sigma, P, A = (float(v) for v in th)
    omega = abs(omega) + 1e-9
    c1, c2 = _spring_coeffs(omega, sigma, P, abs(A))
    return _shape(t - ts, omega, sigma, c1, c2)


def _model_spring(t: FloatArray, th: FloatArray, dt: float) -> FloatArray:
    """The spring model, ``th = (ts, omega, sigma, P, A)``: a jump at ``ts``, the physical end."""
    ts, omega, sigma, P, A = (float(v) for v in th)
    te = ts + _spring_end(abs(omega) + 1e-9, sigma, P, A)
    w = _edge_weight(t, ts, dt, True) * _edge_weight(t, te, dt, False)
    return np.asarray(_spring_shape(t, th) * w)


def _force_zero(ts: float, omega: float, sigma: float, c1: float, c2: float) -> float:
    """First time after ``ts`` where the shape anchored at ``ts`` returns to zero, s."""
    # c1 cos + c2 sin = R sin(w tau + phi), phi = atan2(c1, c2) in (0, pi) for c1 > 0
    phi = math.atan2(c1, c2)
    if phi <= 0:
        phi += math.pi
    return ts + (math.pi - phi) / omega


def _friction_turn(omega: float, sigma: float, P: float, A: float, f: float) -> tuple[float, float]:
    """Time of the peak deflection after lift-off (s) and the force just before it (N).

    The compression of the friction model is the spring model's with ``P + f`` for ``P``:
    with ``Y = -a + e^{-sigma tau}(a cos w tau + b sin w tau)``, ``a = (P + f)/w0^2``,
    ``b = (A + sigma a)/w``, ``Y' = 0`` at ``w tau_1 = atan2(A, sigma b + w a)``.
    """
    w0s = omega * omega + sigma * sigma
    a = (P + f) / w0s
    b = (abs(A) + sigma * a) / omega
    tau1 = math.atan2(abs(A), sigma * b + omega * a) / omega
    c1, c2 = _spring_coeffs(omega, sigma, P + f, abs(A))
    e = math.exp(-sigma * tau1)
    return tau1, e * (c1 * math.cos(omega * tau1) + c2 * math.sin(omega * tau1))


def _friction_shape(t: FloatArray, th: FloatArray, dt: float) -> FloatArray:
    """The friction model's force shape (no edges), ``th = (ts, w, sigma, P, A, f, d)``.

    Compression: the spring model with ``P + f``; at the peak deflection the friction turns
    and the force drops by ``2 f`` (a ramp ``TURN_EDGE_S`` wide, centred ``d`` after the
    turn: the tip sticks while the contact unloads, and the force holds until then); the extension is the free
    damped oscillator from rest, ``G e^{-sigma tau}(cos w tau - (sigma/w) sin w tau)`` with
    ``G`` the force after the drop (a probe that the friction holds, ``G <= 0``, ends the
    contact at the turn).
    """
    ts, omega, sigma, P, A, f, d = (float(v) for v in th)
    omega = abs(omega) + 1e-9
    c1, c2 = _spring_coeffs(omega, sigma, P + f, abs(A))
    tau1, f_turn = _friction_turn(omega, sigma, P, A, f)
    G = max(f_turn - 2.0 * f, 0.0)
    tt = np.asarray(t, dtype=float)
    before = _edge_weight(tt, ts + tau1 + max(d, 0.0), max(dt, TURN_EDGE_S), False)
    after = np.maximum(tt - ts - tau1, 0.0)
    f2 = _shape(after, omega, sigma, G, -G * sigma / omega)
    return np.asarray(before * _shape(tt - ts, omega, sigma, c1, c2) + (1.0 - before) * f2)


def _friction_durations(
    omega: FloatArray, sigma: FloatArray, P: FloatArray, A: FloatArray, f: FloatArray
) -> FloatArray:
    """Contact durations of the friction model (theory's slow mode with ``mu = 1``), s."""
    from dockfit.theory import pretensioned_spring_impact

    w0s = omega * omega + sigma * sigma
    res = pretensioned_spring_impact(
        w0s, np.maximum(P, 0.0) / w0s, 2.0 * np.maximum(sigma, 0.0), np.abs(A), 1.0,
        np.maximum(f, 0.0),
    )  # fmt: skip
    return np.asarray(res.t_imp, dtype=float)


def _friction_end(omega: float, sigma: float, P: float, A: float, f: float) -> float:
    """Contact duration of the friction model, s: the scalar form of
    :func:`_friction_durations` (the same physics; the stop by safeguarded Newton)."""
    omega = abs(omega) + 1e-9
    w0s = omega * omega + sigma * sigma
    tau1, f_turn = _friction_turn(omega, sigma, P, A, f)
    G = f_turn - 2.0 * f
    if not G > 0:  # the friction holds the probe: the contact ends at the turn
        return tau1
    lam = sigma / omega
    z0, a2 = G / w0s, (P - f) / w0s
    th_f = math.atan2(1.0, lam)

    def gap(th: float) -> float:
        return z0 * math.exp(-lam * th) * (math.cos(th) + lam * math.sin(th)) - a2

    if not (P > 0 and gap(th_f) < 0):
        return tau1 + th_f / omega
    def slope(th: float) -> float:
        return -z0 * math.exp(-lam * th) * (1.0 + lam * lam) * math.sin(th)

    return tau1 + _falling_root(gap, slope, 0.0, th_f, 0.5 * th_f) / omega


def _model_friction(t: FloatArray, th: FloatArray, dt: float) -> FloatArray:
    """The friction model, ``th = (ts, w, sigma, P, A, f, d)``: a jump at ``ts``, the physical
    end (the slow mode's: the stick at the turn shifts the drop, not the extension)."""
    ts, omega, sigma, P, A, f, _ = (float(v) for v in th)
    te = ts + _friction_end(omega, max(sigma, 0.0), max(P, 0.0), A, max(f, 0.0))
    w = _edge_weight(t, ts, dt, True) * _edge_weight(t, te, dt, False)
    return np.asarray(_friction_shape(t, th, dt) * w)


def _mad(x: FloatArray) -> float:
    if x.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


# --- the initial fits: linear spring and pedestal ----------------------------------------


def _scan_edge(
    tw: FloatArray,
    yw: FloatArray,
    g: FloatArray,
    keep: BoolArray,
    dt: float,
    current: float,
    half_range: float,
    rising: bool,
) -> float:
    """Exact discrete search of a jump edge for a fixed shape ``g`` (global in its range).

    The cost of an edge between two samples is ``sum(y**2)`` on the outside plus
    ``sum((y - g)**2)`` on the inside (cumulative sums), the edge sample then gets the
    fractional weight that fits it best (the soft-edge model).
    """
    lo = int(np.searchsorted(tw, current - half_range))
    hi = int(np.searchsorted(tw, current + half_range))
    lo = max(lo, 1)
    hi = min(hi, tw.size - 1)
    if hi - lo < 2:
        return current
    y = np.where(keep[lo - 1 : hi + 1], yw[lo - 1 : hi + 1], 0.0)
    gg = np.where(keep[lo - 1 : hi + 1], g[lo - 1 : hi + 1], 0.0)
    out = np.concatenate([[0.0], np.cumsum(y * y)])
    ins = np.concatenate([[0.0], np.cumsum((y - gg) ** 2)])
    m = y.size
    j = np.arange(m)
    # rising: samples < j outside, >= j inside; falling: samples <= j inside, > j outside
    cost = out[j] + (ins[m] - ins[j]) if rising else ins[j + 1] + (out[m] - out[j + 1])
    jb = int(np.argmin(cost))
    gj = float(gg[jb])
    alpha = float(np.clip(y[jb] * gj / (gj * gj), 0.0, 1.0)) if gj != 0 else 1.0
    tj = float(tw[lo - 1 + jb])
    return tj + dt * (0.5 - alpha) if rising else tj + dt * (alpha - 0.5)


def _fit_linear(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    thr: tuple[float, float, float],
) -> FloatArray:
    """The linear-spring pulse ``(t0, omega, sigma, R)``: a start of the spring fit."""
    thr_start, thr_end, peak = thr
    D = thr_end - thr_start
    best: tuple[float, FloatArray] | None = None
    sub = max(1, int(keep.sum()) // 1500)  # the start grid needs no more samples
    tk = tw[keep][::sub]
    yk = yw[keep][::sub]
    for ds in np.linspace(0.0, 0.12, 13):
        t0 = thr_start - ds * D
        for zr in (0.0, 0.05, 0.15):
            om = math.pi / (thr_end + ds * D - t0)
            g = _model_linear(tk, np.array([t0, om, zr * om, 1.0]), dt)
            gg = float(g @ g)
            if gg <= 0:
                continue
            R = float(g @ yk) / gg
            r = yk - R * g
            cost = float(r @ r)
            if best is None or cost < best[0]:
                best = (cost, np.array([t0, om, zr * om, R]))
    if best is None:
        raise AnalysisError("no start for the pulse fit")
    th0 = best[1]
    steps = np.array([0.2 * dt, 1e-4 * th0[1], 1e-3 * th0[1], 1e-4 * max(peak, 1e-6)])

    def resid(th: FloatArray) -> FloatArray:
        return np.asarray((yw - _model_linear(tw, th, dt))[keep])

    th, _, _, _ = levenberg_marquardt(resid, th0, steps=steps, max_iter=40)
    return np.asarray(th, dtype=float)


def _fit_pedestal(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    thr: tuple[float, float, float],
) -> tuple[FloatArray, FloatArray, float]:
    """The free-end pedestal ``(tc, omega, sigma, c1, c2, ts, te)``, its Jacobian and cost.

    The shape (least squares inside the edges) and the edges (exact discrete scans,
    :func:`_scan_edge`) are refined in turn, then all together.
    """
    thr_start, thr_end, peak = thr
    D = thr_end - thr_start
    tc = thr_start
    ts, te = thr_start, thr_end
    # shape start: grid over omega with sigma = 0 and linear c1, c2 inside [ts, te]
    best: tuple[float, float] | None = None
    inside = keep & (tw >= ts) & (tw <= te)
    for wf in np.linspace(0.5, 1.2, 15):
        om = math.pi / D * wf
        A = np.stack([np.cos(om * (tw[inside] - tc)), np.sin(om * (tw[inside] - tc))], axis=1)
        c, *_ = np.linalg.lstsq(A, yw[inside], rcond=None)
        r = yw[inside] - A @ c
        cost = float(r @ r)
        if best is None or cost < best[0]:
            best = (cost, om)
    assert best is not None
    om = best[1]
    A = np.stack([np.cos(om * (tw[inside] - tc)), np.sin(om * (tw[inside] - tc))], axis=1)
    c, *_ = np.linalg.lstsq(A, yw[inside], rcond=None)
    shape = np.array([om, 0.0, float(c[0]), float(c[1])])
    sh_steps = np.array([1e-4 * om, 1e-3 * om, 1e-4 * max(peak, 1e-6), 1e-4 * max(peak, 1e-6)])
    for _ in range(4):
        ts_, te_ = ts, te

        def resid_shape(sh: FloatArray, ts_: float = ts_, te_: float = te_) -> FloatArray:
            th = np.array([tc, *sh, ts_, te_])
            return np.asarray((yw - _model_pedestal(tw, th, dt))[keep])

        shape, _, _, _ = levenberg_marquardt(resid_shape, shape, steps=sh_steps, max_iter=40)
        g = _shape(tw - tc, abs(float(shape[0])), float(shape[1]), float(shape[2]), float(shape[3]))
        hr = max(0.08 * D, 30 * dt)
        mid = 0.5 * (ts + te)
        ts = _scan_edge(tw, yw, g, keep, dt, ts, min(hr, mid - ts - dt), True)
        te = _scan_edge(tw, yw, g, keep, dt, te, min(hr, te - mid - dt), False)
        if abs(ts - ts_) < 0.01 * dt and abs(te - te_) < 0.01 * dt:
            break
    th0 = np.array([*shape, ts, te])
    steps = np.array([*sh_steps, 0.2 * dt, 0.2 * dt])

    def resid(x: FloatArray) -> FloatArray:
        return np.asarray((yw - _model_pedestal(tw, np.array([tc, *x]), dt))[keep])

    x, J, cost, _ = levenberg_marquardt(resid, th0, steps=steps, max_iter=20)
    return np.array([tc, *x]), J, cost


# --- the spring fit ---------------------------------------------------------------------


def _spring_from_shape(
    ts: float, tc: float, omega: float, sigma: float, c1: float, c2: float
) -> FloatArray:
    """``(ts, omega, sigma, P, A)`` of the spring model with the given shape at ``ts``."""
    tau = ts - tc
    e = math.exp(-sigma * tau)
    cs, sn = math.cos(omega * tau), math.sin(omega * tau)
    F0 = e * (c1 * cs + c2 * sn)
    dF0 = e * ((-sigma * c1 + omega * c2) * cs + (-sigma * c2 - omega * c1) * sn)
    w0s = omega * omega + sigma * sigma
    A = (dF0 + 2.0 * sigma * F0) / w0s
    return np.array([ts, omega, sigma, F0 - 2.0 * sigma * A, abs(A) + 1e-12])


def _spring_matching_end(th: FloatArray, te: float) -> FloatArray:
    """``th`` with its force at lift-off kept and ``P / A`` moved so that it ends at ``te``."""
    ts, om, sg, P, A = (float(v) for v in th)
    F0 = P + 2.0 * sg * A
    if F0 <= 0 or te <= ts or sg <= 0:
        return th
    # A from 0 (all preload) to F0 / (2 sigma) (no preload): the duration on a grid
    a = F0 / (2.0 * sg) * np.geomspace(1e-4, 1.0, 400)
    D = _spring_durations(om, sg, (F0 - 2.0 * sg * a) / a)
    j = int(np.argmin(np.abs(D - (te - ts))))
    return np.array([ts, om, sg, F0 - 2.0 * sg * float(a[j]), float(a[j])])


def _r_scan(tk: FloatArray, yk: FloatArray, th: FloatArray) -> FloatArray:
    """The best ``(P, A)`` at fixed ``(ts, omega, sigma)``: a scan over ``r = P / A``.

    For a fixed ratio the model is ``A (r G1 + G2)`` up to the end that the ratio implies,
    so ``A`` is linear least squares (cumulative sums, hard edges); the ratio is scanned.
    """
    ts, om, sg, P, A = (float(v) for v in th)
    om = abs(om)
    w0s = om * om + sg * sg
    sel = tk >= ts
    tau = tk[sel] - ts
    yy = yk[sel]
    e = np.exp(-sg * tau)
    cs, sn = np.cos(om * tau), np.sin(om * tau)
    g1 = e * (cs - (sg / om) * sn)
    g2 = e * (2.0 * sg * cs + ((w0s - 2.0 * sg * sg) / om) * sn)

    def cum(v: FloatArray) -> FloatArray:
        return np.concatenate([[0.0], np.cumsum(v)])

    sy1, sy2, s11, s12, s22 = cum(yy * g1), cum(yy * g2), cum(g1 * g1), cum(g1 * g2), cum(g2 * g2)
    r_hat = max(P, 0.0) / max(A, 1e-300)
    r = np.unique(
        np.concatenate(
            [
                np.linspace(0.0, max(4.0 * r_hat, 20.0), R_SCAN_POINTS),
                r_hat * np.linspace(0.8, 1.2, 81),
            ]
        )
    )
    j = np.searchsorted(tau, _spring_durations(om, sg, r))
    syg = r * sy1[j] + sy2[j]
    sgg = r * r * s11[j] + 2.0 * r * s12[j] + s22[j]
    ok = (sgg > 0) & (syg > 0)
    if not ok.any():
        return th
    gain = np.where(ok, syg * syg / np.where(ok, sgg, 1.0), -np.inf)
    k = int(np.argmax(gain))
    a_new = float(syg[k] / sgg[k])
    return np.array([ts, om, sg, float(r[k]) * a_new, a_new])


@dataclass(frozen=True)
class _SpringFit:
    """A spring-model fit: parameters, which are free, cost, and whether ``P`` may be > 0.

    ``preload`` False is the linear spring (``P`` held at 0); True with ``free[3]`` False
    is the preloaded model whose ``P`` ended on its bound 0.
    """

    th: FloatArray
    free: BoolArray
    cost: float
    preload: bool = True


def _fit_spring(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    starts: list[FloatArray],
    peak: float,
    linear_only: bool,
    zeta_prior: tuple[float, float] | None,
    noise: float,
) -> _SpringFit:
    """Fit the spring model from several starts; ``P`` held at 0 when it would go below.

    After each fit a scan over ``P / A`` at its ``(ts, omega, sigma)`` (:func:`_r_scan`)
    proposes a further start: a stop landing and a force zero can end the pulse nearly
    equally well, in different basins of the cost.
    """
    tk, yk = tw[keep], yw[keep]

    def residual(th: FloatArray) -> FloatArray:
        r = yk - _model_spring(tk, th, dt)
        if zeta_prior is None:
            return np.asarray(r)
        return np.concatenate([r, [_zeta_residual(th, zeta_prior, noise)]])

    def solve(th0: FloatArray, fixed_p: bool) -> _SpringFit:
        a_sc = max(abs(float(th0[4])), peak / max(abs(float(th0[1])), 1e-6))
        steps = np.array(
            [0.2 * dt, 1e-4 * abs(th0[1]), 1e-3 * abs(th0[1]), 1e-4 * max(peak, 1e-6), 1e-4 * a_sc]
        )
        free = np.ones(5, dtype=bool)
        if fixed_p:
            free[3] = False

        def res(x: FloatArray) -> FloatArray:
            th = th0.copy()
            th[free] = x
            return residual(th)

        x, _, cost, _ = levenberg_marquardt(res, th0[free], steps=steps[free], max_iter=60)
        th = th0.copy()
        th[free] = x
        th[1], th[4] = abs(th[1]), abs(th[4])
        return _SpringFit(th, free, cost, not linear_only)

    def fit_from(th0: FloatArray) -> _SpringFit:
        th0 = np.asarray(th0, dtype=float).copy()
        if linear_only:
            th0[3] = 0.0
            return solve(th0, True)
        f = solve(th0, False)
        if float(f.th[3]) < 0.0:
            th1 = f.th.copy()
            th1[3] = 0.0
            f = solve(th1, True)
        return f

    best: _SpringFit | None = None
    for th0 in starts:
        if zeta_prior is not None:
            z0 = zeta_prior[0]
            th0 = np.asarray(th0, dtype=float).copy()
            th0[2] = z0 / math.sqrt(max(1.0 - z0 * z0, 1e-6)) * abs(th0[1])
        f = fit_from(th0)
        if best is None or f.cost < best.cost:
            best = f
    assert best is not None
    if not linear_only:
        for _ in range(2):
            g = fit_from(_r_scan(tk, yk, best.th))
            if g.cost >= best.cost * (1.0 - 1e-9):
                break
            best = g
    return best


@dataclass(frozen=True)
class _FrictionFit:
    """A friction-model fit: ``th = (ts, w, sigma, P, A, f, d)``, which are free, and its cost."""

    th: FloatArray
    free: BoolArray
    cost: float


def _turn_step(
    tw: FloatArray, yw: FloatArray, keep: BoolArray, dt: float, fit: _SpringFit, noise: float
) -> float:
    """The step of the spring fit's residuals at its peak deflection, in standard errors.

    A guide's friction drops the force by ``2 f`` there, which a damped spring cannot follow:
    its residuals step from positive to negative across the turn. The mean residual over an
    eighth of the pulse on each side (outside the ramp of the drop) is compared.
    """
    ts, om, sg, P, A = (float(v) for v in fit.th)
    tau1, _ = _friction_turn(om, sg, P, A, 0.0)
    dur = _spring_end(om, sg, P, A)
    tk, yk = tw[keep], yw[keep]
    r = yk - _model_spring(tk, fit.th, dt)
    t1, h, gap = ts + tau1, dur / 8.0, 0.5 * TURN_EDGE_S
    before = (tk > t1 - gap - h) & (tk < t1 - gap)
    after = (tk > t1 + gap) & (tk < t1 + gap + h)
    nb, na = int(before.sum()), int(after.sum())
    if nb < 5 or na < 5:
        return 0.0
    s = max(_mad(r), noise)
    return float((r[before].mean() - r[after].mean()) / (s * math.sqrt(1.0 / nb + 1.0 / na)))


def _friction_starts(
    tk: FloatArray, yk: FloatArray, dt: float, shapes: list[FloatArray]
) -> list[FloatArray]:
    """Starts of the friction fit, from a grid around each spring shape ``(ts, w, sigma, P, A)``.

    The model is homogeneous of degree 1 in ``(P, A, f)`` (the turn and the end do not move
    when all forces scale), so for each grid point the scale is linear least squares: the
    grid is over ``w`` (+-12 %), the lift-off force against the momentum (x0.7-1.4), its share
    of friction and the damper's share of the losses. On at most 1500 samples; the best three
    points overall.
    """
    sub = max(1, tk.size // 1500)
    tt, yy = tk[::sub], yk[::sub]
    D0 = 0.5 * TURN_EDGE_S
    cands: list[tuple[float, FloatArray]] = []
    for th in shapes:
        ts, om, sg, P, A = (float(v) for v in th)
        jump = max(P, 0.0) + 2.0 * max(sg, 0.0) * A
        if not (jump > 0 and A > 0 and om > 0):
            continue
        for wf in np.linspace(0.88, 1.12, 9):
            w = om * wf
            for rf in (0.7, 1.0, 1.4):
                q = rf * jump / (om * A)  # lift-off force / (w A), kept as w moves
                for d_share in (0.0, 0.5):
                    sg0 = d_share * max(sg, 0.0)
                    for f_share in np.linspace(0.1, 1.0, 10):
                        Q = q * w  # for A = 1
                        rest = max(Q - 2.0 * sg0, 1e-9)
                        th0 = np.array(
                            [ts, w, sg0, rest * (1.0 - f_share), 1.0, rest * f_share, D0]
                        )
                        g = _model_friction(tt, th0, dt)
                        gg = float(g @ g)
                        if not gg > 0:
                            continue
                        c = float(g @ yy) / gg
                        if not c > 0:
                            continue
                        r = yy - c * g
                        th0[3:6] *= c
                        cands.append((float(r @ r), th0))
    cands.sort(key=lambda c: c[0])
    return [c[1] for c in cands[:3]]


def _fit_friction(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    springs: list[_SpringFit],
    peak: float,
    shapes: tuple[FloatArray, ...] = (),
) -> _FrictionFit | None:
    """Fit the friction model from the spring fits; None where no friction is found.

    Starts (:func:`_friction_starts`): each spring fit's shape, and the further ``shapes``
    ``(ts, w, sigma, P, A)`` (the pedestal's), with the force at lift-off split between the
    preload and the friction by a scan. ``P`` and
    ``sigma`` are held at 0 when they would go below; a fit whose friction is not positive,
    or that fits no better than the spring models, is the spring model itself.
    """
    tk, yk = tw[keep], yw[keep]
    om, A = float(springs[0].th[1]), float(springs[0].th[4])
    a_sc = max(abs(A), peak / max(abs(om), 1e-6))
    steps = np.array(
        [0.2 * dt, 1e-4 * abs(om), 1e-3 * abs(om), 1e-4 * max(peak, 1e-6), 1e-4 * a_sc,
         1e-4 * max(peak, 1e-6), 0.05 * TURN_EDGE_S]
    )  # fmt: skip

    def solve(th0: FloatArray, free: BoolArray) -> _FrictionFit:
        def res(x: FloatArray) -> FloatArray:
            th = th0.copy()
            th[free] = x
            return np.asarray(yk - _model_friction(tk, th, dt))

        x, _, cost, _ = levenberg_marquardt(res, th0[free], steps=steps[free], max_iter=60)
        th = th0.copy()
        th[free] = x
        th[1], th[4] = abs(th[1]), abs(th[4])
        return _FrictionFit(th, free, cost)

    def fit_from(th0: FloatArray) -> _FrictionFit:
        free = np.ones(7, dtype=bool)
        fit = solve(th0, free)
        for i in (3, 2, 6):  # P, sigma, the delay: on their bound 0
            if float(fit.th[i]) < 0.0:
                th1 = fit.th.copy()
                th1[i] = 0.0
                free = free.copy()
                free[i] = False
                fit = solve(th1, free)
        return fit

    best: _FrictionFit | None = None
    for th0 in _friction_starts(tk, yk, dt, [sp.th for sp in springs] + list(shapes)):
        f = fit_from(th0)
        if best is None or f.cost < best.cost:
            best = f
    if best is None or not float(best.th[5]) > 0:
        return None
    if not best.cost < min(sp.cost for sp in springs):
        return None
    return best


def _zeta_residual(th: FloatArray, zeta_prior: tuple[float, float], noise: float) -> float:
    """The damping-ratio prior as one residual, in noise units."""
    om, sg = abs(float(th[1])) + 1e-9, float(th[2])
    return noise * (sg / math.hypot(om, sg) - zeta_prior[0]) / zeta_prior[1]


# --- edge posteriors --------------------------------------------------------------------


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


#: Seed of the (reproducible) Monte Carlo draws of the shape.
_DRAW_SEED = 20261201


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


# --- candidates and the choice ------------------------------------------------------------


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
    keep = np.abs(resid) <= 6.0 * max(_mad(resid), noise)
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
