"""The pulse models: their force shapes and the closed forms of their ends.

Four kinds (:class:`PulseModel`, the fitted pulse): the linear spring (``th = (t0, omega,
sigma, R)``, ending where the force returns to zero), the preloaded spring (``th = (ts,
omega, sigma, P, A)``, ending where the tip lands on its stop or the force returns to zero:
:func:`_spring_end`, the scalar form of :func:`dockfit.theory.pretensioned_spring_impact`
with ``mu = 1``), the spring with the Coulomb friction of the probe's guide (``th = (ts,
omega, sigma, P, A, f, d)``: the force drops by ``2 f`` at the peak deflection,
:func:`_friction_end`) and the free-end pedestal (``th = (tc, omega, sigma, c1, c2, ts,
te)``). Each ``_model_*`` is the shape times soft edges one sample interval wide. The
physics is in :mod:`dockfit.analysis.pulse`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["PulseModel"]

FloatArray = NDArray[np.float64]

#: Width of the (small) start edge of the linear-spring start grid, s.
LINEAR_EDGE_S = 0.004
#: Width of the friction model's force drop at the peak deflection, s: the drop is spread
#: over the probe's stick (and the contact's compliance) in the physics, and a ramp keeps the
#: cost smooth in the turn time (centred, so unbiased).
TURN_EDGE_S = 0.003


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
