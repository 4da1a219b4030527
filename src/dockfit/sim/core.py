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

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import AnalysisError, ParameterError

__all__ = [
    "STATE_NAMES",
    "Model",
    "Phase",
    "Trajectory",
    "resolve_model",
    "run_exact",
    "run_exact_checked",
]

FArr = NDArray[np.float64]

#: Order of the physical state vector.
STATE_NAMES: tuple[str, ...] = ("x_c", "v_c", "x_pt", "v_pt", "x_t", "v_t")

_EFOLDS = 40.0  # a mode decayed by e**-40 relative to its start no longer shapes the events
_GROWTH = 0.15  # geometric growth of the scan step from the phase start
_HFRAC = math.pi / 4.0  # scan step <= (pi/4) / |lambda| of every significant mode
_CHUNK = 96
_MAX_EVENTS = 20000
_COND_MAX = 1e8


@dataclass(frozen=True)
class Model:
    """Resolved linear model of one simulation (SI).

    The probe force on the tip (from the Chaser base) is
    ``F_c = k_p s + k_d s' + gamma F_i + preload`` while the tip is free of its stop
    (``preload = k_cp p`` only for the pretensioned passive spring), and the contact force is
    ``F_i = k_i delta + b_i delta'`` while in contact.

    Attributes
    ----------
    m_c, m_pt, m_t : float
        Chaser base, probe-tip and Target masses, kg.
    k_p, k_d : float
        Probe stiffness (N/m) and damping (N·s/m) (controller gains of eq. 10-11, or the
        passive spring-damper).
    gamma : float
        Contact-force feed-through of eq. 8, ``mu_c_ef (m_f/m_pt - 1)/m_f`` (0 when
        ``m_f = m_pt`` or passive), 1.
    preload : float
        Spring preload ``k_cp p``, N (0: no pretension stop).
    k_i, b_i : float
        Kelvin–Voigt contact stiffness (N/m) and damping (N·s/m).
    """

    m_c: float
    m_pt: float
    m_t: float
    k_p: float
    k_d: float
    gamma: float
    preload: float
    k_i: float
    b_i: float

    @property
    def M_c(self) -> float:
        """Chaser base plus tip mass, kg."""
        return self.m_c + self.m_pt

    @property
    def M(self) -> float:
        """Total mass, kg."""
        return self.m_c + self.m_pt + self.m_t

    @property
    def mu_c(self) -> float:
        """Reduced mass of base and tip (eq. 9), kg."""
        return self.m_c * self.m_pt / self.M_c

    @property
    def mu_2(self) -> float:
        """Reduced mass of (base + tip) and Target, kg."""
        return self.M_c * self.m_t / self.M

    @property
    def pretension(self) -> bool:
        """True when the tip can rest on a pretension stop."""
        return self.preload > 0.0


# --------------------------------------------------------------------------------------
# parameter resolution
# --------------------------------------------------------------------------------------


#: Ranges (SI) that the simulator accepts: beyond them the dynamics overflow or span more
#: time scales than double precision resolves. Far wider than any docking experiment.
SIM_RANGES: dict[str, tuple[float, float, str]] = {
    "mass": (1e-9, 1e9, "kg"),
    "stiffness": (1e-6, 1e13, "N/m"),
    "damping": (0.0, 1e13, "N·s/m"),
    "speed": (1e-9, 1e3, "m/s"),
}

#: Largest ratio of the fastest to the slowest time scale of a simulation.
MAX_SCALE_RATIO = 1e13


def _in_range(name: str, v: float, kind: str) -> None:
    lo, hi, unit = SIM_RANGES[kind]
    if not (lo <= v <= hi):
        raise ParameterError(
            f"{name} = {v:g} {unit} is outside the range the simulator handles "
            f"({lo:g} to {hi:g} {unit}); check the value and its unit"
        )


def _pos(name: str, v: float | None) -> None:
    if v is not None and (not math.isfinite(v) or v <= 0):
        raise ParameterError(f"{name} = {v} must be a positive finite number")


