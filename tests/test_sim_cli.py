"""The simulate command line (JSON contract, methods, --record without the twin)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from dockfit.cli import main

PAPER = ["--m-c", "23", "--m-t", "15.1", "--m-pt", "0.003"]


def test_simulate_json_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["simulate", *PAPER, "--k-c", "147", "--u0", "0.038", "--d-dc", "0.0103",
               "--t-d", "1.5", "--json", "-"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    d = json.loads(out)
    for k in ("t_imp", "u_rel_f", "restitution", "peak_force", "t_en", "t_ex", "t_tot", "docked"):
        assert k in d
    assert abs(d["u_rel_f"] * 1e3 - 35.92) < 0.05
    assert d["docked"] is False


def test_simulate_ivp_and_passive_text(capsys: pytest.CaptureFixture[str]) -> None:
    args = [
        "simulate",
        "--params",
        "data/paper/spring_A.toml",
        "--u0",
        "0.025",
        "--mode",
        "passive",
    ]
    assert main([*args, "--method", "ivp", "--json", "-"]) == 0
    ivp = json.loads(capsys.readouterr().out)
    assert main([*args, "--json", "-"]) == 0
    ex = json.loads(capsys.readouterr().out)
    assert ex["t_imp"] == pytest.approx(ivp["t_imp"], rel=1e-3)
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "t_imp" in text and "pretension" in text


def test_simulate_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", *PAPER, "--k-c", "147"]) == 3  # no --u0
    err = capsys.readouterr().err
    assert err.startswith("dockfit: error:") and "--u0" in err and "Traceback" not in err
    assert main(["simulate", "--m-c", "23", "--u0", "0.02"]) == 3


def test_record_without_twin_is_feature_unavailable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "dockfit.twin.recording", None)  # import fails
    out = tmp_path / "run.mcap"
    rc = main(["simulate", *PAPER, "--k-c", "147", "--u0", "0.03", "--record", str(out)])
    assert rc == 7
    assert "twin" in capsys.readouterr().err
    assert not out.exists()
