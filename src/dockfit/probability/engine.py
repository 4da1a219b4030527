"""Monte Carlo P(docked): sampled parameters, every draw simulated, streamed aggregation.

The draws go out in chunks of :data:`CHUNK_SAMPLES`; chunk ``c`` draws each uncertain name
from its own stream ``Generator(PCG64(SeedSequence([seed, c, stream])))`` (``stream`` fixed
per name), so a draw depends only on the seed, its chunk and its name: never on the
worker count, the scheduler or the order in which results arrive. Every design point of
a ``--vary`` grid uses the same draws (common random numbers). A task is one chunk of
draws times a block of grid points, simulated together by the vectorised exact solver;
its result is integer counts (simulated, docked, failed) and a mergeable log-bucket sketch
of t_tot per point, summed as tasks complete (integer sums: the same in any order), so a
run of any size keeps bounded memory. Every draw's inputs and outputs can be kept
(``samples_out``: Parquet or CSV, written in task order).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dockfit.errors import FeatureUnavailableError, ParameterError, UsageError
from dockfit.params import PARAM_KEYS, Params
from dockfit.probability.dists import Distribution, parse_dist
from dockfit.probability.identified import IdentifiedDistribution, load_identified
from dockfit.probability.result import MonteCarloResult
from dockfit.probability.sketch import LogSketch, wilson_interval

__all__ = ["CHUNK_SAMPLES", "TASK_SIMULATIONS", "montecarlo"]

FArr = NDArray[np.float64]

#: Draws per chunk (fixed: results never depend on how the work is spread).
CHUNK_SAMPLES = 4096

#: Simulations per task (a chunk of draws times a block of grid points).
TASK_SIMULATIONS = 16384

#: Keep the t_tot sketches of every point for plots up to this many points.
_KEEP_SKETCHES = 400

_NAMES: tuple[str, ...] = (*PARAM_KEYS, "u0", "k_f", "b_f", "m_f")
_IDENT_STREAM = 0


def _stream(name: str) -> int:
    return 1 + _NAMES.index(name)


@dataclass(frozen=True)
class _Spec:
    """Everything a task needs besides its chunk and grid block (picklable)."""

    base: dict[str, float | None]
    mode: str
    dists: tuple[Distribution, ...]
    ident: IdentifiedDistribution | None
    grid_names: tuple[str, ...]
    samples: int
    seed: int
    keep: bool


def _chunk_draws(spec: _Spec, c: int) -> dict[str, FArr]:
    """The draws of chunk ``c`` (the same in every task and on every worker)."""
    from numpy.random import PCG64, Generator, SeedSequence

    n = min(CHUNK_SAMPLES, spec.samples - c * CHUNK_SAMPLES)
    out: dict[str, FArr] = {}
    if spec.ident is not None and spec.ident.sampled:
        rng = Generator(PCG64(SeedSequence([spec.seed, c, _IDENT_STREAM])))
        out.update(spec.ident.sample(rng, n))
    for d in spec.dists:
        rng = Generator(PCG64(SeedSequence([spec.seed, c, _stream(d.name)])))
        out[d.name] = d.sample(rng, n)
    return out


@dataclass
class _TaskOut:
    first_point: int
    n_valid: NDArray[np.int64]
    n_docked: NDArray[np.int64]
    n_failed: NDArray[np.int64]
    sketches: list[LogSketch]
    errors: Counter[str]
    n_fallback: int
    table: dict[str, Any] | None


def _run_task(task: tuple[_Spec, int, int, FArr]) -> _TaskOut:
    """One chunk of draws over a block of grid points (runs in a worker)."""
    from dockfit.sim.grid import evaluate_points, point_columns

    spec, c, p0, block = task
    draws = _chunk_draws(spec, c)
    n = min(CHUNK_SAMPLES, spec.samples - c * CHUNK_SAMPLES)
    b = block.shape[0]
    values: dict[str, FArr] = {}
    for j, name in enumerate(spec.grid_names):
        values[name] = np.repeat(block[:, j], n)
    for name, x in draws.items():
        values[name] = np.tile(x, b)
    fixed = spec.ident.fixed if spec.ident is not None else {}
    base = {**spec.base, **{k: v for k, v in fixed.items() if k not in values}}
    cols = point_columns(base, values, n * b)
    r = evaluate_points(cols, spec.mode, peak=False)
    ok = r["ok"].reshape(b, n)
    docked = (r["docked"] == 1.0).reshape(b, n)
    t_tot = r["t_tot"].reshape(b, n)
    errors: Counter[str] = Counter(e for e in r["error"] if e)
    table = None
    if spec.keep:
        table = {
            "point": np.repeat(np.arange(p0, p0 + b), n),
            "sample": np.tile(np.arange(c * CHUNK_SAMPLES, c * CHUNK_SAMPLES + n), b),
            **{k: values[k] for k in (*spec.grid_names, *draws)},
            "t_imp": r["t_imp"],
            "u_rel_f": r["u_rel_f"],
            "t_tot": r["t_tot"],
            "docked": np.where(r["ok"], r["docked"], np.nan),
        }
    return _TaskOut(
        first_point=p0,
        n_valid=ok.sum(axis=1).astype(np.int64),
        n_docked=(docked & ok).sum(axis=1).astype(np.int64),
        n_failed=(~ok).sum(axis=1).astype(np.int64),
        sketches=[LogSketch.of(t_tot[j][ok[j]]) for j in range(b)],
        errors=errors,
        n_fallback=int(r["n_fallback"]),
        table=table,
    )


class _SamplesWriter:
    """Every draw, one row each, to Parquet or CSV (streamed, renamed into place at the end)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in (".parquet", ".csv"):
            raise UsageError(f"--samples-out {str(path)!r}: give a .parquet or .csv file name")
        self.parquet = suffix == ".parquet"
        if self.parquet:
            try:
                import pyarrow
                import pyarrow.parquet  # noqa: F401
            except ImportError:
                raise FeatureUnavailableError(
                    "--samples-out FILE.parquet needs pyarrow, which is not installed; "
                    "pip install 'dockfit[parquet]' or give a .csv file"
                ) from None
        self._ctx: Any = None
        self._tmp: Path | None = None
        self._writer: Any = None
        self._fh: Any = None

    def __enter__(self) -> _SamplesWriter:
        from dockfit._atomic import atomic_path

        self._ctx = atomic_path(self.path)
        self._tmp = self._ctx.__enter__()
        return self

    def write(self, table: Mapping[str, Any]) -> None:
        assert self._tmp is not None
        if self.parquet:
            import pyarrow as pa
            import pyarrow.parquet as pq

            t = pa.table({k: np.asarray(v) for k, v in table.items()})
            if self._writer is None:
                self._writer = pq.ParquetWriter(str(self._tmp), t.schema)
            self._writer.write_table(t)
            return
        cols = list(table)
        if self._fh is None:
            self._fh = self._tmp.open("w", encoding="utf-8", newline="")
            self._fh.write(",".join(cols) + "\n")
        arr = np.column_stack([np.asarray(table[k], dtype=float) for k in cols])
        np.savetxt(self._fh, arr, delimiter=",", fmt="%.10g")

    def __exit__(self, *exc: Any) -> None:
        if self._writer is not None:
            self._writer.close()
        if self._fh is not None:
            self._fh.close()
        self._ctx.__exit__(*exc)


