"""Identification against twin campaigns with known truth, and the paper's campaign."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from helpers.cli import cli_json, run_cli
from helpers.params import PAPER_MASS_FLAGS
from helpers.paths import PAPER_CAMPAIGN

from dockfit import theory as T
from dockfit.campaign import campaign_from_rows
from dockfit.identification import cross_validate, identify_campaign
from dockfit.pipeline.manifest import load_campaign
from dockfit.twin.campaign import PAPER_DESIGN, make_twin_campaign

P_TRUE = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0012}
B_TRUE = {130.0: 3.0, 220.0: 6.0, 270.0: 5.0}
D_TRUE = 0.0103


@pytest.fixture(scope="module")
def paper_identified():
    """``identify_campaign(paper, cv=False)``: the fit alone (read-only)."""
    return identify_campaign(load_campaign(PAPER_CAMPAIGN), cv=False)


@pytest.fixture(scope="module")
def paper_identify_json(tmp_path_factory):
    """The file ``dockfit identify data/paper/campaign.csv --json FILE`` writes (read-only)."""
    import contextlib
    import io

    from dockfit.cli import main

    out = tmp_path_factory.mktemp("paper_identify") / "identified.json"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["identify", str(PAPER_CAMPAIGN), "--json", str(out)]) == 0
    return out


def _covered(est, truth, k=2.0):
    """Truth within k sigma, or (one-sided bound) within the bound."""
    if est.status == "identified":
        return abs(est.value - truth) < k * est.stderr
    if est.status == "bound":
        return truth <= est.bound if est.bound_side == "upper" else truth >= est.bound
    return False


def _coverage(n_seeds, **kw):
    hit = {"p": [], "b_c": [], "d_dc": []}
    flags = 0
    for seed in range(n_seeds):
        c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=seed, **kw)
        r = identify_campaign(c, cv=False)
        for s in r.springs:
            k = s.k_cp_nominal
            hit["p"].append(_covered(s.p, P_TRUE[k]))
            hit["b_c"].append(_covered(s.b_c, B_TRUE[k]))
        hit["d_dc"].append(abs(r.d_dc - D_TRUE) < 2 * r.d_dc_stderr)
        flags += sum(c.outlier for c in r.cases)
    return {k: float(np.mean(v)) for k, v in hit.items()}, flags


def test_recovery_coverage_with_stderrs():
    """Simulator twins (passive, pretensioned): nominal 95 % within 2 sigma."""
    cov, flags = _coverage(12, with_stderr=True)
    assert cov["p"] >= 0.85 and cov["b_c"] >= 0.85 and cov["d_dc"] >= 0.8, cov
    assert flags <= 3  # 132 clean cases


def test_recovery_coverage_scale_from_scatter():
    # no stderr columns: the scale from the residual scatter (Student-t: ~90 % expected)
    cov, flags = _coverage(12, with_stderr=False)
    assert cov["p"] >= 0.75 and cov["b_c"] >= 0.75 and cov["d_dc"] >= 0.7, cov
    assert flags <= 4


def test_identified_p_is_the_simulators_p_not_eq13():
    """The issue's bug: 2 mm and 1 mm springs came back as 4.3 and 2.07 mm."""
    design = [
        (f"{n}-{j}", 23.0, 15.1, k, u)
        for n, k in (("A", 130.0), ("B", 220.0), ("C", 270.0))
        for j, u in enumerate((0.015, 0.025, 0.040))
    ]
    p = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0}
    b = {130.0: 1.25, 220.0: 1.6, 270.0: 1.8}
    c = make_twin_campaign(p=p, b_c=b, d_dc=D_TRUE, design=design, sigma_t_imp=0.002,
                           sigma_u_rel_f=1e-4, seed=4)  # fmt: skip
    r = identify_campaign(c, cv=False)
    a, bb, cc = r.springs
    assert a.p.value == pytest.approx(0.002, abs=3 * a.p.stderr) and a.p.stderr < 1e-4
    assert bb.p.value == pytest.approx(0.001, abs=3 * bb.p.stderr)
    # eq. 13's describing-function value is about twice the physical one
    assert 1.6 < a.p_eq13 / a.p.value < 2.4 and a.p_eq13_source == "t_imp"
    # the spring without pretension: a one-sided bound, never 0 +- small
    assert cc.p.status in ("bound", "identified")
    if cc.p.status == "bound":
        assert cc.p.stderr is None and cc.p.bound > 0 and cc.p.bound_side == "upper"
    # the round trip reproduces the measurements
    assert r.round_trip["t_imp"].n_within_2_sigma >= 8
    assert r.round_trip["u_rel_f"].n_within_2_sigma >= 8


