"""pandas faces of :class:`~dockfit.analysis.result.RunAnalysis`: columns, units, index, and
the round trip against the typed fields."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dockfit.analysis import SPEC_KEYS, analyze
from dockfit.errors import AnalysisError
from dockfit.io import open_recording
from dockfit.params import Params
from dockfit.twin.mcap_writer import write_mcap
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    params = Params(m_c=22.0, m_t=15.5, m_pt=0.003, k_cp=220.0, p=0.002, d_dc=0.02, t_d=1.5)
    tw = make_twin(
        params,
        0.028,
        seed=21,
        mocap=MocapConfig(rate_hz=480.0),
        ft=ForceSensorConfig(rate_hz=1000.0),
        approach=ApproachConfig(duration_s=12.0),
    )
    path = write_mcap(tw, tmp_path_factory.mktemp("pd") / "run.mcap")
    rec = open_recording(str(path))
    return analyze(rec), tw.truth, path


def test_one_row_with_values_and_standard_errors(run):
    res, _, _ = run
    df = res.to_pandas()
    assert df.shape[0] == 1
    assert df.index.name == "run" and df.index[0] == res.recording.source
    row = df.iloc[0]
    for k in SPEC_KEYS:
        assert k in df.columns
        v = getattr(res.measured, k)
        if isinstance(v, bool):
            assert bool(row[k]) is v
        else:
            assert row[k] == v, k
        if k in ("t_d", "docked"):
            assert f"{k}_stderr" not in df.columns
        else:
            assert row[f"{k}_stderr"] == getattr(res.stderr, k), k
    # column order: each value followed by its standard error
    cols = list(df.columns)
    assert cols.index("u_rel_f_stderr") == cols.index("u_rel_f") + 1
    assert df["impact_start_ns"].dtype == np.int64
    assert str(df["docked"].dtype) == "boolean"
    fd = res.force_deflection
    assert row["preload"] == fd.preload and row["stiffness_stderr"] == fd.stiffness_stderr
    # the same numbers as the JSON
    d = res.to_dict()
    assert row["t_imp"] == d["t_imp"] and row["t_imp_stderr"] == d["stderr"]["t_imp"]
    assert row["preload"] == d["force_deflection"]["preload"]


def test_missing_values_are_nan(run):
    res, _, _ = run
    bare = analyze(res.recording, Params(m_c=22.0, m_t=15.5))
    row = bare.to_pandas().iloc[0]
    for k in ("t_en", "t_ex", "t_tot", "t_d", "t_en_stderr", "t_tot_stderr"):
        assert math.isnan(row[k]), k
    assert pd.isna(row["docked"])
    assert row["u_rel_0"] == bare.measured.u_rel_0
    # concatenating runs gives one table
    both = pd.concat([res.to_pandas(), bare.to_pandas()])
    assert both.shape == (2, res.to_pandas().shape[1])


def test_windows_table(run):
    res, _, _ = run
    df = res.to_pandas("windows")
    assert list(df.index) == [
        ("chaser", "pre"),
        ("chaser", "post"),
        ("target", "pre"),
        ("target", "post"),
    ]
    assert df.index.names == ["body", "side"]
    d = res.to_dict()
    for (body, side), row in df.iterrows():
        key = f"{body}_{side}"
        assert [row["start_ns"], row["end_ns"]] == d["windows_ns"][key]
        assert row["limited_by"] == d["window_limits"][key]
        assert row["n_used"] == d["n_samples"][key]
        bk = res.chaser if body == "chaser" else res.target
        w = bk.pre if side == "pre" else bk.post
        assert row["slope_m_s"] == w.fit.slope and row["slope_stderr_m_s"] == w.fit.slope_stderr
        assert row["noise_m"] == w.fit.sigma
        # seconds from the recording start, consistent with the ns stamps
        assert row["start_s"] == pytest.approx((row["start_ns"] - res.recording_start_ns) * 1e-9)
        assert 0 <= row["start_s"] < row["end_s"]
    assert df.loc[("chaser", "pre"), "slope_m_s"] == res.measured.xdot_c_0
    assert df.loc[("target", "post"), "slope_m_s"] == res.measured.xdot_t_f
    # pre windows end before the contact, post windows start after it
    t0, t1 = res.contact_s
    assert (df.xs("pre", level="side")["end_s"] < t0).all()
    assert (df.xs("post", level="side")["start_s"] > t1).all()


def test_pose_series_on_the_approach_axis(run):
    res, truth, _ = run
    df = res.to_pandas("poses")
    assert df.index.name == "t_s"
    assert list(df.columns) == [
        "t_ns",
        "chaser_along_m",
        "chaser_across_m",
        "target_along_m",
        "target_across_m",
    ]
    assert df["t_ns"].is_monotonic_increasing and df["t_ns"].dtype == np.int64
    assert np.allclose(df.index.to_numpy(), (df["t_ns"] - res.recording_start_ns) * 1e-9)
    ch = df["chaser_along_m"].dropna()
    assert ch.size == res.counts.chaser == res.chaser.s_m.size
    # the analysis' projected positions are these minus their mean
    assert np.allclose(ch.to_numpy() - ch.mean(), res.chaser.s_m, atol=1e-12)
    tg = df["target_along_m"].dropna()
    assert np.allclose(tg.to_numpy() - tg.mean(), res.target.s_m, atol=1e-12)
    # units: metres. At the contact the CoMs are the twin's 0.6 m apart along the axis
    t0 = res.contact_s[0]
    gap = np.interp(t0, tg.index, tg.to_numpy()) - np.interp(t0, ch.index, ch.to_numpy())
    assert gap == pytest.approx(0.6, abs=2e-3)
    # velocities from the table match the fits (m/s); cross-axis drift is small (mm/s)
    pre = ch[(ch.index > t0 - 1.0) & (ch.index < t0 - 0.1)]
    slope = np.polyfit(pre.index.to_numpy(), pre.to_numpy(), 1)[0]
    assert slope == pytest.approx(truth["xdot_c_0"], abs=1e-3)
    across = df["chaser_across_m"].dropna()
    assert float(np.ptp(across)) < 0.05


def test_force_series_on_the_ft_clock(run):
    res, _, _ = run
    df = res.to_pandas("force")
    assert df.index.name == "t_s"
    assert list(df.columns) == ["t_ns", "force_n", "model_force_n", "in_contact"]
    assert len(df) == res.counts.wrench
    assert np.allclose(df.index.to_numpy(), (df["t_ns"] - res.recording_start_ns) * 1e-9)
    contact = df[df["in_contact"]]
    assert contact["t_ns"].min() >= res.measured.impact_start_ns
    assert contact["t_ns"].max() <= res.measured.impact_end_ns
    # newtons: the peak is the impact's, the quiet trace sits at zero
    assert contact["force_n"].max() == pytest.approx(res.impact.peak_force_n, rel=0.2)
    quiet = df[~df["in_contact"]]["force_n"]
    assert abs(float(quiet.median())) < 3 * res.impact.noise_n
    assert np.array_equal(
        df["model_force_n"].to_numpy(), res.impact.model_force(df["t_ns"].to_numpy())
    )
    # the force-deflection fit used these very samples
    fd = res.force_deflection
    sel = (df.index >= res.seconds_from_start(fd._ns(fd.fit_start))) & (
        df.index <= res.seconds_from_start(fd._ns(fd.fit_end))
    )
    assert int(sel.sum()) == fd.n_force
    assert np.allclose(df["force_n"].to_numpy()[sel], fd.force[fd.used])


def test_series_need_the_recording(run):
    res, _, _ = run
    bare = dataclasses.replace(res, recording=None)
    with pytest.raises(AnalysisError, match="recording"):
        bare.to_pandas("poses")
    with pytest.raises(AnalysisError, match="recording"):
        bare.to_pandas("force")
    assert bare.to_pandas().shape[0] == 1  # the values need no recording
    assert bare.to_pandas("windows").shape[0] == 4


def test_analyze_and_json_load_no_pandas(run):
    _, _, path = run
    code = (
        "import sys, json\n"
        "import dockfit\n"
        "from dockfit.io import open_recording\n"
        f"r = dockfit.analyze(open_recording({str(path)!r}))\n"
        "json.dumps(r.to_dict(), default=str)\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('pandas', 'matplotlib', 'lmfit'))))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.strip().splitlines()[-1]) == []


def test_fit_windows_give_their_lines_in_the_projected_coordinates(run):
    """position_m + slope (t - t_ref_s) runs through poses_to_pandas's series in each window."""
    a, _, _ = run
    poses = a.to_pandas("poses")
    for (body, _side), w in a.to_pandas("windows").iterrows():
        inside = (poses.index >= w["start_s"]) & (poses.index <= w["end_s"])
        x = poses.loc[inside, f"{body}_along_m"].to_numpy()
        t = poses.index[inside].to_numpy()
        ok = np.isfinite(x)
        res = x[ok] - (w["position_m"] + w["slope_m_s"] * (t[ok] - w["t_ref_s"]))
        assert abs(np.mean(res)) < 3 * w["noise_m"] / np.sqrt(ok.sum()) + 1e-9
        assert np.median(np.abs(res)) < 2 * w["noise_m"]
        assert w["start_s"] <= w["t_ref_s"] <= w["end_s"]
        assert 0 < w["position_stderr_m"] < w["noise_m"]
