"""The testbed twin: its truth is self-consistent and its data show what the truth says."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dockfit.errors import ParameterError
from dockfit.params import Params
from dockfit.sim.twin import make_twin, record_twin, write_mcap

A3 = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, p=0.002, d_dc=0.0103, t_d=1.5)
LINEAR = Params(m_c=19.2, m_t=17.15, m_pt=0.003, k_c=350.0, d_dc=0.0103, t_d=1.5)


def _line(t, x):
    A = np.column_stack([np.ones_like(t), t])
    return np.linalg.lstsq(A, x, rcond=None)[0][1]


@pytest.mark.parametrize(
    ("params", "u0", "drift", "seed", "hz"),
    [(A3, 0.038, 0.0, 1, 960), (A3, 0.019, 0.003, 2, 480), (LINEAR, 0.025, -0.002, 3, 960)],
)
def test_truth_matches_the_data(params, u0, drift, seed, hz):
    tw = make_twin(
        params, u0, seed=seed, duration_s=10.0, mocap_hz=hz, ft_hz=2000, target_drift_mps=drift
    )
    tr = tw.truth
    m_c, m_t, m_pt = params.m_c, params.m_t, params.m_pt
    # definitions and momentum (Chaser side = base + tip)
    assert tr["u_rel_0"] == pytest.approx(tr["xdot_c_0"] - tr["xdot_t_0"])
    assert tr["u_rel_f"] == pytest.approx(tr["xdot_t_f"] - tr["xdot_c_f"])
    assert tr["restitution"] == pytest.approx(tr["u_rel_f"] / tr["u_rel_0"])
    p0 = (m_c + m_pt) * tr["xdot_c_0"] + m_t * tr["xdot_t_0"]
    p1 = (m_c + m_pt) * tr["xdot_c_f"] + m_t * tr["xdot_t_f"]
    assert p1 == pytest.approx(p0, rel=1e-9, abs=1e-12)
    assert 0 < tr["restitution"] < 1
    assert tr["impact_end_ns"] - tr["impact_start_ns"] == pytest.approx(tr["t_imp"] * 1e9, abs=2)
    if tr["t_tot"] is not None:
        assert tr["t_tot"] == pytest.approx(tr["t_en"] + tr["t_imp"] + tr["t_ex"])
        assert tr["docked"] == (tr["t_tot"] >= params.t_d)
    # the rotation is orthonormal and the axis is its first column
    R = np.array(tr["rotation"])
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    e = np.array(tr["axis"])
    # velocities in the free-flight windows, projected on the axis, match the truth
    t0, t1 = tr["impact_start_ns"], tr["impact_end_ns"]
    off = tr["t_thrusters_off_ns"]
    for s, k0, kf in ((tw.chaser, "xdot_c_0", "xdot_c_f"), (tw.target, "xdot_t_0", "xdot_t_f")):
        ok = np.isfinite(s.position_m).all(axis=1)
        t = (s.t_ns[ok] - t0) / 1e9
        x = s.position_m[ok] @ e
        pre = (s.t_ns[ok] > off + 1e8) & (s.t_ns[ok] < t0 - 5e7)
        post = (s.t_ns[ok] > t1 + 1e8) & (s.t_ns[ok] < t1 + 3e9)
        noise = tr["mocap_noise_m"]
        tol = 6 * noise * np.sqrt(12 / pre.sum()) / (t[pre].max() - t[pre].min()) + 2e-5
        assert _line(t[pre], x[pre]) == pytest.approx(tr[k0], abs=tol)
        assert _line(t[post], x[post]) == pytest.approx(tr[kf], abs=tol + 1e-4)
    # the F/T trace: bias-free sensor z is ft_sign times the probe force, with a peak
    f = tw.wrench.force_n - np.array(tr["ft_bias_n"])
    k = int(np.argmax(np.abs(f[:, 2])))
    assert np.sign(f[k, 2]) == tr["ft_sign"]
    assert abs(f[k, 2]) == pytest.approx(tr["peak_probe_force"], rel=0.1, abs=5 * tr["ft_noise_n"])
    tk = tw.wrench.t_ns[k]
    assert t0 <= tk <= t1
    # dropouts and untracked samples exist, away from the impact
    assert len(tw.chaser) < 10.0 * hz
    assert (~np.isfinite(tw.chaser.position_m).all(axis=1)).sum() >= 1
    near = (tw.chaser.t_ns > t0 - 2e8) & (tw.chaser.t_ns < t1 + 2e8)
    assert np.isfinite(tw.chaser.position_m[near]).all()
    assert np.all(np.diff(tw.chaser.t_ns) > 0) and np.all(tw.chaser.log_ns >= tw.chaser.t_ns)


def test_same_seed_same_run_and_different_seed_differs():
    a = make_twin(A3, 0.03, seed=4, duration_s=6.0, mocap_hz=480, ft_hz=1000)
    b = make_twin(A3, 0.03, seed=4, duration_s=6.0, mocap_hz=480, ft_hz=1000)
    c = make_twin(A3, 0.03, seed=5, duration_s=6.0, mocap_hz=480, ft_hz=1000)
    np.testing.assert_array_equal(a.chaser.position_m, b.chaser.position_m)
    assert a.truth == b.truth
    assert a.truth["rotation"] != c.truth["rotation"]


def test_rotation_matrix_and_errors():
    R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    tw = make_twin(
        A3, 0.03, seed=1, duration_s=6.0, mocap_hz=480, ft_hz=1000, rotation=R, offset_m=np.zeros(3)
    )
    np.testing.assert_allclose(tw.truth["axis"], [0, 1, 0], atol=1e-15)
    with pytest.raises(ParameterError):
        make_twin(A3, -0.03, seed=1)
    with pytest.raises(ParameterError):
        make_twin(A3, 0.03, seed=1, rotation=np.ones((3, 3)))
    with pytest.raises(ParameterError, match="too short"):
        make_twin(A3, 0.03, seed=1, duration_s=2.5)


def test_record_twin_writes_files(tmp_path):
    truth = record_twin(
        A3,
        0.025,
        mode="passive",
        mcap_path=tmp_path / "r.mcap",
        csv_dir=tmp_path / "csv",
        seed=3,
        duration_s=6.0,
        mocap_hz=480,
        ft_hz=1000,
    )
    for f in truth["files"]:
        assert (tmp_path / f).exists() or __import__("os").path.exists(f)
    on_disk = json.loads((tmp_path / "r.truth.json").read_text())
    assert on_disk["u_rel_f"] == pytest.approx(truth["u_rel_f"])
    assert (tmp_path / "csv" / "run.truth.json").exists()
    # no temporary files are left behind
    assert not list(tmp_path.rglob("*.part"))


def test_impedance_mode_twin(tmp_path):
    p = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_c=147.0)
    tw = make_twin(
        p,
        0.038,
        seed=2,
        mode="impedance",
        duration_s=6.0,
        mocap_hz=480,
        ft_hz=1000,
        k_f=147.0192,
        b_f=1.32833,
    )
    assert tw.truth["mode"] == "impedance"
    assert 0.5 < tw.truth["t_imp"] < 1.2
    write_mcap(tw, tmp_path / "imp.mcap")


def test_untracked_dropped_in_mcap(tmp_path):
    from dockfit.io.mcap import open_mcap

    tw = make_twin(A3, 0.03, seed=8, duration_s=6.0, mocap_hz=480, ft_hz=1000)
    rec = open_mcap(write_mcap(tw, tmp_path / "d.mcap", untracked="drop"))
    assert not any("NaN" in w for w in rec.warnings)
    ok = np.isfinite(tw.chaser.position_m).all(axis=1)
    np.testing.assert_array_equal(rec.chaser.t_ns, tw.chaser.t_ns[ok])


def test_ft_bias_drift_option():
    """The drift is a ramp on the sensor's z channel only, from 0 at the start; the default
    (0) leaves the run unchanged."""
    kw = {"seed": 4, "duration_s": 6.0, "mocap_hz": 240, "ft_hz": 1000}
    base = make_twin(A3, 0.03, **kw)
    same = make_twin(A3, 0.03, ft_bias_drift_n_per_s=0.0, **kw)
    np.testing.assert_array_equal(base.wrench.force_n, same.wrench.force_n)
    assert "ft_bias_drift_n_per_s" not in same.truth
    tw = make_twin(A3, 0.03, ft_bias_drift_n_per_s=0.2, **kw)
    d = tw.wrench.force_n - base.wrench.force_n
    np.testing.assert_array_equal(d[:, :2], 0.0)
    t = np.arange(len(d)) / 1000.0
    np.testing.assert_allclose(d[:, 2], 0.2 * t, atol=2**-10)  # forces are quantised to 1 mN
    assert tw.truth["ft_bias_drift_n_per_s"] == 0.2
    np.testing.assert_array_equal(tw.chaser.position_m, base.chaser.position_m)
    with pytest.raises(ParameterError, match="ft_bias_drift_n_per_s"):
        make_twin(A3, 0.03, ft_bias_drift_n_per_s=float("nan"), **kw)


def test_csv_run_replaces_the_folder_whole(tmp_path):
    """write_csv_run over a previous run swaps the whole folder (no stale files, nothing
    left beside it) and refuses a folder holding other files."""
    from dockfit.errors import OutputError
    from dockfit.sim.twin import write_csv_run

    kw = {"duration_s": 6.0, "mocap_hz": 240, "ft_hz": 1000}
    old, new = make_twin(A3, 0.03, seed=1, **kw), make_twin(A3, 0.03, seed=2, **kw)
    out = tmp_path / "run"
    write_csv_run(old, out, wrench_format="plain")
    ref = tmp_path / "ref"
    write_csv_run(new, ref, write_truth=False)
    manifest = write_csv_run(new, out, write_truth=False)
    assert manifest == out / "run.toml"
    # run.truth.json of the old run is gone: the folder is the new run, not a mixture
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in ref.iterdir())
    for p in ref.iterdir():
        assert (out / p.name).read_bytes() == p.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref", "run"]
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"notes\.txt"):
        write_csv_run(old, out)
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "ft.csv").read_bytes() == (ref / "ft.csv").read_bytes()
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        write_csv_run(old, tmp_path / "file")