@pytest.mark.parametrize(("case", "factor"), [("B-2", 1.2), ("A-1", 0.85), ("E", 1.25)])
def test_planted_outlier_is_flagged(case, factor):
    for seed in range(3):
        c = make_twin_campaign(
            p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=seed, outliers={case: factor}
        )
        r = identify_campaign(c, cv=False)
        flagged = [x.case for x in r.cases if x.outlier]
        assert case in flagged, (seed, flagged)
        s = next(s for s in r.springs if case in s.cases)
        assert case in s.outliers
        assert abs(s.p.value - P_TRUE[s.k_cp_nominal]) < 3 * s.p.stderr


def test_free_k_cp_recovers_the_spring():
    design = [(f"S-{i}", 23.0, 15.1, 200.0, u) for i, u in enumerate(np.linspace(0.012, 0.045, 8))]
    res = []
    for seed in range(4):
        c = make_twin_campaign(
            p={200.0: 0.0015}, b_c={200.0: 2.0}, d_dc=D_TRUE, seed=seed, design=design,
            sigma_t_imp=0.003,
        )  # fmt: skip
        r = identify_campaign(c, cv=False, free_k_cp=True)
        s = r.springs[0]
        assert s.k_cp.status == "identified" and "k_cp" in s.covariance_names
        res.append(abs(s.k_cp.value - 200.0) / s.k_cp.stderr)
    assert np.mean(np.asarray(res) < 2) >= 0.5 and max(res) < 4


def test_free_k_cp_needs_two_speeds():
    design = [("S-1", 23.0, 15.1, 200.0, 0.02), ("S-2", 23.0, 15.1, 200.0, 0.02)]
    c = make_twin_campaign(p={200.0: 0.001}, b_c={200.0: 2.0}, d_dc=D_TRUE, design=design)
    r = identify_campaign(c, cv=False, free_k_cp=True)
    assert r.springs[0].k_cp.status == "given"
    assert any("two or more speeds" in w for w in r.warnings)


def test_cross_validation_never_sees_the_held_out_case():
    c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=3)
    r1 = identify_campaign(c)
    t = c.table.copy()
    t.loc[t["case"] == "B-2", ["t_imp", "u_rel_f", "t_tot"]] *= 1.5
    c2 = campaign_from_rows(t.to_dict("records"))
    r2 = identify_campaign(c2)
    a = {x.case: x for x in r1.cv.cases}
    b = {x.case: x for x in r2.cv.cases}
    # the held-out case reaches its fold only through the point where the simulator's defect
    # was evaluated (second order): a 50 % change of its data moves its prediction by < 2e-5
    for k in ("t_imp_identified", "u_rel_f_identified", "t_tot_identified"):
        assert getattr(a["B-2"], k) == pytest.approx(getattr(b["B-2"], k), rel=2e-5)
    # while B-2 is in the training set of its spring's other cases, whose predictions move
    # a hundred times more
    moved = abs(a["B-1"].t_imp_identified - b["B-1"].t_imp_identified)
    assert moved > 100 * abs(a["B-2"].t_imp_identified - b["B-2"].t_imp_identified)
    assert moved > 1e-4 * a["B-1"].t_imp_identified
    # and the full identification does see it
    assert r1.spring(220.0).p.value != pytest.approx(r2.spring(220.0).p.value, rel=1e-3)


