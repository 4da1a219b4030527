"""Property-based tests (hypothesis) of the CSV, manifest TOML and MCAP record parsers.

Why this imports internals: the CDR wire format itself, ``dockfit.io._cdr``'s layout walker on
arbitrary bytes and the twin's bulk CDR encoder (``dockfit.twin._cdr_encode``) held against
mcap_ros2's decoder, and random valid MCAP files made with that encoder.
"""

from __future__ import annotations

import contextlib
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dockfit.errors import DockfitError, InputError
from dockfit.io import _cdr
from dockfit.io.csv_ import open_csv_run, parse_pose_csv, parse_wrench_csv
from dockfit.twin import _cdr_encode

finite = st.floats(min_value=-5000, max_value=5000, allow_nan=False, allow_infinity=False)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# the parsers are called outside any collect() block: their warnings are Python warnings
pytestmark = pytest.mark.filterwarnings("ignore::dockfit.errors.DockfitWarning")


@st.composite
def pose_tables(draw):
    n = draw(st.integers(1, 40))
    t = np.cumsum(draw(st.lists(st.integers(1, 10**7), min_size=n, max_size=n)))
    xyz = draw(st.lists(st.tuples(finite, finite, finite), min_size=n, max_size=n))
    cond = draw(st.lists(st.sampled_from([-1.0, 0.0, 0.5, 3.0]), min_size=n, max_size=n))
    return np.asarray(t, dtype=np.int64), np.asarray(xyz, dtype=float), np.asarray(cond)


@SETTINGS
@given(pose_tables(), st.sampled_from(["time", "time_us", "time_ns"]), st.sampled_from(["mm", "m"]))
def test_pose_csv_round_trip(table, tcol, units):
    t_us, xyz, cond = table
    if tcol == "time":
        tv = [f"{v / 1e6:.6f}" for v in t_us]
    elif tcol == "time_us":
        tv = [str(v) for v in t_us]
    else:
        tv = [str(v * 1000) for v in t_us]
    rows = [
        f"{a},{x!r},{y!r},{z!r},{c}"
        for a, (x, y, z), c in zip(tv, xyz.tolist(), cond.tolist(), strict=True)
    ]
    text = f"{tcol},x,y,z,cond\n" + "\n".join(rows) + "\n"
    keep = cond > 0
    if not keep.any():
        with pytest.raises(InputError):
            parse_pose_csv(text, units=units)
        return
    s = parse_pose_csv(text, units=units)
    np.testing.assert_array_equal(s.t_ns, t_us[keep] * 1000)
    scale = 1e-3 if units == "mm" else 1.0
    np.testing.assert_allclose(s.position_m, xyz[keep] * scale, rtol=1e-15, atol=0)


@SETTINGS
@given(
    st.lists(
        st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=30), max_size=30
    )
)
def test_pose_csv_garbage_gives_only_dockfit_errors(lines):
    text = "time,x,y,z\n" + "\n".join(lines)
    try:
        s = parse_pose_csv(text)
    except DockfitError:
        return
    assert s.t_ns.dtype == np.int64 and s.position_m.shape[1] == 3
    assert np.isfinite(s.t_ns).all()


@SETTINGS
@given(st.text(max_size=400))
def test_wrench_csv_any_text_gives_only_dockfit_errors(text):
    try:
        w, kind = parse_wrench_csv(text)
    except DockfitError:
        return
    assert kind in ("ati", "plain") and w.force_n.shape[1] == 3


@SETTINGS
@given(
    st.integers(1, 30),
    st.floats(100, 10000),
    st.sampled_from([1.0, 1000.0, 1e6]),
    st.lists(st.integers(-(10**6), 10**6), min_size=6, max_size=6),
)
def test_ati_counts_conversion(n, rate, cpf, counts):
    pre = (
        f"Start Time:,x\nRDT Sample Rate:,{rate!r}\nForce Units:,N\nCounts per Unit Force:,{cpf!r}\n"
        f"Torque Units:,N-m\nCounts per Unit Torque:,{cpf!r}\n"
        "Status (hex),RDT Sequence,F/T Sequence,Fx,Fy,Fz,Tx,Ty,Tz,Time\n"
    )
    rows = [
        f"0x00000000,{k},{k},{','.join(map(str, counts))},00:00:00.000" for k in range(1, n + 1)
    ]
    w, kind = parse_wrench_csv(pre + "\n".join(rows))
    assert kind == "ati" and len(w) == n
    np.testing.assert_allclose(w.force_n[0], np.array(counts[:3]) / cpf)
    np.testing.assert_allclose(w.torque_nm[-1], np.array(counts[3:]) / cpf)
    np.testing.assert_array_equal(
        w.t_ns, np.round(np.arange(1, n + 1) * (1e9 / rate)).astype(np.int64)
    )


