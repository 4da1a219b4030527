"""Our model's values per case: the paper's closed forms and our simulator (the model columns).

Tables 1-3, the docking table and the comparison with the printed values all read the
same :class:`CasePrediction` of each case; nothing here draws or writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from dockfit import theory as T  # noqa: N812
from dockfit.report._numbers import as_float
from dockfit.warn import warn

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.campaign import Campaign
    from dockfit.identification import CVCase, IdentifyResult
    from dockfit.sim import SimResult

__all__ = ["CasePrediction", "Predictions", "campaign_rows", "predict_cases", "simulate_case"]


@dataclass(frozen=True)
class CasePrediction:
    """The model columns of one case (SI; NaN where not known).

    Attributes
    ----------
    t_imp_theory : float
        Impact duration of eq. 14 (the paper's model, from cross-validation), s.
    u_rel_f_theory : float
        Post-impact relative velocity of eq. 20 (the paper's model), m/s.
    t_tot_theory : float
        Total docking time of eqs. 1, 3, 24 with the theory values and ``d_dc_used``, s.
    d_dc_used : float
        Cavity length used: the campaign's ``d_dc`` of the case, else the identified one, m.
    t_imp_sim : float
        Impact duration simulated (impedance mode), s.
    u_rel_f_sim : float
        Post-impact relative velocity simulated, m/s.
    t_tot_sim : float
        Total docking time simulated, s.
    """

    t_imp_theory: float
    u_rel_f_theory: float
    t_tot_theory: float
    d_dc_used: float
    t_imp_sim: float = math.nan
    u_rel_f_sim: float = math.nan
    t_tot_sim: float = math.nan

    @property
    def t_tot_estimate(self) -> float:
        """Table 3's estimate: the simulated ``t_tot`` where there is one, else the theory's (s)."""
        return self.t_tot_sim if math.isfinite(self.t_tot_sim) else self.t_tot_theory


@dataclass
class Predictions:
    """The model columns of a campaign.

    Attributes
    ----------
    cases : dict
        Case label -> :class:`CasePrediction`, in campaign order.
    sims : dict
        Case label -> the :class:`~dockfit.sim.SimResult` behind its "sim." values (the cases
        whose simulation succeeded).
    simulated : bool
        Whether the simulator was used (asked for and importable).
    """

    cases: dict[str, CasePrediction] = field(default_factory=dict)
    sims: dict[str, SimResult] = field(default_factory=dict)
    simulated: bool = False


def campaign_rows(table: pd.DataFrame) -> list[dict[str, Any]]:
    """The campaign table's rows as dicts with string keys.

    Parameters
    ----------
    table : pandas.DataFrame
        ``Campaign.table``.

    Returns
    -------
    list of dict
        One dict per row, in order.
    """
    return [{str(k): v for k, v in rec.items()} for rec in table.to_dict("records")]


def simulate_case(row: dict[str, Any], d_dc: float | None, m_pt: float | None = None) -> SimResult:
    """Simulate one campaign row in impedance mode (the paper's Simulink model).

    ``k_c`` is the row's, else eq. 13's self-consistent value from ``k_cp``, ``p`` and
    ``u_rel_0``; the optional contact and controller columns are used where given.

    Parameters
    ----------
    row : dict
        One row of the campaign table (SI).
    d_dc : float or None
        Cavity length, m (None: no ``t_tot``).
    m_pt : float, optional
        Probe-tip mass, kg (default: the row's).

    Returns
    -------
    SimResult
        The simulation.
    """
    from dockfit.params import Params
    from dockfit.sim import simulate

    k_c = as_float(row.get("k_c"))
    mu = float(T.two_body_mass(row["m_c"], row["m_t"]))
    if not math.isfinite(k_c):
        p = as_float(row.get("p"))
        k_c = float(
            T.equivalent_stiffness_self_consistent(
                row["k_cp"], p if math.isfinite(p) else 0.0, row["u_rel_0"], mu
            )
        )
    opt = {k: as_float(row.get(k)) for k in ("b_c", "k_i", "b_i", "b_i_frac", "t_d")}
    prm = Params(
        m_c=float(row["m_c"]),
        m_t=float(row["m_t"]),
        m_pt=float(m_pt if m_pt is not None else row["m_pt"]),
        k_cp=float(row["k_cp"]),
        k_c=k_c,
        d_dc=d_dc,
        **{k: v for k, v in opt.items() if math.isfinite(v)},
    )
    return simulate(prm, float(row["u_rel_0"]), mode="impedance")


def _d_dc_of(row: dict[str, Any], d_dc_identified: float | None) -> float | None:
    """The case's cavity length: its own ``d_dc``, else the identified one (None: unknown)."""
    d_case = as_float(row.get("d_dc"))
    return d_case if math.isfinite(d_case) else d_dc_identified


def _theory(row: dict[str, Any], cv: CVCase | None, d_dc: float | None) -> CasePrediction:
    """The closed-form columns of one case (the paper's model, as cross-validation gives it)."""
    t_imp = as_float(cv.t_imp_theory if cv is not None else None)
    u_rel_f = as_float(cv.u_rel_f_theory if cv is not None else None)
    t_tot = math.nan
    if d_dc is not None and math.isfinite(t_imp):
        t_tot = as_float(
            T.total_time(
                T.entering_time(d_dc, row["u_rel_0"]),
                t_imp,
                T.exiting_time(d_dc, u_rel_f),
            )
        )
    return CasePrediction(t_imp, u_rel_f, t_tot, as_float(d_dc))


def _simulator_available() -> bool:
    try:
        from dockfit.sim import simulate  # noqa: F401
    except ImportError:
        return False
    return True


def predict_cases(campaign: Campaign, result: IdentifyResult, *, simulate: bool) -> Predictions:
    """Our model columns for every case of the campaign.

    A simulation that fails is reported with :func:`dockfit.warn.warn` and leaves that case's
    "sim." values NaN.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    result : IdentifyResult
        Its identification (the theory values come from its cross-validation, the cavity
        length from its ``d_dc`` where the campaign gives none).
    simulate : bool
        Run the simulator for the "sim." columns (when it is available).

    Returns
    -------
    Predictions
        Per case, in campaign order.
    """
    from dataclasses import replace

    cvrows = {r.case: r for r in (result.cv.cases if result.cv is not None else [])}
    out = Predictions(simulated=simulate and _simulator_available())
    for row in campaign_rows(campaign.table):
        c = str(row["case"])
        d_dc = _d_dc_of(row, result.d_dc)
        pred = _theory(row, cvrows.get(c), d_dc)
        if out.simulated:
            try:
                r = simulate_case(row, d_dc)
                out.sims[c] = r
                pred = replace(
                    pred,
                    t_imp_sim=float(r.t_imp),
                    u_rel_f_sim=float(r.u_rel_f),
                    t_tot_sim=as_float(r.t_tot),
                )
            except Exception as exc:  # another engineer's simulator must not kill the report
                warn(f"{c}: simulation failed ({type(exc).__name__}: {exc})")
        out.cases[c] = pred
    if simulate and not out.simulated:
        warn("the simulator (dockfit.sim) is not available: the sim. columns are empty")
    return out
