"""No traceback reaches a user: ``python -m dockfit ...`` on the corpus, as a subprocess.

For every case: stderr holds nothing but ``dockfit: warning: ...`` lines and, on failure,
exactly one ``dockfit: error: ...`` line (no ``Traceback``, no numpy/Python warning); the
exit status is the case's; nothing but the JSON goes to stdout with ``--json -``; the run
ends within a time limit (no hang). The subprocesses run two at a time.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
from corpus.make_corpus import CASES, Case
from helpers.cases import case_param, message_matches
from helpers.cli import dockfit_subprocess
from helpers.procs import group_alive

#: Every test here starts subprocesses over the corpus: the slow set (CI runs it).
pytestmark = pytest.mark.slow

#: Per-run limit, s (a normal run takes 0.3-2 s here; the limit catches hangs).
TIMEOUT_S = 25.0

#: Corpus cases run as subprocesses: one or more of each kind of bad input.
SELECTED = (
    "good_mcap",
    "empty_mcap",
    "random_mcap",
    "truncated_05",
    "truncated_85",
    "bad_crc_chunk",
    "garbled_impact_chunk",
    "no_wrench_topic",
    "no_impact",
    "rebounds",
    "stamp_outlier",
    "mm_as_m_mcap",
    "csv_garbage_rows",
    "csv_binary",
    "csv_wrench_time_ns_huge",
    "manifest_malformed",
    "newline_in_path",
    "params_unknown_key",
    "params_zero_mass",
    "params_malformed",
    "flag_not_a_number",
    "simulate_huge_mass",
    "sweep_huge_grid",
    "campaign_bad_number",
    "campaign_binary",
    "campaign_manifest_bad_run",
    "json_under_file",
    "out_in_proc",
    # rosbag2 and ROS 1 bags (issue 8)
    "bag_folder_good",
    "folder_not_a_bag",
    "bag_missing_file",
    "db3_truncated",
    "db3_garbled",
    "ros1_truncated_85",
    "ros1_garbage",
)


#: Extra subprocess-only cases: numbers that made the simulator overflow (numpy warnings on
#: stderr) or loop for ever (fixed in sim/core.py during the session: range checks).
EXTRA = (
    # finishes, but numpy's overflow warnings are printed to the user
    Case(
        "simulate_huge_u0_warnings",
        ("simulate", "--params", "{C}/params/good.toml", "--u0", "1e300", "--json", "-"),
        3,
        "u0|speed|range",
        alt=(0, 5),
    ),
    Case(
        "simulate_huge_k_c_warnings",
        (
            "simulate",
            "--params",
            "{C}/params/good.toml",
            "--u0",
            "0.03",
            "--k-c",
            "1e300",
            "--json",
            "-",
        ),
        3,
        "k_c|stiffness|range",
        alt=(5,),
    ),
    # never returns (more than 60 s measured)
    Case(
        "simulate_tiny_k_cp_hang",
        (
            "simulate",
            "--params",
            "{C}/params/good.toml",
            "--u0",
            "0.03",
            "--k-cp",
            "1e-300",
            "--json",
            "-",
        ),
        3,
        "k_cp|stiffness|range",
        alt=(0, 5),
    ),
)

_BY_NAME = {c.name: c for c in CASES}
RUN_CASES: list[Case] = [_BY_NAME[n] for n in SELECTED] + list(EXTRA)

#: Hang cases get a shorter limit (they cost their whole limit).
_LIMITS = {"simulate_tiny_k_cp_hang": 8.0}


@dataclass
class Result:
    """One subprocess run."""

    code: int | None
    out: str
    err: str
    seconds: float


def _run(case: Case, corpus: Path, scratch: Path) -> Result:
    out_dir = scratch / case.name
    out_dir.mkdir(parents=True, exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    env["MPLBACKEND"] = "Agg"
    t0 = time.perf_counter()
    try:
        p = dockfit_subprocess(
            *case.args(corpus, out_dir), timeout=_LIMITS.get(case.name, TIMEOUT_S), env=env
        )
    except subprocess.TimeoutExpired as exc:
        err = exc.stderr.decode() if isinstance(exc.stderr, bytes) else (exc.stderr or "")
        return Result(None, "", err, time.perf_counter() - t0)
    return Result(p.returncode, p.stdout, p.stderr, time.perf_counter() - t0)


@pytest.fixture(scope="module")
def results(corpus_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Result]:
    """Run every selected case once, two subprocesses at a time."""
    scratch = tmp_path_factory.mktemp("out_tb")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futs = {c.name: pool.submit(_run, c, corpus_dir, scratch) for c in RUN_CASES}
        return {k: f.result() for k, f in futs.items()}


@pytest.mark.parametrize("case", [case_param(c) for c in RUN_CASES])
def test_no_traceback(case: Case, results: dict[str, Result]) -> None:
    """Exactly one ``dockfit: error:`` line on failure, nothing else but warnings."""
    r = results[case.name]
    assert r.code is not None, f"no answer within {_LIMITS.get(case.name, TIMEOUT_S)} s (hang)"
    assert "Traceback" not in r.err, r.err[-1500:]
    lines = [ln for ln in r.err.splitlines() if ln.strip()]
    stray = [ln for ln in lines if not ln.startswith(("dockfit: warning: ", "dockfit: error: "))]
    assert stray == [], f"stray stderr output: {stray[:5]}"
    errors = [ln for ln in lines if ln.startswith("dockfit: error: ")]
    assert r.code in case.codes, (r.code, case.codes, errors)
    if r.code == 0:
        assert errors == []
        json.loads(r.out)  # stdout is one JSON object and nothing else
    else:
        assert len(errors) == 1, errors
        assert "internal error" not in errors[0]
        assert message_matches(case.message, errors[0]), errors[0]
        assert r.out == ""


def test_debug_shows_traceback(tmp_path: Path) -> None:
    """``--debug`` may show a traceback; the last stderr line is still the one error line."""
    p = dockfit_subprocess("analyze", tmp_path / "none.mcap", "--debug", timeout=TIMEOUT_S)
    assert p.returncode == 4
    assert p.stderr.strip().splitlines()[-1].startswith("dockfit: error: ")
    assert "does not exist" in p.stderr


def _design_argv(corpus: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "dockfit",
        "design",
        "--params",
        str(corpus / "params/good.toml"),
        "--u0",
        "0.03",
        "--json",
        "-",
    ]


def test_stdout_full(corpus_dir: Path) -> None:
    """``--json -`` to a full device: exit 6 and one clean error line."""
    with open("/dev/full", "w") as full:
        p = subprocess.run(
            _design_argv(corpus_dir),
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=TIMEOUT_S,
            check=False,
        )
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 6, lines
    assert len(lines) == 1 and lines[0].startswith("dockfit: error: "), lines
    assert "internal error" not in lines[0]


def test_stdout_broken_pipe(corpus_dir: Path) -> None:
    """``--json - | head -c 10``: no traceback, no 'Exception ignored' noise."""
    p = subprocess.Popen(
        _design_argv(corpus_dir), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.read(10)
    p.stdout.close()
    err = p.stderr.read()
    p.wait(timeout=TIMEOUT_S)
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_stdout_closed(corpus_dir: Path) -> None:
    """A closed stdout (``>&-``): a clean error line, not an internal error."""
    p = subprocess.run(
        _design_argv(corpus_dir),
        stderr=subprocess.PIPE,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
        preexec_fn=lambda: os.close(1),
    )
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert "internal error" not in p.stderr, lines
    assert len(lines) <= 1 and all(ln.startswith("dockfit: ") for ln in lines), lines


def _sweep_sigint(corpus_dir: Path, n: int, delay_s: float) -> subprocess.Popen[str]:
    import signal

    argv = [sys.executable, "-m", "dockfit", "sweep", "--params"]
    argv += [str(corpus_dir / "params/good.toml"), "--u0", "0.03", "--workers", "2"]
    argv += ["--vary", f"u0=0.01:0.05:{n}", "--vary", f"k_c=100:400:{n}", "--json", "-"]
    p = subprocess.Popen(
        argv,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    time.sleep(delay_s)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)  # Ctrl-C signals the whole foreground group
    return p


def _reap_group(p: subprocess.Popen[str]) -> None:
    """SIGKILL whatever is left of the sweep's process group (its pool workers), and reap."""
    import signal

    if group_alive(p.pid):
        os.killpg(p.pid, signal.SIGKILL)
    p.wait(timeout=30)


