"""The linear model of one impact and the rules that resolve it from the parameters.

:class:`Model` holds what the solvers need (masses, probe gains, preload, contact law).
:func:`resolve_model` applies the paper's and the spec's rules to one parameter set
(eq. 13 for ``k_c``, eq. 20 for ``b_c``, eq. 21 for ``b_i``, eqs. 11-12 and 25 for the
impedance gains) and says in one line what is wrong when it cannot; :func:`resolve_batch`
applies the same rules to arrays of parameter sets (sweeps, Monte Carlo). The formulas are
written once, in :func:`resolve_arrays`, and both use them.

All quantities are SI.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dockfit.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.params import Params

__all__ = [
    "MAX_SCALE_RATIO",
    "RESOLVE_NAMES",
    "SIM_RANGES",
    "Model",
    "ResolvedBatch",
    "default_mode",
    "resolve_arrays",
    "resolve_batch",
    "resolve_model",
]

FArr = NDArray[np.float64]
BArr = NDArray[np.bool_]


@dataclass(frozen=True)
class Model:
    """Resolved linear model of one simulation (SI).

    The probe force on the tip (from the Chaser base) is
    ``F_c = k_p s + k_d s' + gamma F_i + preload + friction sign(s')`` while the tip slides,
    free of its stop (``preload = k_cp p`` only for the pretensioned passive spring); a tip at
    rest on the base (``s' = 0``) stays there while the force needed to hold it differs from
    the rest of ``F_c`` by at most ``friction`` (Coulomb's law). The contact force is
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
    friction : float
        Coulomb friction force between the tip and the base (the probe's guide), N (0: none).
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
    friction: float = 0.0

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
    "force": (0.0, 1e9, "N"),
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


#: Names that a resolution takes: the parameter keys, the closing speed and the impedance
#: parameters (NaN = not given).
RESOLVE_NAMES: tuple[str, ...] = (
    "m_c", "m_t", "m_pt", "k_cp", "p", "p_eq13", "k_c", "b_c", "f_cp", "k_i", "b_i", "b_i_frac",
    "d_dc", "t_d", "u0", "k_f", "b_f", "m_f",
)  # fmt: skip

#: Why a parameter set has no probe model (codes of ``resolve_arrays()["missing"]``).
_MISSING = {
    1: "impedance mode needs k_c (or k_cp and p for eq. 13, or --k-f and --b-f); give --k-c",
    2: "passive mode with a pretension p > 0 needs the spring stiffness k_cp; give --k-cp",
    3: "passive mode needs k_c or k_cp; give --k-c or --k-cp",
    4: "--k-f, --b-f and --m-f apply to --mode impedance only; drop them for passive",
}


def resolve_arrays(cols: Mapping[str, ArrayLike], mode: str) -> dict[str, FArr]:
    """The resolution formulas, elementwise over parameter sets (no validation).

    Parameters
    ----------
    cols : mapping of name to array_like
        Values of :data:`RESOLVE_NAMES` (missing names and NaN entries are "not given"),
        broadcast to one shape.
    mode : {"impedance", "passive"}
        Probe model.

    Returns
    -------
    dict of ndarray
        ``k_p, k_d, gamma, preload, k_i, b_i, friction`` (the :class:`Model`), ``k_c, b_c, k_f, b_f,
        m_f, b_i_frac, p, mu, mu_c_ef``, and ``missing`` (0, or the code of the missing
        probe parameter).
    """
    from dockfit import theory
    from dockfit.params import DEFAULT_B_I_FRAC, DEFAULT_K_I

    arrs = [np.asarray(cols.get(k, np.nan), dtype=float) for k in RESOLVE_NAMES]
    shape = np.broadcast_shapes(*(a.shape for a in arrs))
    c = {k: np.broadcast_to(a, shape) for k, a in zip(RESOLVE_NAMES, arrs, strict=True)}
    given = {k: ~np.isnan(v) for k, v in c.items()}
    m_c, m_t, m_pt, u0 = c["m_c"], c["m_t"], c["m_pt"], c["u0"]
    with np.errstate(all="ignore"):
        mu = np.asarray(theory.two_body_mass(m_c, m_t), dtype=float)
        k_i = np.where(given["k_i"], c["k_i"], DEFAULT_K_I)
        crit = np.asarray(theory.contact_critical_damping(mu, k_i), dtype=float)
        frac_in = np.where(given["b_i_frac"], c["b_i_frac"], DEFAULT_B_I_FRAC)
        b_i = np.where(given["b_i"], c["b_i"], frac_in * crit)
        b_i_frac = np.where(given["b_i"], c["b_i"] / crit, frac_in)
        mu_c = np.asarray(theory.chaser_effective_mass(m_pt, m_c), dtype=float)
        p = np.where(given["p"], c["p"], 0.0)
        friction = np.where(given["f_cp"], c["f_cp"], 0.0)
        missing = np.zeros(shape, np.int64)
        nan = np.full(shape, np.nan)
        if mode == "impedance":
            mf = np.where(given["m_f"], c["m_f"], m_pt)
            both = given["k_f"] & given["b_f"]
            kp_ab, kd_ab = theory.controller_gains(c["k_f"], c["b_f"], mf, m_pt, m_c)
            k_c0 = np.where(
                given["k_c"],
                c["k_c"],
                np.where(
                    given["k_cp"],
                    theory.equivalent_stiffness_self_consistent(
                        c["k_cp"], np.where(given["p_eq13"], c["p_eq13"], p), u0, mu
                    ),
                    np.asarray(theory.controller_gains(c["k_f"], 0.0, mf, m_pt, m_c)[0]),
                ),
            )
            missing = np.where(~both & ~given["k_c"] & ~given["k_cp"] & ~given["k_f"], 1, 0)
            b_c0 = np.where(given["b_c"], c["b_c"], theory.tip_critical_damping(m_pt, k_c0))
            kf_c, bf_c = theory.impedance_parameters(k_c0, b_c0, mf, m_pt, m_c)
            kf = np.where(given["k_f"], c["k_f"], kf_c)
            bf = np.where(given["b_f"], c["b_f"], bf_c)
            kp_c, kd_c = theory.controller_gains(kf, bf, mf, m_pt, m_c)
            k_p = np.where(both, kp_ab, kp_c)
            k_d = np.where(both, kd_ab, kd_c)
            kf_r, bf_r = theory.impedance_parameters(k_p, k_d, mf, m_pt, m_c)
            k_f_r, b_f_r, m_f_r = np.asarray(kf_r), np.asarray(bf_r), mf
            gamma = mu_c * (mf / m_pt - 1.0) / mf
            preload = np.zeros(shape)
        else:
            pre = p > 0
            k_p = np.where(pre, c["k_cp"], np.where(given["k_c"], c["k_c"], c["k_cp"]))
            missing = np.where(
                given["k_f"] | given["b_f"] | given["m_f"],
                4,
                np.where(pre & ~given["k_cp"], 2, np.where(~given["k_c"] & ~given["k_cp"], 3, 0)),
            )
            preload = np.where(pre, c["k_cp"] * p, 0.0)
            k_d = np.where(given["b_c"], c["b_c"], theory.tip_critical_damping(m_pt, k_p))
            k_f_r = b_f_r = m_f_r = nan
            gamma = np.zeros(shape)
    return {
        "k_p": np.asarray(k_p, dtype=float),
        "k_d": np.asarray(k_d, dtype=float),
        "gamma": np.asarray(gamma, dtype=float),
        "preload": np.asarray(preload, dtype=float),
        "k_i": np.asarray(k_i, dtype=float),
        "b_i": np.asarray(b_i, dtype=float),
        "friction": np.asarray(friction, dtype=float),
        "k_c": np.asarray(k_p, dtype=float),
        "b_c": np.asarray(k_d, dtype=float),
        "k_f": np.asarray(k_f_r, dtype=float),
        "b_f": np.asarray(b_f_r, dtype=float),
        "m_f": np.asarray(m_f_r, dtype=float),
        "b_i_frac": np.asarray(b_i_frac, dtype=float),
        "p": np.asarray(p, dtype=float),
        "mu": mu,
        "mu_c_ef": mu_c,
        "missing": np.asarray(missing),
    }


def _scale_ratio_ok(m_c: FArr, m_pt: FArr, m_t: FArr, r: Mapping[str, FArr], ok: BArr) -> BArr:
    """Rows whose contact-matrix time scales span at most :data:`MAX_SCALE_RATIO`."""
    n = m_c.size
    M_c = m_c + m_pt
    with np.errstate(all="ignore"):
        mu_c = m_c * m_pt / M_c
        A = np.zeros((n, 4, 4))
        Fi = np.zeros((n, 4))
        Fi[:, 1], Fi[:, 3] = r["k_i"], r["b_i"]
        Fc = np.zeros((n, 4))
        Fc[:, 0], Fc[:, 2] = r["k_p"], r["k_d"]
        Fc += r["gamma"][:, None] * Fi
        A[:, 0, 2] = 1.0
        A[:, 1, 3] = 1.0
        A[:, 2] = -Fc / mu_c[:, None] + Fi / m_pt[:, None]
        A[:, 3] = Fc / m_pt[:, None] - Fi * (1.0 / m_pt + 1.0 / m_t)[:, None]
        fin = ok & np.all(np.isfinite(A.reshape(n, -1)), axis=1)
        A[~fin] = np.eye(4)
        lam = np.abs(np.linalg.eigvals(A))
        pos = np.isfinite(lam) & (lam > 0)
        hi = np.max(np.where(pos, lam, 0.0), axis=1)
        lo = np.min(np.where(pos, lam, np.inf), axis=1)
        good: BArr = fin & pos.any(axis=1) & (hi / lo <= MAX_SCALE_RATIO)
    return good


def _rows_valid(c: Mapping[str, FArr], r: Mapping[str, FArr]) -> BArr:
    """Elementwise: every check of :func:`resolve_model` passes."""
    from dockfit.params import _NON_NEGATIVE, _POSITIVE

    def rng(v: FArr, kind: str) -> BArr:
        lo, hi, _ = SIM_RANGES[kind]
        out: BArr = (v >= lo) & (v <= hi)
        return out

    def opt(v: FArr, kind: str) -> BArr:
        out: BArr = np.isnan(v) | rng(v, kind)
        return out

    u0 = c["u0"]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(u0) & (u0 > 0) & rng(u0, "speed")
        for k in ("m_c", "m_t", "m_pt", "k_cp", "p", "p_eq13", "k_c", "b_c", "f_cp", "k_i",
                  "b_i", "b_i_frac", "d_dc", "t_d"):  # fmt: skip
            v = c[k]
            g = ~np.isnan(v)
            bad = g & ~np.isfinite(v)
            if k in _POSITIVE:
                bad |= g & (v <= 0)
            if k in _NON_NEGATIVE:
                bad |= g & (v < 0)
            if k == "b_i_frac":
                bad |= g & (v > 10)
            ok &= ~bad
        for k in ("m_c", "m_t", "m_pt"):
            ok &= rng(c[k], "mass")
        for k in ("k_c", "k_cp", "k_i"):
            ok &= opt(c[k], "stiffness")
        for k in ("b_c", "b_i"):
            ok &= opt(c[k], "damping")
        ok &= opt(c["f_cp"], "force")
        ok &= opt(c["m_f"], "mass") & opt(c["k_f"], "stiffness") & opt(c["b_f"], "damping")
        for k in ("k_f", "m_f"):
            v = c[k]
            ok &= np.isnan(v) | (np.isfinite(v) & (v > 0))
        ok &= np.isnan(c["b_f"]) | (np.isfinite(c["b_f"]) & (c["b_f"] >= 0))
        ok &= r["missing"] == 0
        ok &= (r["k_p"] > 0) & (r["k_d"] >= 0)
        ok &= rng(r["k_p"], "stiffness") & rng(r["k_d"], "damping") & rng(r["b_i"], "damping")
    out: BArr = np.asarray(ok, dtype=bool)
    return out


@dataclass
class ResolvedBatch:
    """Parameter sets resolved by :func:`resolve_batch`.

    Attributes
    ----------
    values : dict of ndarray
        The resolved values (see :func:`resolve_arrays`), one entry per set.
    ok : ndarray of bool
        The set is valid (its model can be simulated).
    error : list of (str or None)
        The one-line reason where not ok (the message :func:`resolve_model` gives).
    """

    values: dict[str, FArr]
    ok: BArr
    error: list[str | None]

    def model_arrays(self) -> dict[str, FArr]:
        """Arrays of the :class:`Model` fields (valid rows only are meaningful).

        Returns
        -------
        dict of ndarray
            ``m_c, m_pt, m_t, k_p, k_d, gamma, preload, k_i, b_i, friction``.
        """
        return {k: self.values[k] for k in ("m_c", "m_pt", "m_t", "k_p", "k_d", "gamma",
                                            "preload", "k_i", "b_i", "friction")}  # fmt: skip


def resolve_batch(cols: Mapping[str, ArrayLike], mode: str) -> ResolvedBatch:
    """Resolve many parameter sets at once, with the rules of :func:`resolve_model`.

    Parameters
    ----------
    cols : mapping of name to array_like
        Values of :data:`RESOLVE_NAMES` (1-D arrays or scalars, broadcast together; NaN or
        a missing name is "not given").
    mode : {"impedance", "passive"}
        Probe model.

    Returns
    -------
    ResolvedBatch
        Resolved values, validity and the reason for every invalid set.

    Raises
    ------
    ParameterError
        On an unknown mode.
    """
    if mode not in ("impedance", "passive"):
        raise ParameterError(f"mode {mode!r} is unknown; use 'impedance' or 'passive'")
    arrs = {k: np.atleast_1d(np.asarray(cols.get(k, np.nan), dtype=float)) for k in RESOLVE_NAMES}
    shape = np.broadcast_shapes(*(a.shape for a in arrs.values()))
    c = {k: np.broadcast_to(a, shape).reshape(-1) for k, a in arrs.items()}
    r = resolve_arrays(c, mode)
    ok = _rows_valid(c, r)
    ok &= _scale_ratio_ok(c["m_c"], c["m_pt"], c["m_t"], r, ok)
    values = dict(r)
    for k in ("m_c", "m_t", "m_pt", "u0", "k_cp", "d_dc", "t_d"):
        values[k] = c[k]
    error: list[str | None] = [None] * ok.size
    for i in np.flatnonzero(~ok):
        error[int(i)] = _row_message(c, int(i), mode)
    return ResolvedBatch(values=values, ok=ok, error=error)


def _row_message(c: Mapping[str, FArr], i: int, mode: str) -> str:
    """The message of :func:`resolve_model` for parameter set ``i``."""
    from dockfit.params import PARAM_KEYS, Params

    def val(k: str) -> float | None:
        v = float(c[k][i])
        return None if math.isnan(v) else v

    try:
        params = Params(**{k: val(k) for k in PARAM_KEYS})
        u0 = val("u0")
        resolve_model(
            params, math.nan if u0 is None else u0, mode=mode, k_f=val("k_f"), b_f=val("b_f"),
            m_f=val("m_f"),
        )  # fmt: skip
    except ParameterError as exc:
        return exc.message
    return "the parameters cannot be simulated"  # pragma: no cover - the checks agree (tested)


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

    Raises
    ------
    ParameterError
        When a parameter is missing, out of range, or the model cannot be simulated.
    """
    from dockfit.params import Params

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
    if params.f_cp is not None:
        _in_range("f_cp", params.f_cp, "force")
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
    cols: dict[str, float] = {
        k: (math.nan if v is None else float(v)) for k, v in params.to_dict().items()
    }
    cols.update(
        u0=u0,
        k_f=math.nan if k_f is None else k_f,
        b_f=math.nan if b_f is None else b_f,
        m_f=math.nan if m_f is None else m_f,
    )
    r = {k: float(v) for k, v in resolve_arrays(cols, mode).items()}
    if r["missing"]:
        raise ParameterError(_MISSING[int(r["missing"])])
    k_p, k_d, b_i = r["k_p"], r["k_d"], r["b_i"]
    if k_p <= 0:
        raise ParameterError(f"the probe stiffness resolves to {k_p:g} N/m; it must be positive")
    if k_d < 0:
        raise ParameterError(f"the probe damping resolves to {k_d:g} N·s/m; it must be >= 0")
    _in_range("the probe stiffness", k_p, "stiffness")
    _in_range("the probe damping", k_d, "damping")
    _in_range("the contact damping b_i", b_i, "damping")
    model = Model(
        m_c=m_c, m_pt=m_pt, m_t=m_t, k_p=k_p, k_d=k_d, gamma=r["gamma"], preload=r["preload"],
        k_i=r["k_i"], b_i=b_i, friction=r["friction"],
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

    def opt(k: str) -> float | None:
        return None if math.isnan(r[k]) else r[k]

    resolved: dict[str, float | None] = {
        "m_c": m_c,
        "m_t": m_t,
        "m_pt": m_pt,
        "k_c": k_p,
        "b_c": k_d,
        "k_p": k_p,
        "k_d": k_d,
        "k_f": opt("k_f"),
        "b_f": opt("b_f"),
        "m_f": opt("m_f"),
        "gamma": r["gamma"],
        "k_cp": params.k_cp,
        "p": r["p"],
        "preload": r["preload"],
        "k_i": r["k_i"],
        "b_i": b_i,
        "b_i_frac": r["b_i_frac"],
        "f_cp": r["friction"],
        "mu": r["mu"],
        "mu_c_ef": r["mu_c_ef"],
    }
    return model, resolved


def _contact_matrix(m: Model, preload: float | None = None) -> tuple[FArr, FArr]:
    """4x4 matrix and affine term of ``(s, delta, s', delta')`` in contact (tip free).

    ``preload`` (N) is the constant part of the probe force (default ``m.preload``; a
    sliding tip adds its friction to it).
    """
    Fi = np.array([0.0, m.k_i, 0.0, m.b_i])
    Fc = np.array([m.k_p, 0.0, m.k_d, 0.0]) + m.gamma * Fi
    A = np.zeros((4, 4))
    A[0, 2] = 1.0
    A[1, 3] = 1.0
    A[2] = -Fc / m.mu_c + Fi / m.m_pt
    A[3] = Fc / m.m_pt - Fi * (1.0 / m.m_pt + 1.0 / m.m_t)
    P = m.preload if preload is None else preload
    f = np.array([0.0, 0.0, -P / m.mu_c, P / m.m_pt])
    return A, f


#: Names whose presence (given or varied) means an impedance controller.
IMPEDANCE_NAMES: frozenset[str] = frozenset({"k_c", "k_f", "b_f", "m_f"})


def default_mode(
    params: Params, *, gains: bool = False, varied: Iterable[str] = (), identified: bool = False
) -> str:
    """The probe model the parameters describe, when no mode is given (the spec's rule).

    Passive when they describe a passive spring: ``k_cp`` given, no ``k_c`` and no
    impedance gains (given or varied), or a spring of ``identify``'s output; impedance
    otherwise.

    Parameters
    ----------
    params : Params
        The base parameters.
    gains : bool, optional
        Whether impedance parameters (``k_f``, ``b_f``, ``m_f``) were given.
    varied : iterable of str, optional
        Names a grid varies or a study samples (varying ``k_c`` or a gain means impedance).
    identified : bool, optional
        Whether the parameters are a spring of ``identify``'s output (always passive).

    Returns
    -------
    str
        ``"passive"`` or ``"impedance"``.
    """
    if identified:
        return "passive"
    if gains or IMPEDANCE_NAMES & set(varied):
        return "impedance"
    return "passive" if params.k_cp is not None and params.k_c is None else "impedance"
