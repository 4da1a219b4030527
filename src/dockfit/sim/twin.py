"""The testbed twin: what the NTUA air-bearing testbed would have logged for one impact.

:func:`make_twin` builds a :class:`TwinRun`: a PD-controlled approach with thruster
ripple, thrusters off a second or more before contact, free flight at the closing speed,
the impact from the exact simulator (:func:`dockfit.sim.simulate`, passive spring with
pretension when ``p > 0``, or the impedance controller), and free flight after. Both
bodies' poses are given in a rotated, offset lab frame with PhaseSpace-like noise,
dropouts and untracked samples; the Target may drift (Galilean: its velocity is added to
everything); small cross-axis drift. The F/T trace is in the sensor frame (axis along the
approach with a sign, cross-axis coupling, bias, noise). Header stamps jitter slightly;
log times come a few ms later.

Writers: :func:`write_mcap` (ROS 2 CDR or foxglove JSON/protobuf poses,
``WrenchStamped``, the ``dockfit.experiment`` metadata record) and :func:`write_csv_run`
(PhaseSpace-style pose CSVs in mm, the ATI Net F/T demo CSV or a plain wrench CSV, and a
run manifest TOML). :func:`record_twin` is what ``dockfit simulate --record`` calls.
Everything is written atomically; the ground truth goes beside each file as
``OUT.truth.json``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dockfit._atomic import (
    atomic_folder,
    atomic_path,
    atomic_write_json,
    atomic_write_text,
    check_folder_holds_no_input,
)
from dockfit.errors import OutputError, ParameterError
from dockfit.io.recording import PoseSeries, WrenchSeries
from dockfit.params import Params

__all__ = [
    "POSE_FORMATS",
    "TwinRun",
    "make_twin",
    "record_twin",
    "write_csv_run",
    "write_mcap",
]

FArr = NDArray[np.float64]

#: ``pose_format`` values of :func:`write_mcap`.
POSE_FORMATS = (
    "pose",
    "transform",
    "tf",
    "tf_split",
    "foxglove_json",
    "foxglove_pb",
    "frametransform_json",
    "frametransform_pb",
)

#: Epoch of the twin's header clock (2026-12-01T00:00:00Z), ns.
EPOCH_NS = 1_796_083_200_000_000_000

TOPIC_CHASER = "/phasespace/chaser/pose"
TOPIC_TARGET = "/phasespace/target/pose"
TOPIC_WRENCH = "/ft_sensor/wrench"


@dataclass
class TwinRun:
    """One twin recording held in memory.

    Attributes
    ----------
    chaser, target : PoseSeries
        Header-stamped poses in the lab frame, m; untracked samples are NaN.
    chaser_cond, target_cond : ndarray of float
        PhaseSpace-like tracking condition per sample (``-1`` untracked, else > 0).
    wrench : WrenchSeries
        F/T trace in the sensor frame, N and N·m.
    params : Params
        Experiment parameters (embedded in the recordings).
    truth : dict
        Ground truth with the analyze JSON's key names (see :func:`make_twin`).
    ft_rate_hz : float
        Nominal F/T sample rate, Hz.
    mocap_rate_hz : float
        Nominal mocap rate, Hz.
    """

    chaser: PoseSeries
    target: PoseSeries
    chaser_cond: FArr
    target_cond: FArr
    wrench: WrenchSeries
    params: Params
    truth: dict[str, Any] = field(default_factory=dict)
    ft_rate_hz: float = 7000.0
    mocap_rate_hz: float = 960.0


def _simulate(
    params: Params,
    u0: float,
    mode: str,
    k_f: float | None,
    b_f: float | None,
    m_f: float | None,
) -> tuple[Any, FArr]:
    """Run the exact simulator; return an object with ``evaluate`` and the contacts."""
    import importlib

    simulate = getattr(importlib.import_module("dockfit.sim"), "simulate", None)
    if simulate is not None:
        res = simulate(params, u0, mode=mode, k_f=k_f, b_f=b_f, m_f=m_f)
        return res, np.asarray(res.contact_intervals, dtype=float).reshape(-1, 2)
    from dockfit.sim.core import resolve_model, run_exact

    model, _ = resolve_model(params, u0, mode=mode, k_f=k_f, b_f=b_f, m_f=m_f)
    traj = run_exact(model, u0)
    return traj, np.asarray(traj.contact_intervals, dtype=float).reshape(-1, 2)


def _rot_z(psi: FArr | float) -> NDArray[np.float64]:
    c, s = np.cos(psi), np.sin(psi)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.array([[c, -s, z], [s, c, z], [z, z, o]], dtype=float)


def _mat_to_quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) to quaternions (..., 4) as (w, x, y, z), w >= 0."""
    m = np.asarray(R, dtype=float)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    w = np.sqrt(np.maximum(0.0, 1.0 + tr)) / 2
    x = np.sqrt(np.maximum(0.0, 1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2])) / 2
    x = np.copysign(x, m[..., 2, 1] - m[..., 1, 2])
    y = np.copysign(y, m[..., 0, 2] - m[..., 2, 0])
    z = np.copysign(z, m[..., 1, 0] - m[..., 0, 1])
    q = np.stack([w, x, y, z], axis=-1)
    return np.asarray(q / np.linalg.norm(q, axis=-1, keepdims=True), dtype=float)


def _triangle(phase: FArr) -> FArr:
    """Triangle wave of period 1, amplitude 1, zero at phase 0 (rising)."""
    p = np.mod(phase + 0.25, 1.0)
    return np.asarray(4.0 * np.abs(p - 0.5) - 1.0, dtype=float) * -1.0


def _quant(x: FArr, bits: int) -> FArr:
    scale = float(2**bits)
    return np.asarray(np.round(x * scale) / scale, dtype=float)


def _dropout_mask(
    n: int, rng: np.random.Generator, protect: tuple[int, int], n_runs: int, max_len: int
) -> NDArray[np.bool_]:
    keep = np.ones(n, dtype=bool)
    for _ in range(n_runs):
        ln = int(rng.integers(3, max_len + 1))
        for _try in range(20):
            a = int(rng.integers(0, max(1, n - ln)))
            if a + ln < protect[0] or a > protect[1]:
                keep[a : a + ln] = False
                break
    return keep


