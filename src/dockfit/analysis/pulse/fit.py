"""The per-model least-squares fits of the pulse and their starts.

The initial fits: the linear spring from a grid of starts (:func:`_fit_linear`) and the
free-end pedestal, its shape and its edges refined in turn (:func:`_fit_pedestal`). The
spring model from several starts, with a scan over ``P / A`` that proposes a further one
(:func:`_fit_spring`); the friction model from a grid of starts around the spring fits
(:func:`_fit_friction`), fitted where the spring fit's residuals step at the peak
deflection (:func:`_turn_step`). All by Levenberg–Marquardt
(:func:`dockfit._optimize.levenberg_marquardt`) with soft edges one sample interval wide.

Each fit takes the best point that Levenberg–Marquardt finds, whether or not it reports
convergence: the cost is not smooth in the edge times (jumps on a sampled trace, soft edges
piecewise linear), so the iteration often ends in a stall (no step tried lowers the cost,
reported as not converged) or at its iteration limit. The several starts and the scans, not
that flag, guard against a poor basin; the edge times' errors come from their posterior
(:mod:`dockfit.analysis.pulse.timing`), not from the fit's curvature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dockfit._optimize import levenberg_marquardt
from dockfit._robust import mad_sigma
from dockfit.analysis.pulse.models import (
    TURN_EDGE_S,
    _friction_turn,
    _model_friction,
    _model_linear,
    _model_pedestal,
    _model_spring,
    _shape,
    _spring_durations,
    _spring_end,
)
from dockfit.errors import AnalysisError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Points of the scan over ``P / A``.
R_SCAN_POINTS = 1200


def _scan_edge(
    tw: FloatArray,
    yw: FloatArray,
    g: FloatArray,
    keep: BoolArray,
    dt: float,
    current: float,
    half_range: float,
    rising: bool,
) -> float:
    """Exact discrete search of a jump edge for a fixed shape ``g`` (global in its range).

    The cost of an edge between two samples is ``sum(y**2)`` on the outside plus
    ``sum((y - g)**2)`` on the inside (cumulative sums), the edge sample then gets the
    fractional weight that fits it best (the soft-edge model).
    """
    lo = int(np.searchsorted(tw, current - half_range))
    hi = int(np.searchsorted(tw, current + half_range))
    lo = max(lo, 1)
    hi = min(hi, tw.size - 1)
    if hi - lo < 2:
        return current
    y = np.where(keep[lo - 1 : hi + 1], yw[lo - 1 : hi + 1], 0.0)
    gg = np.where(keep[lo - 1 : hi + 1], g[lo - 1 : hi + 1], 0.0)
    out = np.concatenate([[0.0], np.cumsum(y * y)])
    ins = np.concatenate([[0.0], np.cumsum((y - gg) ** 2)])
    m = y.size
    j = np.arange(m)
    # rising: samples < j outside, >= j inside; falling: samples <= j inside, > j outside
    cost = out[j] + (ins[m] - ins[j]) if rising else ins[j + 1] + (out[m] - out[j + 1])
    jb = int(np.argmin(cost))
    gj = float(gg[jb])
    alpha = float(np.clip(y[jb] * gj / (gj * gj), 0.0, 1.0)) if gj != 0 else 1.0
    tj = float(tw[lo - 1 + jb])
    return tj + dt * (0.5 - alpha) if rising else tj + dt * (alpha - 0.5)


def _fit_linear(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    thr: tuple[float, float, float],
) -> FloatArray:
    """The linear-spring pulse ``(t0, omega, sigma, R)``: a start of the spring fit."""
    thr_start, thr_end, peak = thr
    D = thr_end - thr_start
    best: tuple[float, FloatArray] | None = None
    sub = max(1, int(keep.sum()) // 1500)  # the start grid needs no more samples
    tk = tw[keep][::sub]
    yk = yw[keep][::sub]
    for ds in np.linspace(0.0, 0.12, 13):
        t0 = thr_start - ds * D
        for zr in (0.0, 0.05, 0.15):
            om = math.pi / (thr_end + ds * D - t0)
            g = _model_linear(tk, np.array([t0, om, zr * om, 1.0]), dt)
            gg = float(g @ g)
            if gg <= 0:
                continue
            R = float(g @ yk) / gg
            r = yk - R * g
            cost = float(r @ r)
            if best is None or cost < best[0]:
                best = (cost, np.array([t0, om, zr * om, R]))
    if best is None:
        raise AnalysisError("no start for the pulse fit")
    th0 = best[1]
    steps = np.array([0.2 * dt, 1e-4 * th0[1], 1e-3 * th0[1], 1e-4 * max(peak, 1e-6)])

    def resid(th: FloatArray) -> FloatArray:
        return np.asarray((yw - _model_linear(tw, th, dt))[keep])

    th, _, _, _ = levenberg_marquardt(resid, th0, steps=steps, max_iter=40)
    return np.asarray(th, dtype=float)


def _fit_pedestal(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    thr: tuple[float, float, float],
) -> tuple[FloatArray, FloatArray, float]:
    """The free-end pedestal ``(tc, omega, sigma, c1, c2, ts, te)``, its Jacobian and cost.

    The shape (least squares inside the edges) and the edges (exact discrete scans,
    :func:`_scan_edge`) are refined in turn, then all together.
    """
    thr_start, thr_end, peak = thr
    D = thr_end - thr_start
    tc = thr_start
    ts, te = thr_start, thr_end
    # shape start: grid over omega with sigma = 0 and linear c1, c2 inside [ts, te]
    best: tuple[float, float] | None = None
    inside = keep & (tw >= ts) & (tw <= te)
    for wf in np.linspace(0.5, 1.2, 15):
        om = math.pi / D * wf
        A = np.stack([np.cos(om * (tw[inside] - tc)), np.sin(om * (tw[inside] - tc))], axis=1)
        c, *_ = np.linalg.lstsq(A, yw[inside], rcond=None)
        r = yw[inside] - A @ c
        cost = float(r @ r)
        if best is None or cost < best[0]:
            best = (cost, om)
    assert best is not None
    om = best[1]
    A = np.stack([np.cos(om * (tw[inside] - tc)), np.sin(om * (tw[inside] - tc))], axis=1)
    c, *_ = np.linalg.lstsq(A, yw[inside], rcond=None)
    shape = np.array([om, 0.0, float(c[0]), float(c[1])])
    sh_steps = np.array([1e-4 * om, 1e-3 * om, 1e-4 * max(peak, 1e-6), 1e-4 * max(peak, 1e-6)])
    for _ in range(4):
        ts_, te_ = ts, te

        def resid_shape(sh: FloatArray, ts_: float = ts_, te_: float = te_) -> FloatArray:
            th = np.array([tc, *sh, ts_, te_])
            return np.asarray((yw - _model_pedestal(tw, th, dt))[keep])

        shape, _, _, _ = levenberg_marquardt(resid_shape, shape, steps=sh_steps, max_iter=40)
        g = _shape(tw - tc, abs(float(shape[0])), float(shape[1]), float(shape[2]), float(shape[3]))
        hr = max(0.08 * D, 30 * dt)
        mid = 0.5 * (ts + te)
        ts = _scan_edge(tw, yw, g, keep, dt, ts, min(hr, mid - ts - dt), True)
        te = _scan_edge(tw, yw, g, keep, dt, te, min(hr, te - mid - dt), False)
        if abs(ts - ts_) < 0.01 * dt and abs(te - te_) < 0.01 * dt:
            break
    th0 = np.array([*shape, ts, te])
    steps = np.array([*sh_steps, 0.2 * dt, 0.2 * dt])

    def resid(x: FloatArray) -> FloatArray:
        return np.asarray((yw - _model_pedestal(tw, np.array([tc, *x]), dt))[keep])

    x, J, cost, _ = levenberg_marquardt(resid, th0, steps=steps, max_iter=20)
    return np.array([tc, *x]), J, cost


def _spring_from_shape(
    ts: float, tc: float, omega: float, sigma: float, c1: float, c2: float
) -> FloatArray:
    """``(ts, omega, sigma, P, A)`` of the spring model with the given shape at ``ts``."""
    tau = ts - tc
    e = math.exp(-sigma * tau)
    cs, sn = math.cos(omega * tau), math.sin(omega * tau)
    F0 = e * (c1 * cs + c2 * sn)
    dF0 = e * ((-sigma * c1 + omega * c2) * cs + (-sigma * c2 - omega * c1) * sn)
    w0s = omega * omega + sigma * sigma
    A = (dF0 + 2.0 * sigma * F0) / w0s
    return np.array([ts, omega, sigma, F0 - 2.0 * sigma * A, abs(A) + 1e-12])


def _spring_matching_end(th: FloatArray, te: float) -> FloatArray:
    """``th`` with its force at lift-off kept and ``P / A`` moved so that it ends at ``te``."""
    ts, om, sg, P, A = (float(v) for v in th)
    F0 = P + 2.0 * sg * A
    if F0 <= 0 or te <= ts or sg <= 0:
        return th
    # A from 0 (all preload) to F0 / (2 sigma) (no preload): the duration on a grid
    a = F0 / (2.0 * sg) * np.geomspace(1e-4, 1.0, 400)
    D = _spring_durations(om, sg, (F0 - 2.0 * sg * a) / a)
    j = int(np.argmin(np.abs(D - (te - ts))))
    return np.array([ts, om, sg, F0 - 2.0 * sg * float(a[j]), float(a[j])])


def _r_scan(tk: FloatArray, yk: FloatArray, th: FloatArray) -> FloatArray:
    """The best ``(P, A)`` at fixed ``(ts, omega, sigma)``: a scan over ``r = P / A``.

    For a fixed ratio the model is ``A (r G1 + G2)`` up to the end that the ratio implies,
    so ``A`` is linear least squares (cumulative sums, hard edges); the ratio is scanned.
    """
    ts, om, sg, P, A = (float(v) for v in th)
    om = abs(om)
    w0s = om * om + sg * sg
    sel = tk >= ts
    tau = tk[sel] - ts
    yy = yk[sel]
    e = np.exp(-sg * tau)
    cs, sn = np.cos(om * tau), np.sin(om * tau)
    g1 = e * (cs - (sg / om) * sn)
    g2 = e * (2.0 * sg * cs + ((w0s - 2.0 * sg * sg) / om) * sn)

    def cum(v: FloatArray) -> FloatArray:
        return np.concatenate([[0.0], np.cumsum(v)])

    sy1, sy2, s11, s12, s22 = cum(yy * g1), cum(yy * g2), cum(g1 * g1), cum(g1 * g2), cum(g2 * g2)
    r_hat = max(P, 0.0) / max(A, 1e-300)
    r = np.unique(
        np.concatenate(
            [
                np.linspace(0.0, max(4.0 * r_hat, 20.0), R_SCAN_POINTS),
                r_hat * np.linspace(0.8, 1.2, 81),
            ]
        )
    )
    j = np.searchsorted(tau, _spring_durations(om, sg, r))
    syg = r * sy1[j] + sy2[j]
    sgg = r * r * s11[j] + 2.0 * r * s12[j] + s22[j]
    ok = (sgg > 0) & (syg > 0)
    if not ok.any():
        return th
    gain = np.where(ok, syg * syg / np.where(ok, sgg, 1.0), -np.inf)
    k = int(np.argmax(gain))
    a_new = float(syg[k] / sgg[k])
    return np.array([ts, om, sg, float(r[k]) * a_new, a_new])


@dataclass(frozen=True)
class _SpringFit:
    """A spring-model fit: parameters, which are free, cost, and whether ``P`` may be > 0.

    ``preload`` False is the linear spring (``P`` held at 0); True with ``free[3]`` False
    is the preloaded model whose ``P`` ended on its bound 0.
    """

    th: FloatArray
    free: BoolArray
    cost: float
    preload: bool = True


def _fit_spring(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    starts: list[FloatArray],
    peak: float,
    linear_only: bool,
    zeta_prior: tuple[float, float] | None,
    noise: float,
) -> _SpringFit:
    """Fit the spring model from several starts; ``P`` held at 0 when it would go below.

    After each fit a scan over ``P / A`` at its ``(ts, omega, sigma)`` (:func:`_r_scan`)
    proposes a further start: a stop landing and a force zero can end the pulse nearly
    equally well, in different basins of the cost.
    """
    tk, yk = tw[keep], yw[keep]

    def residual(th: FloatArray) -> FloatArray:
        r = yk - _model_spring(tk, th, dt)
        if zeta_prior is None:
            return np.asarray(r)
        return np.concatenate([r, [_zeta_residual(th, zeta_prior, noise)]])

    def solve(th0: FloatArray, fixed_p: bool) -> _SpringFit:
        a_sc = max(abs(float(th0[4])), peak / max(abs(float(th0[1])), 1e-6))
        steps = np.array(
            [0.2 * dt, 1e-4 * abs(th0[1]), 1e-3 * abs(th0[1]), 1e-4 * max(peak, 1e-6), 1e-4 * a_sc]
        )
        free = np.ones(5, dtype=bool)
        if fixed_p:
            free[3] = False

        def res(x: FloatArray) -> FloatArray:
            th = th0.copy()
            th[free] = x
            return residual(th)

        x, _, cost, _ = levenberg_marquardt(res, th0[free], steps=steps[free], max_iter=60)
        th = th0.copy()
        th[free] = x
        th[1], th[4] = abs(th[1]), abs(th[4])
        return _SpringFit(th, free, cost, not linear_only)

    def fit_from(th0: FloatArray) -> _SpringFit:
        th0 = np.asarray(th0, dtype=float).copy()
        if linear_only:
            th0[3] = 0.0
            return solve(th0, True)
        f = solve(th0, False)
        if float(f.th[3]) < 0.0:
            th1 = f.th.copy()
            th1[3] = 0.0
            f = solve(th1, True)
        return f

    best: _SpringFit | None = None
    for th0 in starts:
        if zeta_prior is not None:
            z0 = zeta_prior[0]
            th0 = np.asarray(th0, dtype=float).copy()
            th0[2] = z0 / math.sqrt(max(1.0 - z0 * z0, 1e-6)) * abs(th0[1])
        f = fit_from(th0)
        if best is None or f.cost < best.cost:
            best = f
    assert best is not None
    if not linear_only:
        for _ in range(2):
            g = fit_from(_r_scan(tk, yk, best.th))
            if g.cost >= best.cost * (1.0 - 1e-9):
                break
            best = g
    return best


@dataclass(frozen=True)
class _FrictionFit:
    """A friction-model fit: ``th = (ts, w, sigma, P, A, f, d)``, which are free, and its cost."""

    th: FloatArray
    free: BoolArray
    cost: float


def _turn_step(
    tw: FloatArray, yw: FloatArray, keep: BoolArray, dt: float, fit: _SpringFit, noise: float
) -> float:
    """The step of the spring fit's residuals at its peak deflection, in standard errors.

    A guide's friction drops the force by ``2 f`` there, which a damped spring cannot follow:
    its residuals step from positive to negative across the turn. The mean residual over an
    eighth of the pulse on each side (outside the ramp of the drop) is compared.
    """
    ts, om, sg, P, A = (float(v) for v in fit.th)
    tau1, _ = _friction_turn(om, sg, P, A, 0.0)
    dur = _spring_end(om, sg, P, A)
    tk, yk = tw[keep], yw[keep]
    r = yk - _model_spring(tk, fit.th, dt)
    t1, h, gap = ts + tau1, dur / 8.0, 0.5 * TURN_EDGE_S
    before = (tk > t1 - gap - h) & (tk < t1 - gap)
    after = (tk > t1 + gap) & (tk < t1 + gap + h)
    nb, na = int(before.sum()), int(after.sum())
    if nb < 5 or na < 5:
        return 0.0
    s = max(mad_sigma(r), noise)
    return float((r[before].mean() - r[after].mean()) / (s * math.sqrt(1.0 / nb + 1.0 / na)))


def _friction_starts(
    tk: FloatArray, yk: FloatArray, dt: float, shapes: list[FloatArray]
) -> list[FloatArray]:
    """Starts of the friction fit, from a grid around each spring shape ``(ts, w, sigma, P, A)``.

    The model is homogeneous of degree 1 in ``(P, A, f)`` (the turn and the end do not move
    when all forces scale), so for each grid point the scale is linear least squares: the
    grid is over ``w`` (+-12 %), the lift-off force against the momentum (x0.7-1.4), its share
    of friction and the damper's share of the losses. On at most 1500 samples; the best three
    points overall.
    """
    sub = max(1, tk.size // 1500)
    tt, yy = tk[::sub], yk[::sub]
    D0 = 0.5 * TURN_EDGE_S
    cands: list[tuple[float, FloatArray]] = []
    for th in shapes:
        ts, om, sg, P, A = (float(v) for v in th)
        jump = max(P, 0.0) + 2.0 * max(sg, 0.0) * A
        if not (jump > 0 and A > 0 and om > 0):
            continue
        for wf in np.linspace(0.88, 1.12, 9):
            w = om * wf
            for rf in (0.7, 1.0, 1.4):
                q = rf * jump / (om * A)  # lift-off force / (w A), kept as w moves
                for d_share in (0.0, 0.5):
                    sg0 = d_share * max(sg, 0.0)
                    for f_share in np.linspace(0.1, 1.0, 10):
                        Q = q * w  # for A = 1
                        rest = max(Q - 2.0 * sg0, 1e-9)
                        th0 = np.array(
                            [ts, w, sg0, rest * (1.0 - f_share), 1.0, rest * f_share, D0]
                        )
                        g = _model_friction(tt, th0, dt)
                        gg = float(g @ g)
                        if not gg > 0:
                            continue
                        c = float(g @ yy) / gg
                        if not c > 0:
                            continue
                        r = yy - c * g
                        th0[3:6] *= c
                        cands.append((float(r @ r), th0))
    cands.sort(key=lambda c: c[0])
    return [c[1] for c in cands[:3]]


def _fit_friction(
    tw: FloatArray,
    yw: FloatArray,
    keep: BoolArray,
    dt: float,
    springs: list[_SpringFit],
    peak: float,
    shapes: tuple[FloatArray, ...] = (),
) -> _FrictionFit | None:
    """Fit the friction model from the spring fits; None where no friction is found.

    Starts (:func:`_friction_starts`): each spring fit's shape, and the further ``shapes``
    ``(ts, w, sigma, P, A)`` (the pedestal's), with the force at lift-off split between the
    preload and the friction by a scan. ``P`` and
    ``sigma`` are held at 0 when they would go below; a fit whose friction is not positive,
    or that fits no better than the spring models, is the spring model itself.
    """
    tk, yk = tw[keep], yw[keep]
    om, A = float(springs[0].th[1]), float(springs[0].th[4])
    a_sc = max(abs(A), peak / max(abs(om), 1e-6))
    steps = np.array(
        [0.2 * dt, 1e-4 * abs(om), 1e-3 * abs(om), 1e-4 * max(peak, 1e-6), 1e-4 * a_sc,
         1e-4 * max(peak, 1e-6), 0.05 * TURN_EDGE_S]
    )  # fmt: skip

    def solve(th0: FloatArray, free: BoolArray) -> _FrictionFit:
        def res(x: FloatArray) -> FloatArray:
            th = th0.copy()
            th[free] = x
            return np.asarray(yk - _model_friction(tk, th, dt))

        x, _, cost, _ = levenberg_marquardt(res, th0[free], steps=steps[free], max_iter=60)
        th = th0.copy()
        th[free] = x
        th[1], th[4] = abs(th[1]), abs(th[4])
        return _FrictionFit(th, free, cost)

    def fit_from(th0: FloatArray) -> _FrictionFit:
        free = np.ones(7, dtype=bool)
        fit = solve(th0, free)
        for i in (3, 2, 6):  # P, sigma, the delay: on their bound 0
            if float(fit.th[i]) < 0.0:
                th1 = fit.th.copy()
                th1[i] = 0.0
                free = free.copy()
                free[i] = False
                fit = solve(th1, free)
        return fit

    best: _FrictionFit | None = None
    for th0 in _friction_starts(tk, yk, dt, [sp.th for sp in springs] + list(shapes)):
        f = fit_from(th0)
        if best is None or f.cost < best.cost:
            best = f
    if best is None or not float(best.th[5]) > 0:
        return None
    if not best.cost < min(sp.cost for sp in springs):
        return None
    return best


def _zeta_residual(th: FloatArray, zeta_prior: tuple[float, float], noise: float) -> float:
    """The damping-ratio prior as one residual, in noise units."""
    om, sg = abs(float(th[1])) + 1e-9, float(th[2])
    return noise * (sg / math.hypot(om, sg) - zeta_prior[0]) / zeta_prior[1]
