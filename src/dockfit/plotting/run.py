"""Per-run figures: the paper's Fig. 5 (pose history with fitted lines) and Fig. 6
(F/T trace with the detected contact). matplotlib is imported inside the functions."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from dockfit.analysis import RunAnalysis

__all__ = ["plot_cross_axis", "plot_force", "plot_pose"]


def _axes(ax: Any) -> Any:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(7.5, 4.0))
    return ax


def plot_pose(res: RunAnalysis, ax: Any = None) -> Any:
    """Fig. 5: positions of both bodies along the approach axis with the fitted lines.

    Parameters
    ----------
    res : RunAnalysis
        The analysis.
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
        The axes.
    """
    ax = _axes(ax)
    t_start = (res.impact.start_ns - res.t_ref_ns) * 1e-9
    t_end = (res.impact.end_ns - res.t_ref_ns) * 1e-9
    for name, bk, col in (("Chaser", res.chaser, "C0"), ("Target", res.target, "C1")):
        step = max(1, bk.s_t.size // 4000)
        ax.plot(
            bk.s_t[::step],
            bk.s_m[::step] * 1e3,
            ".",
            ms=1.5,
            color=col,
            alpha=0.5,
            label=f"{name}: {bk.pre.fit.slope * 1e3:.2f} → {bk.post.fit.slope * 1e3:.2f} mm/s",
        )
        for w, ls in ((bk.pre, "-"), (bk.post, "--")):
            tt = np.array([w.t_start, w.t_end])
            ax.plot(tt, w.fit(tt) * 1e3, ls, color="k", lw=1.2)
    ax.axvspan(t_start, t_end, color="0.85", label="contact")
    ax.plot([], [], "k-", lw=1.2, label="line fits (pre: solid, post: dashed)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position along approach axis (mm)")
    ax.set_title("Pose history with fitted lines (cf. paper Fig. 5)")
    ax.legend(loc="best", fontsize=8)
    return ax


def plot_force(res: RunAnalysis, ax: Any = None) -> Any:
    """Fig. 6: the F/T trace (bias removed, three sensor axes and the dominant axis) with the
    detected contact (threshold and model fit).

    Parameters
    ----------
    res : RunAnalysis
        The analysis (needs ``res.recording``).
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
        The axes.
    """
    ax = _axes(ax)
    im = res.impact
    rec = res.recording
    lo = im.fit_window_ns[0] - int(0.3e9)
    hi = im.fit_window_ns[1] + int(0.3e9)
    if rec is not None:
        w = rec.wrench
        m = (w.t_ns >= lo) & (w.t_ns <= hi)
        t = (w.t_ns[m] - res.t_ref_ns) * 1e-9
        fb = w.force_n[m] - im.bias_n
        for k, lab in enumerate(("Fx", "Fy", "Fz")):
            ax.plot(t, fb[:, k], lw=0.5, alpha=0.6, label=f"{lab} (sensor, bias removed)")
        ax.plot(t, fb @ im.axis, lw=0.8, color="k", label="dominant axis")
        ax.plot(t, im.model_force(w.t_ns[m]), lw=1.5, color="C3", label="model fit")
    for s_ns, e_ns, col, lab in (
        (im.threshold_start_ns, im.threshold_end_ns, "C2", "threshold"),
        (im.start_ns, im.end_ns, "C3", "model"),
    ):
        for x in (s_ns, e_ns):
            ax.axvline((x - res.t_ref_ns) * 1e-9, color=col, ls=":", lw=1)
        ax.plot([], [], color=col, ls=":", label=f"contact ({lab})")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ax.set_title(f"Probe F/T reading, t_imp = {im.t_imp:.3f} s (cf. paper Fig. 6)")
    ax.legend(loc="best", fontsize=7)
    return ax


def plot_cross_axis(res: RunAnalysis, ax: Any = None) -> Any:
    """Companion of Fig. 5: motion across the approach axis and the Chaser's yaw.

    The paper notes that the Chaser's y motion and rotation change little across the
    impact (the central-impact hypothesis); this panel shows both, for both bodies'
    cross-axis position (mm, in the plane of motion) and the Chaser's yaw (deg, right axis).

    Parameters
    ----------
    res : RunAnalysis
        The analysis (needs ``res.recording``).
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib Axes
        The axes.
    """
    ax = _axes(ax)
    rec = res.recording
    axis = np.asarray(res.extras["axis"], dtype=float)
    normal = res.extras.get("plane_normal")
    if normal is not None:
        lat = np.cross(np.asarray(normal, dtype=float), axis)
    else:  # a horizontal perpendicular as well as we can tell
        lat = np.cross(np.array([0.0, 0.0, 1.0]), axis)
        if np.linalg.norm(lat) < 1e-6:
            lat = np.cross(np.array([0.0, 1.0, 0.0]), axis)
    lat = lat / np.linalg.norm(lat)
    t_start = (res.impact.start_ns - res.t_ref_ns) * 1e-9
    t_end = (res.impact.end_ns - res.t_ref_ns) * 1e-9
    if rec is not None:
        for name, s, col in (("Chaser", rec.chaser, "C0"), ("Target", rec.target, "C1")):
            ok = np.all(np.isfinite(s.position_m), axis=1)
            t = (s.t_ns[ok] - res.t_ref_ns) * 1e-9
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
            qq = np.asarray(q, dtype=float)
            ok = np.all(np.isfinite(qq), axis=1)
            qq = qq[ok] / np.linalg.norm(qq[ok], axis=1, keepdims=True)
            w0, v0 = qq[0, 0], qq[0, 1:]
            rv = -qq[:, :1] * v0 + w0 * qq[:, 1:] - np.cross(qq[:, 1:], v0)
            rw = qq[:, 0] * w0 + qq[:, 1:] @ v0
            yaw = np.degrees(2.0 * np.arctan2(rv @ np.asarray(normal, dtype=float), rw))
            yaw = (yaw + 180.0) % 360.0 - 180.0
            t = (rec.chaser.t_ns[ok] - res.t_ref_ns) * 1e-9
            ax2 = ax.twinx()
            step = max(1, t.size // 4000)
            ax2.plot(t[::step], yaw[::step], "-", lw=0.8, color="C2", label="Chaser yaw")
            ax2.set_ylabel("Chaser yaw change (deg)", color="C2")
    ax.axvspan(t_start, t_end, color="0.85")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position across the axis (mm)")
    ax.set_title("Cross-axis motion and Chaser yaw (cf. paper Fig. 5, y and rotation)")
    ax.legend(loc="upper left", fontsize=8)
    return ax
