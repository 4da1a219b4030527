"""``dockfit simulate``: one simulated impact (eqs. 4-7), optionally the testbed twin recording."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dockfit.errors import FeatureUnavailableError, ParameterError
from dockfit.pipeline import CommandOutput, params_from_args

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.params import Params

__all__ = ["record_twin", "run"]


def record_twin(
    params: Params,
    u0: float,
    *,
    mode: str = "passive",
    mcap_path: str | os.PathLike[str] | None = None,
    csv_dir: str | os.PathLike[str] | None = None,
    seed: int = 0,
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
    **twin_options: Any,
) -> dict[str, Any]:
    """Build a twin run and write it (``dockfit simulate --record/--record-csv``).

    Parameters
    ----------
    params : Params
        Experiment parameters.
    u0 : float
        Closing speed at first contact, m/s.
    mode : {"passive", "impedance"}, optional
        Probe model.
    mcap_path : path-like, optional
        Write the MCAP recording here (truth beside it).
    csv_dir : path-like, optional
        Write the CSV run (ATI wrench format, unsynchronised clocks) into this folder.
    seed : int, optional
        Random seed.
    k_f, b_f, m_f : float, optional
        Impedance parameters (impedance mode).
    **twin_options
        The settings of :func:`dockfit.twin.recording.make_twin` (``mocap``, ``ft``,
        ``frame``, ``approach``).

    Returns
    -------
    dict
        The truth (also written as JSON), plus ``files`` (list of written paths).

    Raises
    ------
    FeatureUnavailableError
        When the testbed twin or its writers are not installed.
    """
    try:
        from dockfit.twin.csv_writer import CSV_RUN_FILES, write_csv_run
        from dockfit.twin.mcap_writer import write_mcap
        from dockfit.twin.recording import make_twin
    except ImportError:
        raise FeatureUnavailableError(
            "--record/--record-csv need the testbed twin (dockfit.twin), which is not "
            "available in this installation; run without them"
        ) from None
    twin = make_twin(params, u0, seed=seed, mode=mode, k_f=k_f, b_f=b_f, m_f=m_f, **twin_options)
    files: list[str] = []
    if mcap_path is not None:
        p = write_mcap(twin, mcap_path)
        files += [str(p), str(Path(p).with_suffix(".truth.json"))]
    if csv_dir is not None:
        m = write_csv_run(twin, csv_dir)
        files += [str(m.parent / n) for n in CSV_RUN_FILES]
    truth = dict(twin.truth)
    truth["files"] = files
    return truth


def run(args: argparse.Namespace) -> CommandOutput:
    """Run ``dockfit simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (parameter flags, ``u0``, ``mode``, ``k_f/b_f/m_f``, ``method``,
        ``record``, ``record_csv``, ``seed``).

    Returns
    -------
    CommandOutput
        JSON of the spec (``t_imp, u_rel_f, restitution, peak_force, t_en, t_ex, t_tot,
        docked`` and extras) and a text summary.
    """
    from dockfit.sim import simulate
    from dockfit.warn import collect

    with collect() as notes:  # what --identified could not give
        params = params_from_args(args)
    from dockfit.sim.model import default_mode

    mode = args.mode or default_mode(
        params,
        gains=any(getattr(args, k, None) is not None for k in ("k_f", "b_f", "m_f")),
        identified=bool(getattr(args, "identified", None)),
    )
    if getattr(args, "u0", None) is None:
        raise ParameterError("simulate needs the closing speed; give --u0 in m/s (e.g. --u0 0.038)")
    kw = {"k_f": getattr(args, "k_f", None), "b_f": getattr(args, "b_f", None),
          "m_f": getattr(args, "m_f", None)}  # fmt: skip
    res = simulate(
        params,
        args.u0,
        mode=mode,
        method=getattr(args, "method", "exact"),
        k_f=kw["k_f"],
        b_f=kw["b_f"],
        m_f=kw["m_f"],
    )
    data = res.to_dict()
    warnings = [*notes, *res.warnings]
    record = getattr(args, "record", None)
    record_csv = getattr(args, "record_csv", None)
    if record or record_csv:
        truth = record_twin(
            params, args.u0, mode=mode, mcap_path=record, csv_dir=record_csv,
            seed=getattr(args, "seed", 0), **kw,
        )  # fmt: skip
        data["record"] = truth
    data["warnings"] = warnings
    lines = [res.fit_report()]
    if record or record_csv:
        lines.append(f"  twin recording written: {', '.join(p for p in (record, record_csv) if p)}")
    return CommandOutput(data=data, text="\n".join(lines), warnings=warnings)