def test_standalone_cross_validation():
    c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=2, design=PAPER_DESIGN[:6])
    cv = cross_validate(c, simulate=False)
    assert [x.case for x in cv.cases] == c.cases
    assert cv.error("t_imp", "identified") < 5.0


def test_identified_model_beats_the_paper_model_on_a_twin():
    c = make_twin_campaign(
        p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=5, sigma_t_imp=0.005, sigma_u_rel_f=0.0002
    )
    r = identify_campaign(c)
    assert r.cv.error("u_rel_f", "identified") < 2.0
    assert r.cv.error("t_imp", "identified") < 1.5
    assert r.cv.error("t_tot", "identified") < 3.0


def test_not_identifiable_and_bounds_are_said():
    rows = [
        dict(case="a", m_c=23, m_t=15.1, m_pt=0.003, k_cp=130, u_rel_0=0.02, u_rel_f=0.018),
        dict(case="b", m_c=23, m_t=15.1, m_pt=0.003, k_cp=130, u_rel_0=0.03, u_rel_f=0.027),
        dict(case="c", m_c=23, m_t=15.1, m_pt=0.003, k_cp=220, u_rel_0=0.02, t_imp=0.6),
    ]
    r = identify_campaign(campaign_from_rows(rows), cv=False)
    a, b = r.springs
    assert a.p.status == "not identifiable" and a.p.value is None and a.p.stderr is None
    assert b.b_c.status == "not identifiable" and b.b_c.stderr is None
    assert "eq. 20" in b.b_c.note
    assert r.d_dc is None and r.d_dc_status == "not identifiable"
    assert any("d_dc is not identifiable" in w for w in r.warnings)
    d = r.to_dict()
    for s in d["springs"]:
        assert "p" not in s["covariance"]["names"] or s["p_status"] == "identified"
        assert "d_dc" not in s["covariance"]["names"]
    # one case of spring k_cp = 220 and no stderr: its p has no standard error, never a small one
    assert b.p.stderr is None


def test_json_contract_for_montecarlo():
    """Per spring: NAME, NAME_stderr, NAME_status, NAME_bound and the joint covariance."""
    c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=0)
    d = json.loads(json.dumps(identify_campaign(c, cv=False).to_dict(), allow_nan=False))
    assert {"springs", "cases", "d_dc", "d_dc_stderr", "warnings"} <= set(d)
    for s in d["springs"]:
        for name in ("p", "b_c"):
            assert {name, f"{name}_stderr", f"{name}_status", f"{name}_bound"} <= set(s)
            assert s[f"{name}_status"] in ("identified", "bound", "not identifiable")
        assert {"k_cp", "cases", "p_eq13", "p_eq13_stderr", "p_eq13_source"} <= set(s)
        cov = np.asarray(s["covariance"]["matrix"])
        names = s["covariance"]["names"]
        assert names == ["p", "b_c", "d_dc"] and cov.shape == (3, 3)
        np.testing.assert_allclose(cov, cov.T)
        assert np.all(np.linalg.eigvalsh(cov) > 0)
        assert math.sqrt(cov[0, 0]) == pytest.approx(s["p_stderr"])
        assert math.sqrt(cov[1, 1]) == pytest.approx(s["b_c_stderr"])
        assert math.sqrt(cov[2, 2]) == pytest.approx(d["d_dc_stderr"])
    for x in d["cases"]:
        assert {"case", "k_c", "zeta", "outlier", "t_imp_sim", "z_t_imp"} <= set(x)


