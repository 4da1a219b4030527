"""CSV runs: pose/wrench formats, manifests, garbage rows, units; same data as the MCAP."""

from __future__ import annotations

import numpy as np
import pytest

from dockfit.errors import InputError, ParameterError
from dockfit.io import open_recording
from dockfit.io.csv_ import open_csv_run, parse_pose_csv, parse_wrench_csv
from dockfit.io.mcap_ import open_mcap
from dockfit.params import Params
from dockfit.twin.csv_writer import write_csv_run
from dockfit.twin.mcap_writer import write_mcap
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin
from dockfit.warn import collect

PARAMS = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=220.0, p=0.002, d_dc=0.0103, t_d=1.5)


@pytest.fixture(scope="module")
def twin():
    return make_twin(
        PARAMS,
        0.03,
        seed=5,
        mocap=MocapConfig(rate_hz=480),
        ft=ForceSensorConfig(rate_hz=1000),
        approach=ApproachConfig(duration_s=8.0),
    )


@pytest.fixture(scope="module")
def mcap_rec(twin, tmp_path_factory):
    return open_mcap(write_mcap(twin, tmp_path_factory.mktemp("m") / "run.mcap"))


@pytest.mark.parametrize("time_column", ["time", "time_us", "time_ns"])
@pytest.mark.parametrize("wrench_format", ["ati", "plain"])
def test_csv_matches_mcap(twin, mcap_rec, tmp_path, time_column, wrench_format):
    manifest = write_csv_run(
        twin, tmp_path, wrench_format=wrench_format, time_column=time_column, clock_offset_s=None
    )
    rec = open_recording(str(manifest))
    assert rec.params == PARAMS
    res = {"time": 1, "time_us": 1000, "time_ns": 1}[time_column]
    for a, b in ((rec.chaser, mcap_rec.chaser), (rec.target, mcap_rec.target)):
        assert len(a) == len(b)
        assert np.abs(a.t_ns - b.t_ns).max() <= res // 2 + 1
        np.testing.assert_allclose(a.position_m, b.position_m, rtol=0, atol=0.6e-7)  # 1e-4 mm
        np.testing.assert_allclose(a.quat_wxyz, b.quat_wxyz, rtol=0, atol=6e-8)
    assert len(rec.wrench) == len(mcap_rec.wrench)
    np.testing.assert_allclose(rec.wrench.force_n, mcap_rec.wrench.force_n, rtol=0, atol=1e-6)
    np.testing.assert_allclose(rec.wrench.torque_nm, mcap_rec.wrench.torque_nm, rtol=0, atol=1e-6)
    if wrench_format == "plain":
        # synchronised clocks: same stamps up to the CSV's ns rounding
        assert rec.clock_offset_ns is None
        assert np.abs(rec.wrench.t_ns - mcap_rec.wrench.t_ns).max() <= 2
    else:
        # ATI clock restarts at the first sample: offset estimated from the impact
        assert rec.clock_offset_ns is not None and rec.clock_offset_stderr_ns is not None
        err = np.abs(rec.wrench.t_ns - mcap_rec.wrench.t_ns).max()
        assert err < 4e6, f"wrench stamps off by {err / 1e6:.2f} ms"
        assert any("estimated from the impact" in w for w in rec.warnings)


def test_known_offset_is_applied(twin, tmp_path):
    m = write_csv_run(twin, tmp_path, wrench_format="plain", clock_offset_s=2.5)
    text = m.read_text().replace("clocks_synchronized = false", "clock_offset_s = 2.5")
    m.write_text(text)
    rec = open_csv_run(m)
    assert rec.clock_offset_ns == 2_500_000_000
    assert np.abs(rec.wrench.t_ns - twin.wrench.t_ns).max() <= 2


def test_pose_units_m_and_mm_declared_as_m(twin, tmp_path):
    m = write_csv_run(twin, tmp_path)
    m.write_text(m.read_text().replace('pose_units = "mm"', 'pose_units = "m"'))
    with pytest.raises(InputError, match="mm"):
        open_csv_run(m)


def test_pose_csv_variants():
    text = "Time , X, Y, Z, cond, extra\n0.0,1000,2000,300,5,x\n0.01,1001,2000,300,-1,y\n0.02,1002,2000,300,3,z\n"
    with collect() as w:
        s = parse_pose_csv(text)
    np.testing.assert_array_equal(s.t_ns, [0, 20_000_000])
    np.testing.assert_allclose(s.position_m[:, 0], [1.0, 1.002])
    assert s.quat_wxyz is None
    assert any("untracked" in x for x in w)


def test_garbage_rows_are_skipped_with_counts():
    rows = ["time_us,x,y,z"] + [f"{i * 1000},{i},{0},{0}" for i in range(100)]
    rows[10] = "garbage,,,"
    rows[20] = "1,2"
    rows[30] = "#comment line"
    with collect() as w:
        s = parse_pose_csv("\n".join(rows))
    assert len(s) == 97
    assert any("skipped 3 row" in x for x in w)
    with collect(), pytest.raises(InputError, match="no valid data row"):
        parse_pose_csv("time,x,y,z\nfoo,bar,baz,qux\n\n")
    with pytest.raises(InputError, match="time column"):
        parse_pose_csv("t,x,y\n1,2,3\n")
    with pytest.raises(InputError, match="empty"):
        parse_pose_csv("\n\n")