def make_twin(
    params: Params,
    u0: float,
    *,
    seed: int,
    mode: str = "passive",
    mocap_hz: float = 960.0,
    ft_hz: float = 7000.0,
    duration_s: float = 20.0,
    t_contact_s: float | None = None,
    free_flight_s: float | None = None,
    mocap_noise_m: float = 0.5e-3,
    ft_noise_n: float = 0.05,
    ft_bias_n: float | None = None,
    ft_bias_drift_n_per_s: float = 0.0,
    ft_coupling: float = 0.03,
    ft_sign: int = -1,
    target_drift_mps: float = 0.0,
    cross_drift_mps: float = 0.3e-3,
    rotation: float | NDArray[np.float64] | None = None,
    offset_m: NDArray[np.float64] | None = None,
    yaw_rate_rps: float = 0.002,
    ripple_mps: float = 0.8e-3,
    thrust_n: float = 1.2,
    dropouts: int = 3,
    untracked_frac: float = 0.002,
    stamp_jitter_s: float = 20e-6,
    log_delay_s: float = 3e-3,
    quantize: bool = True,
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
) -> TwinRun:
    """Simulate what the testbed logs for one docking impact.

    Parameters
    ----------
    params : Params
        Experiment parameters (``m_c, m_t, m_pt`` and the probe's ``k_c``/``k_cp, p``...).
    u0 : float
        Closing speed at first contact, m/s.
    seed : int
        Random seed (noise, frame, dropouts, sensor errors).
    mode : {"passive", "impedance"}, optional
        Probe model of the simulator.
    mocap_hz, ft_hz : float, optional
        Mocap (480 or 960 typical) and F/T (1-7 kHz) rates, Hz.
    duration_s : float, optional
        Length of the recording, s.
    t_contact_s : float, optional
        Time of first contact from the start, s (default: 45-55 % of the duration).
    free_flight_s : float, optional
        Thrusters-off time before contact, s (default: uniform 1.2-2.5 s).
    mocap_noise_m : float, optional
        Standard deviation of each mocap coordinate, m.
    ft_noise_n : float, optional
        Standard deviation of each force channel, N (torques: 0.05 of it, N·m).
    ft_bias_n : float, optional
        Bias scale of the force channels, N (default: random 0.1-1 N).
    ft_bias_drift_n_per_s : float, optional
        Slow linear drift of the bias of the sensor's approach (z) channel, N/s, from 0 at
        the start of the recording (an untared sensor warming up); 0 (the default) leaves
        the trace unchanged.
    ft_coupling : float, optional
        Largest cross-axis coupling fraction.
    ft_sign : {-1, 1}, optional
        Sign of the sensor z-axis reading for a compressive probe force.
    target_drift_mps : float, optional
        Target velocity along the approach before the impact, m/s (added to all bodies).
    cross_drift_mps : float, optional
        Scale of the bodies' velocities across the approach axis, m/s.
    rotation : float or ndarray (3, 3), optional
        Lab-frame yaw (rad) or a rotation matrix; random yaw when None.
    offset_m : ndarray (3,), optional
        Lab-frame origin offset, m; random when None.
    yaw_rate_rps : float, optional
        Scale of the bodies' slow yaw rates, rad/s.
    ripple_mps : float, optional
        Velocity ripple amplitude of the on-off thruster PD approach, m/s.
    thrust_n : float, optional
        Thruster force, N (sets the ripple period with ``m_c``).
    dropouts : int, optional
        Number of runs of missing mocap samples per body (kept away from the impact).
    untracked_frac : float, optional
        Fraction of untracked single mocap samples.
    stamp_jitter_s : float, optional
        Standard deviation of the header stamp jitter, s.
    log_delay_s : float, optional
        Mean delay of the log time after the header stamp, s.
    quantize : bool, optional
        Round positions to 2**-14 m (61 µm, rms error 18 µm against 0.5 mm noise),
        quaternions to 2**-16, forces to 2**-10 N (1 mN) and torques to 2**-12 N·m, below
        the noise, like the instruments' finite resolution; it lets the recordings compress
        about 2x.
    k_f, b_f, m_f : float, optional
        Impedance parameters (impedance mode).

    Returns
    -------
    TwinRun
        Poses, wrench and ``truth``: ``xdot_c_0, xdot_c_f, xdot_t_0, xdot_t_f, u_rel_0,
        u_rel_f, restitution, t_imp, impact_start_ns, impact_end_ns, t_en, t_ex, t_tot,
        docked``, ``peak_force`` (contact force ``F_i``), ``peak_probe_force`` (``|F_c|``,
        what the F/T sensor at the probe base sees), the parameters, ``axis`` (lab unit vector), ``rotation``,
        noise levels and ``seed``.
    """
    from dockfit import theory

    if not (u0 > 0 and math.isfinite(u0)):
        raise ParameterError(f"u0 = {u0} must be a positive closing speed in m/s")
    if not math.isfinite(ft_bias_drift_n_per_s):
        raise ParameterError(
            f"ft_bias_drift_n_per_s = {ft_bias_drift_n_per_s} must be a finite drift in N/s"
        )
    if mocap_hz <= 0 or ft_hz <= 0 or duration_s <= 2:
        raise ParameterError("mocap_hz and ft_hz must be positive and duration_s > 2 s")
    params.require("m_c", "m_t", "m_pt", what="the testbed twin")
    assert params.m_c is not None and params.m_t is not None and params.m_pt is not None
    m_c, _m_t, m_pt = params.m_c, params.m_t, params.m_pt
    rng = np.random.default_rng(seed)
    sim, contacts = _simulate(params, u0, mode, k_f, b_f, m_f)
    if contacts.size == 0:
        raise ParameterError("the simulation produced no contact; check the parameters")
    c0, c1 = float(contacts[0, 0]), float(contacts[-1, 1])
    t_imp = c1 - c0
    tc = float(t_contact_s) if t_contact_s is not None else duration_s * rng.uniform(0.45, 0.55)
    if tc - 2.0 < 0 or tc + t_imp + 1.0 > duration_s:
        raise ParameterError(
            f"duration_s = {duration_s:g} s is too short for an impact of {t_imp:.3g} s "
            "with 2 s of approach and 1 s after; give a longer duration"
        )
    t_free = float(free_flight_s) if free_flight_s is not None else rng.uniform(1.2, 2.5)
    t_free = min(t_free, tc - 0.5)
    t_off = tc - t_free

    # -- lab frame
    if rotation is None:
        R = _rot_z(rng.uniform(-math.pi, math.pi))
    elif np.ndim(rotation) == 0:
        R = _rot_z(float(rotation))
    else:
        R = np.asarray(rotation, dtype=float).reshape(3, 3)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
            raise ParameterError("rotation must be an orthonormal 3x3 matrix")
    off = (
        np.asarray(offset_m, dtype=float)
        if offset_m is not None
        else np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), 0.0])
    )
    L = 0.6  # CoM separation at first contact along the approach axis, m
    z0 = 0.3  # CoM height above the table, m
    v_lat_c = rng.normal(0.0, cross_drift_mps)
    v_lat_t = rng.normal(0.0, 0.5 * cross_drift_mps)
    vz_t = 0.0

    # -- mocap times (true) and header stamps
    n_m = int(duration_s * mocap_hz)
    t_true = np.arange(n_m) / mocap_hz
    ts = t_true - tc  # simulation time

    def chaser_axis_pd(tt: FArr) -> FArr:
        """Chaser axial displacement offset from the constant-velocity line, t < t_off."""
        # velocity deviation dv(t) for t < t_off; X(t) = -int_t^{t_off} dv
        t_ramp = min(3.0, 0.5 * t_off)
        period = 4.0 * ripple_mps / (thrust_n / m_c) if ripple_mps > 0 else 1.0
        grid = np.linspace(0.0, t_off, max(2000, int(t_off * 2000)))
        s = np.clip(grid / t_ramp, 0.0, 1.0)
        smooth = s * s * (3 - 2 * s)
        dv = -u0 * (1.0 - smooth) + ripple_mps * _triangle((grid - t_off) / period)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (dv[1:] + dv[:-1]) * np.diff(grid))])
        X = cum - cum[-1]  # = -int_t^{t_off} dv
        return np.asarray(np.interp(tt, grid, X, left=X[0], right=0.0), dtype=float)

    ev = sim.evaluate(ts)
    x_c = np.asarray(ev["x_c"], dtype=float)
    x_t = np.asarray(ev["x_t"], dtype=float)
    vt0 = float(target_drift_mps)
    pd = t_true < t_off
    x_c = x_c + np.where(pd, chaser_axis_pd(t_true), 0.0)
    ax_c = -L + x_c + vt0 * ts
    ax_t = x_t + vt0 * ts
    lat_c = v_lat_c * ts
    lat_t = np.where(ts > 0, v_lat_t * ts, 0.0)
    p_table_c = np.column_stack([ax_c, lat_c, np.full(n_m, z0)])
    p_table_t = np.column_stack([ax_t, lat_t, np.full(n_m, z0 + vz_t)])
    psi_c = 0.01 * np.sin(2 * math.pi * t_true / 3.7) * pd + rng.normal(0, yaw_rate_rps) * ts
    psi_t = (
        math.pi + rng.uniform(-0.05, 0.05) + np.where(ts > 0, rng.normal(0, yaw_rate_rps) * ts, 0.0)
    )
    pos_c = p_table_c @ R.T + off
    pos_t = p_table_t @ R.T + off
    q_c = _mat_to_quat(np.einsum("ij,njk->nik", R, np.moveaxis(_rot_z(psi_c), -1, 0)))
    q_t = _mat_to_quat(np.einsum("ij,njk->nik", R, np.moveaxis(_rot_z(psi_t), -1, 0)))
    pos_c = pos_c + rng.normal(0.0, mocap_noise_m, pos_c.shape)
    pos_t = pos_t + rng.normal(0.0, mocap_noise_m, pos_t.shape)
    if quantize:
        pos_c, pos_t = _quant(pos_c, 14), _quant(pos_t, 14)
        q_c, q_t = _quant(q_c, 16), _quant(q_t, 16)

    stamp = EPOCH_NS + np.round((t_true + rng.normal(0, stamp_jitter_s, n_m)) * 1e9).astype(
        np.int64
    )
    # keep stamps strictly increasing
    stamp = np.maximum.accumulate(stamp)
    stamp[1:] = np.maximum(stamp[1:], stamp[:-1] + 1)
    protect = (
        int((tc - 0.3) * mocap_hz),
        int((tc + t_imp + 0.3) * mocap_hz),
    )

    def body(pos: FArr, q: FArr, tag: int) -> tuple[PoseSeries, FArr]:
        keep = _dropout_mask(n_m, rng, protect, dropouts, max(3, int(0.1 * mocap_hz)))
        cond = rng.uniform(2.0, 10.0, n_m)
        untracked = rng.random(n_m) < untracked_frac
        untracked[protect[0] : protect[1]] = False
        cond[untracked] = -1.0
        p = pos.copy()
        qq = q.copy()
        p[untracked] = np.nan
        qq[untracked] = np.nan
        log = stamp + np.round((log_delay_s + rng.exponential(0.5e-3, n_m)) * 1e9).astype(np.int64)
        log = np.maximum.accumulate(log)
        return (
            PoseSeries(
                t_ns=stamp[keep].copy(),
                position_m=p[keep],
                quat_wxyz=qq[keep],
                log_ns=log[keep],
                topic=TOPIC_CHASER if tag == 0 else TOPIC_TARGET,
                frame_id="phasespace",
            ),
            cond[keep],
        )

    chaser, cond_c = body(pos_c, q_c, 0)
    target, cond_t = body(pos_t, q_t, 1)

    # -- F/T trace (sensor frame: z along the approach axis, sign ft_sign)
    n_f = int(duration_s * ft_hz)
    tf_true = np.arange(n_f) / ft_hz
    evf = sim.evaluate(tf_true - tc)
    Fc = np.asarray(evf["F_c"], dtype=float)
    Fc = np.where(np.isfinite(Fc), Fc, 0.0)
    coup = rng.uniform(-ft_coupling, ft_coupling, 2)
    bias_scale = ft_bias_n if ft_bias_n is not None else rng.uniform(0.1, 1.0)
    bias = rng.normal(0.0, bias_scale, 3)
    force = np.column_stack([coup[0] * Fc, coup[1] * Fc, ft_sign * Fc]) + bias
    force += rng.normal(0.0, ft_noise_n, force.shape)
    if ft_bias_drift_n_per_s != 0.0:
        force[:, 2] += ft_bias_drift_n_per_s * tf_true
    lever = rng.normal(0.0, 0.01, 3)
    torque = np.cross(lever, np.column_stack([np.zeros(n_f), np.zeros(n_f), ft_sign * Fc]))
    torque += rng.normal(0.0, 0.02, 3) + rng.normal(0.0, 0.05 * ft_noise_n, torque.shape)
    if quantize:
        force, torque = _quant(force, 10), _quant(torque, 12)
    fstamp = EPOCH_NS + np.round(
        (tf_true + rng.normal(0, 0.25 * stamp_jitter_s, n_f)) * 1e9
    ).astype(np.int64)
    fstamp = np.maximum.accumulate(fstamp)
    fstamp[1:] = np.maximum(fstamp[1:], fstamp[:-1] + 1)
    flog = fstamp + np.round((0.4 * log_delay_s + rng.exponential(0.2e-3, n_f)) * 1e9).astype(
        np.int64
    )
    flog = np.maximum.accumulate(flog)
    wrench = WrenchSeries(
        t_ns=fstamp,
        force_n=force,
        torque_nm=torque,
        log_ns=flog,
        topic=TOPIC_WRENCH,
        frame_id="ft_sensor",
    )

    # -- truth
    t_after = np.array([c1 + 1e-9, c1 + 0.5])
    eva = sim.evaluate(t_after)
    v_cm = (m_c * eva["v_c"] + m_pt * eva["v_pt"]) / (m_c + m_pt)
    xdot_c_f = float(v_cm[-1]) + vt0
    xdot_t_f = float(eva["v_t"][-1]) + vt0
    u_rel_f = xdot_t_f - xdot_c_f
    start_ns = EPOCH_NS + round((tc + c0) * 1e9)
    end_ns = EPOCH_NS + round((tc + c1) * 1e9)
    axis = R @ np.array([1.0, 0.0, 0.0])
    d_dc, t_d = params.d_dc, params.t_d
    t_en = float(theory.entering_time(d_dc, u0)) if d_dc is not None else None
    t_ex = float(theory.exiting_time(d_dc, u_rel_f)) if d_dc is not None and u_rel_f > 0 else None
    t_tot = t_en + t_imp + t_ex if t_en is not None and t_ex is not None else None
    docked = bool(t_tot >= t_d) if t_tot is not None and t_d is not None else None
    grid = np.linspace(c0, c1, 4001)
    evg = sim.evaluate(grid)
    peak = float(np.max(evg["F_i"]))
    peak_c = float(np.max(np.abs(evg["F_c"])))
    truth: dict[str, Any] = {
        "xdot_c_0": u0 + vt0,
        "xdot_c_f": xdot_c_f,
        "xdot_t_0": vt0,
        "xdot_t_f": xdot_t_f,
        "u_rel_0": u0,
        "u_rel_f": u_rel_f,
        "restitution": u_rel_f / u0,
        "t_imp": t_imp,
        "impact_start_ns": start_ns,
        "impact_end_ns": end_ns,
        "t_en": t_en,
        "t_ex": t_ex,
        "t_tot": t_tot,
        "t_d": t_d,
        "docked": docked,
        "peak_force": peak,
        "peak_probe_force": peak_c,
        "n_contacts": int(contacts.shape[0]),
        "t_thrusters_off_ns": EPOCH_NS + round(t_off * 1e9),
        "mode": mode,
        "params": params.known(),
        "k_f": k_f,
        "b_f": b_f,
        "m_f": m_f,
        "axis": axis.tolist(),
        "rotation": R.tolist(),
        "offset_m": off.tolist(),
        "mocap_hz": mocap_hz,
        "ft_hz": ft_hz,
        "duration_s": duration_s,
        "mocap_noise_m": mocap_noise_m,
        "ft_noise_n": ft_noise_n,
        "ft_bias_n": bias.tolist(),
        "ft_sign": ft_sign,
        "ft_coupling": coup.tolist(),
        "target_drift_mps": vt0,
        "cross_drift_mps": [v_lat_c, v_lat_t],
        "seed": seed,
        "clock_offset_ns": 0,
    }
    if ft_bias_drift_n_per_s != 0.0:
        truth["ft_bias_drift_n_per_s"] = ft_bias_drift_n_per_s
    return TwinRun(
        chaser=chaser,
        target=target,
        chaser_cond=cond_c,
        target_cond=cond_t,
        wrench=wrench,
        params=params,
        truth=truth,
        ft_rate_hz=ft_hz,
        mocap_rate_hz=mocap_hz,
    )