def test_sigint_is_one_clean_line(corpus_dir: Path) -> None:
    """Ctrl-C during a parallel sweep: exit 130 and one clean line, no worker tracebacks."""
    p = _sweep_sigint(corpus_dir, 60, 0.8)
    try:
        _out, err = p.communicate(timeout=60)
    finally:
        _reap_group(p)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err[-1500:]
    assert lines == [ln for ln in lines if ln.startswith("dockfit: ")]
    if p.returncode == 130:
        assert sum(ln.startswith("dockfit: error: ") for ln in lines) == 1
    else:  # finished before the signal (-2: it came during interpreter exit)
        assert p.returncode in (0, -2)


def _wait_group_gone(pgid: int, limit_s: float) -> bool:
    """Poll until no process of the group is left (True), or ``limit_s`` passes (False)."""
    t0 = time.monotonic()
    while group_alive(pgid):
        if time.monotonic() - t0 > limit_s:
            return False
        time.sleep(0.05)
    return True


def test_sigint_stops_a_sweep_and_leaves_nothing_running(corpus_dir: Path) -> None:
    """Ctrl-C during a long parallel sweep: it stops (exit 130) and no worker outlives it.

    The sweep would run for minutes; the bounds (60 s to stop, 30 s more for the workers to
    be reaped) are generous on purpose: they tell "stopped" from "ignored the interrupt",
    not a speed, and hold on a loaded machine.
    """
    p = _sweep_sigint(corpus_dir, 300, 1.0)
    try:
        try:
            p.communicate(timeout=60.0)
        except subprocess.TimeoutExpired:
            pytest.fail("the sweep ignored SIGINT: still running 60 s later")
        assert p.returncode == 130
        assert _wait_group_gone(p.pid, 30.0), "pool workers outlived the command"
    finally:
        _reap_group(p)


def test_no_command_is_an_error_line() -> None:
    """``dockfit`` alone: exit 2 and, after any help, one ``dockfit: error:`` line."""
    p = subprocess.run(
        [sys.executable, "-m", "dockfit"],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert sum(ln.startswith("dockfit: error: ") for ln in lines) == 1
    assert lines[-1].startswith("dockfit: error: ")
