"""Ctrl-C on the command line: one line on stderr, exit status 130, at any moment.

The command line goes through three phases, each with its own SIGINT handler:

1. **Start-up** (:func:`install_early`, called by the console entry point
   :func:`dockfit._console.main` before it imports anything else): while modules are
   imported and arguments parsed, nothing has been written and no process has been started,
   so an interrupt prints the line and leaves at once (``os._exit(130)``). An interrupt in
   the middle of an import would otherwise print the import machinery's traceback.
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

Only the command line installs handlers: ``import dockfit`` (or any of its modules) changes no
signal handler, and a program that calls :func:`dockfit.cli.main` itself keeps its own
Ctrl-C handling. Before the console entry point's first line runs (the interpreter's own
start-up: ``site`` and the import of the ``dockfit`` package, the first ~100 ms of a run)
Python's default handling applies.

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
    from typing import Any
else:
    import _signal

__all__ = [
    "MESSAGE",
    "check",
    "deferred",
    "ignore_from_now",
    "install_early",
    "is_command_line",
    "leave_interrupted",
    "raise_on_interrupt",
    "was_interrupted",
]

#: The one line an interrupted command prints.
MESSAGE = (
    "dockfit: error: interrupted; outputs already written are complete, nothing partial was left"
)
_state = {"raised": False, "depth": 0, "pending": False}
#: The command line's process id: 0 until :func:`install_early` ran in the console entry point
#: (a forked worker inherits it and thereby knows that it is not the command line).
_cli = {"pid": 0}


def is_command_line() -> bool:
    """Tell whether this process is the ``dockfit`` command (its console entry point ran).

    Only then are signal handlers installed: a program or notebook that imports dockfit, or
    calls :func:`dockfit.cli.main` itself, keeps its own Ctrl-C handling.

    Returns
    -------
    bool
        True in the process whose ``dockfit ...`` or ``python -m dockfit ...`` entry point
        installed the start-up handler; False elsewhere, forked workers included.
    """
    return _active() and _mine()


def _active() -> bool:
    return _cli["pid"] > 0


def _mine() -> bool:
    return os.getpid() == _cli["pid"]


def _leave_on_interrupt(signum: int, frame: object) -> None:
    """Start-up phase handler: print the line and exit 130 (a forked child ignores it)."""
    if not _mine():
        return
    try:
        os.write(2, (MESSAGE + "\n").encode())
    finally:
        os._exit(130)


def _raise_once(signum: int, frame: object) -> None:
    if not _mine():
        return
    if _state["raised"]:
        _leave_on_interrupt(signum, frame)
    if _state["depth"]:
        _state["pending"] = True  # raised when the deferred block ends
        return
    _state["raised"] = True
    raise KeyboardInterrupt


def install_early() -> None:
    """Start-up phase: an interrupt prints :data:`MESSAGE` and exits 130 at once.

    Called by the console entry point (:func:`dockfit._console.main`) before it imports the
    command line, and only there: it marks this process as the command line, whose later
    phases then install their handlers too. It takes over only Python's default handler (a
    parent that made the process ignore SIGINT keeps it ignored). Elsewhere nothing calls it,
    and the later phases do nothing.
    """
    if _signal.getsignal(_signal.SIGINT) is not _signal.default_int_handler:
        return
    _cli["pid"] = os.getpid()
    _signal.signal(_signal.SIGINT, _leave_on_interrupt)


def _quiet_unraisable(unraisable: Any) -> None:
    """``sys.unraisablehook``: an interrupt raised where Python cannot propagate it is kept.

    A KeyboardInterrupt raised inside a finaliser (``__del__``, a weakref callback, the
    garbage collector) or an at-fork hook cannot unwind the command: Python prints "Exception
    ignored in ..." with a traceback and goes on. The interrupt is already recorded
    (:func:`was_interrupted`), and the command line ends the run as interrupted at its next
    check, so the noise is dropped; any other unraisable exception is reported as usual.
    """
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)


def raise_on_interrupt() -> None:
    """Work phase: the first interrupt raises KeyboardInterrupt, a second exits at once."""
    if _active() and _signal.getsignal(_signal.SIGINT) is not _signal.SIG_IGN:
        sys.unraisablehook = _quiet_unraisable
        _signal.signal(_signal.SIGINT, _raise_once)


def check() -> None:
    """Raise KeyboardInterrupt if an interrupt was raised and swallowed on the way.

    Raises
    ------
    KeyboardInterrupt
        When :func:`was_interrupted`: an interrupt landed in a finaliser or a library that
        caught it, and the command must still end as interrupted.
    """
    if _active() and was_interrupted():
        raise KeyboardInterrupt


def ignore_from_now() -> None:
    """Shut-down phase: ignore interrupts (the outputs and the message are complete)."""
    if not _active():
        return
    if _signal.getsignal(_signal.SIGINT) is not _signal.SIG_IGN:
        _signal.signal(_signal.SIGINT, _signal.SIG_IGN)
    if sys.stderr is not None:
        try:  # noqa: SIM105 (contextlib is not loaded yet at start-up)
            sys.stderr.flush()
        except (OSError, ValueError):
            pass


def was_interrupted() -> bool:
    """Tell whether a Ctrl-C has been raised (or is pending) in this command.

    An interrupt that lands inside a C extension's import comes back as that extension's
    ``ImportError("initialization failed")``, and one inside a library can come back wrapped
    in another exception; the command line asks this before reporting any failure, so that
    an interrupted run always ends as interrupted.

    Returns
    -------
    bool
        True once an interrupt was raised or deferred.
    """
    return bool(_state["raised"] or _state["pending"])


def leave_interrupted() -> int:
    """End an interrupted command: exit 130 now, skipping the interpreter's teardown.

    By the time this runs the ``finally`` blocks have removed every temporary output and
    stopped every worker, and :data:`MESSAGE` is printed. What is left of the teardown can
    only go wrong after an interrupt: a C extension whose import was cut short can crash in
    its finaliser, and exit handlers can wait for threads that will never finish. So the
    standard streams are flushed and the process leaves with ``os._exit(130)``. Outside the
    command line (a program calling :func:`dockfit.cli.main`) it just returns 130.

    Returns
    -------
    int
        130, when the process does not exit.
    """
    if not _active() or not _mine():
        return 130
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            try:  # noqa: SIM105
                stream.flush()
            except (OSError, ValueError):
                pass
    os._exit(130)


class deferred:  # noqa: N801 (used as a context manager, like contextlib's)
    """Hold Ctrl-C back while a block runs (``with deferred(): ...``); raise it after.

    For the few statements that must not be cut in two: creating a temporary output and
    entering the ``try`` that removes it, that removal itself, and starting worker processes
    (a fork runs the at-fork hooks of other modules, such as logging's lock release, where an
    exception is printed and swallowed instead of raised). An interrupt during the block is
    remembered and raised as :class:`KeyboardInterrupt` when the outermost block ends; a
    second interrupt still leaves at once. Blocks nest. The deferral is a flag read by the
    handler (which Python always runs in the main thread), so it holds whatever thread the
    operating system delivers the signal to. Outside the command line it does nothing.
    """

    def __enter__(self) -> deferred:
        _state["depth"] += 1
        return self

    def __exit__(self, *exc: object) -> None:
        _state["depth"] -= 1
        if _state["depth"] == 0 and _state["pending"]:
            _state["pending"] = False
            _state["raised"] = True
            raise KeyboardInterrupt