# ---------------------------------------------------------------------------
# MCAP writer


def _metadata(params: Params) -> dict[str, str]:
    return {k: repr(float(v)) for k, v in params.known().items()}


def _foxglove_json_schema(kind: str) -> bytes:
    import json

    num = {"type": "number"}
    vec = {"type": "object", "properties": {"x": num, "y": num, "z": num}}
    quat = {"type": "object", "properties": {"x": num, "y": num, "z": num, "w": num}}
    time = {
        "type": "object",
        "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
    }
    if kind == "pose":
        props: dict[str, Any] = {
            "timestamp": time,
            "frame_id": {"type": "string"},
            "pose": {"type": "object", "properties": {"position": vec, "orientation": quat}},
        }
    else:
        props = {
            "timestamp": time,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": vec,
            "rotation": quat,
        }
    return json.dumps({"type": "object", "properties": props}).encode()


def _fds_bytes(message_cls: Any) -> bytes:
    from google.protobuf.descriptor_pb2 import FileDescriptorSet

    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(fd: Any) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        fd.CopyToProto(fds.file.add())

    add(message_cls.DESCRIPTOR.file)
    return bytes(fds.SerializeToString())


def _pose_payloads(fmt: str, s: PoseSeries, child: str) -> tuple[str, str, str, bytes, list[bytes]]:
    """Return (schema name, schema encoding, message encoding, schema data, payloads)."""
    from dockfit.io import _cdr

    q = s.quat_wxyz
    if fmt == "pose":
        return (
            _cdr.POSE_STAMPED,
            "ros2msg",
            "cdr",
            _cdr.ROS2_MSGDEFS[_cdr.POSE_STAMPED].encode(),
            _cdr.encode_pose_stamped(s.t_ns, s.position_m, q, s.frame_id),
        )
    if fmt == "transform":
        return (
            _cdr.TRANSFORM_STAMPED,
            "ros2msg",
            "cdr",
            _cdr.ROS2_MSGDEFS[_cdr.TRANSFORM_STAMPED].encode(),
            _cdr.encode_transform_stamped(s.t_ns, s.position_m, q, s.frame_id, child),
        )
    if fmt == "tf_split":
        return (
            _cdr.TF_MESSAGE,
            "ros2msg",
            "cdr",
            _cdr.ROS2_MSGDEFS[_cdr.TF_MESSAGE].encode(),
            _cdr.encode_tf_message([s.t_ns], [s.position_m], [q], s.frame_id, [child]),
        )
    qq = q if q is not None else np.tile([1.0, 0, 0, 0], (len(s), 1))
    if fmt in ("foxglove_json", "frametransform_json"):
        import json

        out = []
        for t, p, r in zip(s.t_ns.tolist(), s.position_m.tolist(), qq.tolist(), strict=True):
            ts = {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}
            pv = dict(zip("xyz", p, strict=True))
            rv = {"x": r[1], "y": r[2], "z": r[3], "w": r[0]}
            if fmt == "foxglove_json":
                m: dict[str, Any] = {
                    "timestamp": ts,
                    "frame_id": s.frame_id,
                    "pose": {"position": pv, "orientation": rv},
                }
            else:
                m = {
                    "timestamp": ts,
                    "parent_frame_id": s.frame_id,
                    "child_frame_id": child,
                    "translation": pv,
                    "rotation": rv,
                }
            out.append(json.dumps(m, allow_nan=True).encode())
        name = "foxglove.PoseInFrame" if fmt == "foxglove_json" else "foxglove.FrameTransform"
        kind = "pose" if fmt == "foxglove_json" else "transform"
        return name, "jsonschema", "json", _foxglove_json_schema(kind), out
    if fmt in ("foxglove_pb", "frametransform_pb"):
        Cls: Any
        if fmt == "foxglove_pb":
            from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

            Cls = PoseInFrame
        else:
            from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

            Cls = FrameTransform
        out = []
        for t, p, r in zip(s.t_ns.tolist(), s.position_m.tolist(), qq.tolist(), strict=True):
            msg = Cls()
            msg.timestamp.seconds = t // 1_000_000_000
            msg.timestamp.nanos = t % 1_000_000_000
            if fmt == "foxglove_pb":
                msg.frame_id = s.frame_id
                pos, ori = msg.pose.position, msg.pose.orientation
            else:
                msg.parent_frame_id = s.frame_id
                msg.child_frame_id = child
                pos, ori = msg.translation, msg.rotation
            pos.x, pos.y, pos.z = p
            ori.w, ori.x, ori.y, ori.z = r
            out.append(msg.SerializeToString())
        return Cls.DESCRIPTOR.full_name, "protobuf", "protobuf", _fds_bytes(Cls), out
    raise ParameterError(f"pose_format {fmt!r} is unknown; use one of {', '.join(POSE_FORMATS)}")


