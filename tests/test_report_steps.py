"""The campaign report's steps: model columns, tables, printed comparison, notes, figures, writer.

Each step is checked on its own against what it must compute (the twin campaign's truth,
the paper's printed values), and the split itself: building the tables draws nothing and
touches no file, every figure is a matplotlib Figure, warnings travel through dockfit.warn.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from helpers.paths import PAPER_CAMPAIGN

from dockfit import theory as T
from dockfit.campaign import campaign_from_rows
from dockfit.identification import identify_campaign
from dockfit.pipeline.manifest import load_campaign
from dockfit.report import tables as tb
from dockfit.report.builder import build_report
from dockfit.report.figures import (
    FigureSpec,
    design_map_figure,
    figure_png,
    figure_specs,
    render_figure,
    report_figures,
)
from dockfit.report.notes import report_notes
from dockfit.report.predictions import predict_cases
from dockfit.report.printed import PrintedValues, compare_with_printed, printed_for
from dockfit.twin.campaign import make_twin_campaign
from dockfit.warn import collect


@pytest.fixture(scope="module")
def twin():
    """Spring A (p = 2 mm), three speeds, cavity 10.3 mm; no d_dc column (identified)."""
    camp = make_twin_campaign(
        p={130.0: 0.002},
        b_c={130.0: 2.0},
        d_dc=0.0103,
        seed=3,
        design=[("a", 23, 15.1, 130.0, 0.02), ("b", 23, 15.1, 130.0, 0.03), ("c", 23, 15.1, 130.0, 0.04)],
    )  # fmt: skip
    return camp, identify_campaign(camp, simulate=False)


def test_predictions_follow_the_closed_forms(paper_campaign, paper_identified_unsimulated):
    """Theory columns: cross-validation's eq. 14/20 values; t_tot by eqs. 1, 3, 24 with d_dc."""
    camp, res = paper_campaign, paper_identified_unsimulated
    with collect() as msgs:
        pred = predict_cases(camp, res, simulate=False)
    assert msgs == [] and not pred.simulated and pred.sims == {}
    assert list(pred.cases) == camp.cases
    cv = {r.case: r for r in res.cv.cases}
    for row in camp.table.to_dict("records"):
        p = pred.cases[row["case"]]
        assert math.isnan(p.t_imp_sim) and math.isnan(p.t_tot_sim)
        assert p.d_dc_used == pytest.approx(res.d_dc)  # the paper gives no d_dc
        if cv[row["case"]].t_imp_theory is None:
            assert math.isnan(p.t_tot_theory) and math.isnan(p.t_tot_estimate)
            continue
        want = res.d_dc / row["u_rel_0"] + p.t_imp_theory + res.d_dc / p.u_rel_f_theory
        assert p.t_tot_theory == pytest.approx(want, rel=1e-12)
        assert p.t_tot_estimate == p.t_tot_theory  # no simulation: the theory's


def _impedance_campaign():
    """Measured columns written by the simulator in impedance mode at known k_c and d_dc."""
    from dockfit.params import Params
    from dockfit.sim import simulate

    rows = []
    for case, k_c, u0 in (("a", 168.0, 0.02), ("b", 157.0, 0.03), ("c", 147.0, 0.04)):
        prm = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, k_c=k_c, d_dc=0.0103, t_d=1.5)
        r = simulate(prm, u0, mode="impedance")
        rows.append(
            {"case": case, "m_c": 23.0, "m_t": 15.1, "m_pt": 0.003, "k_cp": 130.0, "k_c": k_c,
             "u_rel_0": u0, "u_rel_f": float(r.u_rel_f), "t_imp": float(r.t_imp),
             "t_tot": float(r.t_tot), "d_dc": 0.0103, "t_d": 1.5}
        )  # fmt: skip
    return campaign_from_rows(rows)


@pytest.fixture(scope="module")
def impedance():
    camp = _impedance_campaign()
    return camp, identify_campaign(camp, simulate=False)