def test_typed_results_and_frames():
    c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=1)
    r = identify_campaign(c)
    f = SimpleNamespace(**{k: r.to_pandas(k) for k in ("springs", "cases", "cross_validation")})
    assert list(f.springs.index) == [130.0, 220.0, 270.0] and f.springs.index.name == "k_cp_nominal"
    assert list(f.cases.index) == c.cases and f.cases.index.name == "case"
    assert f.cross_validation is not None and list(f.cross_validation.index) == c.cases
    for s in r.springs:  # round trip against the typed fields, SI
        row = f.springs.loc[s.k_cp_nominal]
        assert row["p"] == s.p.value and row["b_c"] == s.b_c.value
        assert row["p_status"] == s.p.status
    for x in r.cases:
        assert f.cases.loc[x.case, "t_imp_sim"] == pytest.approx(x.t_imp_sim)
    assert f.springs.attrs["units"]["p"] == "m" and f.cases.attrs["units"]["u_rel_f"] == "m/s"
    assert f.cross_validation.attrs["units"]["t_imp_identified"] == "s"
    txt = r.fit_report()
    assert "[[Spring k_cp = 130 N/m]]" in txt and "C(p, b_c)" in txt and "d_dc" in txt
    assert "<table" in r._repr_html_() and "<table" in r.springs[0]._repr_html_()


def test_paper_campaign_identification(paper_identified_full):
    r = paper_identified_full
    s = r.to_dict()
    assert [sp["k_cp"] for sp in s["springs"]] == [130.0, 220.0, 270.0]
    assert s["springs"][1]["cases"] == ["B-1", "B-2", "B-3", "D", "E"]
    a, b, c = r.springs
    # p and p_eq13 per spring; the paper's p_eq13 comes from its k_c column
    assert all(x.p_eq13_source == "campaign k_c" for x in r.springs)
    assert a.p_eq13 == pytest.approx(0.002, abs=5e-5)
    assert b.p_eq13 == pytest.approx(0.001, abs=1e-4)
    assert a.p.status == "identified" and a.p.value < 0.6 * a.p_eq13
    # B and C: the measured t_imp are longer than any pretension allows: one-sided bounds
    for x in (b, c):
        assert x.p.status == "bound" and x.p.stderr is None and 0 < x.p.bound < 5e-4
    # spring A's p_eq13 reproduces Table 1's k_c (168 / 157 / 147 N/m) within 1 N/m
    for case, k_c in (("A-1", 168.0), ("A-2", 157.0), ("A-3", 147.0)):
        assert abs(r.case(case).k_c_eq13 - k_c) < 1.0
    # the printed k_c of C-2 contradicts eq. 13 for spring C
    assert r.case("C-2").outlier_k_c and not r.case("C-1").outlier_k_c
    assert "C-2" in c.p_eq13_k_c_outliers
    # eq. 19's dampers in series cannot produce the losses; the identified ones can
    assert all(x.b_i_eq19 is None and x.b_i_eq19_explained is False for x in r.cases)
    assert any("eq. 19" in w for w in r.warnings)
    assert r.round_trip["u_rel_f"].n_within_2_sigma == r.round_trip["u_rel_f"].n == 11
    assert r.case("C-3").k_c is None and r.case("C-3").t_imp_sim is not None
    assert 0.009 < r.d_dc < 0.013
    # the losses: the guide's friction fits the paper's restitution (rising with speed) better
    # than a viscous damper, with the same number of parameters
    assert r.loss_model.selected == "friction" and r.loss_model.how == "auto"
    assert r.loss_model.chi2["friction"] < r.loss_model.chi2["viscous"]
    assert all(x.f_cp.status == "identified" and x.b_c.value == 0.0 for x in r.springs)
    # leave-one-out errors: at least as good as the previous (eq. 13) model's 3.3 % / 6.8 %
    assert r.cv.error("t_imp", "identified") <= 3.35
    assert r.cv.error("u_rel_f", "identified") <= 6.8
    assert r.cv.error("t_tot", "identified") <= 5.0
    assert r.cv.error("u_rel_f", "theory") == pytest.approx(12.5, abs=0.05)