def _as_dists(dists: Mapping[str, Any] | Sequence[Any] | None) -> dict[str, Distribution]:
    out: dict[str, Distribution] = {}
    if dists is None:
        return out
    items: list[Any]
    if isinstance(dists, Mapping):
        items = [v if isinstance(v, Distribution) else f"{k}={v}" for k, v in dists.items()]
    else:
        items = list(dists)
    for it in items:
        d = it if isinstance(it, Distribution) else parse_dist(str(it), _NAMES)
        if d.name in out:
            raise UsageError(f"--dist {d.name} is given twice; give each name once")
        out[d.name] = d
    return out


def _grid_points(grid: Mapping[str, ArrayLike] | None) -> tuple[list[str], dict[str, FArr], FArr]:
    if not grid:
        return [], {}, np.zeros((1, 0))
    names = [str(n).replace("-", "_") for n in grid]
    axes = {
        n: np.atleast_1d(np.asarray(grid[k], dtype=float)).ravel()
        for n, k in zip(names, grid, strict=True)
    }
    bad = [n for n in names if n not in _NAMES]
    if bad:
        raise ParameterError(
            f"cannot vary {', '.join(map(repr, bad))}; choose from {', '.join(_NAMES)}"
        )
    mesh = np.meshgrid(*[axes[n] for n in names], indexing="ij")
    pts = np.stack([m.ravel() for m in mesh], axis=1)
    return names, axes, pts


