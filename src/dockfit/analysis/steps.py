"""Analysis of one recorded docking run: velocities, impact time, docking time, verdict.

:func:`analyze` is pure: a :class:`~dockfit.io.recording.Recording` and
:class:`~dockfit.params.Params` in, a :class:`~dockfit.analysis.result.RunAnalysis` out.
It runs these steps, each a function here:

- :func:`_usable_inputs` -- untracked or out-of-order pose samples dropped, enough data;
- :func:`dockfit.analysis.impact.detect_impact` -- contact interval from the F/T trace (threshold
  method and model fit);
- :func:`_pose_clock`, :func:`_check_position_units` -- the impact inside the pose record,
  positions plausibly in metres;
- :func:`_fit_motion` -- approach axis and straight-line fits before/after the impact
  (:mod:`dockfit.analysis.kinematics`), the table's shared acceleration, a body's own
  deceleration after the impact (:func:`_own_decelerations`: a drag, fitted as one), and
  each window checked for a touch inside it and for residual structure
  (:func:`_checked_windows`); touches (velocity steps) are looked for first, beyond a
  parabola (:func:`_touches`), and again against the table's model once it is known
  (:func:`_late_touches`): each cuts its window, the models are chosen again, and
  :func:`_cut_at_touches` names them in the warnings;
- :func:`_relative_speeds`, :func:`_check_windows` -- the paper's eq. 23 speeds, the
  restitution, sanity of the windows;
- :func:`_momentum` -- the momentum balance (with the masses): swapped topics, and a touch
  too close to the impact for its window to show (:mod:`dockfit.analysis.momentum`), which
  widens the velocities' standard errors;
- :func:`_refined_impact` -- the linear-spring pulse fit again, with the damping that the
  measured restitution implies;
- :func:`_docking_times` -- eqs. 3, 24, 1 (``t_en``, ``t_ex``, ``t_tot`` from the MEASURED
  speeds and ``t_imp`` with the given ``d_dc``) and eq. 2 (the verdict);
- :func:`_theory` -- :func:`dockfit.theory.predict` for the theory column;
- :func:`_force_deflection` -- the preloaded spring and damper through the contact
  (:mod:`dockfit.analysis.force_deflection`).

Warnings go through :func:`dockfit.warn.warn`; :func:`analyze` collects them on the result.
Only numpy is imported on this path (no scipy, pandas, matplotlib).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dockfit.analysis.force_deflection import ForceDeflectionFit, fit_force_deflection
from dockfit.analysis.impact import ImpactResult, detect_impact
from dockfit.analysis.kinematics import (
    OWN_ACCEL_Z,
    STEP_Z,
    TILT_ALPHA,
    TILT_CHI2,
    BodyKinematics,
    LineFit,
    SharedAccelFit,
    Step,
    Window,
    approach_axis,
    body_velocities,
    find_step,
    fit_drag,
    fit_line,
    fit_shared_accel,
    lateral_axis,
    step_evidence,
    usable_pose_mask,
    window_structure,
)
from dockfit.analysis.momentum import (
    MOMENTUM_Z,
    MOMENTUM_Z_TOUCHED,
    MomentumBalance,
    momentum_balance,
)
from dockfit.analysis.result import (
    ApproachAxis,
    Measurements,
    Momentum,
    RunAnalysis,
    SampleCounts,
    StandardErrors,
    TableAccel,
    TheoryPrediction,
)
from dockfit.errors import AnalysisError, DockfitError, ParameterError
from dockfit.io.recording import PoseSeries, Recording, WrenchSeries
from dockfit.params import DEFAULT_B_I_FRAC, DEFAULT_K_I, Params
from dockfit.warn import collect, warn, warn_all

__all__ = ["analyze"]

#: Faster than this (m/s) is impossible on an air-bearing testbed: wrong position units.
MAX_PLAUSIBLE_SPEED = 2.0
#: A docking approach moves the Chaser at least this far (m) over a run.
MIN_PLAUSIBLE_TRAVEL_M = 2e-3

#: Width of the prior on the slow mode's damping ratio taken from the measured
#: restitution (linear-spring pulse model): ``sd = REL * zeta_e + ABS``. Other losses
#: (cross-axis motion, the tip's impact) make the restitution a loose guide only.
ZETA_PRIOR_REL = 0.5
ZETA_PRIOR_ABS = 0.005

FloatArray = NDArray[np.float64]


# --- step results ------------------------------------------------------------------------


@dataclass(frozen=True)
class _Inputs:
    """The usable series of the recording."""

    chaser: PoseSeries
    target: PoseSeries
    wrench: WrenchSeries


@dataclass(frozen=True)
class _Clock:
    """Float pose times (s from ``t_ref_ns``, the first pose stamp) and the contact."""

    t_ref_ns: int
    chaser_t: FloatArray
    target_t: FloatArray
    contact_start: float
    contact_end: float


@dataclass(frozen=True)
class _Motion:
    """The approach axis, both bodies' window fits and the gap kept around the contact."""

    approach: ApproachAxis
    chaser: BodyKinematics
    target: BodyKinematics
    margin_s: float
    table_accel: TableAccel | None = None

    @property
    def table_along(self) -> tuple[float, float]:
        """The table's acceleration along the axis and its error, m/s², when the velocities
        come from its parabolas (it is significant), else (0, 0)."""
        t = self.table_accel
        return (t.along, t.along_stderr) if t is not None and t.significant else (0.0, 0.0)


@dataclass(frozen=True)
class _Speeds:
    """Eq. 23's velocities and relative speeds with their standard errors (m/s, 1)."""

    xdot_c_0: float
    xdot_c_f: float
    xdot_t_0: float
    xdot_t_f: float
    se_xdot_c_0: float
    se_xdot_c_f: float
    se_xdot_t_0: float
    se_xdot_t_f: float
    u_rel_0: float
    u_rel_f: float
    se_u_rel_0: float
    se_u_rel_f: float
    restitution: float
    se_restitution: float


@dataclass(frozen=True)
class _DockingTimes:
    """Eqs. 3, 24, 1 and 2 from the measured speeds (None without ``d_dc``/``t_d``)."""

    t_en: float | None = None
    t_ex: float | None = None
    t_tot: float | None = None
    se_t_en: float | None = None
    se_t_ex: float | None = None
    se_t_tot: float | None = None
    docked: bool | None = None


# --- steps -------------------------------------------------------------------------------


def _finite_poses(s: PoseSeries, name: str) -> PoseSeries:
    """Drop non-finite (untracked) pose samples and unsorted stamps, with a warning."""
    ok = usable_pose_mask(s)
    if ok.all():
        return s
    warn(f"{name}: {int((~ok).sum())} untracked or out-of-order pose samples ignored")
    t = np.asarray(s.t_ns, dtype=np.int64)
    pos = np.asarray(s.position_m, dtype=float)
    q = None if s.quat_wxyz is None else np.asarray(s.quat_wxyz, dtype=float)[ok]
    return PoseSeries(
        t_ns=t[ok], position_m=pos[ok], quat_wxyz=q, topic=s.topic, frame_id=s.frame_id
    )


def _usable_inputs(recording: Recording) -> _Inputs:
    """The recording's usable samples; too few of any kind is an error."""
    ch = _finite_poses(recording.chaser, "Chaser")
    tg = _finite_poses(recording.target, "Target")
    wr = recording.wrench
    for name, s in (("Chaser", ch), ("Target", tg)):
        if len(s) < 20:
            raise AnalysisError(
                f"the {name} pose series has only {len(s)} samples; check the "
                f"{name.lower()} topic or file"
            )
    if len(wr) < 50:
        raise AnalysisError(
            f"the F/T trace has only {len(wr)} samples; check the wrench topic or file"
        )
    return _Inputs(ch, tg, wr)


def _rel_s(t_ns: NDArray[np.int64], t_ref_ns: int) -> FloatArray:
    return np.asarray((np.asarray(t_ns, dtype=np.int64) - t_ref_ns) * 1e-9, dtype=float)


def _pose_clock(inp: _Inputs, imp: ImpactResult) -> _Clock:
    """Pose times from the first pose stamp; the impact must lie inside both records."""
    t_ref_ns = int(min(int(inp.chaser.t_ns[0]), int(inp.target.t_ns[0])))
    tc = _rel_s(inp.chaser.t_ns, t_ref_ns)
    tt = _rel_s(inp.target.t_ns, t_ref_ns)
    t_start = (imp.start_ns - t_ref_ns) * 1e-9
    t_end = (imp.end_ns - t_ref_ns) * 1e-9
    for name, ts in (("Chaser", tc), ("Target", tt)):
        if not (ts[0] < t_start and t_end < ts[-1]):
            raise AnalysisError(
                f"the impact ({t_start:.3f} .. {t_end:.3f} s after the first pose) lies "
                f"outside the {name} pose record ({ts[0]:.3f} .. {ts[-1]:.3f} s); are the "
                "pose and F/T clocks the same? (for CSV runs set clocks_synchronized = false)"
            )
    return _Clock(t_ref_ns, tc, tt, t_start, t_end)


