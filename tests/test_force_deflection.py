"""The force-deflection fit ``F = P + k y + b y'`` against the testbed twin's truth.

Passive twins (the spring of §IV, with pretension p = 0-3 mm and k_cp 130-400 N/m) with
the twin's sensor errors (F/T bias, cross-coupling and noise, mocap noise 0.3 mm at
960 Hz, dropouts): the fitted preload step must be k_cp p within its uncertainty, and that
uncertainty small enough to mean something; the stiffness k_cp within its uncertainty and
a few %. Noise-free, the fit must reproduce the simulator's force law exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dockfit.analysis import analyze
from dockfit.analysis.force_deflection import GUARD_S, fit_force_deflection
from dockfit.errors import AnalysisError, DockfitError, NoImpactError
from dockfit.io.recording import PoseSeries, Recording, WrenchSeries
from dockfit.params import DEFAULT_K_I, Params
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin

#: (k_cp N/m, p m): every preload with two stiffnesses across the range.
CASES = [
    (130.0, 0.0),
    (220.0, 0.001),
    (310.0, 0.002),
    (400.0, 0.003),
    (400.0, 0.0),
    (310.0, 0.001),
    (220.0, 0.002),
    (130.0, 0.003),
]


def _twin(k_cp, p, seed, mocap=None, ft=None):
    """The passive twin (960 Hz mocap with 0.3 mm noise, F/T 2 kHz, 10 s) and its Recording;
    ``mocap`` / ``ft`` change those settings (dicts of the config fields)."""
    params = Params(m_c=21.0, m_t=16.0, m_pt=0.003, k_cp=k_cp, p=p, d_dc=0.02, t_d=1.5)
    tw = make_twin(
        params,
        0.03,
        seed=seed,
        mode="passive",
        mocap=MocapConfig(**{"rate_hz": 960.0, "noise_m": 0.3e-3, **(mocap or {})}),
        ft=ForceSensorConfig(**{"rate_hz": 2000.0, **(ft or {})}),
        approach=ApproachConfig(duration_s=10.0),
    )
    return tw, Recording(tw.chaser, tw.target, tw.wrench, params=params)


@pytest.fixture(scope="module")
def passive_runs():
    out = []
    for i, (k_cp, p) in enumerate(CASES):
        tw, rec = _twin(k_cp, p, 100 + i)
        out.append((k_cp, p, analyze(rec), tw))
    return out


def test_preload_step_is_k_cp_p_within_its_uncertainty(passive_runs):
    for k_cp, p, res, _ in passive_runs:
        fd = res.force_deflection
        assert fd is not None, res.force_deflection_error
        P = k_cp * p
        assert abs(fd.preload - P) < 3 * fd.preload_stderr, (k_cp, p, fd.summary())
        if p >= 1e-3:
            assert fd.preload_stderr < 0.3 * P, (k_cp, p, fd.summary())
            # the pretension length it implies is the spec's p
            assert abs(fd.pretension - p) < 3 * fd.pretension_stderr + 0.05 * p
        else:
            assert fd.preload_stderr < 0.05  # N: a linear spring shows no step


def test_stiffness_is_k_cp(passive_runs):
    rel = []
    for k_cp, p, res, _ in passive_runs:
        fd = res.force_deflection
        assert abs(fd.stiffness - k_cp) < 3 * fd.stiffness_stderr, (k_cp, p, fd.summary())
        assert fd.stiffness_stderr < 0.05 * k_cp, (k_cp, p, fd.summary())
        rel.append(abs(fd.stiffness / k_cp - 1))
    assert np.median(rel) < 0.03, rel
    assert max(rel) < 0.10, rel


def test_damping_is_plausible(passive_runs):
    """The probe damping b_c (eq. 20, critical for the tip) is the fitted b, loosely."""
    for k_cp, _p, res, _ in passive_runs:
        fd = res.force_deflection
        b_c = 2.0 * np.sqrt(0.003 * k_cp)
        assert abs(fd.damping - b_c) < 3 * fd.damping_stderr + 0.1 * b_c, fd.summary()


def test_standard_errors_are_not_absurdly_conservative(passive_runs):
    z = []
    for k_cp, _p, res, _ in passive_runs:
        fd = res.force_deflection
        z.append((fd.stiffness - k_cp) / fd.stiffness_stderr)
    assert np.median(np.abs(z)) > 0.2, z


def test_noise_free_twin_reproduces_the_simulator():
    """Without sensor noise the fit returns the simulator's force law: the spring k_cp in
    series with the contact k_i, its preload scaled alike, and b_c."""
    for k_cp, p in ((130.0, 0.002), (400.0, 0.003), (250.0, 0.0)):
        _, rec = _twin(
            k_cp,
            p,
            7,
            mocap={"noise_m": 1e-6, "quantize": False},
            ft={"noise_n": 1e-3, "quantize": False, "rate_hz": 7000.0},
        )
        fd = analyze(rec).force_deflection
        series = DEFAULT_K_I / (DEFAULT_K_I + k_cp)
        assert fd.stiffness == pytest.approx(k_cp * series, rel=2e-3), fd.summary()
        assert fd.preload == pytest.approx(k_cp * p * series, abs=2e-3), fd.summary()
        assert fd.damping == pytest.approx(2.0 * np.sqrt(0.003 * k_cp), rel=0.03), fd.summary()


def test_guards_leave_out_the_contact_edges(passive_runs):
    for _k, _p, res, _ in passive_runs:
        fd = res.force_deflection
        assert fd.guard_s >= GUARD_S
        assert fd.fit_start >= fd.contact_start + fd.guard_s
        assert fd.fit_end <= fd.contact_end - fd.guard_s
        t_edge = (fd.t < fd.contact_start + fd.guard_s) | (fd.t > fd.contact_end - fd.guard_s)
        assert not fd.used[t_edge].any() and fd.used[~t_edge].all()
        assert fd.n_force == int(fd.used.sum())
        # the deflection starts at zero and is positive through the contact
        assert abs(float(fd.y[0])) < 0.2e-3 and float(np.median(fd.y)) > 0


def test_json_keys(passive_runs):
    _, _, res, _ = passive_runs[2]
    d = res.to_dict()["force_deflection"]
    fd = res.force_deflection
    assert d["preload"] == fd.preload and d["preload_stderr"] == fd.preload_stderr
    assert d["stiffness"] == fd.stiffness and d["damping"] == fd.damping
    assert d["fit_start_ns"] == res.t_ref_ns + round(fd.fit_start * 1e9)
    assert res.measured.impact_start_ns < d["fit_start_ns"] < d["fit_end_ns"]
    assert d["fit_end_ns"] < res.measured.impact_end_ns
    assert d["n_force_samples"] == fd.n_force > 100
    assert np.allclose(np.diag(np.array(fd.covariance)) ** 0.5, [
        fd.preload_stderr, fd.stiffness_stderr, fd.damping_stderr
    ])  # fmt: skip


def test_drifting_bias_is_removed():
    """A slowly drifting F/T bias: the local baseline line is removed, not a constant."""
    _, rec = _twin(220.0, 0.002, 31, ft={"bias_drift_n_per_s": 0.2})
    res = analyze(rec)
    fd = res.force_deflection
    assert abs(fd.preload - 0.44) < 3 * fd.preload_stderr, fd.summary()
    assert abs(fd.stiffness - 220.0) < 3 * fd.stiffness_stderr, fd.summary()
    b_c = 2.0 * np.sqrt(0.003 * 220.0)
    assert abs(fd.damping - b_c) < 3 * fd.damping_stderr + 0.1 * b_c, fd.summary()
    # with the bias taken as constant the drift would bias P by about 5 sigma
    w = rec.wrench
    t = (w.t_ns - res.t_ref_ns) * 1e-9
    const = fit_force_deflection(
        t,
        res.impact.projected(w.force_n),
        res.chaser,
        res.target,
        (fd.contact_start, fd.contact_end),
        contact_stderr_s=(res.impact.start_stderr_s, res.impact.end_stderr_s),
    )
    assert abs(const.preload - 0.44) > 3 * const.preload_stderr


def test_clock_offset_uncertainty_widens_the_errors(passive_runs):
    _, _, res, _ = passive_runs[1]
    rec = res.recording
    w = rec.wrench
    t = (w.t_ns - res.t_ref_ns) * 1e-9
    f = res.impact.projected(w.force_n, w.t_ns)
    fd = res.force_deflection
    args = (t, f, res.chaser, res.target, (fd.contact_start, fd.contact_end))
    a = fit_force_deflection(*args)
    b = fit_force_deflection(*args, clock_stderr_s=2e-3)
    assert b.preload == a.preload and b.stiffness == a.stiffness
    assert b.damping_stderr > 1.5 * a.damping_stderr
    assert b.preload_stderr >= a.preload_stderr


def test_no_contact_is_a_dockfit_error(passive_runs):
    _, _, res, _ = passive_runs[0]
    rec = res.recording
    w = rec.wrench
    t = (w.t_ns - res.t_ref_ns) * 1e-9
    f = res.impact.projected(w.force_n, w.t_ns)
    with pytest.raises(NoImpactError, match="no F/T sample"):
        fit_force_deflection(t, f, res.chaser, res.target, (t[-1] + 1.0, t[-1] + 2.0))
    with pytest.raises(NoImpactError):
        fit_force_deflection(np.zeros(0), np.zeros(0), res.chaser, res.target, (1.0, 2.0))
    with pytest.raises(NoImpactError, match="no contact"):
        fit_force_deflection(t, f, res.chaser, res.target, (2.0, 2.0))
    fd = res.force_deflection
    with pytest.raises(AnalysisError, match="F/T samples"):  # too short for its guards
        fit_force_deflection(
            t, f, res.chaser, res.target, (fd.contact_start, fd.contact_start + 0.02)
        )
    # a run whose analysis holds no fit: the methods say why, never an empty figure
    none = dataclasses.replace(res, force_deflection=None, force_deflection_error="no poses")
    with pytest.raises(AnalysisError, match="no poses"):
        none.plot("force_deflection")
    assert none.to_dict()["force_deflection"] is None
    # an empty recording, or one without a contact, never gets that far
    empty_pose = PoseSeries(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    empty = Recording(
        empty_pose, empty_pose, WrenchSeries(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    )
    with pytest.raises(DockfitError):
        analyze(empty)
    quiet = WrenchSeries(w.t_ns, np.random.default_rng(0).normal(0.0, 0.05, (len(w), 3)))
    with pytest.raises(NoImpactError):
        analyze(Recording(rec.chaser, rec.target, quiet, params=rec.params))


def test_no_poses_in_the_contact_gives_a_warning_not_a_fit(passive_runs):
    """Partly usable data: a mocap dropout through the contact loses this fit only."""
    _, _, res, _ = passive_runs[3]
    rec = res.recording
    a, b = res.measured.impact_start_ns, res.measured.impact_end_ns
    keep = (rec.chaser.t_ns < a) | (rec.chaser.t_ns > b)
    ch = rec.chaser
    holed = PoseSeries(ch.t_ns[keep], ch.position_m[keep], quat_wxyz=ch.quat_wxyz[keep])
    r = analyze(Recording(holed, rec.target, rec.wrench, params=rec.params))
    assert r.force_deflection is None
    assert "Chaser pose samples during the contact" in (r.force_deflection_error or "")
    assert any(w.startswith("no force-deflection fit") for w in r.warnings)
    assert r.to_dict()["force_deflection"] is None
    assert r.measured.u_rel_0 == pytest.approx(res.measured.u_rel_0, rel=1e-3)
    with pytest.raises(AnalysisError, match="force-deflection"):
        r.plot("force_deflection")


def test_plot_draws_the_samples_and_the_model(passive_runs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure
    import matplotlib.pyplot as plt

    _, _, res, _ = passive_runs[3]
    fd = res.force_deflection
    fig = res.plot("force_deflection")
    assert isinstance(fig, matplotlib.figure.Figure)
    ax = fig.axes[0]
    model = [ln for ln in ax.get_lines() if ln.get_label().startswith("F = P")]
    assert len(model) == 1
    u = fd.used
    assert np.allclose(model[0].get_ydata(), fd.model(fd.y[u], fd.ydot[u]))
    assert np.allclose(model[0].get_xdata(), fd.y[u] * 1e3)  # mm
    plt.close(fig)
    _, ax2 = plt.subplots()
    assert res.plot("force_deflection", ax=ax2) is ax2.figure
    plt.close(ax2.figure)
