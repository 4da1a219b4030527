"""``dockfit design``: impedance gains and parameters (eqs. 8-12, 25) and ``k_c_max``."""

from __future__ import annotations

import argparse

from dockfit.pipeline import CommandOutput, params_from_args

__all__ = ["run"]


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit design``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (parameter flags, ``u0``, ``m_f``).

    Returns
    -------
    CommandOutput
        JSON ``mu_c_ef, k_c, b_c, k_p, k_d, m_f, k_f, b_f`` (and ``k_c_max`` ... with
        ``--u0 --d-dc --t-d``) and a text summary.
    """
    from dockfit.design import design
    from dockfit.warn import collect

    with collect() as notes:  # what --identified could not give
        params = params_from_args(args)
    res = design(params, u0=getattr(args, "u0", None), m_f=getattr(args, "m_f", None))
    data = res.to_dict()
    lines = [
        "dockfit design (impedance controller of eqs. 10-11 from the passive probe, eq. 12)",
        f"  Chaser effective mass mu_c_ef (eq. 9)  {res.mu_c_ef:.6g} kg",
        f"  probe k_c = {res.k_c:.6g} N/m ({res.k_c_source}), b_c = {res.b_c:.6g} N·s/m ({res.b_c_source})",
        f"  gains k_p = {res.k_p:.6g} N/m, k_d = {res.k_d:.6g} N·s/m (eq. 12)",
        f"  impedance m_f = {res.m_f:.6g} kg, k_f = {res.k_f:.7g} N/m, b_f = {res.b_f:.6g} N·s/m (eq. 25)",
    ]
    if res.t_tot is not None:
        lines.append(
            f"  at u0 = {res.u0 * 1e3 if res.u0 else float('nan'):.4g} mm/s: theory t_tot = "
            f"{res.t_tot:.4g} s, docked: {'yes' if res.docked else 'NO'}"
        )
    if res.k_c_max is not None or res.k_c_max_sim is not None:
        if res.k_c_max is not None:
            lines.append(
                f"  largest k_c with t_tot >= t_d (theory):    {res.k_c_max:.5g} N/m "
                f"(k_f = {res.k_c_max_k_f:.5g} N/m, b_f = {res.k_c_max_b_f:.5g} N·s/m)"
            )
        if res.k_c_max_sim is not None:
            lines.append(
                f"  largest k_c with t_tot >= t_d (simulated): {res.k_c_max_sim:.5g} N/m "
                f"(k_f = {res.k_c_max_sim_k_f:.5g} N/m, b_f = {res.k_c_max_sim_b_f:.5g} N·s/m)"
            )
    warnings = [*notes, *res.warnings]
    data["warnings"] = warnings
    return CommandOutput(data=data, text="\n".join(lines), warnings=warnings)
