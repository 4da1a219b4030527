"""Exact piecewise-linear simulator of the 1-D Chaser / probe tip / Target impact (eqs. 4-7).

Between mode switches (probe-drogue contact on/off, and with a pretensioned spring the
tip on its stop or lifted) the system is linear (affine with the preload). Each phase is
solved exactly in relative coordinates:

* the centre of mass of the three bodies moves uniformly (all forces are internal);
* ``s = x_c - x_pt`` is the probe deflection (tip behind its rest position when > 0);
* ``delta = x_pt - x_t`` is the contact penetration (contact only when > 0).

In contact the relative state ``(s, delta, s', delta')`` obeys a 4x4 affine system (solved
by an eigen-decomposition, or the matrix exponential when that is ill-conditioned); in
free flight the Chaser-base/tip oscillator ``(s, s')`` is a 2x2 system solved in closed
form (robust at critical damping) and the gap between the Chaser centre of mass and the
Target is linear in time; with the tip stuck on its stop ``s = 0`` and contact is a 2x2
system of the two-body mass.

Switches are located by scanning the exact solution on a grid whose step is bounded by
the periods / time constants of the modes that are still significant (growing
geometrically from the phase start so fast transients are resolved), with a cubic Hermite
guard for near-grazing, and refined with Brent's method to ~1e-14 s. Free flight ends
("separation is final") when the Chaser centre of mass recedes from the Target and the gap
exceeds a bound on the tip's forward excursion (the energy of the probe oscillator cannot
increase in free flight; with a pretension stop the tip is never ahead of its rest position),
which proves that no further contact is possible.

All quantities are SI. The public entry point is :func:`dockfit.sim.simulate`.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import AnalysisError
from dockfit.sim.model import Model, _contact_matrix, resolve_model

__all__ = [
    "STATE_NAMES",
    "Model",
    "Phase",
    "Trajectory",
    "resolve_model",
    "run_checked",
    "run_exact",
    "run_exact_checked",
]

FArr = NDArray[np.float64]
_T = TypeVar("_T")

#: Order of the physical state vector.
STATE_NAMES: tuple[str, ...] = ("x_c", "v_c", "x_pt", "v_pt", "x_t", "v_t")

_EFOLDS = 40.0  # a mode decayed by e**-40 relative to its start no longer shapes the events
_GROWTH = 0.15  # geometric growth of the scan step from the phase start
_HFRAC = math.pi / 4.0  # scan step <= (pi/4) / |lambda| of every significant mode
_CHUNK = 96
_MAX_EVENTS = 20000
_COND_MAX = 1e8


# --------------------------------------------------------------------------------------
# exact propagators
# --------------------------------------------------------------------------------------


class _Prop2:
    """Exact solution of ``w' = A w + f`` for a 2x2 ``A`` (closed form, robust at ``d = 0``)."""

    def __init__(self, A: FArr, f: FArr, w0: FArr) -> None:
        self.A = A
        self.w_eq = -np.linalg.solve(A, f) if np.any(f) else np.zeros(2)
        u = w0 - self.w_eq
        a = 0.5 * (A[0, 0] + A[1, 1])
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        d = a * a - det
        self.a = a
        self.d = d
        self.q = math.sqrt(abs(d))
        self.u = u
        self.v = (A - a * np.eye(2)) @ u
        if d >= 0:
            self.lam = np.array([a + self.q, a - self.q], dtype=complex)
        else:
            self.lam = np.array([a + 1j * self.q, a - 1j * self.q])

    def __call__(self, tau: FArr) -> FArr:
        a, q = self.a, self.q
        if self.d > 0:
            ep = np.exp((a + q) * tau)
            em = np.exp((a - q) * tau)
            E1 = 0.5 * (ep + em)
            E2 = ep * (-np.expm1(-2.0 * q * tau)) / (2.0 * q)
        elif self.d < 0:
            ea = np.exp(a * tau)
            E1 = ea * np.cos(q * tau)
            E2 = ea * tau * np.sinc(q * tau / np.pi)
        else:
            ea = np.exp(a * tau)
            E1 = ea
            E2 = ea * tau
        out = self.w_eq[:, None] + np.outer(self.u, E1) + np.outer(self.v, E2)
        return np.asarray(out, dtype=float)


