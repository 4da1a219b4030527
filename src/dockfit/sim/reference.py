"""Reference solution with :func:`scipy.integrate.solve_ivp` (for tests of the exact solver).

The same modes and switching rules as :mod:`dockfit.sim.core`, written independently on the
physical 6-state ``(x_c, v_c, x_pt, v_pt, x_t, v_t)``: each mode is integrated with Radau
(tight tolerances, the mode's constant Jacobian) until a terminal event, then restarted in
the next mode. Free flight after a contact ends is integrated in growing windows until the
same final-separation bound as the exact solver proves that no further contact is possible.

The guide's Coulomb friction (``Model.friction``) is integrated event by event too: a sliding
tip carries ``sigma * friction`` (``sigma`` the sign of ``s'``) in its probe force until ``s'``
returns to zero (``slide_end``); a tip at rest on the base moves with it while the force the
friction must supply to hold it stays within the friction (``slip`` when it leaves). With
friction the integration ends at the proof of final separation (the tip's later sliding to
rest changes no output).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import AnalysisError
from dockfit.sim.core import STATE_NAMES, Model

__all__ = ["IvpTrajectory", "run_ivp"]

FArr = NDArray[np.float64]

_RTOL = 1e-11
_ATOL_POS = 1e-14


def _forces(m: Model, y: FArr, contact: bool, stuck: bool, sigma: int = 0) -> tuple[Any, Any]:
    d = y[2] - y[4]
    dd = y[3] - y[5]
    Fi = (m.k_i * d + m.b_i * dd) if contact else 0.0 * d
    if stuck:
        Fc = Fi * m.m_c / (m.m_c + m.m_pt)
    else:
        s = y[0] - y[2]
        sd = y[1] - y[3]
        Fc = m.k_p * s + m.k_d * sd + m.gamma * Fi + m.preload + sigma * m.friction
    return Fi, Fc


def _hold_force(m: Model, y: FArr, contact: bool) -> float:
    """Force (N) the friction must supply to keep a tip at rest on the base."""
    Fi, _ = _forces(m, y, contact, True)
    s = y[0] - y[2]
    return float((m.m_c / (m.m_c + m.m_pt) - m.gamma) * Fi - (m.k_p * s + m.preload))


def _rhs(m: Model, contact: bool, stuck: bool, sigma: int = 0) -> Callable[[float, FArr], FArr]:
    def f(t: float, y: FArr) -> FArr:
        Fi, Fc = _forces(m, y, contact, stuck, sigma)
        if stuck:
            a = -Fi / (m.m_c + m.m_pt)
            a_c = a_pt = a
        else:
            a_c = -Fc / m.m_c
            a_pt = (Fc - Fi) / m.m_pt
        return np.array([y[1], a_c, y[3], a_pt, y[5], Fi / m.m_t])

    return f


def _jac(m: Model, contact: bool, stuck: bool, sigma: int = 0) -> FArr:
    f = _rhs(m, contact, stuck, sigma)
    J = np.zeros((6, 6))
    y0 = np.zeros(6)
    base = f(0.0, y0)
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1.0
        J[:, j] = f(0.0, e) - base  # exact: the rhs is affine
    return J


@dataclass
class _Segment:
    t0: float
    t1: float
    contact: bool
    stuck: bool
    sol: Any  # OdeSolution
    sigma: int = 0


@dataclass
class IvpTrajectory:
    """Piecewise ``solve_ivp`` solution with the same interface as :class:`~dockfit.sim.core.Trajectory`.

    Attributes
    ----------
    model : Model
        The linear model.
    u0 : float
        Closing speed, m/s.
    segments : list
        Integrated segments (dense output).
    events : list of (float, str)
        Switch times (s) and kinds.
    final_state : ndarray
        State at the end of the integration (final free flight), shape (6,).
    t_end : float
        End of the integration, s.
    peak_force : float
        Maximum contact force found on the integrator's steps and events, N.
    """

    model: Model
    u0: float
    segments: list[_Segment] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    final_state: FArr = field(default_factory=lambda: np.zeros(6))
    t_end: float = 0.0
    peak_force: float = 0.0
    peak_force_time: float = 0.0

    @property
    def contact_intervals(self) -> FArr:
        """Contact intervals, shape (k, 2), s."""
        st = [t for t, k in self.events if k == "contact_start"]
        en = [t for t, k in self.events if k == "contact_end"]
        return np.array(list(zip(st, en, strict=False)), dtype=float).reshape(-1, 2)

    def evaluate(self, t: FArr) -> dict[str, FArr]:
        """States and forces at arbitrary times (dense output of the integrator).

        Parameters
        ----------
        t : array_like
            Times, s.

        Returns
        -------
        dict
            ``t``, the six states and ``F_i, F_c``.
        """
        m = self.model
        t = np.asarray(t, dtype=float).ravel()
        out = np.zeros((8, t.size))
        pre = t < 0
        out[0, pre] = self.u0 * t[pre]
        out[1, pre] = self.u0
        out[2, pre] = self.u0 * t[pre]
        out[3, pre] = self.u0
        starts = np.array([s.t0 for s in self.segments])
        idx = np.searchsorted(starts, t, side="right") - 1
        for i in np.unique(idx[~pre]):
            sel = (idx == i) & ~pre
            seg = self.segments[int(i)]
            tt = t[sel]
            if int(i) == len(self.segments) - 1 and np.any(tt > seg.t1):
                # beyond the integration: exact free motion from the final state
                from dockfit.sim.core import Phase

                ph = Phase(m, seg.t1, self.final_state, False, m.pretension)
                far = tt > seg.t1
                y = np.empty((6, tt.size))
                y[:, ~far] = seg.sol(tt[~far]) if np.any(~far) else y[:, ~far]
                y[:, far] = ph.states(tt[far] - seg.t1)
            else:
                y = seg.sol(tt)
            Fi, Fc = _forces(m, y, seg.contact, seg.stuck, seg.sigma)
            out[:6, sel] = y
            out[6, sel] = Fi
            out[7, sel] = Fc
        res = {k: out[j] for j, k in enumerate((*STATE_NAMES, "F_i", "F_c"))}
        res["t"] = t
        return res


def _final_bound(m: Model, y: FArr) -> float:
    r = m.m_c / (m.m_c + m.m_pt)
    s, sd = y[0] - y[2], y[1] - y[3]
    gap = (y[2] - y[4]) + r * s
    if m.pretension:
        return float(gap)
    E = 0.5 * m.mu_c * sd * sd + 0.5 * m.k_p * s * s
    return float(gap + r * math.sqrt(2.0 * E / m.k_p))


def run_ivp(model: Model, u0: float, *, rtol: float = _RTOL) -> IvpTrajectory:
    """Integrate one impact with ``solve_ivp`` (Radau), restarting at every mode switch.

    Parameters
    ----------
    model : Model
        The linear model.
    u0 : float
        Closing speed at first contact, m/s.
    rtol : float, optional
        Relative tolerance of the integrator.

    Returns
    -------
    IvpTrajectory
        Segments, events and the final state.
    """
    from scipy.integrate import solve_ivp

    m = model
    atol = np.array([_ATOL_POS, _ATOL_POS * 1e3] * 3) * max(u0 / 0.01, 1.0)
    T = math.pi * math.sqrt(m.mu_2 / m.k_p)
    traj = IvpTrajectory(m, u0)
    y = np.array([0.0, u0, 0.0, u0, 0.0, 0.0])
    t = 0.0
    contact, stuck = True, m.pretension
    fric = m.friction > 0
    sigma = 0
    traj.events.append((0.0, "contact_start"))

    def lift_now(yy: FArr) -> bool:
        Fi, _ = _forces(m, yy, True, True)
        return bool(Fi * m.m_c / (m.m_c + m.m_pt) > m.preload + m.friction)

    def on_stop(yy: FArr) -> bool:
        return m.pretension and yy[0] - yy[2] == 0.0

    def coulomb(yy: FArr, cont: bool) -> tuple[bool, int]:
        """Held (True, 0) or sliding (False, direction) by Coulomb's law."""
        D = _hold_force(m, yy, cont)
        if abs(D) <= m.friction or (on_stop(yy) and D < 0):
            return True, 0
        return False, (1 if D > 0 else -1)

    if stuck and lift_now(y):
        stuck = False
        sigma = 1 if fric else 0
        traj.events.append((0.0, "stop_lift"))
    elif fric and not stuck:
        stuck, sigma = coulomb(y, True)
    window = 0.05 * T
    n_ev = 0
    while True:
        evs: list[Callable[[float, FArr], float]] = []
        kinds: list[str] = []

        def mk(fn: Callable[[FArr], float]) -> Callable[[float, FArr], float]:
            def ev(tt: float, yy: FArr) -> float:
                return fn(yy)

            ev.terminal = True  # type: ignore[attr-defined]
            ev.direction = 1  # type: ignore[attr-defined]
            return ev

        if contact:
            evs.append(mk(lambda yy: -float(m.k_i * (yy[2] - yy[4]) + m.b_i * (yy[3] - yy[5]))))
            kinds.append("contact_end")
        else:
            evs.append(
                mk(
                    lambda yy: float(
                        min(
                            m.k_i * (yy[2] - yy[4]),
                            m.k_i * (yy[2] - yy[4]) + m.b_i * (yy[3] - yy[5]),
                        )
                    )
                )
            )
            kinds.append("contact_start")
        if fric and not stuck:

            def slide_end(yy: FArr, sg: float = float(sigma)) -> float:
                return -sg * float(yy[1] - yy[3])

            evs.append(mk(slide_end))
            kinds.append("slide_end")
        if fric and stuck and contact and not on_stop(y):

            def slip(yy: FArr) -> float:
                return abs(_hold_force(m, yy, True)) - m.friction

            evs.append(mk(slip))
            kinds.append("slip")
        if m.pretension:
            if stuck and contact and (not fric or on_stop(y)):
                thr = (m.preload + m.friction) * (m.m_c + m.m_pt) / m.m_c

                def lift(yy: FArr, thr: float = thr) -> float:
                    return float(m.k_i * (yy[2] - yy[4]) + m.b_i * (yy[3] - yy[5]) - thr)

                evs.append(mk(lift))
                kinds.append("stop_lift")
            elif not stuck:
                evs.append(mk(lambda yy: -float(yy[0] - yy[2])))
                kinds.append("stop_hit")
        t_stop = t + (20.0 * T if contact else window)
        # A tiny first step samples the event functions just after the switch, where they
        # have their pre-event sign; steps then grow at most 10x, so a phase of length D is
        # sampled inside (D/10, D) and short chatter phases are not stepped over. When an
        # event function starts at exactly zero and round-off gives it the event sign at
        # once (a marginal stop lift-off), the segment is redone with the default first step.
        for first in (1e-9 * T, None):
            sol = solve_ivp(
                _rhs(m, contact, stuck, sigma),
                (t, t_stop),
                y,
                method="Radau",
                jac=_jac(m, contact, stuck, sigma),
                rtol=rtol,
                atol=atol,
                events=evs,
                dense_output=True,
                first_step=first,
            )
            t_first = min(
                (float(te[0]) for te in (sol.t_events or []) if len(te)), default=math.inf
            )
            if t_first - t > 1e-12 * T:
                break
        if not sol.success:  # pragma: no cover - defensive
            raise AnalysisError(f"the reference integration failed: {sol.message}")
        if contact:
            Fi_steps = m.k_i * (sol.y[2] - sol.y[4]) + m.b_i * (sol.y[3] - sol.y[5])
            k = int(np.argmax(Fi_steps))
            if Fi_steps[k] > traj.peak_force:
                traj.peak_force, traj.peak_force_time = float(Fi_steps[k]), float(sol.t[k])
        fired = [(float(te[0]), j) for j, te in enumerate(sol.t_events or []) if len(te)]
        traj.segments.append(_Segment(t, float(sol.t[-1]), contact, stuck, sol.sol, sigma))
        if not fired:
            y = sol.y[:, -1].copy()
            t = float(sol.t[-1])
            if contact:
                raise AnalysisError("the reference contact did not end within 20 half-periods")
            if (
                _final_bound(m, y) < 0
                and (y[3] - y[5]) + (m.m_c / (m.m_c + m.m_pt)) * (y[1] - y[3]) <= 0
                # a lifted tip still returns to its stop (with friction: the run ends)
                and (stuck or not m.pretension or fric)
            ):
                break
            window *= 2.0
            # merge consecutive free-flight windows into one conceptual phase
            continue
        te, j = min(fired)
        assert sol.y_events is not None
        y = sol.y_events[j][0].copy()
        t = te
        traj.segments[-1].t1 = te
        kind = kinds[j]
        traj.events.append((t, kind))
        n_ev += 1
        if kind == "contact_end":
            contact = False
            window = 0.05 * T
        elif kind == "contact_start":
            contact = True
        elif kind == "stop_lift":
            stuck = False
            sigma = 1 if fric else 0
        elif kind == "slip":
            stuck = False
            sigma = 1 if _hold_force(m, y, contact) >= 0 else -1
        elif kind == "slide_end":
            v = (m.m_c * y[1] + m.m_pt * y[3]) / (m.m_c + m.m_pt)
            y[1] = y[3] = v
            stuck, sigma = coulomb(y, contact)
        else:  # stop_hit: perfectly plastic
            v = (m.m_c * y[1] + m.m_pt * y[3]) / (m.m_c + m.m_pt)
            xcm = (m.m_c * y[0] + m.m_pt * y[2]) / (m.m_c + m.m_pt)
            y[0] = y[2] = xcm
            y[1] = y[3] = v
            stuck = True
            sigma = 0
            if contact:
                Fi, _ = _forces(m, y, True, True)
                if Fi < 0:
                    contact = False
                    traj.events.append((t, "contact_end"))
        if stuck and contact and kind in ("stop_hit", "contact_start"):
            if not fric or on_stop(y):
                if lift_now(y):
                    stuck = False
                    sigma = 1 if fric else 0
                    traj.events.append((t, "stop_lift"))
            else:
                stuck, sigma = coulomb(y, contact)
                if not stuck:
                    traj.events.append((t, "slip"))
        if n_ev > 20000:
            raise AnalysisError("the reference integration switched modes too often")
    traj.final_state = y
    traj.t_end = t
    return traj