def test_simulated_columns_reproduce_an_impedance_truth(impedance):
    """Cases measured in the paper's own model: Tables 1-3's sim columns give them back, with
    the campaign's k_c, m_pt and d_dc; the eq. 14 theory (rigid contact) stays close."""
    camp, res = impedance
    pred = predict_cases(camp, res, simulate=True)
    assert pred.simulated and list(pred.sims) == camp.cases
    t1 = tb.table1(camp, pred, None).frame
    t2 = tb.table2(camp, pred, None).frame
    t3 = tb.table3(camp, pred, None)
    assert (t1["e (%)"] < 1e-6).all() and (t2["e sim-exp (%)"] < 1e-6).all()
    assert (t3.frame["e (%)"] < 1e-6).all() and "the campaign's d_dc" in t3.caption
    assert (t2["e th-exp (%)"] < 10).all()
    assert all(p.d_dc_used == 0.0103 for p in pred.cases.values())
    dock = tb.docking_table(camp, pred, None).frame
    assert list(dock["docked model"]) == list(dock["docked exp"])
    assert set(dock["agree"]) == {"yes"}


def test_simulation_failure_is_a_warning(impedance, monkeypatch):
    import dockfit.report.predictions as P

    def boom(row, d_dc, m_pt=None):
        raise RuntimeError("solver diverged")

    monkeypatch.setattr(P, "simulate_case", boom)
    camp, res = impedance
    rep = build_report(camp, result=res, figures=False)
    assert [w for w in rep.warnings if "simulation failed" in w] == [
        f"{c}: simulation failed (RuntimeError: solver diverged)" for c in camp.cases
    ]
    assert rep.table("table1").frame["u_rel_f sim (mm/s)"].isna().all()
    assert rep.table("table3").frame["t_tot estimate (s)"].notna().all()  # the theory's


def test_table3_and_docking_agree(twin):
    """Docking's model column is Table 3's estimate; the caption names the identified d_dc."""
    camp, res = twin
    pred = predict_cases(camp, res, simulate=True)
    assert all(math.isfinite(p.t_tot_sim) for p in pred.cases.values())
    t3 = tb.table3(camp, pred, None)
    dock = tb.docking_table(camp, pred, None).frame
    assert list(dock["t_tot model (s)"]) == list(t3.frame["t_tot estimate (s)"])
    assert f"d_dc = {round(res.d_dc * 1e3, 4):g} mm identified" in t3.caption
    t_d = camp.table["t_d"].to_numpy()
    for i, row in dock.iterrows():
        want = "yes" if row["t_tot model (s)"] >= t_d[i] else "no"
        assert row["docked model"] == want
        assert row["agree"] == ("yes" if row["docked exp"] == want else "no")
    assert "docked printed" not in dock


def test_printed_comparison_uses_the_printed_rounding(paper_campaign, paper_identified_unsimulated):
    """Half a unit of the last printed digit is rounding; more is a difference."""
    camp, res = paper_campaign, paper_identified_unsimulated
    pred = predict_cases(camp, res, simulate=False)
    c0, c1 = camp.cases[:2]
    t0, t1 = pred.cases[c0].t_imp_theory, pred.cases[c1].t_imp_theory
    frame = pd.DataFrame({"t_imp_theory": [t0 + 0.004, t1 + 0.006]}, index=[c0, c1])
    diffs = compare_with_printed(pred, PrintedValues(frame))
    assert [(d.case, d.quantity, d.beyond_rounding) for d in diffs] == [
        (c0, "t_imp theory (s)", False),
        (c1, "t_imp theory (s)", True),
    ]
    assert diffs[0].why == "" and "eq. 14" in diffs[1].why
    assert diffs[1].difference_pct == pytest.approx(100 * -0.006 / (t1 + 0.006))
    table = tb.ours_vs_printed_table(diffs).frame
    assert list(table["beyond rounding"]) == ["no", "yes"]
    note = report_notes("x", len(camp.cases), res, diffs)[-1]
    assert note.startswith("1 of 2 printed model values differ")