class _PropN:
    """Exact solution of ``w' = A w + f`` (eigen-decomposition, ``expm`` when ill-conditioned)."""

    def __init__(self, A: FArr, f: FArr, w0: FArr) -> None:
        self.A = A
        self.w_eq = -np.linalg.solve(A, f) if np.any(f) else np.zeros(A.shape[0])
        u = w0 - self.w_eq
        self.u = u
        lam, V = np.linalg.eig(A)
        self.lam = lam
        self.use_eig = bool(np.linalg.cond(V) < _COND_MAX)
        if self.use_eig:
            self.Vc = V * np.linalg.solve(V, u.astype(complex))[None, :]

    def __call__(self, tau: FArr) -> FArr:
        if self.use_eig:
            E = np.exp(np.outer(self.lam, tau))
            res: FArr = self.w_eq[:, None] + (self.Vc @ E).real
            return res
        from scipy.linalg import expm

        Ph = expm(self.A[None, :, :] * tau[:, None, None])
        return self.w_eq[:, None] + (Ph @ self.u).T


@dataclass
class Phase:
    """One phase of constant mode, solved exactly from its start.

    Parameters
    ----------
    model : Model
        The linear model.
    t0 : float
        Start time, s.
    y0 : ndarray, shape (6,)
        Physical state at ``t0`` (order :data:`STATE_NAMES`).
    contact : bool
        Probe-drogue contact.
    stuck : bool
        Tip at rest on the base: on its pretension stop (``s = s' = 0``), or held by the
        probe's friction at the deflection it had when it stopped sliding (``s' = 0``).
    sigma : int, optional
        Sliding direction of a tip that is not stuck, with friction: ``+1`` while ``s' > 0``,
        ``-1`` while ``s' < 0`` (the friction adds ``sigma * friction`` to the probe force);
        0 without friction or when stuck.
    t1 : float, optional
        End time, s (set when the next phase starts; ``inf`` for the last one).
    _prop : object, optional
        Internal propagator (built from the other fields).
    """

    model: Model
    t0: float
    y0: FArr
    contact: bool
    stuck: bool
    sigma: int = 0
    t1: float = math.inf
    _prop: _Prop2 | _PropN | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        m = self.model
        y = np.asarray(self.y0, dtype=float)
        xc, vc, xp, vp, xt, vt = y
        self.X0 = (m.m_c * xc + m.m_pt * xp + m.m_t * xt) / m.M
        self.V = (m.m_c * vc + m.m_pt * vp + m.m_t * vt) / m.M
        s0, sd0 = xc - xp, vc - vp
        d0, dd0 = xp - xt, vp - vt
        if self.stuck:
            # on the stop s = 0; held by friction, the deflection stays what it was
            s0 = s0 if m.friction > 0 else 0.0
            sd0 = 0.0
        self.s0, self.sd0, self.d0, self.dd0 = s0, sd0, d0, dd0
        r = m.m_c / m.M_c
        self.g0 = d0 + r * s0  # Chaser-CM to Target gap
        self.gd = dd0 + r * sd0
        P = m.preload + self.sigma * m.friction  # constant part of the probe force, N
        self.P = P
        if self.contact and not self.stuck:
            A, f = _contact_matrix(m, P)
            self._prop = _PropN(A, f, np.array([s0, d0, sd0, dd0]))
        elif self.contact and self.stuck:
            A = np.array([[0.0, 1.0], [-m.k_i / m.mu_2, -m.b_i / m.mu_2]])
            self._prop = _Prop2(A, np.zeros(2), np.array([d0, dd0]))
        elif not self.stuck:
            A = np.array([[0.0, 1.0], [-m.k_p / m.mu_c, -m.k_d / m.mu_c]])
            f = np.array([0.0, -P / m.mu_c])
            self._prop = _Prop2(A, f, np.array([s0, sd0]))
        else:
            self._prop = None

    # -- modes ---------------------------------------------------------------------------
    @property
    def eigenvalues(self) -> NDArray[np.complex128]:
        """Eigenvalues of the phase's relative dynamics, 1/s.

        Returns
        -------
        ndarray of complex
            Empty for the stuck free flight (uniform motion).
        """
        if self._prop is None:
            return np.zeros(0, dtype=complex)
        return np.asarray(self._prop.lam, dtype=complex)

    def rel(self, tau: FArr) -> tuple[FArr, FArr, FArr, FArr]:
        """Relative state ``(s, delta, s', delta')`` at times ``tau`` after the phase start.

        Parameters
        ----------
        tau : ndarray
            Times since ``t0``, s (>= 0).

        Returns
        -------
        s, delta, sd, dd : ndarray
            Deflection (m), penetration (m) and their rates (m/s).
        """
        tau = np.asarray(tau, dtype=float)
        r = self.model.m_c / self.model.M_c
        z = np.zeros_like(tau)
        if self.contact and not self.stuck:
            assert self._prop is not None
            w = self._prop(tau)
            return w[0], w[1], w[2], w[3]
        if self.contact:
            assert self._prop is not None
            w = self._prop(tau)
            return z + self.s0, w[0], z, w[1]
        gap = self.g0 + self.gd * tau
        if self.stuck:
            return z + self.s0, gap - r * self.s0, z, z + self.gd
        assert self._prop is not None
        w = self._prop(tau)
        return w[0], gap - r * w[0], w[1], self.gd - r * w[1]

    def forces(self, s: FArr, d: FArr, sd: FArr, dd: FArr) -> tuple[FArr, FArr]:
        """Contact force ``F_i`` and probe force ``F_c`` for relative states of this phase.

        Parameters
        ----------
        s, d, sd, dd : ndarray
            Relative state (see :meth:`rel`).

        Returns
        -------
        F_i, F_c : ndarray
            Contact force on the tip (N, pushes it back) and force of the base on the tip
            (N, net of spring, damper, friction and stop).
        """
        m = self.model
        Fi = m.k_i * d + m.b_i * dd if self.contact else np.zeros_like(d)
        Fc = Fi * (m.m_c / m.M_c) if self.stuck else m.k_p * s + m.k_d * sd + m.gamma * Fi + self.P
        return Fi, Fc

    def accel(self, s: FArr, d: FArr, sd: FArr, dd: FArr) -> tuple[FArr, FArr]:
        """Second derivatives ``(s'', delta'')`` for relative states of this phase.

        Parameters
        ----------
        s, d, sd, dd : ndarray
            Relative state.

        Returns
        -------
        sdd, ddd : ndarray
            m/s².
        """
        m = self.model
        Fi, Fc = self.forces(s, d, sd, dd)
        if self.stuck:
            return np.zeros_like(d), -Fi / m.mu_2
        return -Fc / m.mu_c + Fi / m.m_pt, Fc / m.m_pt - Fi * (1.0 / m.m_pt + 1.0 / m.m_t)

    def states(self, tau: FArr) -> FArr:
        """Physical states at times ``tau`` after the phase start.

        Parameters
        ----------
        tau : ndarray
            Times since ``t0``, s.

        Returns
        -------
        ndarray, shape (6, n)
            Rows in :data:`STATE_NAMES` order.
        """
        m = self.model
        tau = np.asarray(tau, dtype=float)
        s, d, sd, dd = self.rel(tau)
        X = self.X0 + self.V * tau
        xt = X - (m.M_c * d + m.m_c * s) / m.M
        vt = self.V - (m.M_c * dd + m.m_c * sd) / m.M
        xp = xt + d
        vp = vt + dd
        return np.vstack([xp + s, vp + sd, xp, vp, xt, vt])