def _check_position_units(inp: _Inputs) -> None:
    """Positions must look like metres on a testbed (neither mm nor km)."""
    ext_c = float(np.linalg.norm(np.ptp(inp.chaser.position_m, axis=0)))
    if ext_c < MIN_PLAUSIBLE_TRAVEL_M:
        raise AnalysisError(
            f"the Chaser moves only {ext_c * 1e3:.3g} mm during the whole run; the positions "
            'look like metres declared as millimetres (set pose_units = "m" in the run '
            "manifest) or the chaser topic is wrong"
        )
    for name, s in (("Chaser", inp.chaser), ("Target", inp.target)):
        ext = float(np.ptp(s.position_m, axis=0).max())
        if ext > 50.0:
            raise AnalysisError(
                f"the {name} positions span {ext:.4g} m, impossible on a testbed; positions "
                'look like millimetres declared as metres (set pose_units = "mm" in the run '
                "manifest, or convert to m)"
            )


def _fit_motion(
    inp: _Inputs, clock: _Clock, imp: ImpactResult, clock_offset_stderr_ns: float | None
) -> _Motion:
    """Approach axis and both bodies' straight-line fits before and after the impact.

    The windows keep a margin from the contact of five pose samples (at least 50 ms,
    plus three sigma of an estimated F/T clock offset); a later force pulse (a second
    impact) ends the post-impact free flight.
    """
    tc, tt = clock.chaser_t, clock.target_t
    rate = min(1.0 / float(np.median(np.diff(tc))), 1.0 / float(np.median(np.diff(tt))))
    margin = max(0.05, 5.0 / rate)
    if clock_offset_stderr_ns is not None:
        margin += 3.0 * clock_offset_stderr_ns * 1e-9
    axis, info = approach_axis(
        tc,
        inp.chaser.position_m,
        tt,
        inp.target.position_m,
        clock.contact_start,
        margin_s=margin,
        chaser_quat=inp.chaser.quat_wxyz,
        target_quat=inp.target.quat_wxyz,
    )
    post_limit = None
    if len(imp.pulses_ns) > 1:
        post_limit = (imp.pulses_ns[1][0] - clock.t_ref_ns) * 1e-9 - margin
    bodies = ((tc, inp.chaser.position_m), (tt, inp.target.position_m))
    # per body: (pre-impact window starts after, post-impact window ends before), s
    limits: list[tuple[float | None, float | None]] = [(None, post_limit), (None, post_limit)]

    def windows(accel: float, parabola: bool = False) -> list[BodyKinematics]:
        return [
            body_velocities(
                t,
                pos,
                axis,
                impact_start=clock.contact_start,
                impact_end=clock.contact_end,
                margin_s=margin,
                post_limit=lim[1],
                accel=accel,
                parabola=parabola,
                pre_limit=lim[0],
            )
            for (t, pos), lim in zip(bodies, limits, strict=True)
        ]

    # touches first: a velocity step cuts its window before any model is chosen (a
    # slowing touch is no drag, a push no tilt)
    par = windows(0.0, parabola=True)
    touches: list[_Touch] = []
    for _ in range(MAX_TOUCH_ROUNDS):
        found = _touches(par, clock, margin)
        if not found:
            break
        _cut(limits, found)
        touches.extend(found)
        par = windows(0.0, parabola=True)
    normal = info["plane_normal"]
    lateral = lateral_axis(axis, None if normal is None else np.asarray(normal, dtype=float))

    everywhere = False  # a drag on both bodies at all times (models' first choice)

    def models(
        par: list[BodyKinematics],
    ) -> tuple[list[BodyKinematics], TableAccel, dict[int, float], float]:
        nonlocal everywhere
        drag = _drag_before_and_after(par, clock)
        everywhere = drag is not None
        if drag is not None:
            return _drag_models(par, bodies, lateral, clock, drag)
        kin = line_kin = windows(0.0)
        along, across, tilt = _table_accel(kin, bodies, lateral, clock)
        line_fit = (along, across, tilt)
        # a first estimate from windows grown on parabolas of any acceleration (the straight
        # windows stop where a curvature shows, so they under-estimate it); then
        # the windows grow while the motion is the table's parabola (a straight line of the
        # positions less the acceleration's share), until the acceleration and the windows agree
        dragged = _own_decelerations(par, clock)
        if dragged:
            # a body with an acceleration of its own after the impact (a drag) says nothing of
            # the table: its post-impact window leaves the shared fit
            kin = line_kin = _with_own_posts(line_kin, par, dragged, clock)
            along, across, tilt = _table_accel(kin, bodies, lateral, clock, dragged)
            line_fit = (along, across, tilt)
        along, _, _ = _table_accel(par, bodies, lateral, clock, dragged)
        for _ in range(MAX_TILT_ITER):
            kin = windows(along.accel)
            prev = along.accel
            along, across, tilt = _table_accel(kin, bodies, lateral, clock, dragged)
            if abs(along.accel - prev) < 0.2 * max(along.accel_stderr, 1e-12):
                break
        if not tilt.significant:
            kin = line_kin
            along, across, tilt = line_fit
        if tilt.significant:
            warn(
                f"the table is not level by about {tilt.tilt_urad:.0f} µrad (both bodies accelerate "
                f"by {tilt.along * 1e6:+.0f} µm/s² along and {tilt.across * 1e6:+.0f} µm/s² across "
                "the axis in free flight); the velocities are those of the parabolas at the "
                "impact instants"
            )
            fits = iter(along.fits)
            kin = [
                dataclasses.replace(
                    k,
                    pre=_with_fit(k.pre, next(fits)),
                    post=k.post if i in dragged else _with_fit(k.post, next(fits)),
                )
                for i, k in enumerate(kin)
            ]
        if dragged:
            acc = (along.accel, along.accel_stderr) if tilt.significant else (0.0, 0.0)
            kin = _with_own_posts(kin, par, dragged, clock, acc)
        acc_table = along.accel if tilt.significant else 0.0
        return kin, tilt, dragged, acc_table

    # then the models; a step that shows only against the table's model (a straight line
    # less the table's parabola, more sensitive than a parabola of its own) cuts the windows
    # and the models are chosen again
    for rnd in range(MAX_TOUCH_ROUNDS + 1):
        with collect() as messages:
            kin, tilt, dragged, acc_table = models(par)
        if rnd == MAX_TOUCH_ROUNDS or everywhere:
            break
        found = _late_touches(kin, dragged, clock, margin, acc_table)
        if not found:
            break
        _cut(limits, found)
        touches.extend(found)
        par = windows(0.0, parabola=True)
    warn_all(messages)
    kin = [
        _checked_windows(k, name, clock, acc_table)
        for k, name in zip(kin, ("Chaser", "Target"), strict=True)
    ]
    kin = _cut_at_touches(kin, touches, clock, margin)
    approach = ApproachAxis(
        axis=(float(axis[0]), float(axis[1]), float(axis[2])),
        separation_m=info["separation_m"],
        plane_normal=None if normal is None else (normal[0], normal[1], normal[2]),
        plane_normal_from=info["plane_normal_from"],
    )
    return _Motion(approach, kin[0], kin[1], margin, tilt)


def _with_fit(w: Window, fit: LineFit) -> Window:
    return dataclasses.replace(w, fit=fit)


def _window_samples(k: BodyKinematics, w: Window) -> NDArray[np.bool_]:
    return np.asarray((k.s_t >= w.t_start) & (k.s_t <= w.t_end), dtype=bool)