def _check_central(spec: _Spec, grid: FArr) -> None:
    """Resolve one central draw at the first grid point: missing or bad inputs fail at once."""
    from dockfit.sim.grid import point_columns
    from dockfit.sim.model import resolve_batch

    vals: dict[str, float] = {}
    if spec.ident is not None:
        vals.update(spec.ident.center())
    for d in spec.dists:
        vals[d.name] = d.center
    for j, n in enumerate(spec.grid_names):
        vals[n] = float(grid[0, j])
    fixed = spec.ident.fixed if spec.ident is not None else {}
    base = {**spec.base, **{k: v for k, v in fixed.items() if k not in vals}}
    for k in ("d_dc", "t_d"):
        if vals.get(k) is None and base.get(k) is None:
            flag = "--" + k.replace("_", "-")
            raise ParameterError(
                f"montecarlo needs {k} (eq. 2: t_tot >= t_d); give {flag}, --params, or "
                f"--dist {k}=..."
            )
    if vals.get("u0") is None and base.get("u0") is None:
        raise ParameterError(
            "montecarlo needs the closing speed: give --u0, --dist u0=... or --vary u0=..."
        )
    rb = resolve_batch(point_columns(base, vals, 1), spec.mode)
    if not rb.ok[0]:
        raise ParameterError(f"at the central draw: {rb.error[0]}")


def montecarlo(
    params: Params | None = None,
    dists: Mapping[str, Any] | Sequence[Any] | None = None,
    *,
    samples: int = 2000,
    seed: int = 0,
    mode: str | None = None,
    u0: float | None = None,
    grid: Mapping[str, ArrayLike] | None = None,
    target: float | None = None,
    identified: str | Path | None = None,
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
    workers: int | None = 1,
    scheduler: str | None = None,
    samples_out: str | Path | None = None,
    progress: bool | None = None,
) -> MonteCarloResult:
    """P(docked) under uncertainty: eq. 2 over sampled parameters, every draw simulated.

    Parameters
    ----------
    params : Params, optional
        Base parameters (as for :func:`dockfit.simulate`); ``d_dc`` and ``t_d`` are needed
        (given here, sampled, or varied).
    dists : mapping or sequence, optional
        Uncertain quantities: ``{"u0": "truncnormal:0.038:0.004:0:inf"}``, a list of
        ``"NAME=KIND:ARGS"`` strings, or :class:`~dockfit.probability.dists.Distribution`
        objects (kinds ``normal, uniform, lognormal, truncnormal``).
    samples : int, optional
        Draws per design point (default 2000).
    seed : int, optional
        Seed (default 0); the result depends only on the inputs and the seed.
    mode : {"impedance", "passive"}, optional
        Probe model (default: what the parameters describe,
        :func:`dockfit.sim.model.default_mode`: passive with ``identified`` or for a spring
        given by ``k_cp`` without ``k_c`` or impedance gains, else impedance).
    u0 : float, optional
        Closing speed (m/s) when it is not sampled or varied.
    grid : mapping of name to array, optional
        A design grid (``{"k_c": numpy.linspace(130, 400, 28)}``); every point uses the
        same draws.
    target : float, optional
        Also name the points whose lower 95 % Wilson bound of P(docked) is at least this.
    identified : str or Path, optional
        An ``identify --json`` file; the spring ``params.k_cp`` is sampled (its ``p``,
        damping and the campaign's ``d_dc``, truncated multivariate normal). ``dists``
        override single names.
    k_f, b_f, m_f : float, optional
        Impedance parameters (impedance mode).
    workers : int, optional
        Local worker processes (1: this process; None: the machine's cores).
    scheduler : str, optional
        A running Dask scheduler, ``tcp://HOST:PORT`` (``pip install 'dockfit[dask]'``).
    samples_out : str or Path, optional
        Keep every draw: a ``.parquet`` (needs pyarrow) or ``.csv`` file, one row per
        draw and point (``point, sample``, the varied and sampled inputs, ``t_imp,
        u_rel_f, t_tot, docked``).
    progress : bool, optional
        Progress bar on stderr (default: when it is a terminal).

    Returns
    -------
    MonteCarloResult
        P(docked), its Wilson interval and the t_tot quantiles per point.

    Raises
    ------
    ParameterError
        On missing or invalid parameters and distributions.
    UsageError
        When a name is both varied and sampled, or on bad sizes.
    """
    from dockfit.warn import collect

    with collect() as msgs:
        params = params if params is not None else Params()
        samples = _check_counts(samples, target)
        dd = _as_dists(dists)
        names, axes, pts = _grid_points(grid)
        _refuse_overlap(names, dd, "sampled (--dist)")
        if mode is None:
            from dockfit.sim.model import default_mode

            mode = default_mode(
                params,
                gains=any(v is not None for v in (k_f, b_f, m_f)),
                varied=[*names, *dd],
                identified=identified is not None,
            )
        ident = _identified(identified, mode, params, dd)
        if ident is not None:
            _refuse_overlap(names, ident.sampled, "sampled from --identified")
        base: dict[str, float | None] = {
            **params.to_dict(), "u0": u0, "k_f": k_f, "b_f": b_f, "m_f": m_f,
        }  # fmt: skip
        spec = _Spec(
            base=base, mode=mode, dists=tuple(dd[k] for k in sorted(dd)), ident=ident,
            grid_names=tuple(names), samples=samples, seed=int(seed),
            keep=samples_out is not None,
        )  # fmt: skip
        _check_central(spec, pts)
        agg = _run_study(spec, pts, workers, scheduler, progress, samples_out)
        agg.warn_failures(samples * pts.shape[0])
        t_d = params.t_d if "t_d" not in dd and "t_d" not in names else None
        res = agg.result(spec, axes, target, t_d)
    res.warnings = list(msgs)
    return res


