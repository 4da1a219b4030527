"""``dockfit sweep``: a grid of simulations (``--vary NAME=START:STOP:N``) as a table."""

from __future__ import annotations

import argparse
import math
import re

import numpy as np

from dockfit.errors import ParameterError, UsageError
from dockfit.pipeline import CommandOutput, params_from_args

__all__ = ["parse_vary", "run"]

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VARY = re.compile(rf"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*({_NUM})\s*:\s*({_NUM})\s*:\s*(\d+)\s*$")


def parse_vary(specs: list[str]) -> dict[str, np.ndarray]:
    """Parse ``--vary NAME=START:STOP:N`` options into grid axes.

    Parameters
    ----------
    specs : list of str
        The option values.

    Returns
    -------
    dict
        ``{name: numpy.linspace(start, stop, n)}`` in the given order.

    Raises
    ------
    UsageError
        On bad syntax, ``N < 1`` or a repeated name.
    ParameterError
        On an unknown name.
    """
    from dockfit.sim.grid import SWEEP_NAMES

    axes: dict[str, np.ndarray] = {}
    for spec in specs:
        m = _VARY.match(spec)
        if not m:
            raise UsageError(
                f"--vary {spec!r} is not NAME=START:STOP:N (e.g. --vary k_c=130:400:31)"
            )
        name, a, b, n = m.group(1), float(m.group(2)), float(m.group(3)), int(m.group(4))
        name = name.replace("-", "_")
        if name not in SWEEP_NAMES:
            raise ParameterError(
                f"--vary {name!r} is not a parameter; choose from {', '.join(SWEEP_NAMES)}"
            )
        if n < 1:
            raise UsageError(f"--vary {spec!r}: N must be at least 1")
        if not (math.isfinite(a) and math.isfinite(b)):
            raise UsageError(f"--vary {spec!r}: START and STOP must be finite numbers")
        if name in axes:
            raise UsageError(f"--vary {name} is given twice; give each name once")
        axes[name] = np.linspace(a, b, n)
    return axes


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit sweep``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (parameter flags, ``vary``, ``u0``, ``mode``, ``k_f/b_f/m_f``,
        ``csv``, ``workers``, ``scheduler``).

    Returns
    -------
    CommandOutput
        JSON ``{"rows": [...]}`` and a summary.
    """
    from dockfit._atomic import atomic_write_text
    from dockfit.sim.grid import sweep

    params = params_from_args(args)
    axes = parse_vary(list(getattr(args, "vary", []) or []))
    if not axes:
        raise UsageError(
            "sweep needs at least one --vary NAME=START:STOP:N (e.g. --vary u0=0.015:0.04:41)"
        )
    n_pts = int(np.prod([len(v) for v in axes.values()]))
    if n_pts > 2_000_000:
        raise ParameterError(f"the grid has {n_pts} points; keep it below 2,000,000")
    from dockfit.sim.model import default_mode

    mode = args.mode or default_mode(
        params,
        gains=any(getattr(args, k, None) is not None for k in ("k_f", "b_f", "m_f")),
        varied=list(axes),
    )
    df = sweep(
        params,
        axes,
        mode=mode,
        u0=getattr(args, "u0", None),
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
        k_f=getattr(args, "k_f", None),
        b_f=getattr(args, "b_f", None),
        m_f=getattr(args, "m_f", None),
    )
    warnings: list[str] = []
    if "error" in df.columns:
        bad = int((df["error"] != "").sum())
        if bad:
            warnings.append(f"{bad} of {len(df)} points failed; see the 'error' column")
    csv_path = getattr(args, "csv", None)
    if csv_path:
        atomic_write_text(csv_path, df.to_csv(index=False, float_format="%.10g"))
    rows = df.to_dict(orient="records")
    data = {"rows": rows, "n_points": len(df), "varied": list(axes), "mode": mode,
            "warnings": warnings}  # fmt: skip
    lines = [
        f"dockfit sweep ({mode} mode): {len(df)} points over "
        + " x ".join(f"{k} [{v[0]:.6g} .. {v[-1]:.6g}] ({len(v)})" for k, v in axes.items())
    ]
    ok = df["t_imp"].notna()
    if ok.any():
        lines.append(
            f"  t_imp    {df.loc[ok, 't_imp'].min():.4g} .. {df.loc[ok, 't_imp'].max():.4g} s"
        )
        lines.append(
            f"  u_rel_f  {df.loc[ok, 'u_rel_f'].min() * 1e3:.4g} .. {df.loc[ok, 'u_rel_f'].max() * 1e3:.4g} mm/s"
        )
        if df["t_tot"].notna().any():
            lines.append(f"  t_tot    {df['t_tot'].min():.4g} .. {df['t_tot'].max():.4g} s")
        dk = df["docked"].dropna()
        if len(dk):
            lines.append(
                f"  docked   {int(dk.astype(bool).sum())} of {len(dk)} points (t_tot >= t_d)"
            )
    if csv_path:
        lines.append(f"  table written to {csv_path}")
    elif getattr(args, "json", None) is None:
        lines.append("  (use --csv PATH or --json PATH for the table)")
    return CommandOutput(data=data, text="\n".join(lines), warnings=warnings)