def _table_accel(
    kin: list[BodyKinematics],
    bodies: tuple[tuple[FloatArray, FloatArray], ...],
    lateral: FloatArray,
    clock: _Clock,
    dragged: dict[int, float] | None = None,
) -> tuple[SharedAccelFit, SharedAccelFit, TableAccel]:
    """The acceleration the four free-flight windows share, along and across the axis.

    Nested models: straight lines (8 parameters) against lines with one common
    acceleration (9), in each direction; the two drops in chi-square add to a 2-dof
    chi-square on a level table, compared with :data:`TILT_CHI2`. The post-impact windows
    of the bodies in ``dragged`` (0: Chaser, 1: Target), which accelerate on their own,
    are left out.
    """
    seg_al: list[tuple[FloatArray, FloatArray, float]] = []
    seg_ac: list[tuple[FloatArray, FloatArray, float]] = []
    for i, (k, (_t, pos)) in enumerate(zip(kin, bodies, strict=True)):
        s_lat = (pos - pos.mean(axis=0)) @ lateral
        sides = [(k.pre, clock.contact_start)]
        if not dragged or i not in dragged:
            sides.append((k.post, clock.contact_end))
        for w, anchor in sides:
            m = _window_samples(k, w)
            seg_al.append((k.s_t[m], k.s_m[m], anchor))
            seg_ac.append((k.s_t[m], s_lat[m], anchor))
    along = fit_shared_accel(seg_al)
    across = fit_shared_accel(seg_ac)
    chi2 = along.z**2 + across.z**2
    tilt = TableAccel(
        along=along.accel,
        across=across.accel,
        along_stderr=along.accel_stderr,
        across_stderr=across.accel_stderr,
        chi2=chi2,
        significant=bool(chi2 > TILT_CHI2),
        alpha=TILT_ALPHA,
    )
    return along, across, tilt


#: |z| of the difference between a body's post-impact acceleration (its window grown on a
#: parabola of any acceleration) and the one the pre-impact windows share, above which the
#: body accelerates on its own after the impact (a drag, a hose): two-sided, about 6e-5 per
#: body on a run without one.
DRAG_Z = 4.0

#: The same for the other body once one body decelerates beyond :data:`DRAG_Z`.
DRAG_Z_OTHER = 2.5

_BODY = ("Chaser", "Target")


def _own_decelerations(par: list[BodyKinematics], clock: _Clock) -> dict[int, float]:
    """Bodies (0: Chaser, 1: Target) with an acceleration of their own after the impact.

    The pre-impact windows (grown on parabolas of any acceleration) give the table's
    acceleration; each post-impact window (grown alike, so that a drag's gradual slowing
    does not cut it to the noise) gets a parabola of its own. A difference beyond
    :data:`DRAG_Z` standard errors is named in the warnings.

    Returns
    -------
    dict
        Body index to a first guess of its drag rate, 1/s (``-accel / velocity``; 0 when
        the own acceleration does not oppose the motion).
    """
    pre = fit_shared_accel(
        [
            (k.s_t[m], k.s_m[m], clock.contact_start)
            for k in par
            for m in [_window_samples(k, k.pre)]
        ]
    )
    out: dict[int, float] = {}
    tests = []
    for k in par:
        m = _window_samples(k, k.post)
        own = _own_parabola(k.s_t[m], k.s_m[m], clock.contact_end)
        d = own.accel - pre.accel
        se = math.hypot(own.accel_stderr, pre.accel_stderr)
        tests.append((own, d, se, d / se))
    # a drag is the testbed's (the air film's): once one body shows it plainly, the other
    # (often the slower, where it is small) is tested at a lower threshold
    first = any(abs(z) > DRAG_Z and d * own.slope < 0 for own, d, _, z in tests)
    for i, (k, (own, d, se, z)) in enumerate(zip(par, tests, strict=True)):
        if abs(z) <= DRAG_Z and not (first and d * own.slope < 0 and abs(z) > DRAG_Z_OTHER):
            continue
        v = own.slope
        drag = d * v < 0
        out[i] = -d / v if drag else 0.0
        warn(
            f"the {_BODY[i]} {'decelerates' if drag else 'accelerates'} on its own after the "
            f"impact ({d * 1e6:+.0f} ± {se * 1e6:.0f} µm/s² beyond the table's acceleration, "
            f"z = {z:+.1f}"
            + (f": a drag of about {out[i]:.2g}/s" if drag else ": a hose or a push?")
            + "); its velocity at the impact end is that of "
            + ("a decelerating fit" if drag else "its own parabola")
            + f" over {k.post.t_end - k.post.t_start:.1f} s, with a wider error, and the "
            "window is left out of the table's acceleration"
        )
    return out


#: |z| of the difference between the two bodies' own accelerations before the impact (their
#: windows grown on parabolas) above which they do not share one uniform field: with the
#: faster body slowing more, a drag acting all the time (an air film, a hose), before the
#: impact as after it.
PRE_DRAG_Z = 4.5

#: Chi-square (2 dof) of the four windows' accelerations about ``a - k v`` above which no
#: common drag explains them (false-alarm probability 1e-3).
DRAG_FIT_CHI2 = -2.0 * math.log(1e-3)


@dataclass(frozen=True)
class _Drag:
    """A drag common to both bodies and the table's acceleration under it (m/s², 1/s)."""

    accel: float
    accel_stderr: float
    k: float
    k_stderr: float
    chi2: float


def _own_parabola(t: FloatArray, s: FloatArray, anchor: float) -> LineFit:
    """A free flight's parabola of its own acceleration, its velocity at ``anchor``."""
    return fit_shared_accel([(t, s, anchor)], own_accel=True).fits[0]


def _four_windows(
    kin: Sequence[BodyKinematics], clock: _Clock
) -> tuple[tuple[BodyKinematics, Window, float], ...]:
    """The four free flights as (body, window, anchor), in the order ``xdot_c_0, xdot_c_f,
    xdot_t_0, xdot_t_f``: the anchor is the contact's start before it, its end after it."""
    c, t = kin
    return (
        (c, c.pre, clock.contact_start),
        (c, c.post, clock.contact_end),
        (t, t.pre, clock.contact_start),
        (t, t.post, clock.contact_end),
    )


def _drag_before_and_after(par: list[BodyKinematics], clock: _Clock) -> _Drag | None:
    """A drag on both bodies at all times: ``dv/dt = a - k v`` in every free flight.

    A uniform field gives both bodies one acceleration before the impact; when their own
    accelerations there (parabolas over the windows grown on parabolas) differ beyond
    :data:`PRE_DRAG_Z` and the faster body slows more, the four windows' accelerations are
    fitted (weighted least squares) as ``a - k v_w`` (``v_w`` each window's mean velocity): the
    table's ``a`` and the drag rate ``k``. None when the test does not fire, or ``k`` is not
    positive and :data:`PRE_DRAG_Z` standard errors from 0, or the four do not fit
    (:data:`DRAG_FIT_CHI2`).
    """

    def own(i: int) -> LineFit | None:
        body, w, anchor = windows[i]
        m = _window_samples(body, w)
        return _own_parabola(body.s_t[m], body.s_m[m], anchor) if int(m.sum()) >= 12 else None

    windows = _four_windows(par, clock)
    c0, t0 = own(0), own(2)
    if c0 is None or t0 is None:
        return None
    d = c0.accel - t0.accel
    se = math.hypot(c0.accel_stderr, t0.accel_stderr)
    dv = c0.slope - t0.slope
    if se <= 0 or abs(d / se) <= PRE_DRAG_Z or d * dv >= 0:
        return None
    cf, tf = own(1), own(3)  # the post-impact parabolas only once the test fires
    if cf is None or tf is None:
        return None
    fits = [c0, cf, t0, tf]
    # a - k v over the four windows, each weighted by its acceleration's error; a
    # parabola's acceleration is the window's mean, so v is taken at the window's middle
    A = np.array(
        [[1.0, -(f.slope + f.accel * (0.5 * (f.t_start + f.t_end) - f.t_ref))] for f in fits]
    )
    y = np.array([f.accel for f in fits])
    wt = np.array([1.0 / max(f.accel_stderr, 1e-12) for f in fits])
    coef, *_ = np.linalg.lstsq(A * wt[:, None], y * wt, rcond=None)
    cov = np.linalg.pinv((A * wt[:, None]).T @ (A * wt[:, None]))
    r = (y - A @ coef) * wt
    chi2 = float(r @ r)
    scale = max(chi2 / 2.0, 1.0)  # 2 dof: a model that does not fit widens its errors
    a, k = float(coef[0]), float(coef[1])
    se_k = math.sqrt(cov[1, 1] * scale)
    # one drag must explain all four windows: significant, and a fit (a touch or a push in one
    # window makes the bodies' accelerations differ too, but no common rate fits them)
    if k <= 0 or k < PRE_DRAG_Z * se_k or chi2 > DRAG_FIT_CHI2:
        return None
    return _Drag(a, math.sqrt(cov[0, 0] * scale), k, se_k, chi2)