def test_printed_values_come_from_the_companion_file(paper_campaign, tmp_path):
    camp = paper_campaign
    pv = printed_for(camp)
    assert pv is not None and pv.value("A-1", "u_rel_f_sim") > 0
    assert math.isnan(pv.value("no such case", "u_rel_f_sim"))
    assert math.isnan(pv.value("A-1", "no such column"))
    # a copy of the campaign without its companion file: nothing printed
    (tmp_path / "campaign.csv").write_bytes(PAPER_CAMPAIGN.read_bytes())
    assert printed_for(load_campaign(tmp_path / "campaign.csv")) is None


def test_tables_draw_nothing_and_write_nothing(tmp_path):
    """build_report without figures in a fresh interpreter: no matplotlib, no file written."""
    script = f"""
import os, sys
from dockfit.pipeline.manifest import load_campaign
from dockfit.identification import identify_campaign
from dockfit.report.builder import build_report
from dockfit.report.writer import write_report
camp = load_campaign({str(PAPER_CAMPAIGN)!r})
res = identify_campaign(camp, simulate=False)
build_report(camp, result=res, figures=False)  # imports everything once
writes = []
WRITE = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC
def hook(event, args):
    if event == "open" and (
        any(ch in str(args[1] or "") for ch in "wax+") or (args[2] or 0) & WRITE
    ):
        writes.append(str(args[0]))
    elif event in ("os.rename", "os.replace", "os.remove", "os.mkdir", "os.rmdir",
                   "shutil.rmtree", "os.truncate"):
        writes.append(str(args[0]))
sys.addaudithook(hook)
rep = build_report(camp, result=res, figures=False)
assert rep.tables and not rep.figures
print(len(writes), "matplotlib" in sys.modules)
write_report(rep, "out", pdf=False)  # the hook sees a writer
print(len(writes) > 0)
"""
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert out.stdout.split() == ["0", "False", "True"], out.stdout + out.stderr


def test_every_report_figure_is_a_matplotlib_figure(twin):
    """Each plot function the report calls returns a Figure (no Axes or arrays to adapt)."""
    from matplotlib.figure import Figure

    camp, res = twin
    pred = predict_cases(camp, res, simulate=True)
    specs = list(figure_specs(camp, res, pred))
    assert [s.name for s in specs] == [
        "fig3_mass_effect",
        "fig7_forces",
        "fig7_forces_mpt3",
        "predicted_vs_measured",
        "identified_model",
        "identified_stiffness",
        "design_map",
    ]
    import matplotlib.pyplot as plt

    for s in specs:
        fig = s.draw()
        assert isinstance(fig, Figure), s.name
        plt.close(fig)


def test_a_figure_that_is_not_a_figure_is_left_out_with_a_warning():
    import matplotlib.pyplot as plt

    _, ax = plt.subplots()
    with pytest.raises(TypeError, match="Axes, not a matplotlib Figure"):
        figure_png(ax)
    plt.close(ax.figure)

    def broken():
        raise ValueError("no data")

    def axes_only():
        return plt.subplots()[1]

    good = FigureSpec("ok", "OK", lambda: plt.subplots()[0])
    with collect() as msgs:
        figs = report_figures(
            [FigureSpec("bad", "Bad", broken), good, FigureSpec("ax", "Ax", axes_only)]
        )
    assert [f.name for f in figs] == ["ok"] and figs[0].png[:8] == b"\x89PNG\r\n\x1a\n"
    assert msgs == [
        "figure 'bad' could not be drawn (ValueError: no data)",
        "figure 'ax' could not be drawn (TypeError: a plot function returned Axes, not a matplotlib Figure)",
    ]
    plt.close("all")
    with collect() as msgs:
        assert render_figure(FigureSpec("bad", "Bad", broken)) is None
    assert len(msgs) == 1


