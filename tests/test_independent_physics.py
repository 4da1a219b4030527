"""Issue #24 on recordings simulated with independent physics (``reports/coverage/independent_tilt.py``).

A different implementation of the testbed (the three bodies integrated through the contact by
fixed-step Runge-Kutta with a penalty stop; closed-form free flights; a table acceleration and
a drag acting on every body at all times, through the contact too; no thruster phase) gives
recordings with known truth. ``analyze`` must give every velocity at the impact instants
within its tolerance or its standard error, name a drag that acts before the impact as after
it, and raise no false alarm on level and tilted runs. The simulator's tests are ``slow``
(the integration through the contacts takes 10-15 s); a generator of closed-form flights
around a half-sine pulse, with a drag at all times, keeps the case in the fast set.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from dockfit.analysis import analyze

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reports/coverage"))
try:
    import independent_tilt
finally:
    sys.path.pop(0)

VEL = independent_tilt.VEL
_DRAG = "both bodies slow down in proportion to their velocity"


@pytest.fixture(scope="module")
def runs():
    """4 drag runs, 3 level and 3 tilted: one integration, then each analysed."""
    rng = np.random.default_rng(11)
    kinds = ["drag"] * 4 + ["level"] * 3 + ["tilted"] * 3
    drawn = [independent_tilt.draw(i, rng, kind) for i, kind in enumerate(kinds)]
    out = []
    for kind, run, c in zip(kinds, drawn, independent_tilt.contacts(drawn), strict=True):
        rec, truth = independent_tilt.make_run(run, c, rng)
        out.append((kind, run, truth, analyze(rec).to_dict()))
    return out


@pytest.fixture(scope="module")
def drag_runs(runs):
    return [r[1:] for r in runs if r[0] == "drag"]


@pytest.fixture(scope="module")
def level_runs(runs):
    return [r[1:] for r in runs if r[0] != "drag"]


@pytest.mark.slow
def test_a_drag_before_and_after_the_impact_is_named_and_modelled(drag_runs):
    for run, truth, d in drag_runs:
        msg = [w for w in d["warnings"] if w.startswith(_DRAG)]
        assert len(msg) == 1, d["warnings"]
        for k in VEL:
            err = abs(d[k] - truth[k])
            assert err < 3.5 * d["stderr"][k], (k, run["drag"], d[k], truth[k], d["stderr"][k])
            assert err < max(0.01 * abs(truth[k]), 1e-4), (k, err)
        # the drag rate named is the one simulated
        rate = float(msg[0].split("a drag of about ")[1].split(" ")[0])
        assert rate == pytest.approx(run["drag"], rel=0.25)


@pytest.mark.slow
def test_level_and_tilted_runs_name_no_drag_and_keep_their_velocities(level_runs):
    for run, truth, d in level_runs:
        assert not any(w.startswith(_DRAG) for w in d["warnings"]), d["warnings"]
        assert d["momentum"]["consistent"]
        assert bool(d["table_accel"]["significant"]) == (run["a_along"] != 0.0)
        for k in VEL:
            assert abs(d[k] - truth[k]) < 4 * d["stderr"][k], (k, d[k], truth[k])


@pytest.mark.slow
def test_independent_coverage_over_60_runs_of_each_kind():
    for kind, n in (("level", 60), ("tilted", 60), ("drag", 40)):
        r = independent_tilt.study(n, kind, 21)
        assert r["failed"] == 0, r["failures"]
        for k in VEL:
            assert r[k]["within_2sigma"] > 0.85, (kind, k, r[k])
            assert r[k]["max_err_over_tolerance"] < 1.0, (kind, k, r[k])
        if kind != "drag":
            assert r["drag_named"] == 0.0 and r["momentum_failed"] == 0.0, r
        else:
            assert r["tilt_test_fired"] < 0.7, r  # half the drag runs are tilted


def _synthetic_drag_run(k, a, seed, rate=480.0, noise=0.3e-3):
    """Free flights under ``dv/dt = a - k v`` at all times around a half-sine contact pulse.

    A generator of its own (closed-form flights, the contact as a velocity exchange that
    conserves momentum, a half-sine force): cheap enough for the fast set.
    """
    from dockfit.io.recording import PoseSeries, Recording, WrenchSeries
    from dockfit.params import Params

    rng = np.random.default_rng(seed)
    m_c, m_t, tau, t_s = 21.0, 16.0, 0.55, 6.5
    v_c0, v_t0, v_cf = 0.03, 0.0005, 0.005
    v_tf = v_t0 + m_c * (v_c0 - v_cf) / m_t
    t = np.arange(0.0, 14.0, 1 / rate)
    free = independent_tilt._free
    ax = np.array([0.6, 0.8, 0.0])
    pos = {}
    for name, v0, vf, x_s in (("c", v_c0, v_cf, -0.3), ("t", v_t0, v_tf, 0.0)):
        x = np.empty_like(t)
        pre, post = t < t_s, t > t_s + tau
        mid = ~pre & ~post
        n0, n1 = int(pre.sum()), int(post.sum())
        x[pre] = free(np.full(n0, x_s), np.full(n0, v0), a, k, t[pre] - t_s)[0]
        x_e = x_s + 0.5 * (v0 + vf) * tau
        x[post] = free(np.full(n1, x_e), np.full(n1, vf), a, k, t[post] - t_s - tau)[0]
        x[mid] = x_s + (t[mid] - t_s) * 0.5 * (v0 + vf)
        pos[name] = 0.2 + x[:, None] * ax + rng.normal(0, noise, (t.size, 3))
    ft = np.arange(0.0, 14.0, 1 / 2000.0)
    on = (ft >= t_s) & (ft <= t_s + tau)
    f = np.where(on, 2.0 * np.sin(np.pi * np.clip((ft - t_s) / tau, 0, 1)), 0.0)
    force = np.column_stack([np.zeros_like(ft), np.zeros_like(ft), -f])
    force += rng.normal(0, 0.03, force.shape)
    t0 = 1_796_083_200_000_000_000
    tn = t0 + np.round(t * 1e9).astype(np.int64)
    rec = Recording(
        chaser=PoseSeries(tn, pos["c"], topic="/chaser/pose"),
        target=PoseSeries(tn.copy(), pos["t"], topic="/target/pose"),
        wrench=WrenchSeries(t0 + np.round(ft * 1e9).astype(np.int64), force, topic="/ft"),
        params=Params(m_c=m_c, m_t=m_t),
    )
    truth = {"xdot_c_0": v_c0, "xdot_t_0": v_t0, "xdot_c_f": v_cf, "xdot_t_f": v_tf}
    return rec, truth


@pytest.mark.parametrize(("k", "a", "seed"), [(0.02, 0.0, 1), (0.04, 1.5e-4, 2), (0.01, -1e-4, 3)])
def test_a_synthetic_drag_at_all_times_is_named_and_modelled(k, a, seed):
    rec, truth = _synthetic_drag_run(k, a, seed)
    d = analyze(rec).to_dict()
    msg = [w for w in d["warnings"] if w.startswith(_DRAG)]
    assert len(msg) == 1, d["warnings"]
    rate = float(msg[0].split("a drag of about ")[1].split(" ")[0])
    assert rate == pytest.approx(k, rel=0.2)
    for key, v in truth.items():
        err = abs(d[key] - v)
        assert err < 3.5 * d["stderr"][key], (key, d[key], v, d["stderr"][key])
        assert err < max(0.01 * abs(v), 1e-4), (key, err)
    assert d["momentum"]["consistent"], d["warnings"]


def test_a_synthetic_run_without_drag_names_none():
    rec, truth = _synthetic_drag_run(0.0, 1e-4, 4)
    d = analyze(rec).to_dict()
    assert not any(w.startswith(_DRAG) for w in d["warnings"]), d["warnings"]
    for key, v in truth.items():
        assert abs(d[key] - v) < 3.5 * d["stderr"][key], (key, d[key], v)