def write_mcap(
    twin: TwinRun,
    path: str | os.PathLike[str],
    *,
    pose_format: str = "pose",
    compression: str = "zstd",
    chunk_size: int = 1 << 20,
    embed_params: bool = True,
    use_ros2_writer: bool = False,
    write_truth: bool = True,
    chaser_topic: str = TOPIC_CHASER,
    target_topic: str = TOPIC_TARGET,
    wrench_topic: str = TOPIC_WRENCH,
    untracked: str = "nan",
) -> Path:
    """Write a twin run as an MCAP recording (atomically), with its truth beside it.

    Parameters
    ----------
    twin : TwinRun
        The run.
    path : path-like
        Output ``.mcap``; the truth goes to ``<path>.truth.json`` (suffix replaced).
    pose_format : str, optional
        One of :data:`POSE_FORMATS`: ``pose`` (PoseStamped), ``transform``
        (TransformStamped), ``tf`` (one TFMessage per tick with both bodies on ``/tf``),
        ``tf_split`` (one TFMessage per body sample on ``/tf``), foxglove
        ``PoseInFrame``/``FrameTransform`` as JSON or protobuf.
    compression : {"zstd", "lz4", "none"}, optional
        Chunk compression.
    chunk_size : int, optional
        Target chunk size, bytes.
    embed_params : bool, optional
        Write the ``dockfit.experiment`` metadata record.
    use_ros2_writer : bool, optional
        Encode CDR messages one by one with ``mcap_ros2.writer`` instead of the bulk numpy
        encoder (same bytes; slower; for cross-checks). Only for the CDR formats.
    write_truth : bool, optional
        Also write the truth JSON.
    chaser_topic, target_topic, wrench_topic : str, optional
        Topic names (``tf`` formats use ``/tf`` for both bodies).
    untracked : {"nan", "drop"}, optional
        Write untracked mocap samples as NaN poses (default; the loader drops them with
        a warning) or leave them out like a recorder that skips them.

    Returns
    -------
    Path
        The written file.
    """
    from mcap.writer import CompressionType, Writer

    from dockfit.io import _cdr

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    if compression not in comp:
        raise ParameterError(f"compression {compression!r} is unknown; use zstd, lz4 or none")
    if pose_format not in POSE_FORMATS:
        raise ParameterError(
            f"pose_format {pose_format!r} is unknown; use one of {', '.join(POSE_FORMATS)}"
        )
    dst = Path(path)
    streams: list[
        tuple[str, str, str, str, bytes, list[bytes], NDArray[np.int64], NDArray[np.int64]]
    ] = []
    if untracked not in ("nan", "drop"):
        raise ParameterError("untracked must be 'nan' or 'drop'")
    c, t = twin.chaser, twin.target
    if untracked == "drop":

        def tracked(s: PoseSeries) -> PoseSeries:
            ok = np.isfinite(s.position_m).all(axis=1)
            return PoseSeries(
                t_ns=s.t_ns[ok],
                position_m=s.position_m[ok],
                quat_wxyz=s.quat_wxyz[ok] if s.quat_wxyz is not None else None,
                log_ns=s.log_ns[ok] if s.log_ns is not None else None,
                topic=s.topic,
                frame_id=s.frame_id,
            )

        c, t = tracked(c), tracked(t)
    if pose_format == "tf":
        # both bodies in one TFMessage per tick (the union of ticks; a missing body's
        # transform is written NaN so every message keeps the fixed layout)
        ticks = np.union1d(c.t_ns, t.t_ns)

        def on(s: PoseSeries) -> tuple[FArr, FArr]:
            p = np.full((ticks.size, 3), np.nan)
            q = np.full((ticks.size, 4), np.nan)
            i = np.searchsorted(ticks, s.t_ns)
            p[i] = s.position_m
            if s.quat_wxyz is not None:
                q[i] = s.quat_wxyz
            return p, q

        pc, qc = on(c)
        pt, qt = on(t)
        log = np.maximum(
            np.interp(ticks, c.t_ns, c.log_ns if c.log_ns is not None else c.t_ns),
            np.interp(ticks, t.t_ns, t.log_ns if t.log_ns is not None else t.t_ns),
        ).astype(np.int64)
        payloads = _cdr.encode_tf_message(
            [ticks, ticks], [pc, pt], [qc, qt], c.frame_id, ["chaser", "target"]
        )
        streams.append(
            (
                "/tf",
                _cdr.TF_MESSAGE,
                "ros2msg",
                "cdr",
                _cdr.ROS2_MSGDEFS[_cdr.TF_MESSAGE].encode(),
                payloads,
                ticks,
                log,
            )
        )
    else:
        tf_topic = pose_format == "tf_split"
        for s, topic, child in ((c, chaser_topic, "chaser"), (t, target_topic, "target")):
            name, senc, menc, sdata, payloads = _pose_payloads(pose_format, s, child)
            streams.append(
                (
                    "/tf" if tf_topic else topic,
                    name,
                    senc,
                    menc,
                    sdata,
                    payloads,
                    s.t_ns,
                    s.log_ns if s.log_ns is not None else s.t_ns,
                )
            )
    w = twin.wrench
    tq = w.torque_nm if w.torque_nm is not None else np.zeros_like(w.force_n)
    streams.append(
        (
            wrench_topic,
            _cdr.WRENCH_STAMPED,
            "ros2msg",
            "cdr",
            _cdr.ROS2_MSGDEFS[_cdr.WRENCH_STAMPED].encode(),
            _cdr.encode_wrench_stamped(w.t_ns, w.force_n, tq, w.frame_id),
            w.t_ns,
            w.log_ns if w.log_ns is not None else w.t_ns,
        )
    )
    # merge all streams by log time
    logs = np.concatenate([st[7] for st in streams])
    which = np.concatenate(
        [np.full(st[7].shape[0], k, dtype=np.int64) for k, st in enumerate(streams)]
    )
    idx = np.concatenate([np.arange(st[7].shape[0]) for st in streams])
    order = np.argsort(logs, kind="stable")
    with atomic_path(dst) as tmp, tmp.open("wb") as fh:
        if use_ros2_writer:
            from mcap_ros2._dynamic import generate_dynamic
            from mcap_ros2.writer import Writer as Ros2Writer

            rw = Ros2Writer(fh, chunk_size=chunk_size, compression=comp[compression])
            schemas: dict[str, Any] = {}
            decs: dict[str, Any] = {}
            by_topic: dict[str, Any] = {}
            for st in streams:
                if st[3] != "cdr":
                    raise ParameterError("use_ros2_writer needs a CDR pose_format")
                if st[1] not in schemas:
                    schemas[st[1]] = rw.register_msgdef(st[1], st[4].decode())
                    decs[st[1]] = generate_dynamic(st[1], st[4].decode())[st[1]]
                by_topic[st[0]] = schemas[st[1]]
            for o in order.tolist():
                st = streams[int(which[o])]
                i = int(idx[o])
                # decode our bytes into a ROS object, re-encode through mcap_ros2
                msg = decs[st[1]](st[5][i])
                rw.write_message(
                    st[0],
                    by_topic[st[0]],
                    msg,
                    log_time=int(st[7][i]),
                    publish_time=int(st[6][i]),
                    sequence=i,
                )
            if embed_params:
                rw.add_metadata("dockfit.experiment", _metadata(twin.params))
            rw.finish()  # type: ignore[no-untyped-call]
        else:
            wr = Writer(fh, chunk_size=chunk_size, compression=comp[compression])
            wr.start(profile="ros2" if streams[0][3] == "cdr" else "", library="dockfit twin")
            sid: dict[str, int] = {}
            chans: list[int] = []
            for st in streams:
                if st[1] not in sid:
                    sid[st[1]] = wr.register_schema(st[1], st[2], st[4])
                chans.append(wr.register_channel(st[0], st[3], sid[st[1]]))
            # same topic twice (tf_split): reuse the channel
            topic_ch: dict[str, int] = {}
            for k, st in enumerate(streams):
                chans[k] = topic_ch.setdefault(st[0], chans[k])
            add = wr.add_message
            for o in order.tolist():
                k = int(which[o])
                st = streams[k]
                i = int(idx[o])
                add(
                    chans[k],
                    log_time=int(st[7][i]),
                    publish_time=int(st[6][i]),
                    data=st[5][i],
                    sequence=i,
                )
            if embed_params:
                wr.add_metadata("dockfit.experiment", _metadata(twin.params))
            wr.finish()  # type: ignore[no-untyped-call]
    if write_truth:
        atomic_write_json(dst.with_suffix(".truth.json"), twin.truth)
    return dst


