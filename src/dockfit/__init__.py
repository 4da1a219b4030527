"""dockfit: analysis and parameter identification for robotic impact docking.

The method is that of Mitros, Rekleitis, Patsiaouras and Papadopoulos, "Impedance control
design for on-orbit docking using an analytical and experimental approach". Equation
numbers in docstrings are the paper's.

The top-level names are imported lazily so that ``import dockfit`` (and the CLI's
start-up) stays light; see :data:`__all__`. The submodules ``dockfit.design`` and
``dockfit.identify`` are modules (``from dockfit.design import design``): no top-level
function shares a submodule's name, so import order can never change what a name means.
"""

# The command line's start-up Ctrl-C handler goes in first, before any other import
# (``from __future__`` included), so that an interrupt during the imports of a command is one
# clean line; see dockfit._interrupt for the later phases. It is installed only over Python's
# default handler, and taken back at once unless this process is the dockfit command: a
# program or notebook that merely imports dockfit keeps its own Ctrl-C handling. Only
# built-in, already loaded modules are touched.
import _signal  # type: ignore[import-not-found]  # built in (signal.py would import enum)
import sys as _sys

#: The one line an interrupted command prints.
_INTERRUPTED = (
    "dockfit: error: interrupted; outputs already written are complete, nothing partial was left"
)
_CLI_PID = -1  # -1: not decided yet (microseconds), 0: not the command line, else its pid


def _leave_on_interrupt(signum: int, frame: object) -> None:
    """Start-up phase handler: print the line and exit 130 (a forked child ignores it)."""
    import os

    if _CLI_PID == 0 or (_CLI_PID > 0 and os.getpid() != _CLI_PID):
        return
    try:
        os.write(2, (_INTERRUPTED + "\n").encode())
    finally:
        os._exit(130)


_PREVIOUS = _signal.getsignal(_signal.SIGINT)
if _PREVIOUS is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _leave_on_interrupt)


def _is_command_line() -> bool:
    """Tell whether this process is the ``dockfit`` command (its script or ``-m dockfit``)."""
    argv = [str(a) for a in (getattr(_sys, "orig_argv", None) or [])]
    for i, a in enumerate(argv[1:], start=1):
        if a == "-m":
            return i + 1 < len(argv) and argv[i + 1] == "dockfit"
        if a.startswith("-m"):
            return a == "-mdockfit"
        if not a.startswith("-"):
            break
    return bool(_sys.argv) and _sys.argv[0].rsplit("/", 1)[-1] == "dockfit"


if _PREVIOUS is _signal.default_int_handler and _is_command_line():
    _CLI_PID = __import__("os").getpid()
else:
    _CLI_PID = 0
    if _PREVIOUS is _signal.default_int_handler:
        _signal.signal(_signal.SIGINT, _PREVIOUS)

TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "Params": "dockfit.params",
    "load_params_toml": "dockfit.params",
    "theory": "dockfit.theory",
    "open_recording": "dockfit.io",
    "Recording": "dockfit.io",
    "simulate": "dockfit.sim",
    "sweep": "dockfit.sim",
    "SimResult": "dockfit.sim",
    "analyze": "dockfit.analysis",
    "RunAnalysis": "dockfit.analysis",
    "load_campaign": "dockfit.pipeline.manifest",
    "identify_campaign": "dockfit.identify",
    "montecarlo": "dockfit.uncertainty",
    "MonteCarloResult": "dockfit.uncertainty",
}

__all__ = ["__version__", *sorted(_LAZY)]


def __getattr__(name: str) -> "Any":
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'dockfit' has no attribute {name!r}")
    import importlib

    if name == "theory":
        return importlib.import_module(mod)
    module = importlib.import_module(mod)
    return getattr(module, name)


def __dir__() -> list[str]:
    return list(__all__)
