"""Parameter sweeps: many simulations, one table row each.

Points whose impact is a single contact without a pretension stop (the common case) are
solved together by the vectorised exact path :func:`dockfit.sim.core.run_batch` (batched
eigen-decompositions, scans and bisections; about 0.2 ms per point); every other point is
one exact :func:`dockfit.sim.simulate` run (1-3 ms). With ``workers > 1`` the points are
split into chunks evaluated by local worker processes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from dockfit.errors import DockfitError, ParameterError
from dockfit.params import PARAM_KEYS, Params

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.sim.core import Model

__all__ = ["OUTPUT_COLUMNS", "SWEEP_NAMES", "expand_grid", "sweep"]

#: Names that a sweep may vary: every parameter key, the closing speed and the impedance
#: parameters.
SWEEP_NAMES: tuple[str, ...] = (*PARAM_KEYS, "u0", "k_f", "b_f", "m_f")

#: Result columns of every row (after the input columns).
OUTPUT_COLUMNS: tuple[str, ...] = (
    "t_imp",
    "u_rel_f",
    "restitution",
    "peak_force",
    "n_contacts",
    "t_en",
    "t_ex",
    "t_tot",
    "docked",
)

_IMPEDANCE = ("k_f", "b_f", "m_f")

#: Points per worker task (small enough that Ctrl-C stops a sweep within a second).
_CHUNK_POINTS = 500


def _worker_init() -> None:
    """Pool workers ignore SIGINT: the parent handles Ctrl-C and terminates them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def expand_grid(
    grid: Mapping[str, ArrayLike] | Sequence[Mapping[str, float]],
) -> tuple[list[str], list[dict[str, float]]]:
    """Turn a grid specification into a list of points.

    Parameters
    ----------
    grid : mapping of name to array, or sequence of mappings
        A mapping gives the axes of a Cartesian grid (the first name varies slowest); a
        sequence gives the points themselves.

    Returns
    -------
    names : list of str
        The varied names, in order.
    points : list of dict
        One ``{name: value}`` per point.

    Raises
    ------
    ParameterError
        On an unknown name or a non-numeric value.
    """
    if isinstance(grid, Mapping):
        names = list(grid)
        axes = []
        for n in names:
            a = np.atleast_1d(np.asarray(grid[n], dtype=float)).ravel()
            axes.append(a)
        points = [
            dict(zip(names, map(float, vals), strict=True)) for vals in itertools.product(*axes)
        ]
    else:
        points = [{k: float(v) for k, v in p.items()} for p in grid]
        names = []
        for p in points:
            for k in p:
                if k not in names:
                    names.append(k)
    unknown = [n for n in names if n not in SWEEP_NAMES]
    if unknown:
        raise ParameterError(
            f"cannot vary {', '.join(map(repr, unknown))}; choose from {', '.join(SWEEP_NAMES)}"
        )
    return names, points


def _eval_point(
    base: Params,
    point: Mapping[str, float],
    mode: str,
    u0: float | None,
    imp: Mapping[str, float | None],
) -> dict[str, Any]:
    from dockfit.sim import simulate

    pvals = {k: v for k, v in point.items() if k in PARAM_KEYS}
    params = base.merged(pvals)
    u = point.get("u0", u0)
    if u is None:
        raise ParameterError("the sweep needs a closing speed: give --u0 or vary u0")
    kw = {k: point.get(k, imp.get(k)) for k in _IMPEDANCE}
    r = simulate(params, u, mode=mode, dense=False, k_f=kw["k_f"], b_f=kw["b_f"], m_f=kw["m_f"])
    return {
        "t_imp": r.t_imp,
        "u_rel_f": r.u_rel_f,
        "restitution": r.restitution,
        "peak_force": r.peak_force,
        "n_contacts": len(r.contact_intervals),
        "t_en": r.t_en,
        "t_ex": r.t_ex,
        "t_tot": r.t_tot,
        "docked": r.docked,
    }