def test_identify_does_not_import_lmfit_until_asked():
    """The fits need no lmfit import (about 1 s of start-up) and reading and identifying a
    campaign no pandas (0.5 s); lmfit's result and the DataFrames are built on demand."""
    import subprocess
    import sys

    script = f"""
import sys
from dockfit.pipeline.manifest import load_campaign
from dockfit.identification import identify_campaign
r = identify_campaign(load_campaign({str(PAPER_CAMPAIGN)!r}))
print("lmfit" in sys.modules, "pandas" in sys.modules)
r.lmfit_report()
print("lmfit" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False", "True"], out.stdout + out.stderr


@pytest.mark.parametrize("loss", ["viscous", "friction"])
def test_the_spring_fit_is_lmfits(loss, paper_campaign):
    """The springs' estimates and standard errors are those of lmfit's own result of the final
    fit (Parameters named per spring, bounds as lmfit bounds, a bound parameter held)."""
    import lmfit

    r = identify_campaign(paper_campaign, cv=False, loss=loss)
    assert r.loss_model.selected == loss and r.loss_model.how == "given"
    lkey = {"viscous": "b_c", "friction": "f_cp"}[loss]
    res = r.lmfit_result
    assert isinstance(res, lmfit.minimizer.MinimizerResult)
    for s in r.springs:
        names = s.lmfit_names
        assert set(names) == {"p", lkey, "k_cp"}
        held = s.f_cp if loss == "viscous" else s.b_c  # the other model's loss: 0, given
        assert held.value == 0.0 and held.status == "given" and held.stderr is None
        for key in ("p", lkey):
            par = res.params[names[key]]
            est = getattr(s, key)
            assert par.min == 0.0 and math.isfinite(par.max)
            if est.status == "identified":
                assert par.vary and par.value == pytest.approx(est.value, rel=1e-5)  # solver tol
                # lmfit's normal-theory stderr, widened by the Student-t factor of the scatter's
                # degrees of freedom (the paper campaign gives no standard errors)
                q = "u_rel_f" if key == lkey else "t_imp"
                w = r.noise[q].widening
                assert r.noise[q].source == "scatter" and 1.1 < w < 1.2
                assert par.stderr * w == pytest.approx(est.stderr, rel=1e-3)
            elif est.status == "bound":
                assert not par.vary and par.value == 0.0
        assert not res.params[names["k_cp"]].vary  # k_cp given
    txt = r.lmfit_report()
    assert "[[Variables]]" in txt and r.springs[0].lmfit_names["p"] in txt
    import pickle

    back = pickle.loads(pickle.dumps(r))  # results stay plain data
    assert back.lmfit_result.params[names[lkey]].value == res.params[names[lkey]].value


def test_paper_design_is_the_campaign(paper_campaign):
    c = paper_campaign
    assert [d[0] for d in PAPER_DESIGN] == c.cases
    np.testing.assert_allclose([d[4] for d in PAPER_DESIGN], c.table["u_rel_0"])


def test_eq13_from_t_imp_is_eq14_inverted(paper_identified):
    """p_eq13 from the measured t_imp: eq. 13 fitted to the k_c that eq. 14 inverted gives."""
    r = paper_identified
    a = r.springs[0]
    mu = T.two_body_mass(23.0, 15.1)
    per_case = [T.pretension_from_stiffness(r.case(n).k_c, 130.0, r.case(n).u_rel_0, mu)
                for n in a.cases]  # fmt: skip
    assert min(per_case) - 1e-4 < a.p_eq13_t_imp < max(per_case) + 1e-4


def test_progress_bar_appears_only_after_two_seconds(rich_bars, paper_campaign):
    """identify's bar (rich, on stderr) waits 2 s of work: none while the clock stands still,
    one once 2 s have passed (labelled, removed at the end), none with progress=False. (The
    helper's own delay: tests/test_progress.py.)"""
    import itertools
    import time

    rows = [r for r in paper_campaign.table.to_dict("records") if r["k_cp"] == 130.0]
    spring_a = campaign_from_rows(rows)  # three cases: three cross-validation folds

    def run(step, progress):
        rich_bars.clear()
        ticks = itertools.count(0.0, step)  # each clock reading `step` s after the last
        readings = []
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(time, "monotonic", lambda: readings.append(next(ticks)) or readings[-1])
            identify_campaign(spring_a, simulate=False, progress=progress)
        return readings[0] if readings else None

    assert run(0.0, True) is not None and rich_bars == []
    t0 = run(1.0, True)
    assert [e for e, _ in rich_bars] == ["start", "task", "stop"]
    assert rich_bars[1][1].startswith("identifying")
    assert rich_bars[0][1] - t0 >= 2.0  # not before 2 s of work
    run(1.0, False)
    assert rich_bars == []


def test_one_speed_per_spring():
    """With k_cp known, one speed determines p (the atan relation); the stderr says how well."""
    design = [("A", 23.0, 15.1, 150.0, 0.02), ("B", 23.0, 15.1, 250.0, 0.03),
              ("C", 23.0, 15.1, 350.0, 0.025)]  # fmt: skip
    p = {150.0: 0.002, 250.0: 0.001, 350.0: 0.0015}
    b = {150.0: 2.0, 250.0: 3.0, 350.0: 4.0}
    c = make_twin_campaign(p=p, b_c=b, d_dc=D_TRUE, design=design, seed=2,
                           sigma_t_imp=0.003, sigma_u_rel_f=2e-4)  # fmt: skip
    r = identify_campaign(c, cv=False)
    for s in r.springs:
        assert s.p.status == "identified" and s.p.stderr < 2e-4
        assert abs(s.p.value - p[s.k_cp_nominal]) < 3 * s.p.stderr
        assert s.dof == 0  # two measurements, two parameters
    # without standard errors there is no scatter to learn them from: no small sigma
    t = c.table.drop(columns=["t_imp_stderr", "u_rel_f_stderr", "t_tot_stderr"])
    r = identify_campaign(campaign_from_rows(t.to_dict("records")), cv=False)
    for s in r.springs:
        assert s.p.status == "not identifiable" and s.p.stderr is None and s.p.value is not None
        assert s.covariance_names in ([], ["d_dc"])


def test_a_fit_out_of_budget_says_so(monkeypatch):
    """A fit stopped by lmfit's evaluation budget before converging is a warning, not silence."""
    from dockfit.identification import solver

    c = make_twin_campaign(p={130.0: 0.002, 220.0: 0.001, 270.0: 0.0015},
                           b_c={130.0: 2.0, 220.0: 3.0, 270.0: 4.0}, d_dc=D_TRUE, seed=3)  # fmt: skip
    quiet = identify_campaign(c, cv=False)
    assert not any("budget" in w for w in quiet.warnings)
    monkeypatch.setattr(solver, "_NFEV_PER_PARAMETER", 1)
    r = identify_campaign(c, cv=False)
    assert sum("budget of 1 evaluations" in w for w in r.warnings) == 1, r.warnings


def test_a_parameter_on_its_bound_is_never_identified(paper_campaign):
    """The paper with --free-k-cp: spring B's p ends on 0; it must be a bound, not 0 +- sigma."""
    r = identify_campaign(paper_campaign, cv=False, free_k_cp=True)
    for s in r.springs:
        for e in (s.p, s.b_c, s.f_cp):
            if e.value == 0.0 and e.status != "given":
                assert e.status == "bound" and e.stderr is None and e.bound > 0
    assert r.spring(220.0).p.status == "bound"


def test_the_campaigns_p_is_compared_not_used(paper_identified):
    """The paper states p = 2 mm for spring A: that is eq. 13's describing-function value, 6.7
    standard errors from the physical p the measurements give; identify says so and fits p."""
    r = paper_identified
    msgs = r.warnings
    a = next(s for s in r.springs if s.k_cp_nominal == 130.0)
    assert a.p_campaign == 0.002 and abs(a.p.value - 0.002) > 3 * a.p.stderr
    assert a.to_dict()["p_campaign"] == 0.002
    assert all(s.p_campaign is None for s in r.springs if s.k_cp_nominal != 130.0)
    w = [m for m in msgs if "campaign's p = 2 mm" in m]
    assert len(w) == 1 and "p_eq13 = 2 mm is the one it matches" in w[0]
    # a campaign whose stated p is the physical one: no warning
    c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=3)
    t = c.table
    for k, p in P_TRUE.items():
        t.loc[t["k_cp"] == k, "p"] = p
    r2 = identify_campaign(campaign_from_rows(t.to_dict("records")), cv=False)
    assert not [m for m in r2.warnings if "campaign's p" in m]
    assert {s.k_cp_nominal: s.p_campaign for s in r2.springs} == P_TRUE