def _drag_models(
    par: list[BodyKinematics],
    bodies: tuple[tuple[FloatArray, FloatArray], ...],
    lateral: FloatArray,
    clock: _Clock,
    drag: _Drag,
) -> tuple[list[BodyKinematics], TableAccel, dict[int, float], float]:
    """Every window a decelerating fit on the table's acceleration under a common drag.

    The windows are those grown on parabolas; each gets :func:`fit_drag` (its own rate, from
    the common one as the guess) with the acceleration ``drag.accel`` and its error; the
    across-axis acceleration is the straight lines' shared one (a drag across the axis,
    where the speeds are small, is negligible).
    """
    fitted = []
    for body, w, anchor in _four_windows(par, clock):
        m = _window_samples(body, w)
        fit = fit_drag(
            body.s_t[m],
            body.s_m[m],
            anchor,
            accel=drag.accel,
            accel_stderr=drag.accel_stderr,
            k_guess=drag.k,
        )
        fitted.append(_with_fit(w, fit))
    kin = [
        dataclasses.replace(k, pre=fitted[2 * i], post=fitted[2 * i + 1]) for i, k in enumerate(par)
    ]
    _, across, _ = _table_accel(par, bodies, lateral, clock)
    chi2 = (drag.accel / drag.accel_stderr) ** 2 + across.z**2
    tilt = TableAccel(
        along=drag.accel,
        across=across.accel,
        along_stderr=drag.accel_stderr,
        across_stderr=across.accel_stderr,
        chi2=chi2,
        significant=bool(chi2 > TILT_CHI2),
        alpha=TILT_ALPHA,
    )
    warn(
        f"both bodies slow down in proportion to their velocity, before the impact as after it "
        f"(a drag of about {drag.k:.2g} ± {drag.k_stderr:.1g}/s: an air film, a hose?); the "
        "velocities at the impact instants are those of decelerating fits"
        + (
            f" on the table's acceleration ({drag.accel * 1e6:+.0f} ± "
            f"{drag.accel_stderr * 1e6:.0f} µm/s² along the axis: the table is not level by "
            f"about {tilt.tilt_urad:.0f} µrad)"
            if tilt.significant
            else ""
        )
        + ", with wider errors"
    )
    return kin, tilt, {0: drag.k, 1: drag.k}, drag.accel if tilt.significant else 0.0


def _with_own_posts(
    kin: list[BodyKinematics],
    par: list[BodyKinematics],
    dragged: dict[int, float],
    clock: _Clock,
    accel: tuple[float, float] = (0.0, 0.0),
) -> list[BodyKinematics]:
    """The ``dragged`` bodies' post-impact windows: grown on a parabola, with their own fit.

    A deceleration (a drag guess above 0) is fitted as a velocity-proportional drag on top
    of the table's acceleration ``accel`` (value, standard error; m/s²), any other own
    acceleration as a parabola of its own.
    """
    out = []
    for i, k in enumerate(kin):
        if i in dragged:
            w = par[i].post
            m = _window_samples(par[i], w)
            t, s = par[i].s_t[m], par[i].s_m[m]
            if dragged[i] > 0:
                fit = fit_drag(
                    t,
                    s,
                    clock.contact_end,
                    accel=accel[0],
                    accel_stderr=accel[1],
                    k_guess=dragged[i],
                )
            else:
                fit = _own_parabola(t, s, clock.contact_end)
            k = dataclasses.replace(k, post=dataclasses.replace(w, fit=fit))
        out.append(k)
    return out


#: |z| of a window's own acceleration that rejects the model in a window that stopped
#: growing at a curvature (a gradual change such as a drag leaves about 2-3 there, the
#: window having backed off one growth step from the failing test).
OWN_ACCEL_Z_CUT = 2.0

#: Rounds of window growth with the estimated acceleration.
MAX_TILT_ITER = 4

#: Block chi-square per dof (8 blocks, 6 dof) above which a window's residuals have
#: structure: the threshold of the window-growth test (dof + 4 sqrt(2 dof) + 4) per dof.
BLOCK_RATIO_MAX = (6 + 4.0 * math.sqrt(12.0) + 4.0) / 6.0


def _checked_windows(
    k: BodyKinematics, name: str, clock: _Clock, accel: float = 0.0
) -> BodyKinematics:
    """Each window's residuals against its model: when neither a line nor the table's
    parabola fits, say so and widen the velocity's error honestly.

    A significant acceleration of the window's own (a drag, a hose, a touch: ``|z|`` above
    :data:`OWN_ACCEL_Z`, or above :data:`OWN_ACCEL_Z_CUT` in a post-impact window that
    stopped growing at a curvature, where a gradual change shows as a smaller ``z``; before
    the impact that stop is the thrusters' phase, an abrupt change) gives the
    window a parabola of its own (its velocity at the instant and a wider error); residual
    structure left after that (a block-means chi-square above :data:`BLOCK_RATIO_MAX`)
    multiplies the error by the square root of that chi-square per degree of freedom.
    """
    out = {}
    for side, w, anchor in (
        ("before", k.pre, clock.contact_start),
        ("after", k.post, clock.contact_end),
    ):
        w = _untouched(k, w, name, side, anchor, accel)
        m = _window_samples(k, w)
        t, s = k.s_t[m], k.s_m[m]
        fit = w.fit
        z, _ratio = window_structure(t, s, fit)
        cut = side == "after" and w.limited_by == "curvature"
        if abs(z) > OWN_ACCEL_Z or (cut and abs(z) > OWN_ACCEL_Z_CUT):
            own = _own_parabola(t, s, anchor)
            warn(
                f"the {name} {side} the impact moves neither in a straight line nor with the "
                f"table's acceleration (its own: {own.accel * 1e6:+.0f} ± "
                f"{own.accel_stderr * 1e6:.0f} µm/s², z = {z:+.1f}: a drag, a hose or a touch?); "
                "its velocity at the impact is that of its own parabola, with a wider error"
            )
            fit = own
        _z2, ratio = window_structure(t, s, fit)
        if ratio > BLOCK_RATIO_MAX:
            f = math.sqrt(ratio)
            warn(
                f"the {name}'s residuals {side} the impact have structure (block chi-square "
                f"{ratio:.1f} per dof); its velocity's standard error is widened {f:.1f}x"
            )
            fit = dataclasses.replace(
                fit, slope_stderr=fit.slope_stderr * f, intercept_stderr=fit.intercept_stderr * f
            )
        out[side] = _with_fit(w, fit) if fit is not w.fit else w
    return dataclasses.replace(k, pre=out["before"], post=out["after"])


#: Gap (s) kept between a window cut at a touch and the touch's estimated instant.
TOUCH_GAP_S = 0.05


def _untouched(
    k: BodyKinematics, w: Window, name: str, side: str, anchor: float, accel: float
) -> Window:
    """The window, or its part next to the impact when the body was touched inside it.

    With the table's acceleration known, a velocity step beyond a straight line of the
    positions less the table's parabola (:func:`~dockfit.analysis.kinematics.find_step`,
    ``|z|`` above :data:`STEP_Z`; beyond a parabola in a window with a model of its own) is
    named in the warnings, and the window is cut :data:`TOUCH_GAP_S` short of it and
    refitted with the window's table acceleration (a short window has the wide error it
    deserves).
    """
    m = _window_samples(k, w)
    t, s = k.s_t[m], k.s_m[m]
    base = w.fit
    own = base.drag_per_s != 0.0 or base.accel != accel
    step = find_step(t, s - 0.5 * accel * (t - anchor) ** 2, degree=2 if own else 1)
    if step is None or abs(step.z) <= STEP_Z:
        return w
    tb, dv = step.t, step.dv
    gap_s = min(TOUCH_GAP_S, 0.3 * abs(tb - anchor))
    lo, hi = (tb + gap_s, w.t_end) if side == "before" else (w.t_start, tb - gap_s)
    mm = (k.s_t >= lo) & (k.s_t <= hi)
    gap = tb - anchor if side == "after" else anchor - tb
    short = int(mm.sum()) < 12
    warn(
        f"the {name} was touched about {abs(gap):.2f} s {side} the impact (its velocity steps "
        f"by {dv * 1e3:+.3f} ± {step.dv_stderr * 1e3:.3f} mm/s, z = {step.z:+.1f}: a touch or "
        f"a push inside its fit window); the window is cut there"
        + (", too short to use: its velocity is unreliable" if short else "")
    )
    if short:
        f = abs(step.z)
        fit = dataclasses.replace(
            w.fit, slope_stderr=w.fit.slope_stderr * f, intercept_stderr=w.fit.intercept_stderr * f
        )
        return dataclasses.replace(w, fit=fit, limited_by="touch")
    t, s = k.s_t[mm], k.s_m[mm]
    a, se_a = (accel, base.accel_stderr) if not own else (accel, 0.0)
    line = fit_line(t, s - 0.5 * a * (t - anchor) ** 2, t_ref=anchor)
    L = float(t.max() - t.min())
    extra = 3.0 * abs(dv) * gap_s * gap_s / max(L, 1e-3) ** 2
    se = math.sqrt(line.slope_stderr**2 + (se_a * abs(float(np.mean(t)) - anchor)) ** 2 + extra**2)
    fit = dataclasses.replace(line, slope_stderr=se, accel=a, accel_stderr=se_a)
    return Window(float(t.min()), float(t.max()), fit, "touch")


