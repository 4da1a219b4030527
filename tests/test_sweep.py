"""Sweeps: grid expansion, agreement with single runs, workers, and the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.cli import run_cli

from dockfit.cli import main
from dockfit.errors import ParameterError, UsageError
from dockfit.params import Params
from dockfit.pipeline.sweep import parse_vary
from dockfit.sim import simulate, sweep
from dockfit.sim.grid import expand_grid

BASE = Params(m_c=23.0, m_t=15.1, m_pt=0.003, d_dc=0.0103, t_d=1.5)


def test_grid_expansion_order() -> None:
    names, pts = expand_grid({"k_c": [1.0, 2.0], "u0": [3.0, 4.0, 5.0]})
    assert names == ["k_c", "u0"] and len(pts) == 6
    assert pts[0] == {"k_c": 1.0, "u0": 3.0} and pts[1] == {"k_c": 1.0, "u0": 4.0}
    with pytest.raises(ParameterError, match="cannot vary"):
        expand_grid({"kc": [1.0]})


def test_rows_equal_single_simulations() -> None:
    grid = {"k_c": np.array([130.0, 265.0, 400.0]), "u0": np.array([0.015, 0.04])}
    df = sweep(BASE, grid)
    assert len(df) == 6
    for row in df.itertuples():
        r = simulate(BASE.merged({"k_c": row.k_c}), row.u0, dense=False)
        assert row.t_imp == pytest.approx(r.t_imp, rel=1e-12)
        assert row.u_rel_f == pytest.approx(r.u_rel_f, rel=1e-12)
        assert row.t_tot == pytest.approx(r.t_tot, rel=1e-12)
        assert row.peak_force == pytest.approx(r.peak_force, rel=1e-12)
        assert row.docked == r.docked
    for c in ("t_imp", "u_rel_f", "restitution", "peak_force", "t_tot", "docked"):
        assert c in df.columns


def test_point_list_and_passive_mode() -> None:
    pts = [{"k_cp": 130.0, "p": 0.002, "u0": 0.02}, {"k_cp": 220.0, "p": 0.0, "u0": 0.03}]
    df = sweep(BASE, pts, mode="passive")
    r = simulate(BASE.merged({"k_cp": 220.0, "p": 0.0}), 0.03, mode="passive", dense=False)
    assert df.loc[1, "t_imp"] == pytest.approx(r.t_imp, rel=1e-12)
    r0 = simulate(BASE.merged({"k_cp": 130.0, "p": 0.002}), 0.02, mode="passive", dense=False)
    assert df.loc[0, "t_imp"] == pytest.approx(r0.t_imp, rel=1e-12)


def test_batched_path_and_single_runs_agree_with_chatter_points() -> None:
    """Heavy tips and soft, lightly damped contacts chatter: those points take the single path."""
    grid = {"m_pt": [0.003, 0.3, 3.0], "b_i_frac": [0.01, 0.1], "u0": [0.015, 0.04]}
    base = BASE.merged({"k_c": 200.0, "k_i": 1e4})
    df = sweep(base, grid)
    assert (df["n_contacts"] > 1).any() and (df["n_contacts"] == 1).any()
    for row in df.itertuples():
        r = simulate(base.merged({"m_pt": row.m_pt, "b_i_frac": row.b_i_frac}), row.u0, dense=False)
        assert row.n_contacts == len(r.contact_intervals)
        assert row.t_imp == pytest.approx(r.t_imp, rel=1e-12)
        assert row.u_rel_f == pytest.approx(r.u_rel_f, rel=1e-10)
        assert row.peak_force == pytest.approx(r.peak_force, rel=1e-9)


def test_workers_give_the_same_table(monkeypatch: pytest.MonkeyPatch) -> None:
    import dockfit.sim.grid as grid_mod

    monkeypatch.setattr(grid_mod, "CHUNK_POINTS", 5)  # three tasks on two processes
    grid = {"k_c": np.linspace(130, 400, 4), "u0": np.linspace(0.015, 0.04, 3)}
    a = sweep(BASE, grid, workers=1)
    b = sweep(BASE, grid, workers=2)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    monkeypatch.setattr(grid_mod, "CHUNK_POINTS", 1024)
    c = sweep(BASE, grid, workers=1)
    pd.testing.assert_frame_equal(a, c, check_exact=True)  # chunking does not matter


def test_missing_u0_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="u0"):
        sweep(BASE, {"k_c": [150.0]})


def test_parse_vary() -> None:
    ax = parse_vary(["k_c=130:400:31", "u0=0.015:0.04:41"])
    assert list(ax) == ["k_c", "u0"] and len(ax["k_c"]) == 31 and ax["u0"][-1] == 0.04
    for bad in ("k_c=1:2", "k_c=a:2:3", "k_c", "k_c=1:2:0"):
        with pytest.raises(UsageError):
            parse_vary([bad])
    with pytest.raises(UsageError):
        parse_vary(["k_c=1:2:3", "k_c=1:2:3"])
    with pytest.raises(ParameterError):
        parse_vary(["spring=1:2:3"])


def test_cli_csv_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "out" / "sweep.csv"
    js = tmp_path / "sweep.json"
    rc = main(["sweep", "--m-c", "23", "--m-t", "15.1", "--m-pt", "0.003", "--d-dc", "0.0103",
               "--t-d", "1.5", "--vary", "k_c=130:400:3", "--vary", "u0=0.015:0.04:2",
               "--csv", str(csv), "--json", str(js)])  # fmt: skip
    assert rc == 0
    df = pd.read_csv(csv)
    assert len(df) == 6 and {"k_c", "u0", "t_imp", "u_rel_f", "t_tot", "docked"} <= set(df.columns)
    rows = json.loads(js.read_text())["rows"]
    assert len(rows) == 6 and rows[0]["k_c"] == 130.0
    assert not [p for p in csv.parent.iterdir() if p.name.startswith(".")]  # no temp files left
    assert "6 points" in capsys.readouterr().out


def test_cli_errors(capsys: pytest.CaptureFixture[str]) -> None:
    for argv, code in (
        (["--vary", "nope=1:2:3"], 3),
        (["--vary", "k_c=1:2"], 2),
        ([], 2),
    ):
        rc, _, err = run_cli(capsys, "sweep", "--m-c", "23", *argv)
        assert rc == code, argv
        assert "Traceback" not in err and err.count("dockfit: error:") == 1, argv


def test_eq13_stiffness_follows_u0_in_a_sweep() -> None:
    """In impedance mode without k_c, eq. 13 makes the model depend on u0 (no stale reuse)."""
    base = BASE.merged({"k_cp": 130.0, "p": 0.002})
    df = sweep(base, {"u0": [0.019, 0.025, 0.038]})
    for row in df.itertuples():
        r = simulate(base, row.u0, dense=False)
        assert row.t_imp == pytest.approx(r.t_imp, rel=1e-12)
    assert df["t_imp"].is_monotonic_increasing  # k_c(eq. 13) falls with u0: 168, 157, 147 N/m


def test_bad_point_gets_an_error_row() -> None:
    df = sweep(BASE.merged({"k_c": 150.0}), [{"u0": 0.02}, {"u0": -0.01}])
    assert df.loc[0, "error"] == "" and "u0" in df.loc[1, "error"]
    assert np.isnan(df.loc[1, "t_imp"])


def test_pretension_and_heavy_tip_grid_equals_single_simulations() -> None:
    """The vectorised path covers the pretension stop and chatter: every row equals simulate()."""
    base = BASE.merged({"p": 0.002, "k_i": 3e4})
    grid = {"k_cp": [130.0, 270.0], "m_pt": [0.003, 0.5, 3.0], "u0": [0.012, 0.03, 0.05]}
    df = sweep(base, grid, mode="passive")
    assert (df["n_contacts"] > 1).any()
    for row in df.itertuples():
        r = simulate(
            base.merged({"k_cp": row.k_cp, "m_pt": row.m_pt}), row.u0, mode="passive", dense=False
        )
        assert row.n_contacts == len(r.contact_intervals)
        assert row.t_imp == pytest.approx(r.t_imp, rel=1e-9)
        assert row.u_rel_f == pytest.approx(r.u_rel_f, rel=1e-9)
        assert row.peak_force == pytest.approx(r.peak_force, rel=1e-9)
        assert row.t_tot == pytest.approx(r.t_tot, rel=1e-9)
        assert row.docked == r.docked
