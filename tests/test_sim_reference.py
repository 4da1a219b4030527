"""The exact piecewise solver against the solve_ivp reference (t_imp within 0.1 %, and more)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.params import PAPER_MASSES as PAPER

from dockfit.params import Params
from dockfit.sim import simulate

CASES = {
    "impedance": (Params(**PAPER, k_c=147.0), 0.038, "impedance", {}),
    "impedance-chatter": (
        Params(**PAPER, k_c=147.0, k_i=1e4, b_i_frac=0.01),
        0.038,
        "impedance",
        {},
    ),
    "impedance-heavy-tip": (
        Params(m_c=23.0, m_t=15.1, m_pt=3.0, k_c=147.0),
        0.038,
        "impedance",
        {},
    ),
    "impedance-eq8": (Params(**PAPER, k_c=147.0), 0.025, "impedance", {"m_f": 0.01}),
    "impedance-kf-bf": (Params(**PAPER), 0.02, "impedance", {"k_f": 250.0, "b_f": 3.0}),
    "passive": (Params(**PAPER, k_cp=220.0), 0.018, "passive", {}),
    "passive-pretension": (Params(**PAPER, k_cp=130.0, p=0.002), 0.038, "passive", {}),
    "passive-pretension-slow": (Params(**PAPER, k_cp=270.0, p=0.002), 0.016, "passive", {}),
    "passive-pretension-no-bi": (
        Params(**PAPER, k_cp=130.0, p=0.002, b_i=0.0),
        0.025,
        "passive",
        {},
    ),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def pair(request: pytest.FixtureRequest) -> tuple[object, object, str]:
    p, u0, mode, kw = CASES[request.param]
    ex = simulate(p, u0, mode=mode, method="exact", **kw)
    iv = simulate(p, u0, mode=mode, method="ivp", **kw)
    return ex, iv, request.param


def test_t_imp_within_01_percent(pair: tuple) -> None:
    ex, iv, _ = pair
    assert ex.t_imp > 0
    assert abs(ex.t_imp - iv.t_imp) / iv.t_imp < 1e-3
    # in fact the two agree to the integrator's tolerance
    assert abs(ex.t_imp - iv.t_imp) / iv.t_imp < 1e-6


def test_same_event_sequence(pair: tuple) -> None:
    ex, iv, name = pair
    assert [k for _, k in ex.events] == [k for _, k in iv.events], name
    te = np.array([t for t, _ in ex.events])
    ti = np.array([t for t, _ in iv.events])
    assert np.allclose(te, ti, rtol=0, atol=1e-6 * max(ex.t_imp, 1e-3))


def test_separation_speed_and_states_agree(pair: tuple) -> None:
    ex, iv, _ = pair
    assert ex.u_rel_f == pytest.approx(iv.u_rel_f, rel=1e-6)
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(-0.1, 1.2, 200) * ex.t_imp)
    a, b = ex.evaluate(t), iv.evaluate(t)
    for k in ("x_c", "x_pt", "x_t"):
        assert np.allclose(a[k], b[k], rtol=0, atol=1e-9 * ex.u0)
    for k in ("v_c", "v_t"):
        assert np.allclose(a[k], b[k], rtol=0, atol=1e-6 * ex.u0)


def test_passive_modes_use_their_events() -> None:
    ex = simulate(*CASES["passive-pretension"][:2], mode="passive")
    kinds = {k for _, k in ex.events}
    assert {"stop_lift", "stop_hit"} <= kinds
    chat = simulate(*CASES["impedance-heavy-tip"][:2])
    assert len(chat.contact_intervals) > 2  # the heavy tip chatters (paper Fig. 7b)
