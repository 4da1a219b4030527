"""Identification against twin campaigns with known truth, and the paper's campaign."""

import math
from pathlib import Path

import numpy as np
import pytest

from dockfit import theory as T
from dockfit.campaign import load_campaign
from dockfit.identify import (
    PAPER_DESIGN,
    contact_phase,
    cross_validate,
    identify_campaign,
    make_twin_campaign,
    model_times,
    series_contact_damping,
    stiffness_from_impact_time,
    zeta_from_restitution,
)

PAPER = Path(__file__).resolve().parents[1] / "data" / "paper" / "campaign.csv"
P_TRUE = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0012}
B_TRUE = {130.0: 3.0, 220.0: 6.0, 270.0: 5.0}
D_TRUE = 0.0103


@pytest.mark.parametrize("zeta", [0.0, 1e-4, 0.01, 0.05, 0.2, 0.5, 0.9])
def test_zeta_inverts_restitution(zeta):
    e = T.kelvin_voigt_restitution(zeta)
    assert zeta_from_restitution(e) == pytest.approx(zeta, abs=1e-9)


def test_zeta_edge_cases():
    assert zeta_from_restitution(1.2) == 0.0
    assert math.isnan(zeta_from_restitution(-0.1))
    assert math.isnan(zeta_from_restitution(float("nan")))


@pytest.mark.parametrize("k_c", [80.0, 150.0, 400.0, 2000.0])
@pytest.mark.parametrize("zeta", [0.0, 0.03, 0.3])
@pytest.mark.parametrize("k_i", [math.inf, 1e5])
def test_stiffness_inverts_the_impact_time(k_c, zeta, k_i):
    mu = float(T.two_body_mass(19.2, 17.15))
    k = float(T.series_stiffness(k_c, k_i))
    t = contact_phase(zeta) / (math.sqrt(k / mu) * math.sqrt(1 - zeta**2))
    assert stiffness_from_impact_time(t, mu, zeta, k_i) == pytest.approx(k_c, rel=1e-9)
    if zeta == 0:  # eq. 14 exactly
        assert t == pytest.approx(
            T.impact_time_from_params(k_c, 0.0, k_i, 0.0, 19.2, 17.15), rel=1e-12
        )


def test_contact_phase_matches_the_simulator():
    """Force-zero contact end: the closed-form model agrees with the exact simulator."""
    from dockfit.params import Params
    from dockfit.sim import simulate

    mu = float(T.two_body_mass(23.0, 15.1))
    for k_c, b in ((150.0, 3.0), (300.0, 7.0)):
        r = simulate(
            Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_c=k_c, b_c=b),
            0.025,
            mode="impedance",
            dense=False,
        )
        _, _, t, uf = model_times(
            k_cp=k_c, p=0.0, b=b, u_rel_0=np.array([0.025]), mu=np.array([mu])
        )
        assert r.t_imp == pytest.approx(t[0], rel=3e-3)
        assert r.u_rel_f == pytest.approx(uf[0], rel=1e-3)


def test_series_contact_damping():
    assert float(T.series_damping(2.0, series_contact_damping(1.5, 2.0))) == pytest.approx(1.5)
    assert math.isnan(series_contact_damping(2.5, 2.0))  # b > b_c: eq. 19 cannot explain it
    assert math.isnan(series_contact_damping(2.0, 2.0))


def _coverage(n_seeds, **kw):
    hit = {"p": [], "b": [], "d_dc": []}
    flags = 0
    for seed in range(n_seeds):
        c = make_twin_campaign(p=P_TRUE, b=B_TRUE, d_dc=D_TRUE, seed=seed, **kw)
        r = identify_campaign(c, cv=False)
        for s in r.springs:
            k = s["k_cp_nominal"]
            hit["p"].append(
                s["p_stderr"] is not None and abs(s["p"] - P_TRUE[k]) < 2 * s["p_stderr"]
            )
            hit["b"].append(
                s["b_stderr"] is not None and abs(s["b"] - B_TRUE[k]) < 2 * s["b_stderr"]
            )
        hit["d_dc"].append(abs(r.d_dc - D_TRUE) < 2 * r.d_dc_stderr)
        flags += sum(c["outlier"] for c in r.cases)
    return {k: float(np.mean(v)) for k, v in hit.items()}, flags


def test_recovery_coverage_with_stderrs():
    cov, flags = _coverage(25, with_stderr=True)
    # nominal 95 % (2 sigma); 75 / 25 draws -> allow sampling scatter
    assert cov["p"] >= 0.88 and cov["b"] >= 0.88 and cov["d_dc"] >= 0.85, cov
    assert flags <= 5  # 275 clean cases: false flags are rare


