"""Command line: parses arguments and delegates to :mod:`dockfit.pipeline`; nothing else.

Each sub-command maps to ``dockfit.pipeline.<name>.run(args)``, which returns a
:class:`dockfit.pipeline.CommandOutput`. This module prints its text summary (or writes
its JSON), and turns every :class:`dockfit.errors.DockfitError` into one line
``dockfit: error: ...`` with the error's exit status. Heavy libraries are imported only
inside the pipeline modules that use them, so start-up stays light.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from dockfit import _interrupt
from dockfit.errors import DockfitError, UsageError

__all__ = ["build_parser", "main"]

#: (flag, key, help) for every experiment parameter flag.
_PARAM_FLAGS: tuple[tuple[str, str, str], ...] = (
    ("--m-c", "m_c", "Chaser mass, kg"),
    ("--m-t", "m_t", "Target mass, kg"),
    ("--m-pt", "m_pt", "probe-tip mass, kg"),
    ("--k-cp", "k_cp", "probe spring stiffness, N/m"),
    ("--p", "p", "spring pretension length (physical, as the passive simulation takes it), m"),
    ("--p-eq13", "p_eq13", "the pretension eq. 13 uses (identify's p_eq13), m (default: p)"),
    ("--k-c", "k_c", "equivalent probe stiffness, N/m (default: eq. 13)"),
    ("--b-c", "b_c", "probe damping, N·s/m (default: eq. 20)"),
    ("--f-cp", "f_cp", "Coulomb friction force of the probe's guide, N (default: none)"),
    ("--k-i", "k_i", "probe-drogue contact stiffness, N/m"),
    ("--b-i", "b_i", "probe-drogue contact damping, N·s/m"),
    ("--b-i-frac", "b_i_frac", "contact damping as a fraction of eq. 21"),
    ("--d-dc", "d_dc", "drogue cavity length, m"),
    ("--t-d", "t_d", "required docking time, s"),
)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors become :class:`UsageError` (one line, exit 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        words = self.prog.split()
        cmd = " ".join(["dockfit", *words[1:]])
        raise UsageError(f"{message} (see '{cmd} --help')")


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--json",
        metavar="PATH|-",
        help="write the result as one JSON object to PATH, or to stdout with '-'",
    )
    p.add_argument("--debug", action="store_true", help="show a traceback on errors")
    p.add_argument("--quiet", "-q", action="store_true", help="no summary on stdout")


def _add_params(
    p: argparse.ArgumentParser, *, file_help: str = "experiment parameters TOML"
) -> None:
    p.add_argument("--params", metavar="FILE", help=file_help)
    p.add_argument(
        "--no-unit-check",
        dest="no_unit_check",
        action="store_true",
        help="accept parameter values outside the plausible ranges of an air-bearing docking "
        "run (by default such a value is refused with the likely unit mistake named)",
    )
    g = p.add_argument_group("experiment parameters (override --params and embedded metadata)")
    for flag, key, help_ in _PARAM_FLAGS:
        g.add_argument(flag, dest=key, type=float, metavar="X", help=help_)


def _add_sim_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--u0", type=float, metavar="M/S", help="closing speed at first contact, m/s")
    p.add_argument(
        "--mode",
        choices=("impedance", "passive"),
        default=None,
        help="impedance controller (eqs. 10-11, 7-8) or passive spring-damper (section IV); "
        "default: what the parameters describe: passive for a spring given by k_cp without "
        "k_c or impedance gains (and with --identified), impedance otherwise",
    )
    p.add_argument("--k-f", dest="k_f", type=float, metavar="X", help="impedance stiffness, N/m")
    p.add_argument("--b-f", dest="b_f", type=float, metavar="X", help="impedance damping, N·s/m")
    p.add_argument(
        "--m-f", dest="m_f", type=float, metavar="X", help="impedance mass, kg (default m_pt)"
    )


def _add_identified_point(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--identified",
        metavar="FILE",
        help="take the spring --k-cp K of this 'identify --json' output (its k_cp, p, p_eq13, "
        "b_c, and the campaign's d_dc) over --params; flags override it",
    )


def _add_scale(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: the machine's cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask distributed scheduler, tcp://HOST:PORT (pip install 'dockfit[dask]')",
    )


def build_parser() -> argparse.ArgumentParser:
    """Build the ``dockfit`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
        The parser with one sub-parser per command.
    """
    parser = _Parser(
        prog="dockfit",
        description="Analyse robotic impact-docking runs and design impedance controllers "
        "(Mitros, Rekleitis, Patsiaouras, Papadopoulos).",
    )
    from dockfit import __version__

    parser.add_argument("--version", action="version", version=f"dockfit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    a = sub.add_parser("analyze", help="analyse one recorded run (MCAP or CSV run manifest)")
    a.add_argument("run", metavar="RUN", help="MCAP file, or run manifest TOML naming CSV files")
    _add_params(a)
    a.add_argument("--chaser-topic", metavar="T")
    a.add_argument("--target-topic", metavar="T")
    a.add_argument("--wrench-topic", metavar="T")
    a.add_argument("--out", metavar="DIR", help="write a per-run HTML report with figures")
    _add_common(a)

    s = sub.add_parser("simulate", help="simulate one impact (eqs. 4-7, Kelvin-Voigt contact)")
    _add_params(s)
    _add_sim_flags(s)
    s.add_argument("--record", metavar="OUT.mcap", help="also write the testbed twin recording")
    s.add_argument("--record-csv", metavar="DIR", help="also write the twin as CSV + run manifest")
    s.add_argument("--seed", type=int, default=0, help="random seed of the twin's noise")
    s.add_argument(
        "--method",
        choices=("exact", "ivp"),
        default="exact",
        help="exact piecewise solution (default) or the solve_ivp reference",
    )
    _add_identified_point(s)
    _add_common(s)

    d = sub.add_parser("design", help="impedance design (eqs. 8-12, 25) and the k_c_max question")
    _add_params(d)
    d.add_argument("--u0", type=float, metavar="M/S", help="closing speed, m/s")
    d.add_argument(
        "--m-f", dest="m_f", type=float, metavar="X", help="impedance mass, kg (default m_pt)"
    )
    _add_identified_point(d)
    _add_common(d)

    w = sub.add_parser("sweep", help="evaluate a parameter grid")
    _add_params(w)
    _add_sim_flags(w)
    w.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="NAME=START:STOP:N",
        help="grid axis (repeatable); NAME a parameter key or u0",
    )
    w.add_argument("--csv", metavar="PATH", help="write the table as CSV")
    _add_scale(w)
    _add_common(w)

    mc = sub.add_parser("montecarlo", help="P(docked) under uncertainty (sampled parameters)")
    _add_params(mc)
    _add_sim_flags(mc)
    mc.add_argument(
        "--dist",
        action="append",
        default=[],
        metavar="NAME=KIND:ARGS",
        help="uncertain parameter (repeatable): normal:MEAN:SD, uniform:LO:HI, "
        "lognormal:MEDIAN:SIGMA, truncnormal:MEAN:SD:LO:HI",
    )
    mc.add_argument(
        "--identified",
        metavar="FILE",
        help="sample the spring --k-cp K of this 'identify --json' output (p, damping, d_dc)",
    )
    mc.add_argument("--samples", type=int, default=2000, metavar="N", help="draws per point")
    mc.add_argument("--seed", type=int, default=0, help="random seed (results depend on it only)")
    mc.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="NAME=START:STOP:N",
        help="design grid axis (repeatable); every point uses the same draws",
    )
    mc.add_argument(
        "--target", type=float, metavar="P", help="name the points with lower 95 %% bound >= P"
    )
    mc.add_argument("--csv", metavar="PATH", help="write one row per grid point as CSV")
    mc.add_argument("--out", metavar="DIR", help="write an HTML page (map or t_tot distribution)")
    mc.add_argument(
        "--samples-out",
        dest="samples_out",
        metavar="FILE",
        help="keep every draw: FILE.parquet (needs pyarrow) or FILE.csv",
    )
    _add_scale(mc)
    _add_common(mc)

    i = sub.add_parser("identify", help="identify model parameters from a campaign")
    i.add_argument("campaign", metavar="CAMPAIGN", help="campaign CSV or campaign manifest TOML")
    i.add_argument("--free-k-cp", action="store_true", help="fit k_cp too (eq. 13)")
    i.add_argument(
        "--loss-model",
        choices=("auto", "viscous", "friction"),
        default="auto",
        help="the springs' losses: the probe damper b_c, the guide's Coulomb friction f_cp, or "
        "(default) the one that fits the campaign better",
    )
    _add_scale(i)
    _add_common(i)

    r = sub.add_parser("report", help="campaign report: HTML, PDF, tables as CSV and LaTeX")
    r.add_argument("campaign", metavar="CAMPAIGN", help="campaign CSV or campaign manifest TOML")
    r.add_argument("--out", metavar="DIR", required=True, help="output folder")
    r.add_argument("--no-pdf", action="store_true", help="skip the PDF")
    _add_scale(r)
    _add_common(r)
    return parser


def _one_line(message: str) -> str:
    """Escape line breaks (a path may hold one) so that an error stays one line."""
    return message.replace("\r", "\\r").replace("\n", "\\n")


def _single_threaded_blas() -> None:
    """Ask BLAS for one thread unless the user chose otherwise (before numpy loads).

    dockfit makes many small linear-algebra calls (6x6 systems, short fits): BLAS worker
    threads only add start-up and contention (analyze measured 2x slower with them on a
    2-core machine). A user's own setting wins; nothing changes once numpy is loaded.
    """
    import os

    if "numpy" in sys.modules:
        return
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dockfit`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status (see :mod:`dockfit.errors`); 130 when interrupted (Ctrl-C).
    """
    try:
        return _main(list(sys.argv[1:] if argv is None else argv))
    except KeyboardInterrupt:
        _interrupt.ignore_from_now()
        _print_line(_interrupt.MESSAGE)
        return _interrupt.leave_interrupted()


def _print_line(line: str) -> None:
    """Print one line on stderr; a closed stderr is not an error worth a traceback."""
    if sys.stderr is None:
        return
    try:  # noqa: SIM105
        print(line, file=sys.stderr)
    except (OSError, ValueError):
        pass


def _main(args_list: list[str]) -> int:
    debug = "--debug" in args_list
    _single_threaded_blas()
    try:
        parser = build_parser()
        try:
            ns = parser.parse_args(args_list)
        except SystemExit as exc:  # --help / --version
            _interrupt.ignore_from_now()
            return int(exc.code or 0)
        if ns.command is None:
            parser.print_usage(sys.stderr)
            raise UsageError(
                "no command given; choose one of analyze, simulate, design, sweep, montecarlo, "
                "identify, report (see 'dockfit --help')"
            )
        from dockfit.pipeline import dispatch, emit

        out = dispatch(ns)
        emit(out, ns)
        _interrupt.ignore_from_now()
        return 0
    except DockfitError as exc:
        if _interrupt.was_interrupted():
            raise KeyboardInterrupt from None
        _interrupt.ignore_from_now()
        if debug:
            import traceback

            traceback.print_exc()
        _print_line(f"dockfit: error: {_one_line(exc.message)}")
        return exc.exit_code
    except MemoryError:
        if _interrupt.was_interrupted():
            raise KeyboardInterrupt from None
        _interrupt.ignore_from_now()
        _print_line("dockfit: error: out of memory; the input is too large for this machine")
        return 1
    except BrokenPipeError:
        _interrupt.ignore_from_now()
        return 0
    except Exception as exc:
        if _interrupt.was_interrupted():  # e.g. ImportError("initialization failed")
            raise KeyboardInterrupt from None
        _interrupt.ignore_from_now()
        if debug:
            import traceback

            traceback.print_exc()
        _print_line(
            f"dockfit: error: internal error ({type(exc).__name__}: {_one_line(str(exc))}); "
            "this is a bug in dockfit, please report it with the --debug output"
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