# --------------------------------------------------------------------------------------
# events
# --------------------------------------------------------------------------------------

# An event function maps (phase, s, d, sd, dd, sdd, ddd) -> (g, g'); the event is g
# crossing zero upward (negative before).
_EvFn = Callable[[Phase, FArr, FArr, FArr, FArr, FArr, FArr], tuple[FArr, FArr]]


def _ev_contact_end(
    ph: Phase, s: FArr, d: FArr, sd: FArr, dd: FArr, sdd: FArr, ddd: FArr
) -> tuple[FArr, FArr]:
    m = ph.model
    return -(m.k_i * d + m.b_i * dd), -(m.k_i * dd + m.b_i * ddd)


def _ev_contact_start(
    ph: Phase, s: FArr, d: FArr, sd: FArr, dd: FArr, sdd: FArr, ddd: FArr
) -> tuple[FArr, FArr]:
    m = ph.model
    g1, g1d = m.k_i * d, m.k_i * dd
    g2, g2d = m.k_i * d + m.b_i * dd, m.k_i * dd + m.b_i * ddd
    use1 = g1 <= g2
    return np.where(use1, g1, g2), np.where(use1, g1d, g2d)


def _ev_stop_hit(
    ph: Phase, s: FArr, d: FArr, sd: FArr, dd: FArr, sdd: FArr, ddd: FArr
) -> tuple[FArr, FArr]:
    return -s, -sd


