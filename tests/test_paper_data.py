"""The paper's campaign as transcribed: consistency with the printed tables, and the report."""

import csv
import math

import numpy as np
import pandas as pd
import pytest
from helpers.paths import PAPER_CAMPAIGN, PAPER_DIR, PAPER_PRINTED
from helpers.paths import PAPER_REPORT as REPORT

from dockfit import theory as T


@pytest.fixture(scope="module")
def printed():
    return pd.read_csv(PAPER_PRINTED).set_index("case")


def test_printed_table1_errors_follow_from_printed_columns(paper_campaign, printed):
    exp = paper_campaign.table.set_index("case")["u_rel_f"]
    e = 100 * (printed["u_rel_f_sim"] - exp).abs() / exp
    np.testing.assert_allclose(e, printed["e_u_rel_f_pct"], atol=0.06)


def test_printed_means_are_the_papers(printed):
    assert printed["e_u_rel_f_pct"].mean() == pytest.approx(12.5, abs=0.05)
    assert printed["e_t_imp_theory_pct"].mean() == pytest.approx(8.7, abs=0.05)
    assert printed["e_t_tot_pct"].mean() == pytest.approx(10.3, abs=0.05)


def test_table1_sim_is_the_eq20_restitution(paper_campaign, printed):
    for row in paper_campaign.table.to_dict("records"):
        zeta = math.sqrt(row["m_pt"] / T.two_body_mass(row["m_c"], row["m_t"]))
        uf = T.kelvin_voigt_restitution(zeta) * row["u_rel_0"]
        assert abs(uf - printed.loc[row["case"], "u_rel_f_sim"]) < 0.05e-3


def test_spring_a_k_c_follows_eq13_with_2mm(paper_campaign):
    for row in paper_campaign.table[paper_campaign.table["k_cp"] == 130].to_dict("records"):
        mu = T.two_body_mass(row["m_c"], row["m_t"])
        k = T.equivalent_stiffness_self_consistent(130.0, 0.002, row["u_rel_0"], mu)
        assert abs(k - row["k_c"]) < 1.0


def test_documented_inconsistencies_hold(paper_campaign, printed):
    t = paper_campaign.table.set_index("case")
    assert math.isnan(t.loc["C-3", "t_imp"]) and math.isnan(printed.loc["C-3", "t_imp_theory"])
    mu = T.two_body_mass(23.0, 15.1)
    eq14 = {
        c: T.impact_time_from_params(t.loc[c, "k_c"], 0.0, np.inf, 0.0, 23.0, 15.1)
        for c in ("B-1", "C-1", "C-2")
    }
    assert eq14["B-1"] == pytest.approx(0.579, abs=1e-3)
    assert eq14["C-1"] == pytest.approx(0.518, abs=1e-3) and eq14["C-2"] == pytest.approx(
        0.476, abs=1e-3
    )
    assert (
        t.loc["C-2", "k_c"] > t.loc["C-1", "k_c"]
        and t.loc["C-2", "u_rel_0"] > t.loc["C-1", "u_rel_0"]
    )
    assert T.pretension_from_stiffness(398.0, 270.0, 0.025, mu) == pytest.approx(0.00282, abs=2e-5)
    # Table 3's estimates imply d_dc ~ 10.3-10.5 mm with the printed sim columns
    d = (printed["t_tot_estimate"] - printed["t_imp_sim"]) / (
        1 / t["u_rel_0"] + 1 / printed["u_rel_f_sim"]
    )
    assert d.dropna().between(0.0102, 0.0106).all()
    # C-2 classified differently by experiment and estimate (eq. 2, t_d = 1.5 s)
    assert t.loc["C-2", "t_tot"] >= 1.5 > printed.loc["C-2", "t_tot_estimate"]
    readme = (PAPER_DIR / "README.md").read_text()
    for needle in ("C-3", "C-2", "10.3", "Fig. 5", "k_cp where it says k_c", "one cavity length"):
        assert needle in readme, needle


def _rows(p):
    with p.open() as fh:
        return list(csv.reader(fh))


def test_committed_paper_report_is_reproduced(paper_report_dir):
    """`dockfit report data/paper/campaign.csv` writes the committed tables again."""
    committed = sorted(p.name for p in REPORT.glob("*.csv"))
    assert "table1.csv" in committed and "cv_errors.csv" in committed
    assert committed == sorted(p.name for p in paper_report_dir.glob("*.csv"))
    for name in committed:
        a, b = _rows(REPORT / name), _rows(paper_report_dir / name)
        assert a[0] == b[0] and len(a) == len(b), name
        for ra, rb in zip(a[1:], b[1:], strict=False):
            for x, y in zip(ra, rb, strict=True):
                try:
                    fx, fy = float(x), float(y)
                except ValueError:
                    assert x == y, (name, x, y)
                    continue
                assert fx == pytest.approx(fy, rel=1e-4, abs=1e-9) or (
                    math.isnan(fx) and math.isnan(fy)
                ), name
    for f in ("report.html", "report.pdf"):
        assert (REPORT / f).is_file()


def test_committed_report_has_the_round_trip_and_p_eq13():
    """The paper's report: measured, re-simulated, z per case; p_eq13 gives Table 1's k_c."""
    with (REPORT / "round_trip.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == list(pd.read_csv(PAPER_CAMPAIGN)["case"])
    assert {"t_imp exp (s)", "t_imp sim (s)", "z t_imp (1)", "u_rel_f exp (mm/s)"} <= set(rows[0])
    zs = [abs(float(r["z u_rel_f (1)"])) for r in rows]
    assert max(zs) < 3
    with (REPORT / "identified_cases.csv").open() as fh:
        cases = {r["case"]: r for r in csv.DictReader(fh)}
    for c, k_c in (("A-1", 168.0), ("A-2", 157.0), ("A-3", 147.0)):
        assert abs(float(cases[c]["k_c eq. 13 at p_eq13 (N/m)"]) - k_c) < 1.0
        assert float(cases[c]["k_c campaign (N/m)"]) == k_c
    with (REPORT / "identified_springs.csv").open() as fh:
        springs = list(csv.DictReader(fh))
    assert [float(s["k_cp (N/m)"]) for s in springs] == [130.0, 220.0, 270.0]
    a = springs[0]
    assert a["p status"] == "identified" and float(a["p (mm)"]) < float(a["p_eq13 (mm)"])
