"""``dockfit`` on the command line: in process (``dockfit.cli.main``) or as a subprocess.

In process with pytest's ``capsys``: :func:`run_cli` gives ``(exit status, stdout, stderr)``,
:func:`cli_json` the one JSON object a ``--json -`` run prints, :func:`analyze_json` that of
``dockfit analyze PATH``. :func:`quiet_cli_json` does the same without ``capsys`` (for
session fixtures). :func:`dockfit_subprocess` runs ``python -m dockfit`` and
:func:`error_lines` picks its ``dockfit: error:`` lines.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

#: How a command-line argument may be given.
Arg = str | Path


def run_cli(capsys: Any, *argv: Arg) -> tuple[int, str, str]:
    """``dockfit ARGV`` in process: its exit status, stdout and stderr (``capsys``)."""
    from dockfit.cli import main

    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def cli_json(capsys: Any, *argv: Arg) -> dict[str, Any]:
    """``dockfit ARGV --json -`` in process: exit status 0 and stdout one JSON object."""
    code, out, err = run_cli(capsys, *argv, "--json", "-")
    assert code == 0, err
    return dict(json.loads(out))


def analyze_json(path: Arg, capsys: Any, *extra: Arg) -> dict[str, Any]:
    """``dockfit analyze PATH --json -`` in process; the JSON object (exit status 0)."""
    return cli_json(capsys, "analyze", path, *extra)


def quiet_cli_json(*argv: Arg) -> dict[str, Any]:
    """:func:`cli_json` without ``capsys``: stdout and stderr redirected (for fixtures)."""
    from dockfit.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*(str(a) for a in argv), "--json", "-"])
    assert code == 0, err.getvalue()
    return dict(json.loads(out.getvalue()))


def dockfit_subprocess(
    *argv: Arg, timeout: float = 120, **kwargs: Any
) -> subprocess.CompletedProcess[str]:
    """``python -m dockfit ARGV`` with text output captured (``check`` off)."""
    return subprocess.run(
        [sys.executable, "-m", "dockfit", *(str(a) for a in argv)],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        **kwargs,
    )


def error_lines(stderr: str) -> list[str]:
    """The ``dockfit: error:`` lines of a run's stderr."""
    return [ln for ln in stderr.splitlines() if ln.startswith("dockfit: error:")]
