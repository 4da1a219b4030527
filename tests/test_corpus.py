"""Every corpus case of bad input gets its clean answer (issue 5, acceptance 1).

The corpus (``tests/corpus/make_corpus.py``) is generated once per test session from the
testbed twin and small hand-written files. Each case runs ``dockfit.cli.main`` in-process
and checks the exit status, the one ``dockfit: error:`` line (its fragment), and for data
that are partly usable the JSON's ``warnings`` and the answer against the twin's truth.
Cases that dockfit does not answer correctly yet are strict xfails naming the bug.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path
from typing import Any

import pytest
from corpus.make_corpus import CASES, Case, checksums
from helpers.cases import case_param, message_matches

from dockfit.cli import main

#: Largest acceptable error of a partly usable recording's answer against the truth.
TOL_SPEED_MPS = 1.0e-3
TOL_TIME_S = 0.010

_STATE: dict[str, Any] = {}


@pytest.fixture(scope="module")
def corpus(corpus_dir: Path) -> Path:
    """The corpus folder (built once per session) and the checksums of every file in it."""
    _STATE["sums"] = checksums(corpus_dir)
    return corpus_dir


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main(argv)
    cap = capsys.readouterr()
    leaked = [
        f"{w.category.__name__}: {w.message} ({Path(w.filename).name}:{w.lineno})"
        for w in caught
        if not issubclass(
            w.category,
            DeprecationWarning | PendingDeprecationWarning | ImportWarning | ResourceWarning,
        )
    ]
    # a Python/numpy warning would reach the user's terminal as stray stderr lines
    assert leaked == [], f"warnings escaped to the user: {leaked[:3]}"
    return code, cap.out, cap.err


def check_answer(case: Case, corpus: Path, code: int, out: str, err: str) -> None:
    """Assert that one run gave the clean answer of ``case``.

    Parameters
    ----------
    case : Case
        The corpus case.
    corpus : Path
        The corpus folder (for the truth).
    code : int
        Exit status.
    out, err : str
        Captured stdout and stderr.
    """
    errors = [ln for ln in err.splitlines() if ln.startswith("dockfit: error:")]
    assert "Traceback" not in err
    # nothing but warning lines and (on failure) the one error line
    other = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("dockfit: ")]
    assert other == [], f"stray stderr lines: {other[:3]}"
    assert code in case.codes, f"exit {code}, expected {case.codes}; stderr: {err[-800:]}"
    if code != 0:
        assert len(errors) == 1, err
        msg = errors[0]
        assert "internal error" not in msg
        assert message_matches(case.message, msg), f"{msg!r} does not say {case.message!r}"
        assert out.strip() == "", "a failed --json - run must not write to stdout"
        return
    assert errors == [], err
    data = json.loads(out)
    if case.warning:
        warns = data.get("warnings") or []
        assert any(message_matches(case.warning, w) for w in warns), (
            f"no warning about {case.warning!r} in {warns}"
        )
    if case.truth:
        name = "truth.json" if case.truth == "good" else f"{case.truth}.truth.json"
        truth = json.loads((corpus / name).read_text())
        for key in ("u_rel_0", "u_rel_f", "xdot_c_0", "xdot_t_f"):
            assert abs(data[key] - truth[key]) < TOL_SPEED_MPS, (key, data[key], truth[key])
        assert abs(data["t_imp"] - truth["t_imp"]) < TOL_TIME_S, (data["t_imp"], truth["t_imp"])
        start_err = abs(int(data["impact_start_ns"]) - int(truth["impact_start_ns"])) * 1e-9
        assert start_err < TOL_TIME_S, start_err
        # the standard error must cover the actual error (no false precision)
        assert abs(data["t_imp"] - truth["t_imp"]) < 6 * data["stderr"]["t_imp"] + 2e-3


@pytest.mark.parametrize("case", [case_param(c) for c in CASES])
def test_corpus_case(case: Case, corpus: Path, tmp_path: Path, capsys: Any) -> None:
    """One corpus case: exit status, message / warnings, answer vs truth."""
    code, out, err = _run(case.args(corpus, tmp_path), capsys)
    check_answer(case, corpus, code, out, err)


def test_hostile_topic_names_choose_no_path(corpus: Path, tmp_path: Path, capsys: Any) -> None:
    """Topic names like ``../../tmp/x`` or ``<script>`` neither place files nor inject HTML."""
    out_dir = tmp_path / "page"
    code, out, err = _run(
        ["analyze", str(corpus / "hostile_topics.mcap"), "--out", str(out_dir), "--json", "-"],
        capsys,
    )
    assert code == 0, err
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    assert written == ["page", "page/hostile_topics.html"]
    assert not Path("/tmp/dockfit_pwned").exists()
    html = (out_dir / "hostile_topics.html").read_text()
    assert "<script>alert" not in html
    assert json.loads(out)["report_html"].endswith("hostile_topics.html")


def test_hostile_case_labels_choose_no_path(corpus: Path, tmp_path: Path, capsys: Any) -> None:
    """Campaign case labels with ``/``, ``..`` or ``<script>`` stay inside the report."""
    out_dir = tmp_path / "rep"
    argv = ["report", str(corpus / "campaign/hostile_labels.csv"), "--out", str(out_dir)]
    code, _out, err = _run([*argv, "--no-pdf", "--json", "-"], capsys)
    assert code == 0, err
    for p in tmp_path.rglob("*"):
        rel = p.relative_to(tmp_path).as_posix()
        assert rel == "rep" or rel.startswith("rep/"), rel
        assert "pwned" not in p.name and "script" not in p.name, rel
    assert not Path("/tmp/dockfit_pwned_case").exists()
    html = (out_dir / "report.html").read_text()
    assert "<script>alert" not in html
    assert "&lt;script&gt;alert" in html
    for tex in out_dir.glob("*.tex"):
        text = tex.read_text()
        # a raw backslash from a label would be a LaTeX command
        assert not re.search(r"a/b\\c", text), tex.name


def test_case_labels_that_sanitise_alike(corpus: Path, tmp_path: Path, capsys: Any) -> None:
    """Two runs whose labels differ only in '/' vs ':' keep one figure file each."""
    out_dir = tmp_path / "rep"
    argv = ["report", str(corpus / "campaign/manifest_labels_collide.toml"), "--out", str(out_dir)]
    code, _out, err = _run([*argv, "--no-pdf", "--json", "-"], capsys)
    assert code == 0, err
    run_figs = sorted(p.name for p in (out_dir / "figures").glob("run_*"))
    assert len(run_figs) == 4, run_figs  # a pose and a force figure for each of the 2 runs


@pytest.mark.parametrize(
    "variant",
    [
        pytest.param(v)
        for v in ("json_is_the_run", "csv_is_the_params", "page_is_the_run", "report_over_input")
    ],
)
def test_outputs_never_overwrite_inputs(
    variant: str, corpus: Path, tmp_path: Path, capsys: Any
) -> None:
    """A typo that names an input as the output is refused (exit 6); the input survives."""
    if variant == "json_is_the_run":
        inp = tmp_path / "run.mcap"
        inp.write_bytes((corpus / "good.mcap").read_bytes())
        argv = ["analyze", str(inp), "--json", str(inp)]
    elif variant == "csv_is_the_params":
        inp = tmp_path / "p.toml"
        inp.write_bytes((corpus / "params/good.toml").read_bytes())
        argv = ["sweep", "--params", str(inp), "--u0", "0.03", "--vary", "m_c=10:20:2"]
        argv += ["--csv", str(inp), "--json", "-"]
    elif variant == "report_over_input":  # the campaign sits in --out as campaign.csv
        inp = tmp_path / "campaign.csv"
        inp.write_bytes((corpus / "campaign/small.csv").read_bytes())
        argv = ["report", str(inp), "--out", str(tmp_path), "--no-pdf", "--json", "-"]
    else:  # an MCAP named .html analysed with --out its own folder
        inp = tmp_path / "run.html"
        inp.write_bytes((corpus / "good.mcap").read_bytes())
        argv = ["analyze", str(inp), "--out", str(tmp_path), "--json", "-"]
    before = inp.read_bytes()
    code, _out, err = _run(argv, capsys)
    assert inp.read_bytes() == before, "the input was overwritten"
    assert code == 6, err


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_json_to_a_pipe_or_symlink(kind: str, corpus: Path, tmp_path: Path, capsys: Any) -> None:
    """``--json PATH`` where PATH is a FIFO (like /dev/stdout) or a symlink writes through it."""
    import os
    import stat

    target = tmp_path / "out.json"
    real = tmp_path / "real.json"
    fd = None
    if kind == "fifo":
        os.mkfifo(target)
        fd = os.open(target, os.O_RDONLY | os.O_NONBLOCK)  # a reader, so a writer can open
    else:
        real.write_text("{}\n")
        target.symlink_to(real)
    try:
        argv = ["design", "--params", str(corpus / "params/good.toml"), "--u0", "0.03"]
        code, _out, err = _run([*argv, "--json", str(target), "-q"], capsys)
        assert code == 0, err
        mode = target.lstat().st_mode
        if kind == "fifo":
            assert stat.S_ISFIFO(mode), "the FIFO was replaced by a regular file"
            assert fd is not None
            assert "k_c" in json.loads(os.read(fd, 1 << 20))
        else:
            assert stat.S_ISLNK(mode), "the symlink was replaced by a regular file"
            assert "k_c" in json.loads(real.read_text())
    finally:
        if fd is not None:
            os.close(fd)


def test_corpus_inputs_never_modified(corpus: Path) -> None:
    """After every case ran, each corpus file still has its checksum (and no file was added)."""
    sums = _STATE["sums"]
    assert checksums(corpus) == sums