def _ev_stop_lift(
    ph: Phase, s: FArr, d: FArr, sd: FArr, dd: FArr, sdd: FArr, ddd: FArr
) -> tuple[FArr, FArr]:
    m = ph.model
    thr = (m.preload + m.friction) * m.M_c / m.m_c
    return m.k_i * d + m.b_i * dd - thr, m.k_i * dd + m.b_i * ddd


def _ev_slide_end(
    ph: Phase, s: FArr, d: FArr, sd: FArr, dd: FArr, sdd: FArr, ddd: FArr
) -> tuple[FArr, FArr]:
    return -ph.sigma * sd, -ph.sigma * sdd


def _ev_slip(
    ph: Phase, s: FArr, d: FArr, sd: FArr, dd: FArr, sdd: FArr, ddd: FArr
) -> tuple[FArr, FArr]:
    m = ph.model
    a = m.m_c / m.M_c - m.gamma
    D = a * (m.k_i * d + m.b_i * dd) - (m.k_p * s + m.preload)
    sg = np.where(D >= 0, 1.0, -1.0)
    return np.abs(D) - m.friction, sg * a * (m.k_i * dd + m.b_i * ddd)


def _at_stop(ph: Phase) -> bool:
    return ph.model.pretension and ph.s0 == 0.0


def _events_for(ph: Phase) -> list[tuple[str, _EvFn]]:
    ev: list[tuple[str, _EvFn]] = []
    if ph.contact:
        ev.append(("contact_end", _ev_contact_end))
    else:
        ev.append(("contact_start", _ev_contact_start))
    m = ph.model
    if ph.stuck:
        if ph.contact:
            if _at_stop(ph):
                ev.append(("stop_lift", _ev_stop_lift))
            elif m.friction > 0:
                ev.append(("slip", _ev_slip))
    else:
        if m.pretension:
            ev.append(("stop_hit", _ev_stop_hit))
        if m.friction > 0:
            ev.append(("slide_end", _ev_slide_end))
    return ev


def _eval_events(
    ph: Phase, evs: Sequence[tuple[str, _EvFn]], tau: FArr
) -> tuple[FArr, FArr, tuple[FArr, FArr, FArr, FArr]]:
    s, d, sd, dd = ph.rel(tau)
    sdd, ddd = ph.accel(s, d, sd, dd)
    G = np.empty((len(evs), tau.size))
    Gd = np.empty_like(G)
    for j, (_, fn) in enumerate(evs):
        G[j], Gd[j] = fn(ph, s, d, sd, dd, sdd, ddd)
    return G, Gd, (s, d, sd, dd)


def _final_bound(ph: Phase, s: FArr, d: FArr, sd: FArr) -> FArr:
    """Upper bound of the future penetration in free flight (< 0 proves final separation)."""
    m = ph.model
    r = m.m_c / m.M_c
    gap = d + r * s
    if m.pretension:
        return gap  # s >= 0 always: the tip is never ahead of its rest position
    E = 0.5 * m.mu_c * sd * sd + 0.5 * m.k_p * s * s
    return gap + r * np.sqrt(2.0 * E / m.k_p)


class _Grid:
    """Scan grid of one phase: step bounded by the significant modes' time scales.

    The step at ``tau`` is ``min(max(GROWTH tau, h_min), h_sig(tau))`` where ``h_sig`` is
    ``(pi/4)/|lambda|`` minimised over the modes not yet decayed by ``EFOLDS`` e-folds.
    """

    def __init__(self, lam: NDArray[np.complex128], scale: float) -> None:
        mag = np.abs(lam)
        keep = mag > 0
        mags = [float(x) for x in mag[keep]]
        rates = [float(x) for x in np.abs(lam.real)[keep]]
        fast = max(mags) if mags else 1.0 / scale
        self.h_min = 0.05 / fast
        # thresholds (tau beyond which a mode is insignificant) and suffix minima of h
        pairs = sorted(
            ((_EFOLDS / r if r > 0 else math.inf), _HFRAC / mg)
            for r, mg in zip(rates, mags, strict=True)
        )
        self.thr = [p[0] for p in pairs]
        suf = [math.inf] * (len(pairs) + 1)
        for i in range(len(pairs) - 1, -1, -1):
            suf[i] = min(suf[i + 1], pairs[i][1])
        self.suf = suf
        self.tau = 0.0

    def next_chunk(self, n: int) -> FArr:
        out = [0.0] * n
        t = self.tau
        thr, suf, h_min = self.thr, self.suf, self.h_min
        j = bisect.bisect_right(thr, t)
        for i in range(n):
            while j < len(thr) and thr[j] <= t:
                j += 1
            h = _GROWTH * t
            if h < h_min:
                h = h_min
            if h > suf[j]:
                h = suf[j]
            t = t + h
            out[i] = t
        self.tau = t
        return np.array(out)


