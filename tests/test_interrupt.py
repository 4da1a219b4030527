"""Ctrl-C at any moment, for every command: one line, exit 130, nothing left running or partial.

Why this imports an internal: it tests the Ctrl-C machinery (:mod:`dockfit._interrupt`), and
holds every run's error line to that module's one ``MESSAGE``.

Each command is started as the installed ``dockfit`` script in a session of its own and sent
SIGINT (to its whole process group, as a terminal's Ctrl-C is) after a delay from 10 ms on,
through start-up, imports, work and output. Every run must end with

* exit 130 and exactly the one ``dockfit: error: interrupted ...`` line on stderr, or exit 0
  (it finished first) with every output complete and only ``dockfit: warning:`` lines;
* no traceback and no "Exception ignored" noise;
* no process of its group left (pool workers included), no temporary file beside the outputs,
  and any output either absent or complete.

One window is outside dockfit's reach: the interpreter's own start-up (``site``, the launcher
script and the import of the ``dockfit`` package and of its console entry point), the first
milliseconds of a run, before the entry point's first line installs a handler (see
:mod:`dockfit._interrupt`; a library import installs none). An interrupt there gets Python's
own traceback, whose frames are the interpreter's, the launcher's or those module bodies';
such runs are counted and reported, and allowed. An interrupt at any later moment must be
clean.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers.paths import A3_MCAP, PAPER_CAMPAIGN, SPRING_A
from helpers.procs import group_alive

import dockfit
from dockfit._interrupt import MESSAGE

pytestmark = pytest.mark.slow

PKG_DIR = str(Path(dockfit.__file__).resolve().parent)
#: The modules whose bodies run before the console entry point installs its handler.
PRE_HANDLER = tuple(
    f'File "{Path(PKG_DIR) / name}", line '
    for name in ("__init__.py", "_console.py", "_interrupt.py")
)
#: Spaced so that each command is caught mid-run at some delay even on a loaded machine, where
#: the interpreter's start-up alone can take most of a second (one run of six failed without
#: 0.7 and 1.2 s, 2026-12-24).
DELAYS_S = (0.01, 0.02, 0.035, 0.06, 0.1, 0.17, 0.3, 0.5, 0.7, 0.9, 1.2, 1.6)


def _launcher() -> list[str]:
    script = Path(sys.executable).with_name("dockfit")
    return [str(script)] if script.exists() else [sys.executable, "-m", "dockfit"]


def _commands(out: Path) -> dict[str, list[str]]:
    run = str(A3_MCAP)
    spring = str(SPRING_A)
    campaign = str(PAPER_CAMPAIGN)
    return {
        "analyze": ["analyze", run, "--json", str(out / "a.json"), "--out", str(out / "page")],
        "simulate": [
            "simulate", "--params", spring, "--u0", "0.03", "--mode", "passive",
            "--record", str(out / "rec.mcap"), "--json", str(out / "s.json"),
        ],
        "design": ["design", "--params", spring, "--u0", "0.038", "--json", str(out / "d.json")],
        "sweep": [
            "sweep", "--params", spring, "--u0", "0.03", "--workers", "2",
            "--vary", "u0=0.01:0.05:40", "--vary", "k_c=100:400:40",
            "--csv", str(out / "w.csv"), "--json", str(out / "w.json"),
        ],
        "montecarlo": [
            "montecarlo", "--params", spring, "--t-d", "1.5", "--workers", "2",
            "--dist", "u0=truncnormal:0.025:0.005:0.005:inf", "--vary", "k_c=60:300:12",
            "--samples", "4000", "--csv", str(out / "m.csv"), "--json", str(out / "m.json"),
        ],
        "identify": ["identify", campaign, "--json", str(out / "i.json")],
        "report": ["report", campaign, "--out", str(out / "report"), "--json", str(out / "r.json")],
    }  # fmt: skip


@dataclass
class Outcome:
    command: str
    delay_s: float
    code: int | None
    stderr: str
    startup: bool = False  # interrupted inside the interpreter's own start-up


def _interrupt(command: str, argv: list[str], delay_s: float) -> Outcome:
    p = subprocess.Popen(
        _launcher() + argv,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    try:
        time.sleep(delay_s)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
        _out, err = p.communicate(timeout=120)
        t0 = time.monotonic()
        while group_alive(p.pid) and time.monotonic() - t0 < 30:
            time.sleep(0.05)
        assert not group_alive(p.pid), f"{command} at {delay_s} s: a process outlived it"
    finally:
        if group_alive(p.pid):
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
    return Outcome(command, delay_s, p.returncode, err, _in_python_startup(err, p.returncode))


def _in_python_startup(err: str, code: int | None) -> bool:
    """Python's own handling of an interrupt from before dockfit's first line ran.

    The interpreter's start-up (site, the import of the package, its import-lock callbacks)
    answers a Ctrl-C itself: a traceback, a "Fatal Python error: init_import_site", an
    "Exception ignored" or "Failed checking if argv[0] is an import path entry" note (after
    which CPython goes on and the command completes). What marks them all: a
    KeyboardInterrupt in ``site`` (whatever its ``.pth`` files run), or one whose every frame
    is the interpreter's (``<frozen ...>``), the launcher script's, a ``.pth`` line's
    (``<string>``) or the body of the two modules that run before the handler is installed
    (the package's ``__init__`` and its console entry point, at module level), and none
    another dockfit source file's.
    """
    frames = [ln.strip() for ln in err.splitlines() if ln.strip().startswith('File "')]
    launcher = f'File "{_launcher()[0]}"'
    early = ('File "<frozen', 'File "<string>"', launcher)

    def before_handler(f: str) -> bool:
        # module bodies run before the handler, and the entry point's first statement itself
        # (``_interrupt.install_early()``, microseconds) until the handler is in place
        return (
            f.startswith(early)
            or (f.startswith(PRE_HANDLER) and f.endswith("in <module>"))
            or (f.startswith(PRE_HANDLER[1]) and f.endswith("in main"))
            or (f.startswith(PRE_HANDLER[2]) and f.endswith("in install_early"))
        )

    return (
        code in (0, 1, -signal.SIGINT)
        and "KeyboardInterrupt" in err
        and (
            # anything run by site's .pth files
            ("Fatal Python error: init_import_site" in err and PKG_DIR not in err)
            or all(before_handler(f) for f in frames)
        )
    )


def _check(o: Outcome, out: Path) -> None:
    where = f"{o.command} interrupted at {o.delay_s * 1e3:.0f} ms (exit {o.code})"
    if o.startup:
        return
    lines = [ln for ln in o.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in o.stderr and "Exception ignored" not in o.stderr, (
        where + ":\n" + o.stderr[-2000:]
    )
    if o.code in (130, -signal.SIGINT):
        assert lines == [MESSAGE] if o.code == 130 else not lines, (where, lines)
    else:
        assert o.code == 0, (where, lines)
        assert all(ln.startswith("dockfit: warning: ") for ln in lines), (where, lines)
    leftovers = [p.name for p in out.rglob(".*") if p.name.endswith((".part", ".tmp", ".old"))]
    assert not leftovers, (where, leftovers)
    for js in out.glob("*.json"):
        json.loads(js.read_text())  # present means complete


def test_ctrl_c_at_any_moment_is_one_clean_line(tmp_path: Path) -> None:
    jobs = []
    for command in _commands(tmp_path):
        for i, d in enumerate(DELAYS_S):
            out = tmp_path / f"{command}-{i}"
            out.mkdir()
            jobs.append((command, _commands(out)[command], d, out))
    with ThreadPoolExecutor(2) as ex:
        outcomes = list(ex.map(lambda j: (_interrupt(j[0], j[1], j[2]), j[3]), jobs))
    for o, out in outcomes:
        _check(o, out)
    interrupted = {o.command for o, _ in outcomes if o.code == 130}
    assert interrupted == set(_commands(tmp_path)), "some command was never interrupted"
    startup = [f"{o.command}@{o.delay_s * 1e3:.0f}ms" for o, _ in outcomes if o.startup]
    print(f"{len(outcomes)} runs; interrupted inside Python's own start-up: {startup or 'none'}")
