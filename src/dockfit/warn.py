"""dockfit's one warning mechanism: :func:`warn` inside a :func:`collect` block.

Partly usable data (a truncated file, dropouts, a fit that needed a fallback) is used, and
the user is told what was dropped. Code anywhere below the pipeline says so with
:func:`warn`; the entry point that owns the result (``open_recording``, ``analyze``,
``identify_campaign``, a pipeline command) wraps its work in :func:`collect` and stores the
messages on the result (``Recording.warnings``, ``RunAnalysis.warnings``, the JSON's
``warnings`` list). No function passes a ``warnings`` list down its signature.

The collector lives in a :class:`contextvars.ContextVar`, so it is private to the thread
(and task) that opened it: parallel workers and Dask threads never mix their messages.
Outside any :func:`collect` block a message is issued as a Python warning of category
:class:`~dockfit.errors.DockfitWarning`, so library users see it the usual way.

Examples
--------
>>> from dockfit.warn import collect, warn
>>> with collect() as messages:
...     warn("3 untracked samples dropped")
>>> messages
['3 untracked samples dropped']
"""

from __future__ import annotations

import contextlib
import warnings as _pywarnings
from collections.abc import Iterable, Iterator
from contextvars import ContextVar

__all__ = ["collect", "warn", "warn_all"]

_CURRENT: ContextVar[list[str] | None] = ContextVar("dockfit_warnings", default=None)


def warn(message: str) -> None:
    """Record one warning for the user.

    Parameters
    ----------
    message : str
        One sentence: what was dropped or assumed, and what it means for the result.
    """
    sink = _CURRENT.get()
    if sink is None:
        from dockfit.errors import DockfitWarning

        _pywarnings.warn(message, DockfitWarning, stacklevel=2)
    elif message not in sink:
        sink.append(message)


def warn_all(messages: Iterable[str], prefix: str = "") -> None:
    """Record several warnings (for example those of a sub-result), each with a prefix.

    Parameters
    ----------
    messages : iterable of str
        The warnings.
    prefix : str, optional
        Text put before each message (for example ``"run A-1: "``).
    """
    for m in messages:
        warn(f"{prefix}{m}")


@contextlib.contextmanager
def collect() -> Iterator[list[str]]:
    """Collect the warnings issued by :func:`warn` inside the block.

    Yields
    ------
    list of str
        The messages, in the order they were issued, each once. The list is filled while
        the block runs and is complete when it ends; blocks nest, and an inner block keeps
        its messages to itself (re-issue them with :func:`warn_all` to pass them up).
    """
    sink: list[str] = []
    token = _CURRENT.set(sink)
    try:
        yield sink
    finally:
        _CURRENT.reset(token)