def _check_counts(samples: int, target: float | None) -> int:
    """``--samples`` at least 1 and ``--target`` a probability (UsageError otherwise)."""
    if isinstance(samples, bool) or int(samples) < 1:
        raise UsageError(f"--samples {samples} must be at least 1")
    if target is not None and not (0.0 < float(target) < 1.0):
        raise UsageError(f"--target {target} must be a probability between 0 and 1")
    return int(samples)


def _refuse_overlap(varied: Sequence[str], sampled: Any, how: str) -> None:
    """A name may be varied (a grid axis) or sampled, not both."""
    both = [n for n in varied if n in sampled]
    if both:
        raise UsageError(f"{', '.join(both)} is both varied (--vary) and {how}; give one")


def _identified(
    identified: str | Path | None, mode: str, params: Params, dd: Mapping[str, Distribution]
) -> IdentifiedDistribution | None:
    """The identified spring's distribution, less the names ``--dist`` samples otherwise."""
    if identified is None:
        return None
    if mode != "passive":
        raise ParameterError(
            "--identified samples a passive spring's parameters; use --mode passive"
        )
    given = {k for k, v in params.to_dict().items() if v is not None}
    ident = load_identified(
        identified, params.k_cp, needed_from_elsewhere=[*dd, *given], dist_names=list(dd)
    )
    return ident.without(list(dd))


