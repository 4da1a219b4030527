"""The ``dockfit`` console entry point: Ctrl-C handling first, then the command line.

The ``dockfit`` script and ``python -m dockfit`` call :func:`main`. It installs the
command line's start-up SIGINT handler (:func:`dockfit._interrupt.install_early`) before it
imports anything heavier than the standard library's already loaded modules, so that a Ctrl-C
from then on is one clean line. A library import (``import dockfit``, :mod:`dockfit.cli`)
installs nothing.
"""

from __future__ import annotations

__all__ = ["main"]


def main() -> int:
    """Run the ``dockfit`` command line as the console script does.

    Returns
    -------
    int
        Exit status (see :mod:`dockfit.errors`); 130 when interrupted (Ctrl-C).
    """
    from dockfit import _interrupt

    _interrupt.install_early()
    from dockfit.cli import main as cli_main

    return cli_main()