def _refine(ph: Phase, fn: _EvFn, a: float, b: float) -> float:
    from dockfit._optimize import brent_root

    def g(t: float) -> float:
        ta = np.array([t])
        s, d, sd, dd = ph.rel(ta)
        sdd, ddd = ph.accel(s, d, sd, dd)
        return float(fn(ph, s, d, sd, dd, sdd, ddd)[0][0])

    ga = g(a)
    if ga >= 0:
        return a
    gb = g(b)
    if gb < 0:  # round-off at a grazing root: take the bracket end
        return b
    return brent_root(g, a, b, xtol=1e-14, rtol=1e-15, maxiter=200)


def _hermite_suspect(ga: float, gb: float, da: float, db: float, h: float) -> bool:
    """True if the cubic Hermite interpolant on an interval with ga, gb < 0 reaches >= 0."""
    if not (da > 0 and db < 0):
        return False
    x = np.linspace(0.0, 1.0, 33)
    h00 = 2 * x**3 - 3 * x**2 + 1
    h10 = x**3 - 2 * x**2 + x
    h01 = -2 * x**3 + 3 * x**2
    h11 = x**3 - x**2
    c = h00 * ga + h10 * h * da + h01 * gb + h11 * h * db
    return bool(np.max(c) >= 0.1 * max(ga, gb))


@dataclass
class _ScanResult:
    tau: float
    kind: str
    grid_tau: FArr
    grid_fi: FArr


def _scan(ph: Phase, scale: float, *, proven: bool = False) -> _ScanResult:
    """Find the first switch of a phase (or the proof of final separation).

    With ``proven`` (final separation already proven, tip lifted off its stop) only the
    stop hit is looked for: contact is impossible.
    """
    evs = _events_for(ph)
    if proven:
        evs = [e for e in evs if e[0] in ("stop_hit", "slide_end")]
    grid = _Grid(ph.eigenvalues, scale)
    lam_mag = np.abs(ph.eigenvalues)
    slow = float(lam_mag[lam_mag > 0].min()) if np.any(lam_mag > 0) else 1.0 / scale
    horizon = 1e3 * 2 * math.pi / slow + 1e3 * scale
    prev_tau = 0.0
    prev_G: FArr | None = None
    prev_Gd: FArr | None = None
    taus: list[FArr] = []
    fis: list[FArr] = []
    while True:
        tau = grid.next_chunk(_CHUNK)
        G, Gd, (s, d, sd, dd) = _eval_events(ph, evs, tau)
        if ph.contact:
            taus.append(tau)
            fis.append(ph.model.k_i * d + ph.model.b_i * dd)
        all_tau = np.concatenate([[prev_tau], tau])
        best: tuple[float, str] | None = None
        for j, (kind, fn) in enumerate(evs):
            g = G[j]
            hit = np.flatnonzero(g >= 0)
            k = int(hit[0]) if hit.size else -1
            cand: tuple[float, float] | None = None
            # Hermite guard on the intervals before the first sign change
            lim = k if k >= 0 else g.size
            if prev_G is not None and prev_Gd is not None:
                gprev, dprev = (
                    np.concatenate([[prev_G[j]], g]),
                    np.concatenate([[prev_Gd[j]], Gd[j]]),
                )
            else:
                gprev = np.concatenate([[-1.0], g])
                dprev = np.concatenate([[0.0], Gd[j]])
            sus = np.flatnonzero((dprev[:lim] > 0) & (dprev[1 : lim + 1] < 0))
            for i in sus:
                if i == 0 and prev_G is None:
                    continue
                a_, b_ = all_tau[i], all_tau[i + 1]
                if _hermite_suspect(gprev[i], gprev[i + 1], dprev[i], dprev[i + 1], b_ - a_):
                    sub = np.linspace(a_, b_, 33)[1:-1]
                    gs = _eval_events(ph, [evs[j]], sub)[0][0]
                    hs = np.flatnonzero(gs >= 0)
                    if hs.size:
                        lo = a_ if hs[0] == 0 else sub[hs[0] - 1]
                        cand = (lo, sub[hs[0]])
                        break
            if cand is None and k >= 0:
                if k == 0 and prev_G is None:
                    # event sign already at the first grid point: find a point before it
                    lo = tau[0]
                    found = False
                    for _ in range(80):
                        lo *= 0.25
                        if _eval_events(ph, [evs[j]], np.array([lo]))[0][0, 0] < 0:
                            found = True
                            break
                    cand = (lo, tau[0]) if found else (0.0, 0.0)
                else:
                    cand = (all_tau[k], tau[k])
            if cand is not None:
                t_ev = cand[0] if cand[0] == cand[1] else _refine(ph, fn, cand[0], cand[1])
                if best is None or t_ev < best[0]:
                    best = (t_ev, kind)
        if not ph.contact and (ph.gd <= 0) and not proven:
            fb = _final_bound(ph, s, d, sd)
            fin = np.flatnonzero(fb < 0)
            if fin.size and (best is None or best[0] > tau[fin[0]]):
                return _ScanResult(float(tau[fin[0]]), "final", _cat(taus), _cat(fis))
        if best is not None:
            return _ScanResult(best[0], best[1], _cat(taus), _cat(fis))
        prev_tau, prev_G, prev_Gd = float(tau[-1]), G[:, -1], Gd[:, -1]
        if tau[-1] > horizon:
            if ph.contact:
                raise AnalysisError(
                    "the simulated contact never ends (the bodies stay pressed together); "
                    "check the stiffness and damping parameters"
                )
            raise AnalysisError(
                "the simulated bodies neither separate nor touch again within the horizon; "
                "check the parameters"
            )