def _tasks(spec: _Spec, pts: FArr) -> list[tuple[_Spec, int, int, FArr]]:
    """The work: every chunk of draws times every block of grid points (fixed sizes)."""
    n_chunks = math.ceil(spec.samples / CHUNK_SAMPLES)
    per_chunk = min(CHUNK_SAMPLES, spec.samples)
    block = max(1, TASK_SIMULATIONS // per_chunk)
    return [
        (spec, c, p0, pts[p0 : p0 + block])
        for c in range(n_chunks)
        for p0 in range(0, pts.shape[0], block)
    ]


class _Aggregate:
    """Counts and t_tot sketches per grid point, merged as the task results stream in.

    Integer counts and mergeable sketches: the totals do not depend on the order in which
    tasks arrive, so any worker count or scheduler gives the same result.
    """

    def __init__(self, grid: FArr) -> None:
        n_pts = grid.shape[0]
        self.grid = grid
        self.n_valid = np.zeros(n_pts, np.int64)
        self.n_docked = np.zeros(n_pts, np.int64)
        self.n_failed = np.zeros(n_pts, np.int64)
        self.sketches = [LogSketch() for _ in range(n_pts)]
        self.errors: Counter[str] = Counter()
        self.n_fallback = 0

    def add(self, out: _TaskOut) -> None:
        """Merge one task's result."""
        sl = slice(out.first_point, out.first_point + out.n_valid.size)
        self.n_valid[sl] += out.n_valid
        self.n_docked[sl] += out.n_docked
        self.n_failed[sl] += out.n_failed
        for j, sk in enumerate(out.sketches):
            self.sketches[out.first_point + j] = self.sketches[out.first_point + j].merge(sk)
        self.errors.update(out.errors)
        self.n_fallback += out.n_fallback

    def warn_failures(self, n_draws: int) -> None:
        """One warning naming the commonest reasons draws could not be simulated."""
        from dockfit.warn import warn

        if not self.errors:
            return
        total = sum(self.errors.values())
        top = "; ".join(
            f"{m} ({c})" for m, c in sorted(self.errors.items(), key=lambda x: (-x[1], x[0]))[:3]
        )
        warn(
            f"{total} of {n_draws} draws could not be simulated and are left out of "
            f"P(docked): {top}"
        )

    def result(
        self, spec: _Spec, axes: Any, target: float | None, t_d: float | None
    ) -> MonteCarloResult:
        """The study's result: P(docked), its Wilson interval, the t_tot quantiles."""
        p, lo, hi = wilson_interval(self.n_docked, self.n_valid)
        q = {k: np.array([s.quantile(v) for s in self.sketches]) for k, v in
             (("q05", 0.05), ("q50", 0.5), ("q95", 0.95))}  # fmt: skip
        met = None if target is None else [int(i) for i in np.flatnonzero(lo >= float(target))]
        uncertain = [d.label for d in spec.dists]
        if spec.ident is not None and spec.ident.sampled:
            uncertain.insert(0, spec.ident.label)
        n_pts = self.n_valid.size
        return MonteCarloResult(
            samples=spec.samples, seed=spec.seed, mode=spec.mode,
            grid_names=list(spec.grid_names), grid=self.grid, axes=axes, p_docked=p,
            p_docked_lo=lo, p_docked_hi=hi, t_tot_q05=q["q05"], t_tot_q50=q["q50"],
            t_tot_q95=q["q95"], n_valid=self.n_valid, n_docked=self.n_docked,
            n_failed=self.n_failed, target=None if target is None else float(target),
            target_met=met, t_d=t_d, uncertain=uncertain, n_fallback=self.n_fallback,
            sketches=self.sketches if n_pts <= _KEEP_SKETCHES else [],
        )  # fmt: skip


def _run_study(
    spec: _Spec,
    pts: FArr,
    workers: int | None,
    scheduler: str | None,
    progress: bool | None,
    samples_out: str | Path | None,
) -> _Aggregate:
    """Run every task through the execution engine, aggregating (and keeping) as they come."""
    from dockfit.parallel import run_tasks

    agg = _Aggregate(pts)
    writer = _SamplesWriter(samples_out) if samples_out is not None else None
    if writer is not None:
        writer.__enter__()
    try:
        for _, out in run_tasks(
            _run_task, _tasks(spec, pts), workers=workers, scheduler=scheduler,
            progress=progress, label="montecarlo", ordered=writer is not None,
        ):  # fmt: skip
            agg.add(out)
            if writer is not None and out.table is not None:
                writer.write(out.table)
    except BaseException as exc:
        if writer is not None:
            writer.__exit__(type(exc), exc, exc.__traceback__)
        raise
    if writer is not None:
        writer.__exit__(None, None, None)
    return agg