def test_ati_parser_units_and_status():
    pre = (
        "Start Time:,12/13/2026 10:00:00 AM\nRDT Sample Rate:,500\nForce Units:,lbf\n"
        "Counts per Unit Force:,1000\nTorque Units:,lbf-in\nCounts per Unit Torque:,100\n"
        "Status (hex),RDT Sequence,F/T Sequence,Fx,Fy,Fz,Tx,Ty,Tz,Time\n"
    )
    rows = [
        f"0x00000000,{k},{k + 7},{1000 * k},0,-2000,100,0,0,10:00:00.{k:03d}" for k in range(1, 11)
    ]
    rows[4] = rows[4].replace("0x00000000", "0x80010000")
    rows[6] = "0x00000000,oops"
    with collect() as w:
        ws, kind = parse_wrench_csv(pre + "\n".join(rows) + "\n")
    assert kind == "ati"
    assert len(ws) == 8
    np.testing.assert_array_equal(ws.t_ns[:3], [2_000_000, 4_000_000, 6_000_000])
    np.testing.assert_allclose(ws.force_n[0], [4.4482216152605, 0, -2 * 4.4482216152605])
    np.testing.assert_allclose(ws.torque_nm[0], [0.1129848290276167, 0, 0])
    assert any("non-zero sensor status" in x for x in w)
    assert any("skipped 1 row" in x for x in w)
    with pytest.raises(InputError, match="RDT Sample Rate"):
        parse_wrench_csv(pre.replace("RDT Sample Rate:,500", "RDT Sample Rate:,fast") + rows[0])
    with pytest.raises(InputError, match="neither"):
        parse_wrench_csv("a,b,c\n1,2,3\n")


def test_manifest_errors(twin, tmp_path):
    m = write_csv_run(twin, tmp_path)
    good = m.read_text()
    m.write_text(good + "m_cc = 3.0\n")
    with pytest.raises(ParameterError, match="m_cc"):
        open_csv_run(m)
    m.write_text(good.replace('chaser = "chaser.csv"\n', ""))
    with pytest.raises(ParameterError, match="chaser"):
        open_csv_run(m)
    m.write_text(good.replace('"chaser.csv"', '"missing.csv"'))
    with pytest.raises(InputError, match="does not exist"):
        open_csv_run(m)
    m.write_text(good.replace("clocks_synchronized = false", 'clocks_synchronized = "no"'))
    with pytest.raises(ParameterError, match="clocks_synchronized"):
        open_csv_run(m)
    m.write_text("this is = = not toml")
    with pytest.raises(ParameterError, match="TOML"):
        open_csv_run(m)


def test_no_impact_cannot_sync(twin, tmp_path):
    from dockfit.errors import NoImpactError

    m = write_csv_run(twin, tmp_path)
    ft = (tmp_path / "ft.csv").read_text().splitlines()
    # keep the preamble and the first 2 s only (before the impact)
    (tmp_path / "ft.csv").write_text("\n".join(ft[: 7 + 2000]) + "\n")
    with pytest.raises(NoImpactError):
        open_csv_run(m)


@pytest.mark.parametrize(
    ("wrench_format", "offset"), [("ati", None), ("plain", 7.25), ("plain", None)]
)
def test_csv_and_mcap_give_the_same_measurements(tmp_path, wrench_format, offset):
    """Acceptance 2 of issue 3: CSV runs (both formats, unsynchronised clocks) = MCAP."""
    from dockfit.analysis import analyze

    tw = make_twin(
        PARAMS,
        0.022,
        seed=17,
        mocap=MocapConfig(rate_hz=480),
        ft=ForceSensorConfig(rate_hz=2000),
        approach=ApproachConfig(duration_s=10.0, target_drift_mps=0.001),
    )
    a = analyze(open_mcap(write_mcap(tw, tmp_path / "run.mcap"))).to_dict()
    m = write_csv_run(tw, tmp_path / "csv", wrench_format=wrench_format, clock_offset_s=offset)
    rec = open_csv_run(m)
    if wrench_format == "plain" and offset is None:
        assert rec.clock_offset_ns is None
    else:
        assert rec.clock_offset_ns is not None
    b = analyze(rec).to_dict()
    for k in ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f"):
        assert b[k] == pytest.approx(a[k], abs=1e-4), k
    assert b["t_imp"] == pytest.approx(a["t_imp"], rel=0.01)
    assert abs(b["impact_start_ns"] - a["impact_start_ns"]) < 5e6
    assert b["t_tot"] == pytest.approx(a["t_tot"], rel=0.01)
    assert b["docked"] == a["docked"]


