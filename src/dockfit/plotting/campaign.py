"""Campaign figures: mass effect (Fig. 3), predicted vs measured, design map, identified model.

Every function draws on a new figure (or the given axes) and returns the matplotlib
Figure; nothing is shown or saved here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from dockfit import theory as T  # noqa: N812

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from dockfit.identification.result import CrossValidation, IdentifyResult

__all__ = [
    "plot_design_map",
    "plot_identified_stiffness",
    "plot_mass_effect",
    "plot_predicted_vs_measured",
    "plot_round_trip",
]


def _fig_ax(ax: Any, size: tuple[float, float] = (6.0, 4.5)) -> tuple[Figure, Any]:
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=size, layout="constrained")
        return fig, ax
    return ax.figure, ax


def plot_mass_effect(
    m_c: Sequence[float] = (5.0, 40.0),
    m_t: Sequence[float] = (5.0, 40.0),
    *,
    points: Sequence[tuple[str, float, float]] = (),
    n: int = 60,
    ax: Any = None,
) -> Figure:
    """The paper's Fig. 3: ``pi sqrt(mu) = t_imp sqrt(1 - zeta^2) sqrt(k)`` over both masses.

    Parameters
    ----------
    m_c, m_t : (float, float), optional
        Chaser and Target mass ranges, kg.
    points : sequence of (label, m_c, m_t), optional
        Campaign cases to mark.
    n : int, optional
        Grid points per axis.
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = _fig_ax(ax)
    mc = np.linspace(m_c[0], m_c[1], n)
    mt = np.linspace(m_t[0], m_t[1], n)
    MC, MT = np.meshgrid(mc, mt)
    Z = np.pi * np.sqrt(np.asarray(T.two_body_mass(MC, MT)))
    cs = ax.contourf(MC, MT, Z, levels=14, cmap="viridis")
    ax.contour(MC, MT, Z, levels=14, colors="k", linewidths=0.4, alpha=0.5)
    fig.colorbar(
        cs, ax=ax, label=r"$\pi\sqrt{\mu}$ = $t_{imp}\sqrt{1-\zeta^2}\sqrt{k}$  (s·(N/m)$^{1/2}$)"
    )
    seen: set[tuple[float, float]] = set()
    for label, a, b in points:
        if (a, b) in seen:
            continue
        seen.add((a, b))
        ax.plot(a, b, "wo", mec="k")
        ax.annotate(
            str(label), (a, b), textcoords="offset points", xytext=(5, 4), color="w", fontsize=8
        )
    ax.set_xlabel("Chaser mass $m_c$ (kg)")
    ax.set_ylabel("Target mass $m_t$ (kg)")
    ax.set_title("Effect of mass variation on impact duration (Fig. 3)")
    return fig