manifest_values = st.one_of(
    st.integers(-5, 5), st.floats(allow_nan=True), st.text(max_size=8), st.booleans()
)


@SETTINGS
@given(
    st.dictionaries(
        st.sampled_from(
            [
                "chaser",
                "target",
                "wrench",
                "pose_units",
                "clocks_synchronized",
                "clock_offset_s",
                "time_origin_ns",
                "m_c",
                "m_t",
                "bogus",
                "p",
            ]
        ),
        manifest_values,
        max_size=8,
    )
)
def test_manifest_any_values_give_only_dockfit_errors(doc):
    import tomli_w

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "run.toml"
        try:
            p.write_text(tomli_w.dumps(doc))
        except (TypeError, ValueError):
            return
        try:
            open_csv_run(p)
        except DockfitError as exc:
            assert "\n" not in str(exc)


@SETTINGS
@given(st.binary(max_size=200), st.sampled_from(sorted(_cdr.ROS2_MSGDEFS)))
def test_cdr_layout_walker_never_crashes(data, type_name):
    try:
        lay = _cdr.walk_layout(type_name, b"\x00\x01\x00\x00" + data)
    except _cdr.LayoutError:
        return
    assert lay.size == len(data) + 4
    assert all(0 <= a < b <= lay.size for a, b in lay.structure)


@SETTINGS
@given(st.binary(max_size=300))
def test_mcap_parser_on_random_bytes_after_magic(tail):
    from dockfit.io.mcap_ import open_mcap

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "x.mcap"
        p.write_bytes(b"\x89MCAP0\r\n" + tail)
        with contextlib.suppress(DockfitError):
            open_mcap(p)


