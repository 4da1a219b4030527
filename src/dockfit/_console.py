"""The ``dockfit`` console entry point: Ctrl-C handling first, then the command line.

The ``dockfit`` script and ``python -m dockfit`` call :func:`main`, whose first statement
installs the command line's start-up SIGINT handler
(:func:`dockfit._interrupt.install_early`), before it imports the command line itself: a
Ctrl-C from then on is one clean line. Before it (the interpreter's start-up and the import
of this module, of :mod:`dockfit._interrupt` and of the ``dockfit`` package, none of which
imports more than the standard library's already loaded modules) Python's own handling
applies. A library import (``import dockfit``, :mod:`dockfit.cli`) installs nothing.
"""

from __future__ import annotations

from dockfit import _interrupt

__all__ = ["main"]


def main() -> int:
    """Run the ``dockfit`` command line as the console script does.

    Returns
    -------
    int
        Exit status (see :mod:`dockfit.errors`); 130 when interrupted (Ctrl-C).
    """
    _interrupt.install_early()
    from dockfit.cli import main as cli_main

    return cli_main()
