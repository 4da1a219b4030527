"""Issue #24: velocities at the impact instants on a table that is not level.

Twin runs with a table acceleration (along, across, diagonal; with and without pretension)
against the twin's truth at the impact instants; level runs report no significant tilt; a
post-impact drag is named in the warnings and modelled; a touch inside a fit window (a
velocity step) is cut out or named. The long coverage loop is ``slow``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dockfit.analysis import analyze
from dockfit.errors import ParameterError
from dockfit.io.recording import Recording
from dockfit.params import Params
from dockfit.twin.recording import ApproachConfig, MocapConfig, make_twin

VEL = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f")
ROOT = Path(__file__).resolve().parents[1]


def _run(acc, *, p=0.0, u0=0.025, seed=1, drift=0.0, drag=0.0):
    params = Params(m_c=21.0, m_t=16.0, m_pt=0.003, k_cp=250.0, p=p, d_dc=0.02, t_d=1.5)
    tw = make_twin(
        params,
        u0,
        seed=seed,
        mocap=MocapConfig(rate_hz=480.0, noise_m=0.4e-3),
        approach=ApproachConfig(
            duration_s=14.0, target_drift_mps=drift, table_accel_mps2=acc, drag_per_s=drag
        ),
    )
    rec = Recording(chaser=tw.chaser, target=tw.target, wrench=tw.wrench, params=tw.params)
    res = analyze(rec)
    return tw.truth, res.to_dict(), res


TILTS = [
    ((2.5e-4, 0.0), 0.0, 0.02, 11),
    ((0.0, -3e-4), 0.002, 0.03, 12),
    ((-1.5e-4, 1.5e-4), 0.003, 0.018, 13),
]


@pytest.mark.parametrize(("acc", "p", "u0", "seed"), TILTS)
def test_tilted_twin_velocities_at_the_instants(acc, p, u0, seed):
    truth, d, _ = _run(acc, p=p, u0=u0, seed=seed)
    ta = d["table_accel"]
    assert ta["significant"]
    for key, true in zip(("along", "across"), acc, strict=True):
        assert abs(ta[key] - true) < 4 * ta["stderr"][key] + 1e-6, (key, ta[key], true)
    assert ta["tilt_urad"] == pytest.approx(math.hypot(*acc) / 9.80665 * 1e6, rel=0.1)
    assert any("not level by about" in w for w in d["warnings"])
    for k in VEL:
        err = d[k] - truth[k]
        assert abs(err) < max(0.01 * abs(truth[k]), 1e-4), (k, d[k], truth[k])
        assert abs(err) < 4 * d["stderr"][k], (k, err, d["stderr"][k])


def test_along_tilt_moves_the_absolute_velocities_by_a_t():
    # the truth itself: a tilt along the axis changes each velocity by a * t_instant
    acc = 2e-4
    t_lv, _, _ = _run((0.0, 0.0), seed=21)
    t_tl, d, _ = _run((acc, 0.0), seed=21)
    t0 = (t_tl["impact_start_ns"] - 1_796_083_200_000_000_000) * 1e-9
    assert t_tl["xdot_t_0"] - t_lv["xdot_t_0"] == pytest.approx(acc * t0, rel=1e-6)
    assert t_tl["u_rel_0"] == pytest.approx(t_lv["u_rel_0"], rel=1e-12)
    # and the analysis follows the shifted truth, not the level one
    assert abs(d["xdot_t_0"] - t_tl["xdot_t_0"]) < 3 * d["stderr"]["xdot_t_0"]
    assert abs(d["xdot_t_0"] - t_lv["xdot_t_0"]) > 5 * d["stderr"]["xdot_t_0"]


@pytest.mark.parametrize("seed", [31, 32, 33, 34])
def test_level_twin_reports_no_tilt(seed):
    truth, d, res = _run((0.0, 0.0), p=0.002 if seed % 2 else 0.0, seed=seed, drift=1e-3)
    ta = d["table_accel"]
    assert set(ta) >= {"along", "across", "stderr", "significant", "tilt_urad"}
    assert set(ta["stderr"]) == {"along", "across"}
    assert ta["significant"] is False
    assert not any("not level" in w for w in d["warnings"])
    # straight lines: the velocity of each window is its slope, at any instant
    assert all(w.fit.accel == 0.0 for w in (res.chaser.pre, res.chaser.post))
    for k in VEL:
        assert abs(d[k] - truth[k]) < 4 * d["stderr"][k], k
    assert "table acceleration" in res.fit_report()


DRAGS = [
    # (table acceleration, drag 1/s, u0 m/s, seed)
    ((0.0, 0.0), 0.05, 0.035, 41),  # the old xfail: xdot_t_f was 14 sigma off, no warning
    ((0.0, 0.0), 0.01, 0.03, 45),
    ((0.0, 0.0), 0.1, 0.02, 43),
    ((2e-4, 0.0), 0.05, 0.03, 44),
    ((-1e-4, 1.5e-4), 0.02, 0.025, 46),
]


@pytest.mark.parametrize(("acc", "drag", "u0", "seed"), DRAGS)
def test_drag_is_named_and_modelled(acc, drag, u0, seed):
    truth, d, res = _run(acc, seed=seed, u0=u0, drag=drag)
    named = [w for w in d["warnings"] if "decelerates on its own after the impact" in w]
    # both bodies move after the impact, so both are slowed and both are named
    assert any(w.startswith("the Target") for w in named), d["warnings"]
    assert any(w.startswith("the Chaser") for w in named), d["warnings"]
    # the decelerating fit finds the twin's drag rate on the faster body
    assert res.target.post.fit.drag_per_s == pytest.approx(drag, rel=0.25)
    for k in VEL:
        err = d[k] - truth[k]
        assert abs(err) < 3 * d["stderr"][k], (k, err, d["stderr"][k])
        assert abs(err) < max(0.01 * abs(truth[k]), 1e-4), (k, d[k], truth[k])
    # a drag is no tilt: the table's acceleration is that of the twin (or not significant)
    ta = d["table_accel"]
    assert ta["significant"] is (acc != (0.0, 0.0))
    for key, true in zip(("along", "across"), acc, strict=True):
        assert abs(ta[key] - true) < 4 * ta["stderr"][key] + 1e-6, (key, ta[key], true)


def test_table_accel_config_is_checked():
    with pytest.raises(ParameterError, match="table_accel_mps2"):
        ApproachConfig(table_accel_mps2=(1e-4,))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="drag_per_s"):
        ApproachConfig(drag_per_s=-1.0)
    assert ApproachConfig(table_accel_mps2=[1e-4, 0]).table_accel_mps2 == (1e-4, 0.0)


def test_bundled_run_text_names_the_table():
    out = subprocess.run(
        [sys.executable, "-m", "dockfit", "analyze", str(ROOT / "data/runs/A3_passive.mcap")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "table acceleration" in out.stdout


@pytest.mark.slow
def test_coverage_over_100_tilted_and_level_runs_and_30_dragged(tmp_path):
    sys.path.insert(0, str(ROOT / "reports/coverage"))
    try:
        import tilt_coverage
    finally:
        sys.path.pop(0)
    tilted = tilt_coverage.run(100, True, 7)
    level = tilt_coverage.run(100, False, 7)
    assert tilted["failed"] == 0 and level["failed"] == 0
    assert tilted["tilt_test_fired"] > 0.95
    assert level["tilt_test_fired"] < 0.05
    for r in (tilted, level):
        for k in VEL:
            assert r[k]["within_2sigma"] > 0.88, (k, r[k])
            assert r[k]["max_err_over_tolerance"] < 1.0, (k, r[k])
    # the drag and touch checks stay quiet on runs without either
    for r in (tilted, level):
        assert r["drag_named"] < 0.02 and r["touch_named"] < 0.02, r
        assert r["momentum_failed"] == 0.0, r
    drag = tilt_coverage.run(30, False, 8, drag=True)
    assert drag["failed"] == 0 and drag["drag_named"] == 1.0
    for k in VEL:
        assert drag[k]["within_2sigma"] > 0.8, (k, drag[k])
        assert drag[k]["max_abs_z"] < 5.0, (k, drag[k])
    assert drag["momentum_failed"] == 0.0, drag
    json.dumps(tilted)
    assert np.isfinite(tilted["xdot_c_0"]["max_abs_z"])


def _touched_run(body, after_s, dv, side, seed=51):
    """A level twin whose ``body`` gets a velocity step ``dv`` (m/s) along the axis
    ``after_s`` after the impact's end (``side="post"``) or before its start (``"pre"``)."""
    params = Params(m_c=21.0, m_t=16.0, m_pt=0.003, k_cp=250.0, p=0.0, d_dc=0.02, t_d=1.5)
    tw = make_twin(
        params,
        0.03,
        seed=seed,
        mocap=MocapConfig(rate_hz=480.0, noise_m=0.4e-3),
        approach=ApproachConfig(duration_s=14.0),
    )
    ax = np.asarray(tw.truth["axis"])
    s = getattr(tw, body)
    ref = tw.truth["impact_end_ns" if side == "post" else "impact_start_ns"]
    t = (np.asarray(s.t_ns) - ref) * 1e-9
    if side == "post":
        shift = np.where(t > after_s, dv * (t - after_s), 0.0)
    else:  # the step happened before: the earlier motion differs by -dv
        shift = np.where(t < -after_s, dv * (t + after_s), 0.0)
    series = {"chaser": tw.chaser, "target": tw.target}
    series[body] = dataclasses.replace(s, position_m=np.asarray(s.position_m) + shift[:, None] * ax)
    rec = Recording(**series, wrench=tw.wrench, params=tw.params)
    res = analyze(rec)
    t_touch = (ref - res.t_ref_ns) * 1e-9 + (after_s if side == "post" else -after_s)
    return tw.truth, res.to_dict(), res, t_touch


