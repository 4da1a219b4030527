"""A progress bar on a terminal for identifications that take longer than 2 s.

The bar (rich, on stderr) appears only once the work has run for :data:`DELAY_S` and only
when enabled (by default: stderr is a terminal); shorter runs print nothing.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import Any

__all__ = ["DELAY_S", "Progress"]

#: Seconds of work before the bar appears.
DELAY_S = 2.0


def _is_tty() -> bool:
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """Count units of work; show a bar after :data:`DELAY_S` when enabled.

    Parameters
    ----------
    total : int
        Expected units of work.
    enabled : bool, optional
        Show a bar (default: when stderr is a terminal).
    description : str, optional
        Label.
    """

    def __init__(
        self, total: int, *, enabled: bool | None = None, description: str = "identifying"
    ) -> None:
        self.total = max(int(total), 1)
        self.enabled = _is_tty() if enabled is None else enabled
        self.description = description
        self.done = 0
        self.started = time.monotonic()
        self._bar: Any = None
        self._task: Any = None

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
            True once it appeared.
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
        if self._bar is None and self.enabled and time.monotonic() - self.started >= DELAY_S:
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
        """Remove the bar."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