def test_recovery_coverage_scale_from_scatter():
    # no stderr columns: the scale comes from the residual scatter (7 dof): ~90 % expected
    cov, flags = _coverage(25, with_stderr=False)
    assert cov["p"] >= 0.8 and cov["b"] >= 0.8 and cov["d_dc"] >= 0.75, cov
    assert flags <= 6


def test_recovery_from_simulated_campaign():
    """Rows made with the exact simulator (finite k_i, tip mass) instead of the closed form."""
    errs = []
    for seed in range(8):
        c = make_twin_campaign(p=P_TRUE, b=B_TRUE, d_dc=D_TRUE, seed=seed, simulator=True)
        r = identify_campaign(c, cv=False)
        for s in r.springs:
            k = s["k_cp_nominal"]
            errs.append(abs(s["p"] - P_TRUE[k]) / s["p_stderr"])
            errs.append(abs(s["b"] - B_TRUE[k]) / s["b_stderr"])
        errs.append(abs(r.d_dc - D_TRUE) / r.d_dc_stderr)
    errs = np.asarray(errs)
    assert np.mean(errs < 2) >= 0.85 and np.all(errs < 4), errs


@pytest.mark.parametrize(
    ("case", "factor"), [("B-2", 1.2), ("A-1", 0.85), ("C-2", 1.15), ("E", 1.25)]
)
def test_planted_outlier_is_flagged(case, factor):
    for seed in range(5):
        c = make_twin_campaign(p=P_TRUE, b=B_TRUE, d_dc=D_TRUE, seed=seed, outliers={case: factor})
        r = identify_campaign(c, cv=False)
        flagged = [x["case"] for x in r.cases if x["outlier"]]
        assert case in flagged, (seed, flagged)
        # and the fit without it still recovers the truth
        s = next(s for s in r.springs if case in s["cases"])
        assert abs(s["p"] - P_TRUE[s["k_cp_nominal"]]) < 3 * s["p_stderr"]


def test_free_k_cp_recovers_the_spring():
    design = [(f"S-{i}", 23.0, 15.1, 200.0, u) for i, u in enumerate(np.linspace(0.012, 0.045, 8))]
    res = []
    for seed in range(6):
        c = make_twin_campaign(
            p={200.0: 0.0015},
            b={200.0: 4.0},
            d_dc=D_TRUE,
            seed=seed,
            design=design,
            sigma_t_imp=0.003,
        )
        r = identify_campaign(c, cv=False, free_k_cp=True)
        s = r.springs[0]
        assert s["k_cp_stderr"] is not None
        res.append(abs(s["k_cp"] - 200.0) / s["k_cp_stderr"])
    assert np.mean(np.asarray(res) < 2) >= 0.6 and max(res) < 4


def test_cross_validation_never_sees_the_held_out_case():
    c = make_twin_campaign(p=P_TRUE, b=B_TRUE, d_dc=D_TRUE, seed=3)
    cv1 = cross_validate(c, simulate=False)
    t = c.table.copy()
    t.loc[t["case"] == "B-2", ["t_imp", "u_rel_f", "t_tot"]] *= 1.5
    c.table = t
    cv2 = cross_validate(c, simulate=False)
    r1 = next(r for r in cv1["cases"] if r["case"] == "B-2")
    r2 = next(r for r in cv2["cases"] if r["case"] == "B-2")
    for k in ("t_imp_identified", "u_rel_f_identified", "t_tot_identified"):
        assert r1[k] == pytest.approx(r2[k], rel=1e-9)
    # but another case's prediction does move (B-2 is in its training set)
    o1 = next(r for r in cv1["cases"] if r["case"] == "B-1")
    o2 = next(r for r in cv2["cases"] if r["case"] == "B-1")
    assert o1["t_imp_identified"] != pytest.approx(o2["t_imp_identified"], rel=1e-6)


def test_identified_model_beats_the_wrong_model_on_a_twin():
    """On a twin, LOO errors of the identified model approach the noise; eq. 20 damping is wrong."""
    c = make_twin_campaign(
        p=P_TRUE, b=B_TRUE, d_dc=D_TRUE, seed=5, sigma_t_imp=0.005, sigma_u_rel_f=0.0002
    )
    r = identify_campaign(c, simulate=False)
    e = r.cv["errors"]
    assert e["u_rel_f"]["identified"]["mean_abs_pct"] < 3.0
    assert e["t_imp"]["identified"]["mean_abs_pct"] < 2.0
    assert e["t_tot"]["identified"]["mean_abs_pct"] < 3.0