@pytest.mark.parametrize("tcol", ["time", "time_us", "time_ns"])
def test_out_of_range_times_are_dropped_without_numpy_warnings(tcol):
    import warnings

    rows = [f"{tcol},x,y,z"] + [f"{i},{i},0,0" for i in range(50)]
    rows[10] = "1e30,1,0,0"
    rows[20] = "-9.3e18,1,0,0"
    rows[30] = "inf,1,0,0"
    with warnings.catch_warnings(), collect() as w:
        warnings.simplefilter("error")
        s = parse_pose_csv("\n".join(rows))
        ws, _ = parse_wrench_csv(
            "\n".join([f"{tcol},fx,fy,fz"] + [r.split(",", 1)[0] + ",1,2,3" for r in rows[1:]]),
        )
    assert len(s) == 47 and len(ws) == 47
    assert sum("out of range" in x for x in w) == 2


def test_mutated_csv_runs_give_only_dockfit_errors(twin, tmp_path):
    """Byte mutations of the four files of a CSV run: a recording or a one-line dockfit
    error, never another exception or a Python/numpy warning."""
    import shutil
    import warnings

    from dockfit.errors import DockfitError

    src = tmp_path / "src"
    write_csv_run(twin, src)
    rng = np.random.default_rng(3)
    run = tmp_path / "run"
    for _ in range(60):
        shutil.copytree(src, run, dirs_exist_ok=True)
        name = str(rng.choice(["chaser.csv", "target.csv", "ft.csv", "run.toml"]))
        b = bytearray((run / name).read_bytes())
        for _ in range(int(rng.integers(1, 30))):
            if len(b) < 2:
                break
            k = int(rng.integers(0, len(b)))
            r = rng.random()
            if r < 0.4:
                b[k] = int(rng.integers(0, 256))
            elif r < 0.6:
                b[k:k] = bytes(rng.choice(list(b",.-e\nnan0x9"), 3))
            elif r < 0.8:
                del b[k : k + int(rng.integers(1, 50))]
            elif r < 0.9:
                b = b[:k]
        (run / name).write_bytes(bytes(b))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                open_csv_run(run / "run.toml")
            except DockfitError as exc:
                assert "\n" not in str(exc)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda s: s.replace('target = "target.csv"', 'target = "chaser.csv"'), "same file"),
        (lambda s: s.replace('wrench = "ft.csv"', 'wrench = "./chaser.csv"'), "same file"),
        (lambda s: s.replace('target = "target.csv"', 'target = "sub/../chaser.csv"'), "same"),
        (lambda s: s + "clock_offset_s = 1e300\n", "clock_offset_s"),
        (lambda s: s + "clock_offset_s = -5e9\n", "clock_offset_s"),
        (lambda s: s + "time_origin_ns = 99999999999999999999\n", "time_origin_ns"),
        (lambda s: s + "time_origin_ns = -9223372036854775808\n", "time_origin_ns"),
    ],
)
def test_manifest_values_out_of_range_or_repeated(twin, tmp_path, edit, match):
    """One file for two bodies, or shifts beyond int64 ns: a ParameterError naming it."""
    m = write_csv_run(twin, tmp_path)
    (tmp_path / "sub").mkdir()
    text = "\n".join(ln for ln in m.read_text().splitlines() if not ln.startswith("time_origin_ns"))
    m.write_text(edit(text + "\n"))
    with pytest.raises(ParameterError, match=match):
        open_csv_run(m)


def test_manifest_large_but_valid_offset_is_applied(twin, tmp_path):
    """An epoch-sized known offset (pose clock UNIX time, ATI clock from 0) still works."""
    m = write_csv_run(twin, tmp_path, wrench_format="plain")
    base = open_csv_run(m)
    text = m.read_text()
    m.write_text(text + "clock_offset_s = 2.0e9\n")
    rec = open_csv_run(m)
    assert rec.clock_offset_ns == 2_000_000_000_000_000_000
    np.testing.assert_array_equal(
        rec.wrench.t_ns - 2_000_000_000_000_000_000, base.wrench.t_ns - (base.clock_offset_ns or 0)
    )


@pytest.mark.parametrize("rate", ["1e-300", "0", "-1000", "1e-3", "1e12", "inf", "nan"])
def test_ati_sample_rate_must_be_plausible(rate):
    """A sample rate of 1e-300 Hz (or 0, negative, absurdly high) is named, not overflowed."""
    pre = (
        f"RDT Sample Rate:,{rate}\nForce Units:,N\nCounts per Unit Force:,1000\n"
        "Torque Units:,N-m\nCounts per Unit Torque:,1000\n"
        "Status (hex),RDT Sequence,F/T Sequence,Fx,Fy,Fz,Tx,Ty,Tz,Time\n"
    )
    rows = "".join(f"0x00000000,{k},{k},{k},0,0,0,0,0,x\n" for k in range(1, 20))
    with pytest.raises(InputError, match="RDT Sample Rate"):
        parse_wrench_csv(pre + rows)
    ws, _ = parse_wrench_csv(pre.replace(f"Rate:,{rate}", "Rate:,7000") + rows)
    assert len(ws) == 19