def _eval_chunk(
    base: dict[str, float | None],
    points: list[dict[str, float]],
    mode: str,
    u0: float | None,
    imp: dict[str, float | None],
) -> list[dict[str, Any]]:
    """Evaluate points: the batched exact path where it applies, single runs otherwise."""
    from dockfit import theory
    from dockfit.sim.core import resolve_model, run_batch

    params = Params(**base)
    out: list[dict[str, Any] | None] = [None] * len(points)
    models, where, u0s, pps = [], [], [], []
    cache: dict[tuple[Any, ...], tuple[Params, Model]] = {}
    for i, pt in enumerate(points):
        try:
            pv = tuple((k, v) for k, v in pt.items() if k in PARAM_KEYS)
            u = pt.get("u0", u0)
            if u is None:
                raise ParameterError("the sweep needs a closing speed: give --u0 or vary u0")
            if not (math.isfinite(u) and u > 0):
                raise ParameterError(f"the closing speed u0 = {u} must be a positive number in m/s")
            kw = {k: pt.get(k, imp.get(k)) for k in _IMPEDANCE}
            # the model depends on u0 only through eq. 13 (impedance mode without k_c)
            key = (pv, tuple(kw.values()), u)
            key_nou = (pv, tuple(kw.values()), None)
            hit = cache.get(key_nou) or cache.get(key)
            if hit is None:
                pp = params.merged(dict(pv))
                m, _ = resolve_model(pp, u, mode=mode, **kw)
                eq13 = (
                    mode == "impedance"
                    and pp.k_c is None
                    and (kw["k_f"] is None or kw["b_f"] is None)
                )
                cache[key if eq13 else key_nou] = (pp, m)
            else:
                pp, m = hit
        except DockfitError as exc:
            out[i] = {"error": exc.message}
            continue
        models.append(m)
        where.append(i)
        u0s.append(float(u))
        pps.append(pp)
    if models:
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                b = run_batch(models, np.array(u0s))
        except (FloatingPointError, np.linalg.LinAlgError):  # single runs report per point
            b = {"ok": np.zeros(len(models), bool)}
        for j, i in enumerate(where):
            if not b["ok"][j]:
                continue
            pp, u = pps[j], u0s[j]
            row: dict[str, Any] = {
                "t_imp": float(b["t_imp"][j]),
                "u_rel_f": float(b["u_rel_f"][j]),
                "restitution": float(b["u_rel_f"][j]) / u,
                "peak_force": float(b["peak_force"][j]),
                "n_contacts": 1,
                "t_en": None,
                "t_ex": None,
                "t_tot": None,
                "docked": None,
            }
            if pp.d_dc is not None:
                row["t_en"] = float(theory.entering_time(pp.d_dc, u))
                row["t_ex"] = float(theory.exiting_time(pp.d_dc, row["u_rel_f"]))
                row["t_tot"] = row["t_en"] + row["t_imp"] + row["t_ex"]
                if pp.t_d is not None:
                    row["docked"] = bool(row["t_tot"] >= pp.t_d)
            out[i] = row
    for i, pt in enumerate(points):
        if out[i] is None:
            try:
                out[i] = _eval_point(params, pt, mode, u0, imp)
            except DockfitError as exc:
                out[i] = {"error": exc.message}
    return [o if o is not None else {"error": "not evaluated"} for o in out]


def sweep(
    base: Params,
    grid: Mapping[str, ArrayLike] | Sequence[Mapping[str, float]],
    *,
    mode: str = "impedance",
    u0: float | None = None,
    workers: int = 1,
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
) -> pd.DataFrame:
    """Simulate every point of a grid (exact solver) and tabulate the results.

    Parameters
    ----------
    base : Params
        Base parameters; each point overrides the names it varies.
    grid : mapping of name to array, or sequence of mappings
        Axes of a Cartesian grid (names: parameter keys, ``u0``, ``k_f``, ``b_f``,
        ``m_f``), or explicit points.
    mode : {"impedance", "passive"}, optional
        Probe model.
    u0 : float, optional
        Closing speed (m/s) when ``u0`` is not varied.
    workers : int, optional
        Local worker processes (1: in this process).
    k_f, b_f, m_f : float, optional
        Impedance parameters when not varied.

    Returns
    -------
    pandas.DataFrame
        One row per point: the varied inputs, then ``t_imp`` (s), ``u_rel_f`` (m/s),
        ``restitution``, ``peak_force`` (N), ``n_contacts``, ``t_en, t_ex, t_tot`` (s, NaN
        without ``d_dc``), ``docked`` (bool or None); an ``error`` column when points failed.

    Raises
    ------
    ParameterError
        When a name is unknown, the grid is empty, or the first point cannot be simulated.
    """
    import pandas as pd

    names, points = expand_grid(grid)
    if not points:
        raise ParameterError("the sweep grid is empty; give at least one point")
    if workers < 1:
        raise ParameterError(f"--workers {workers} must be at least 1")
    imp = {"k_f": k_f, "b_f": b_f, "m_f": m_f}
    # the first point raises its error at once (missing parameters are common to all points)
    from dockfit.sim.core import resolve_model

    p0 = points[0]
    resolve_model(
        base.merged({k: v for k, v in p0.items() if k in PARAM_KEYS}),
        p0.get("u0", u0),  # type: ignore[arg-type]
        mode=mode,
        **{k: p0.get(k, imp.get(k)) for k in _IMPEDANCE},
    )
    rest = points
    results: list[dict[str, Any]] = []
    base_d = base.to_dict()
    if workers == 1 or len(rest) < 2 * workers:
        results += _eval_chunk(base_d, rest, mode, u0, imp)
    else:
        from concurrent.futures import ProcessPoolExecutor

        n_chunks = max(workers * 4, math.ceil(len(rest) / _CHUNK_POINTS))
        size = math.ceil(len(rest) / n_chunks)
        chunks = [rest[i : i + size] for i in range(0, len(rest), size)]
        from dockfit._interrupt import deferred

        ex = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
        try:
            with deferred():  # the workers are forked here: no Ctrl-C inside at-fork hooks
                futs = [ex.submit(_eval_chunk, base_d, c, mode, u0, imp) for c in chunks]
            for f in futs:
                results += f.result()
        except BaseException:
            # Ctrl-C (or any failure): drop the queued chunks and stop the workers now
            procs = list(getattr(ex, "_processes", {}).values())
            ex.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            for proc in procs:
                proc.join(timeout=1.0)
            raise
        ex.shutdown(wait=True)
    rows = []
    for p, r in zip(points, results, strict=True):
        row: dict[str, Any] = {n: p.get(n, math.nan) for n in names}
        for c in OUTPUT_COLUMNS:
            row[c] = r.get(c)
        if "error" in r:
            row["error"] = r["error"]
        rows.append(row)
    df = pd.DataFrame(rows)
    for c in ("t_imp", "u_rel_f", "restitution", "peak_force", "t_en", "t_ex", "t_tot"):
        df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    if "error" in df.columns:
        df["error"] = df["error"].fillna("")
    return df
