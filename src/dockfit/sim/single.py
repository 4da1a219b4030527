"""One simulated impact: :func:`simulate` (exact piecewise solution or the solve_ivp reference)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from dockfit.sim.result import SimResult

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.params import Params

__all__ = ["simulate"]

_DENSE_N = 1500


def simulate(
    params: Params,
    u0: float,
    *,
    mode: str | None = None,
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
    method: str = "exact",
    dense: bool = True,
) -> SimResult:
    """Simulate one impact from first contact to final separation.

    Parameters
    ----------
    params : dockfit.params.Params
        Experiment parameters: ``m_c, m_t, m_pt`` and the probe (``k_c`` / ``b_c``, or
        ``k_cp`` and ``p``); optional ``k_i``, ``b_i`` / ``b_i_frac``, ``d_dc``, ``t_d``.
    u0 : float
        Closing speed at first contact, m/s (the Target starts at rest).
    mode : {"impedance", "passive"}, optional
        ``impedance``: controller of eqs. 10-11 (eq. 8 when ``m_f != m_pt``), gains from
        ``k_f, b_f`` (eq. 11) or ``k_p = k_c, k_d = b_c`` (eq. 12); ``passive``: the
        spring-damper of section IV with the pretension stop when ``p > 0``. Default: what
        the parameters describe (:func:`dockfit.sim.model.default_mode`: passive for a
        spring given by ``k_cp`` without ``k_c`` or impedance gains, else impedance).
    k_f, b_f, m_f : float, optional
        Impedance stiffness (N/m), damping (N·s/m) and mass (kg, default ``m_pt``).
    method : {"exact", "ivp"}, optional
        Exact piecewise solution (default) or the ``solve_ivp`` reference.
    dense : bool, optional
        Fill the dense histories (``t``, ``x_c``, ...); ``False`` skips them (sweeps).

    Returns
    -------
    SimResult
        Histories, events and ``t_imp, u_rel_f, restitution, peak_force, t_en, t_ex,
        t_tot, docked``.

    Raises
    ------
    dockfit.errors.ParameterError
        When parameters are missing or out of range.
    """
    from dockfit import theory
    from dockfit.errors import ParameterError
    from dockfit.sim.core import run_exact_checked
    from dockfit.sim.model import default_mode, resolve_model

    if mode is None:
        mode = default_mode(params, gains=any(v is not None for v in (k_f, b_f, m_f)))
    if method not in ("exact", "ivp"):
        raise ParameterError(f"method {method!r} is unknown; use 'exact' or 'ivp'")
    model, resolved = resolve_model(params, u0, mode=mode, k_f=k_f, b_f=b_f, m_f=m_f)
    u0 = float(u0)
    traj: Any
    if method == "exact":
        traj = run_exact_checked(model, u0)
    else:
        from dockfit.sim.core import run_checked
        from dockfit.sim.reference import run_ivp

        if model.friction > 0:
            raise ParameterError(
                "the solve_ivp reference has no guide friction (f_cp); use the exact solver "
                "(--method exact) for a probe with friction"
            )

        traj = run_checked(run_ivp, model, u0)
    m = model
    y = np.asarray(traj.final_state, dtype=float)
    v_cm = (m.m_c * y[1] + m.m_pt * y[3]) / m.M_c
    u_rel_f = float(y[5] - v_cm)
    ci = traj.contact_intervals
    t_imp = float(ci[-1, 1] - ci[0, 0]) if len(ci) else 0.0
    t_en = t_ex = t_tot = None
    docked = None
    warnings: list[str] = []
    resolved["d_dc"] = params.d_dc
    resolved["t_d"] = params.t_d
    if params.d_dc is not None:
        t_en = float(theory.entering_time(params.d_dc, u0))
        t_ex = float(theory.exiting_time(params.d_dc, u_rel_f))
        t_tot = float(theory.total_time(t_en, t_imp, t_ex))
        if params.t_d is not None:
            docked = bool(theory.docking_success(t_tot, params.t_d))
        if not math.isfinite(t_ex):
            warnings.append("the probe never leaves the drogue (u_rel_f <= 0): t_ex is infinite")
    res = SimResult(
        mode=mode,
        method=method,
        u0=u0,
        events=[(float(t), k) for t, k in traj.events],
        contact_intervals=ci,
        t_imp=t_imp,
        u_rel_f=u_rel_f,
        restitution=u_rel_f / u0,
        peak_force=float(traj.peak_force),
        peak_force_controller=math.nan,
        t_en=t_en,
        t_ex=t_ex,
        t_tot=t_tot,
        docked=docked,
        resolved=resolved,
        _traj=traj,
        warnings=warnings,
    )
    if dense:
        res.set_grid(_dense_grid(t_imp, traj.events))
        inside = (res.t >= 0) & (res.t <= t_imp)
        res.peak_force_controller = (
            float(np.max(np.abs(res.F_c[inside]))) if np.any(inside) else 0.0
        )
        if res.F_i.size:
            res.peak_force = max(res.peak_force, float(np.max(res.F_i)))
    return res


def _dense_grid(t_imp: float, events: list[tuple[float, str]]) -> np.ndarray:
    T = t_imp if t_imp > 0 else 1e-3
    base = np.linspace(-0.1 * T, 1.3 * T, _DENSE_N)
    ev = np.array([t for t, _ in events], dtype=float)
    offs = np.geomspace(1e-7 * T, 2e-2 * T, 40)
    extra = (ev[:, None] + offs[None, :]).ravel()
    return np.unique(np.concatenate([base, ev, extra, ev - 1e-9 * T]))
