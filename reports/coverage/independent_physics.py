"""Coverage of ``identify`` on campaigns simulated with independent physics.

``identify_coverage.py`` measures coverage on recordings of dockfit's own simulator. Here the
campaigns come from a different implementation of the passive preloaded probe, written only
for this study: the three bodies (Chaser base, probe tip, Target) integrated by a fixed-step
Runge-Kutta method (step 4 us), the stop as a stiff penalty spring (3e6 N/m, 20 N s/m) instead
of dockfit's exact constraint, and a Kelvin-Voigt contact whose stiffness and damping are drawn
per campaign (k_i log-uniform 5e4-1e6 N/m, b_i 1-20 N s/m) and never told to ``identify``
(which assumes its defaults, 1e5 N/m and 5 % of eq. 21). Masses drawn per campaign (m_c 18-26
kg, m_t 12-18 kg, m_pt 2-10 g); per spring k_cp 100-400 N/m, p 0-3 mm (15 % none), b_c 0.5-6
N s/m; three closing speeds 10-50 mm/s. Measured t_imp and u_rel_f get Gaussian noise (2 ms,
0.2 mm/s).

Each campaign is identified twice: with the ``*_stderr`` columns given (the true noise), and
without (the error scale estimated from the scatter: 12 measurements, 4 parameters).
Reported: |p - truth| < 0.2 mm; |estimate - truth| < 2 stderr (or the truth on the right
side of a one-sided bound), with the 95 % Wilson interval; the standardised errors' mean and
standard deviation.

Run from the repository root (about 3 minutes for 100 campaigns on one core)::

    python reports/coverage/independent_physics.py [N_CAMPAIGNS] [SEED]

writes ``reports/coverage/independent_physics.json``.
"""

from __future__ import annotations

import json
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

OUT = Path(__file__).with_name("independent_physics.json")
FArr = np.ndarray


