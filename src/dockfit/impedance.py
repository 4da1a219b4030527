"""Impedance design (eqs. 8-13, 20, 25) and the design question of eq. 2.

:func:`design` turns the experiment parameters into the controller gains and impedance
parameters of the paper and, given the closing speed ``u0``, the cavity length ``d_dc``
and the required docking time ``t_d``, answers the design question: the largest probe
stiffness ``k_c`` for which ``t_tot >= t_d`` (eq. 2), both with the closed-form theory
(eqs. 1, 3, 14-22, 24 with the Kelvin–Voigt force-zero restitution) and with the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from dockfit._result import ResultBase
from dockfit.errors import ParameterError
from dockfit.params import DEFAULT_B_I_FRAC, DEFAULT_K_I, Params
from dockfit.warn import collect, warn

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["DesignResult", "design", "k_c_max_search"]

#: Search range of the design question, N/m.
K_C_SEARCH_RANGE: tuple[float, float] = (1e-2, 1e5)


@dataclass
class DesignResult(ResultBase):
    """Impedance design of one configuration (SI).

    It has the shape of every dockfit result (:class:`dockfit._result.ResultBase`):
    :meth:`to_dict`, :meth:`summary`, :meth:`fit_report`, ``_repr_html_`` and
    ``to_pandas(kind)`` (``"design"``: one row); it draws no figures.

    Attributes
    ----------
    mu_c_ef : float
        Chaser effective mass, eq. 9, kg.
    k_c, b_c : float
        Probe stiffness (given or eq. 13, N/m) and damping (given or eq. 20, N·s/m).
    k_c_source, b_c_source : str
        Where they came from: ``given`` (a flag or the Python call), ``from the parameter
        file``, ``identified`` (``--identified``), an equation, or for a probe whose losses
        are the guide's Coulomb friction ``friction equivalent (describing function at
        A = ... mm)``.
    k_p, k_d : float
        Controller gains, eq. 12 (``k_p = k_c``, ``k_d = b_c``).
    m_f, k_f, b_f : float
        Impedance mass (kg, ``m_pt`` unless given), stiffness (N/m) and damping (N·s/m),
        eq. 25.
    u0 : float or None
        Closing speed used, m/s.
    t_tot, docked : float, bool or None
        Theory ``t_tot`` (s) and eq. 2 at this ``k_c`` (needs ``u0, d_dc`` / ``t_d``).
    k_c_max, k_c_max_k_f, k_c_max_b_f : float or None
        Largest ``k_c`` with ``t_tot >= t_d`` by the theory, and its impedance parameters.
    k_c_max_sim, k_c_max_sim_k_f, k_c_max_sim_b_f : float or None
        The same with the simulated ``t_tot`` (impedance mode, exact solver).
    k_c_max_model : str or None
        Description of the models used.
    t_tot_monotone : bool or None
        Whether the theory ``t_tot(k_c)`` was found monotone over the search range.
    f_cp : float or None
        The guide's Coulomb friction the design replaced by ``b_c``, N.
    friction_amplitude : float or None
        The slow mode's deflection amplitude ``a = u0 / omega = u0 sqrt(mu / k_c)`` (half of
        eq. 13's peak-to-peak ``A = 2 u0 sqrt(mu/k_c)``) at which ``b_c = 4 f_cp / (pi omega
        a)`` is the friction's describing function, m.
    friction_check : dict or None
        The answer checked on the friction spring itself (passive mode, exact solver, ``b_c
        = 0``, ``f_cp``, no pretension, stiffness ``k_c``): ``k_c`` (the simulated
        ``k_c_max``), ``t_tot_equivalent`` / ``u_rel_f_equivalent`` (the design's viscous
        equivalent there), ``t_tot_friction`` / ``u_rel_f_friction``, ``k_c_max_friction``
        (the friction spring's own largest ``k_c`` with ``t_tot >= t_d``), ``rel_diff``
        (of the two ``k_c_max``), ``tolerance`` and ``holds``.
    warnings : list of str
        Notes (no solution, non-monotone ``t_tot``, ...), collected from
        :func:`dockfit.warn.warn` by :func:`design`.
    """

    mu_c_ef: float
    k_c: float
    b_c: float
    k_c_source: str
    b_c_source: str
    k_p: float
    k_d: float
    m_f: float
    k_f: float
    b_f: float
    u0: float | None = None
    t_tot: float | None = None
    docked: bool | None = None
    k_c_max: float | None = None
    k_c_max_k_f: float | None = None
    k_c_max_b_f: float | None = None
    k_c_max_sim: float | None = None
    k_c_max_sim_k_f: float | None = None
    k_c_max_sim_b_f: float | None = None
    k_c_max_model: str | None = None
    t_tot_monotone: bool | None = None
    f_cp: float | None = None
    friction_amplitude: float | None = None
    friction_check: dict[str, Any] | None = None
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON object of ``dockfit design``.

        Returns
        -------
        dict
            Every attribute (the spec keys ``mu_c_ef, k_c, b_c, k_p, k_d, m_f, k_f, b_f,
            k_c_max`` and the extras).
        """
        return asdict(self)

    #: Unit of each numeric field (SI), for tables.
    UNITS: ClassVar[dict[str, str]] = {
        "mu_c_ef": "kg", "k_c": "N/m", "b_c": "N·s/m", "k_p": "N/m", "k_d": "N·s/m",
        "m_f": "kg", "k_f": "N/m", "b_f": "N·s/m", "u0": "m/s", "t_tot": "s",
        "k_c_max": "N/m", "k_c_max_k_f": "N/m", "k_c_max_b_f": "N·s/m", "k_c_max_sim": "N/m",
        "k_c_max_sim_k_f": "N/m", "k_c_max_sim_b_f": "N·s/m", "f_cp": "N",
        "friction_amplitude": "m",
    }  # fmt: skip

    table_kinds: ClassVar[dict[str, str]] = {"design": "_design_frame"}

    def summary(self) -> dict[str, Any]:
        """The spec's keys of ``dockfit design`` (the design and, when asked, ``k_c_max``).

        Returns
        -------
        dict
            ``mu_c_ef, k_c, b_c, k_p, k_d, m_f, k_f, b_f``, and ``u0, t_tot, docked,
            k_c_max, k_c_max_k_f, k_c_max_b_f, k_c_max_sim`` where computed.
        """
        keys = ("mu_c_ef", "k_c", "b_c", "k_p", "k_d", "m_f", "k_f", "b_f")
        extra = ("u0", "t_tot", "docked", "k_c_max", "k_c_max_k_f", "k_c_max_b_f", "k_c_max_sim")
        d = self.to_dict()
        return {k: d[k] for k in keys} | {k: d[k] for k in extra if d[k] is not None}

    def fit_report(self) -> str:
        """The text ``dockfit design`` prints: masses, gains, impedance, the design answer.

        Returns
        -------
        str
            Multi-line text.
        """
        lines = [
            "dockfit design (impedance controller of eqs. 10-11 from the passive probe, eq. 12)",
            f"  Chaser effective mass mu_c_ef (eq. 9)  {self.mu_c_ef:.6g} kg",
            f"  probe k_c = {self.k_c:.6g} N/m ({self.k_c_source}), b_c = {self.b_c:.6g} N·s/m ({self.b_c_source})",
            f"  gains k_p = {self.k_p:.6g} N/m, k_d = {self.k_d:.6g} N·s/m (eq. 12)",
            f"  impedance m_f = {self.m_f:.6g} kg, k_f = {self.k_f:.7g} N/m, b_f = {self.b_f:.6g} N·s/m (eq. 25)",
        ]
        if self.t_tot is not None:
            lines.append(
                f"  at u0 = {self.u0 * 1e3 if self.u0 else float('nan'):.4g} mm/s: theory t_tot = "
                f"{self.t_tot:.4g} s, docked: {'yes' if self.docked else 'NO'}"
            )
        if self.k_c_max is not None:
            lines.append(
                f"  largest k_c with t_tot >= t_d (theory):    {self.k_c_max:.5g} N/m "
                f"(k_f = {self.k_c_max_k_f:.5g} N/m, b_f = {self.k_c_max_b_f:.5g} N·s/m)"
            )
        if self.k_c_max_sim is not None:
            lines.append(
                f"  largest k_c with t_tot >= t_d (simulated): {self.k_c_max_sim:.5g} N/m "
                f"(k_f = {self.k_c_max_sim_k_f:.5g} N/m, b_f = {self.k_c_max_sim_b_f:.5g} N·s/m)"
            )
        if self.f_cp is not None and self.friction_amplitude is not None:
            lines.append(
                f"  the losses are the guide's friction f_cp = {self.f_cp:.4g} N: b_c = "
                f"4 f_cp / (pi omega a) = {self.b_c:.4g} N·s/m, its describing function at the "
                f"slow mode's amplitude a = u0/omega = {self.friction_amplitude * 1e3:.4g} mm"
            )
        c = self.friction_check
        if c is not None:
            kf = c.get("k_c_max_friction")
            lines.append(
                f"  check on the friction spring (passive, exact, b_c = 0, f_cp): at k_c = "
                f"{c['k_c']:.5g} N/m t_tot = {c['t_tot_friction']:.4g} s "
                f"(viscous equivalent {c['t_tot_equivalent']:.4g} s); its own largest k_c "
                + (f"{kf:.5g} N/m, " if kf is not None else "none found, ")
                + (f"{c['rel_diff'] * 100:+.2g} % " if c.get("rel_diff") is not None else "")
                + f"-> {'holds' if c['holds'] else 'DOES NOT HOLD'} "
                f"(tolerance {c['tolerance'] * 100:.3g} %)"
            )
        return "\n".join(lines)

    def _design_frame(self) -> pd.DataFrame:
        """One row: every field but the warnings (SI; the units in ``attrs["units"]``).

        Returns
        -------
        pandas.DataFrame
            The design as a one-row table.
        """
        import pandas as pd

        row = {k: v for k, v in self.to_dict().items() if k != "warnings"}
        df = pd.DataFrame([row])
        df.attrs["units"] = {k: u for k, u in self.UNITS.items() if k in df.columns}
        return df

    def _repr_html_(self) -> str:
        import html

        rows = []
        for k, v in self.to_dict().items():
            if k == "warnings" or v is None:
                continue
            shown = f"{v:.6g}" if isinstance(v, float) else str(v)
            unit = self.UNITS.get(k, "")
            rows.append(
                f"<tr><td>{html.escape(k)}</td><td>{html.escape(shown)}</td>"
                f"<td>{html.escape(unit)}</td></tr>"
            )
        warn = "".join(f"<li>{html.escape(w)}</li>" for w in self.warnings)
        return (
            "<table><tr><th>quantity</th><th>value</th><th>unit</th></tr>"
            + "".join(rows)
            + "</table>"
            + (f"<ul>{warn}</ul>" if warn else "")
        )


def k_c_max_search(
    t_tot_of_k: Callable[[float], float],
    t_d: float,
    k_lo: float,
    k_hi: float,
    *,
    n: int = 121,
    rtol: float = 1e-10,
) -> tuple[float | None, bool, str | None]:
    """Largest ``k`` in ``[k_lo, k_hi]`` with ``t_tot(k) >= t_d``, by scan and bracketing.

    The function is sampled on a log grid; if it is monotone the single crossing is refined
    with Brent's method; otherwise the crossing with the largest ``k`` is refined (so a
    non-monotone ``t_tot`` is handled, and reported).

    Parameters
    ----------
    t_tot_of_k : callable
        ``k_c`` (N/m) to ``t_tot`` (s); NaN counts as failing eq. 2.
    t_d : float
        Required docking time, s.
    k_lo, k_hi : float
        Search range, N/m.
    n : int, optional
        Grid size.
    rtol : float, optional
        Relative tolerance on ``k``.

    Returns
    -------
    k_max : float or None
        The answer; ``None`` if no ``k`` in the range satisfies eq. 2 or every ``k`` does
        (see ``note``).
    monotone : bool
        Whether the sampled ``t_tot`` was non-increasing in ``k``.
    note : str or None
        Why there is no answer.
    """
    from dockfit._optimize import brent_root

    ks = np.geomspace(k_lo, k_hi, n)
    tt = np.array([t_tot_of_k(float(k)) for k in ks])
    ok = np.where(np.isfinite(tt), tt >= t_d, False)
    finite = np.isfinite(tt)
    monotone = bool(np.all(np.diff(tt[finite]) <= 1e-12 * np.abs(tt[finite][1:])))
    if not ok.any():
        return None, monotone, f"t_tot < t_d for every k_c in [{k_lo:g}, {k_hi:g}] N/m"
    j = int(np.flatnonzero(ok)[-1])
    if j == n - 1:
        return None, monotone, f"t_tot >= t_d for every k_c up to {k_hi:g} N/m"

    def f(lk: float) -> float:
        v = t_tot_of_k(math.exp(lk))
        return v - t_d if math.isfinite(v) else -1.0

    lk = brent_root(f, math.log(ks[j]), math.log(ks[j + 1]), xtol=rtol, rtol=1e-14)
    return float(math.exp(lk)), monotone, None


def _probe_stiffness(params: Params, u0: float | None) -> tuple[float, str]:
    """``k_c``: given, eq. 13 (``k_cp`` and ``p_eq13``, else ``p``; self-consistent), or ``k_cp``."""
    from dockfit import theory

    if params.k_c is not None:
        return float(params.k_c), "given"
    if params.k_cp is None:
        raise ParameterError("the design needs k_c, or k_cp (with p) for eq. 13; give --k-c")
    p = params.eq13_pretension or 0.0
    if p <= 0:
        return params.k_cp, "k_cp (no pretension)"
    if u0 is None or params.m_t is None:
        raise ParameterError(
            "k_c from eq. 13 needs the closing speed and the Target mass; give --u0 "
            "and --m-t (or give --k-c)"
        )
    assert params.m_c is not None
    mu = float(theory.two_body_mass(params.m_c, params.m_t))
    k_c = float(theory.equivalent_stiffness_self_consistent(params.k_cp, p, u0, mu))
    return k_c, "eq. 13 (self-consistent amplitude)"


def _friction_losses(params: Params) -> bool:
    """The probe's losses are the guide's friction: ``f_cp > 0`` and no viscous ``b_c``."""
    return bool(params.f_cp) and not params.b_c


def _friction_equivalent(params: Params, k_c: float, u0: float | None) -> tuple[float, float]:
    """``b_eq = 4 f / (pi omega a)`` at the slow mode's amplitude ``a = u0 / omega`` and ``a``.

    ``omega = sqrt(k_c / mu)`` (eq. 16, two-body ``mu`` as in eq. 13); a free undamped slow
    mode entered at ``u0`` deflects as ``(u0/omega) sin(omega t)``, so ``a = u0 / omega`` is
    half eq. 13's peak-to-peak ``A = 2 u0 sqrt(mu / k_c)`` and ``b_eq = 4 f / (pi u0)``.
    """
    from dockfit import theory

    assert params.f_cp is not None
    if u0 is None or params.m_t is None:
        raise ParameterError(
            f"the probe's losses are the guide's friction f_cp = {params.f_cp:g} N; its "
            "equivalent viscous damping (the describing function at the slow mode's "
            "amplitude) needs the closing speed and the Target mass; give --u0 and --m-t "
            "(or give --b-c)"
        )
    assert params.m_c is not None
    mu = float(theory.two_body_mass(params.m_c, params.m_t))
    omega = float(theory.natural_frequency(k_c, mu))
    a = u0 / omega
    return float(theory.friction_equivalent_damping(params.f_cp, omega, a)), a


def _gains(
    params: Params, u0: float | None, m_f: float | None, sources: Mapping[str, str] | None = None
) -> DesignResult:
    """Eqs. 9, 12, 20, 25: the gains and impedance parameters of the probe."""
    from dockfit import theory

    assert params.m_c is not None and params.m_pt is not None
    m_c, m_pt = params.m_c, params.m_pt
    mf = m_f if m_f is not None else m_pt
    src = dict(sources or {})
    k_c, k_src = _probe_stiffness(params, u0)
    if params.k_c is not None:
        k_src = src.get("k_c", k_src)
    elif k_src.startswith("eq. 13") and "k_cp" in src:
        k_src = f"{k_src}, k_cp {src['k_cp']}"
    a_fric = None
    if _friction_losses(params):
        b_c, a_fric = _friction_equivalent(params, k_c, u0)
        b_src = (
            f"friction equivalent (describing function at amplitude A/2 = u0/omega = "
            f"{a_fric * 1e3:.4g} mm)"
        )
        if "f_cp" in src:
            b_src += f"; f_cp {src['f_cp']}"
    elif params.b_c is not None:
        b_c, b_src = float(params.b_c), src.get("b_c", "given")
    else:
        b_c, b_src = float(theory.tip_critical_damping(m_pt, k_c)), "eq. 20"
    mu_c = float(theory.chaser_effective_mass(m_pt, m_c))
    k_p, k_d = (float(x) for x in theory.passive_equivalent(k_c, b_c))
    k_f, b_f = (float(x) for x in theory.impedance_parameters(k_p, k_d, mf, m_pt, m_c))
    return DesignResult(
        mu_c_ef=mu_c, k_c=k_c, b_c=b_c, k_c_source=k_src, b_c_source=b_src, k_p=k_p,
        k_d=k_d, m_f=mf, k_f=k_f, b_f=b_f, u0=u0,
        f_cp=float(params.f_cp) if a_fric is not None and params.f_cp else None,
        friction_amplitude=a_fric,
    )  # fmt: skip


def _question_inputs_missing(params: Params, u0: float | None) -> list[str]:
    """What the design question (``k_c_max``) lacks of ``u0, d_dc, t_d, m_t``."""
    have = (("u0", u0), ("d_dc", params.d_dc), ("t_d", params.t_d), ("m_t", params.m_t))
    return [n for n, v in have if v is None]


def _contact_damping(params: Params, mu: float, k_i: float) -> float:
    """``b_i``: given, or ``b_i_frac`` (default) of eq. 21's critical value."""
    from dockfit import theory

    if params.b_i is not None:
        return params.b_i
    frac = params.b_i_frac if params.b_i_frac is not None else DEFAULT_B_I_FRAC
    return frac * float(theory.contact_critical_damping(mu, k_i))


def _answer_question(params: Params, res: DesignResult, u0: float) -> None:
    """The largest ``k_c`` with ``t_tot >= t_d``, by the theory and by the simulator.

    Fills ``t_tot, docked, t_tot_monotone, k_c_max*`` and ``k_c_max_sim*`` of ``res``.
    """
    from dockfit import theory
    from dockfit.sim import simulate

    assert params.m_c is not None and params.m_pt is not None and params.m_t is not None
    assert params.d_dc is not None and params.t_d is not None
    m_c, m_pt, m_t, d_dc, t_d = params.m_c, params.m_pt, params.m_t, params.d_dc, params.t_d
    mf, b_c = res.m_f, res.b_c
    mu = float(theory.two_body_mass(m_c, m_t))
    k_i = params.k_i if params.k_i is not None else DEFAULT_K_I
    b_i = _contact_damping(params, mu, k_i)

    fric = res.friction_amplitude is not None

    def bc_of(k: float) -> float:
        if fric:  # 4 f / (pi omega a) with a = u0 / omega: the same at every k_c
            return _friction_equivalent(params, k, u0)[0]
        return b_c if params.b_c is not None else float(theory.tip_critical_damping(m_pt, k))

    def t_tot_theory(k: float) -> float:
        pr = theory.predict(
            m_c=m_c, m_t=m_t, m_pt=m_pt, u_rel_0=u0, k_c=k, b_c=bc_of(k), k_i=k_i, b_i=b_i,
            d_dc=d_dc, t_d=t_d,
        )  # fmt: skip
        return float(pr.t_tot) if pr.t_tot is not None else math.nan

    res.t_tot = t_tot_theory(res.k_c)
    res.docked = bool(res.t_tot >= t_d) if math.isfinite(res.t_tot) else False
    k_lo, k_hi = K_C_SEARCH_RANGE
    k_hi = min(k_hi, k_i)
    kmax, mono, note = k_c_max_search(t_tot_theory, t_d, k_lo, k_hi)
    res.t_tot_monotone = mono
    if not mono:
        warn("t_tot(k_c) is not monotone; k_c_max is the largest crossing")
    if note:
        warn(f"no theory k_c_max: {note}")
    bc_rule = (
        "b_c the friction's describing function at each k_c"
        if fric
        else "given b_c"
        if params.b_c is not None
        else "b_c from eq. 20 at each k_c"
    )
    res.k_c_max_model = (
        "theory: t_tot = d_dc/u0 + t_imp (eq. 14, series k and b of eqs. 18-19) + "
        "d_dc/(e u0) with the Kelvin-Voigt force-zero restitution e; sim: exact simulator, "
        f"impedance mode (eq. 12 gains); {bc_rule}; k_i = {k_i:g} N/m, b_i = {b_i:.4g} N·s/m"
    )
    if kmax is not None:
        res.k_c_max = kmax
        res.k_c_max_k_f, res.k_c_max_b_f = (
            float(x) for x in theory.impedance_parameters(kmax, bc_of(kmax), mf, m_pt, m_c)
        )

    def t_tot_sim(k: float) -> float:
        base = Params(
            m_c=m_c, m_t=m_t, m_pt=m_pt, k_c=k, b_c=bc_of(k), k_i=k_i, b_i=b_i, d_dc=d_dc,
            t_d=t_d,
        )  # fmt: skip
        r = simulate(base, u0, mode="impedance", dense=False)
        return float(r.t_tot) if r.t_tot is not None else math.nan

    if kmax is not None:
        lo, hi = max(k_lo, kmax / 4.0), min(k_hi, kmax * 4.0)
        n = 25
    else:
        lo, hi, n = k_lo, k_hi, 41
    ksim, mono_s, note_s = k_c_max_search(t_tot_sim, t_d, lo, hi, n=n, rtol=1e-9)
    if note_s and kmax is not None:  # widen once to the whole range
        ksim, mono_s, note_s = k_c_max_search(t_tot_sim, t_d, k_lo, k_hi, n=41, rtol=1e-9)
    if not mono_s:
        warn("simulated t_tot(k_c) is not monotone; k_c_max_sim is the largest crossing")
    if note_s:
        warn(f"no simulated k_c_max: {note_s}")
    if ksim is not None:
        res.k_c_max_sim = ksim
        res.k_c_max_sim_k_f, res.k_c_max_sim_b_f = (
            float(x) for x in theory.impedance_parameters(ksim, bc_of(ksim), mf, m_pt, m_c)
        )
    if fric:
        _friction_check(params, res, u0, k_i, b_i)


#: How far the friction spring's own k_c_max may lie from the viscous-equivalent design's.
FRICTION_CHECK_RTOL = 0.05


def _friction_check(
    params: Params, res: DesignResult, u0: float, k_i: float, b_i: float,
) -> None:  # fmt: skip
    """Check the design on the friction spring itself (passive, exact, ``b_c = 0``)."""
    from dockfit.sim import simulate

    assert params.m_c is not None and params.m_pt is not None and params.m_t is not None
    assert params.t_d is not None and params.f_cp is not None
    k = res.k_c_max_sim if res.k_c_max_sim is not None else res.k_c_max
    if k is None:
        warn("no friction check: the design question has no k_c_max")
        return
    t_d = params.t_d

    def fric_params(kk: float) -> Params:
        return Params(
            m_c=params.m_c, m_t=params.m_t, m_pt=params.m_pt, k_cp=kk, p=0.0, b_c=0.0,
            f_cp=params.f_cp, k_i=k_i, b_i=b_i, d_dc=params.d_dc, t_d=t_d,
        )  # fmt: skip

    def t_tot_friction(kk: float) -> float:
        r = simulate(fric_params(kk), u0, mode="passive", dense=False)
        return float(r.t_tot) if r.t_tot is not None else math.nan

    r_f = simulate(fric_params(k), u0, mode="passive", dense=False)
    base = Params(
        m_c=params.m_c, m_t=params.m_t, m_pt=params.m_pt, k_c=k, b_c=res.b_c, k_i=k_i,
        b_i=b_i, d_dc=params.d_dc, t_d=t_d,
    )  # fmt: skip
    r_e = simulate(base, u0, mode="impedance", dense=False)
    lo, hi = max(K_C_SEARCH_RANGE[0], k / 4.0), min(K_C_SEARCH_RANGE[1], k * 4.0, k_i)
    kf, _mono, note = k_c_max_search(t_tot_friction, t_d, lo, hi, n=25, rtol=1e-9)
    rel = (kf - k) / k if kf is not None else None
    holds = rel is not None and abs(rel) <= FRICTION_CHECK_RTOL
    res.friction_check = {
        "k_c": k,
        "t_tot_equivalent": float(r_e.t_tot) if r_e.t_tot is not None else math.nan,
        "u_rel_f_equivalent": float(r_e.u_rel_f),
        "t_tot_friction": float(r_f.t_tot) if r_f.t_tot is not None else math.nan,
        "u_rel_f_friction": float(r_f.u_rel_f),
        "k_c_max_friction": kf,
        "rel_diff": rel,
        "tolerance": FRICTION_CHECK_RTOL,
        "holds": holds,
        "model": "passive spring k_cp = k_c, p = 0, b_c = 0, f_cp, exact stick-slip solver",
    }
    if note:
        warn(f"friction check: no k_c_max of the friction spring: {note}")
    if not holds:
        warn(
            "the friction spring's own largest k_c differs from the viscous-equivalent design's "
            f"by more than {FRICTION_CHECK_RTOL:.0%}; the describing function is a poor "
            "equivalent here"
        )


def design(
    params: Params,
    *,
    u0: float | None = None,
    m_f: float | None = None,
    sources: Mapping[str, str] | None = None,
) -> DesignResult:
    """Impedance design and, with ``u0``, ``d_dc`` and ``t_d``, the largest admissible ``k_c``.

    Parameters
    ----------
    params : Params
        ``m_c, m_pt`` and ``k_c`` (or ``k_cp``, ``p``, ``m_t`` and ``u0`` for eq. 13);
        optional ``b_c`` (else eq. 20), ``k_i``, ``b_i``/``b_i_frac``, ``d_dc``, ``t_d``.
    u0 : float, optional
        Closing speed, m/s.
    m_f : float, optional
        Impedance mass, kg (default ``m_pt``).
    sources : mapping of str to str, optional
        Where given parameters came from (``{"k_c": "identified"}``), for the labels
        (default ``given``).

    Returns
    -------
    DesignResult
        Gains, impedance parameters and the design answer; its ``warnings`` hold what
        :func:`dockfit.warn.warn` reported on the way.

    Raises
    ------
    ParameterError
        When the parameters do not determine the design.
    """
    params.validate()
    params.require("m_c", "m_pt", what="the impedance design")
    if u0 is not None and (not math.isfinite(u0) or u0 <= 0):
        raise ParameterError(f"--u0 {u0} must be a positive closing speed in m/s")
    if m_f is not None and (not math.isfinite(m_f) or m_f <= 0):
        raise ParameterError(f"--m-f {m_f} must be a positive mass in kg")
    with collect() as messages:
        res = _gains(params, u0, m_f, sources)
        missing = _question_inputs_missing(params, u0)
        if not missing:
            assert u0 is not None
            _answer_question(params, res, u0)
        elif any(v is not None for v in (u0, params.d_dc, params.t_d)):
            warn(f"no k_c_max: the design question needs {', '.join(missing)} as well")
    res.warnings = messages
    return res