@dataclass(frozen=True)
class _Touch:
    """A velocity step found in a body's free flight next to the impact."""

    body: int  # 0: Chaser, 1: Target
    side: str  # "before" or "after" the impact
    step: Step
    limit: float  # the window's new start (before) or end (after), s


def _cut(limits: list[tuple[float | None, float | None]], found: list[_Touch]) -> None:
    """Move each touched body's window limit to its touch (before: the start; after: the end)."""
    for tch in found:
        lo, hi = limits[tch.body]
        limits[tch.body] = (tch.limit, hi) if tch.side == "before" else (lo, tch.limit)


#: Rounds of the touch scan (each cuts the windows at the steps found and scans again).
MAX_TOUCH_ROUNDS = 3

#: A window cut at a touch shorter than this (s) is too short for a good estimate: said so.
TOUCH_SHORT_S = 0.5


def _touches(
    par: list[BodyKinematics],
    clock: _Clock,
    margin: float,
) -> list[_Touch]:
    """Velocity steps in the windows grown on parabolas, before any model is chosen.

    Each window is scanned for a step beyond a parabola of its own
    (:func:`~dockfit.analysis.kinematics.find_step`, ``|z|`` above :data:`STEP_Z`): a
    table's tilt is a parabola, a touch is not. One step per body and side at most.
    """
    out = []
    for i, k in enumerate(par):
        for side, w in (("before", k.pre), ("after", k.post)):
            after = side == "after"
            edge = clock.contact_end + margin if after else clock.contact_start - margin
            m = _window_samples(k, w)
            st = find_step(k.s_t[m], k.s_m[m], degree=2)
            if st is None or abs(st.z) <= STEP_Z:
                continue
            gap = min(TOUCH_GAP_S, 0.3 * abs(st.t - edge))
            out.append(_Touch(i, side, st, st.t - gap if after else st.t + gap))
    return out


#: Chi-square (in units of the noise) by which a step against the table's model must beat a
#: decelerating body's own model (a drag) to be named a touch instead: as much as it must
#: beat a straight line (the step's instant is scanned, the drag has one parameter more
#: than a line; a drag fitted 10 worse than a step by chance on a twin run).
TOUCH_OVER_DRAG_CHI2 = STEP_Z**2


def _late_touches(
    kin: list[BodyKinematics],
    dragged: dict[int, float],
    clock: _Clock,
    margin: float,
    accel: float,
) -> list[_Touch]:
    """Steps against the table's model (a straight line less its parabola) once it is known.

    Each chosen window is scanned for a step beyond that model (``|z|`` above
    :data:`STEP_Z`). A window that stopped growing at a curvature is scanned over a stretch
    twice as long (plus 1 s) too, to name the step that stopped it (not the Chaser's before
    the impact: its thrusters' phase lies there), where the step must also fit better than
    a drag or a parabola of the body's own. After the impact, a body with a model of
    its own (:func:`_own_decelerations`) is scanned over that longer stretch, and the step
    must also fit it better than the body's own model refitted there: by
    :data:`TOUCH_OVER_DRAG_CHI2` against a drag (a deceleration), at all against an own
    acceleration (which no drag gives). When both bodies seem to accelerate alike on their
    own after the impact, the pre-impact windows are scanned first against the acceleration
    the post-impact windows share (:func:`_pre_touches_from_posts`).
    """
    if len(dragged) == 2:
        early = _pre_touches_from_posts(kin, clock, margin, accel)
        if early:
            return early
    out = []
    for i, k in enumerate(kin):
        for side, w in (("before", k.pre), ("after", k.post)):
            after = side == "after"
            anchor = clock.contact_end if after else clock.contact_start
            edge = anchor + margin if after else anchor - margin
            own = after and i in dragged
            # (samples, the smooth model the step must beat: None, a drag guess, or -1 for
            # the better of a drag and a parabola)
            stretches: list[tuple[NDArray[np.bool_], float | None]] = []
            if not own:
                stretches.append((_window_samples(k, w), None))
            if (after or i == 1) and (own or w.limited_by == "curvature"):
                ext = 2.0 * (w.t_end - w.t_start) + 1.0
                if after:
                    m = (k.s_t >= w.t_start) & (k.s_t <= w.t_start + ext)
                else:
                    m = (k.s_t <= w.t_end) & (k.s_t >= w.t_end - ext)
                stretches.append((np.asarray(m, dtype=bool), dragged[i] if own else -1.0))
            for m, rival in stretches:
                t, s = k.s_t[m], k.s_m[m]
                y = s - 0.5 * accel * (t - anchor) ** 2
                st = find_step(t, y, degree=1)
                if st is None or abs(st.z) <= STEP_Z:
                    continue
                if rival is not None and not _step_beats_own(t, s, y, st, anchor, accel, rival):
                    continue
                gap = min(TOUCH_GAP_S, 0.3 * abs(st.t - edge))
                out.append(_Touch(i, side, st, st.t - gap if after else st.t + gap))
                break
    return out


def _pre_touches_from_posts(
    kin: list[BodyKinematics], clock: _Clock, margin: float, accel: float
) -> list[_Touch]:
    """Steps before the impact when both bodies seem to accelerate alike on their own after it.

    A table's acceleration is what the pre-impact windows share; a step in one of them (the
    Target's long free flight) biases it, and both post-impact windows then differ from it
    alike. When the two post-impact accelerations agree (within 3 standard errors) and
    their common value differs from the pre-impact one by more than :data:`DRAG_Z` of them,
    each pre-impact window is scanned against that common value, when the other body's
    pre-impact window moves with it (its own acceleration within 3 standard errors).
    """
    segs = []
    for k in kin:
        m = _window_samples(k, k.post)
        segs.append((k.s_t[m], k.s_m[m], clock.contact_end))
    own = [_own_parabola(*sg) for sg in segs]
    d = own[0].accel - own[1].accel
    if abs(d) > 3.0 * math.hypot(own[0].accel_stderr, own[1].accel_stderr):
        return []
    post = fit_shared_accel(segs)
    if abs(post.accel - accel) <= DRAG_Z * max(post.accel_stderr, 1e-12):
        return []
    anchor = clock.contact_start
    pre = []
    for k in kin:
        m = _window_samples(k, k.pre)
        pre.append((k.s_t[m], k.s_m[m]))
    own_pre = [_own_parabola(t, s, anchor) for t, s in pre]
    out = []
    for i, (t, s) in enumerate(pre):
        # the other body's pre-impact window must move with the post-impact acceleration
        other = own_pre[1 - i]
        if abs(other.accel - post.accel) > 3.0 * math.hypot(other.accel_stderr, post.accel_stderr):
            continue
        y = s - 0.5 * post.accel * (t - anchor) ** 2
        st = find_step(t, y, degree=1)
        if st is None or abs(st.z) <= STEP_Z:
            continue
        gap = min(TOUCH_GAP_S, 0.3 * abs(st.t - (anchor - margin)))
        out.append(_Touch(i, "before", st, st.t + gap))
    return out


def _step_beats_own(
    t: FloatArray,
    s: FloatArray,
    y: FloatArray,
    st: Step,
    anchor: float,
    accel: float,
    drag_guess: float,
) -> bool:
    """True when a line with a step (``y``: the positions less the table's parabola) fits
    better than a smooth model of the body's own: a drag when ``drag_guess > 0`` (by
    :data:`TOUCH_OVER_DRAG_CHI2`), a parabola when it is 0 (at all), the better of a drag and
    a parabola when it is negative (by :data:`TOUCH_OVER_DRAG_CHI2`: a drag too slight to be
    named bends a long stretch; before the impact a parabola alone)."""
    h = np.maximum(t - st.t, 0.0)
    A = np.column_stack([np.ones(t.size), t - anchor, h])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    rss_step = float(np.sum((y - A @ coef) ** 2))
    noise2 = rss_step / max(t.size - 3, 1)
    rivals = [_own_parabola(t, s, anchor)]
    if drag_guess != 0.0 and float(np.min(t)) >= anchor:  # a drag after the impact only
        try:
            drag = fit_drag(t, s, anchor, accel=accel, k_guess=max(drag_guess, 0.0))
        except (AnalysisError, np.linalg.LinAlgError):
            pass
        else:
            rivals = [drag] if drag_guess > 0 else [*rivals, drag]
    need = 0.0 if drag_guess == 0.0 else TOUCH_OVER_DRAG_CHI2
    rss_own = min(float(np.sum((s - f(t)) ** 2)) for f in rivals)
    return (rss_own - rss_step) / max(noise2, 1e-300) > need


