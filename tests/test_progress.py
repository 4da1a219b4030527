"""One progress helper and one terminal check (dockfit._progress) for identify and the engine.

Why this tests an internal: the helper's own contract (``Progress``: its delay, its count,
``describe``, a closed bar staying closed; the terminal check on odd streams) has no public
name in src; what the engine and identify show with it is tested through
:func:`dockfit.parallel.run_tasks` here and ``identify_campaign`` in tests/test_identify.py.
"""

from __future__ import annotations

import ast
import io
import subprocess
import sys

import pytest
from helpers.paths import SRC

from dockfit import _progress as P
from dockfit import parallel


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


class _Closed(io.StringIO):
    def isatty(self) -> bool:
        raise ValueError("I/O operation on closed file")


STREAMS = [(None, False), (io.StringIO(), False), (_Tty(), True), (_Closed(), False)]


@pytest.mark.parametrize(("stream", "expected"), STREAMS)
def test_stderr_is_terminal(
    monkeypatch: pytest.MonkeyPatch, stream: object, expected: bool
) -> None:
    monkeypatch.setattr(sys, "stderr", stream)
    assert P.stderr_is_terminal() is expected
    assert P.progress_enabled(None) is expected
    assert P.progress_enabled(True) is True and P.progress_enabled(False) is False


def test_a_bar_without_delay_is_drawn_at_once_and_removed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    with P.Progress(3, enabled=True, description="working") as bar:
        assert bar.shown
        bar.advance()
        bar.describe("still working")
        bar.advance(5)
        assert bar.total == 6 and bar.done == 6
    assert not bar.shown
    bar.advance()
    assert not bar.shown  # a closed bar does not come back


def test_the_engine_draws_no_bar_for_one_task(
    monkeypatch: pytest.MonkeyPatch, rich_bars: list[tuple[str, object]]
) -> None:
    """run_tasks with a bar asked for: none for one task; for more, one bar (default label
    "working") drawn at once, before the first result, and removed after the last."""
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert [r for _, r in parallel.run_tasks(abs, [-1], workers=1, progress=True, label="x")] == [1]
    assert rich_bars == []
    seen = []
    for _, r in parallel.run_tasks(abs, [-1, -2, -3], workers=1, progress=True):
        seen.append((r, [e for e, _ in rich_bars]))
    assert seen[0] == (1, ["start", "task"])  # drawn at once
    assert [e for e, _ in rich_bars] == ["start", "task", "stop"]
    assert ("task", "working") in rich_bars
    rich_bars.clear()
    assert [r for _, r in parallel.run_tasks(abs, [-1, -2], workers=1, progress=False)] == [1, 2]
    assert rich_bars == []


def test_only_the_helper_asks_whether_stderr_is_a_terminal() -> None:
    callers = []
    for f in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr == "isatty":
                callers.append(f.relative_to(SRC).as_posix())
    assert callers == ["_progress.py"]


def test_the_helper_imports_rich_only_for_a_bar() -> None:
    code = (
        "import sys\n"
        "from dockfit._progress import Progress\n"
        "Progress(10, enabled=False).advance()\n"
        "print('rich' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_progress_bar_appears_only_after_two_seconds(monkeypatch: pytest.MonkeyPatch) -> None:
    """A delayed bar (identify's) waits DELAY_S = 2 s of work, and a quiet one never shows."""
    assert P.DELAY_S == 2.0  # identify's bars wait this long
    clock = [0.0]
    monkeypatch.setattr(P.time, "monotonic", lambda: clock[0])
    bar = P.Progress(10, enabled=True, delay_s=P.DELAY_S)
    bar.advance()
    assert not bar.shown
    clock[0] = 2.5
    bar.advance()
    assert bar.shown
    bar.close()
    assert not bar.shown
    quiet = P.Progress(10, enabled=False, delay_s=P.DELAY_S)
    clock[0] = 10.0
    quiet.advance()
    assert not quiet.shown