@SETTINGS
@given(
    st.lists(st.integers(0, 2**31 - 1), min_size=1, max_size=5),
    st.lists(finite, min_size=7, max_size=7),
)
def test_cdr_encoders_round_trip_through_mcap_ros2(secs, vals):
    from mcap_ros2._dynamic import generate_dynamic

    t = np.array([s * 1_000_000_000 + 123 for s in secs], dtype=np.int64)
    n = t.size
    pos = np.tile(vals[:3], (n, 1))
    q = np.tile(vals[3:], (n, 1))
    dec = generate_dynamic(_cdr.POSE_STAMPED, _cdr.ROS2_MSGDEFS[_cdr.POSE_STAMPED])[
        _cdr.POSE_STAMPED
    ]
    for k, m in enumerate(_cdr_encode.encode_pose_stamped(t, pos, q, "frame")):
        msg = dec(m)
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t[k]
        assert msg.pose.orientation.w == q[k, 0]
        assert msg.pose.position.z == pos[k, 2]
    assert struct.unpack_from("<I", m, 12)[0] == len("frame") + 1


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(20, 300),
    st.sampled_from(["zstd", "lz4", "none"]),
    st.integers(200, 20000),
    st.text(alphabet="abcdefghijklmnopqrstuvwxyz_/", min_size=0, max_size=13),
    st.text(alphabet="abcdefghijklmnopqrstuvwxyz_/", min_size=0, max_size=13),
    st.integers(0, 2**31),
)
def test_random_valid_mcap_round_trips(n, compression, chunk_size, frame_a, frame_b, seed):
    """Any chunking, compression and frame-id length (CDR alignment) decodes exactly (the
    messages from the tests' own encoder, helpers.cdr)."""
    from helpers.cdr import (
        POSE_STAMPED,
        WRENCH_STAMPED,
        encode_pose_stamped,
        encode_wrench_stamped,
        msgdef,
    )
    from mcap.writer import CompressionType, Writer

    from dockfit.io.mcap_ import open_mcap

    rng = np.random.default_rng(seed)
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    t = 10**18 + np.cumsum(rng.integers(1, 4_000_000, n)).astype(np.int64)
    pos = {
        k: np.cumsum(rng.normal(0, 1e-4, (n, 3)), axis=0) + np.array([k, 0.0, 0.0]) for k in (0, 1)
    }
    quat = rng.normal(size=(n, 4))
    nw = 3 * n
    tw = 10**18 + np.cumsum(rng.integers(1, 1_000_000, nw)).astype(np.int64)
    force = rng.normal(size=(nw, 3))
    torque = rng.normal(size=(nw, 3))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.mcap"
        with path.open("wb") as fh:
            w = Writer(fh, chunk_size=chunk_size, compression=comp[compression])
            w.start(profile="ros2", library="hypothesis")
            sp = w.register_schema(POSE_STAMPED, "ros2msg", msgdef(POSE_STAMPED).encode())
            sw = w.register_schema(WRENCH_STAMPED, "ros2msg", msgdef(WRENCH_STAMPED).encode())
            cc = w.register_channel("/x/Chaser", "cdr", sp)
            ct = w.register_channel("/x/target_pose", "cdr", sp)
            cw = w.register_channel("/ft", "cdr", sw)
            mc = encode_pose_stamped(t, pos[0], quat, frame_a)
            mt = encode_pose_stamped(t, pos[1], quat, frame_b)
            mw = encode_wrench_stamped(tw, force, torque, frame_b)
            ev = sorted(
                [(x, 0, i) for i, x in enumerate(t.tolist())]
                + [(x, 1, i) for i, x in enumerate(t.tolist())]
                + [(x, 2, i) for i, x in enumerate(tw.tolist())]
            )
            for x, k, i in ev:
                ch, msgs = ((cc, mc), (ct, mt), (cw, mw))[k]
                w.add_message(ch, log_time=x, publish_time=x, data=msgs[i])
            w.finish()
        rec = open_mcap(path)
        np.testing.assert_array_equal(rec.chaser.t_ns, t)
        np.testing.assert_array_equal(rec.chaser.position_m, pos[0])
        np.testing.assert_array_equal(rec.target.position_m, pos[1])
        np.testing.assert_array_equal(rec.chaser.quat_wxyz, quat)
        np.testing.assert_array_equal(rec.wrench.t_ns, tw)
        np.testing.assert_array_equal(rec.wrench.force_n, force)
        np.testing.assert_array_equal(rec.wrench.torque_nm, torque)
        assert rec.chaser.frame_id == frame_a
        assert all(v["general"] == 0 for v in rec.meta["decoded"].values())


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, 2**31),
    st.integers(30, 3000),
    st.integers(60, 6000),
    st.floats(0.0, 5.0),
    st.floats(1e-4, 0.05),
)
def test_clock_sync_on_arbitrary_data_only_dockfit_errors(seed, n_pose, n_ft, pulse, noise):
    """Random poses and force traces: a result or a dockfit error, never a numpy warning."""
    import warnings

    from dockfit.io.clocksync import estimate_clock_offset
    from dockfit.io.recording import PoseSeries, WrenchSeries

    rng = np.random.default_rng(seed)
    tp = np.cumsum(rng.integers(1, 5_000_000, n_pose)).astype(np.int64)
    tf = np.cumsum(rng.integers(1, 2_000_000, n_ft)).astype(np.int64)
    c = PoseSeries(t_ns=tp, position_m=rng.normal(0, noise, (n_pose, 3)))
    t = PoseSeries(
        t_ns=tp, position_m=rng.normal(0, noise, (n_pose, 3)) + np.array([0.5, 0.0, 0.0])
    )
    f = rng.normal(0, 0.05, (n_ft, 3))
    k = int(rng.integers(0, n_ft))
    f[k : k + n_ft // 20, 2] += pulse
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            cs = estimate_clock_offset(c, t, WrenchSeries(t_ns=tf, force_n=f))
        except DockfitError:
            return
    assert np.isfinite(cs.stderr_ns)