def simulate(
    m_c: FArr, m_t: FArr, m_pt: FArr, k_cp: FArr, p: FArr, b_c: FArr, u0: FArr, k_i: FArr,
    b_i: FArr, *, k_stop: float = 3e6, b_stop: float = 20.0, dt: float = 4e-6, t_end: float = 1.6,
    f_cp: FArr | None = None, v_eps: float = 2e-4,
) -> tuple[FArr, FArr]:  # fmt: skip
    """Impact time (first to last step with contact force) and separation speed, per case.

    ``f_cp`` (N): Coulomb friction in the probe's guide, regularised as ``f_cp tanh(s'/v_eps)``
    (a smooth law, unlike dockfit's exact stick and slip).
    """
    n = m_c.size
    s0 = -k_cp * p / k_stop  # the tip resting on its stop, the preload balanced
    y = np.stack([s0, u0, np.zeros(n), u0, np.zeros(n), np.zeros(n)])

    def rates(y: FArr) -> tuple[FArr, FArr]:
        x_c, v_c, x_pt, v_pt, x_t, v_t = y
        s, sd = x_c - x_pt, v_c - v_pt  # probe deflection (> 0: tip pushed back)
        f_spring = k_cp * (s + p) + b_c * sd
        if f_cp is not None:
            f_spring = f_spring + f_cp * np.tanh(sd / v_eps)
        f_stop = np.where(s < 0, np.maximum(-k_stop * s - b_stop * sd, 0.0), 0.0)
        d = x_pt - x_t
        f_con = np.where(d > 0, np.maximum(k_i * d + b_i * (v_pt - v_t), 0.0), 0.0)
        dy = np.stack(
            [v_c, (f_stop - f_spring) / m_c, v_pt, (f_spring - f_stop - f_con) / m_pt, v_t,
             f_con / m_t]
        )  # fmt: skip
        return dy, f_con

    first = np.full(n, np.nan)
    last = np.full(n, np.nan)
    for k in range(int(t_end / dt)):
        k1, fc = rates(y)
        on = fc > 0
        first = np.where(on & np.isnan(first), k * dt, first)
        last = np.where(on, k * dt, last)
        k2, _ = rates(y + 0.5 * dt * k1)
        k3, _ = rates(y + 0.5 * dt * k2)
        k4, _ = rates(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    if np.any(~np.isfinite(last)) or np.any(last > t_end - 0.05):
        raise RuntimeError("a contact did not end within the simulated time")
    v_chaser = (m_c * y[1] + m_pt * y[3]) / (m_c + m_pt)
    return last - first, y[5] - v_chaser


def draw(n_campaigns: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    rows = []
    for c in range(n_campaigns):
        k_i = 10 ** rng.uniform(math.log10(5e4), 6.0)
        b_i = rng.uniform(1.0, 20.0)
        m_c, m_t, m_pt = rng.uniform(18, 26), rng.uniform(12, 18), rng.uniform(0.002, 0.01)
        for s in range(2):
            k = round(float(rng.uniform(100, 400)), 3)
            p = 0.0 if rng.random() < 0.15 else float(rng.uniform(0, 3e-3))
            b = float(rng.uniform(0.5, 6.0))
            for u0 in np.sort(rng.uniform(0.01, 0.05, 3)):
                rows.append(dict(c=c, s=s, k=k, p=p, b=b, u0=float(u0), k_i=k_i, b_i=b_i,
                                 m_c=m_c, m_t=m_t, m_pt=m_pt))  # fmt: skip
    return rows


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    c = (k + z * z / 2) / (n + z * z)
    h = z * math.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    return c - h, c + h


def main() -> None:
    from dockfit.campaign import campaign_from_rows
    from dockfit.identification import identify_campaign

    n_camp = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    rng = np.random.default_rng(seed)
    rows = draw(n_camp, rng)
    t0 = time.perf_counter()
    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    t_imp, u_rel_f = simulate(col["m_c"], col["m_t"], col["m_pt"], col["k"], col["p"], col["b"],
                              col["u0"], col["k_i"], col["b_i"])  # fmt: skip
    t_sim = time.perf_counter() - t0
    se_t, se_u = 2e-3, 2e-4
    noisy_t = t_imp + rng.normal(0, se_t, t_imp.size)
    noisy_u = u_rel_f + rng.normal(0, se_u, u_rel_f.size)
    out: dict[str, Any] = {"campaigns": n_camp, "seed": seed, "simulation_s": round(t_sim, 1)}
    for mode in ("stderr given", "scale from the scatter"):
        springs = []
        rt_z: dict[str, list[float]] = {"t_imp": [], "u_rel_f": []}
        rt_all = []  # per campaign: every inlier measurement within 2 sigma of its re-simulation
        n_outliers = 0
        n_friction = 0
        for c in range(n_camp):
            idx = [i for i, r in enumerate(rows) if r["c"] == c]
            camp = []
            for j, i in enumerate(idx):
                r = rows[i]
                row = dict(case=f"S{r['s']}-{j}", m_c=r["m_c"], m_t=r["m_t"], m_pt=r["m_pt"],
                           k_cp=r["k"], u_rel_0=r["u0"], t_imp=noisy_t[i], u_rel_f=noisy_u[i])  # fmt: skip
                if mode == "stderr given":
                    row.update(t_imp_stderr=se_t, u_rel_f_stderr=se_u)
                camp.append(row)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = identify_campaign(campaign_from_rows(camp), cv=False, progress=False)
            ok = True
            for q in ("t_imp", "u_rel_f"):
                rt = res.round_trip[q]
                ok = ok and rt.n_within_2_sigma == rt.n
                for cf in res.cases:
                    z = getattr(cf, f"z_{q}")
                    if z is not None and not cf.outlier:
                        rt_z[q].append(float(z))
            rt_all.append(ok)
            fric = res.loss_model is not None and res.loss_model.selected == "friction"
            n_friction += fric
            n_outliers += sum(bool(cf.outlier) for cf in res.cases)
            for sp in res.springs:
                tr = next(rows[i] for i in idx if rows[i]["k"] == sp.k_cp_nominal)
                springs.append((tr, sp, fric))
        summary: dict[str, Any] = {"springs": len(springs), "campaigns_friction_chosen": n_friction}
        summary["p_within_0.2mm"] = float(np.mean([abs(sp.p.value - tr["p"]) < 2e-4
                                                   for tr, sp, _ in springs]))  # fmt: skip
        for key, truth_key in (("p", "p"), ("b_c", "b")):
            hits, z = [], []
            for tr, sp, fric in springs:
                if key == "b_c" and fric:
                    continue  # the friction model has no damper to compare
                est = getattr(sp, key)
                truth = tr[truth_key]
                if est.status == "identified" and est.stderr:
                    hits.append(abs(est.value - truth) < 2 * est.stderr)
                    z.append((est.value - truth) / est.stderr)
                elif est.status == "bound" and est.bound is not None:
                    hits.append(
                        truth <= est.bound if est.bound_side == "upper" else truth >= est.bound
                    )
                else:
                    hits.append(False)
            k, n = int(sum(hits)), len(hits)
            lo, hi = wilson(k, n)
            summary[f"{key}_within_2_sigma"] = {
                "rate": k / n, "wilson_95": [round(lo, 4), round(hi, 4)],
                "z_mean": round(float(np.mean(z)), 3), "z_sd": round(float(np.std(z)), 3),
                "n_bound": sum(getattr(sp, key).status == "bound" for _, sp, _ in springs),
            }  # fmt: skip
        for q, zs in rt_z.items():
            a = np.abs(np.asarray(zs))
            summary[f"round_trip_{q}"] = {
                "measurements": int(a.size), "within_2_sigma": round(float(np.mean(a < 2)), 4),
                "z_sd": round(float(np.std(zs)), 3),
            }  # fmt: skip
        summary["round_trip_every_case_within_2_sigma"] = round(float(np.mean(rt_all)), 4)
        summary["cases_flagged_outlier"] = round(n_outliers / sum(r["c"] < n_camp for r in rows), 4)
        out[mode] = summary
        print(mode, json.dumps(summary), flush=True)
    tmp = OUT.with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    tmp.replace(OUT)


if __name__ == "__main__":
    main()