def _cut_at_touches(
    kin: list[BodyKinematics], touches: list[_Touch], clock: _Clock, margin: float
) -> list[BodyKinematics]:
    """Name each touch in the warnings; widen the error of a window cut short by one.

    A window that ends at a touch may still hold the step's onset (its instant is known to
    some tens of ms): the velocity's error gains, in quadrature, the slope a step of the
    same size :data:`TOUCH_GAP_S` inside the window would give, ``3 |dv| gap² / L²``.
    """
    out = [dict(pre=k.pre, post=k.post) for k in kin]
    for tch in sorted(touches, key=lambda x: (x.body, x.side, x.step.t)):
        name = _BODY[tch.body]
        after = tch.side == "after"
        st = tch.step
        dt = st.t - clock.contact_end if after else clock.contact_start - st.t
        key = "post" if after else "pre"
        w = out[tch.body][key]
        left = w.t_end - w.t_start
        cut = (w.t_end >= tch.limit - 0.1) if after else (w.t_start <= tch.limit + 0.1)
        msg = (
            f"the {name} was touched about {dt:.2f} s {tch.side} the impact (its velocity "
            f"steps by {st.dv * 1e3:+.3f} ± {st.dv_stderr * 1e3:.3f} mm/s, z = {st.z:+.1f}: a "
            f"touch or a push); its {key}-impact window is cut there"
        )
        if cut:
            gap = min(TOUCH_GAP_S, 0.3 * dt)
            extra = 3.0 * abs(st.dv) * gap * gap / max(left, 1e-3) ** 2
            fit = w.fit
            se = math.hypot(fit.slope_stderr, extra)
            out[tch.body][key] = dataclasses.replace(
                w, fit=dataclasses.replace(fit, slope_stderr=se), limited_by="touch"
            )
            if left < TOUCH_SHORT_S:
                msg += (
                    f", leaving {left:.2f} s of free flight: too short for a good estimate, "
                    f"its velocity at the impact {'end' if after else 'start'} comes from that "
                    f"stretch alone (± {se * 1e3:.3f} mm/s)"
                )
        warn(msg)
    return [
        dataclasses.replace(k, pre=o["pre"], post=o["post"]) for k, o in zip(kin, out, strict=True)
    ]


def _relative_speeds(motion: _Motion) -> _Speeds:
    """Eq. 23's speeds and the restitution from the window slopes, checked for sense."""
    kc, kt = motion.chaser, motion.target
    xc0, xcf = kc.pre.fit.slope, kc.post.fit.slope
    xt0, xtf = kt.pre.fit.slope, kt.post.fit.slope
    for name, v in (("xdot_c_0", xc0), ("xdot_c_f", xcf), ("xdot_t_0", xt0), ("xdot_t_f", xtf)):
        if not math.isfinite(v) or abs(v) > MAX_PLAUSIBLE_SPEED:
            raise AnalysisError(
                f"{name} = {v:.4g} m/s is impossible on an air-bearing testbed; the positions "
                'are probably in mm declared as m (set pose_units = "mm" or convert to m)'
            )
    se_c0, se_cf = kc.pre.fit.slope_stderr, kc.post.fit.slope_stderr
    se_t0, se_tf = kt.pre.fit.slope_stderr, kt.post.fit.slope_stderr
    u0 = xc0 - xt0
    uf = xtf - xcf
    se_u0 = math.hypot(se_c0, se_t0)
    se_uf = math.hypot(se_cf, se_tf)
    if u0 <= 0:
        raise AnalysisError(
            f"the Chaser does not approach the Target before the impact (u_rel_0 = "
            f"{u0 * 1e3:.3f} mm/s); check that the chaser and target topics are not swapped"
        )
    if u0 < 3 * se_u0:
        warn(
            f"the closing speed {u0 * 1e3:.3f} mm/s is within 3 sigma of zero; "
            "the relative speeds are poorly determined"
        )
    e = uf / u0
    se_e = _restitution_stderr(u0, uf, se_u0, se_uf)
    if uf <= 0:
        warn(
            f"the bodies do not separate after the impact (u_rel_f = {uf * 1e3:.3f} mm/s); "
            "t_ex and t_tot are infinite"
        )
    return _Speeds(
        xc0, xcf, xt0, xtf, se_c0, se_cf, se_t0, se_tf, u0, uf, se_u0, se_uf, e, se_e
    )  # fmt: skip


def _restitution_stderr(u0: float, uf: float, se_u0: float, se_uf: float) -> float:
    """Standard error of ``uf / u0`` from the relative speeds' (linearised), 1."""
    if abs(uf) < 1e-12:
        return se_uf / u0
    return abs(uf / u0) * math.hypot(se_uf / abs(uf), se_u0 / u0)


def _check_windows(motion: _Motion, clock: _Clock) -> None:
    """Warn about short windows; a window overlapping the contact is an internal error."""
    kin_c, kin_t = motion.chaser, motion.target
    for name, k in (("Chaser", kin_c), ("Target", kin_t)):
        for side, w in (("before", k.pre), ("after", k.post)):
            if w.t_end - w.t_start < 0.5:
                warn(
                    f"the {name} moves in a straight line for only "
                    f"{w.t_end - w.t_start:.2f} s {side} the impact; its velocity is imprecise"
                )
    if kin_c.pre.t_end >= clock.contact_start or kin_t.pre.t_end >= clock.contact_start:
        raise AnalysisError("a pre-impact fit window overlaps the contact (internal check)")
    if kin_c.post.t_start <= clock.contact_end or kin_t.post.t_start <= clock.contact_end:
        raise AnalysisError("a post-impact fit window overlaps the contact (internal check)")


def _momentum(
    p: Params, sp: _Speeds, motion: _Motion, clock: _Clock
) -> tuple[Momentum | None, _Speeds]:
    """Momentum balance ``m_c dv_c + m_t dv_t``: swapped topics, wrong masses, a hidden touch.

    The balance (:func:`~dockfit.analysis.momentum.momentum_balance`) allows for the table's
    impulse and a fitted drag's during the contact; when it fails, the velocities' standard
    errors (and the relative speeds', the restitution's) are widened to cover it.
    """
    if p.m_c is None or p.m_t is None:
        return None, sp
    dvc, dvt = sp.xdot_c_f - sp.xdot_c_0, sp.xdot_t_f - sp.xdot_t_0
    m_c, m_t = float(p.m_c), float(p.m_t)
    imbalance = (m_c * dvc + m_t * dvt) / max(m_c * abs(dvc), 1e-12)
    if dvc < 0 < dvt and abs(math.log(m_c / m_t)) > 0.05:
        r = math.log(abs(dvt / dvc))
        if abs(r - math.log(m_t / m_c)) < abs(r - math.log(m_c / m_t)):
            warn(
                f"the velocity changes (Target/Chaser = {abs(dvt / dvc):.3f}) match "
                f"m_t/m_c = {m_t / m_c:.3f}, not m_c/m_t: are the chaser and target "
                "topics (or masses) swapped?"
            )
            # the balance's figures, not its widening: the warning names the likely cause
            bal = _balance(m_c, m_t, sp, motion, clock)
            return Momentum(dvc, dvt, imbalance, bal.z, bal.consistent), sp
    bal = _balance(m_c, m_t, sp, motion, clock)
    if bal.consistent:
        return Momentum(dvc, dvt, imbalance, bal.z, True), sp
    bal = bal.attributed(_hidden_step_evidence(bal, motion, clock))
    keys = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f")
    widened = tuple(k for k, e in zip(keys, bal.extra_stderr, strict=True) if e > 0)
    if len(widened) == len(keys):
        which = (
            "every velocity's standard error is widened to cover it (the windows cannot tell which)"
        )
    else:
        offs = ", ".join(
            f"{k} by {-d * 1e3:+.3f} mm/s"
            for k, d, e in zip(keys, bal.shifts, bal.extra_stderr, strict=True)
            if e > 0
        )
        one = len(widened) == 1
        which = (
            f"the standard error{'' if one else 's'} of {', '.join(widened)} "
            f"{'is' if one else 'are'} widened to cover it (off {offs} if alone: "
            f"{'its window allows' if one else 'their windows allow'} a hidden step of that "
            "size next to the impact; the other windows exclude one)"
        )
    warn(
        f"momentum is not conserved: m_c dv_c + m_t dv_t is {bal.relative * 100:+.1f} % of "
        f"m_c |dv_c| ({bal.z:+.0f} sigma, the table's impulse during the contact allowed for): "
        "a body was probably touched or pushed close to the impact, where its fit window "
        f"cannot show it, or a mass is off by that much (check m_c, m_t); {which}"
    )
    return Momentum(dvc, dvt, imbalance, bal.z, False, widened), _widened(sp, bal.extra_stderr)