def _cat(xs: list[FArr]) -> FArr:
    return np.concatenate(xs) if xs else np.zeros(0)


# --------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------


@dataclass
class Trajectory:
    """Exact piecewise solution: the phases and the switch events.

    Attributes
    ----------
    model : Model
        The linear model.
    u0 : float
        Closing speed, m/s.
    phases : list of Phase
        Consecutive phases from ``t = 0``; the last one extends to infinity.
    events : list of (float, str)
        Switch times (s) and kinds.
    peak_force : float
        Maximum contact force, N.
    peak_force_time : float
        Its time, s.
    """

    model: Model
    u0: float
    phases: list[Phase]
    events: list[tuple[float, str]]
    peak_force: float = 0.0
    peak_force_time: float = 0.0

    def evaluate(self, t: FArr) -> dict[str, FArr]:
        """Exact states and forces at arbitrary times.

        Parameters
        ----------
        t : array_like
            Times, s (any order; ``t < 0`` is the free approach).

        Returns
        -------
        dict
            ``x_c, v_c, x_pt, v_pt, x_t, v_t`` (m, m/s), ``F_i, F_c`` (N), and ``t``.
        """
        t = np.asarray(t, dtype=float).ravel()
        out = np.zeros((8, t.size))
        pre = t < 0
        if np.any(pre):
            tp = t[pre]
            out[0, pre] = self.u0 * tp
            out[1, pre] = self.u0
            out[2, pre] = self.u0 * tp
            out[3, pre] = self.u0
        starts = np.array([p.t0 for p in self.phases])
        idx = np.searchsorted(starts, t, side="right") - 1
        for i in np.unique(idx[~pre]):
            sel = (idx == i) & ~pre
            ph = self.phases[int(i)]
            tau = t[sel] - ph.t0
            out[:6, sel] = ph.states(tau)
            s, d, sd, dd = ph.rel(tau)
            Fi, Fc = ph.forces(s, d, sd, dd)
            out[6, sel], out[7, sel] = Fi, Fc
        keys = (*STATE_NAMES, "F_i", "F_c")
        res = {k: out[j] for j, k in enumerate(keys)}
        res["t"] = t
        return res

    @property
    def contact_intervals(self) -> FArr:
        """Contact intervals, shape (k, 2), s."""
        st = [t for t, k in self.events if k == "contact_start"]
        en = [t for t, k in self.events if k == "contact_end"]
        return np.array(list(zip(st, en, strict=False)), dtype=float).reshape(-1, 2)

    @property
    def final_state(self) -> FArr:
        """State at the start of the last (final free-flight) phase."""
        return np.asarray(self.phases[-1].y0, dtype=float)


