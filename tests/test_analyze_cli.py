"""``dockfit analyze`` end to end: JSON on stdout, light imports, HTML page, errors."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.cli import cli_json, dockfit_subprocess, run_cli

from dockfit.cli import main
from dockfit.params import Params
from dockfit.pipeline.analyze import safe_stem
from dockfit.twin.mcap_writer import write_mcap
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin

HEAVY = ("lmfit", "pandas", "matplotlib", "scipy.optimize", "scipy.signal")


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    params = Params(m_c=23, m_t=15.1, m_pt=0.003, k_cp=220, p=0.002, d_dc=0.02, t_d=1.5)
    tw = make_twin(
        params,
        0.025,
        seed=11,
        mocap=MocapConfig(rate_hz=480),
        ft=ForceSensorConfig(rate_hz=1000),
        approach=ApproachConfig(duration_s=12),
    )
    path = write_mcap(tw, root / "case B-2.mcap")
    return path, tw.truth


@pytest.fixture(scope="module")
def evil_run(tmp_path_factory):
    """Topic names and frame ids carrying markup; auto-detection still finds them."""
    root = tmp_path_factory.mktemp("evil")
    params = Params(m_c=21, m_t=16, m_pt=0.003, k_cp=300, d_dc=0.02, t_d=1.5)
    tw = make_twin(
        params,
        0.03,
        seed=12,
        mocap=MocapConfig(rate_hz=480),
        ft=ForceSensorConfig(rate_hz=1000),
        approach=ApproachConfig(duration_s=12),
    )
    tw.chaser.frame_id = '<img src=x onerror="alert(1)">'
    path = write_mcap(
        tw,
        root / "evil.mcap",
        chaser_topic="/chaser<script>alert(1)</script>/pose",
        target_topic="/target<b>bold</b>/pose",
    )
    return path


def _run(*args):
    """``python -m dockfit analyze ARGS``."""
    return dockfit_subprocess("analyze", *args)


def test_json_stdout_is_one_object(run_file):
    path, truth = run_file
    p = _run(path, "--json", "-")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)  # stdout holds nothing but the JSON object
    assert abs(d["u_rel_0"] - truth["u_rel_0"]) < 1e-4
    assert abs(d["t_imp"] - truth["t_imp"]) < 0.02 * truth["t_imp"]
    assert d["docked"] == truth["docked"]
    assert isinstance(d["warnings"], list)
    assert set(d["stderr"]) >= {"xdot_c_0", "t_imp", "t_tot"}


def test_json_path_imports_nothing_heavy(run_file, tmp_path):
    path, _ = run_file
    out = tmp_path / "a.json"
    code = (
        "import sys, json\n"
        "from dockfit.cli import main\n"
        f"rc = main(['analyze', {str(path)!r}, '--json', {str(out)!r}, '-q'])\n"
        "mods = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('lmfit', 'pandas', 'matplotlib') or m.startswith(('scipy.optimize', 'scipy.signal')))\n"
        "print(json.dumps({'rc': rc, 'mods': mods}))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    res = json.loads(p.stdout.strip().splitlines()[-1])
    assert res["rc"] == 0, p.stderr
    assert res["mods"] == [], res["mods"]
    assert json.loads(out.read_text())["t_imp"] > 0


def test_terminal_summary_and_flags_override(run_file, capsys):
    path, truth = run_file
    rc, out, _ = run_cli(capsys, "analyze", path, "--d-dc", "0.04")
    assert rc == 0
    assert "measured" in out and "theory" in out and "eq. 2" in out
    d = cli_json(capsys, "analyze", path, "--d-dc", "0.04")
    assert d["t_en"] == pytest.approx(0.04 / truth["u_rel_0"], rel=0.01)


def test_out_dir_html_page(run_file, tmp_path):
    path, _ = run_file
    out_json = tmp_path / "a.json"
    rc = main(["analyze", str(path), "--out", str(tmp_path / "rep"), "--json", str(out_json), "-q"])
    assert rc == 0
    page = tmp_path / "rep" / "case_B-2.html"  # stem sanitised by our code
    html = page.read_text()
    # Fig. 5 (two panels), Fig. 6 and the force-deflection figure, inline
    assert html.count("data:image/png;base64,") == 4
    assert "Fig. 5" in html and "Fig. 6" in html and "Force against deflection" in html
    assert "DOCKED" in html and "±" in html
    # the contact in s from the recording start beside the header-clock ns
    d = json.loads(out_json.read_text())
    assert d["report_html"] == str(page)
    t0, t1 = ((d[k] - d["recording_start_ns"]) * 1e-9 for k in ("impact_start_ns", "impact_end_ns"))
    assert 0 < t0 < t1
    assert f"{t0:.4f} .. {t1:.4f} s from the recording start" in html
    assert f"{d['impact_start_ns']} .. {d['impact_end_ns']} ns" in html
    assert not re.search(r'src="(https?:)?//', html)  # self-contained
    assert not list((tmp_path / "rep").glob(".*part"))  # atomic, no leftovers


def test_html_escapes_recording_strings(evil_run, tmp_path):
    rc = main(["analyze", str(evil_run), "--out", str(tmp_path), "-q"])
    assert rc == 0
    html = (tmp_path / "evil.html").read_text()
    assert "<script>" not in html and "<b>bold</b>" not in html
    assert "onerror=" not in html.replace("onerror=&#34;", "").replace("onerror=&quot;", "")
    assert "&lt;script&gt;" in html


def test_safe_stem():
    assert safe_stem("/a/b/run 1<x>.mcap") == "run_1_x_"
    assert safe_stem("..hidden.mcap") == "hidden"
    assert safe_stem("/x/.mcap") == "mcap"
    assert "/" not in safe_stem("a/../../etc/passwd.toml")


def test_missing_file_is_one_line_error(tmp_path):
    p = _run(tmp_path / "nope.mcap", "--json", "-")
    assert p.returncode == 4
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dockfit: error:")


def test_no_impact_exit_status(tmp_path):
    """A recording without contact: exit 5 and a 'no impact' message, never a number."""
    params = Params(m_c=23, m_t=15.1, m_pt=0.003, k_cp=200)
    tw = make_twin(
        params,
        0.02,
        seed=3,
        mocap=MocapConfig(rate_hz=240),
        ft=ForceSensorConfig(rate_hz=1000),
        approach=ApproachConfig(duration_s=8),
    )
    w = tw.wrench
    w.force_n[:] = w.force_n[0]
    path = write_mcap(tw, tmp_path / "quiet.mcap")
    p = _run(path, "--json", "-")
    assert p.returncode == 5
    assert p.stdout == ""
    assert "no impact found" in p.stderr


def test_output_dir_not_writable(run_file, tmp_path):
    path, _ = run_file
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = _run(path, "--out", blocker / "sub")
    assert p.returncode == 6
    assert p.stderr.strip().startswith("dockfit: error:")
    assert not Path(blocker / "sub").exists()