def test_identified_p_and_p_eq13_go_back_in_as_parameters(paper_identified):
    """identify -> simulate / design: the spring's p drives the passive simulation (round trip
    to the measurements), its p_eq13 eq. 13 (design reproduces the campaign's k_c column)."""
    from dockfit.impedance import design
    from dockfit.params import Params
    from dockfit.sim import simulate

    r = paper_identified
    a = r.springs[0]
    prm = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, p=a.p.value, p_eq13=a.p_eq13,
                 b_c=a.b_c.value, f_cp=a.f_cp.value)  # fmt: skip
    for name in a.cases:
        c = r.case(name)
        sim = simulate(prm, c.u_rel_0, mode="passive", dense=False)
        assert abs(sim.t_imp - c.t_imp) < 2 * c.t_imp_sigma
        assert abs(sim.u_rel_f - c.u_rel_f) < 2 * c.u_rel_f_sigma
        assert abs(design(prm, u0=c.u_rel_0).k_c - c.k_c_given) < 1.0


def test_simulate_and_design_take_an_identified_spring(paper_identify_json, capsys):
    """--identified FILE --k-cp K: the round trip through the files and the CLI."""
    ident = paper_identify_json  # what `dockfit identify campaign.csv --json FILE` wrote
    doc = json.loads(ident.read_text())
    a = doc["springs"][0]
    cases = {c["case"]: c for c in doc["cases"]}
    masses = PAPER_MASS_FLAGS
    for name in a["cases"]:
        c = cases[name]
        sim = cli_json(capsys, "simulate", *masses, "--identified", ident, "--k-cp", "130",
                       "--u0", repr(c["u_rel_0"]))  # fmt: skip
        assert sim["mode"] == "passive"  # the identified spring is the passive one
        assert sim["params"]["p"] == pytest.approx(a["p"])
        assert sim["params"]["b_c"] == pytest.approx(a["b_c"])
        assert sim["params"]["f_cp"] == pytest.approx(a["f_cp"])
        assert abs(sim["t_imp"] - c["t_imp"]) < 2 * c["t_imp_sigma"]
        assert abs(sim["u_rel_f"] - c["u_rel_f"]) < 2 * c["u_rel_f_sigma"]
        des = cli_json(capsys, "design", *masses, "--identified", ident, "--k-cp", "130",
                       "--u0", repr(c["u_rel_0"]))  # fmt: skip
        assert abs(des["k_c"] - c["k_c_given"]) < 1.0  # p_eq13 through eq. 13: Table 1
    # a flag overrides the file; a spring only bounded says so
    out = cli_json(capsys, "simulate", *masses, "--identified", ident, "--k-cp", "220",
                   "--p", "0.001", "--u0", "0.02")  # fmt: skip
    assert out["params"]["p"] == 0.001 and any("only bounded" in w for w in out["warnings"])
    # no spring chosen, or no such spring: one line, exit 3
    for extra in ([], ["--k-cp", "200"]):
        code, _, err = run_cli(capsys, "simulate", *masses, "--identified", ident, *extra,
                               "--u0", "0.02")  # fmt: skip
        assert code == 3
        assert err.startswith("dockfit: error:") and "--k-cp" in err and err.count("\n") == 1