def _balance(
    m_c: float, m_t: float, sp: _Speeds, motion: _Motion, clock: _Clock
) -> MomentumBalance:
    """:func:`momentum_balance` of the measured speeds, with the model's external impulses."""
    windows = [w for _, w, _ in _four_windows((motion.chaser, motion.target), clock)]
    fits = [w.fit for w in windows]
    acc, acc_se = motion.table_along
    tau = max(clock.contact_end - clock.contact_start, 0.0)
    touched = any(w.limited_by == "touch" for w in windows)
    # a fitted drag's impulse during the contact (-m k v tau) is allowed for as an
    # uncertainty: whether a drag seen after the impact also acts through it is not known
    ext_var = 0.0
    for m, f0, ff in ((m_c, fits[0], fits[1]), (m_t, fits[2], fits[3])):
        if ff.drag_per_s:
            v = 0.5 * (f0.slope + ff.slope)
            ext_var += (m * (abs(ff.drag_per_s) + ff.drag_stderr) * v * tau) ** 2
    return momentum_balance(
        m_c,
        m_t,
        (sp.xdot_c_0, sp.xdot_c_f, sp.xdot_t_0, sp.xdot_t_f),
        (sp.se_xdot_c_0, sp.se_xdot_c_f, sp.se_xdot_t_0, sp.se_xdot_t_f),
        contact_s=tau,
        accel=acc,
        accel_stderr=acc_se,
        accel_cov=tuple(f.accel_cov if acc_se > 0 else 0.0 for f in fits),  # type: ignore[arg-type]
        external_stderr=math.sqrt(ext_var),
        z_limit=MOMENTUM_Z_TOUCHED if touched else MOMENTUM_Z,
    )


def _hidden_step_evidence(
    bal: MomentumBalance, motion: _Motion, clock: _Clock
) -> tuple[float, float, float, float]:
    """Each window's posterior weight for a hidden step that would make the balance hold.

    Its Bayes factor (a step anywhere in the window, alike a priori) times the window's
    length: a touch is as likely in any second, so a long window's prior odds are larger.
    The table's parabola (when the velocities come from it) is taken off the positions; a
    window fitted with a drag of its own cannot say (its factor is 1).
    """
    acc, _ = motion.table_along
    out: list[float] = []
    for (k, w, anchor), shift in zip(
        _four_windows((motion.chaser, motion.target), clock), bal.shifts, strict=True
    ):
        length = max(w.t_end - w.t_start, 0.0)
        if w.fit.drag_per_s:
            out.append(length)
            continue
        m = _window_samples(k, w)
        t = k.s_t[m]
        s = k.s_m[m] - 0.5 * acc * (t - anchor) ** 2
        out.append(step_evidence(t, s, anchor, shift) * length)
    return out[0], out[1], out[2], out[3]


def _widened(sp: _Speeds, extra: tuple[float, float, float, float]) -> _Speeds:
    """The speeds with the balance's extra standard errors.

    Each relative speed is off by whichever of its two velocities is (the larger share).
    """
    se = [
        math.hypot(s, e)
        for s, e in zip(
            (sp.se_xdot_c_0, sp.se_xdot_c_f, sp.se_xdot_t_0, sp.se_xdot_t_f), extra, strict=True
        )
    ]
    se_u0 = math.hypot(sp.se_u_rel_0, max(extra[0], extra[2]))
    se_uf = math.hypot(sp.se_u_rel_f, max(extra[1], extra[3]))
    se_e = _restitution_stderr(sp.u_rel_0, sp.u_rel_f, se_u0, se_uf)
    return dataclasses.replace(
        sp,
        se_xdot_c_0=se[0],
        se_xdot_c_f=se[1],
        se_xdot_t_0=se[2],
        se_xdot_t_f=se[3],
        se_u_rel_0=se_u0,
        se_u_rel_f=se_uf,
        se_restitution=se_e,
    )


def _zeta_from_restitution(e: float) -> float:
    """Invert the force-zero Kelvin–Voigt restitution (:func:`theory.kelvin_voigt_restitution`)."""
    from dockfit.theory import kelvin_voigt_restitution

    lo, hi = 0.0, 0.999
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(kelvin_voigt_restitution(mid)) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _refined_impact(
    imp: ImpactResult, wr: WrenchSeries, restitution: float, margin_s: float
) -> ImpactResult:
    """The linear-spring pulse fit again, with a prior on the damping from the restitution.

    Kept only when it moves the contact by less than half the window margin.
    """
    if imp.model is None or imp.model.kind != "linear" or not 0.0 < restitution < 1.0:
        return imp
    zeta_e = _zeta_from_restitution(restitution)
    prior = (zeta_e, ZETA_PRIOR_REL * zeta_e + ZETA_PRIOR_ABS)
    imp2 = detect_impact(wr.t_ns, wr.force_n, zeta_prior=prior)
    if imp2.model is None or imp2.model.kind != "linear":
        return imp
    moved = max(abs(imp2.start_ns - imp.start_ns), abs(imp2.end_ns - imp.end_ns))
    if moved * 1e-9 < 0.5 * margin_s:
        return imp2
    warn(
        "the force-pulse fit with the damping from the restitution moved the "
        f"contact by {moved / 1e6:.1f} ms; the unconstrained fit is kept"
    )
    return imp


def _docking_times(p: Params, sp: _Speeds, t_imp: float, se_t_imp: float) -> _DockingTimes:
    """Eqs. 3, 24, 1 from the measured speeds and ``d_dc``; eq. 2 with ``t_d``."""
    if p.d_dc is None:
        return _DockingTimes()
    d = float(p.d_dc)
    u0, uf = sp.u_rel_0, sp.u_rel_f
    t_en = d / u0
    se_t_en = d * sp.se_u_rel_0 / (u0 * u0)
    se_t_ex = se_t_tot = None
    if uf > 0:
        t_ex = d / uf
        se_t_ex = d * sp.se_u_rel_f / (uf * uf)
        t_tot = t_en + t_imp + t_ex
        se_t_tot = math.sqrt(se_t_en**2 + se_t_imp**2 + se_t_ex**2)
    else:
        t_ex = math.inf
        t_tot = math.inf
    docked = None
    if p.t_d is not None:
        docked = bool(t_tot >= float(p.t_d))
        if se_t_tot is not None and abs(t_tot - float(p.t_d)) < 2.0 * se_t_tot:
            warn(
                f"t_tot = {t_tot:.3f} ± {se_t_tot:.3f} s is within 2 sigma of t_d = "
                f"{float(p.t_d):.3f} s: the eq. 2 verdict is uncertain"
            )
    return _DockingTimes(t_en, t_ex, t_tot, se_t_en, se_t_ex, se_t_tot, docked)


def _measurements(
    p: Params, sp: _Speeds, imp: ImpactResult, times: _DockingTimes, clock_se_ns: float
) -> tuple[Measurements, StandardErrors]:
    """The spec's values and their standard errors.

    On the pose clock a CSV run's estimated F/T clock offset adds its own uncertainty to
    the contact stamps.
    """
    values = Measurements(
        xdot_c_0=sp.xdot_c_0,
        xdot_c_f=sp.xdot_c_f,
        xdot_t_0=sp.xdot_t_0,
        xdot_t_f=sp.xdot_t_f,
        u_rel_0=sp.u_rel_0,
        u_rel_f=sp.u_rel_f,
        restitution=sp.restitution,
        t_imp=imp.t_imp,
        t_imp_threshold=imp.t_imp_threshold,
        impact_start_ns=imp.start_ns,
        impact_end_ns=imp.end_ns,
        t_en=times.t_en,
        t_ex=times.t_ex,
        t_tot=times.t_tot,
        t_d=p.t_d,
        docked=times.docked,
    )
    stderr = StandardErrors(
        xdot_c_0=sp.se_xdot_c_0,
        xdot_c_f=sp.se_xdot_c_f,
        xdot_t_0=sp.se_xdot_t_0,
        xdot_t_f=sp.se_xdot_t_f,
        u_rel_0=sp.se_u_rel_0,
        u_rel_f=sp.se_u_rel_f,
        restitution=sp.se_restitution,
        t_imp=imp.t_imp_stderr,
        t_imp_threshold=imp.t_imp_threshold_stderr,
        impact_start_ns=math.hypot(imp.start_stderr_s * 1e9, clock_se_ns),
        impact_end_ns=math.hypot(imp.end_stderr_s * 1e9, clock_se_ns),
        t_en=times.se_t_en,
        t_ex=times.se_t_ex,
        t_tot=times.se_t_tot,
    )
    return values, stderr