def test_paper_campaign_identification():
    r = identify_campaign(load_campaign(PAPER))
    s = r.summary()
    assert {"springs", "cases", "d_dc", "d_dc_stderr", "warnings", "cv"} <= set(s)
    assert [sp["k_cp"] for sp in s["springs"]] == [130.0, 220.0, 270.0]
    assert s["springs"][1]["cases"] == ["B-1", "B-2", "B-3", "D", "E"]
    by = {c["case"]: c for c in s["cases"]}
    # printed k_c of C-2 contradicts eq. 13 for spring C
    assert by["C-2"]["outlier_given_k_c"] and not by["C-1"]["outlier_given_k_c"]
    assert "C-2" in s["springs"][2]["outliers_given_k_c"]
    # eq. 13 from the printed k_c: about 2 mm for spring A, 1 mm for B
    assert s["springs"][0]["p_given_k_c"] == pytest.approx(0.002, abs=2e-4)
    assert s["springs"][1]["p_given_k_c"] == pytest.approx(0.001, abs=2e-4)
    # the measured losses exceed eq. 20's damper: stated plainly, b_i undefined
    assert all(c["b_i"] is None and c["b_i_explained"] is False for c in s["cases"])
    assert any("exceed what the probe damper allows" in w for w in s["warnings"])
    assert by["C-3"]["k_c"] is None  # no t_imp measured
    assert 0.009 < s["d_dc"] < 0.013
    for q in ("t_imp", "u_rel_f", "t_tot"):
        for m in ("theory", "identified"):
            assert math.isfinite(s["cv"]["errors"][q][m]["mean_abs_pct"])
    # our eq. 20 restitution is the paper's Table 1 sim column: same mean error as printed
    assert s["cv"]["errors"]["u_rel_f"]["theory"]["mean_abs_pct"] == pytest.approx(12.5, abs=0.05)
    txt = r.fit_report()
    assert "spring k_cp = 130" in txt and "d_dc" in txt
    assert "<table" in r._repr_html_()


def test_paper_design_is_the_campaign():
    c = load_campaign(PAPER)
    assert [d[0] for d in PAPER_DESIGN] == c.cases
    np.testing.assert_allclose([d[4] for d in PAPER_DESIGN], c.table["u_rel_0"])


def test_campaign_of_twin_recordings(tmp_path):
    """Six twin MCAP recordings (B's testbed twin) analysed and identified: p and b recovered."""
    from dockfit.params import Params
    from dockfit.sim.twin import make_twin, write_mcap

    p_true = {130.0: 0.002, 270.0: 0.0012}
    b_true = {130.0: 3.0, 270.0: 5.0}
    design = [
        ("A-1", 130.0, 0.019),
        ("A-2", 130.0, 0.025),
        ("A-3", 130.0, 0.038),
        ("C-1", 270.0, 0.016),
        ("C-2", 270.0, 0.025),
        ("C-3", 270.0, 0.029),
    ]
    mu = float(T.two_body_mass(23.0, 15.1))
    lines = []
    for i, (case, k_cp, u0) in enumerate(design):
        k_c = float(T.equivalent_stiffness_self_consistent(k_cp, p_true[k_cp], u0, mu))
        prm = Params(
            m_c=23.0,
            m_t=15.1,
            m_pt=0.003,
            k_cp=k_cp,
            k_c=k_c,
            b_c=b_true[k_cp],
            d_dc=D_TRUE,
            t_d=1.5,
        )
        write_mcap(make_twin(prm, u0, seed=100 + i, mode="impedance"), tmp_path / f"{case}.mcap")
        lines += ["[[run]]", f'case = "{case}"', f'file = "{case}.mcap"', ""]
    (tmp_path / "campaign.toml").write_text("\n".join(lines))
    r = identify_campaign(load_campaign(tmp_path / "campaign.toml", progress=False))
    for s in r.springs:
        k = s["k_cp_nominal"]
        assert abs(s["p"] - p_true[k]) < 3 * s["p_stderr"], s
        assert abs(s["b"] - b_true[k]) < max(3 * s["b_stderr"], 0.02 * b_true[k]), s
        assert s["outliers"] == []
    assert r.d_dc == pytest.approx(D_TRUE, rel=1e-3)  # analyze's t_tot uses the embedded d_dc
    assert r.cv["errors"]["t_imp"]["identified"]["mean_abs_pct"] < 1.0