@pytest.mark.parametrize(
    ("body", "after_s", "dv", "side"),
    [
        ("chaser", 1.0, 5e-4, "post"),  # inside the window: found by the break scan, cut
        ("target", 2.0, 2e-3, "post"),
        ("target", 1.5, -1e-3, "post"),
        ("chaser", 1.0, 1e-3, "pre"),
        ("target", 1.5, 1e-3, "pre"),
    ],
)
def test_a_touch_in_a_window_is_cut_out_or_named(body, after_s, dv, side):
    truth, d, res, t_touch = _touched_run(body, after_s, dv, side)
    kin = getattr(res, body)
    w = kin.post if side == "post" else kin.pre
    name = body.capitalize()
    named = any(w_.startswith(f"the {name}") for w_ in d["warnings"])
    # either the window ends short of the touch or the body is named in the warnings
    excluded = w.t_end < t_touch if side == "post" else w.t_start > t_touch
    assert excluded or named, (w.t_start, w.t_end, t_touch, d["warnings"])
    # and no small sigma on a broken line: every velocity within 3 of its standard errors
    for k in VEL:
        assert abs(d[k] - truth[k]) < 3 * d["stderr"][k], (k, d[k], truth[k], d["stderr"][k])


def test_a_touch_is_named_with_its_step():
    _truth, d, res, t_touch = _touched_run("chaser", 1.0, 5e-4, "post")
    msg = [w for w in d["warnings"] if "a touch or a push" in w]
    assert msg and msg[0].startswith("the Chaser was touched about"), d["warnings"]
    assert "its velocity steps by +0." in msg[0], msg
    assert res.chaser.post.limited_by == "touch"
    assert res.chaser.post.t_end < t_touch


