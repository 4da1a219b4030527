"""Issue #24, point 3: a body touched next to the impact (a velocity step) is found and named.

Twin runs with a :class:`~dockfit.twin.config.TouchConfig` (ground truth): the touch is named
in the warnings with its instant and step, the window is cut there, and the touched body's
velocity at the impact instant is within tolerance or its standard error covers it; level
runs name no touch; a slowing touch is a touch, not a drag, and a drag is still a drag.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers.twins import analyze_twin

from dockfit.analysis.kinematics import STEP_Z, find_step
from dockfit.errors import ParameterError
from dockfit.params import Params
from dockfit.twin.recording import ApproachConfig, TouchConfig, make_twin

PARAMS = Params(m_c=21.0, m_t=16.0, m_pt=0.003, k_cp=250.0, p=0.0, d_dc=0.02, t_d=1.5)
_TOUCHED = re.compile(r"^the (Chaser|Target) was touched about ([0-9.]+) s (after|before) the")


def _run(touches=(), *, seed=3, u0=0.03, rate=960.0, noise=0.3e-3, acc=(0.0, 0.0), drag=0.0):
    return analyze_twin(
        PARAMS, u0, seed=seed, rate=rate, noise=noise, acc=acc, drag=drag, touches=tuple(touches)
    )


def _named(d):
    out = []
    for w in d["warnings"]:
        m = _TOUCHED.match(w)
        if m:
            out.append((m.group(1).lower(), float(m.group(2)), m.group(3)))
    return out


@pytest.mark.parametrize(
    ("body", "time_s", "dv"),
    [
        ("target", 0.3, 1.5e-3),  # a short stretch left before it: its wide error
        ("chaser", 0.5, -1e-3),
        ("target", 1.0, -1e-3),
        ("chaser", 2.0, 1e-3),
        ("target", -0.5, 1e-3),  # before the impact
        ("target", -2.0, -1e-3),
    ],
)
def test_a_touch_is_named_and_the_velocity_honest(body, time_s, dv):
    truth, d = _run([TouchConfig(body, time_s, dv)])
    side = "after" if time_s > 0 else "before"
    named = [n for n in _named(d) if n[0] == body and n[2] == side]
    assert named, d["warnings"]
    assert abs(named[0][1] - abs(time_s)) < 0.25, (named, time_s)
    assert f"velocity steps by {'+' if dv > 0 else '-'}" in next(
        w for w in d["warnings"] if _TOUCHED.match(w)
    )
    key = ("xdot_c_" if body == "chaser" else "xdot_t_") + ("f" if time_s > 0 else "0")
    err = abs(d[key] - truth[key])
    # within the tolerance, or a standard error widened to cover it
    assert err < max(0.01 * abs(truth[key]), 1e-4) or err < 3 * d["stderr"][key], (
        key,
        err,
        d["stderr"][key],
    )
    for k in ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f"):
        assert abs(d[k] - truth[k]) < 3.5 * d["stderr"][k], (k, d[k], truth[k], d["stderr"][k])


@pytest.mark.parametrize(
    ("seed", "rate", "noise", "u0", "acc"),
    [
        (61, 480.0, 0.5e-3, 0.015, (0.0, 0.0)),
        (62, 960.0, 0.2e-3, 0.04, (0.0, 0.0)),
        (63, 480.0, 0.3e-3, 0.025, (2e-4, -1e-4)),
    ],
)
def test_no_touch_on_untouched_runs(seed, rate, noise, u0, acc):
    _truth, d = _run(seed=seed, rate=rate, noise=noise, u0=u0, acc=acc)
    assert not _named(d), d["warnings"]
    assert not any("a touch or a push" in w for w in d["warnings"]), d["warnings"]


@pytest.mark.parametrize("acc", [(-1e-4, 1e-4), (2e-4, 0.0)])
def test_a_small_touch_long_before_the_impact_does_not_bias_the_tilt(acc):
    # it bent the Target's long pre-impact window: the table's acceleration from the
    # pre-impact windows came out wrong, both bodies seemed to accelerate on their own after
    # the impact, and both pre-impact velocities were 7 sigma off
    truth, d = _run(
        [TouchConfig("target", -2.7, -2.5e-4)], u0=0.025, rate=480.0, noise=0.3e-3, acc=acc
    )
    assert ("target", pytest.approx(2.7, abs=0.25), "before") in _named(d), d["warnings"]
    assert not any("on its own" in w for w in d["warnings"]), d["warnings"]
    for k in ("xdot_c_0", "xdot_t_0", "u_rel_0"):
        assert abs(d[k] - truth[k]) < 3 * d["stderr"][k], (k, d[k], truth[k], d["stderr"][k])


def test_a_slowing_touch_is_a_touch_not_a_drag():
    truth, d = _run([TouchConfig("target", 1.0, -1.5e-3)], u0=0.035)
    assert ("target", pytest.approx(1.0, abs=0.25), "after") in _named(d), d["warnings"]
    assert not any("decelerates on its own" in w for w in d["warnings"]), d["warnings"]
    assert abs(d["xdot_t_f"] - truth["xdot_t_f"]) < 3 * d["stderr"]["xdot_t_f"]


def test_a_drag_is_still_a_drag():
    _truth, d = _run(seed=41, u0=0.035, rate=480.0, noise=0.4e-3, drag=0.05)
    assert any("decelerates on its own" in w for w in d["warnings"]), d["warnings"]
    assert not _named(d), d["warnings"]


def test_find_step_on_a_broken_line():
    rng = np.random.default_rng(0)
    t = np.arange(2880) / 480.0
    s = 0.01 * t + 1e-3 * np.maximum(t - 0.8, 0.0) + rng.normal(0.0, 3e-4, t.size)
    st = find_step(t, s, degree=1)
    assert st is not None and st.z > STEP_Z
    assert st.t == pytest.approx(0.8, abs=0.1)
    assert st.dv == pytest.approx(1e-3, abs=3 * st.dv_stderr)
    flat = find_step(t, 0.01 * t + rng.normal(0.0, 3e-4, t.size), degree=1)
    assert flat is not None and abs(flat.z) < STEP_Z


def test_touch_config_truth_and_checks():
    with pytest.raises(ParameterError, match=r"TouchConfig\.body"):
        TouchConfig("probe", 0.5, 1e-3)
    with pytest.raises(ParameterError, match=r"TouchConfig\.time_s"):
        TouchConfig("target", 0.0, 1e-3)
    with pytest.raises(ParameterError, match=r"ApproachConfig\.touches"):
        ApproachConfig(touches=("target",))  # type: ignore[arg-type]
    plain = make_twin(PARAMS, 0.03, seed=5)
    same = make_twin(PARAMS, 0.03, seed=5, approach=ApproachConfig(touches=()))
    assert np.array_equal(plain.target.position_m, same.target.position_m, equal_nan=True)
    assert "touches" not in plain.truth
    tw = make_twin(
        PARAMS, 0.03, seed=5, approach=ApproachConfig(touches=[TouchConfig("target", 0.5, 1e-3)])
    )
    (t,) = tw.truth["touches"]
    assert t["body"] == "target" and t["dv_mps"] == 1e-3
    assert t["t_ns"] == pytest.approx(tw.truth["impact_end_ns"] + 0.5e9, abs=2)
    # the truth's velocities at the impact instants are those of the impact
    for k in ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f"):
        assert tw.truth[k] == plain.truth[k]


@pytest.mark.slow
def test_touch_coverage_over_40_runs():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reports/coverage"))
    try:
        import touch_coverage
    finally:
        sys.path.pop(0)
    r = touch_coverage.run(40, False, 7)
    assert r["failed"] == 0
    assert r["touch_named_share"] > 0.5, r["touch_named"]
    # the touches missed are those too close to the impact (or too small) to be seen
    assert len(r["touched_velocity_beyond_2sigma"]) <= 6, r["touched_velocity_beyond_2sigma"]
    late = [m for m in r["touched_velocity_beyond_2sigma"] if m["time_s"] > 1.0 and not m["named"]]
    assert len(late) <= 1, late
    # those too close to be named fail the momentum balance, which widens their errors:
    # no velocity is far off its standard error (before the balance: up to 495 sigma)
    for k in ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f"):
        assert r[k]["max_abs_z"] < 6.0, (k, r[k])
    assert r["widened_touched"] == r["momentum_failed"]
