"""Kinematics: line fits with honest errors, data-chosen windows, the approach axis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dockfit.analysis.kinematics import (
    approach_axis,
    body_velocities,
    fit_line,
    select_window,
    step_evidence,
)
from dockfit.errors import AnalysisError


def test_fit_line_recovers_slope_and_error():
    rng = np.random.default_rng(0)
    z = []
    for _ in range(200):
        n = rng.integers(50, 500)
        t = np.sort(rng.uniform(0, 2, n))
        v = rng.uniform(-0.05, 0.05)
        s = 0.1 + v * t + rng.normal(scale=5e-4, size=n)
        f = fit_line(t, s)
        z.append((f.slope - v) / f.slope_stderr)
    z = np.abs(np.array(z))
    assert 0.9 <= np.mean(z < 2) <= 0.99
    assert np.mean(z < 1) > 0.55


def test_fit_line_clips_outliers():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 400)
    s = 0.02 * t + rng.normal(scale=5e-4, size=t.size)
    s[::37] += 0.05  # mocap glitches
    f = fit_line(t, s)
    assert abs(f.slope - 0.02) < 3 * f.slope_stderr + 1e-6
    assert f.n_used < f.n_total


def test_fit_line_too_few():
    with pytest.raises(AnalysisError):
        fit_line(np.array([0.0, 1.0]), np.array([0.0, 1.0]))


@pytest.mark.parametrize("seed", range(6))
def test_window_stops_where_thrusters_were_on(seed):
    """Before t_off the body is accelerated in pulses; after it flies free: the window must
    start after t_off (within a growth step) and the velocity be unbiased."""
    rng = np.random.default_rng(seed)
    fs = 480.0
    t = np.arange(0, 8, 1 / fs)
    t_off = rng.uniform(3.0, 5.0)
    v_free = rng.uniform(0.015, 0.04)
    # thruster pulses: +-0.05 m/s^2 for 60 ms every 0.5 s before t_off
    a = np.zeros_like(t)
    for tp in np.arange(0.2, t_off - 0.1, 0.5):
        a[(t >= tp) & (t < tp + 0.06)] = 0.05 * rng.choice([-1, 1])
    v = np.cumsum(a) / fs
    v = v - v[np.searchsorted(t, t_off)] + v_free
    v[t >= t_off] = v_free
    s = np.cumsum(v) / fs + rng.normal(scale=5e-4, size=t.size)
    w = select_window(t, s, anchor=7.9, direction=-1)
    assert w.t_start > t_off - 0.1
    assert w.limited_by == "curvature"
    assert abs(w.fit.slope - v_free) < max(3 * w.fit.slope_stderr, 1e-5)


def test_window_grows_to_data_edge_for_free_motion():
    rng = np.random.default_rng(7)
    t = np.arange(0, 6, 1 / 960)
    s = 0.001 * t + rng.normal(scale=5e-4, size=t.size)
    w = select_window(t, s, anchor=1.0, direction=+1)
    assert w.limited_by == "data"
    assert w.t_end == pytest.approx(t[-1])


def test_approach_axis_in_rotated_frame():
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        R = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        t = np.arange(0, 4, 1 / 480)
        xc = np.stack([0.03 * (t - 2) - 0.5, 0.0005 * t, np.zeros_like(t)], axis=1)
        xt = np.stack([np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)], axis=1)
        pc = xc @ R.T + rng.normal(scale=5e-4, size=xc.shape) + 3.0
        pt = xt @ R.T + rng.normal(scale=5e-4, size=xt.shape) + 3.0
        ax, info = approach_axis(t, pc, t, pt, 2.0)
        assert float(ax @ R[:, 0]) > 0.9999
        assert info["separation_m"] == pytest.approx(0.5, abs=0.01)


def test_body_velocities_pre_post():
    rng = np.random.default_rng(5)
    t = np.arange(0, 10, 1 / 480)
    v0, vf = 0.03, 0.008
    s = np.where(t < 5, v0 * (t - 5), vf * (t - 5.5) + v0 * 0.25)
    s = np.where((t >= 5) & (t < 5.5), v0 * (t - 5) - 0.5 * (v0 - vf) / 0.5 * (t - 5) ** 2, s)
    pos = np.stack([s, np.zeros_like(s), np.zeros_like(s)], axis=1)
    pos = pos + rng.normal(scale=5e-4, size=pos.shape)
    bk = body_velocities(
        t, pos, np.array([1.0, 0.0, 0.0]), impact_start=5.0, impact_end=5.5, margin_s=0.05
    )
    assert abs(bk.pre.fit.slope - v0) < 4 * bk.pre.fit.slope_stderr
    assert abs(bk.post.fit.slope - vf) < 4 * bk.post.fit.slope_stderr
    assert bk.pre.t_end < 5.0 and bk.post.t_start > 5.5
    assert math.isfinite(bk.pre.fit.slope_stderr)


def test_step_evidence_excludes_a_step_a_clean_window_cannot_hide():
    rng = np.random.default_rng(2)
    t = np.arange(0.05, 5.0, 1 / 480)
    s = 0.004 * t + rng.normal(0, 0.4e-3, t.size)
    # a 1 mm/s step at the anchor: the first 0.3 s already show it is not there
    assert step_evidence(t, s, 0.0, 1e-3) < 0.05
    # one far below the noise of any stretch: no evidence either way
    assert 0.5 < step_evidence(t, s, 0.0, 1e-6) < 2.0


@pytest.mark.parametrize("pre", [False, True])
def test_step_evidence_favours_a_hidden_step_of_the_right_size(pre):
    rng = np.random.default_rng(4)
    dv, t_step = 1e-3, 0.5
    if pre:
        t = np.arange(-5.0, -0.05, 1 / 480)
        v = np.where(t > -t_step, 0.004, 0.004 - dv)  # true at the anchor: 0.004
        anchor = 0.0
    else:
        t = np.arange(0.05, 5.0, 1 / 480)
        v = np.where(t < t_step, 0.004, 0.004 + dv)
        anchor = 0.0
    s = np.cumsum(v) / 480 + rng.normal(0, 0.4e-3, t.size)
    line = np.polyfit(t, s, 1)[0]
    shift = line - 0.004  # what the line is off by at the anchor
    right = step_evidence(t, s, anchor, shift)
    wrong = step_evidence(t, s, anchor, -shift)
    assert right > 1.0
    assert right > 100 * wrong


def test_step_evidence_equals_the_constrained_fits_one_by_one():
    # the cumulative-sum pass against a least-squares fit per candidate instant (numpy)
    rng = np.random.default_rng(9)
    t = np.arange(0.05, 1.5, 1 / 120)
    v = np.where(t < 0.3, 0.004, 0.0048)
    s = np.cumsum(v) / 120 + rng.normal(0, 0.3e-3, t.size)
    anchor, shift = 0.0, 6e-4
    x = (t - t[0]) / (t[-1] - t[0])
    span = t[-1] - t[0]
    line = np.linalg.lstsq(np.column_stack([np.ones_like(x), x]), s, rcond=None)
    r = s - np.column_stack([np.ones_like(x), x]) @ line[0]
    rc = r - r.mean()
    rho = float((rc[1:] * rc[:-1]).sum() / (rc * rc).sum())
    noise2 = float(r @ r) / (x.size - 2) * ((1 + rho) / (1 - rho) if rho > 0 else 1.0)
    slope = line[0][1] - shift * span  # the slope the hypothesis fixes, x units
    e = []
    for j in range(3, x.size - 3):
        h = np.maximum(x - x[j], 0.0)
        y = s - slope * x
        A = np.column_stack([np.ones_like(x), h])
        res = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
        e.append(-0.5 * (float(res @ res) - float(r @ r)) / noise2)
    brute = float(np.mean(np.exp(np.asarray(e))))
    assert step_evidence(t, s, anchor, shift) == pytest.approx(brute, rel=1e-6)
