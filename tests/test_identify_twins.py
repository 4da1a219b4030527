"""End to end: twin campaigns recorded through MCAP, analysed run by run, identified.

The testbed twin writes what ``dockfit simulate --mode passive --record`` writes (mocap and F/T
noise, dropouts, clock jitter); the recordings carry only what a lab knows (masses, k_cp, d_dc,
t_d), not p or b_c. The coverage over 100 such campaigns is measured by
``reports/coverage/identify_coverage.py`` (``reports/coverage/coverage.json``).
"""

import pytest

from dockfit.identification import identify_campaign
from dockfit.io import open_recording
from dockfit.pipeline.manifest import load_campaign
from dockfit.twin.campaign import record_twin_campaign
from dockfit.twin.recording import ApproachConfig

DESIGN = [
    ("A-1", 23.0, 15.1, 150.0, 0.015),
    ("A-2", 23.0, 15.1, 150.0, 0.025),
    ("A-3", 23.0, 15.1, 150.0, 0.040),
    ("B-1", 23.0, 15.1, 320.0, 0.012),
    ("B-2", 23.0, 15.1, 320.0, 0.022),
    ("B-3", 23.0, 15.1, 320.0, 0.035),
]
P = {150.0: 0.0021, 320.0: 0.0009}
B = {150.0: 1.8, 320.0: 3.5}


@pytest.mark.slow
def test_twin_campaign_through_mcap_end_to_end(tmp_path):
    tc = record_twin_campaign(
        tmp_path, design=DESIGN, p=P, b_c=B, seed=7, approach=ApproachConfig(duration_s=12.0)
    )
    embedded = open_recording(str(tmp_path / "run_000.mcap")).params
    assert embedded.p is None and embedded.b_c is None and embedded.k_cp == 150.0
    res = identify_campaign(load_campaign(tc.manifest, progress=False))
    for s in res.springs:
        k = s.k_cp_nominal
        assert s.p.status == "identified"
        assert abs(s.p.value - P[k]) < 2e-4  # within 0.2 mm
        assert abs(s.p.value - P[k]) < 3 * s.p.stderr
        assert abs(s.b_c.value - B[k]) < max(3 * s.b_c.stderr, 0.05 * B[k])
        assert s.covariance_names == ["p", "b_c", "d_dc"]
    # analyze's t_tot uses the embedded d_dc: the cavity comes back (conservative error)
    assert res.d_dc == pytest.approx(0.0103, rel=1e-3)
    # the round trip: simulate with the identified parameters reproduces the measurements
    for q in ("t_imp", "u_rel_f"):
        rt = res.round_trip[q]
        assert rt.n_within_2_sigma >= rt.n - 1, (q, rt)
    assert res.cv.error("t_imp", "identified") < 1.0


@pytest.mark.slow
def test_two_sigma_coverage_without_given_errors():
    """Small campaigns without stderr columns (the error scale from 4-5 degrees of freedom per
    quantity): |p - truth| < 2 stderr at the nominal rate, thanks to the Student-t widening; the
    normal-theory stderrs (divided back) fall well short of it on the same campaigns."""
    import math

    import numpy as np
    from scipy import stats

    from dockfit.twin.campaign import make_twin_campaign

    def t_widening(dof):
        """The Student-t interval of 2 normal sigmas, in standard errors (scipy)."""
        return stats.t.ppf(stats.norm.cdf(2.0), dof) / 2.0

    rng = np.random.default_rng(11)
    hits = {"p": [], "b_c": []}
    narrow = {"p": [], "b_c": []}
    for seed in range(150):
        ks = (float(rng.uniform(100, 250)), float(rng.uniform(260, 400)))
        design = [
            (f"S{j}-{i}", 23.0, 15.1, k, float(u))
            for j, k in enumerate(ks)
            for i, u in enumerate(np.sort(rng.uniform(0.01, 0.05, 3)))
        ]
        p = {k: float(rng.uniform(0.3e-3, 3e-3)) for k in ks}
        b = {k: float(rng.uniform(1.0, 5.0)) for k in ks}
        c = make_twin_campaign(
            p=p, b_c=b, d_dc=0.011, seed=seed, design=design, with_stderr=False,
            simulator=False, sigma_t_imp=0.003, sigma_u_rel_f=0.0003,
        )  # fmt: skip
        # the viscous truth's standard errors: the model imposed (how often the automatic
        # choice finds it is tests/test_identify.py::test_viscous_twins_keep_the_viscous_model)
        res = identify_campaign(c, cv=False, simulate=False, progress=False, loss="viscous")
        for s in res.springs:
            truth = {"p": p[s.k_cp_nominal], "b_c": b[s.k_cp_nominal]}
            for key in ("p", "b_c"):
                est = getattr(s, key)
                if est.status != "identified":
                    hits[key].append(est.bound is not None and truth[key] <= est.bound)
                    continue
                q = "u_rel_f" if key == "b_c" else "t_imp"
                nz = res.noise[q]
                assert nz.source == "scatter" and nz.widening == pytest.approx(t_widening(nz.dof))
                err = abs(est.value - truth[key])
                hits[key].append(err < 2 * est.stderr)
                narrow[key].append(err < 2 * est.stderr / nz.widening)
    for key in ("p", "b_c"):
        n, k = len(hits[key]), sum(hits[key])
        # Wilson 95 % interval of the rate holds the nominal 95.45 %
        z = 1.96
        c0 = (k + z * z / 2) / (n + z * z)
        h = z * math.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
        assert c0 - h <= 0.9545 <= c0 + h, (key, k, n)
        assert np.mean(narrow[key]) < 0.92, key  # what the unwidened stderrs gave
