"""The simulate command line (JSON contract, methods, --record without the twin)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from helpers.cli import cli_json, run_cli
from helpers.params import PAPER_MASS_FLAGS as PAPER
from helpers.paths import SPRING_A


def test_simulate_json_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    d = cli_json(capsys, "simulate", *PAPER, "--k-c", "147", "--u0", "0.038", "--d-dc", "0.0103",
                 "--t-d", "1.5")  # fmt: skip
    for k in ("t_imp", "u_rel_f", "restitution", "peak_force", "t_en", "t_ex", "t_tot", "docked"):
        assert k in d
    assert abs(d["u_rel_f"] * 1e3 - 35.92) < 0.05
    assert d["docked"] is False


def test_simulate_ivp_and_passive_text(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["simulate", "--params", SPRING_A, "--u0", "0.025", "--mode", "passive"]
    ivp = cli_json(capsys, *args, "--method", "ivp")
    ex = cli_json(capsys, *args)
    assert ex["t_imp"] == pytest.approx(ivp["t_imp"], rel=1e-3)
    code, text, _ = run_cli(capsys, *args)
    assert code == 0
    assert "t_imp" in text and "pretension" in text


def test_simulate_errors(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(capsys, "simulate", *PAPER, "--k-c", "147")  # no --u0
    assert code == 3
    assert err.startswith("dockfit: error:") and "--u0" in err and "Traceback" not in err
    assert run_cli(capsys, "simulate", "--m-c", "23", "--u0", "0.02")[0] == 3


def test_record_without_twin_is_feature_unavailable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "dockfit.twin.recording", None)  # import fails
    out = tmp_path / "run.mcap"
    code, _, err = run_cli(capsys, "simulate", *PAPER, "--k-c", "147", "--u0", "0.03",
                           "--record", out)  # fmt: skip
    assert code == 7
    assert "twin" in err
    assert not out.exists()
