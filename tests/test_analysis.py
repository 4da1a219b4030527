"""Acceptance of ``dockfit.analysis.analyze`` against the testbed twin's ground truth.

A session fixture generates 24 twin recordings across the range of the issue (k_c / k_cp
130-400 N/m, u0 15-40 mm/s, m_c 19-23 kg, m_t 15-17.2 kg, linear and pretensioned springs,
mocap noise up to 0.5 mm, F/T noise up to 0.05 N, random yaw and full 3-D frame rotations,
Target drift), writes each as MCAP, reads it back with ``open_recording`` and analyses it.
The accuracy and the coverage of the standard errors are asserted and printed (``-s``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dockfit.analysis import SPEC_KEYS, analyze
from dockfit.errors import AnalysisError, NoImpactError
from dockfit.io import open_recording
from dockfit.io.recording import PoseSeries, Recording, WrenchSeries
from dockfit.params import Params
from dockfit.twin.mcap_writer import write_mcap
from dockfit.twin.recording import (
    ApproachConfig,
    ForceSensorConfig,
    LabFrame,
    MocapConfig,
    make_twin,
)

VEL_KEYS = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f")
N_RUNS = 24


def _random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _case(i, rng):
    k = float(rng.uniform(130, 400))
    p = 0.0 if i % 2 == 0 else float(rng.choice([0.001, 0.002, 0.003]))
    params = Params(
        m_c=float(rng.uniform(19, 23)),
        m_t=float(rng.uniform(15, 17.2)),
        m_pt=0.003,
        k_cp=k,
        p=p,
        d_dc=float(rng.uniform(0.015, 0.03)),
        t_d=1.5,
    )
    # drawn in this order (the cases depend on it)
    ft_hz = float(rng.choice([1000.0, 2000.0, 3000.0]))
    mocap_noise_m = float(rng.uniform(0.2e-3, 0.5e-3))
    ft_noise_n = float(rng.uniform(0.01, 0.05))
    drift = float(rng.uniform(-2e-3, 2e-3)) if i % 4 else 0.0
    rotation = _random_rotation(rng) if i % 5 == 0 else None
    ft_sign = int(rng.choice([-1, 1]))
    kw = dict(
        seed=1000 + i,
        mocap=MocapConfig(rate_hz=480.0 if i % 3 else 960.0, noise_m=mocap_noise_m),
        ft=ForceSensorConfig(rate_hz=ft_hz, noise_n=ft_noise_n, sign=ft_sign),
        frame=LabFrame(rotation=rotation),
        approach=ApproachConfig(duration_s=14.0, target_drift_mps=drift),
    )
    return params, float(rng.uniform(0.015, 0.040)), kw


@pytest.fixture(scope="session")
def twin_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("twins")
    rng = np.random.default_rng(20261213)
    runs = []
    for i in range(N_RUNS):
        params, u0, kw = _case(i, rng)
        tw = make_twin(params, u0, **kw)
        path = write_mcap(tw, root / f"run{i:02d}.mcap")
        rec = open_recording(str(path))
        res = analyze(rec)
        runs.append((tw.truth, res.to_dict(), res, path))
    return runs


def _tol_vel(truth):
    return max(0.01 * abs(truth), 1e-4)


def test_keys_are_the_spec(twin_runs):
    _, d, _, _ = twin_runs[0]
    for k in (*SPEC_KEYS, "stderr", "theory", "warnings"):
        assert k in d
    assert set(d["stderr"]) == set(SPEC_KEYS)
    assert isinstance(d["impact_start_ns"], int) and isinstance(d["impact_end_ns"], int)
    assert d["theory"]["t_imp"] is not None and d["theory"]["t_imp"] > 0


def test_velocities_within_1_percent(twin_runs):
    for truth, d, _, path in twin_runs:
        for k in VEL_KEYS:
            assert abs(d[k] - truth[k]) < _tol_vel(truth[k]), (path.name, k, d[k], truth[k])
        assert d["restitution"] == pytest.approx(truth["restitution"], rel=0.02)


def test_impact_time_and_start(twin_runs):
    for truth, d, _, path in twin_runs:
        assert abs(d["t_imp"] - truth["t_imp"]) < 0.02 * truth["t_imp"], path.name
        assert abs(d["impact_start_ns"] - truth["impact_start_ns"]) < 10e6, path.name
        assert abs(d["impact_end_ns"] - truth["impact_end_ns"]) < 20e6, path.name


def test_total_time_and_verdict(twin_runs):
    for truth, d, _, path in twin_runs:
        assert abs(d["t_tot"] - truth["t_tot"]) < 0.03 * truth["t_tot"], path.name
        assert d["t_en"] == pytest.approx(truth["t_en"], rel=0.01)
        assert d["docked"] == truth["docked"] or abs(truth["t_tot"] - 1.5) < 0.02


def test_axis_matches_truth(twin_runs):
    for truth, d, _, _ in twin_runs:
        assert float(np.dot(d["axis"], truth["axis"])) > 0.9999


def test_model_beats_threshold(twin_runs):
    e_model = [abs(d["t_imp"] - t["t_imp"]) for t, d, _, _ in twin_runs]
    e_thr = [abs(d["t_imp_threshold"] - t["t_imp"]) for t, d, _, _ in twin_runs]
    s_model = [abs(d["impact_start_ns"] - t["impact_start_ns"]) for t, d, _, _ in twin_runs]
    s_thr = [
        abs(d["impact"]["threshold_start_ns"] - t["impact_start_ns"]) for t, d, _, _ in twin_runs
    ]
    print(
        f"\nmean |t_imp error|: model {np.mean(e_model) * 1e3:.3f} ms, "
        f"threshold {np.mean(e_thr) * 1e3:.3f} ms; mean |start error|: model "
        f"{np.mean(s_model) / 1e6:.3f} ms, threshold {np.mean(s_thr) / 1e6:.3f} ms"
    )
    assert np.mean(e_model) < np.mean(e_thr)
    assert np.mean(s_model) < np.mean(s_thr)


def test_stderr_coverage(twin_runs):
    keys = (*VEL_KEYS, "restitution", "t_imp", "t_tot", "impact_start_ns")
    cover = {}
    zs_all = []
    for k in keys:
        zs = []
        for truth, d, _, _ in twin_runs:
            se = d["stderr"][k]
            assert se is not None and se > 0 and math.isfinite(se), k
            zs.append((d[k] - truth[k]) / se)
        zs = np.abs(np.array(zs))
        zs_all.extend(zs.tolist())
        cover[k] = float(np.mean(zs < 2))
    total = float(np.mean(np.array(zs_all) < 2))
    print("\nstderr coverage (|est - truth| < 2 sigma):")
    for k, c in cover.items():
        print(f"  {k:16s} {c:.2f}")
    print(f"  {'all':16s} {total:.2f}  (n = {len(zs_all)})")
    assert total >= 0.85
    assert min(cover.values()) >= 0.7
    # errors are not absurdly conservative either
    assert float(np.mean(np.array(zs_all) < 0.5)) < 0.75


def test_analysis_object_api(twin_runs):
    _, _, res, _ = twin_runs[1]
    text = res.fit_report()
    assert "t_imp" in text and "window" in text
    s = res.summary()
    assert s["quantities"]["u_rel_0"]["value"] == res.measured.u_rel_0
    html = res._repr_html_()
    assert "<table>" in html
    assert res.to_dict()["t_imp"] == res.measured.t_imp
    with pytest.raises(TypeError):
        res["t_imp"]  # no access by string key: the fields are typed


def _rec_from(res):
    rec = res.recording
    return rec


def test_mm_declared_as_m_is_an_error(twin_runs):
    _, _, res, _ = twin_runs[2]
    rec = _rec_from(res)
    bad = Recording(
        chaser=PoseSeries(rec.chaser.t_ns, rec.chaser.position_m * 1000.0),
        target=PoseSeries(rec.target.t_ns, rec.target.position_m * 1000.0),
        wrench=rec.wrench,
        params=rec.params,
    )
    with pytest.raises(AnalysisError, match="mm"):
        analyze(bad)


def test_no_impact_is_an_error(twin_runs):
    _, _, res, _ = twin_runs[3]
    rec = _rec_from(res)
    w = rec.wrench
    quiet = WrenchSeries(w.t_ns, np.tile(np.median(w.force_n, axis=0), (len(w), 1)))
    rng = np.random.default_rng(0)
    quiet.force_n = quiet.force_n + rng.normal(scale=0.05, size=quiet.force_n.shape)
    with pytest.raises(NoImpactError, match="no impact found"):
        analyze(Recording(rec.chaser, rec.target, quiet, params=rec.params))


def test_too_few_samples_is_an_error(twin_runs):
    _, _, res, _ = twin_runs[4]
    rec = _rec_from(res)
    start = res.measured.impact_start_ns
    m = rec.chaser.t_ns > start - int(0.03e9)  # nothing before the impact
    short = Recording(
        PoseSeries(rec.chaser.t_ns[m], rec.chaser.position_m[m]), rec.target, rec.wrench
    )
    with pytest.raises(AnalysisError):
        analyze(short)


def test_without_d_dc_times_are_null(twin_runs):
    _, _, res, _ = twin_runs[5]
    rec = _rec_from(res)
    p = Params(m_c=rec.params.m_c, m_t=rec.params.m_t)
    d = analyze(rec, p).to_dict()
    assert d["t_en"] is None and d["t_ex"] is None and d["t_tot"] is None
    assert d["docked"] is None
    assert d["theory"]["t_imp"] is None and "missing" in d["theory"]
    assert d["u_rel_0"] == pytest.approx(res.measured.u_rel_0)


@pytest.fixture(scope="session")
def format_triples(tmp_path_factory):
    """The same twin runs as MCAP, CSV with the ATI export and CSV with a plain wrench file
    on an unsynchronised clock."""
    from dockfit.twin.csv_writer import write_csv_run

    root = tmp_path_factory.mktemp("formats")
    rng = np.random.default_rng(77)
    out = []
    for i in range(3):
        params, u0, kw = _case(i + 1, rng)
        kw["frame"] = LabFrame()
        tw = make_twin(params, u0, **kw)
        paths = {
            "mcap": write_mcap(tw, root / f"r{i}" / "run.mcap"),
            "ati": write_csv_run(tw, root / f"r{i}" / "ati", wrench_format="ati"),
            "plain": write_csv_run(
                tw,
                root / f"r{i}" / "plain",
                wrench_format="plain",
                clock_offset_s=float(rng.uniform(-5, 5)),
            ),
        }
        res = {}
        for name, path in paths.items():
            rec = open_recording(str(path))
            res[name] = (rec, analyze(rec).to_dict())
        out.append((tw.truth, res))
    return out


def test_csv_runs_match_mcap(format_triples):
    for truth, res in format_triples:
        _, m = res["mcap"]
        for name in ("ati", "plain"):
            rec, c = res[name]
            assert rec.clock_offset_ns is not None  # unsynchronised: estimated and reported
            assert c["clock_offset_ns"] == rec.clock_offset_ns
            for k in (*VEL_KEYS, "restitution", "t_imp", "t_tot"):
                sig = math.hypot(m["stderr"][k], c["stderr"][k])
                # same samples, different file formats: far inside the standard errors
                assert abs(c[k] - m[k]) < 0.3 * sig, (name, k, c[k], m[k], sig)
            # the contact start on the pose clock depends on the estimated clock offset
            d_start = abs(c["impact_start_ns"] - m["impact_start_ns"])
            assert d_start < 3 * c["stderr"]["impact_start_ns"] + 1e6, (name, d_start)
            assert abs(c["impact_start_ns"] - truth["impact_start_ns"]) < 10e6


def test_cog_height_offset_removed_with_orientations(twin_runs):
    """Planar bodies rotate about the table normal: with the orientations, a height offset
    between the two CoMs (any lab rotation) does not tilt the approach axis."""
    for truth, _, res, _ in twin_runs[:10:3]:
        rec = res.recording
        R = np.asarray(truth["rotation"])
        up = R @ np.array([0.0, 0.0, 1.0])
        tg = rec.target
        raised = PoseSeries(tg.t_ns, tg.position_m + 0.08 * up, quat_wxyz=tg.quat_wxyz)
        d = analyze(Recording(rec.chaser, raised, rec.wrench, params=rec.params)).to_dict()
        assert d["plane_normal_from"] == "orientation"
        assert float(np.dot(d["axis"], truth["axis"])) > 0.99999
        for k in VEL_KEYS:
            assert abs(d[k] - truth[k]) < _tol_vel(truth[k]), k


def test_second_impact_ends_the_post_window(twin_runs):
    """A later pulse (second impact) changes the motion: the post-impact fits stop before
    it, the first impact is analysed and a warning says so."""
    truth, d0, res, _ = twin_runs[6]
    rec = res.recording
    t2_ns = truth["impact_end_ns"] + int(2.5e9)
    w = rec.wrench
    tau = (w.t_ns - t2_ns) * 1e-9
    pulse = np.where((tau > 0) & (tau < 0.3), 0.8 * np.sin(np.pi * tau / 0.3), 0.0)
    f_axis = np.asarray(d0["impact"]["force_axis"])
    F = w.force_n + pulse[:, None] * f_axis
    axis = np.asarray(truth["axis"])

    def kick(s, dv):
        dt = np.clip((s.t_ns - t2_ns) * 1e-9, 0, None)
        return PoseSeries(s.t_ns, s.position_m + (dv * dt)[:, None] * axis, quat_wxyz=s.quat_wxyz)

    rec2 = Recording(
        kick(rec.chaser, -0.004),
        kick(rec.target, 0.006),
        WrenchSeries(w.t_ns, F),
        params=rec.params,
    )
    r = analyze(rec2)
    d = r.to_dict()
    assert any("separate force pulses" in msg for msg in r.warnings)
    for k in VEL_KEYS:
        assert abs(d[k] - truth[k]) < _tol_vel(truth[k]), k
    assert d["windows_ns"]["target_post"][1] < t2_ns
    assert abs(d["t_imp"] - truth["t_imp"]) < 0.02 * truth["t_imp"]


def test_degenerate_recordings_raise_dockfit_errors(twin_runs):
    """Garbage in: only dockfit errors (one sentence) come out, never a traceback."""
    from dockfit.errors import DockfitError

    _, _, res, _ = twin_runs[7]
    rec = res.recording
    rng = np.random.default_rng(5)
    n = len(rec.chaser)
    cases = {
        "constant poses": Recording(
            PoseSeries(rec.chaser.t_ns, np.zeros((n, 3))),
            PoseSeries(rec.chaser.t_ns, np.zeros((n, 3))),
            rec.wrench,
        ),
        "random poses": Recording(
            PoseSeries(rec.chaser.t_ns, rng.normal(size=(n, 3))),
            PoseSeries(rec.chaser.t_ns, rng.normal(size=(n, 3))),
            rec.wrench,
        ),
        "all-NaN chaser": Recording(
            PoseSeries(rec.chaser.t_ns, np.full((n, 3), np.nan)), rec.target, rec.wrench
        ),
        "tiny wrench": Recording(
            rec.chaser, rec.target, WrenchSeries(rec.wrench.t_ns[:10], rec.wrench.force_n[:10])
        ),
        "wrench on another clock": Recording(
            rec.chaser,
            rec.target,
            WrenchSeries(rec.wrench.t_ns + int(3600e9), rec.wrench.force_n),
        ),
    }
    for name, bad in cases.items():
        with pytest.raises(DockfitError) as info:
            analyze(bad)
        msg = str(info.value)
        assert msg and "\n" not in msg, name


def test_swapped_topics_are_flagged(twin_runs):
    """Swapping the bodies is symmetric for the kinematics; the masses reveal it."""
    checked = 0
    for _truth, d, res, _ in twin_runs:
        rec = res.recording
        p = rec.params
        assert abs(d["momentum"]["relative_imbalance"]) < 0.01
        if abs(math.log(p.m_c / p.m_t)) < 0.1:
            continue
        assert not any("swapped" in w for w in d["warnings"])
        r = analyze(Recording(rec.target, rec.chaser, rec.wrench, params=p))
        assert any("swapped" in w for w in r.warnings)
        checked += 1
    assert checked >= 5


def test_hole_in_force_trace_at_impact_is_an_error(twin_runs):
    truth, _, res, _ = twin_runs[8]
    rec = res.recording
    w = rec.wrench
    s = truth["impact_start_ns"]
    keep = (w.t_ns < s + int(0.1e9)) | (w.t_ns > s + int(0.3e9))
    holed = WrenchSeries(w.t_ns[keep], w.force_n[keep])
    with pytest.raises(AnalysisError, match="gap"):
        analyze(Recording(rec.chaser, rec.target, holed, params=rec.params))
    # a few lost samples are harmless: used, with a warning
    keep = np.ones(len(w), dtype=bool)
    i0 = int(np.searchsorted(w.t_ns, s + int(0.2e9)))
    keep[i0 : i0 + 5] = False
    d = analyze(
        Recording(
            rec.chaser, rec.target, WrenchSeries(w.t_ns[keep], w.force_n[keep]), params=rec.params
        )
    ).to_dict()
    assert abs(d["t_imp"] - truth["t_imp"]) < 0.02 * truth["t_imp"]
    assert any("short gap" in m for m in d["warnings"])


def test_errors_on_damaged_files_say_so(twin_runs):
    _, _, res, _ = twin_runs[9]
    rec = res.recording
    w = rec.wrench
    quiet = WrenchSeries(w.t_ns, np.tile(np.median(w.force_n, axis=0), (len(w), 1)))
    rng = np.random.default_rng(1)
    quiet.force_n = quiet.force_n + rng.normal(scale=0.05, size=quiet.force_n.shape)
    cut = Recording(
        rec.chaser,
        rec.target,
        quiet,
        params=rec.params,
        warnings=["x.mcap: the file is truncated or damaged at byte 10 of 99"],
    )
    with pytest.raises(NoImpactError, match="truncated"):
        analyze(cut)


def test_m_declared_as_mm_is_an_error(twin_runs):
    _, _, res, _ = twin_runs[10]
    rec = res.recording
    small = Recording(
        chaser=PoseSeries(rec.chaser.t_ns, rec.chaser.position_m / 1000.0),
        target=PoseSeries(rec.target.t_ns, rec.target.position_m / 1000.0),
        wrench=rec.wrench,
        params=rec.params,
    )
    with pytest.raises(AnalysisError, match="millimetres"):
        analyze(small)


def test_plots_draw(twin_runs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure
    import matplotlib.pyplot as plt

    _, _, res, _ = twin_runs[11]
    assert type(res).plot_kinds() == ("pose", "force", "cross_axis", "force_deflection")
    for kind in type(res).plot_kinds():
        fig = res.plot(kind)
        assert isinstance(fig, matplotlib.figure.Figure)
        assert fig.axes[0].has_data()
        plt.close(fig)
        _, ax = plt.subplots()
        assert res.plot(kind, ax=ax) is ax.figure  # draws into the given axes
        assert ax.has_data()
        plt.close(ax.figure)
    # without orientations (PhaseSpace CSV without quaternions) the panel still draws
    rec = res.recording
    bare = Recording(
        PoseSeries(rec.chaser.t_ns, rec.chaser.position_m),
        PoseSeries(rec.target.t_ns, rec.target.position_m),
        rec.wrench,
        params=rec.params,
    )
    fig = analyze(bare).plot("cross_axis")
    assert fig.axes[0].has_data()
    plt.close(fig)


def test_typed_fields_are_the_spec_keys(twin_runs):
    """The typed records carry exactly the spec's keys, and the JSON is built from them."""
    from dataclasses import fields

    from dockfit.analysis import Measurements, StandardErrors

    assert tuple(f.name for f in fields(Measurements)) == SPEC_KEYS
    assert tuple(f.name for f in fields(StandardErrors)) == SPEC_KEYS
    _, d, res, _ = twin_runs[0]
    assert {k: d[k] for k in SPEC_KEYS} == res.measured.to_dict()
    assert d["stderr"] == res.stderr.to_dict()
    assert d["theory"] == res.theory.to_dict() and res.theory.computed
    assert d["axis"] == list(res.approach.axis)
    assert d["momentum"] == res.momentum.to_dict()
    assert [w.key for w in res.windows] == list(d["windows_ns"])