def test_figure_warnings_keep_the_figures_order(twin, monkeypatch):
    """A failed figure warns before the design map that comes after it says it is skipped."""
    import dockfit.plotting.campaign as PC

    def boom(**kw):
        raise RuntimeError("no masses")

    monkeypatch.setattr(PC, "plot_mass_effect", boom)
    camp, res = twin
    t = camp.table.copy()
    t["t_d"] = float("nan")
    camp2 = campaign_from_rows(t.to_dict("records"))
    rep = build_report(camp2, result=res, simulate=False)
    figw = [w for w in rep.warnings if "figure" in w or "design map" in w]
    assert figw == [
        "figure 'fig3_mass_effect' could not be drawn (RuntimeError: no masses)",
        "design map skipped: it needs t_d (the campaign has no t_d column)",
    ]
    assert "fig3_mass_effect" not in [f.name for f in rep.figures]
    assert rep.summary["figures"] == [f.name for f in rep.figures]


def test_design_map_uses_the_campaign_d_dc_when_given(twin):
    camp, res = twin
    t = camp.table.copy()
    t["d_dc"] = 0.011
    spec = design_map_figure(t, res)
    assert spec is not None and "with the campaign's d_dc, d_dc = 11 mm" in spec.caption
    assert design_map_figure(camp.table, res) is not None  # identified d_dc


def test_report_summary_and_to_dict(twin, tmp_path):
    """summary.json is Report.to_dict(); the summary lists the tables and figures in order."""
    from dockfit.report.writer import write_report

    camp, res = twin
    rep = build_report(camp, result=res, simulate=False)
    assert rep.summary["tables"] == [t.name for t in rep.tables]
    assert rep.summary["figures"] == [f.name for f in rep.figures]
    assert rep.summary["d_dc"] == res.d_dc
    assert [s["k_cp"] for s in rep.summary["springs"]] == [130.0]
    write_report(rep, tmp_path / "r", pdf=False)
    on_disk = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(rep.to_dict()))
    frames = rep.to_pandas()
    assert list(frames) == rep.summary["tables"]
    frames["table1"].iloc[0, 1] = -1.0  # a copy: the report is unchanged
    assert rep.table("table1").frame.iloc[0, 1] != -1.0
    html = rep._repr_html_()
    assert "dockfit campaign report" in html and "table1" in html
    assert "<table" in rep.table("campaign")._repr_html_()
    assert build_report(camp, result=res, simulate=False, figures=False).summary.keys() == (
        rep.summary.keys() - {"figures"}
    )


def test_writer_swaps_with_its_exchange(twin, tmp_path, monkeypatch):
    """Over a previous report the writer swaps folders through writer._exchange (the step the
    kill tests of tests/test_atomic.py count)."""
    import dockfit.report.writer as W

    camp, res = twin
    rep = build_report(camp, result=res, simulate=False, figures=False)
    out = tmp_path / "r"
    W.write_report(rep, out, pdf=False)
    calls = []
    real = W._exchange

    def spy(a, b):
        calls.append((Path(a).parent, Path(b)))
        return real(a, b)

    monkeypatch.setattr(W, "_exchange", spy)
    files = W.write_report(rep, out, pdf=False)
    assert len(calls) == 1 and calls[0][1] == out and calls[0][0] == tmp_path
    assert {f.name for f in files} >= {"table1.csv", "summary.json", "report.html"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_eq13_k_c_in_the_campaign_table(paper_campaign):
    """The campaign table keeps the paper's k_c; spring A's follows eq. 13 with 2 mm."""
    camp = paper_campaign
    t = tb.campaign_table(camp).frame.set_index("case")
    mu = T.two_body_mass(23.0, 15.1)
    k = T.equivalent_stiffness_self_consistent(
        130.0, 0.002, t.loc["A-1", "u_rel_0 (mm/s)"] / 1e3, mu
    )
    assert abs(t.loc["A-1", "k_c (N/m)"] - k) < 1.0
    assert "d_dc (mm)" not in t  # a column nobody gave is left out