# ---------------------------------------------------------------------------------------
# the loss model: viscous damper or guide friction
# ---------------------------------------------------------------------------------------

F_TRUE = {130.0: 0.05, 220.0: 0.08, 270.0: 0.03}


def test_friction_twins_are_identified_with_their_friction():
    """Twin campaigns whose probes have guide friction (no damper): auto chooses friction,
    p and f_cp come back within their errors, and re-simulating reproduces the measurements."""
    p_true = {130.0: 0.0008, 220.0: 0.0, 270.0: 0.0015}
    zero = {k: 0.0 for k in p_true}
    z_p, z_f = [], []
    for seed in range(4):
        c = make_twin_campaign(p=p_true, b_c=zero, d_dc=D_TRUE, seed=seed, f_cp=F_TRUE)
        r = identify_campaign(c, cv=False)
        assert r.loss_model.selected == "friction"
        for s in r.springs:
            k = s.k_cp_nominal
            assert s.b_c.value == 0.0 and s.b_c.status == "given"
            assert s.f_cp.status == "identified"
            z_f.append((s.f_cp.value - F_TRUE[k]) / s.f_cp.stderr)
            if s.p.status == "identified":
                assert abs(s.p.value - p_true[k]) < 3 * s.p.stderr  # 10 ms noise on t_imp
                z_p.append((s.p.value - p_true[k]) / s.p.stderr)
            else:
                assert s.p.status == "bound" and p_true[k] <= s.p.bound
        assert r.round_trip["u_rel_f"].n_within_2_sigma >= 10
    assert np.mean(np.abs(z_f) < 2) >= 0.8 and np.mean(np.abs(z_p) < 2) >= 0.8