def plot_predicted_vs_measured(cv: CrossValidation, *, axes: Any = None) -> Figure:
    """Leave-one-out predictions against measured values for t_imp, u_rel_f and t_tot.

    Parameters
    ----------
    cv : CrossValidation
        :func:`dockfit.identification.cross_validate` output (or ``IdentifyResult.cv``).
    axes : sequence of three matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), layout="constrained")
    else:
        fig = axes[0].figure
    spec = (("t_imp", "s", 1.0), ("u_rel_f", "mm/s", 1e3), ("t_tot", "s", 1.0))
    style = {
        "theory": ("s", "tab:blue", "paper model: eq. 14 / eq. 20"),
        "sim": ("^", "tab:orange", "paper model: simulation"),
        "identified": ("o", "tab:green", "identified (leave-one-out)"),
    }
    for ax, (q, unit, sc) in zip(axes, spec, strict=True):
        lo, hi = math.inf, -math.inf
        for m, (mk, col, lab) in style.items():
            xs, ys = [], []
            for r in cv.cases:
                a, b = r.value(q), r.value(q, m)
                if a is not None and b is not None:
                    xs.append(a * sc)
                    ys.append(b * sc)
            if xs:
                ax.plot(xs, ys, mk, color=col, label=lab, alpha=0.85)
                lo = min(lo, *xs, *ys)
                hi = max(hi, *xs, *ys)
        if math.isfinite(lo):
            pad = 0.05 * (hi - lo or 1.0)
            ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k-", lw=0.8)
            ax.plot([lo - pad, hi + pad], [(lo - pad) * 1.1, (hi + pad) * 1.1], "k:", lw=0.6)
            ax.plot([lo - pad, hi + pad], [(lo - pad) * 0.9, (hi + pad) * 0.9], "k:", lw=0.6)
        ax.set_xlabel(f"measured {q} ({unit})")
        ax.set_ylabel(f"predicted {q} ({unit})")
        ax.set_title(q)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Predicted against measured (dotted: ±10 %)")
    return fig


def plot_design_map(
    *,
    m_c: float,
    m_t: float,
    m_pt: float,
    d_dc: float,
    t_d: float,
    k_c: Sequence[float] = (100.0, 450.0),
    u0: Sequence[float] = (0.01, 0.045),
    b: float | None = None,
    points: Sequence[tuple[str, float, float, bool | None]] = (),
    n: int = 80,
    ax: Any = None,
) -> Figure:
    """Design map: t_tot over probe stiffness k_c and closing speed u0, with the t_d contour.

    Uses the closed form (eqs. 1, 3, 14-20, 24 and the Kelvin-Voigt restitution).

    Parameters
    ----------
    m_c, m_t, m_pt : float
        Masses, kg.
    d_dc : float
        Cavity length, m.
    t_d : float
        Required docking time, s (the contour drawn).
    k_c : (float, float), optional
        Stiffness range, N/m.
    u0 : (float, float), optional
        Closing-speed range, m/s.
    b : float, optional
        Effective damping, N·s/m (default eq. 20's ``b_c`` at each ``k_c``).
    points : sequence of (label, k_c, u0, docked), optional
        Cases to mark (filled when docked experimentally, open otherwise).
    n : int, optional
        Grid points per axis.
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = _fig_ax(ax)
    kc = np.linspace(k_c[0], k_c[1], n)
    uu = np.linspace(u0[0], u0[1], n)
    K, U = np.meshgrid(kc, uu)
    mu = float(T.two_body_mass(m_c, m_t))
    bb = np.asarray(T.tip_critical_damping(m_pt, K)) if b is None else np.full_like(K, b)
    _, _, t_imp, uf = T.describing_function_times(k_cp=K, p=0.0, b=bb, u_rel_0=U, mu=mu)
    ttot = np.asarray(T.total_time(T.entering_time(d_dc, U), t_imp, T.exiting_time(d_dc, uf)))
    cs = ax.contourf(K, U * 1e3, ttot, levels=16, cmap="magma")
    fig.colorbar(cs, ax=ax, label="$t_{tot}$ (s)")
    c = ax.contour(K, U * 1e3, ttot, levels=[t_d], colors="c", linewidths=2)
    ax.clabel(c, fmt={t_d: f"t_d = {t_d:g} s"}, fontsize=8)
    for label, k, u, ok in points:
        face = "c" if ok else "none"
        ax.plot(k, u * 1e3, "o", mfc=face, mec="c")
        ax.annotate(
            str(label),
            (k, u * 1e3),
            textcoords="offset points",
            xytext=(4, 3),
            color="w",
            fontsize=7,
        )
    ax.set_xlabel("probe stiffness $k_c$ (N/m)")
    ax.set_ylabel("closing speed $u_{rel,0}$ (mm/s)")
    ax.set_title(
        f"Design map: $t_{{tot}}$ for m_c={m_c:g}, m_t={m_t:g} kg, d_dc={1e3 * d_dc:.3g} mm (success left of/below t_d)"
    )
    ax.title.set_fontsize(9)
    return fig


def plot_identified_stiffness(result: IdentifyResult, ax: Any = None) -> Figure:
    """Per-case ``k_c`` implied by the measured ``t_imp`` (eq. 14) with each spring's eq. 13 fit.

    The paper's describing-function view: the curves are eq. 13 with each spring's
    ``p_eq13`` (self-consistent amplitude); open squares the campaign's own ``k_c`` column.

    Parameters
    ----------
    result : IdentifyResult
        Identification result.
    ax : matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = _fig_ax(ax)
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    cases = {c.case: c for c in result.cases}
    for j, s in enumerate(result.springs):
        col = colors[j % len(colors)]
        cs = [cases[n] for n in s.cases]
        for c in cs:
            if c.k_c is not None:
                mk = "x" if c.outlier else "o"
                ax.errorbar(c.u_rel_0 * 1e3, c.k_c, yerr=c.k_c_stderr or 0, fmt=mk, color=col)
                ax.annotate(
                    c.case, (c.u_rel_0 * 1e3, c.k_c), textcoords="offset points", xytext=(4, 3),
                    fontsize=7,
                )  # fmt: skip
            if c.k_c_given is not None:
                ax.plot(c.u_rel_0 * 1e3, c.k_c_given, "s", mfc="none", color=col, alpha=0.6)
        if s.p_eq13 is not None and cs:
            mus = sorted({c.mu for c in cs})
            uu = np.linspace(0.01, 0.045, 100)
            for mu in mus:
                k = T.equivalent_stiffness_self_consistent(s.k_cp_nominal, s.p_eq13, uu, mu)
                lab = (
                    f"k_cp={s.k_cp_nominal:g} N/m, p_eq13={1e3 * s.p_eq13:.2f} mm"
                    if mu == mus[0]
                    else None
                )
                ax.plot(uu * 1e3, k, "-", color=col, lw=1, label=lab)
    ax.plot([], [], "ks", mfc="none", label="campaign's k_c column")
    ax.set_xlabel("closing speed $u_{rel,0}$ (mm/s)")
    ax.set_ylabel("$k_c$ (N/m)")
    ax.set_title("Eq. 13 view: stiffness implied by the measured $t_{imp}$ (eq. 14)")
    ax.legend(fontsize=7)
    return fig


def plot_round_trip(result: IdentifyResult, axes: Any = None) -> Figure:
    """The identified pretensioned spring against the measurements.

    Left: ``t_imp`` against ``u_rel_0``; right: the restitution ``u_rel_f / u_rel_0``. Points:
    measured with one-sigma bars (crosses: outliers); lines: the slow-mode closed form with
    each spring's identified ``p`` and ``b_c`` (first case's masses); small dots: the
    simulator at the identified parameters (the round trip).

    Parameters
    ----------
    result : IdentifyResult
        Identification result.
    axes : sequence of two matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    else:
        fig = axes[0].figure
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    cases = {c.case: c for c in result.cases}
    for j, s in enumerate(result.springs):
        col = colors[j % len(colors)]
        cs = [cases[n] for n in s.cases]
        for c in cs:
            mk = "x" if c.outlier else "o"
            u = c.u_rel_0 * 1e3
            if c.t_imp is not None:
                axes[0].errorbar(u, c.t_imp, yerr=c.t_imp_sigma or 0, fmt=mk, color=col)
            if c.t_imp_sim is not None:
                axes[0].plot(u, c.t_imp_sim, ".", color="k", ms=4)
            if c.u_rel_f is not None:
                e_sig = (c.u_rel_f_sigma or 0) / c.u_rel_0
                axes[1].errorbar(u, c.u_rel_f / c.u_rel_0, yerr=e_sig, fmt=mk, color=col)
            if c.u_rel_f_sim is not None:
                axes[1].plot(u, c.u_rel_f_sim / c.u_rel_0, ".", color="k", ms=4)
        p = s.p.value if s.p.value is not None else 0.0
        b = s.b_c.value
        f = s.f_cp.value if s.f_cp is not None and s.f_cp.value is not None else 0.0
        k = s.k_cp.value if s.k_cp.value is not None else s.k_cp_nominal
        if cs and b is not None:
            c0 = cs[0]
            uu = np.linspace(0.008, 0.052, 120)
            imp = T.pretensioned_spring_impact(k, p, b, uu, c0.mu_slow, f)
            loss = f"f_cp={f:.3g} N" if f > 0 else f"b_c={b:.3g} N s/m"
            lab = f"k_cp={k:g} N/m: p={1e3 * p:.3g} mm, {loss}"
            axes[0].plot(uu * 1e3, imp.t_imp, "-", color=col, lw=1, label=lab)
            axes[1].plot(uu * 1e3, np.asarray(imp.u_rel_f) / uu, "-", color=col, lw=1)
    axes[0].plot([], [], "k.", label="simulated at the identified parameters")
    axes[0].set_ylabel("$t_{imp}$ (s)")
    axes[1].set_ylabel("restitution $u_{rel,f}/u_{rel,0}$")
    for ax in axes:
        ax.set_xlabel("closing speed $u_{rel,0}$ (mm/s)")
    axes[0].legend(fontsize=7)
    fig.suptitle(
        "Identified pretensioned spring (simulate --mode passive) against the measurements"
    )
    return fig


def plot_identify_cv(result: IdentifyResult, axes: Any = None) -> Figure:
    """Cross-validated predictions of an identification against the measured values.

    Parameters
    ----------
    result : IdentifyResult
        An identification made with cross-validation.
    axes : sequence of three matplotlib Axes, optional
        Where to draw.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    AnalysisError
        When the result has no cross-validation.
    """
    from dockfit.errors import AnalysisError

    if result.cv is None:
        raise AnalysisError(
            "no cross-validation in this result; call identify_campaign(..., cv=True)"
        )
    return plot_predicted_vs_measured(result.cv, axes=axes)