def _merge(m: Model, y: FArr) -> FArr:
    """Perfectly plastic tip-stop impact: base and tip velocities merge (momentum exact)."""
    y = y.copy()
    v = (m.m_c * y[1] + m.m_pt * y[3]) / m.M_c
    # put the tip exactly on its stop, keeping the Chaser centre of mass
    xcm = (m.m_c * y[0] + m.m_pt * y[2]) / m.M_c
    y[0] = y[2] = xcm
    y[1] = y[3] = v
    return y


def _lift_now(m: Model, y: FArr) -> bool:
    """Whether a stuck tip in contact lifts off at once (force beyond preload and friction)."""
    d, dd = y[2] - y[4], y[3] - y[5]
    Fi = m.k_i * d + m.b_i * dd
    return bool(Fi * m.m_c / m.M_c > m.preload + m.friction)


def _hold(m: Model, y: FArr, contact: bool) -> tuple[bool, int]:
    """Coulomb's law for a tip at rest on the base: held (True, 0) or sliding (False, sign).

    The friction must supply ``D = (m_c/M_c - gamma) F_i - k_p s - preload`` (N) to keep
    the tip moving with the base; it holds while ``|D| <= friction`` (on the stop the stop
    takes any ``D < 0``), else the tip slides the way ``D`` pushes it (``D > 0``: back).
    """
    s = y[0] - y[2]
    on_stop = m.pretension and s == 0.0
    D = _hold_force(m, y, contact)
    f = m.friction
    if abs(D) <= f or (on_stop and D < 0):
        return True, 0
    return False, (1 if D > 0 else -1)


def _hold_force(m: Model, y: FArr, contact: bool) -> float:
    """The force ``D`` (N) the friction must supply to hold a tip at rest (see :func:`_hold`)."""
    s = y[0] - y[2]
    Fi = m.k_i * (y[2] - y[4]) + m.b_i * (y[3] - y[5]) if contact else 0.0
    return float((m.m_c / m.M_c - m.gamma) * Fi - (m.k_p * s + m.preload))


def _stop_sliding(m: Model, y: FArr) -> FArr:
    """Tip and base at one velocity (momentum kept), positions unchanged: ``s' = 0``."""
    y = y.copy()
    v = (m.m_c * y[1] + m.m_pt * y[3]) / m.M_c
    y[1] = y[3] = v
    return y


