"""Kinematics of a docking run: approach axis, projected motion and straight-line fits.

The paper (§V, Fig. 5) obtains the Chaser's and Target's velocities before and after the
impact as the slopes of the two straight lines that the position history along the motion
axis consists of. This module does that from the data alone:

- :func:`approach_axis` -- unit vector from the Chaser CoM to the Target CoM at the impact
  (the spec's sign convention), optionally restricted to the plane of motion;
- :func:`fit_line` -- weighted least-squares straight line with iterative sigma clipping and
  a standard error from the residual scatter (inflated for serially correlated residuals);
- :func:`select_window` -- grows a window away from the impact while the motion is still a
  straight line within the noise (no significant curvature, no structured residuals), so the
  controlled approach (thrusters on) and the contact are excluded;
- :func:`body_velocities` -- both of the above for one body, before and after the impact.

Everything is pure numpy (no scipy), so the ``--json`` path stays light. Times are seconds
relative to a reference instant, positions metres, velocities m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dockfit._robust import mad_sigma
from dockfit.errors import AnalysisError

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.io.recording import PoseSeries

__all__ = [
    "BodyKinematics",
    "LineFit",
    "SharedAccelFit",
    "Step",
    "Window",
    "approach_axis",
    "body_velocities",
    "find_step",
    "fit_drag",
    "fit_line",
    "fit_shared_accel",
    "lateral_axis",
    "point_at",
    "select_window",
    "usable_pose_mask",
    "window_structure",
]

FloatArray = NDArray[np.float64]

#: z-value of the curvature / block-residual tests that stop a window from growing.
LINEARITY_Z = 4.0


@dataclass(frozen=True)
class LineFit:
    """A straight line ``s(t) = intercept + slope * (t - t_ref)``.

    Attributes
    ----------
    slope : float
        Velocity, m/s.
    slope_stderr : float
        One-sigma standard error of ``slope``, m/s.
    intercept : float
        Position at ``t_ref``, m.
    intercept_stderr : float
        Standard error of ``intercept``, m.
    t_ref : float
        Reference time of the intercept, s.
    sigma : float
        Robust residual scatter (noise), m.
    n_used : int
        Samples kept after sigma clipping.
    n_total : int
        Samples in the window.
    t_start, t_end : float
        Time span of the window, s.
    rho : float
        Lag-1 autocorrelation of the residuals (used to inflate the standard errors).
    accel : float
        Constant acceleration of the motion model, m/s² (0 for a straight line): the
        model is ``intercept + slope * (t - t_ref) + accel * (t - t_ref)**2 / 2``, so
        ``slope`` is the velocity at ``t_ref``.
    accel_stderr : float
        Its standard error, m/s² (0 for a straight line).
    drag_per_s : float
        Rate ``k`` of a velocity-proportional deceleration of the body's own, 1/s (0: none).
        With it the motion obeys ``dv/dt = accel - k v`` (``accel`` the table's
        acceleration): the model is ``intercept + slope * g + accel * (dt - g) / k`` with
        ``g = (1 - exp(-k dt)) / k`` and ``dt = t - t_ref``, so ``slope`` is still the
        velocity at ``t_ref``.
    drag_stderr : float
        Its standard error, 1/s.
    accel_cov : float
        Covariance of ``slope`` with an acceleration fitted jointly with other windows
        (:func:`fit_shared_accel`), m²/s³; 0 when the acceleration is the window's own or none.
    """

    slope: float
    slope_stderr: float
    intercept: float
    intercept_stderr: float
    t_ref: float
    sigma: float
    n_used: int
    n_total: int
    t_start: float
    t_end: float
    rho: float = 0.0
    accel: float = 0.0
    accel_stderr: float = 0.0
    drag_per_s: float = 0.0
    drag_stderr: float = 0.0
    accel_cov: float = 0.0

    def __call__(self, t: FloatArray | float) -> FloatArray:
        """Evaluate the line (the parabola when ``accel`` is not zero, with the drag).

        Parameters
        ----------
        t : float or ndarray
            Times, s (same reference as the fit).

        Returns
        -------
        ndarray
            Positions, m.
        """
        dt = np.asarray(t, dtype=float) - self.t_ref
        return np.asarray(
            self.intercept
            + self.slope * _drag_path(dt, self.drag_per_s)
            + self.accel * _drag_field_path(dt, self.drag_per_s)
        )

    def velocity(self, t: float) -> float:
        """Velocity of the model at ``t``.

        Parameters
        ----------
        t : float
            Time, s (same reference as the fit).

        Returns
        -------
        float
            ``slope + accel * (t - t_ref)``, m/s (``slope * exp(-k (t - t_ref))`` in place of
            ``slope`` and ``accel * (1 - exp(-k dt)) / k`` in place of ``accel * dt`` with a
            drag ``k``).
        """
        dt = t - self.t_ref
        k = self.drag_per_s
        return float(
            self.slope * math.exp(-k * dt)
            + self.accel * float(_drag_path(np.asarray(dt, dtype=float), k))
        )


def _drag_path(dt: FloatArray, k: float) -> FloatArray:
    """``(1 - exp(-k dt)) / k``: the path per unit initial velocity under a drag ``k`` (1/s)."""
    if k == 0.0:
        return dt
    return np.asarray(-np.expm1(-k * dt) / k)


def _drag_field_path(dt: FloatArray, k: float) -> FloatArray:
    """``(dt - g) / k``, the path per unit acceleration under a drag ``k`` (``dt**2 / 2`` at 0)."""
    dt = np.asarray(dt, dtype=float)
    if abs(k) * float(np.max(np.abs(dt), initial=0.0)) < 1e-4:
        return np.asarray(0.5 * dt * dt - k * dt**3 / 6.0)
    return np.asarray((dt - _drag_path(dt, k)) / k)


def _drag_path_dk(dt: FloatArray, k: float) -> FloatArray:
    """Derivative of :func:`_drag_path` with respect to ``k``."""
    if abs(k) < 1e-9:
        return np.asarray(-0.5 * dt * dt + k * dt**3 / 3.0)
    e = np.exp(-k * dt)
    return np.asarray((k * dt * e + np.expm1(-k * dt)) / (k * k))


def fit_drag(
    t: FloatArray,
    s: FloatArray,
    anchor: float,
    *,
    accel: float = 0.0,
    accel_stderr: float = 0.0,
    k_guess: float = 0.0,
    clip: float = 4.0,
) -> LineFit:
    """A free flight that slows in proportion to its velocity (a drag ``k``, 1/s).

    The motion obeys ``dv/dt = accel - k v`` (``accel`` the table's acceleration, fixed):
    least squares of ``s = p + v0 g + accel (dt - g) / k``, ``g = (1 - exp(-k dt)) / k``,
    ``dt = t - anchor``; ``p`` and ``v0`` linear, ``k`` by a profile
    search. The standard errors come from the linearised model, inflated for serially
    correlated residuals, with the uncertainty of ``accel`` added.

    Parameters
    ----------
    t, s : ndarray
        The window's samples: times (s) and positions (m).
    anchor : float
        The instant of the velocity wanted (the impact's end), s.
    accel, accel_stderr : float, optional
        The table's acceleration and its standard error, m/s².
    k_guess : float, optional
        A first guess of the drag rate, 1/s.
    clip : float, optional
        Residuals beyond ``clip`` robust sigmas are dropped (once).

    Returns
    -------
    LineFit
        ``slope`` the velocity at ``anchor``, ``drag_per_s`` the rate ``k``, ``accel`` the
        table's acceleration.

    Raises
    ------
    AnalysisError
        With fewer than 8 usable samples.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(s, dtype=float)
    keep = np.isfinite(t) & np.isfinite(s)
    if int(keep.sum()) < 8:
        raise AnalysisError("too few samples in a free-flight window for a drag fit")
    dt_all = t - anchor
    # the window's reach from the anchor (after it for a post-impact window, before it for
    # a pre-impact one)
    span = max(float(np.abs(dt_all[keep]).max()), 1e-6)

    def solve(k: float, m: NDArray[np.bool_]) -> tuple[float, FloatArray]:
        y = s[m] - accel * _drag_field_path(dt_all[m], k)
        A = np.stack([np.ones(int(m.sum())), _drag_path(dt_all[m], k)], axis=1)
        c, *_ = np.linalg.lstsq(A, y, rcond=None)
        r = y - A @ c
        return float(r @ r), np.asarray(c, dtype=float)

    def best_k(m: NDArray[np.bool_]) -> float:
        hi = max(5.0 * abs(k_guess), 0.5 / span, 1e-3)
        grid = np.linspace(-0.2 * hi, hi, 41)
        rss = [solve(float(k), m)[0] for k in grid]
        j = int(np.argmin(rss))
        lo_k, hi_k = float(grid[max(j - 1, 0)]), float(grid[min(j + 1, grid.size - 1)])
        g = (math.sqrt(5.0) - 1.0) / 2.0
        a_, b_ = lo_k, hi_k
        for _ in range(40):
            c1, c2 = b_ - g * (b_ - a_), a_ + g * (b_ - a_)
            if solve(c1, m)[0] < solve(c2, m)[0]:
                b_ = c2
            else:
                a_ = c1
        return 0.5 * (a_ + b_)

    k = best_k(keep)
    _, c = solve(k, keep)
    r = s - c[0] - c[1] * _drag_path(dt_all, k) - accel * _drag_field_path(dt_all, k)
    sg = mad_sigma(r[keep])
    if sg > 0:
        new = keep & (np.abs(r) <= clip * sg)
        if int(new.sum()) >= 8 and not np.array_equal(new, keep):
            keep = new
            k = best_k(keep)
            _, c = solve(k, keep)
    dt = dt_all[keep]
    # d/dk of the field's share, numerically (it is smooth in k)
    h = max(1e-6, 1e-4 * abs(k))
    dfield = (_drag_field_path(dt, k + h) - _drag_field_path(dt, k - h)) / (2 * h)
    J = np.stack(
        [np.ones(dt.size), _drag_path(dt, k), c[1] * _drag_path_dk(dt, k) + accel * dfield],
        axis=1,
    )
    r = s[keep] - c[0] - c[1] * _drag_path(dt, k) - accel * _drag_field_path(dt, k)
    nu = max(r.size - 3, 1)
    s2 = float(r @ r) / nu
    rho = 0.0
    if r.size > 10:
        rc = r - r.mean()
        den = float(rc @ rc)
        rho = float((rc[1:] * rc[:-1]).sum() / den) if den > 0 else 0.0
    infl2 = (1 + rho) / (1 - rho) if 0 < rho < 0.99 else (100.0 if rho >= 0.99 else 1.0)
    G = np.linalg.pinv(J.T @ J)
    cov = G * s2 * infl2
    # the table's acceleration is fixed in the fit: its uncertainty moves the parameters by
    # the least-squares response to a change of it
    sens = G @ (J.T @ (-_drag_field_path(dt, k)))
    cov = cov + np.outer(sens, sens) * accel_stderr**2
    return LineFit(
        slope=float(c[1]),
        slope_stderr=math.sqrt(max(float(cov[1, 1]), 0.0)),
        intercept=float(c[0]),
        intercept_stderr=math.sqrt(max(float(cov[0, 0]), 0.0)),
        t_ref=float(anchor),
        sigma=math.sqrt(s2),
        n_used=int(keep.sum()),
        n_total=int(t.size),
        t_start=float(np.nanmin(t)),
        t_end=float(np.nanmax(t)),
        rho=rho,
        accel=float(accel),
        accel_stderr=float(accel_stderr),
        drag_per_s=float(k),
        drag_stderr=math.sqrt(max(float(cov[2, 2]), 0.0)),
    )


@dataclass(frozen=True)
class Window:
    """A fit window chosen from the data.

    Attributes
    ----------
    t_start, t_end : float
        Window bounds, s.
    fit : LineFit
        The straight-line fit over the window.
    limited_by : str
        Why the window stopped growing: ``"data"`` (start/end of the recording),
        ``"curvature"`` (the motion stops being a straight line), ``"max"`` or
        ``"touch"`` (cut short of a velocity step inside it, a touch or a push).
    """

    t_start: float
    t_end: float
    fit: LineFit
    limited_by: str


@dataclass
class BodyKinematics:
    """Velocity of one body along the approach axis before and after the impact.

    Attributes
    ----------
    pre, post : Window
        Pre- and post-impact windows with their line fits.
    s_t : ndarray
        Sample times, s (relative to the analysis reference).
    s_m : ndarray
        Positions projected on the approach axis (minus their mean), m.
    origin_m : float
        The mean that was taken off: ``s_m + origin_m`` is the plain projection of the
        positions on the axis, m (the line fits' intercepts are relative to it).
    """

    pre: Window
    post: Window
    s_t: FloatArray
    s_m: FloatArray
    origin_m: float = 0.0


def usable_pose_mask(s: PoseSeries) -> NDArray[np.bool_]:
    """Samples of a pose series the analysis uses: finite positions, increasing stamps.

    Parameters
    ----------
    s : PoseSeries
        Poses (untracked samples are NaN).

    Returns
    -------
    ndarray of bool
        True for a finite position whose stamp is later than the previous sample's.
    """
    t = np.asarray(s.t_ns, dtype=np.int64)
    ok = np.all(np.isfinite(np.asarray(s.position_m, dtype=float)), axis=1)
    if t.size > 1:
        ok[1:] &= np.diff(t) > 0
    return np.asarray(ok, dtype=bool)


def fit_line(
    t: FloatArray,
    s: FloatArray,
    *,
    weights: FloatArray | None = None,
    clip: float = 4.0,
    max_iter: int = 6,
    t_ref: float | None = None,
) -> LineFit:
    """Straight-line weighted least squares with iterative sigma clipping.

    Parameters
    ----------
    t : ndarray
        Times, s.
    s : ndarray
        Positions, m.
    weights : ndarray, optional
        Relative weights (inverse variances up to a common factor); uniform if omitted.
    clip : float, optional
        Residuals beyond ``clip`` robust sigmas are dropped and the line refitted.
    max_iter : int, optional
        Maximum clipping iterations.
    t_ref : float, optional
        Reference time of the intercept; default the weighted mean time.

    Returns
    -------
    LineFit
        Slope and intercept with standard errors from the residual scatter. When the
        residuals are positively autocorrelated (lag-1 ``rho``), the errors are inflated by
        ``sqrt((1 + rho) / (1 - rho))``.

    Raises
    ------
    AnalysisError
        With fewer than 3 samples or no time spread.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(s, dtype=float)
    n = t.size
    if n < 3:
        raise AnalysisError(f"only {n} samples for a straight-line fit; the recording is too short")
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    keep = np.isfinite(t) & np.isfinite(s) & (w > 0)
    tr = 0.0
    slope = intercept = 0.0
    for _ in range(max_iter):
        ww = w[keep]
        tt = t[keep]
        ss = s[keep]
        if tt.size < 3:
            raise AnalysisError("too few samples left for a straight-line fit after clipping")
        W = ww.sum()
        tr = float((ww * tt).sum() / W) if t_ref is None else float(t_ref)
        dt = tt - tr
        tm = float((ww * dt).sum() / W)
        sm = float((ww * ss).sum() / W)
        sxx = float((ww * (dt - tm) ** 2).sum())
        if sxx <= 0:
            raise AnalysisError("the fit window has no time spread; the recording is too short")
        slope = float((ww * (dt - tm) * (ss - sm)).sum() / sxx)
        intercept = sm - slope * tm
        r_all = s - (intercept + slope * (t - tr))
        sig = mad_sigma(r_all[keep] * np.sqrt(w[keep] / w[keep].mean()))
        if sig <= 0:
            break
        new_keep = keep & (np.abs(r_all) * np.sqrt(w / w[keep].mean()) <= clip * sig)
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    ww = w[keep]
    tt = t[keep]
    dt = tt - tr
    W = ww.sum()
    tm = float((ww * dt).sum() / W)
    sxx = float((ww * (dt - tm) ** 2).sum())
    r = s[keep] - (intercept + slope * dt)
    nu = max(int(keep.sum()) - 2, 1)
    s2 = float((ww * r * r).sum() / nu)  # residual variance per unit weight
    rho = 0.0
    if r.size > 10:
        rc = r - r.mean()
        den = float((rc * rc).sum())
        if den > 0:
            rho = float((rc[1:] * rc[:-1]).sum() / den)
    infl = math.sqrt((1 + rho) / (1 - rho)) if 0 < rho < 0.99 else (10.0 if rho >= 0.99 else 1.0)
    se_slope = math.sqrt(s2 / sxx) * infl
    se_int = math.sqrt(s2 * (1.0 / W + tm * tm / sxx)) * infl
    return LineFit(
        slope=slope,
        slope_stderr=se_slope,
        intercept=intercept,
        intercept_stderr=se_int,
        t_ref=tr,
        sigma=math.sqrt(s2 / (W / ww.size)),
        n_used=int(keep.sum()),
        n_total=n,
        t_start=float(t.min()),
        t_end=float(t.max()),
        rho=rho,
    )


def _is_straight(t: FloatArray, s: FloatArray, noise: float, n_blocks: int = 8) -> bool:
    """Return True when ``s(t)`` is a straight line within ``noise`` (m, per sample).

    Two tests: the t-statistic of a quadratic term (curvature), and the chi-square of the
    block means of the straight-line residuals (structured deviations such as thruster
    pulses). Normal equations on centred, scaled times (fast and well conditioned).
    """
    n = t.size
    if n < 12:
        return True
    tm = float(t.mean())
    span = max(float(t.max() - t.min()), 1e-12)
    x = (t - tm) / span
    x2 = x * x
    q = x2 - float(x2.mean())
    sm = float(s.mean())
    y = s - sm
    # line: y = a x (x centred); quadratic adds c q (q centred)
    sxx = float(x @ x)
    sxq = float(x @ q)
    sqq = float(q @ q)
    sxy = float(x @ y)
    sqy = float(q @ y)
    det = sxx * sqq - sxq * sxq
    if sxx <= 0 or det <= 1e-30 * max(sxx * sqq, 1e-300):
        return True
    c = (sxx * sqy - sxq * sxy) / det
    var_c = noise * noise * sxx / det
    if abs(c) / math.sqrt(max(var_c, 1e-300)) > LINEARITY_Z:
        return False
    r = y - (sxy / sxx) * x
    nb = min(n_blocks, n // 6)
    if nb < 3:
        return True
    edges = np.linspace(0, n, nb + 1).astype(np.int64)
    sums = np.add.reduceat(r, edges[:-1])
    counts = np.diff(edges).astype(float)
    z2 = float((((sums / counts) / (noise / np.sqrt(counts))) ** 2).sum())
    dof = nb - 2
    return z2 <= dof + LINEARITY_Z * math.sqrt(2.0 * dof) + 4.0


def _is_parabola(t: FloatArray, s: FloatArray, noise: float, n_blocks: int = 8) -> bool:
    """Return True when ``s(t)`` is a parabola (any constant acceleration) within ``noise``.

    The counterpart of :func:`_is_straight` one degree up: the t-statistic of a cubic term
    and the block means of the parabola's residuals.
    """
    n = t.size
    if n < 12:
        return True
    span = max(float(t.max() - t.min()), 1e-12)
    x = (t - float(t.mean())) / span
    A = np.stack([np.ones(n), x, x * x, x * x * x], axis=1)
    G = A.T @ A
    try:
        Gi = np.linalg.inv(G)
    except np.linalg.LinAlgError:
        return True
    coef = Gi @ (A.T @ s)
    if abs(coef[3]) / (noise * math.sqrt(max(float(Gi[3, 3]), 1e-300))) > LINEARITY_Z:
        return False
    c2 = np.linalg.solve(G[:3, :3], A[:, :3].T @ s)
    r = s - A[:, :3] @ c2
    nb = min(n_blocks, n // 6)
    if nb < 4:
        return True
    edges = np.linspace(0, n, nb + 1).astype(np.int64)
    sums = np.add.reduceat(r, edges[:-1])
    counts = np.diff(edges).astype(float)
    z2 = float((((sums / counts) / (noise / np.sqrt(counts))) ** 2).sum())
    dof = nb - 3
    return z2 <= dof + LINEARITY_Z * math.sqrt(2.0 * dof) + 4.0


def _noise_from_differences(s: FloatArray) -> float:
    """Per-sample white noise from second differences (robust, insensitive to a slope)."""
    if s.size < 5:
        return 0.0
    d2 = s[2:] - 2 * s[1:-1] + s[:-2]
    return mad_sigma(d2) / math.sqrt(6.0)


def select_window(
    t: FloatArray,
    s: FloatArray,
    *,
    anchor: float,
    direction: int,
    min_len_s: float = 0.3,
    max_len_s: float = 30.0,
    growth: float = 1.25,
    noise_m: float | None = None,
    parabola: bool = False,
) -> Window:
    """Grow a straight-line window away from ``anchor`` while the motion stays a line.

    Parameters
    ----------
    t : ndarray
        Sample times, s (sorted).
    s : ndarray
        Positions along the axis, m.
    anchor : float
        The window's fixed end, s (a margin before the impact start for ``direction=-1``,
        a margin after the impact end for ``direction=+1``).
    direction : {-1, +1}
        Grow backwards (pre-impact) or forwards (post-impact).
    min_len_s : float, optional
        Initial window length, s.
    max_len_s : float, optional
        Longest window considered, s.
    growth : float, optional
        Length ratio between successive candidate windows.
    noise_m : float, optional
        Per-sample position noise, m; estimated from second differences if omitted.
    parabola : bool, optional
        Grow while the motion is a parabola of any constant acceleration (a first look
        for a table's tilt, free of the straight-line windows' bias towards no curvature).

    Returns
    -------
    Window
        The longest window (from ``anchor``) over which no curvature or structured residual
        is significant, with its line fit.

    Raises
    ------
    AnalysisError
        When fewer than 10 samples lie in the initial window.
    """
    if direction < 0:
        side = t <= anchor
        lo_data = float(t[side].min()) if side.any() else anchor
        avail = anchor - lo_data
    else:
        side = t >= anchor
        hi_data = float(t[side].max()) if side.any() else anchor
        avail = hi_data - anchor
    ts = t[side]
    ss = s[side]
    if ts.size < 10:
        where = "before" if direction < 0 else "after"
        raise AnalysisError(
            f"only {ts.size} pose samples {where} the impact; record at least "
            f"{min_len_s:g} s of free motion {where} the contact"
        )
    if noise_m is None or noise_m <= 0:
        noise_m = _noise_from_differences(ss)
    noise = max(noise_m, 1e-9)
    length = min(min_len_s, avail)
    limited_by = "data" if avail <= min_len_s else "max"
    best_len = length
    while True:
        if length >= avail:
            limited_by = "data"
            break
        if length >= max_len_s:
            limited_by = "max"
            break
        nxt = min(length * growth, avail, max_len_s)
        if not _straight_window(ts, ss, anchor, nxt, direction, noise, parabola):
            # a change of motion persists into every longer window; a single failure
            # followed by a pass is a false alarm of the test
            nxt2 = min(nxt * growth, avail, max_len_s)
            if nxt2 <= nxt or not _straight_window(
                ts, ss, anchor, nxt2, direction, noise, parabola
            ):
                limited_by = "curvature"
                break
            nxt = nxt2
        length = nxt
        best_len = nxt
    if limited_by == "curvature":
        # back off one step: the last accepted window may hold the onset of the change
        best_len = max(min(min_len_s, avail), best_len / growth)
    m = (ts >= anchor - best_len) if direction < 0 else (ts <= anchor + best_len)
    fit = fit_line(ts[m], ss[m])
    if direction < 0:
        return Window(anchor - best_len, anchor, fit, limited_by)
    return Window(anchor, anchor + best_len, fit, limited_by)


def _straight_window(
    ts: FloatArray,
    ss: FloatArray,
    anchor: float,
    length: float,
    direction: int,
    noise: float,
    parabola: bool = False,
) -> bool:
    m = (ts >= anchor - length) if direction < 0 else (ts <= anchor + length)
    if parabola:
        return _is_parabola(ts[m], ss[m], noise)
    return _is_straight(ts[m], ss[m], noise)


def point_at(t: FloatArray, pos: FloatArray, t0: float, span_s: float = 0.3) -> FloatArray:
    """Position of a body at ``t0`` from a local 3-D line fit of the samples before ``t0``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    pos : ndarray, shape (n, 3)
        Positions, m.
    t0 : float
        Instant, s.
    span_s : float, optional
        Length of the local fit window, s.

    Returns
    -------
    ndarray, shape (3,)
        Position at ``t0``, m.
    """
    m = (t <= t0) & (t >= t0 - span_s)
    if m.sum() < 5:
        return np.array([np.interp(t0, t, pos[:, k]) for k in range(3)])
    tt = t[m] - t0
    A = np.stack([np.ones(tt.size), tt], axis=1)
    coef, *_ = np.linalg.lstsq(A, pos[m], rcond=None)
    return np.asarray(coef[0], dtype=float)


def approach_axis(
    chaser_t: FloatArray,
    chaser_pos: FloatArray,
    target_t: FloatArray,
    target_pos: FloatArray,
    t_imp: float,
    *,
    margin_s: float = 0.05,
    chaser_quat: FloatArray | None = None,
    target_quat: FloatArray | None = None,
) -> tuple[FloatArray, dict[str, Any]]:
    """Unit vector from the Chaser CoM to the Target CoM at the impact.

    Positions are taken just before the impact (local line fits ending ``margin_s`` before
    ``t_imp``, extrapolated to ``t_imp``). When the plane of motion is well determined from
    the data (the motion spreads in two directions far above the noise), the vertical
    offset between the two CoMs (out of that plane) is removed, so the axis lies in the
    plane of the table whatever the rotation of the lab frame; otherwise the 3-D
    separation is used.

    Parameters
    ----------
    chaser_t, target_t : ndarray
        Sample times, s.
    chaser_pos, target_pos : ndarray, shape (n, 3)
        Positions, m, lab frame.
    t_imp : float
        Impact start, s.
    margin_s : float, optional
        Gap before the impact, s.
    chaser_quat, target_quat : ndarray, shape (n, 4), optional
        Orientations ``(w, x, y, z)``. Planar (air-bearing) bodies rotate about the table
        normal only, so the axis of their orientation changes gives the vertical in any
        lab frame; the CoMs' height difference is then removed from the axis.

    Returns
    -------
    axis : ndarray, shape (3,)
        Unit vector, lab frame.
    info : dict
        ``separation_m`` (distance), ``plane_normal`` (or None).

    Raises
    ------
    AnalysisError
        When both CoMs coincide.
    """
    pc = point_at(chaser_t, chaser_pos, t_imp - margin_s)
    pt = point_at(target_t, target_pos, t_imp - margin_s)
    d = pt - pc
    normal = _rotation_normal([q for q in (chaser_quat, target_quat) if q is not None])
    source = "orientation" if normal is not None else None
    if normal is None:
        normal = _plane_normal(chaser_pos, target_pos)
        source = "motion" if normal is not None else None
    if normal is not None:
        d = d - float(d @ normal) * normal
    dist = float(np.linalg.norm(d))
    if not math.isfinite(dist) or dist <= 1e-6:
        raise AnalysisError(
            "the Chaser and Target positions coincide at the impact; check the pose topics "
            "(--chaser-topic/--target-topic)"
        )
    return d / dist, {
        "separation_m": float(np.linalg.norm(pt - pc)),
        "plane_normal": None if normal is None else normal.tolist(),
        "plane_normal_from": source,
    }


def _rotation_normal(
    quats: list[FloatArray], min_angle: float = 0.005, min_snr: float = 400.0
) -> FloatArray | None:
    """Common rotation axis of the bodies' orientation changes (the table normal), or None
    when the orientations do not determine it well.

    Each body's relative rotations ``q_k q_0*`` have vector parts ``sin(angle/2) * axis``:
    for a body turning about one axis they lie on a line along it. The axis is the
    principal direction of their spread (about their mean: the reference orientation's
    own noise only shifts them). Orientation noise spreads them in every direction; its
    variance is estimated from successive samples (whose true rotation is small), and a
    body is used only when the spread along its axis is ``min_snr`` times that variance
    (then the axis is within about ``1 / sqrt(min_snr)`` rad, 3 degrees, even before the
    averaging over samples; with rigid fits of small marker clusters the noise can
    otherwise tilt it by several degrees). The bodies used are combined weighted by that
    ratio. None when no body turns enough: the caller then takes the normal of the plane
    of motion.
    """
    total = np.zeros((3, 3))
    used = 0
    for q in quats:
        q = np.asarray(q, dtype=float)
        q = q[:: max(1, q.shape[0] // 5000)]  # a few thousand orientations are plenty
        ok = np.all(np.isfinite(q), axis=1)
        q = q[ok]
        if q.shape[0] < 20:
            continue
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        q0 = q[0]
        # relative rotation q * conj(q0): vector part = sin(angle/2) * axis
        w0, v0 = q0[0], q0[1:]
        w, v = q[:, 0], q[:, 1:]
        rv = -w[:, None] * v0 + w0 * v - np.cross(v, v0)
        rw = w * w0 + v @ v0
        rv = rv * np.sign(np.where(rw == 0, 1.0, rw))[:, None]
        mag = np.linalg.norm(rv, axis=1)
        if float(mag.max()) < math.sin(0.5 * min_angle):
            continue
        c = rv - rv.mean(axis=0)
        evals, evecs = np.linalg.eigh(c.T @ c / c.shape[0])
        spread = float(evals[2])
        # noise variance per component from successive differences: E|d|^2 = 6 s^2;
        # the median of a chi-square with 3 degrees of freedom is 0.789 of its mean
        d2 = np.sum(np.diff(rv, axis=0) ** 2, axis=1)
        noise = float(np.median(d2)) / (6.0 * 0.789)
        if spread <= 0 or spread < min_snr * noise:
            continue
        axis = evecs[:, 2]
        total += (spread / max(noise, 1e-6 * spread)) * np.outer(axis, axis)
        used += 1
    if not used:
        return None
    evals, evecs = np.linalg.eigh(total)
    out = np.asarray(evecs[:, 2], dtype=float)
    return out if np.all(np.isfinite(out)) else None


def _plane_normal(a: FloatArray, b: FloatArray) -> FloatArray | None:
    """Normal of the plane of motion, when the data determine it well."""
    parts = [p - p.mean(axis=0) for p in (a, b) if p.shape[0] > 10]
    if not parts:
        return None
    x = np.concatenate(parts, axis=0)
    cov = x.T @ x / x.shape[0]
    evals, evecs = np.linalg.eigh(cov)
    l3, l2 = float(evals[0]), float(evals[1])
    if l2 > 25.0 * max(l3, 1e-18):
        return np.asarray(evecs[:, 0], dtype=float)
    return None


def body_velocities(
    t: FloatArray,
    pos: FloatArray,
    axis: FloatArray,
    *,
    impact_start: float,
    impact_end: float,
    margin_s: float,
    min_len_s: float = 0.3,
    post_limit: float | None = None,
    accel: float = 0.0,
    parabola: bool = False,
    pre_limit: float | None = None,
) -> BodyKinematics:
    """Velocities of one body along ``axis`` before and after the impact.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s (relative to the analysis reference).
    pos : ndarray, shape (n, 3)
        Positions, m.
    axis : ndarray, shape (3,)
        Approach axis (unit vector).
    impact_start, impact_end : float
        Contact interval, s.
    margin_s : float
        Gap kept between each window and the contact, s.
    min_len_s : float, optional
        Minimum window length, s.
    post_limit : float, optional
        The post-impact window ends before this time, s (e.g. a second impact, a touch).
    accel : float, optional
        A uniform acceleration along ``axis`` (a table that is not level), m/s²: the windows
        grow while the motion is this parabola within the noise (0: a straight line). The
        window fits are still straight lines of the detrended positions; the velocities
        at the impact instants come from :func:`fit_shared_accel`.
    parabola : bool, optional
        Grow the windows while the motion is a parabola of any acceleration instead.
    pre_limit : float, optional
        The pre-impact window starts after this time, s (e.g. a touch before the impact).

    Returns
    -------
    BodyKinematics
        The two windows and line fits.
    """
    mean = pos.mean(axis=0)
    s = (pos - mean) @ axis
    noise = _noise_from_differences(s)
    s_sel = s - 0.5 * accel * (t - impact_start) ** 2 if accel != 0.0 else s
    mp = t >= pre_limit if pre_limit is not None else np.ones(t.size, dtype=bool)
    pre = select_window(
        t[mp],
        s_sel[mp],
        anchor=impact_start - margin_s,
        direction=-1,
        min_len_s=min_len_s,
        noise_m=noise,
        parabola=parabola,
    )
    m = t <= post_limit if post_limit is not None else np.ones(t.size, dtype=bool)
    post = select_window(
        t[m],
        s_sel[m],
        anchor=impact_end + margin_s,
        direction=+1,
        min_len_s=min_len_s,
        noise_m=noise,
        parabola=parabola,
    )
    return BodyKinematics(pre=pre, post=post, s_t=t, s_m=s, origin_m=float(mean @ axis))


# --- free flight with a shared uniform acceleration (a table that is not level) ----------

#: False-alarm probability of the tilt test on a level table (chi-square, 2 dof).
TILT_ALPHA = 0.003
#: The chi-square (2 dof: along and across the axis) above which the tilt is significant;
#: the 2-dof survival function is ``exp(-x / 2)``, so no scipy is needed.
TILT_CHI2 = -2.0 * math.log(TILT_ALPHA)
#: |z| of a window's own acceleration (beyond the model's) that rejects the model there.
OWN_ACCEL_Z = 3.5


@dataclass(frozen=True)
class SharedAccelFit:
    """Free-flight segments fitted jointly: own position and velocity, one acceleration.

    Attributes
    ----------
    fits : tuple of LineFit
        One per segment, ``t_ref`` at its anchor (the impact instant), so ``slope`` is the
        velocity there and ``slope_stderr`` includes the acceleration's uncertainty.
    accel : float
        The shared acceleration, m/s² (0 when fitted without it).
    accel_stderr : float
        Its standard error, m/s².
    """

    fits: tuple[LineFit, ...]
    accel: float
    accel_stderr: float

    @property
    def z(self) -> float:
        """``accel / accel_stderr`` (0 without an acceleration)."""
        return self.accel / self.accel_stderr if self.accel_stderr > 0 else 0.0


def _lag1(r: FloatArray) -> float:
    if r.size <= 10:
        return 0.0
    rc = r - r.mean()
    den = float((rc * rc).sum())
    return float((rc[1:] * rc[:-1]).sum() / den) if den > 0 else 0.0


def _inflation2(rho: float) -> float:
    if rho >= 0.99:
        return 100.0
    return (1 + rho) / (1 - rho) if rho > 0 else 1.0


def fit_shared_accel(
    segments: list[tuple[FloatArray, FloatArray, float]],
    *,
    with_accel: bool = True,
    own_accel: bool = False,
    clip: float = 4.0,
    max_iter: int = 6,
) -> SharedAccelFit:
    """Weighted least squares of free-flight segments sharing one constant acceleration.

    Segment ``k`` is ``s = p_k + v_k (t - anchor_k) + a (t - anchor_k)**2 / 2``: each has
    its own position and velocity at its anchor, the acceleration ``a`` is common (a
    uniform field: a tilted table acts alike on both floating bodies before and after the
    impact). Each segment is weighted by its own residual variance, inflated for serial
    correlation; samples beyond ``clip`` robust sigmas are dropped.

    Parameters
    ----------
    segments : list of (t, s, anchor)
        Sample times (s), positions (m) and the instant (s) the velocity is wanted at.
    with_accel : bool, optional
        Fit the acceleration (else straight lines).
    own_accel : bool, optional
        Give each segment an acceleration of its own (only sensible with one segment).
    clip : float, optional
        Clipping threshold, robust sigmas.
    max_iter : int, optional
        Maximum clipping iterations.

    Returns
    -------
    SharedAccelFit
        Per-segment fits at their anchors and the acceleration with its standard error.

    Raises
    ------
    AnalysisError
        When a segment has fewer than 4 usable samples.
    """
    K = len(segments)
    ts = [np.asarray(t, dtype=float) for t, _, _ in segments]
    ss = [np.asarray(s, dtype=float) for _, s, _ in segments]
    anchors = [float(a) for _, _, a in segments]
    for t in ts:
        if t.size < 4:
            raise AnalysisError(f"only {t.size} samples in a free-flight window; too short")
    keeps = [np.isfinite(t) & np.isfinite(s) for t, s in zip(ts, ss, strict=True)]
    sig2 = [max(_noise_from_differences(s[k]) ** 2, 1e-18) for s, k in zip(ss, keeps, strict=True)]
    infl2 = [1.0] * K
    n_acc = 1 if (with_accel and not own_accel) else 0
    n_par = 2 * K + n_acc + (K if own_accel else 0)

    def design(k: int, dt: FloatArray) -> FloatArray:
        A = np.zeros((dt.size, n_par))
        A[:, 2 * k] = 1.0
        A[:, 2 * k + 1] = dt
        if n_acc:
            A[:, 2 * K] = 0.5 * dt * dt
        if own_accel:
            A[:, 2 * K + k] = 0.5 * dt * dt
        return A

    full = [design(k, ts[k] - anchors[k]) for k in range(K)]
    coef = np.zeros(n_par)
    cov = np.eye(n_par)
    for it in range(max_iter + 1):
        rows, rhs = [], []
        for k in range(K):
            w = 1.0 / math.sqrt(sig2[k] * infl2[k])
            rows.append(full[k][keeps[k]] * w)
            rhs.append(ss[k][keeps[k]] * w)
        Aw, yw = np.concatenate(rows), np.concatenate(rhs)
        coef, *_ = np.linalg.lstsq(Aw, yw, rcond=None)
        cov = np.linalg.pinv(Aw.T @ Aw)
        changed = False
        for k in range(K):
            r = ss[k] - full[k] @ coef
            rk = r[keeps[k]]
            nu = max(int(keeps[k].sum()) - 2 - (1 if own_accel else 0), 1)
            sig2[k] = max(float(rk @ rk) / nu, 1e-18)
            infl2[k] = _inflation2(_lag1(rk))
            if it < max_iter:
                sg = mad_sigma(rk)
                new = keeps[k] & ~(np.abs(r) > clip * sg) if sg > 0 else keeps[k]
                if int(new.sum()) >= 4 and not np.array_equal(new, keeps[k]):
                    keeps[k] = new
                    changed = True
        if not changed and it > 0:
            # one more solve with the final variances happened at the top of this pass
            break
    fits = []
    for k in range(K):
        ia, iv = 2 * k, 2 * k + 1
        acc_idx = 2 * K if n_acc else (2 * K + k if own_accel else None)
        acc = float(coef[acc_idx]) if acc_idx is not None else 0.0
        acc_se = math.sqrt(max(float(cov[acc_idx, acc_idx]), 0.0)) if acc_idx is not None else 0.0
        t = ts[k]
        fits.append(
            LineFit(
                slope=float(coef[iv]),
                slope_stderr=math.sqrt(max(float(cov[iv, iv]), 0.0)),
                intercept=float(coef[ia]),
                intercept_stderr=math.sqrt(max(float(cov[ia, ia]), 0.0)),
                t_ref=anchors[k],
                sigma=math.sqrt(sig2[k]),
                n_used=int(keeps[k].sum()),
                n_total=int(t.size),
                t_start=float(np.nanmin(t)),
                t_end=float(np.nanmax(t)),
                rho=_lag1((ss[k] - full[k] @ coef)[keeps[k]]),
                accel=acc,
                accel_stderr=acc_se,
                accel_cov=float(cov[iv, 2 * K]) if n_acc else 0.0,
            )
        )
    if n_acc:
        a, se_a = float(coef[2 * K]), math.sqrt(max(float(cov[2 * K, 2 * K]), 0.0))
    else:
        a, se_a = 0.0, 0.0
    return SharedAccelFit(tuple(fits), a, se_a)


def window_structure(t: FloatArray, s: FloatArray, fit: LineFit) -> tuple[float, float]:
    """What a window's residuals from its model still hold.

    Parameters
    ----------
    t, s : ndarray
        The window's samples: times (s) and positions (m).
    fit : LineFit
        Its model (a line, or a parabola with the shared acceleration).

    Returns
    -------
    z_accel : float
        z-value of an acceleration of the window's own in the residuals (a drag, a touch).
    block_ratio : float
        Chi-square per degree of freedom of the residuals' block means (8 blocks, in units
        of the noise inflated for serial correlation): about 1 for white residuals, large
        for structured ones (a runs-test-like check).
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(s, dtype=float) - fit(t)
    ok = np.isfinite(r)
    t, r = t[ok], r[ok]
    if t.size < 24:
        return 0.0, 1.0
    sg = mad_sigma(r)
    if sg > 0:
        m = np.abs(r) <= 4.0 * sg
        t, r = t[m], r[m]
    noise2 = max(float(r @ r) / max(r.size - 3, 1), 1e-18)
    span = max(float(t.max() - t.min()), 1e-12)
    x = (t - float(t.mean())) / span
    A = np.stack([np.ones(x.size), x, x * x - float((x * x).mean())], axis=1)
    coef, *_ = np.linalg.lstsq(A, r, rcond=None)
    res = r - A @ coef
    infl2 = _inflation2(_lag1(res))
    cov = np.linalg.pinv(A.T @ A) * noise2 * infl2
    z = float(coef[2] / math.sqrt(max(float(cov[2, 2]), 1e-300)))
    nb = min(8, r.size // 6)
    edges = np.linspace(0, r.size, nb + 1).astype(np.int64)
    sums = np.add.reduceat(r, edges[:-1])
    counts = np.diff(edges).astype(float)
    z2 = float(((sums / counts) ** 2 / (noise2 * infl2 / counts)).sum())
    return z, z2 / max(nb - 2, 1)


def lateral_axis(axis: FloatArray, normal: FloatArray | None) -> FloatArray:
    """Unit vector across ``axis`` in the plane of motion (a horizontal guess without it).

    Parameters
    ----------
    axis : ndarray, shape (3,)
        Approach axis, unit vector.
    normal : ndarray, shape (3,), optional
        Normal of the plane of motion.

    Returns
    -------
    ndarray, shape (3,)
        Unit vector, ``normal x axis`` with the normal taken upwards (positive lab z), so
        that (axis, lateral, normal) is right-handed.
    """
    axis = np.asarray(axis, dtype=float)
    if normal is not None:
        n = np.asarray(normal, dtype=float)
        if n[2] < 0:  # the normal's sign is arbitrary: take it upwards in the lab
            n = -n
        lat = np.cross(n, axis)
    else:
        lat = np.cross(np.array([0.0, 0.0, 1.0]), axis)
        if np.linalg.norm(lat) < 1e-6:
            lat = np.cross(np.array([0.0, 1.0, 0.0]), axis)
    return np.asarray(lat / np.linalg.norm(lat), dtype=float)


# --- a velocity step (a touch, a push) in a free flight ----------------------------------

#: |z| of a velocity step beyond a smooth motion (:func:`find_step`) above which a body was
#: touched. On white noise (windows of 0.5-6 s at 480 and 960 Hz, lines and parabolas) no
#: scan of 4000 came above 4.3; the analysis scans 8-16 windows a run, and on 400 level and
#: tilted twin runs named no touch (``reports/coverage/tilt_coverage.json``).
STEP_Z = 4.6


@dataclass(frozen=True)
class Step:
    """A velocity step in a free flight: the motion's slope changes at one instant.

    Attributes
    ----------
    t : float
        The instant of the step, s.
    dv : float
        The velocity change, m/s (after minus before).
    dv_stderr : float
        Its standard error, m/s.
    z : float
        ``dv / dv_stderr``.
    """

    t: float
    dv: float
    dv_stderr: float
    z: float


def find_step(
    t: FloatArray,
    s: FloatArray,
    *,
    degree: int = 2,
    min_seg_s: float = 0.1,
    min_seg_n: int = 24,
    clip: float = 4.0,
) -> Step | None:
    """The largest velocity step in a free flight beyond a smooth motion (a change point).

    The smooth motion is a polynomial of ``degree`` in time (a line; a parabola for a table's
    acceleration; a cubic for a drag's gradual slowing over a long stretch: all smooth, a
    touch is not); the step model adds a hinge
    ``dv * max(t - tb, 0)`` (position continuous, velocity stepping by ``dv`` at ``tb``).
    Every sample instant with at least ``min_seg_s`` and ``min_seg_n`` samples on each side
    is a candidate ``tb``; the chi-square gain of each is computed at once from cumulative
    sums (no refit per candidate). The noise is the step model's residual scatter at the best
    instant, inflated for serial correlation.

    Parameters
    ----------
    t, s : ndarray
        Sample times (s, increasing) and positions (m).
    degree : int, optional
        Degree of the smooth motion (1: a line, 2: a parabola, 3: a cubic).
    min_seg_s : float, optional
        Shortest stretch on either side of a candidate step, s.
    min_seg_n : int, optional
        Fewest samples on either side of a candidate step.
    clip : float, optional
        Residuals of the smooth fit beyond ``clip`` robust sigmas are dropped first.

    Returns
    -------
    Step or None
        The step of the largest ``|z|``; None when the stretch is too short to scan.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(s, dtype=float)
    ok = np.isfinite(t) & np.isfinite(s)
    t, s = t[ok], s[ok]
    if t.size < 2 * min_seg_n + 6:
        return None
    t0 = float(t[0])
    span = float(t[-1] - t0)
    if span <= 2.0 * min_seg_s:
        return None
    x = (t - t0) / span
    return _scan_step(t, s, x, span, degree, min_seg_s, min_seg_n, clip)


def _scan_step(
    t: FloatArray,
    s: FloatArray,
    x: FloatArray,
    span: float,
    degree: int,
    min_seg_s: float,
    min_seg_n: int,
    clip: float,
) -> Step | None:
    """:func:`find_step` for one degree of the smooth motion."""
    B = np.vander(x, degree + 1, increasing=True)
    G = B.T @ B
    try:
        Gi = np.linalg.inv(G)
    except np.linalg.LinAlgError:
        return None
    r = s - B @ (Gi @ (B.T @ s))
    sg = mad_sigma(r)
    if sg > 0:
        keep = np.abs(r) <= clip * sg
        if int(keep.sum()) < t.size:
            t, s, x, B = t[keep], s[keep], x[keep], B[keep]
            G = B.T @ B
            Gi = np.linalg.inv(G)
            r = s - B @ (Gi @ (B.T @ s))
    n = x.size
    lo = max(int(np.searchsorted(x, min_seg_s / span)), min_seg_n)
    hi = min(int(np.searchsorted(x, 1.0 - min_seg_s / span)), n - min_seg_n)
    if hi <= lo:
        return None
    j, _c, hh, hp, hr = _hinge_terms(x, r, Gi, degree, lo, hi)
    good = hp > 1e-12 * np.maximum(hh, 1e-300)
    if not bool(good.any()):
        return None
    gain = np.where(good, hr * hr / np.where(good, hp, 1.0), 0.0)
    b = int(np.argmax(gain))
    jb, dvx, hpb = int(j[b]), float(hr[b] / hp[b]), float(hp[b])
    h = np.maximum(x - x[jb], 0.0)
    A = np.column_stack([B, h])
    coef, *_ = np.linalg.lstsq(A, s, rcond=None)
    res = s - A @ coef
    noise2 = float(res @ res) / max(n - degree - 2, 1) * _inflation2(_lag1(res))
    se_x = math.sqrt(max(noise2 / hpb, 1e-300))
    return Step(t=float(t[jb]), dv=dvx / span, dv_stderr=se_x / span, z=dvx / se_x)


def _hinge_terms(
    x: FloatArray, r: FloatArray, Gi: NDArray[Any], degree: int, lo: int, hi: int
) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray]:
    """A hinge ``max(x - x_j, 0)`` at every candidate ``j`` in ``[lo, hi)``, from suffix sums.

    Returns ``j``, ``c = B^T h`` (per candidate), ``|h|^2``, ``|h|^2`` orthogonal to the
    smooth basis ``B`` (polynomials of ``degree`` in ``x``, ``Gi = (B^T B)^-1``) and
    ``h^T r`` (``r`` the smooth fit's residuals, orthogonal to ``B``).
    """
    # suffix sums over the samples after each candidate j (h_j(x_i) = x_i - x_j for i > j)
    pw = np.vander(x, degree + 3, increasing=True)  # x**0 .. x**(degree + 2)
    S = np.cumsum(pw[::-1], axis=0)[::-1]  # S[j, k] = sum_{i >= j} x_i**k
    R = np.cumsum(np.stack([r, x * r], axis=1)[::-1], axis=0)[::-1]
    j = np.arange(lo, hi)
    xb = x[j]
    Sj = S[j + 1]
    Rj = R[j + 1]
    # B^T h: sum_i x_i**k (x_i - xb) for k = 0..degree
    c = Sj[:, 1 : degree + 2] - xb[:, None] * Sj[:, : degree + 1]
    hh = Sj[:, 2] - 2.0 * xb * Sj[:, 1] + xb * xb * Sj[:, 0]
    hp = hh - np.einsum("ik,kl,il->i", c, Gi, c)  # |h| orthogonal to the smooth motion
    hr = Rj[:, 1] - xb * Rj[:, 0]  # r is orthogonal to B already
    return j, c, hh, hp, hr


def step_evidence(t: FloatArray, s: FloatArray, anchor: float, shift: float) -> float:
    """How much better a hidden step explains a window than its straight line (a Bayes factor).

    The hypothesis: the body's velocity at ``anchor`` (the impact instant, before or after
    the window) was the line's less ``shift``, and a velocity step at some sample instant
    of the window (any one, alike a priori) took it to what the window shows. Its
    likelihood, averaged over the instants, over the line's: above 1 the data favour the
    hidden step; far below 1 they exclude it. Each instant's likelihood is that of the
    line-and-hinge fit with the constraint, from one cumulative-sum pass (as
    :func:`find_step`); the noise is the line's residual scatter, inflated for serial
    correlation.

    Parameters
    ----------
    t, s : ndarray
        Sample times (s, increasing) and positions (m) of the window (any acceleration
        the model knows, the table's, already taken off).
    anchor : float
        The instant the velocity is wanted at, s: at or before ``t[0]`` (a post-impact
        window) or at or after ``t[-1]`` (a pre-impact window).
    shift : float
        The velocity at ``anchor`` the hypothesis takes off the line's, m/s.

    Returns
    -------
    float
        The Bayes factor (1 when the window is too short to say).
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(s, dtype=float)
    ok = np.isfinite(t) & np.isfinite(s)
    t, s = t[ok], s[ok]
    if t.size < 12:
        return 1.0
    if anchor >= 0.5 * (t[0] + t[-1]):
        # a pre-impact window: time reversed, so the stretch next to the anchor comes first
        t, s, shift = (anchor - t)[::-1], s[::-1], -shift
    else:
        t = t - anchor
    t0 = float(t[0])
    span = float(t[-1] - t0)
    if span <= 0:
        return 1.0
    x = (t - t0) / span
    B = np.vander(x, 2, increasing=True)
    Gi = np.linalg.inv(B.T @ B)
    r = s - B @ (Gi @ (B.T @ s))
    n = x.size
    noise2 = float(r @ r) / max(n - 2, 1) * _inflation2(_lag1(r))
    if noise2 <= 0:
        return 1.0
    _j, c, _hh, hp, hr = _hinge_terms(x, r, Gi, 1, 3, n - 3)
    good = hp > 1e-12 * float(np.max(np.abs(hp)) or 1.0)
    if not bool(good.any()):
        return 1.0
    c, hp, hr = c[good], hp[good], hr[good]
    gamma = hr / hp
    # the slope of the line-and-hinge fit moves by -(Gi c)_1 gamma from the line's; its
    # variance there (noise units) is Gi_11 + (Gi c)_1**2 / hp
    gc = (c @ Gi)[:, 1]
    d_slope = -gc * gamma
    var_slope = Gi[1, 1] + gc * gc / hp
    want = -shift * span  # the slope shift the hypothesis asks for, in x units
    # chi-square relative to the line: the hinge's gain less the constraint's cost
    d_chi2 = -hr * hr / hp + (d_slope - want) ** 2 / var_slope
    e = -0.5 * d_chi2 / noise2
    top = float(np.max(e))
    return float(math.exp(min(top, 700.0)) * np.mean(np.exp(e - top)))