# ---------------------------------------------------------------------------
# CSV writer


def _fmt_cols(cols: list[NDArray[Any]], fmts: list[str]) -> str:
    fmt = ",".join(fmts)
    rows = np.column_stack(cols)
    import io

    buf = io.StringIO()
    np.savetxt(buf, rows, fmt=fmt, delimiter=",")
    return buf.getvalue()


#: The files of a CSV run folder written by :func:`write_csv_run`.
CSV_RUN_FILES = ("chaser.csv", "target.csv", "ft.csv", "run.toml", "run.truth.json")


def write_csv_run(
    twin: TwinRun,
    folder: str | os.PathLike[str],
    *,
    wrench_format: str = "ati",
    time_column: str = "time",
    clock_offset_s: float | None = None,
    clocks_synchronized: bool | None = None,
    counts_per_force: float = 1_000_000.0,
    counts_per_torque: float = 1_000_000.0,
    embed_params: bool = True,
    write_truth: bool = True,
) -> Path:
    """Write a twin run as PhaseSpace/ATI CSV files and a run manifest (atomically).

    The folder is built beside ``folder`` and takes its place in one step
    (:func:`dockfit._atomic.atomic_folder`): an interrupted run leaves the previous run or
    the new one, never a mixture. An existing ``folder`` may only hold a previous run's
    files (``chaser.csv``, ``target.csv``, ``ft.csv``, ``run.toml``, ``run.truth.json``).

    Parameters
    ----------
    twin : TwinRun
        The run.
    folder : path-like
        Output folder: ``chaser.csv``, ``target.csv``, ``ft.csv``, ``run.toml`` and
        ``run.truth.json``.
    wrench_format : {"ati", "plain"}, optional
        ATI Net F/T demo export (counts, RDT sequence) or ``time, fx, ..., tz``.
    time_column : {"time", "time_us", "time_ns"}, optional
        Pose time column (s, µs or ns since the mocap clock's origin).
    clock_offset_s : float, optional
        Plain wrench format: the F/T clock runs this many seconds *behind* the mocap
        clock (``t_pose = t_ft + clock_offset_s``) and the manifest says
        ``clocks_synchronized = false``. The ATI export's clock always starts at its first
        sample (RDT sequence / rate), so it is never synchronised. The truth stores the
        offset the loader must find as ``clock_offset_ns`` (ns, added to the wrench clock
        after ``time_origin_ns``).
    clocks_synchronized : bool, optional
        Override the manifest's ``clocks_synchronized`` (default: true for a plain
        wrench file without offset, else false).
    counts_per_force, counts_per_torque : float, optional
        ATI calibration counts per N and per N·m.
    embed_params : bool, optional
        Put the parameters in the manifest.
    write_truth : bool, optional
        Also write ``run.truth.json``.

    Returns
    -------
    Path
        The manifest ``run.toml``.

    Raises
    ------
    OutputError
        When ``folder`` holds other files, or is a file, or cannot be written.
    """
    import tomli_w

    if wrench_format not in ("ati", "plain"):
        raise ParameterError("wrench_format must be 'ati' or 'plain'")
    if time_column not in ("time", "time_us", "time_ns"):
        raise ParameterError("time_column must be time, time_us or time_ns")
    files: dict[str, str] = {}
    origin = EPOCH_NS  # the mocap clock's origin
    for s, cond, fname in (
        (twin.chaser, twin.chaser_cond, "chaser.csv"),
        (twin.target, twin.target_cond, "target.csv"),
    ):
        rel = s.t_ns - origin
        if time_column == "time":
            tcol, tfmt = rel / 1e9, "%.9f"
        elif time_column == "time_us":
            tcol, tfmt = np.round(rel / 1e3), "%d"
        else:
            tcol, tfmt = rel.astype(float), "%d"
        pos_mm = np.where(np.isfinite(s.position_m), s.position_m * 1e3, 0.0)
        q = s.quat_wxyz if s.quat_wxyz is not None else np.tile([1.0, 0, 0, 0], (len(s), 1))
        q = np.where(np.isfinite(q), q, 0.0)
        header = f"{time_column},x,y,z,qw,qx,qy,qz,cond\n"
        body = _fmt_cols(
            [
                tcol,
                pos_mm[:, 0],
                pos_mm[:, 1],
                pos_mm[:, 2],
                q[:, 0],
                q[:, 1],
                q[:, 2],
                q[:, 3],
                cond,
            ],
            [tfmt, "%.4f", "%.4f", "%.4f", "%.7f", "%.7f", "%.7f", "%.7f", "%.3f"],
        )
        if time_column == "time_ns":
            # exact integer nanoseconds (float formatting would round them)
            lines = body.splitlines()
            body = "".join(
                f"{int(r)}{ln[ln.index(',') :]}\n"
                for r, ln in zip(rel.tolist(), lines, strict=True)
            )
        files[fname] = header + body
    w = twin.wrench
    off_s = float(clock_offset_s) if clock_offset_s is not None else 0.0
    tq = w.torque_nm if w.torque_nm is not None else np.zeros_like(w.force_n)
    manifest: dict[str, Any] = {"chaser": "chaser.csv", "target": "target.csv", "wrench": "ft.csv"}
    truth = dict(twin.truth)
    if wrench_format == "plain":
        t_ft = (w.t_ns - origin) / 1e9 - off_s
        body = _fmt_cols(
            [t_ft, w.force_n[:, 0], w.force_n[:, 1], w.force_n[:, 2], tq[:, 0], tq[:, 1], tq[:, 2]],
            ["%.9f"] + ["%.6f"] * 6,
        )
        files["ft.csv"] = "time,fx,fy,fz,tx,ty,tz\n" + body
        sync = clock_offset_s is None
        truth["clock_offset_ns"] = round(off_s * 1e9)
    else:
        # ATI: the clock is RDT sequence / rate, starting at sequence 1 = first sample.
        rate = twin.ft_rate_hz
        n = len(w)
        seq = np.arange(1, n + 1)
        # RDT sequence k (from 1) is the k-th sample: on the mocap clock at about
        # t_first + (k - 1) / rate, so the ATI clock (seq / rate) is behind by this offset
        t_first_s = (w.t_ns[0] - origin) / 1e9
        truth["clock_offset_ns"] = int(origin) + round((t_first_s - 1.0 / rate) * 1e9)
        fc = np.round(w.force_n * counts_per_force)
        tc = np.round(tq * counts_per_torque)
        status = ["0x00000000"] * n
        ftseq = seq * 4 + 1000
        import datetime as _dt

        start = _dt.datetime.fromtimestamp(w.t_ns[0] / 1e9, tz=_dt.UTC)
        wall = (w.log_ns - origin) / 1e9 if w.log_ns is not None else (w.t_ns - origin) / 1e9
        pre = (
            f"Start Time:,{start.strftime('%m/%d/%Y %I:%M:%S %p')}\n"
            f"RDT Sample Rate:,{rate:g}\n"
            "Force Units:,N\n"
            f"Counts per Unit Force:,{counts_per_force:g}\n"
            "Torque Units:,N-m\n"
            f"Counts per Unit Torque:,{counts_per_torque:g}\n"
            "Status (hex),RDT Sequence,F/T Sequence,Fx,Fy,Fz,Tx,Ty,Tz,Time\n"
        )
        nums = _fmt_cols(
            [seq, ftseq, fc[:, 0], fc[:, 1], fc[:, 2], tc[:, 0], tc[:, 1], tc[:, 2]],
            ["%d"] * 8,
        ).splitlines()
        secs = np.mod(wall + 36000.0, 86400.0)
        hh = (secs // 3600).astype(int)
        mm = ((secs % 3600) // 60).astype(int)
        ss = secs % 60
        rows = [
            f"{st},{nm},{h:02d}:{m:02d}:{s:06.3f}\n"
            for st, nm, h, m, s in zip(
                status, nums, hh.tolist(), mm.tolist(), ss.tolist(), strict=True
            )
        ]
        files["ft.csv"] = pre + "".join(rows)
        sync = False
    manifest["pose_units"] = "mm"
    manifest["time_origin_ns"] = int(origin)
    manifest["clocks_synchronized"] = bool(
        sync if clocks_synchronized is None else clocks_synchronized
    )
    if embed_params:
        manifest.update(twin.params.known())
    files["run.toml"] = tomli_w.dumps(manifest)
    out = Path(folder)
    if out.is_symlink() and out.is_dir():
        out = Path(os.path.realpath(out))  # replace the folder the link points to, keep the link
    if out.is_dir():
        foreign = sorted(e.name for e in out.iterdir() if e.name not in CSV_RUN_FILES)
        if foreign:
            raise OutputError(
                f"output folder {str(folder)!r} holds files that are not part of a CSV run "
                f"({', '.join(foreign[:3])}), which writing the run would delete; choose an "
                "empty or new folder, or a previous run's"
            )
    check_folder_holds_no_input(out)
    # the run is built in a folder beside ``out`` and swapped in at once: a kill leaves the
    # old run or the new one, never a mixture
    with atomic_folder(out) as tmp:
        for name, text in files.items():
            atomic_write_text(tmp / name, text)
        if write_truth:
            atomic_write_json(tmp / "run.truth.json", truth)
    return Path(folder) / "run.toml"


def record_twin(
    params: Params,
    u0: float,
    *,
    mode: str = "passive",
    mcap_path: str | os.PathLike[str] | None = None,
    csv_dir: str | os.PathLike[str] | None = None,
    seed: int = 0,
    k_f: float | None = None,
    b_f: float | None = None,
    m_f: float | None = None,
    **twin_options: Any,
) -> dict[str, Any]:
    """Build a twin run and write it (``dockfit simulate --record/--record-csv``).

    Parameters
    ----------
    params : Params
        Experiment parameters.
    u0 : float
        Closing speed at first contact, m/s.
    mode : {"passive", "impedance"}, optional
        Probe model.
    mcap_path : path-like, optional
        Write the MCAP recording here (truth beside it).
    csv_dir : path-like, optional
        Write the CSV run (ATI wrench format, unsynchronised clocks) into this folder.
    seed : int, optional
        Random seed.
    k_f, b_f, m_f : float, optional
        Impedance parameters (impedance mode).
    **twin_options
        Further keyword arguments of :func:`make_twin`.

    Returns
    -------
    dict
        The truth (also written as JSON), plus ``files`` (list of written paths).
    """
    twin = make_twin(params, u0, seed=seed, mode=mode, k_f=k_f, b_f=b_f, m_f=m_f, **twin_options)
    files: list[str] = []
    if mcap_path is not None:
        p = write_mcap(twin, mcap_path)
        files += [str(p), str(Path(p).with_suffix(".truth.json"))]
    if csv_dir is not None:
        m = write_csv_run(twin, csv_dir)
        files += [
            str(m.parent / n)
            for n in ("chaser.csv", "target.csv", "ft.csv", "run.toml", "run.truth.json")
        ]
    truth = dict(twin.truth)
    truth["files"] = files
    return truth
