"""The cavity length d_dc (identify/cavity.py): its error model with and without given errors."""

import math

import numpy as np
import pandas as pd
import pytest

from dockfit.identification import identify_campaign
from dockfit.identification.cavity import fit_cavity
from dockfit.identification.data import CampaignArrays
from dockfit.twin.campaign import make_twin_campaign
from dockfit.warn import collect

D_DC = 0.0103


def _cavity_fit(r, se_t_imp, u0):
    """fit_cavity of cases whose t_tot put their cavity lengths at ``D_DC + r / x`` (s of
    residual ``r`` in t_tot, ``x = 1/u0 + 1/u_f``), t_imp's standard errors given (NaN: none),
    t_tot's not: its error comes from the scatter. Returns the fit, ``x`` and the warnings."""
    u0 = np.asarray(u0, dtype=float)
    uf = 0.9 * u0
    x = 1.0 / u0 + 1.0 / uf
    t_imp = np.full(u0.size, 0.8)
    table = pd.DataFrame(
        {"case": [f"c{i}" for i in range(u0.size)], "m_c": 23.0, "m_t": 15.1, "m_pt": 0.003,
         "k_cp": 130.0, "u_rel_0": u0, "u_rel_f": uf, "t_imp": t_imp,
         "t_tot": t_imp + (D_DC + np.asarray(r) / x) * x, "t_imp_stderr": se_t_imp}
    )  # fmt: skip
    with collect() as msgs:
        res = fit_cavity(CampaignArrays.from_table(table))
    return res, x, msgs


def _extra(res, x, se_t_imp):
    """The common t_tot error s of the fit (s): each case's error is sqrt(s^2 + se_t_imp^2) / x."""
    s2 = res.sigma**2 * x**2 - np.nan_to_num(se_t_imp) ** 2
    np.testing.assert_allclose(s2, s2[0], rtol=1e-9, atol=1e-18)  # one s for every case
    return math.sqrt(max(float(s2[0]), 0.0))


def test_extra_sigma_solves_the_scatter_equation():
    """Without t_tot's errors, d_dc's cases are weighed by s^2 + their other errors, the common
    t_tot error s solving sum r^2 / (s^2 + known) = n - 1 (r = (d_i - d_dc) x_i). The cases come
    in pairs at D_DC +- delta with the same speeds and errors, so that d_dc is D_DC exactly."""
    rng = np.random.default_rng(4)
    half = rng.normal(0.0, 0.03, 6)
    r = np.concatenate([half, -half])
    se = np.tile(np.sqrt(rng.uniform(0.0001, 0.0004, 6)), 2)  # known = se^2, s^2
    u0 = np.tile(rng.uniform(0.015, 0.04, 6), 2)
    res, x, msgs = _cavity_fit(r, se, u0)
    assert res.source == "scatter" and res.outliers == [] and msgs == []
    assert res.d_dc == pytest.approx(D_DC, rel=1e-12)
    s = _extra(res, x, se)
    assert s > 0
    assert float(np.sum(r**2 / (s**2 + se**2))) == pytest.approx(r.size - 1, rel=1e-9)
    # the other errors already explain the scatter: nothing extra
    res, x, _ = _cavity_fit(r, se * 10.0, u0)
    np.testing.assert_array_equal(res.sigma, np.sqrt((se * 10.0) ** 2 / x**2))
    # no other errors: the plain root mean square with n - 1
    res, x, _ = _cavity_fit(r, np.full(12, np.nan), u0)
    assert _extra(res, x, np.zeros(12)) == pytest.approx(math.sqrt(np.sum(r**2) / 11))
    # cases without other errors keep the extra error positive
    se1 = se * 10.0
    se1[[3, 9]] = np.nan
    res, x, _ = _cavity_fit(r, se1, u0)
    assert res.sigma[3] > 0 and _extra(res, x, se1) > 0
    # one case: no scatter to estimate it from
    res, _, msgs = _cavity_fit(r[:1], se[:1], u0[:1])
    assert res.source == "unknown" and math.isnan(res.stderr)
    assert any("too few cases with t_tot" in m for m in msgs)


@pytest.mark.slow
def test_d_dc_two_sigma_coverage_without_given_errors():
    """Twin campaigns (the paper's 11 cases) without stderr columns: d_dc within 2 standard
    errors at the nominal rate, its cases weighed by their t_imp and u_rel_f errors as well."""
    p = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0012}
    b = {130.0: 3.0, 220.0: 4.0, 270.0: 3.5}
    hits = []
    for seed in range(120):
        c = make_twin_campaign(
            p=p, b_c=b, d_dc=0.0105, seed=500 + seed, with_stderr=False, simulator=False
        )
        r = identify_campaign(c, cv=False, simulate=False, progress=False)
        assert r.noise["d_dc"].source == "scatter"
        hits.append(abs(r.d_dc - 0.0105) < 2 * r.d_dc_stderr)
    n, k = len(hits), sum(hits)
    z = 1.96
    c0 = (k + z * z / 2) / (n + z * z)
    h = z * math.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    assert c0 - h <= 0.9545 <= c0 + h, (k, n)