def resolve_model(
    params: object,
    u0: float,
    *,
    mode: str = "impedance",
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
) -> tuple[Model, dict[str, float | None]]:
    """Resolve the parameters of one simulation (the rules of the paper and the spec).

    Parameters
    ----------
    params : dockfit.params.Params
        Experiment parameters (``m_c, m_t, m_pt`` required).
    u0 : float
        Closing speed at first contact, m/s (> 0).
    mode : {"impedance", "passive"}
        Probe model.
    k_f, b_f, m_f : float, optional
        Impedance stiffness (N/m), damping (N·s/m) and mass (kg), impedance mode only.

    Returns
    -------
    model : Model
        The linear model.
    resolved : dict
        The resolved parameters (``k_c, b_c, k_p, k_d, k_f, b_f, m_f, k_i, b_i, b_i_frac,
        k_cp, p, preload, gamma`` and the masses), ``None`` where not applicable.
    """
    from dockfit import theory
    from dockfit.params import DEFAULT_B_I_FRAC, DEFAULT_K_I, Params

    if not isinstance(params, Params):
        raise ParameterError("simulate needs a dockfit.params.Params object as parameters")
    if mode not in ("impedance", "passive"):
        raise ParameterError(f"mode {mode!r} is unknown; use 'impedance' or 'passive'")
    if u0 is None or not math.isfinite(float(u0)) or float(u0) <= 0:
        raise ParameterError(
            f"the closing speed u0 = {u0} must be a positive number in m/s; give it as --u0"
        )
    u0 = float(u0)
    _in_range("u0", u0, "speed")
    params.validate()
    params.require("m_c", "m_t", "m_pt", what="the simulation")
    assert params.m_c is not None and params.m_t is not None and params.m_pt is not None
    m_c, m_t, m_pt = params.m_c, params.m_t, params.m_pt
    for nm in ("m_c", "m_t", "m_pt"):
        _in_range(nm, getattr(params, nm), "mass")
    for nm in ("k_c", "k_cp", "k_i"):
        if getattr(params, nm) is not None:
            _in_range(nm, getattr(params, nm), "stiffness")
    for nm in ("b_c", "b_i"):
        if getattr(params, nm) is not None:
            _in_range(nm, getattr(params, nm), "damping")
    if m_f is not None:
        _in_range("m_f", m_f, "mass")
    if k_f is not None:
        _in_range("k_f", k_f, "stiffness")
    if b_f is not None:
        _in_range("b_f", b_f, "damping")
    for nm, v in (("k_f", k_f), ("m_f", m_f)):
        _pos(nm, v)
    if b_f is not None and (not math.isfinite(b_f) or b_f < 0):
        raise ParameterError(f"b_f = {b_f} must be a non-negative finite number")
    mu = float(theory.two_body_mass(m_c, m_t))
    k_i = params.k_i if params.k_i is not None else DEFAULT_K_I
    b_i_frac: float | None
    if params.b_i is not None:
        b_i = params.b_i
        b_i_frac = b_i / float(theory.contact_critical_damping(mu, k_i))
    else:
        b_i_frac = params.b_i_frac if params.b_i_frac is not None else DEFAULT_B_I_FRAC
        b_i = b_i_frac * float(theory.contact_critical_damping(mu, k_i))
    mu_c = float(theory.chaser_effective_mass(m_pt, m_c))
    p = params.p if params.p is not None else 0.0
    gamma = 0.0
    preload = 0.0
    k_c: float | None
    b_c: float | None
    if mode == "impedance":
        mf = m_f if m_f is not None else m_pt
        if k_f is not None and b_f is not None:
            k_p, k_d = (float(x) for x in theory.controller_gains(k_f, b_f, mf, m_pt, m_c))
            k_c, b_c = k_p, k_d
        else:
            if params.k_c is not None:
                k_c = params.k_c
            elif params.k_cp is not None:
                k_c = float(theory.equivalent_stiffness_self_consistent(params.k_cp, p, u0, mu))
            elif k_f is not None:
                k_c = float(theory.controller_gains(k_f, 0.0, mf, m_pt, m_c)[0])
            else:
                raise ParameterError(
                    "impedance mode needs k_c (or k_cp and p for eq. 13, or --k-f and --b-f); "
                    "give --k-c"
                )
            b_c = (
                params.b_c
                if params.b_c is not None
                else float(theory.tip_critical_damping(m_pt, k_c))
            )
            kf_c, bf_c = (float(x) for x in theory.impedance_parameters(k_c, b_c, mf, m_pt, m_c))
            kf = k_f if k_f is not None else kf_c
            bf = b_f if b_f is not None else bf_c
            k_p, k_d = (float(x) for x in theory.controller_gains(kf, bf, mf, m_pt, m_c))
            k_c, b_c = k_p, k_d
        kf_r, bf_r = theory.impedance_parameters(k_p, k_d, mf, m_pt, m_c)
        k_f_r: float | None = float(kf_r)
        b_f_r: float | None = float(bf_r)
        gamma = mu_c * (mf / m_pt - 1.0) / mf
        m_f_r: float | None = mf
    else:
        if k_f is not None or b_f is not None or m_f is not None:
            raise ParameterError(
                "--k-f, --b-f and --m-f apply to --mode impedance only; drop them for passive"
            )
        if p > 0:
            if params.k_cp is None:
                raise ParameterError(
                    "passive mode with a pretension p > 0 needs the spring stiffness k_cp; "
                    "give --k-cp"
                )
            k_p = params.k_cp
            preload = params.k_cp * p
        elif params.k_c is not None:
            k_p = params.k_c
        elif params.k_cp is not None:
            k_p = params.k_cp
        else:
            raise ParameterError("passive mode needs k_c or k_cp; give --k-c or --k-cp")
        k_d = (
            params.b_c if params.b_c is not None else float(theory.tip_critical_damping(m_pt, k_p))
        )
        k_c, b_c = k_p, k_d
        k_f_r = b_f_r = None
        m_f_r = None
    if k_p <= 0:
        raise ParameterError(f"the probe stiffness resolves to {k_p:g} N/m; it must be positive")
    if k_d < 0:
        raise ParameterError(f"the probe damping resolves to {k_d:g} N·s/m; it must be >= 0")
    _in_range("the probe stiffness", k_p, "stiffness")
    _in_range("the probe damping", k_d, "damping")
    _in_range("the contact damping b_i", b_i, "damping")
    model = Model(
        m_c=m_c, m_pt=m_pt, m_t=m_t, k_p=k_p, k_d=k_d, gamma=gamma, preload=preload,
        k_i=k_i, b_i=b_i,
    )  # fmt: skip
    with np.errstate(all="ignore"):
        lam = np.abs(np.linalg.eigvals(_contact_matrix(model)[0]))
    lam = lam[np.isfinite(lam) & (lam > 0)]
    if lam.size == 0 or lam.max() / lam.min() > MAX_SCALE_RATIO:
        raise ParameterError(
            "these masses and stiffnesses give time scales more than "
            f"{MAX_SCALE_RATIO:.0e} apart, which the simulator cannot resolve; check the values "
            "and their units"
        )
    resolved: dict[str, float | None] = {
        "m_c": m_c,
        "m_t": m_t,
        "m_pt": m_pt,
        "k_c": k_c,
        "b_c": b_c,
        "k_p": k_p,
        "k_d": k_d,
        "k_f": k_f_r,
        "b_f": b_f_r,
        "m_f": m_f_r,
        "gamma": gamma,
        "k_cp": params.k_cp,
        "p": p,
        "preload": preload,
        "k_i": k_i,
        "b_i": b_i,
        "b_i_frac": b_i_frac,
        "mu": mu,
        "mu_c_ef": mu_c,
    }
    return model, resolved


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
        Tip resting on its pretension stop (``s = s' = 0``).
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
            s0 = sd0 = 0.0
        self.s0, self.sd0, self.d0, self.dd0 = s0, sd0, d0, dd0
        r = m.m_c / m.M_c
        self.g0 = d0 + r * s0  # Chaser-CM to Target gap
        self.gd = dd0 + r * sd0
        if self.contact and not self.stuck:
            A, f = _contact_matrix(m)
            self._prop = _PropN(A, f, np.array([s0, d0, sd0, dd0]))
        elif self.contact and self.stuck:
            A = np.array([[0.0, 1.0], [-m.k_i / m.mu_2, -m.b_i / m.mu_2]])
            self._prop = _Prop2(A, np.zeros(2), np.array([d0, dd0]))
        elif not self.stuck:
            A = np.array([[0.0, 1.0], [-m.k_p / m.mu_c, -m.k_d / m.mu_c]])
            f = np.array([0.0, -m.preload / m.mu_c])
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
            return z, w[0], z, w[1]
        gap = self.g0 + self.gd * tau
        if self.stuck:
            return z, gap, z, z + self.gd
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
            (N, net of spring, damper and stop).
        """
        m = self.model
        Fi = m.k_i * d + m.b_i * dd if self.contact else np.zeros_like(d)
        if self.stuck:
            Fc = Fi * (m.m_c / m.M_c)
        else:
            Fc = m.k_p * s + m.k_d * sd + m.gamma * Fi + m.preload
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


def _contact_matrix(m: Model) -> tuple[FArr, FArr]:
    """4x4 matrix and affine term of ``(s, delta, s', delta')`` in contact (tip free)."""
    Fi = np.array([0.0, m.k_i, 0.0, m.b_i])
    Fc = np.array([m.k_p, 0.0, m.k_d, 0.0]) + m.gamma * Fi
    A = np.zeros((4, 4))
    A[0, 2] = 1.0
    A[1, 3] = 1.0
    A[2] = -Fc / m.mu_c + Fi / m.m_pt
    A[3] = Fc / m.m_pt - Fi * (1.0 / m.m_pt + 1.0 / m.m_t)
    f = np.array([0.0, 0.0, -m.preload / m.mu_c, m.preload / m.m_pt])
    return A, f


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
    thr = m.preload * m.M_c / m.m_c
    return m.k_i * d + m.b_i * dd - thr, m.k_i * dd + m.b_i * ddd


def _events_for(ph: Phase) -> list[tuple[str, _EvFn]]:
    ev: list[tuple[str, _EvFn]] = []
    if ph.contact:
        ev.append(("contact_end", _ev_contact_end))
    else:
        ev.append(("contact_start", _ev_contact_start))
    if ph.model.pretension:
        if ph.stuck:
            if ph.contact:
                ev.append(("stop_lift", _ev_stop_lift))
        else:
            ev.append(("stop_hit", _ev_stop_hit))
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
    from dockfit._roots import brent_root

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
        evs = [e for e in evs if e[0] == "stop_hit"]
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
    """Whether a stuck tip in contact lifts off at once (force beyond the preload)."""
    d, dd = y[2] - y[4], y[3] - y[5]
    Fi = m.k_i * d + m.b_i * dd
    return bool(Fi * m.m_c / m.M_c > m.preload)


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
    events: list[tuple[float, str]] = [(0.0, "contact_start")]
    if stuck and _lift_now(m, y):
        stuck = False
        events.append((0.0, "stop_lift"))
    t = 0.0
    phases: list[Phase] = []
    peak, peak_t = 0.0, 0.0
    proven = False
    while True:
        ph = Phase(m, t, y, contact, stuck)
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
            if m.pretension and not stuck:
                # no contact is possible any more, but the lifted tip still returns to its
                # stop: follow it there so the last phase is exact for all later times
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
        elif kind == "stop_hit":
            y = _merge(m, y)
            stuck = True
            if contact and m.k_i * (y[2] - y[4]) + m.b_i * (y[3] - y[5]) < 0:
                contact = False  # the merge reverses the tip: the contact ends at once
                events.append((t, "contact_end"))
        if stuck and contact and kind in ("stop_hit", "contact_start") and _lift_now(m, y):
            stuck = False
            events.append((t, "stop_lift"))
        if len(events) > _MAX_EVENTS:
            raise AnalysisError(
                f"the simulation switched modes more than {_MAX_EVENTS} times (endless chatter); "
                "increase the contact damping b_i_frac or check the parameters"
            )
    return Trajectory(m, u0, phases, events, peak, peak_t)


def run_exact_checked(model: Model, u0: float) -> Trajectory:
    """:func:`run_exact` with floating-point trouble turned into an :class:`AnalysisError`.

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

    Raises
    ------
    AnalysisError
        When the solution overflows or the linear algebra fails (non-physical parameters),
        or the exact solver cannot finish (endless chatter, a contact that never ends).
    """
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            return run_exact(model, u0)
    except (FloatingPointError, np.linalg.LinAlgError, OverflowError, ZeroDivisionError) as exc:
        raise AnalysisError(
            f"the simulation is numerically unstable for these parameters ({exc}); check that "
            "masses, stiffnesses and dampings are physical and in SI units"
        ) from None


def _refine_peak(ph: Phase, tau: FArr, k: int, tau_end: float) -> tuple[float, float]:
    from dockfit._roots import golden_minimize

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


# --------------------------------------------------------------------------------------
# batched fast path (sweeps): the common single-contact history, vectorised over points
# --------------------------------------------------------------------------------------


def _grid_steps(t: FArr, mags: FArr, rates: FArr, h_min: FArr, n: int) -> FArr:
    """``n`` further scan-grid times for each row (the step rule of :class:`_Grid`)."""
    with np.errstate(divide="ignore"):
        hm = np.where(mags > 0, _HFRAC / np.where(mags > 0, mags, 1.0), np.inf)
    out = np.empty((t.size, n))
    for i in range(n):
        sig = rates * t[:, None] < _EFOLDS
        h_sig = np.min(np.where(sig, hm, np.inf), axis=1)
        h = np.minimum(np.maximum(_GROWTH * t, h_min), h_sig)
        t = t + h
        out[:, i] = t
    return out


def _bisect_batch(
    g: Callable[[FArr, NDArray[np.intp]], FArr], a: FArr, b: FArr, iters: int = 60
) -> FArr:
    """Vectorised bisection of ``g(tau, rows) >= 0`` on brackets with g(a) < 0 <= g(b)."""
    rows = np.arange(a.size)
    for _ in range(iters):
        mid = 0.5 * (a + b)
        gm = g(mid, rows)
        up = gm >= 0
        b = np.where(up, mid, b)
        a = np.where(up, a, mid)
        if np.all(b - a <= 1e-14 * np.maximum(1.0, b)):
            break
    return b


def _first_up(G: FArr, prev: FArr) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """Index of the first column with ``G >= 0`` per row (and whether there is one)."""
    hit = G >= 0
    has: NDArray[np.bool_] = np.asarray(hit.any(axis=1))
    idx: NDArray[np.intp] = np.asarray(np.argmax(hit, axis=1))
    return idx, has


def _hermite_rows(g: FArr, gd: FArr, tau: FArr, lim: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Rows where a cubic Hermite interpolant between two negative samples reaches zero."""
    ga, gb, da, db = g[:, :-1], g[:, 1:], gd[:, :-1], gd[:, 1:]
    h = np.diff(tau, axis=1)
    cand = (da > 0) & (db < 0) & (ga < 0) & (gb < 0)
    cols = np.arange(ga.shape[1])[None, :]
    cand &= cols < lim[:, None]
    if not cand.any():
        return np.zeros(g.shape[0], bool)
    ri, ci = np.nonzero(cand)
    x = np.linspace(0.0, 1.0, 17)[None, :]
    h00 = 2 * x**3 - 3 * x**2 + 1
    h10 = x**3 - 2 * x**2 + x
    h01 = -2 * x**3 + 3 * x**2
    h11 = x**3 - x**2
    A_, B_ = ga[ri, ci][:, None], gb[ri, ci][:, None]
    H = h[ri, ci][:, None]
    c = h00 * A_ + h10 * H * da[ri, ci][:, None] + h01 * B_ + h11 * H * db[ri, ci][:, None]
    bad_c = c.max(axis=1) >= 0.1 * np.maximum(A_, B_)[:, 0]
    out = np.zeros(g.shape[0], bool)
    out[ri[bad_c]] = True
    return out


def run_batch(models: Sequence[Model], u0: FArr) -> dict[str, FArr]:
    """Vectorised exact solution for many points whose impact is a single contact.

    For models without a pretension stop, the first contact phase (4x4, batched
    eigen-decomposition) and the following free flight (2x2 closed form) are scanned and
    refined for all points at once, with the same step rule, Hermite guard and
    final-separation proof as :func:`run_exact`. Points that need anything else (a
    re-contact, an ill-conditioned eigenbasis, a suspected grazing, a pretension stop) are
    flagged ``ok = False`` for the caller to run with :func:`run_exact`.

    Parameters
    ----------
    models : sequence of Model
        One model per point.
    u0 : ndarray
        Closing speeds, m/s.

    Returns
    -------
    dict of ndarray
        ``ok`` (bool), ``t_imp`` (s), ``u_rel_f`` (m/s), ``peak_force`` (N) per point
        (NaN where not ok).
    """
    N = len(models)
    u0 = np.asarray(u0, dtype=float)
    f = {k: np.array([getattr(m, k) for m in models], dtype=float) for k in
         ("m_c", "m_pt", "m_t", "k_p", "k_d", "gamma", "preload", "k_i", "b_i")}  # fmt: skip
    out = {
        "ok": np.zeros(N, bool),
        "t_imp": np.full(N, np.nan),
        "u_rel_f": np.full(N, np.nan),
        "peak_force": np.full(N, np.nan),
    }
    if N == 0:
        return out
    m_c, m_pt, m_t = f["m_c"], f["m_pt"], f["m_t"]
    k_p, k_d, gam, k_i, b_i = f["k_p"], f["k_d"], f["gamma"], f["k_i"], f["b_i"]
    M_c = m_c + m_pt
    mu_c = m_c * m_pt / M_c
    r = m_c / M_c
    # -- contact phase: w = (s, delta, s', delta'), w0 = (0, 0, 0, u0) -------------------
    Fi = np.zeros((N, 4))
    Fi[:, 1], Fi[:, 3] = k_i, b_i
    Fc = np.zeros((N, 4))
    Fc[:, 0], Fc[:, 2] = k_p, k_d
    Fc += gam[:, None] * Fi
    A = np.zeros((N, 4, 4))
    A[:, 0, 2] = 1.0
    A[:, 1, 3] = 1.0
    A[:, 2] = -Fc / mu_c[:, None] + Fi / m_pt[:, None]
    A[:, 3] = Fc / m_pt[:, None] - Fi * (1.0 / m_pt + 1.0 / m_t)[:, None]
    lam, V = np.linalg.eig(A)
    with np.errstate(all="ignore"):
        Vinv = np.linalg.inv(V)
        cond = np.linalg.norm(V, axis=(1, 2)) * np.linalg.norm(Vinv, axis=(1, 2))
    good = (f["preload"] == 0) & np.isfinite(cond) & (cond < _COND_MAX)
    c = Vinv[:, :, 3] * u0[:, None]  # V^-1 w0
    Vc = V * c[:, None, :]  # (N, 4 state, 4 modes)
    ell = Fi.astype(complex)  # F_i = ell . w
    aF = np.einsum("ns,nsm->nm", ell, Vc)  # modal amplitudes of F_i

    def F_at(tau: FArr, rows: NDArray[np.intp]) -> FArr:
        E = np.exp(lam[rows] * tau[:, None])
        return np.asarray(np.einsum("nm,nm->n", aF[rows], E).real)

    def Fd_at(tau: FArr, rows: NDArray[np.intp]) -> FArr:
        E = np.exp(lam[rows] * tau[:, None])
        return np.asarray(np.einsum("nm,nm->n", aF[rows] * lam[rows], E).real)

    mags = np.abs(lam)
    rates = np.abs(lam.real)
    h_min = 0.05 / mags.max(axis=1)
    t_end = np.full(N, np.nan)
    lo = np.zeros(N)
    hi = np.zeros(N)
    peak = b_i * u0  # F at first contact (Kelvin-Voigt jump)
    peak_lo = np.full(N, np.nan)
    peak_hi = np.full(N, np.nan)
    peak_val = np.full(N, -np.inf)
    active = np.flatnonzero(good)
    t_cur = np.zeros(N)
    g_prev = np.full(N, -1.0)
    d_prev = np.zeros(N)
    first = np.ones(N, bool)
    horizon = 1e3 * 2 * np.pi / np.min(np.where(mags > 0, mags, np.inf), axis=1)
    while active.size:
        tau = _grid_steps(t_cur[active], mags[active], rates[active], h_min[active], _CHUNK)
        E = np.exp(lam[active][:, None, :] * tau[:, :, None])
        Fg = np.einsum("nm,nkm->nk", aF[active], E).real
        Fdg = np.einsum("nm,nkm->nk", aF[active] * lam[active], E).real
        G = -Fg
        Gd = -Fdg
        k, has = _first_up(G, g_prev[active])
        # an event at the very first grid point of the phase: leave it to run_exact
        bad = has & (k == 0) & first[active]
        allt = np.concatenate([t_cur[active][:, None], tau], axis=1)
        allg = np.concatenate([g_prev[active][:, None], G], axis=1)
        alld = np.concatenate([d_prev[active][:, None], Gd], axis=1)
        lim = np.where(has, k + 1, G.shape[1] + 1)
        bad |= _hermite_rows(allg, alld, allt, lim)
        # peak force on the samples before the contact end
        cols = np.arange(G.shape[1])[None, :]
        Fm = np.where(cols < np.where(has, k, G.shape[1])[:, None], Fg, -np.inf)
        j = np.argmax(Fm, axis=1)
        fj = Fm[np.arange(j.size), j]
        better = fj > peak_val[active]
        rows_b = active[better]
        peak_val[rows_b] = fj[better]
        jb = j[better]
        prev_t = allt[better, jb]  # the sample before (allt is shifted by one)
        here_t = tau[better, jb]
        nxt = np.minimum(jb + 2, allt.shape[1] - 1)
        next_t = np.where(jb + 2 < allt.shape[1], allt[better, nxt], here_t + 2 * (here_t - prev_t))
        peak_lo[rows_b] = prev_t
        peak_hi[rows_b] = next_t
        done = has & ~bad
        rows_d = active[done]
        kd = k[done]
        lo[rows_d] = allt[done, kd]
        hi[rows_d] = tau[done, kd]
        good[active[bad]] = False
        t_cur[active] = tau[:, -1]
        g_prev[active] = G[:, -1]
        d_prev[active] = Gd[:, -1]
        first[active] = False
        over = tau[:, -1] > horizon[active]
        good[active[over & ~done]] = False
        active = active[~has & ~bad & ~over]
    rows = np.flatnonzero(good)
    if rows.size == 0:
        return out
    t_end[rows] = _bisect_batch(lambda t, rr: -F_at(t, rows[rr]), lo[rows], hi[rows])
    # refine interior force maxima (root of F' between the neighbours of the best sample)
    pk = rows[np.isfinite(peak_lo[rows]) & (peak_val[rows] > peak[rows])]
    if pk.size:
        a_ = peak_lo[pk]
        b_ = np.minimum(peak_hi[pk], t_end[pk])
        da = Fd_at(a_, pk)
        db = Fd_at(b_, pk)
        brk = (da > 0) & (db < 0)
        pb = pk[brk]
        if pb.size:
            tp = _bisect_batch(lambda t, rr: -Fd_at(t, pb[rr]), a_[brk], b_[brk])
            peak_val[pb] = np.maximum(peak_val[pb], F_at(tp, pb))
    peak = np.maximum(peak, np.where(np.isfinite(peak_val), peak_val, -np.inf))
    # state at the contact end
    Ee = np.exp(lam[rows] * t_end[rows][:, None])
    w = np.einsum("nsm,nm->ns", Vc[rows], Ee).real
    s, d, sd, dd = w[:, 0], w[:, 1], w[:, 2], w[:, 3]
    gap = d + r[rows] * s
    gd = dd + r[rows] * sd
    # -- free flight: (s, s') 2x2 closed form, gap linear ----------------------------------
    kp, kd_, muc, rr_, ki, bi = k_p[rows], k_d[rows], mu_c[rows], r[rows], k_i[rows], b_i[rows]
    a2 = -kd_ / (2 * muc)
    det = kp / muc
    dsc = a2 * a2 - det
    q = np.sqrt(np.abs(dsc))
    u_s, u_sd = s, sd
    v_s = -a2 * u_s + u_sd  # (A - aI) u with A = [[0, 1], [-det, 2a]]
    v_sd = -det * u_s + a2 * u_sd
    real2 = dsc[:, None] >= 0
    lam_re = np.stack([a2 + q, a2 - q], 1)
    mags2 = np.where(real2, np.abs(lam_re), np.sqrt(a2 * a2 + q * q)[:, None])
    rates2 = np.where(real2, np.abs(lam_re), np.abs(a2)[:, None])
    h_min2 = 0.05 / np.maximum(mags2.max(axis=1), 1e-300)

    def free(tau: FArr, rr: NDArray[np.intp]) -> tuple[FArr, FArr, FArr, FArr]:
        A_, Q, D = a2[rr][:, None], q[rr][:, None], dsc[rr][:, None]
        with np.errstate(all="ignore"):
            ep = np.exp((A_ + Q) * tau)
            em = np.exp((A_ - Q) * tau)
            ea = np.exp(A_ * tau)
            Qs = np.where(Q > 0, Q, 1.0)
            E1 = np.where(D > 0, 0.5 * (ep + em), np.where(D < 0, ea * np.cos(Q * tau), ea))
            E2 = np.where(
                D > 0,
                ep * (-np.expm1(-2.0 * Q * tau)) / (2.0 * Qs),
                np.where(D < 0, ea * tau * np.sinc(Q * tau / np.pi), ea * tau),
            )
        ss = u_s[rr][:, None] * E1 + v_s[rr][:, None] * E2
        ssd = u_sd[rr][:, None] * E1 + v_sd[rr][:, None] * E2
        dl = gap[rr][:, None] + gd[rr][:, None] * tau - rr_[rr][:, None] * ss
        dld = gd[rr][:, None] - rr_[rr][:, None] * ssd
        return ss, ssd, dl, dld

    n2 = rows.size
    ok2 = (gd <= 0) & (q == q)
    act = np.flatnonzero(ok2)
    t2 = np.zeros(n2)
    first2 = np.ones(n2, bool)
    fin = np.zeros(n2, bool)
    g2p = np.full(n2, -1.0)
    d2p = np.zeros(n2)
    it = 0
    while act.size and it < 200:
        it += 1
        tau = _grid_steps(t2[act], mags2[act], rates2[act], h_min2[act], _CHUNK)
        ss, ssd, dl, dld = free(tau, act)
        sdd = -(kp[act][:, None] * ss + kd_[act][:, None] * ssd) / muc[act][:, None]
        dldd = -rr_[act][:, None] * sdd
        g1, g1d = ki[act][:, None] * dl, ki[act][:, None] * dld
        g2 = ki[act][:, None] * dl + bi[act][:, None] * dld
        g2d = ki[act][:, None] * dld + bi[act][:, None] * dldd
        use1 = g1 <= g2
        G = np.where(use1, g1, g2)
        Gd = np.where(use1, g1d, g2d)
        k, has = _first_up(G, g2p[act])
        E = 0.5 * muc[act][:, None] * ssd**2 + 0.5 * kp[act][:, None] * ss**2
        bound = dl + rr_[act][:, None] * ss + rr_[act][:, None] * np.sqrt(2 * E / kp[act][:, None])
        pf = bound < 0
        kf = np.argmax(pf, axis=1)
        hasf = pf.any(axis=1)
        allt = np.concatenate([t2[act][:, None], tau], axis=1)
        allg = np.concatenate([g2p[act][:, None], G], axis=1)
        alld = np.concatenate([d2p[act][:, None], Gd], axis=1)
        lim = np.where(hasf, kf + 1, G.shape[1] + 1)
        sus = _hermite_rows(allg, alld, allt, lim)
        ev_first = has & (~hasf | (k <= kf))
        done_final = hasf & ~ev_first & ~sus
        fin[act[done_final]] = True
        dead = ev_first | (sus & ~done_final)
        t2[act] = tau[:, -1]
        g2p[act] = G[:, -1]
        d2p[act] = Gd[:, -1]
        first2[act] = False
        act = act[~done_final & ~dead]
    okrows = rows[fin]
    out["ok"][okrows] = True
    out["t_imp"][okrows] = t_end[okrows]
    out["u_rel_f"][okrows] = -gd[fin]
    out["peak_force"][okrows] = peak[okrows]
    return out