def test_viscous_twins_keep_the_viscous_model():
    """Twin campaigns of the viscous probe: the friction model does not fit them as well."""
    picks = []
    for seed in range(6):
        c = make_twin_campaign(p=P_TRUE, b_c=B_TRUE, d_dc=D_TRUE, seed=seed)
        r = identify_campaign(c, cv=False)
        picks.append(r.loss_model.selected)
        if r.loss_model.selected == "viscous":
            assert all(s.f_cp.value == 0.0 and s.f_cp.status == "given" for s in r.springs)
    assert picks.count("viscous") == 6, picks


def test_the_loss_model_can_be_chosen(capsys):
    """identify --loss-model viscous|friction; the JSON says which and why."""
    for loss in ("viscous", "friction"):
        doc = cli_json(capsys, "identify", PAPER_CAMPAIGN, "--loss-model", loss)
        assert doc["loss_model"]["selected"] == loss and doc["loss_model"]["how"] == "given"
        key, other = ("b_c", "f_cp") if loss == "viscous" else ("f_cp", "b_c")
        for sp in doc["springs"]:
            assert sp[f"{other}_status"] == "given" and sp[other] == 0.0
            assert sp[f"{key}_status"] == "identified" and sp[f"{key}_stderr"] > 0
            assert key in sp["covariance"]["names"] and other not in sp["covariance"]["names"]
    code, _, err = run_cli(capsys, "identify", PAPER_CAMPAIGN, "--loss-model", "dry")
    assert code == 2 and err.startswith("dockfit: error:")


def test_montecarlo_samples_an_identified_friction(paper_identify_json, tmp_path, capsys):
    """montecarlo --identified with a friction spring draws f_cp (and never b_c) from the fit."""
    import pandas as pd

    from dockfit.cli import main

    ident = paper_identify_json
    doc = json.loads(ident.read_text())
    sp = doc["springs"][1]
    draws = tmp_path / "draws.csv"
    rc = main(["montecarlo", "--m-c", "23", "--m-t", "15.1", "--m-pt", "0.003", "--identified",
               str(ident), "--k-cp", "220", "--u0", "0.02", "--t-d", "1.5", "--samples", "400",
               "--samples-out", str(draws), "--json", "-"])  # fmt: skip
    assert rc == 0
    capsys.readouterr()
    df = pd.read_csv(draws)
    assert "f_cp" in df and df["f_cp"].min() >= 0
    assert abs(df["f_cp"].mean() - sp["f_cp"]) < 4 * sp["f_cp_stderr"] / 20
    assert df["f_cp"].std() == pytest.approx(sp["f_cp_stderr"], rel=0.2)
    assert "b_c" not in df or (df["b_c"] == 0).all()