def test_windows_table_and_pose_legend_name_the_model():
    pytest.importorskip("pandas")
    pytest.importorskip("matplotlib")
    from dockfit.plotting.run import plot_pose

    acc = (2.5e-4, 0.0)
    _, _, res = _run(acc, seed=11, u0=0.02)
    df = res.to_pandas("windows")
    assert set(df["model"]) == {"parabola"}
    assert np.allclose(df["accel_m_s2"], res.table_accel.along)
    assert abs(res.table_accel.along - acc[0]) < 4 * float(df["accel_stderr_m_s2"].iloc[0])
    assert "impact instant" in df.attrs["columns"]["slope_m_s"]
    labels = [t.get_text() for t in plot_pose(res).axes[0].get_legend().get_texts()]
    assert any("parabolas" in t and "not level" in t for t in labels), labels
    _, _, lv = _run((0.0, 0.0), seed=31)
    dl = lv.to_pandas("windows")
    assert set(dl["model"]) == {"line"} and (dl["accel_m_s2"] == 0.0).all()
    labels = [t.get_text() for t in plot_pose(lv).axes[0].get_legend().get_texts()]
    assert any(t.startswith("free-flight fits (lines;") for t in labels), labels
    _, _, dr = _run((0.0, 0.0), seed=41, u0=0.035, drag=0.05)
    dd = dr.to_pandas("windows")
    assert dd.loc[("target", "post"), "model"] == "drag"
    assert dd.loc[("target", "post"), "drag_per_s"] == pytest.approx(0.05, rel=0.25)