def _opt(v: object) -> float | None:
    return None if v is None else float(v)  # type: ignore[arg-type]


def _theory(params: Params, u_rel_0: float) -> TheoryPrediction:
    """The paper's prediction from the parameters and the measured closing speed."""
    from dockfit import theory

    missing = [k for k in ("m_c", "m_t") if getattr(params, k) is None]
    if params.k_c is None and params.k_cp is None:
        missing.append("k_c or k_cp")
    if params.b_c is None and params.m_pt is None:
        missing.append("m_pt or b_c")
    if missing:
        return TheoryPrediction(missing=tuple(missing))
    b_i_frac = params.b_i_frac
    if params.b_i is None and b_i_frac is None:
        b_i_frac = DEFAULT_B_I_FRAC
    try:
        pred = theory.predict(
            m_c=float(params.m_c),  # type: ignore[arg-type]
            m_t=float(params.m_t),  # type: ignore[arg-type]
            m_pt=float(params.m_pt) if params.m_pt is not None else 0.0,
            u_rel_0=u_rel_0,
            k_c=params.k_c,
            k_cp=params.k_cp,
            p=params.eq13_pretension,
            b_c=params.b_c,
            k_i=params.k_i if params.k_i is not None else DEFAULT_K_I,
            b_i=params.b_i,
            b_i_frac=b_i_frac,
            d_dc=params.d_dc,
            t_d=params.t_d,
        )
    except ParameterError as exc:
        warn(f"theory not computed: {exc}")
        return TheoryPrediction(missing=(str(exc),))
    d = pred.to_dict()
    docked = d.get("docked")
    return TheoryPrediction(
        t_imp=_opt(d.get("t_imp")),
        u_rel_f=_opt(d.get("u_rel_f")),
        restitution=_opt(d.get("restitution")),
        t_en=_opt(d.get("t_en")),
        t_ex=_opt(d.get("t_ex")),
        t_tot=_opt(d.get("t_tot")),
        docked=None if docked is None else bool(docked),
        k_c=_opt(d.get("k_c")),
        b_c=_opt(d.get("b_c")),
        k_i=_opt(d.get("k_i")),
        b_i=_opt(d.get("b_i")),
        k=_opt(d.get("k")),
        b=_opt(d.get("b")),
        zeta=_opt(d.get("zeta")),
        omega_0=_opt(d.get("omega_0")),
        omega_d=_opt(d.get("omega_d")),
        mu=_opt(d.get("mu")),
        u_rel_0_used=u_rel_0,
    )


def _force_deflection(
    inp: _Inputs,
    motion: _Motion,
    imp: ImpactResult,
    t_ref_ns: int,
    clock_offset_stderr_ns: float | None,
) -> tuple[ForceDeflectionFit | None, str | None]:
    """The force-deflection fit through the contact, or why the run does not allow it."""
    w = inp.wrench
    t_all = np.asarray(w.t_ns, dtype=np.int64)
    idx = np.flatnonzero((t_all >= imp.start_ns) & (t_all <= imp.end_ns))  # the contact only
    F = np.asarray(w.force_n, dtype=float)[idx]
    ok = np.all(np.isfinite(F), axis=1)
    t_ns = t_all[idx][ok]
    try:
        fit = fit_force_deflection(
            _rel_s(t_ns, t_ref_ns),
            imp.projected(F[ok], t_ns),
            motion.chaser,
            motion.target,
            ((imp.start_ns - t_ref_ns) * 1e-9, (imp.end_ns - t_ref_ns) * 1e-9),
            contact_stderr_s=(imp.start_stderr_s, imp.end_stderr_s),
            clock_stderr_s=float(clock_offset_stderr_ns or 0.0) * 1e-9,
            t_ref_ns=t_ref_ns,
        )
    except (DockfitError, np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        reason = exc.message if isinstance(exc, DockfitError) else str(exc)
        warn(f"no force-deflection fit: {reason}")
        return None, reason
    return fit, None


def _recording_start_ns(recording: Recording) -> int:
    """First stamp of any series of the recording, ns."""
    firsts = [
        int(np.min(s.t_ns))
        for s in (recording.chaser, recording.target, recording.wrench)
        if len(s) > 0
    ]
    return min(firsts) if firsts else 0


_DAMAGE_WORDS = ("truncat", "corrupt", "damaged", "lost")


def _with_damage_note(exc: AnalysisError, recording: Recording) -> AnalysisError:
    """The same error, saying that the file is damaged when the loader said so."""
    damage = [w for w in recording.warnings if any(k in w.lower() for k in _DAMAGE_WORDS)]
    if not damage:
        return exc
    return type(exc)(f"{exc.message} (the recording is damaged: {damage[0]})")


def _check_finite(res: RunAnalysis) -> None:
    """The main estimates must be finite numbers."""
    for key in ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "t_imp"):
        v = getattr(res.measured, key)
        se = getattr(res.stderr, key)
        if not math.isfinite(v) or not math.isfinite(se or 0.0):
            raise AnalysisError(
                f"{key} could not be estimated from this recording (not finite); check the "
                "pose and wrench data around the impact"
            )


def analyze(recording: Recording, params: Params | None = None) -> RunAnalysis:
    """Analyse one docking run (pure: no I/O, no plotting).

    Parameters
    ----------
    recording : Recording
        Chaser and Target poses (m, lab frame) and the probe F/T trace (N, sensor frame),
        stamps in ns on one clock.
    params : Params, optional
        Experiment parameters; default ``recording.params``. ``d_dc`` enables ``t_en``,
        ``t_ex``, ``t_tot``; ``t_d`` the verdict; masses and stiffness the theory.

    Returns
    -------
    RunAnalysis
        Measurements with standard errors, theory, the force-deflection fit and the
        warnings (the recording's, then the analysis's own).

    Raises
    ------
    NoImpactError
        When the F/T trace holds no impact.
    AnalysisError
        When the data cannot give the answer (too few samples, implausible units,
        an impact outside the pose recording).
    """
    import warnings as _pywarnings

    with np.errstate(all="ignore"), _pywarnings.catch_warnings():
        _pywarnings.simplefilter("ignore", RuntimeWarning)
        try:
            res = _analyze(recording, params)
        except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
            raise _with_damage_note(
                AnalysisError(
                    f"the fits did not converge on this recording ({exc}); check that it "
                    "holds free motion before and after one impact"
                ),
                recording,
            ) from None
        except AnalysisError as exc:
            raise _with_damage_note(exc, recording) from None
    _check_finite(res)
    return res


def _analyze(recording: Recording, params: Params | None) -> RunAnalysis:
    p = recording.params if params is None else params
    with collect() as messages:
        warn_all(recording.warnings)
        inp = _usable_inputs(recording)
        imp = detect_impact(inp.wrench.t_ns, inp.wrench.force_n)
        warn_all(imp.warnings)
        clock = _pose_clock(inp, imp)
        _check_position_units(inp)
        motion = _fit_motion(inp, clock, imp, recording.clock_offset_stderr_ns)
        speeds = _relative_speeds(motion)
        _check_windows(motion, clock)
        momentum, speeds = _momentum(p, speeds, motion, clock)
        imp = _refined_impact(imp, inp.wrench, speeds.restitution, motion.margin_s)
        times = _docking_times(p, speeds, imp.t_imp, imp.t_imp_stderr)
        clock_se = float(recording.clock_offset_stderr_ns or 0.0)
        measured, stderr = _measurements(p, speeds, imp, times, clock_se)
        theory = _theory(p, speeds.u_rel_0)
        fd, fd_error = _force_deflection(
            inp, motion, imp, clock.t_ref_ns, recording.clock_offset_stderr_ns
        )
    return RunAnalysis(
        measured=measured,
        stderr=stderr,
        theory=theory,
        approach=motion.approach,
        impact=imp,
        chaser=motion.chaser,
        target=motion.target,
        counts=SampleCounts(len(inp.chaser), len(inp.target), len(inp.wrench)),
        momentum=momentum,
        params=p,
        warnings=messages,
        clock_offset_ns=recording.clock_offset_ns,
        clock_offset_stderr_ns=recording.clock_offset_stderr_ns,
        force_deflection=fd,
        force_deflection_error=fd_error,
        recording=recording,
        t_ref_ns=clock.t_ref_ns,
        recording_start_ns=_recording_start_ns(recording),
        table_accel=motion.table_accel,
    )