def run_exact(model: Model, u0: float) -> Trajectory:
    """Run the exact piecewise simulation from first contact to final separation.

    Parameters
    ----------
    model : Model
        The linear model.
    u0 : float
        Closing speed at first contact, m/s.

    Returns
    -------
    Trajectory
        Phases, events and the peak contact force.
    """
    m = model
    scale = math.pi * math.sqrt(m.mu_2 / m.k_p)
    y = np.array([0.0, u0, 0.0, u0, 0.0, 0.0])
    contact = True
    stuck = m.pretension
    sigma = 0
    fric = m.friction > 0
    events: list[tuple[float, str]] = [(0.0, "contact_start")]
    if stuck and _lift_now(m, y):
        stuck = False
        sigma = 1 if fric else 0
        events.append((0.0, "stop_lift"))
    elif fric and not stuck:
        stuck, sigma = _hold(m, y, contact)  # the tip starts at rest on the base
    t = 0.0
    phases: list[Phase] = []
    peak, peak_t = 0.0, 0.0
    proven = False
    while True:
        ph = Phase(m, t, y, contact, stuck, sigma)
        if phases:
            phases[-1].t1 = t
        phases.append(ph)
        if ph.contact:
            Fi0 = m.k_i * ph.d0 + m.b_i * ph.dd0
            if Fi0 > peak:
                peak, peak_t = Fi0, t
        if proven and stuck:
            break  # tip back on its stop, separation proven: uniform motion from here on
        res = _scan(ph, scale, proven=proven)
        if ph.contact and res.grid_fi.size:
            valid = res.grid_tau <= res.tau
            if np.any(valid):
                k = int(np.argmax(np.where(valid, res.grid_fi, -np.inf)))
                if res.grid_fi[k] > peak:
                    tp, fp = _refine_peak(ph, res.grid_tau, k, res.tau)
                    if fp > peak:
                        peak, peak_t = fp, t + tp
        if res.kind == "final":
            if (m.pretension or fric) and not stuck:
                # no contact is possible any more, but the lifted tip still returns to its
                # stop (or, with friction, comes to rest): follow it there so the last phase
                # is exact for all later times
                proven = True
                phases.pop()
                continue
            break
        tau = res.tau
        y = ph.states(np.array([tau]))[:, 0]
        t = t + tau
        kind = res.kind
        events.append((t, kind))
        if kind == "contact_end":
            contact = False
        elif kind == "contact_start":
            contact = True
        elif kind == "stop_lift":
            stuck = False
            sigma = 1 if fric else 0
        elif kind == "slip":
            stuck, sigma = _hold(m, y, contact)
            if stuck:  # round-off at the threshold: it slips the way the force pushes
                sigma = 1 if _hold_force(m, y, contact) >= 0 else -1
                stuck = False
        elif kind == "slide_end":
            y = _stop_sliding(m, y)
            stuck, sigma = _hold(m, y, contact)
        elif kind == "stop_hit":
            y = _merge(m, y)
            stuck = True
            sigma = 0
            if contact and m.k_i * (y[2] - y[4]) + m.b_i * (y[3] - y[5]) < 0:
                contact = False  # the merge reverses the tip: the contact ends at once
                events.append((t, "contact_end"))
        if stuck and contact and kind in ("stop_hit", "contact_start"):
            if not fric or (m.pretension and y[0] - y[2] == 0.0):
                if _lift_now(m, y):
                    stuck = False
                    sigma = 1 if fric else 0
                    events.append((t, "stop_lift"))
            elif fric:
                stuck, sigma = _hold(m, y, contact)
                if not stuck:
                    events.append((t, "slip"))
        if len(events) > _MAX_EVENTS:
            raise AnalysisError(
                f"the simulation switched modes more than {_MAX_EVENTS} times (endless chatter); "
                "increase the contact damping b_i_frac or check the parameters"
            )
    return Trajectory(m, u0, phases, events, peak, peak_t)


def run_checked(run: Callable[[Model, float], _T], model: Model, u0: float) -> _T:
    """Call a solver with floating-point trouble turned into an :class:`AnalysisError`.

    Parameters
    ----------
    run : callable
        ``run(model, u0)``, e.g. :func:`run_exact`.
    model : Model
        The linear model.
    u0 : float
        Closing speed at first contact, m/s.

    Returns
    -------
    object
        What ``run`` returns.

    Raises
    ------
    AnalysisError
        When the solution overflows or the linear algebra fails (non-physical parameters).
    """
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            return run(model, u0)
    except (FloatingPointError, np.linalg.LinAlgError, OverflowError, ZeroDivisionError) as exc:
        raise AnalysisError(
            f"the simulation is numerically unstable for these parameters ({exc}); check that "
            "masses, stiffnesses and dampings are physical and in SI units"
        ) from None


def run_exact_checked(model: Model, u0: float) -> Trajectory:
    """:func:`run_exact` through :func:`run_checked`.

    Parameters
    ----------
    model : Model
        The linear model.
    u0 : float
        Closing speed at first contact, m/s.

    Returns
    -------
    Trajectory
        As :func:`run_exact`.
    """
    return run_checked(run_exact, model, u0)


def _refine_peak(ph: Phase, tau: FArr, k: int, tau_end: float) -> tuple[float, float]:
    from dockfit._optimize import golden_minimize

    lo = tau[k - 1] if k > 0 else 0.0
    hi = min(tau[k + 1] if k + 1 < tau.size else tau[k], tau_end)

    def negF(x: float) -> float:
        _s, d, _sd, dd = ph.rel(np.array([x]))
        return float(-(ph.model.k_i * d[0] + ph.model.b_i * dd[0]))

    if hi <= lo:
        return float(tau[k]), -negF(float(tau[k]))
    x = golden_minimize(negF, lo, hi, xatol=1e-12)
    fx = -negF(x)
    fk = -negF(float(tau[k]))
    return (x, fx) if fx >= fk else (float(tau[k]), fk)
