"""Progress bars on stderr: one terminal check and one bar for every long computation.

:func:`stderr_is_terminal` is the one test of whether a bar may be shown (by default only on
a terminal, so that piped or captured output never holds one); :class:`Progress` counts
units of work and draws a rich bar on stderr, at once or after ``delay_s`` seconds of work
(so that short runs print nothing). rich is imported only when a bar is drawn, so this
module is light to import.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import Any

__all__ = ["DELAY_S", "Progress", "progress_enabled", "stderr_is_terminal"]

#: Seconds of work before a delayed bar appears (identify's; the engine's bars have none).
DELAY_S = 2.0


def stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (False when it is missing, closed or redirected).

    Returns
    -------
    bool
        True on a terminal.
    """
    try:
        return bool(sys.stderr is not None and sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


def progress_enabled(progress: bool | None) -> bool:
    """Whether to show a bar: ``progress`` when given, else :func:`stderr_is_terminal`.

    Parameters
    ----------
    progress : bool or None
        The caller's choice; None for the default.

    Returns
    -------
    bool
        Show a bar.
    """
    return stderr_is_terminal() if progress is None else progress


class Progress:
    """Count units of work; show a bar on stderr when enabled (after ``delay_s`` of work).

    Parameters
    ----------
    total : int
        Expected units of work (it grows when more are done).
    enabled : bool, optional
        Show a bar (default: when stderr is a terminal).
    description : str, optional
        Label.
    delay_s : float, optional
        Seconds of work before the bar appears; 0 (default) draws it at once.
    """

    def __init__(
        self,
        total: int,
        *,
        enabled: bool | None = None,
        description: str = "working",
        delay_s: float = 0.0,
    ) -> None:
        self.total = max(int(total), 1)
        self.enabled = progress_enabled(enabled)
        self.description = description
        self.delay_s = float(delay_s)
        self.done = 0
        self.started = time.monotonic()
        self._bar: Any = None
        self._task: Any = None
        if self.enabled and self.delay_s <= 0:
            self._start()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def shown(self) -> bool:
        """Whether the bar is on screen.

        Returns
        -------
        bool
            True once it appeared (until :meth:`close`).
        """
        return self._bar is not None

    def describe(self, text: str) -> None:
        """Change the label.

        Parameters
        ----------
        text : str
            New label.
        """
        self.description = text
        if self._bar is not None:
            self._bar.update(self._task, description=text)

    def advance(self, n: int = 1) -> None:
        """Count ``n`` units of work done.

        Parameters
        ----------
        n : int, optional
            Units.
        """
        self.done += n
        if self.done > self.total:
            self.total = self.done
        if self._bar is None and self.enabled and time.monotonic() - self.started >= self.delay_s:
            self._start()
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, total=self.total)

    def _start(self) -> None:
        from rich.console import Console
        from rich.progress import Progress as RichProgress

        self._bar = RichProgress(console=Console(stderr=True), transient=True)
        self._bar.start()
        self._task = self._bar.add_task(self.description, total=self.total, completed=self.done)

    def close(self) -> None:
        """Remove the bar (for good: a closed bar does not come back)."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
        self.enabled = False
