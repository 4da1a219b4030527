"""The cavity length d_dc (identify/cavity.py): its error model with and without given errors."""

import math

import numpy as np
import pytest

from dockfit.identification import identify_campaign
from dockfit.identification.cavity import _extra_sigma
from dockfit.twin.campaign import make_twin_campaign


def test_extra_sigma_solves_the_scatter_equation():
    rng = np.random.default_rng(4)
    r = rng.normal(0.0, 0.03, 12)
    known = rng.uniform(0.0001, 0.0004, 12)
    s = _extra_sigma(r, known)
    assert s is not None and s > 0
    assert float(np.sum(r**2 / (s**2 + known))) == pytest.approx(r.size - 1, rel=1e-9)
    # the other errors already explain the scatter: nothing extra
    assert _extra_sigma(r, known * 100.0) == 0.0
    # no other errors: the plain root mean square with n - 1
    assert _extra_sigma(r, np.zeros(12)) == pytest.approx(math.sqrt(np.sum(r**2) / 11))
    # one case without other errors keeps the extra error positive
    k1 = known * 100.0
    k1[3] = 0.0
    assert _extra_sigma(r, k1) > 0
    assert _extra_sigma(r[:1], known[:1]) is None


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
