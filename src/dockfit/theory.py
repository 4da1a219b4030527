"""The paper's equations as small pure functions (Mitros et al., eqs. 1-25).

Every function is vectorised: arguments may be floats or numpy arrays that broadcast,
and the result has their broadcast shape (a 0-d array is returned as a float). All
quantities are SI. The equation number is in each name's docstring.

A few results that the paper uses but does not number are here too, named for what
they compute (:func:`kelvin_voigt_restitution`, :func:`equivalent_stiffness_self_consistent`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "PassiveImpact",
    "Prediction",
    "cavity_length_from_times",
    "chaser_effective_mass",
    "chatter_amplitude",
    "contact_critical_damping",
    "contact_damping_from_series",
    "contact_phase",
    "controller_force_pd",
    "controller_gains",
    "damped_frequency",
    "damping_ratio",
    "damping_ratio_from_restitution",
    "describing_function_stiffness",
    "describing_function_times",
    "docking_success",
    "entering_time",
    "equivalent_stiffness_self_consistent",
    "exiting_time",
    "impact_time",
    "impact_time_from_params",
    "impedance_force",
    "impedance_parameters",
    "kelvin_voigt_restitution",
    "natural_frequency",
    "passive_equivalent",
    "predict",
    "pretension_from_impact_time",
    "pretension_from_stiffness",
    "pretensioned_impact_time_undamped",
    "pretensioned_spring_impact",
    "relative_speeds",
    "series_damping",
    "series_stiffness",
    "slow_mode_mass",
    "stiffness_from_impact_time",
    "tip_critical_damping",
    "total_time",
    "two_body_mass",
]

FloatOrArray = float | NDArray[np.float64]

_ZETA_MAX = 0.999


def _out(x: Any) -> FloatOrArray:
    a = np.asarray(x, dtype=float)
    return float(a) if a.ndim == 0 else a


def _a(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=float)


# --- Section II: docking times -------------------------------------------------------


def total_time(t_en: ArrayLike, t_imp: ArrayLike, t_ex: ArrayLike) -> FloatOrArray:
    """Time the probe tip stays in the drogue cavity, eq. 1: ``t_tot = t_en + t_imp + t_ex``.

    Parameters
    ----------
    t_en, t_imp, t_ex : float or array_like
        Entering, impact and exiting times, s.

    Returns
    -------
    float or ndarray
        ``t_tot``, s.
    """
    return _out(_a(t_en) + _a(t_imp) + _a(t_ex))


def docking_success(t_tot: ArrayLike, t_d: ArrayLike) -> bool | NDArray[np.bool_]:
    """Docking success condition, eq. 2: ``t_tot >= t_d``.

    Parameters
    ----------
    t_tot : float or array_like
        Total time in the cavity, s.
    t_d : float or array_like
        Required docking (latch) time, s.

    Returns
    -------
    bool or ndarray of bool
        True where docking succeeds (NaN inputs give False).
    """
    r = np.asarray(_a(t_tot) >= _a(t_d))
    return bool(r) if r.ndim == 0 else r


def entering_time(d_dc: ArrayLike, u_rel_0: ArrayLike) -> FloatOrArray:
    """Entering time, eq. 3: ``t_en = d_dc / u_rel_0``.

    Parameters
    ----------
    d_dc : float or array_like
        Drogue cavity length, m.
    u_rel_0 : float or array_like
        Closing speed before impact, m/s (positive).

    Returns
    -------
    float or ndarray
        ``t_en``, s.
    """
    return _out(_a(d_dc) / _a(u_rel_0))


def exiting_time(d_dc: ArrayLike, u_rel_f: ArrayLike) -> FloatOrArray:
    """Exiting time, eq. 24: ``t_ex = d_dc / u_rel_f``.

    Parameters
    ----------
    d_dc : float or array_like
        Drogue cavity length, m.
    u_rel_f : float or array_like
        Separation speed after impact, m/s (positive).

    Returns
    -------
    float or ndarray
        ``t_ex``, s (inf where ``u_rel_f <= 0``: the probe never leaves).
    """
    d = _a(d_dc)
    u = _a(u_rel_f)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(u > 0, d / np.where(u > 0, u, 1.0), np.inf)
    return _out(t)


def relative_speeds(
    xdot_c_0: ArrayLike, xdot_t_0: ArrayLike, xdot_c_f: ArrayLike, xdot_t_f: ArrayLike
) -> tuple[FloatOrArray, FloatOrArray]:
    """Closing and separation speeds, eq. 23, with the spec's signs.

    ``u_rel_0 = xdot_c_0 - xdot_t_0`` (positive when approaching) and
    ``u_rel_f = xdot_t_f - xdot_c_f`` (positive when separating). The paper writes both
    as Target minus Chaser; the spec reports both as positive speeds.

    Parameters
    ----------
    xdot_c_0, xdot_t_0 : float or array_like
        Chaser and Target velocities just before impact along the approach axis, m/s.
    xdot_c_f, xdot_t_f : float or array_like
        Chaser and Target velocities after impact, m/s.

    Returns
    -------
    u_rel_0, u_rel_f : float or ndarray
        Closing and separation speeds, m/s.
    """
    return _out(_a(xdot_c_0) - _a(xdot_t_0)), _out(_a(xdot_t_f) - _a(xdot_c_f))


# --- Section III: impedance controller ------------------------------------------------


def chaser_effective_mass(m_pt: ArrayLike, m_c: ArrayLike) -> FloatOrArray:
    """Effective mass of the Chaser, eq. 9: ``mu_c_ef = m_pt m_c / (m_pt + m_c)``.

    Parameters
    ----------
    m_pt : float or array_like
        Probe-tip mass, kg.
    m_c : float or array_like
        Chaser mass, kg.

    Returns
    -------
    float or ndarray
        ``mu_c_ef``, kg.
    """
    a, b = _a(m_pt), _a(m_c)
    return _out(a * b / (a + b))


def impedance_force(
    F_i: ArrayLike,
    dx: ArrayLike,
    dv: ArrayLike,
    *,
    m_f: ArrayLike,
    b_f: ArrayLike,
    k_f: ArrayLike,
    m_pt: ArrayLike,
    m_c: ArrayLike,
) -> FloatOrArray:
    """Actuator force that realises the impedance filter of eq. 7, eq. 8.

    ``F_c = F_i mu_c_ef (m_f/m_pt - 1)/m_f + mu_c_ef b_f (xdot_c - xdot_pt)/m_f
    + mu_c_ef k_f (x_c - x_pt)/m_f``.

    Parameters
    ----------
    F_i : float or array_like
        Contact force on the tip, N (positive pushes the tip back).
    dx : float or array_like
        ``x_c - x_pt``, m (deviation from the rest offset).
    dv : float or array_like
        ``xdot_c - xdot_pt``, m/s.
    m_f, b_f, k_f : float or array_like
        Impedance mass (kg), damping (N·s/m) and stiffness (N/m).
    m_pt, m_c : float or array_like
        Probe-tip and Chaser masses, kg.

    Returns
    -------
    float or ndarray
        ``F_c``, N.
    """
    mu = _a(chaser_effective_mass(m_pt, m_c))
    mf = _a(m_f)
    return _out(
        _a(F_i) * mu * (mf / _a(m_pt) - 1.0) / mf
        + mu * _a(b_f) * _a(dv) / mf
        + mu * _a(k_f) * _a(dx) / mf
    )


def controller_force_pd(
    dx: ArrayLike, dv: ArrayLike, k_p: ArrayLike, k_d: ArrayLike
) -> FloatOrArray:
    """Controller force with ``m_f = m_pt``, eq. 10: ``F_c = k_d (xdot_c - xdot_pt) + k_p (x_c - x_pt)``.

    Parameters
    ----------
    dx : float or array_like
        ``x_c - x_pt``, m.
    dv : float or array_like
        ``xdot_c - xdot_pt``, m/s.
    k_p : float or array_like
        Proportional gain, N/m.
    k_d : float or array_like
        Derivative gain, N·s/m.

    Returns
    -------
    float or ndarray
        ``F_c``, N.
    """
    return _out(_a(k_d) * _a(dv) + _a(k_p) * _a(dx))


def controller_gains(
    k_f: ArrayLike, b_f: ArrayLike, m_f: ArrayLike, m_pt: ArrayLike, m_c: ArrayLike
) -> tuple[FloatOrArray, FloatOrArray]:
    """Controller gains from impedance parameters, eq. 11.

    ``k_d = mu_c_ef b_f / m_f`` and ``k_p = mu_c_ef k_f / m_f``.

    Parameters
    ----------
    k_f : float or array_like
        Impedance stiffness, N/m.
    b_f : float or array_like
        Impedance damping, N·s/m.
    m_f : float or array_like
        Impedance mass, kg.
    m_pt, m_c : float or array_like
        Probe-tip and Chaser masses, kg.

    Returns
    -------
    k_p, k_d : float or ndarray
        Gains, N/m and N·s/m.
    """
    mu = _a(chaser_effective_mass(m_pt, m_c))
    return _out(mu * _a(k_f) / _a(m_f)), _out(mu * _a(b_f) / _a(m_f))


def passive_equivalent(k_p: ArrayLike, k_d: ArrayLike) -> tuple[FloatOrArray, FloatOrArray]:
    """Passive spring-damper equivalent of the controller, eq. 12: ``k_c = k_p``, ``b_c = k_d``.

    Parameters
    ----------
    k_p : float or array_like
        Proportional gain, N/m.
    k_d : float or array_like
        Derivative gain, N·s/m.

    Returns
    -------
    k_c, b_c : float or ndarray
        Probe stiffness (N/m) and damping (N·s/m).
    """
    return _out(k_p), _out(k_d)


def impedance_parameters(
    k_p: ArrayLike, k_d: ArrayLike, m_f: ArrayLike, m_pt: ArrayLike, m_c: ArrayLike
) -> tuple[FloatOrArray, FloatOrArray]:
    """Impedance parameters from the gains, eq. 25: ``b_f = k_d m_f/mu_c_ef``, ``k_f = k_p m_f/mu_c_ef``.

    Parameters
    ----------
    k_p : float or array_like
        Proportional gain (``= k_c`` by eq. 12), N/m.
    k_d : float or array_like
        Derivative gain (``= b_c`` by eq. 12), N·s/m.
    m_f : float or array_like
        Impedance mass (``= m_pt`` in the paper), kg.
    m_pt, m_c : float or array_like
        Probe-tip and Chaser masses, kg.

    Returns
    -------
    k_f, b_f : float or ndarray
        Impedance stiffness (N/m) and damping (N·s/m).
    """
    mu = _a(chaser_effective_mass(m_pt, m_c))
    return _out(_a(k_p) * _a(m_f) / mu), _out(_a(k_d) * _a(m_f) / mu)


# --- Section IV: passive system ------------------------------------------------------


def describing_function_stiffness(k_cp: ArrayLike, p: ArrayLike, A: ArrayLike) -> FloatOrArray:
    """Equivalent stiffness of a pretensioned spring, eq. 13: ``k_c = k_cp + 4 k_cp p / (pi A)``.

    Parameters
    ----------
    k_cp : float or array_like
        Stiffness of the pretensioned spring, N/m.
    p : float or array_like
        Pretension length, m.
    A : float or array_like
        Chatter amplitude, m: the peak-to-peak spring deflection of the slow impact mode
        (the spec's convention).

    Returns
    -------
    float or ndarray
        ``k_c``, N/m.
    """
    return _out(_a(k_cp) + 4.0 * _a(k_cp) * _a(p) / (np.pi * _a(A)))


def chatter_amplitude(u_rel_0: ArrayLike, mu: ArrayLike, k_c: ArrayLike) -> FloatOrArray:
    """Self-consistent amplitude of eq. 13: ``A = 2 u_rel_0 sqrt(mu / k_c)``.

    The peak-to-peak deflection of an undamped half-cycle of the slow mode that starts
    at the closing speed ``u_rel_0`` (twice the velocity amplitude over ``omega_0``).

    Parameters
    ----------
    u_rel_0 : float or array_like
        Closing speed, m/s.
    mu : float or array_like
        Two-body mass of eq. 22, kg.
    k_c : float or array_like
        Equivalent probe stiffness, N/m.

    Returns
    -------
    float or ndarray
        ``A``, m.
    """
    return _out(2.0 * _a(u_rel_0) * np.sqrt(_a(mu) / _a(k_c)))


def equivalent_stiffness_self_consistent(
    k_cp: ArrayLike, p: ArrayLike, u_rel_0: ArrayLike, mu: ArrayLike
) -> FloatOrArray:
    """Solve eq. 13 together with :func:`chatter_amplitude` for ``k_c``.

    With ``A = 2 u sqrt(mu/k_c)``, eq. 13 reads ``k_c = k_cp + c sqrt(k_c)`` with
    ``c = 2 k_cp p / (pi u sqrt(mu))``, a quadratic in ``s = sqrt(k_c)`` whose positive
    root is ``s = (c + sqrt(c**2 + 4 k_cp)) / 2``.

    Parameters
    ----------
    k_cp : float or array_like
        Stiffness of the pretensioned spring, N/m.
    p : float or array_like
        Pretension length, m.
    u_rel_0 : float or array_like
        Closing speed, m/s.
    mu : float or array_like
        Two-body mass of eq. 22, kg.

    Returns
    -------
    float or ndarray
        ``k_c``, N/m (``k_cp`` where ``p = 0``).
    """
    kcp = _a(k_cp)
    c = 2.0 * kcp * _a(p) / (np.pi * _a(u_rel_0) * np.sqrt(_a(mu)))
    s = 0.5 * (c + np.sqrt(c * c + 4.0 * kcp))
    return _out(s * s)


def pretension_from_stiffness(
    k_c: ArrayLike, k_cp: ArrayLike, u_rel_0: ArrayLike, mu: ArrayLike
) -> FloatOrArray:
    """Invert the self-consistent eq. 13: the pretension ``p`` that gives ``k_c``.

    ``p = (k_c - k_cp) pi u sqrt(mu) / (2 k_cp sqrt(k_c))``.

    Parameters
    ----------
    k_c : float or array_like
        Equivalent stiffness, N/m.
    k_cp : float or array_like
        Spring stiffness, N/m.
    u_rel_0 : float or array_like
        Closing speed, m/s.
    mu : float or array_like
        Two-body mass, kg.

    Returns
    -------
    float or ndarray
        ``p``, m.
    """
    kc = _a(k_c)
    kcp = _a(k_cp)
    return _out((kc - kcp) * np.pi * _a(u_rel_0) * np.sqrt(_a(mu)) / (2.0 * kcp * np.sqrt(kc)))


def impact_time(omega_d: ArrayLike) -> FloatOrArray:
    """Impact duration as a half-period, eq. 14: ``t_imp = pi / omega_d``.

    Parameters
    ----------
    omega_d : float or array_like
        Damped slow natural frequency, rad/s.

    Returns
    -------
    float or ndarray
        ``t_imp``, s (NaN where the mode is overdamped).
    """
    w = _a(omega_d)
    with np.errstate(divide="ignore", invalid="ignore"):
        return _out(np.where(w > 0, np.pi / np.where(w > 0, w, 1.0), np.nan))


def damped_frequency(zeta: ArrayLike, omega_0: ArrayLike) -> FloatOrArray:
    """Damped frequency, eq. 15: ``omega_d = sqrt(1 - zeta**2) omega_0``.

    Parameters
    ----------
    zeta : float or array_like
        Damping ratio, 1.
    omega_0 : float or array_like
        Undamped natural frequency, rad/s.

    Returns
    -------
    float or ndarray
        ``omega_d``, rad/s (NaN for ``zeta >= 1``).
    """
    z = _a(zeta)
    with np.errstate(invalid="ignore"):
        return _out(np.where(z < 1, np.sqrt(np.clip(1 - z * z, 0, None)) * _a(omega_0), np.nan))


def natural_frequency(k: ArrayLike, mu: ArrayLike) -> FloatOrArray:
    """Slow natural frequency, eq. 16: ``omega_0 = sqrt(k / mu)``.

    Parameters
    ----------
    k : float or array_like
        Series stiffness of eq. 18, N/m.
    mu : float or array_like
        Two-body mass of eq. 22, kg.

    Returns
    -------
    float or ndarray
        ``omega_0``, rad/s.
    """
    return _out(np.sqrt(_a(k) / _a(mu)))


def friction_equivalent_damping(f: ArrayLike, omega: ArrayLike, a: ArrayLike) -> FloatOrArray:
    """Describing function of Coulomb friction as a viscous damper: ``b_eq = 4 f / (pi omega a)``.

    A friction ``f`` on a sinusoidal motion of amplitude ``a`` and frequency ``omega``
    dissipates ``2 f a`` per half cycle, as much as a damper ``b_eq`` (``b_eq omega a**2 pi
    / 2``) does.

    Parameters
    ----------
    f : array_like
        Coulomb friction force, N.
    omega : array_like
        Frequency of the motion, rad/s.
    a : array_like
        Amplitude of the motion (half its peak-to-peak), m.

    Returns
    -------
    float or ndarray
        Equivalent viscous damping, N·s/m.
    """
    return _out(4.0 * _a(f) / (np.pi * _a(omega) * _a(a)))


def damping_ratio(b: ArrayLike, k: ArrayLike, mu: ArrayLike) -> FloatOrArray:
    """Damping ratio, eq. 17: ``zeta = b / (2 sqrt(k mu))``.

    Parameters
    ----------
    b : float or array_like
        Series damping of eq. 19, N·s/m.
    k : float or array_like
        Series stiffness of eq. 18, N/m.
    mu : float or array_like
        Two-body mass, kg.

    Returns
    -------
    float or ndarray
        ``zeta``, 1.
    """
    return _out(_a(b) / (2.0 * np.sqrt(_a(k) * _a(mu))))


def series_stiffness(k_c: ArrayLike, k_i: ArrayLike) -> FloatOrArray:
    """Springs in series, eq. 18: ``k = k_c k_i / (k_c + k_i)``.

    Parameters
    ----------
    k_c : float or array_like
        Probe stiffness, N/m.
    k_i : float or array_like
        Contact stiffness, N/m (``inf`` gives ``k_c``).

    Returns
    -------
    float or ndarray
        ``k``, N/m.
    """
    kc, ki = _a(k_c), _a(k_i)
    return _out(np.where(np.isinf(ki), kc, kc * ki / (kc + np.where(np.isinf(ki), 1.0, ki))))


def series_damping(b_c: ArrayLike, b_i: ArrayLike) -> FloatOrArray:
    """Dampers in series, eq. 19: ``b = b_c b_i / (b_c + b_i)``.

    Parameters
    ----------
    b_c : float or array_like
        Probe damping, N·s/m.
    b_i : float or array_like
        Contact damping, N·s/m (``inf`` gives ``b_c``).

    Returns
    -------
    float or ndarray
        ``b``, N·s/m (0 where both are 0).
    """
    bc, bi = _a(b_c), _a(b_i)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = bc + np.where(np.isinf(bi), 1.0, bi)
        r = np.where(np.isinf(bi), bc, np.where(s > 0, bc * bi / np.where(s > 0, s, 1.0), 0.0))
    return _out(r)


def tip_critical_damping(m_pt: ArrayLike, k_c: ArrayLike) -> FloatOrArray:
    """Probe damping for a critically damped tip, eq. 20: ``b_c = 2 sqrt(m_pt k_c)``.

    Parameters
    ----------
    m_pt : float or array_like
        Probe-tip mass, kg.
    k_c : float or array_like
        Probe stiffness, N/m.

    Returns
    -------
    float or ndarray
        ``b_c``, N·s/m.
    """
    return _out(2.0 * np.sqrt(_a(m_pt) * _a(k_c)))


def contact_critical_damping(mu: ArrayLike, k_i: ArrayLike) -> FloatOrArray:
    """Critical contact damping, eq. 21 as printed: ``b_i_cr = 2 sqrt(mu k_i)``.

    Parameters
    ----------
    mu : float or array_like
        Two-body mass of eq. 22, kg (the paper's choice of mass).
    k_i : float or array_like
        Contact stiffness, N/m.

    Returns
    -------
    float or ndarray
        ``b_i_cr``, N·s/m.
    """
    return _out(2.0 * np.sqrt(_a(mu) * _a(k_i)))


def two_body_mass(m_c: ArrayLike, m_t: ArrayLike) -> FloatOrArray:
    """Equivalent two-body mass, eq. 22: ``mu = m_c m_t / (m_c + m_t)``.

    Parameters
    ----------
    m_c : float or array_like
        Chaser mass, kg.
    m_t : float or array_like
        Target mass, kg.

    Returns
    -------
    float or ndarray
        ``mu``, kg.
    """
    a, b = _a(m_c), _a(m_t)
    return _out(a * b / (a + b))


def impact_time_from_params(
    k_c: ArrayLike, b_c: ArrayLike, k_i: ArrayLike, b_i: ArrayLike, m_c: ArrayLike, m_t: ArrayLike
) -> FloatOrArray:
    """Eqs. 14-19 and 22 composed: the impact time of the two-body equivalent.

    Parameters
    ----------
    k_c, b_c : float or array_like
        Probe stiffness (N/m) and damping (N·s/m).
    k_i, b_i : float or array_like
        Contact stiffness (N/m) and damping (N·s/m); ``inf`` for a rigid contact.
    m_c, m_t : float or array_like
        Chaser and Target masses, kg.

    Returns
    -------
    float or ndarray
        ``t_imp``, s.
    """
    mu = two_body_mass(m_c, m_t)
    k = series_stiffness(k_c, k_i)
    b = series_damping(b_c, b_i)
    zeta = damping_ratio(b, k, mu)
    return impact_time(damped_frequency(zeta, natural_frequency(k, mu)))


def kelvin_voigt_restitution(zeta: ArrayLike) -> FloatOrArray:
    """Restitution of a linear spring-damper contact that ends when its force vanishes.

    Not numbered in the paper. A half-cycle of ``x'' + 2 zeta w x' + w**2 x = 0`` from
    ``x = 0, x' = u`` ends when ``k x + b x' = 0``, at phase ``pi - 2 atan(zeta/sqrt(1-zeta**2))``;
    the separation speed ratio is then
    ``exp(-zeta (pi - 2 atan(zeta / sqrt(1 - zeta**2))) / sqrt(1 - zeta**2))``.

    Parameters
    ----------
    zeta : float or array_like
        Damping ratio of the slow mode, 1 (< 1).

    Returns
    -------
    float or ndarray
        ``e = u_rel_f / u_rel_0``, 1.
    """
    z = _a(zeta)
    with np.errstate(invalid="ignore"):
        s = np.sqrt(np.clip(1 - z * z, 0, None))
        phase = np.pi - 2.0 * np.arctan2(z, s)
        e = np.where(z < 1, np.exp(-z * phase / np.where(s > 0, s, 1.0)), 0.0)
    return _out(e)


# --- inversions of the paper's model (identification) -----------------------------------


def contact_phase(zeta: ArrayLike) -> FloatOrArray:
    """Phase of the damped slow mode at which a Kelvin-Voigt contact force returns to zero.

    ``pi - 2 atan(zeta / sqrt(1 - zeta^2))``: the contact ends before eq. 14's half period
    because the damper force cancels the spring force first; ``t_imp = phase / omega_d``
    (:func:`kelvin_voigt_restitution` uses the same end). For ``zeta -> 0`` this is eq. 14's
    ``pi``.

    Parameters
    ----------
    zeta : float or array_like
        Damping ratio, 1 (clipped to ``[0, 0.999]``).

    Returns
    -------
    float or ndarray
        The phase, rad.
    """
    z = np.clip(_a(zeta), 0.0, _ZETA_MAX)
    return _out(np.pi - 2.0 * np.arctan2(z, np.sqrt(1.0 - z * z)))


def damping_ratio_from_restitution(e: float) -> float:
    """Invert :func:`kelvin_voigt_restitution`: the damping ratio that gives a restitution.

    Parameters
    ----------
    e : float
        Restitution ``u_rel_f / u_rel_0``, 1.

    Returns
    -------
    float
        ``zeta`` (0 for ``e >= 1``; NaN when ``e`` is not finite, ``<= 0`` or below what
        ``zeta < 0.999`` gives).
    """
    from dockfit._optimize import brent_root

    if not np.isfinite(e) or e <= 0:
        return float("nan")
    if e >= 1:
        return 0.0
    lo = float(kelvin_voigt_restitution(_ZETA_MAX))
    if e <= lo:
        return float("nan")
    return brent_root(lambda z: float(kelvin_voigt_restitution(z)) - e, 0.0, _ZETA_MAX)


def stiffness_from_impact_time(
    t_imp: float, mu: float, zeta: float = 0.0, k_i: float = float("inf")
) -> float:
    """Invert eqs. 14-16 and 18: the probe stiffness ``k_c`` that an impact time implies.

    ``omega_d = pi / t_imp`` (eq. 14), ``k = mu (omega_d / sqrt(1 - zeta^2))^2``
    (eqs. 15-16) and eq. 18 solved for ``k_c = k k_i / (k_i - k)``.

    Parameters
    ----------
    t_imp : float
        Impact time, s.
    mu : float
        Two-body mass (eq. 22), kg.
    zeta : float, optional
        Damping ratio of the slow mode (eq. 17), 1.
    k_i : float, optional
        Contact stiffness, N/m (``inf`` = rigid).

    Returns
    -------
    float
        ``k_c``, N/m (NaN if the inputs cannot give one, e.g. ``k >= k_i``).
    """
    if not (np.isfinite(t_imp) and t_imp > 0 and np.isfinite(zeta) and 0 <= zeta < 1):
        return float("nan")
    k = mu * (np.pi / t_imp) ** 2 / (1.0 - zeta * zeta)
    if np.isinf(k_i):
        return float(k)
    if k >= k_i:
        return float("nan")
    return float(k * k_i / (k_i - k))


def contact_damping_from_series(b: float, b_c: float) -> float:
    """Invert eq. 19 for the contact damping: ``b_i = b b_c / (b_c - b)``.

    Parameters
    ----------
    b : float
        Series (effective) damping of eq. 19, N·s/m.
    b_c : float
        Probe damping, N·s/m.

    Returns
    -------
    float
        ``b_i``, N·s/m; NaN where ``b >= b_c`` (eq. 19 only gives ``b < b_c``: the losses
        exceed what dampers in series allow).
    """
    if not (np.isfinite(b) and np.isfinite(b_c)) or b < 0 or b >= b_c:
        return float("nan")
    return float(b * b_c / (b_c - b))


def cavity_length_from_times(
    t_tot: ArrayLike, t_imp: ArrayLike, u_rel_0: ArrayLike, u_rel_f: ArrayLike
) -> FloatOrArray:
    """Solve eqs. 1, 3 and 24 for the cavity length: ``d_dc = (t_tot - t_imp)/(1/u0 + 1/u_f)``.

    Parameters
    ----------
    t_tot, t_imp : float or array_like
        Total and impact times, s.
    u_rel_0, u_rel_f : float or array_like
        Closing and separation speeds, m/s.

    Returns
    -------
    float or ndarray
        ``d_dc``, m (NaN where an input is missing or a speed is not positive).
    """
    tt, ti, u0, uf = (_a(x) for x in (t_tot, t_imp, u_rel_0, u_rel_f))
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (u0 > 0) & (uf > 0)
        x = 1.0 / np.where(ok, u0, 1.0) + 1.0 / np.where(ok, uf, 1.0)
        d = np.where(ok, (tt - ti) / x, np.nan)
    return _out(d)


def describing_function_times(
    *,
    k_cp: ArrayLike,
    p: ArrayLike,
    b: ArrayLike,
    u_rel_0: ArrayLike,
    mu: ArrayLike,
    k_i: ArrayLike = np.inf,
) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray, FloatOrArray]:
    """The paper's describing-function model of the pretensioned spring, composed.

    ``k_c`` from eq. 13 (self-consistent amplitude, :func:`equivalent_stiffness_self_consistent`),
    ``k`` eq. 18, ``zeta`` eq. 17 with the effective damping ``b``, the impact time
    ``contact_phase(zeta) / omega_d`` (eqs. 14-16 with the force-zero end of the contact) and
    the Kelvin-Voigt restitution. This is eq. 13's *equivalent linear spring*, not the
    pretensioned spring itself (see :func:`pretensioned_spring_impact`).

    Parameters
    ----------
    k_cp : float or array_like
        Spring stiffness, N/m.
    p : float or array_like
        Pretension, m.
    b : float or array_like
        Effective damping of the slow mode (eq. 19's ``b``), N·s/m.
    u_rel_0 : float or array_like
        Closing speeds, m/s.
    mu : float or array_like
        Two-body masses, kg.
    k_i : float or array_like, optional
        Contact stiffness, N/m.

    Returns
    -------
    k_c, zeta, t_imp, u_rel_f : float or ndarray
        N/m, 1, s, m/s.
    """
    k_c = _a(equivalent_stiffness_self_consistent(k_cp, p, u_rel_0, mu))
    k = _a(series_stiffness(k_c, k_i))
    zeta = _a(damping_ratio(b, k, mu))
    zc = np.clip(zeta, 0.0, _ZETA_MAX)
    w_d = np.sqrt(k / _a(mu)) * np.sqrt(1.0 - zc * zc)
    t_imp = _a(contact_phase(zc)) / w_d
    u_f = _a(kelvin_voigt_restitution(zc)) * _a(u_rel_0)
    return _out(k_c), _out(zeta), _out(t_imp), _out(u_f)


# --- the pretensioned spring itself (section IV, exact) ---------------------------------


def slow_mode_mass(m_c: ArrayLike, m_t: ArrayLike, m_pt: ArrayLike) -> FloatOrArray:
    """Two-body mass of the slow impact mode, the probe tip riding with the Target.

    While the tip is pressed against the drogue it moves with the Target, so the probe spring
    couples the Chaser base ``m_c`` with ``m_t + m_pt``:
    ``mu = m_c (m_t + m_pt) / (m_c + m_t + m_pt)``. Eq. 22 is its ``m_pt -> 0`` limit.

    Parameters
    ----------
    m_c, m_t, m_pt : float or array_like
        Chaser base, Target and probe-tip masses, kg.

    Returns
    -------
    float or ndarray
        ``mu``, kg.
    """
    a, b = _a(m_c), _a(m_t) + _a(m_pt)
    return _out(a * b / (a + b))


def pretensioned_impact_time_undamped(
    k_cp: ArrayLike, p: ArrayLike, u_rel_0: ArrayLike, mu: ArrayLike
) -> FloatOrArray:
    """Exact impact time of the undamped pretensioned spring against its stop.

    With a massless tip and a rigid contact, the spring deflection ``y`` obeys
    ``mu y'' + k_cp y = -k_cp p`` from ``y = 0, y' = u_rel_0``; the contact ends when the tip
    is back on its stop (``y = 0``) at ``t_imp = (2 / omega) atan(u_rel_0 sqrt(k_cp mu) / (k_cp p))``,
    ``omega = sqrt(k_cp / mu)``; ``p = 0`` gives eq. 14's ``pi / omega``. For ``p`` much smaller
    than the amplitude, ``t_imp ~ pi / omega - 2 p / u_rel_0``, where eq. 13 gives
    ``pi / omega - p / u_rel_0``: eq. 13's pretension is twice the physical one.

    Parameters
    ----------
    k_cp : float or array_like
        Spring stiffness, N/m.
    p : float or array_like
        Pretension (preload length), m.
    u_rel_0 : float or array_like
        Closing speed, m/s.
    mu : float or array_like
        Slow-mode mass (:func:`slow_mode_mass`), kg.

    Returns
    -------
    float or ndarray
        ``t_imp``, s.
    """
    k, m = _a(k_cp), _a(mu)
    w = np.sqrt(k / m)
    return _out(2.0 / w * np.arctan2(_a(u_rel_0) * np.sqrt(k * m), k * _a(p)))


def pretension_from_impact_time(
    t_imp: ArrayLike, k_cp: ArrayLike, u_rel_0: ArrayLike, mu: ArrayLike
) -> FloatOrArray:
    """Invert :func:`pretensioned_impact_time_undamped`: the pretension one impact implies.

    ``p = u_rel_0 / (omega tan(omega t_imp / 2))``; one speed determines ``p`` when ``k_cp``
    is known.

    Parameters
    ----------
    t_imp : float or array_like
        Impact time, s.
    k_cp : float or array_like
        Spring stiffness, N/m.
    u_rel_0 : float or array_like
        Closing speed, m/s.
    mu : float or array_like
        Slow-mode mass, kg.

    Returns
    -------
    float or ndarray
        ``p``, m; negative where ``t_imp`` exceeds the half period ``pi / omega`` (the data
        imply less than no pretension), NaN where ``t_imp <= 0``.
    """
    w = np.sqrt(_a(k_cp) / _a(mu))
    t = _a(t_imp)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(t > 0, _a(u_rel_0) / (w * np.tan(0.5 * w * t)), np.nan)
    return _out(p)


class PassiveImpact(NamedTuple):
    """Outcome of :func:`pretensioned_spring_impact` (arrays of the broadcast shape).

    Attributes
    ----------
    t_imp : float or ndarray
        Impact time, s.
    u_rel_f : float or ndarray
        Separation speed, m/s.
    on_stop : bool or ndarray
        True where the contact ended with the tip back on its stop (``y = 0``), False where
        the contact force vanished first.
    """

    t_imp: FloatOrArray
    u_rel_f: FloatOrArray
    on_stop: bool | NDArray[np.bool_]


def pretensioned_spring_impact(
    k_cp: ArrayLike,
    p: ArrayLike,
    b_c: ArrayLike,
    u_rel_0: ArrayLike,
    mu: ArrayLike,
    f_cp: ArrayLike = 0.0,
) -> PassiveImpact:
    """Exact impact of the passive pretensioned spring-damper in the slow-mode limit.

    Section IV's probe, solved without eq. 13's describing function: the tip rests on a stop
    with the preload ``P = k_cp p`` and lifts at first contact; with a massless tip and a
    rigid contact the spring deflection ``y`` obeys
    ``mu y'' + b_c y' + k_cp y = -P``, ``y(0) = 0``, ``y'(0) = u_rel_0``. The contact ends at the
    first ``t > 0`` where the tip is back on its stop (``y = 0``) or the contact force
    ``P + k_cp y + b_c y'`` vanishes, and ``u_rel_f = -y'(t_imp)``. The force zero has the closed
    form ``omega_d t = pi/2 + atan2(B, A)``; the stop is found by a safeguarded Newton
    iteration on the monotone branch after the peak deflection. ``p = 0`` gives the
    Kelvin-Voigt contact of :func:`kelvin_voigt_restitution` and :func:`contact_phase`;
    ``b_c = 0`` gives :func:`pretensioned_impact_time_undamped` and ``u_rel_f = u_rel_0``.
    This is what ``dockfit simulate --mode passive --p`` solves in the limit ``m_pt -> 0``,
    ``k_i -> inf``.

    With Coulomb friction ``f_cp`` in the probe's guide the force is ``P + k_cp y + b_c y' +
    f_cp sign(y')``: the compression (``y' > 0``) and the extension (``y' < 0``) are each
    the same oscillator about a shifted rest point, solved in closed form from the peak
    deflection ``y_1`` (where ``y' = 0``, ``omega_d t_1 = atan2(u_0 omega_d, sigma u_0 +
    omega_0^2 (P + f_cp)/k_cp)``). A probe whose spring force there, ``P + k_cp y_1``, does
    not exceed ``f_cp`` stays compressed: the bodies move on together (``u_rel_f = 0`` at
    ``t_1``). Otherwise the extension ends at the force zero ``omega_d t_2 = atan2(1, lambda)``
    or earlier on the stop (bisection on its monotone branch).

    Parameters
    ----------
    k_cp : float or array_like
        Spring stiffness, N/m.
    p : float or array_like
        Pretension (preload length), m (>= 0).
    b_c : float or array_like
        Probe damping in parallel with the spring, N·s/m (>= 0).
    u_rel_0 : float or array_like
        Closing speed, m/s.
    mu : float or array_like
        Slow-mode mass (:func:`slow_mode_mass`), kg.
    f_cp : float or array_like, optional
        Coulomb friction force of the probe's guide, N (>= 0; default none).

    Returns
    -------
    PassiveImpact
        ``t_imp`` (s), ``u_rel_f`` (m/s) and ``on_stop``; NaN where the slow mode is not
        underdamped (``b_c >= 2 sqrt(k_cp mu)``).
    """
    arrs = np.broadcast_arrays(*(_a(x) for x in (k_cp, p, b_c, u_rel_0, mu, f_cp)))
    shape = arrs[0].shape
    k, a, b, u0, m, fr = (np.array(x, dtype=float).reshape(-1) for x in arrs)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        sig = b / (2.0 * m)
        w0s = k / m
        wd = np.sqrt(np.where(w0s > sig * sig, w0s - sig * sig, np.nan))
        lam = sig / wd
        c = (u0 + sig * a) / wd
        d = (sig * u0 + w0s * a) / wd
        th_f = 0.5 * np.pi + np.arctan2(k * c - b * d, k * a + b * u0)
        on_stop = (a > 0) & (_stop_gap(th_f, a, c, lam) < 0)
        th = th_f.copy()
        if np.any(on_stop):
            th[on_stop] = _stop_phase(
                a[on_stop], c[on_stop], d[on_stop], u0[on_stop], lam[on_stop], th_f[on_stop]
            )
        t = th / wd
        uf = -np.exp(-lam * th) * (u0 * np.cos(th) - d * np.sin(th))
        fx = fr > 0
        if np.any(fx):
            t[fx], uf[fx], on_stop[fx] = _friction_impact(
                k[fx], a[fx], fr[fx], u0[fx], m[fx], sig[fx], wd[fx]
            )
    ok = np.isfinite(wd)
    return PassiveImpact(
        _out(np.where(ok, t, np.nan).reshape(shape)),
        _out(np.where(ok, uf, np.nan).reshape(shape)),
        _bool_out((on_stop & ok).reshape(shape)),
    )


def _friction_impact(
    k: NDArray[np.float64],
    a: NDArray[np.float64],
    f: NDArray[np.float64],
    u0: NDArray[np.float64],
    m: NDArray[np.float64],
    sig: NDArray[np.float64],
    wd: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Impact time, separation speed and ``on_stop`` of the slow mode with Coulomb friction.

    ``z = y + (P +- f)/k`` obeys the free damped oscillator in each half of the impact (see
    :func:`pretensioned_spring_impact`); ``a`` is the pretension length (m), ``sig`` and
    ``wd`` the decay rate and damped frequency (1/s).
    """
    w0s = k / m
    lam = sig / wd
    a1 = a + f / k  # compression: the rest point of z is y = -(P + f)/k
    th1 = np.arctan2(u0 * wd, sig * u0 + w0s * a1)
    z1 = np.exp(-lam * th1) * (a1 * np.cos(th1) + (u0 + sig * a1) / wd * np.sin(th1))
    y1 = z1 - a1
    held = k * (y1 + a) <= f
    a2 = a - f / k  # extension
    z0 = y1 + a2
    th_f = np.arctan2(1.0, lam)

    def gap(th: NDArray[np.float64]) -> NDArray[np.float64]:  # z - a2 (y up to the shift)
        return np.asarray(z0 * np.exp(-lam * th) * (np.cos(th) + lam * np.sin(th)) - a2)

    on_stop = ~held & (a > 0) & (gap(th_f) < 0)
    th2 = th_f.copy()
    if np.any(on_stop):
        th2[on_stop] = _extension_stop_phase(z0[on_stop], lam[on_stop], a2[on_stop], th_f[on_stop])
    uf = z0 * (w0s / wd) * np.exp(-lam * th2) * np.sin(th2)
    t = (th1 + th2) / wd
    t = np.where(held, th1 / wd, t)
    uf = np.where(held, 0.0, uf)
    return t, uf, on_stop


def _extension_stop_phase(
    z0: NDArray[np.float64],
    lam: NDArray[np.float64],
    a2: NDArray[np.float64],
    th_f: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Phase of the stop during the extension: the root of ``z0 e^{-lam th}(cos th + lam sin
    th) = a2`` on ``(0, th_f)``, where the left side falls monotonically (safeguarded Newton)."""
    lo = np.zeros_like(th_f)
    th = np.clip(np.arccos(np.clip(a2 / z0, -1.0, 1.0)), lo, th_f)  # the undamped root

    zl = -z0 * (1.0 + lam * lam)

    def g_gp(th: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # the gap and its derivative, sharing the exponential and the circular functions
        e, co, si = np.exp(-lam * th), np.cos(th), np.sin(th)
        return z0 * e * (co + lam * si) - a2, zl * e * si

    return _falling_roots(g_gp, lo, th_f.copy(), th)


def _falling_roots(
    g_gp: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    x0: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Elementwise roots of ``g`` on ``[lo, hi]`` where it falls through zero: safeguarded
    Newton (a bisection step wherever Newton would leave the bracket), vectorised.

    ``g_gp(x)`` returns ``g(x)`` and ``g'(x)`` together (they share their exponential and
    circular functions).
    """
    x = x0
    for _ in range(100):
        gx, d = g_gp(x)
        pos = gx > 0
        lo = np.where(pos, x, lo)
        hi = np.where(pos, hi, x)
        new = x - gx / np.where(d != 0, d, -1.0)
        new = np.where((new >= lo) & (new <= hi), new, 0.5 * (lo + hi))
        step = np.abs(new - x)
        x = new
        if float(step.max()) <= 1e-13:
            break
    return np.asarray(x)


def _bool_out(x: NDArray[np.bool_]) -> bool | NDArray[np.bool_]:
    return bool(x) if x.ndim == 0 else x


def _stop_gap(th: NDArray[np.float64], a: Any, c: Any, lam: Any) -> NDArray[np.float64]:
    """``y`` (up to a positive factor) at phase ``th``: ``e^{-lam th}(a cos + c sin) - a``."""
    return np.asarray(np.exp(-lam * th) * (a * np.cos(th) + c * np.sin(th)) - a, dtype=float)


def _stop_phase(
    a: NDArray[np.float64],
    c: NDArray[np.float64],
    d: NDArray[np.float64],
    u0: NDArray[np.float64],
    lam: NDArray[np.float64],
    th_f: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Phase of ``y = 0`` on the falling branch ``(theta_peak, theta_force_zero)``."""
    lo = np.arctan2(u0, d)  # y' = 0: the peak deflection
    th = np.clip(2.0 * np.arctan2(c, a), lo, th_f)  # the undamped root
    ca, cb = c - lam * a, lam * c + a

    def g_gp(th: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # _stop_gap and its derivative, sharing the exponential and the circular functions
        e, co, si = np.exp(-lam * th), np.cos(th), np.sin(th)
        return e * (a * co + c * si) - a, e * (ca * co - cb * si)

    return _falling_roots(g_gp, lo, th_f.copy(), th)


# --- composed predictions --------------------------------------------------------------


@dataclass(frozen=True)
class Prediction:
    """The paper's closed-form prediction for one case (theory column of Tables 1-3).

    Attributes
    ----------
    mu : float
        Two-body mass (eq. 22), kg.
    k_c, b_c : float
        Probe stiffness (given or eq. 13) and damping (given or eq. 20).
    k_i, b_i : float
        Contact stiffness and damping used.
    k, b, zeta, omega_0, omega_d : float
        Eqs. 18, 19, 17, 16, 15.
    t_imp : float
        Eq. 14, s.
    restitution, u_rel_f : float
        Force-zero Kelvin–Voigt restitution of the slow mode and ``e u_rel_0``.
    t_en, t_ex, t_tot : float or None
        Eqs. 3, 24, 1 (None without ``d_dc``).
    docked : bool or None
        Eq. 2 (None without ``d_dc`` or ``t_d``).
    """

    mu: float
    k_c: float
    b_c: float
    k_i: float
    b_i: float
    k: float
    b: float
    zeta: float
    omega_0: float
    omega_d: float
    t_imp: float
    restitution: float
    u_rel_f: float
    t_en: float | None
    t_ex: float | None
    t_tot: float | None
    docked: bool | None

    def to_dict(self) -> dict[str, float | bool | None]:
        """Return the prediction as a JSON-able dict.

        Returns
        -------
        dict
            Field name to value.
        """
        return dict(self.__dict__)


def predict(
    *,
    m_c: float,
    m_t: float,
    m_pt: float,
    u_rel_0: float,
    k_c: float | None = None,
    k_cp: float | None = None,
    p: float | None = None,
    b_c: float | None = None,
    k_i: float = np.inf,
    b_i: float | None = None,
    b_i_frac: float | None = None,
    d_dc: float | None = None,
    t_d: float | None = None,
) -> Prediction:
    """Compose the paper's equations for one case.

    ``k_c`` is taken as given, else from eq. 13 solved self-consistently with
    ``k_cp`` and ``p``; ``b_c`` as given, else eq. 20; ``b_i`` as given, else
    ``b_i_frac`` times eq. 21, else infinite (rigid contact: eq. 19 gives ``b = b_c``).

    Parameters
    ----------
    m_c, m_t, m_pt : float
        Masses, kg.
    u_rel_0 : float
        Closing speed, m/s.
    k_c, k_cp, p, b_c, k_i, b_i, b_i_frac, d_dc, t_d : float, optional
        As in :class:`dockfit.params.Params`.

    Returns
    -------
    Prediction
        The theory values.
    """
    from dockfit.errors import ParameterError

    mu = float(two_body_mass(m_c, m_t))
    if k_c is None:
        if k_cp is None:
            raise ParameterError("the theory needs k_c, or k_cp (with p) for eq. 13")
        k_c = float(equivalent_stiffness_self_consistent(k_cp, p or 0.0, u_rel_0, mu))
    if b_c is None:
        b_c = float(tip_critical_damping(m_pt, k_c))
    if b_i is None:
        b_i = (
            float(b_i_frac * contact_critical_damping(mu, k_i)) if b_i_frac is not None else np.inf
        )
    k = float(series_stiffness(k_c, k_i))
    b = float(series_damping(b_c, b_i))
    zeta = float(damping_ratio(b, k, mu))
    w0 = float(natural_frequency(k, mu))
    wd = float(damped_frequency(zeta, w0))
    t_imp = float(impact_time(wd))
    e = float(kelvin_voigt_restitution(zeta))
    u_f = e * u_rel_0
    t_en = t_ex = t_tot = None
    docked = None
    if d_dc is not None:
        t_en = float(entering_time(d_dc, u_rel_0))
        t_ex = float(exiting_time(d_dc, u_f))
        t_tot = float(total_time(t_en, t_imp, t_ex))
        if t_d is not None:
            docked = bool(docking_success(t_tot, t_d))
    return Prediction(
        mu=mu,
        k_c=float(k_c),
        b_c=float(b_c),
        k_i=float(k_i),
        b_i=float(b_i),
        k=k,
        b=b,
        zeta=zeta,
        omega_0=w0,
        omega_d=wd,
        t_imp=t_imp,
        restitution=e,
        u_rel_f=u_f,
        t_en=t_en,
        t_ex=t_ex,
        t_tot=t_tot,
        docked=docked,
    )
