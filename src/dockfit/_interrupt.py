"""Ctrl-C on the command line: one line on stderr, exit status 130, at any moment.

The command line goes through three phases, each with its own SIGINT handler:

1. **Start-up** (:func:`install_early`, the first statement of :mod:`dockfit.cli`): while
   modules are imported and arguments parsed, nothing has been written and no process has
   been started, so an interrupt prints the line and leaves at once (``os._exit(130)``).
   An interrupt in the middle of an import would otherwise print the import machinery's
   traceback.
2. **Work** (:func:`raise_on_interrupt`, once the command's module is loaded): the first
   interrupt raises :class:`KeyboardInterrupt` in the main thread, so that ``finally``
   blocks remove temporary files, pools terminate their workers and futures are cancelled;
   the CLI prints the line and returns 130. A second interrupt during that cleanup leaves
   at once, with the line.
3. **Shut-down** (:func:`ignore_from_now`, after the line or the outputs are written):
   interrupts are ignored while the interpreter tears down (an interrupt there would print
   a traceback from whatever module finaliser was running; the work is complete).

Every handler acts only in the process that installed it: a forked child (a pool worker)
inherits the handler and thereby ignores Ctrl-C, which its parent handles for it.

Before the first line of dockfit runs (the interpreter's own start-up: ``site`` and the
import of the ``dockfit`` package itself, the first few milliseconds of a run) Python's
default handling applies; no package code can run earlier.

This module imports nothing but :mod:`os`, :mod:`sys` and the C module ``_signal``, all of
which the interpreter has loaded before any user code, so installing the first handler
costs microseconds.
"""

from __future__ import annotations

import os
import sys

TYPE_CHECKING = False

if TYPE_CHECKING:
    import signal as _signal  # the same functions, typed
else:
    import _signal

__all__ = ["MESSAGE", "ignore_from_now", "install_early", "raise_on_interrupt"]

#: The one line an interrupted command prints.
MESSAGE = (
    "dockfit: error: interrupted; outputs already written are complete, nothing partial was left"
)

_PID = os.getpid()
_state = {"raised": False}


def _leave_now(signum: int, frame: object) -> None:
    if os.getpid() != _PID:
        return
    try:
        os.write(2, (MESSAGE + "\n").encode())
    finally:
        os._exit(130)


def _raise_once(signum: int, frame: object) -> None:
    if os.getpid() != _PID:
        return
    if _state["raised"]:
        _leave_now(signum, frame)
    _state["raised"] = True
    raise KeyboardInterrupt


def install_early() -> None:
    """Start-up phase: an interrupt prints :data:`MESSAGE` and exits 130 at once."""
    global _PID
    _PID = os.getpid()
    _state["raised"] = False
    if _signal.getsignal(_signal.SIGINT) is not _signal.SIG_IGN:
        _signal.signal(_signal.SIGINT, _leave_now)


def raise_on_interrupt() -> None:
    """Work phase: the first interrupt raises KeyboardInterrupt, a second exits at once."""
    if _signal.getsignal(_signal.SIGINT) is not _signal.SIG_IGN:
        _signal.signal(_signal.SIGINT, _raise_once)


def ignore_from_now() -> None:
    """Shut-down phase: ignore interrupts (the outputs and the message are complete)."""
    if _signal.getsignal(_signal.SIGINT) is not _signal.SIG_IGN:
        _signal.signal(_signal.SIGINT, _signal.SIG_IGN)
    if sys.stderr is not None:
        try:  # noqa: SIM105 (contextlib is not loaded yet at start-up)
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
