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
    res = design(
        params, u0=getattr(args, "u0", None), m_f=getattr(args, "m_f", None),
        sources=_sources(args),
    )  # fmt: skip
    data = res.to_dict()
    lines = [res.fit_report()]
    warnings = [*notes, *res.warnings]
    data["warnings"] = warnings
    return CommandOutput(data=data, text="\n".join(lines), warnings=warnings)


def _sources(args: argparse.Namespace) -> dict[str, str]:
    """Where each given parameter came from: the file < ``--identified`` < a flag."""
    from dockfit.params import PARAM_KEYS, load_params_toml

    out: dict[str, str] = {}
    path = getattr(args, "params", None)
    if path:
        out.update(
            {k: "from the parameter file" for k, v in load_params_toml(path).to_dict().items()
             if v is not None}
        )  # fmt: skip
    ident = getattr(args, "identified", None)
    if ident:
        from dockfit.probability.identified import identified_point

        values, _ = identified_point(ident, getattr(args, "k_cp", None))
        out.update({k: "identified" for k in values})
    out.update({k: "given" for k in PARAM_KEYS if getattr(args, k, None) is not None})
    if ident and "k_cp" in out:
        out["k_cp"] = "identified"  # --k-cp names the spring; its value is the file's
    return out
