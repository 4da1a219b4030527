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
    from dockfit.impedance import design
    from dockfit.warn import collect

    with collect() as notes:  # what --identified could not give
        params = params_from_args(args)
    res = design(params, u0=getattr(args, "u0", None), m_f=getattr(args, "m_f", None))
    data = res.to_dict()
    lines = [res.fit_report()]
    warnings = [*notes, *res.warnings]
    data["warnings"] = warnings
    return CommandOutput(data=data, text="\n".join(lines), warnings=warnings)
