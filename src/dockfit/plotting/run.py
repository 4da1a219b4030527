"""Per-run figures: the paper's Fig. 5 (pose history with fitted lines), Fig. 6 (F/T trace
with the detected contact) and the force-deflection curve through the contact.

Every function returns a :class:`matplotlib.figure.Figure`: it draws into ``ax`` when one is
given (and returns ``ax.figure``), otherwise into a new figure. Times are s from the
recording start. matplotlib is imported inside the functions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from dockfit.analysis.force_deflection import ForceDeflectionFit
    from dockfit.analysis.result import RunAnalysis

__all__ = [
    "plot_cross_axis",
    "plot_force",
    "plot_force_deflection",
    "plot_pose",
    "plot_run_force_deflection",
]

_TIME_LABEL = "time from the recording start (s)"


def _axes(ax: Any) -> Any:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(7.5, 4.0))
    return ax


def _contact_s(res: RunAnalysis) -> tuple[float, float]:
    return res.contact_s


def plot_pose(res: RunAnalysis, ax: Any = None) -> Figure:
    """Fig. 5: positions of both bodies along the approach axis with the free-flight fits.

    Parameters
    ----------
    res : RunAnalysis
        The analysis.
    ax : matplotlib Axes, optional
        Where to draw; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    ax = _axes(ax)
    off = res.time_offset_s
    t_start, t_end = _contact_s(res)
    for name, bk, col in (("Chaser", res.chaser, "C0"), ("Target", res.target, "C1")):
        step = max(1, bk.s_t.size // 4000)
        ax.plot(
            bk.s_t[::step] + off,
            bk.s_m[::step] * 1e3,
            ".",
            ms=1.5,
            color=col,
            alpha=0.5,
            label=f"{name}: {bk.pre.fit.slope * 1e3:.2f} → {bk.post.fit.slope * 1e3:.2f} mm/s",
        )
        for w, ls in ((bk.pre, "-"), (bk.post, "--")):
            tt = np.linspace(w.t_start, w.t_end, 50)
            ax.plot(tt + off, w.fit(tt) * 1e3, ls, color="k", lw=1.2)
    ax.axvspan(t_start, t_end, color="0.85", label="contact")
    fits = [w.fit for bk in (res.chaser, res.target) for w in (bk.pre, bk.post)]
    if any(f.drag_per_s != 0.0 for f in fits):
        what = "free-flight fits (lines, parabolas or a drag"
    elif any(f.accel != 0.0 for f in fits):
        what = "free-flight fits (parabolas: the table is not level"
    else:
        what = "free-flight fits (lines"
    ax.plot([], [], "k-", lw=1.2, label=f"{what}; pre: solid, post: dashed)")
    ax.set_xlabel(_TIME_LABEL)
    ax.set_ylabel("position along approach axis (mm)")
    ax.set_title("Pose history with the free-flight fits (cf. paper Fig. 5)")
    ax.legend(loc="best", fontsize=8)
    return ax.figure  # type: ignore[no-any-return]


def plot_force(res: RunAnalysis, ax: Any = None) -> Figure:
    """Fig. 6: the F/T trace (bias removed, three sensor axes and the dominant axis) with the
    detected contact (threshold and model fit).

    Parameters
    ----------
    res : RunAnalysis
        The analysis (the trace needs ``res.recording``; without it only the contact
        marks are drawn).
    ax : matplotlib Axes, optional
        Where to draw; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    ax = _axes(ax)
    im = res.impact
    rec = res.recording
    lo = im.fit_window_ns[0] - int(0.3e9)
    hi = im.fit_window_ns[1] + int(0.3e9)
    if rec is not None:
        w = rec.wrench
        m = (w.t_ns >= lo) & (w.t_ns <= hi)
        t = res.seconds_from_start(w.t_ns[m])
        fb = w.force_n[m] - im.baseline_n(w.t_ns[m])  # bias and its local drift
        for k, lab in enumerate(("Fx", "Fy", "Fz")):
            ax.plot(t, fb[:, k], lw=0.5, alpha=0.6, label=f"{lab} (sensor, bias removed)")
        ax.plot(t, fb @ im.axis, lw=0.8, color="k", label="dominant axis")
        ax.plot(t, im.model_force(w.t_ns[m]), lw=1.5, color="C3", label="model fit")
    for s_ns, e_ns, col, lab in (
        (im.threshold_start_ns, im.threshold_end_ns, "C2", "threshold"),
        (im.start_ns, im.end_ns, "C3", "model"),
    ):
        for x in (s_ns, e_ns):
            ax.axvline(res.seconds_from_start(x), color=col, ls=":", lw=1)
        ax.plot([], [], color=col, ls=":", label=f"contact ({lab})")
    ax.set_xlabel(_TIME_LABEL)
    ax.set_ylabel("force (N)")
    ax.set_title(f"Probe F/T reading, t_imp = {im.t_imp:.3f} s (cf. paper Fig. 6)")
    ax.legend(loc="best", fontsize=7)
    return ax.figure  # type: ignore[no-any-return]


def _yaw_deg(q: Any, normal: Any) -> tuple[Any, Any]:
    """Rotation about the table normal since the first sample, deg (and the finite mask)."""
    qq = np.asarray(q, dtype=float)
    ok = np.all(np.isfinite(qq), axis=1)
    qq = qq[ok] / np.linalg.norm(qq[ok], axis=1, keepdims=True)
    w0, v0 = qq[0, 0], qq[0, 1:]
    rv = -qq[:, :1] * v0 + w0 * qq[:, 1:] - np.cross(qq[:, 1:], v0)
    rw = qq[:, 0] * w0 + qq[:, 1:] @ v0
    yaw = np.degrees(2.0 * np.arctan2(rv @ np.asarray(normal, dtype=float), rw))
    return (yaw + 180.0) % 360.0 - 180.0, ok


def plot_cross_axis(res: RunAnalysis, ax: Any = None) -> Figure:
    """Companion of Fig. 5: motion across the approach axis and the Chaser's yaw.

    The paper notes that the Chaser's y motion and rotation change little across the
    impact (the central-impact hypothesis); this panel shows both, for both bodies'
    cross-axis position (mm, in the plane of motion) and the Chaser's yaw (deg, right axis).

    Parameters
    ----------
    res : RunAnalysis
        The analysis (the series need ``res.recording``).
    ax : matplotlib Axes, optional
        Where to draw; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    ax = _axes(ax)
    rec = res.recording
    lat = res.approach.lateral
    normal = res.approach.plane_normal
    t_start, t_end = _contact_s(res)
    extra: tuple[list[Any], list[str]] = ([], [])
    if rec is not None:
        for name, s, col in (("Chaser", rec.chaser, "C0"), ("Target", rec.target, "C1")):
            ok = np.all(np.isfinite(s.position_m), axis=1)
            t = res.seconds_from_start(s.t_ns[ok])
            y = (s.position_m[ok] - s.position_m[ok].mean(axis=0)) @ lat
            step = max(1, t.size // 4000)
            ax.plot(
                t[::step],
                y[::step] * 1e3,
                ".",
                ms=1.5,
                color=col,
                alpha=0.5,
                label=f"{name} across the axis",
            )
        q = rec.chaser.quat_wxyz
        if q is not None and normal is not None:
            yaw, ok = _yaw_deg(q, normal)
            t = res.seconds_from_start(rec.chaser.t_ns[ok])
            ax2 = ax.twinx()
            step = max(1, t.size // 4000)
            ax2.plot(t[::step], yaw[::step], "-", lw=0.8, color="C2", label="Chaser yaw")
            ax2.set_ylabel("Chaser yaw change (deg)", color="C2")
            extra = ax2.get_legend_handles_labels()
    ax.axvspan(t_start, t_end, color="0.85")
    ax.set_xlabel(_TIME_LABEL)
    ax.set_ylabel("position across the axis (mm)")
    ax.set_title("Cross-axis motion and Chaser yaw (cf. paper Fig. 5, y and rotation)")
    handles, labels = ax.get_legend_handles_labels()
    handles, labels = handles + extra[0], labels + extra[1]
    # below the time axis, outside the data: it never covers the curves (the yaw included)
    ax.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8,
        frameon=False, markerscale=4,
    )  # fmt: skip
    return ax.figure  # type: ignore[no-any-return]


def plot_force_deflection(fit: ForceDeflectionFit, ax: Any = None) -> Figure:
    """Probe force against deflection through the contact, with the fitted model.

    The F/T samples (force along the impact axis, bias removed) against the deflection
    ``y`` (mm) interpolated onto their stamps; samples in the edge guards (not fitted) in
    grey. Over them: the fitted ``F = P + k y + b y'`` along the contact (its loop is the
    damping) and the spring line ``P + k y`` (dashed), ``P`` marked at ``y = 0``.

    Parameters
    ----------
    fit : ForceDeflectionFit
        The fit (:attr:`RunAnalysis.force_deflection`).
    ax : matplotlib Axes, optional
        Where to draw; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    ax = _axes(ax)
    y_mm = fit.y * 1e3
    step = max(1, fit.y.size // 5000)
    u = fit.used
    ax.plot(y_mm[~u], fit.force[~u], ".", ms=2, color="0.6", label="F/T samples in the guards")
    ax.plot(
        y_mm[u][::step], fit.force[u][::step], ".", ms=1.5, color="C0", alpha=0.5,
        label=f"F/T samples fitted ({fit.n_force})",
    )  # fmt: skip
    ax.plot(y_mm[u], fit.model(fit.y[u], fit.ydot[u]), "-", color="C3", lw=1.5,
            label="F = P + k y + b y'")  # fmt: skip
    yy = np.array([0.0, float(np.max(fit.y))])
    ax.plot(yy * 1e3, fit.preload + fit.stiffness * yy, "--", color="k", lw=1.0,
            label="spring line P + k y")  # fmt: skip
    ax.plot([0.0], [fit.preload], "o", color="k", ms=4)
    ax.set_xlabel("deflection y (mm): closing of the CoM distance since the contact start")
    ax.set_ylabel("probe force along the impact axis (N)")
    ax.set_title(
        f"Force-deflection: P = {fit.preload:.3f} ± {fit.preload_stderr:.3f} N, "
        f"k = {fit.stiffness:.1f} ± {fit.stiffness_stderr:.1f} N/m, "
        f"b = {fit.damping:.2f} ± {fit.damping_stderr:.2f} N·s/m",
        fontsize="medium",
    )
    ax.legend(loc="best", fontsize=7)
    return ax.figure  # type: ignore[no-any-return]


def plot_run_force_deflection(res: RunAnalysis, ax: Any = None) -> Figure:
    """Probe force against deflection through a run's contact, with ``F = P + k y + b y'``.

    The force is the F/T reading along the impact axis (bias and its drift removed),
    on the F/T clock. The deflection ``y`` is the change of the Chaser-CoM-minus-
    Target-CoM distance along the approach axis since the contact start. The mocap
    (120-960 Hz, 0.2-0.5 mm noise: 5-10 % of the deflection, and far more than the
    closing speed once differentiated) is not interpolated sample by sample: each
    body's axial position over the contact is a least-squares Chebyshev series pinned
    to its free-flight lines at the contact edges, evaluated with its derivative at the
    F/T stamps. The first and last ``guard_s`` (at least 15 ms) of the contact are not
    fitted: the tip rings and the contact's ``b_i u0`` jump at the start, a
    pretensioned tip lands on its stop at the end. Details in
    :mod:`dockfit.analysis.force_deflection`.

    Parameters
    ----------
    res : RunAnalysis
        The analysed run.
    ax : matplotlib Axes, optional
        Where to draw; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Raises
    ------
    AnalysisError
        When the run has no force-deflection fit (the reason is in the message).
    """
    return plot_force_deflection(res.require_force_deflection(), ax=ax)
