"""Issue #24, point 3: the momentum balance checks the four body velocities.

A touch so close to the impact that the stretch before it is within the noise cannot be
named from its window; the impact's momentum balance sees it. These tests hold
:func:`dockfit.analysis.momentum.momentum_balance` to its statistics (the residual's
standard error, with the velocities' correlated errors through a shared acceleration,
checked by Monte Carlo against the fits themselves) and the analysis to the twin's truth:
an unnamed touch is said in the warnings and every velocity's standard error covers its
error; untouched runs (level, tilted, dragged) keep their numbers.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from helpers.twins import analyze_twin

from dockfit.analysis import analyze
from dockfit.analysis.kinematics import fit_shared_accel
from dockfit.analysis.momentum import (
    MOMENTUM_REL,
    MOMENTUM_Z,
    MOMENTUM_Z_TOUCHED,
    momentum_balance,
)
from dockfit.io.recording import Recording
from dockfit.params import Params
from dockfit.twin.recording import MocapConfig, TouchConfig, make_twin

VEL = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f")
PARAMS = Params(m_c=21.0, m_t=16.0, m_pt=0.003, k_cp=250.0, p=0.0, d_dc=0.02, t_d=1.5)
_MOMENTUM = re.compile(r"^momentum is not conserved: .* is ([+-][0-9.]+) % of")
_TOUCHED = re.compile(r"^the (Chaser|Target) was touched about")


def _run(touches=(), *, seed=3, acc=(0.0, 0.0), drag=0.0, noise=0.4e-3, params=PARAMS):
    return analyze_twin(
        params, 0.03, seed=seed, noise=noise, acc=acc, drag=drag, touches=tuple(touches)
    )


def test_balanced_velocities_are_consistent():
    m_c, m_t = 21.0, 16.0
    v = (0.03, 0.004, 0.0, 0.0341)  # 21*(0.004-0.03) + 16*0.0341 = -0.0004: 0.07 %
    bal = momentum_balance(m_c, m_t, v, (1e-5,) * 4, contact_s=0.4)
    assert bal.consistent
    assert bal.extra_stderr == (0.0, 0.0, 0.0, 0.0)
    assert bal.residual == pytest.approx(21 * (0.004 - 0.03) + 16 * 0.0341)
    assert bal.residual_stderr == pytest.approx(math.sqrt(2 * 21**2 + 2 * 16**2) * 1e-5)


def test_an_off_velocity_fails_the_balance_and_widens_every_error():
    m_c, m_t = 21.0, 16.0
    good = (0.03, 0.004, 0.0, 21 * 0.026 / 16)
    off = (good[0], good[1] + 1e-3, good[2], good[3])  # the Chaser's after velocity
    bal = momentum_balance(m_c, m_t, off, (1e-5,) * 4, contact_s=0.4)
    assert not bal.consistent
    assert bal.residual == pytest.approx(21e-3)
    assert bal.extra_stderr == pytest.approx((1e-3, 1e-3, 21e-3 / 16, 21e-3 / 16))


def test_the_thresholds_are_both_needed():
    m_c, m_t = 21.0, 16.0
    good = (0.03, 0.004, 0.0, 21 * 0.026 / 16)
    # far beyond its standard error, but within a weighing error
    small = (good[0], good[1] + 0.5 * MOMENTUM_REL * 0.026, good[2], good[3])
    assert momentum_balance(m_c, m_t, small, (1e-7,) * 4, contact_s=0.4).consistent
    # beyond the relative threshold, but within the noise
    big = (good[0], good[1] + 3 * MOMENTUM_REL * 0.026, good[2], good[3])
    assert momentum_balance(m_c, m_t, big, (1e-3,) * 4, contact_s=0.4).consistent
    assert not momentum_balance(m_c, m_t, big, (1e-6,) * 4, contact_s=0.4).consistent


def test_a_named_touch_lowers_the_threshold():
    m_c, m_t = 21.0, 16.0
    good = (0.03, 0.004, 0.0, 21 * 0.026 / 16)
    # 4 sigma off (sigma_R = m_c * 1e-4 from the Chaser's after velocity alone)
    off = (good[0], good[1] + 4e-4, good[2], good[3])
    se = (0.0, 1e-4, 0.0, 0.0)
    assert momentum_balance(m_c, m_t, off, se, contact_s=0.4).consistent
    assert MOMENTUM_Z_TOUCHED < 4 < MOMENTUM_Z
    bal = momentum_balance(m_c, m_t, off, se, contact_s=0.4, z_limit=MOMENTUM_Z_TOUCHED)
    assert not bal.consistent
    assert bal.z == pytest.approx(4.0)


def test_the_tables_impulse_during_the_contact_is_allowed_for():
    m_c, m_t, a, tau = 21.0, 16.0, 3e-4, 0.5
    good = (0.03, 0.004, 0.0, 21 * 0.026 / 16)
    tilted = (good[0], good[1] + a * tau, good[2], good[3] + a * tau)
    assert not momentum_balance(m_c, m_t, tilted, (1e-6,) * 4, contact_s=tau).consistent
    bal = momentum_balance(m_c, m_t, tilted, (1e-6,) * 4, contact_s=tau, accel=a)
    assert bal.consistent
    assert abs(bal.residual) < 1e-12


def _segments(rng, a, noise, rate=480.0):
    """Four free-flight stretches that conserve momentum, on a table accelerating by a."""
    m_c, m_t, tau = 21.0, 16.0, 0.4
    vc0, vcf, vt0 = 0.03, 0.004, 0.0
    vtf = (m_c * (vc0 - vcf) + (m_c + m_t) * a * tau) / m_t
    # positions: the Chaser's and the Target's windows before [-4, -0.05] s of the contact's
    # start (t = 0) and after [tau + 0.05, tau + 5] s
    out, truth = [], (vc0, vcf, vt0, vtf)
    for k, v in enumerate(truth):
        pre = k in (0, 2)
        t = np.arange(-4.0, -0.05, 1 / rate) if pre else np.arange(tau + 0.05, tau + 5.0, 1 / rate)
        anchor = 0.0 if pre else tau
        s = 0.1 * k + v * (t - anchor) + 0.5 * a * (t - anchor) ** 2
        out.append((t, s + rng.normal(0, noise, t.size), anchor))
    return out, truth, (m_c, m_t, tau)


def test_the_residuals_standard_error_holds_with_a_shared_acceleration():
    rng = np.random.default_rng(11)
    z, z_naive = [], []
    for _ in range(300):
        segs, _truth, (m_c, m_t, tau) = _segments(rng, 2e-4, 0.4e-3)
        fit = fit_shared_accel(segs)
        v = tuple(f.slope for f in fit.fits)
        se = tuple(f.slope_stderr for f in fit.fits)
        cov = tuple(f.accel_cov for f in fit.fits)
        bal = momentum_balance(
            m_c, m_t, v, se, contact_s=tau, accel=fit.accel, accel_stderr=fit.accel_stderr,
            accel_cov=cov,
        )  # fmt: skip
        z.append(bal.z)
        naive = momentum_balance(m_c, m_t, v, se, contact_s=tau, accel=fit.accel, accel_stderr=0.0)
        z_naive.append(naive.z)
    sd, sd_naive = float(np.std(z)), float(np.std(z_naive))
    # the correlated errors through the shared acceleration: the naive error is too small
    assert 0.85 < sd < 1.15, sd
    assert sd_naive > 1.5, sd_naive
    assert abs(float(np.mean(z))) < 0.2


@pytest.mark.parametrize(
    ("body", "time_s", "dv"),
    [
        ("target", 0.22, -1e-3),  # after the impact, too close to name
        ("target", -0.25, 1e-3),  # before it
        ("chaser", -0.22, -1.2e-3),
        ("chaser", 0.25, 0.5e-3),
    ],
)
def test_a_touch_too_close_to_name_fails_the_balance_and_is_covered(body, time_s, dv):
    truth, d = _run([TouchConfig(body, time_s, dv)])
    assert not any(_TOUCHED.match(w) for w in d["warnings"]), d["warnings"]
    msg = [w for w in d["warnings"] if _MOMENTUM.match(w)]
    assert len(msg) == 1, d["warnings"]
    assert d["momentum"]["consistent"] is False
    assert abs(d["momentum"]["z"]) > MOMENTUM_Z
    key = ("xdot_c_" if body == "chaser" else "xdot_t_") + ("f" if time_s > 0 else "0")
    # the touched velocity is off by the touch; its standard error now covers it
    assert abs(d[key] - truth[key]) > 0.6 * abs(dv)
    assert key in d["momentum"]["widened"], msg
    assert key in msg[0]
    for k in (*VEL, "u_rel_0", "u_rel_f"):
        assert abs(d[k] - truth[k]) < 1.5 * d["stderr"][k], (k, d[k], truth[k], d["stderr"][k])


@pytest.mark.parametrize(
    ("seed", "acc", "drag", "p"),
    [
        (3, (0.0, 0.0), 0.0, 0.0),
        (4, (0.0, 0.0), 0.0, 0.002),
        (5, (3e-4, 0.0), 0.0, 0.0),
        (6, (-2e-4, 2e-4), 0.0, 0.003),
        (7, (0.0, 0.0), 0.05, 0.0),
        (8, (2e-4, 0.0), 0.08, 0.0),
    ],
)
def test_untouched_runs_balance(seed, acc, drag, p):
    params = dataclasses.replace(PARAMS, p=p)
    _truth, d = _run(seed=seed, acc=acc, drag=drag, params=params)
    assert d["momentum"]["consistent"] is True, d["warnings"]
    assert not any(_MOMENTUM.match(w) for w in d["warnings"])
    assert abs(d["momentum"]["z"]) < MOMENTUM_Z


def test_the_windows_that_exclude_the_step_keep_their_errors():
    # a decisive case: the Chaser touched 0.22 s before the impact (seed 3)
    truth, d = _run([TouchConfig("chaser", -0.22, -1.2e-3)])
    assert d["momentum"]["widened"] == ["xdot_c_0"], d["warnings"]
    _, level = _run()
    for k in ("xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_f"):
        assert d["stderr"][k] < 2 * level["stderr"][k], k
        assert abs(d[k] - truth[k]) < 3 * d["stderr"][k], k
    assert d["stderr"]["u_rel_0"] > 0.8 * abs(d["u_rel_0"] - truth["u_rel_0"])


def test_wrong_masses_fail_the_balance_and_say_so():
    tw = make_twin(PARAMS, 0.03, seed=3, mocap=MocapConfig(rate_hz=960.0, noise_m=0.4e-3))
    rec = Recording(chaser=tw.chaser, target=tw.target, wrench=tw.wrench, params=tw.params)
    assert analyze(rec).momentum.consistent
    d = analyze(rec, dataclasses.replace(PARAMS, m_t=16.0 * 1.03)).to_dict()
    msg = [w for w in d["warnings"] if _MOMENTUM.match(w)]
    assert msg and "check m_c, m_t" in msg[0]
    assert "the windows cannot tell which" in msg[0]
    assert len(d["momentum"]["widened"]) == 4
    assert float(_MOMENTUM.match(msg[0]).group(1)) == pytest.approx(
        3.0, abs=0.3
    )  # m_t dv_t = m_c |dv_c|
