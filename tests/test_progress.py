"""One progress helper and one terminal check (dockfit._progress) for identify and the engine."""

from __future__ import annotations

import ast
import io
import subprocess
import sys
from pathlib import Path

import pytest

from dockfit import _progress as P
from dockfit import parallel

SRC = Path(__file__).resolve().parents[1] / "src" / "dockfit"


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


def test_the_engine_draws_no_bar_for_one_task(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    one = parallel._bar(True, 1, "x")
    many = parallel._bar(True, 3, "")
    assert not one.shown and many.shown and many.description == "working"
    many.close()
    assert [r for _, r in parallel.run_tasks(abs, [-1, -2], workers=1, progress=False)] == [1, 2]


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
