"""Would Coulomb friction in the probe explain the paper's rising restitution? (a study)

Written before dockfit had friction; it is now the parameter ``f_cp`` of every command
(``simulate --f-cp``, exact stick and slip) and a loss model of ``identify`` (which fits the
damper b_c or the friction f_cp per spring and keeps the better fit). This script stays as an
independent check: its own slow-mode integration (``solve_ivp``), on the paper's campaign
(``data/paper/campaign.csv``), with one procedure applied to two models:

* viscous: the passive preloaded spring of ``simulate --mode passive`` in its slow-mode limit
  (massless tip, rigid contact): per spring ``p`` and ``b_c``;
* friction: the same plus a Coulomb force ``f_c`` (N) in the probe's guide, opposing the
  deflection rate: the contact force is ``k_cp (x + p) + b_c x' + f_c sign(x')``.

Each is fitted per spring (least squares on ``t_imp`` and ``u_rel_f``, one absolute error per
quantity from the scatter), then cross-validated leave-one-out, and the full fits' chi-square
(at the viscous model's errors) are compared.

Run from the repository root (about 1-2 minutes)::

    python reports/friction/friction_study.py
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

CAMPAIGN = Path(__file__).resolve().parents[2] / "data" / "paper" / "campaign.csv"


def _load() -> list[dict[str, float | str]]:
    def num(s: str) -> float:
        return float(s) if s.strip() else math.nan

    out: list[dict[str, float | str]] = []
    with CAMPAIGN.open() as fh:
        for r in csv.DictReader(fh):
            m_c, m_t = num(r["m_c"]), num(r["m_t"])
            out.append(
                {
                    "case": r["case"],
                    "k": num(r["k_cp"]),
                    "u0": num(r["u_rel_0"]),
                    "uf": num(r["u_rel_f"]),
                    "t": num(r["t_imp"]),
                    "mu": m_c * m_t / (m_c + m_t),
                }
            )
    return out


def impact(k: float, p: float, b: float, f: float, u0: float, mu: float) -> tuple[float, float]:
    """Impact time (s) and separation speed (m/s) of the slow mode with friction.

    Compression from ``x = 0`` at ``u0`` until ``x' = 0``; then extension until the contact
    force vanishes or the tip reaches its stop (``x = 0``). A probe that sticks at its largest
    deflection (spring force at most ``f``) holds the bodies together: ``(t, 0)``.
    """

    def rhs(sgn: float):  # type: ignore[no-untyped-def]
        return lambda _t, y: [y[1], -(k * (y[0] + p) + b * y[1] + f * sgn) / mu]

    def v_zero(_t: float, y: list[float]) -> float:
        return y[1]

    v_zero.terminal = True  # type: ignore[attr-defined]
    v_zero.direction = -1  # type: ignore[attr-defined]
    s1 = solve_ivp(rhs(1.0), (0, 10), [0.0, u0], events=v_zero, rtol=1e-10, atol=1e-13)
    t1, x1 = float(s1.t_events[0][0]), float(s1.y_events[0][0][0])
    if k * (x1 + p) <= f:
        return t1, 0.0

    def force_zero(_t: float, y: list[float]) -> float:
        return k * (y[0] + p) + b * y[1] - f

    def at_stop(_t: float, y: list[float]) -> float:
        return y[0]

    for ev in (force_zero, at_stop):
        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1  # type: ignore[attr-defined]
    s2 = solve_ivp(
        rhs(-1.0), (0, 10), [x1, 0.0], events=[force_zero, at_stop], rtol=1e-10, atol=1e-13
    )
    te = [float(e[0]) if len(e) else math.inf for e in s2.t_events]
    j = int(np.argmin(te))
    return t1 + te[j], -float(s2.y_events[j][0][1])


def _residuals(th, cases, sig_t, sig_u):  # type: ignore[no-untyped-def]
    r = []
    for d in cases:
        t, u = impact(d["k"], th[0], th[1], th[2], d["u0"], d["mu"])
        if math.isfinite(d["t"]):
            r.append((t - d["t"]) / sig_t)
        r.append((u - d["uf"]) / sig_u)
    return np.asarray(r)


def fit(cases, sig_t, sig_u, friction):  # type: ignore[no-untyped-def]
    """Least squares of (p, b_c[, f_c]) for one spring, from three starts of p."""
    n = 3 if friction else 2
    best = None
    for p0 in (1e-5, 5e-4, 1.5e-3):
        x0 = [p0, 3.0, 0.02][:n]

        def res(x):  # type: ignore[no-untyped-def]
            th = (x[0], x[1], x[2] if friction else 0.0)
            return _residuals(th, cases, sig_t, sig_u)

        r = least_squares(
            res, x0, bounds=([0.0] * n, [0.01, 40.0, 0.5][:n]), x_scale=[1e-3, 1.0, 0.01][:n]
        )
        if best is None or r.cost < best.cost:
            best = r
    x = best.x
    return (float(x[0]), float(x[1]), float(x[2]) if friction else 0.0), 2.0 * best.cost


def study(friction: bool, sig: tuple[float, float] | None = None) -> dict[str, object]:
    data = _load()
    springs = sorted({d["k"] for d in data})
    n_t = sum(math.isfinite(d["t"]) for d in data)
    n_u = len(data)
    sig_t, sig_u = sig if sig is not None else (0.02, 0.0012)
    fits = {}
    for _ in range(1 if sig is not None else 3):  # errors from the scatter (dof: n - parameters)
        ss_t = ss_u = 0.0
        n_free = 0
        for k in springs:
            cs = [d for d in data if d["k"] == k]
            th, _ = fit(cs, sig_t, sig_u, friction)
            fits[k] = th
            n_free += sum(v > 1e-12 for v in th)
            for d in cs:
                t, u = impact(d["k"], *th, d["u0"], d["mu"])
                if math.isfinite(d["t"]):
                    ss_t += (t - d["t"]) ** 2
                ss_u += (u - d["uf"]) ** 2
        if sig is None:
            dof = n_t + n_u - n_free
            sig_t = math.sqrt(ss_t / max(1.0, dof * n_t / (n_t + n_u)))
            sig_u = math.sqrt(ss_u / max(1.0, dof * n_u / (n_t + n_u)))
    chi2 = sum(fit([d for d in data if d["k"] == k], sig_t, sig_u, friction)[1] for k in springs)
    e_t, e_u, rows = [], [], []
    for d in data:
        cs = [e for e in data if e["k"] == d["k"] and e is not d]
        th, _ = fit(cs, sig_t, sig_u, friction)
        t, u = impact(d["k"], *th, d["u0"], d["mu"])
        if math.isfinite(d["t"]):
            e_t.append(abs(t - d["t"]) / d["t"] * 100)
        e_u.append(abs(u - d["uf"]) / d["uf"] * 100)
        rows.append((d["case"], t, u * 1e3, abs(u - d["uf"]) / d["uf"] * 100))
    return {
        "fits": fits,
        "sigma": (sig_t, sig_u),
        "chi2": chi2,
        "loo_t_imp": float(np.mean(e_t)),
        "loo_u_rel_f": float(np.mean(e_u)),
        "rows": rows,
    }


def main() -> None:
    v = study(False)
    f = study(True)
    f_at_v = study(True, sig=v["sigma"])  # type: ignore[arg-type]
    for name, r in (("viscous (p, b_c)", v), ("friction (p, b_c, f_c)", f)):
        print(
            f"== {name}: errors sigma_t = {r['sigma'][0] * 1e3:.1f} ms, "
            f"sigma_u = {r['sigma'][1] * 1e3:.3f} mm/s"
        )
        for k, th in r["fits"].items():
            print(
                f"   k_cp {k:g} N/m: p = {th[0] * 1e3:.3f} mm, b_c = {th[1]:.2f} N s/m, "
                f"f_c = {th[2]:.4f} N"
            )
        for case, t, u, e in r["rows"]:
            print(f"   {case:4s} LOO t_imp {t:.4f} s, u_rel_f {u:.2f} mm/s ({e:.1f} %)")
        print(
            f"   leave-one-out mean |error|: t_imp {r['loo_t_imp']:.2f} %, "
            f"u_rel_f {r['loo_u_rel_f']:.2f} %"
        )
    print(
        f"chi2 of the full fits at the viscous model's errors: viscous {v['chi2']:.2f}, "
        f"friction {f_at_v['chi2']:.2f} (3 more parameters)"
    )


if __name__ == "__main__":
    main()
