"""Identification of probes with guide friction, on campaigns simulated with independent physics.

The campaigns of ``independent_physics.py`` (three bodies by fixed-step RK4, a penalty stop,
a Kelvin-Voigt contact drawn per campaign and not told to ``identify``), with Coulomb friction
in the probe's guide, regularised as ``f tanh(s' / 0.2 mm/s)`` (dockfit's simulator solves the
exact stick and slip instead). Per spring: k_cp 100-400 N/m, p 0-3 mm (15 % none), three closing
speeds 10-50 mm/s, friction f_cp 0.02-0.12 N and no damper ("friction" campaigns), or friction
and a damper b_c 0.5-3 N s/m together ("mixed": neither of identify's loss models is exact).
Noise 2 ms on t_imp, 0.2 mm/s on u_rel_f, given as stderr columns.

Reported per kind: how often identify chooses the friction model; p within 0.2 mm; p and f_cp
within 2 stated standard errors (or on the right side of a one-sided bound); the round trip.

Run from the repository root (about 4 minutes for 2 x 60 campaigns)::

    python reports/coverage/independent_friction.py [N_CAMPAIGNS] [SEED]

writes ``reports/coverage/independent_friction.json``.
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

sys.path.insert(0, str(Path(__file__).parent))
from independent_physics import simulate, wilson

OUT = Path(__file__).with_name("independent_friction.json")


def draw(n: int, rng: np.random.Generator, mixed: bool) -> list[dict[str, Any]]:
    rows = []
    for c in range(n):
        k_i = 10 ** rng.uniform(math.log10(5e4), 6.0)
        b_i = rng.uniform(1.0, 20.0)
        m_c, m_t, m_pt = rng.uniform(18, 26), rng.uniform(12, 18), rng.uniform(0.002, 0.01)
        for s in range(2):
            k = round(float(rng.uniform(100, 400)), 3)
            p = 0.0 if rng.random() < 0.15 else float(rng.uniform(0, 3e-3))
            f = float(rng.uniform(0.02, 0.12))
            b = float(rng.uniform(0.5, 3.0)) if mixed else 0.0
            for u0 in np.sort(rng.uniform(0.01, 0.05, 3)):
                rows.append(dict(c=c, s=s, k=k, p=p, b=b, f=f, u0=float(u0), k_i=k_i, b_i=b_i,
                                 m_c=m_c, m_t=m_t, m_pt=m_pt))  # fmt: skip
    return rows


def covered(est: Any, truth: float) -> bool:
    if est.status == "identified" and est.stderr:
        return bool(abs(est.value - truth) < 2 * est.stderr)
    if est.status == "bound" and est.bound is not None:
        return bool(truth <= est.bound if est.bound_side == "upper" else truth >= est.bound)
    return False


def study(n: int, rng: np.random.Generator, mixed: bool) -> dict[str, Any]:
    from dockfit.campaign import campaign_from_rows
    from dockfit.identification import identify_campaign

    rows = draw(n, rng, mixed)
    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    t_imp, u_rel_f = simulate(col["m_c"], col["m_t"], col["m_pt"], col["k"], col["p"], col["b"],
                              col["u0"], col["k_i"], col["b_i"], f_cp=col["f"])  # fmt: skip
    se_t, se_u = 2e-3, 2e-4
    t_n = t_imp + rng.normal(0, se_t, t_imp.size)
    u_n = u_rel_f + rng.normal(0, se_u, u_rel_f.size)
    fric = 0
    p02, p_cov, f_cov, z_f, rt_t, rt_u = [], [], [], [], [], []
    for c in range(n):
        idx = [i for i, r in enumerate(rows) if r["c"] == c]
        camp = [dict(case=f"S{rows[i]['s']}-{j}", m_c=rows[i]["m_c"], m_t=rows[i]["m_t"],
                     m_pt=rows[i]["m_pt"], k_cp=rows[i]["k"], u_rel_0=rows[i]["u0"],
                     t_imp=t_n[i], u_rel_f=u_n[i], t_imp_stderr=se_t, u_rel_f_stderr=se_u)
                for j, i in enumerate(idx)]  # fmt: skip
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify_campaign(campaign_from_rows(camp), cv=False, progress=False)
        is_f = res.loss_model is not None and res.loss_model.selected == "friction"
        fric += is_f
        rt_t.append(res.round_trip["t_imp"].n_within_2_sigma / max(res.round_trip["t_imp"].n, 1))
        rt_u.append(
            res.round_trip["u_rel_f"].n_within_2_sigma / max(res.round_trip["u_rel_f"].n, 1)
        )
        for sp in res.springs:
            tr = next(rows[i] for i in idx if rows[i]["k"] == sp.k_cp_nominal)
            p02.append(sp.p.value is not None and abs(sp.p.value - tr["p"]) < 2e-4)
            p_cov.append(covered(sp.p, tr["p"]))
            if is_f and sp.f_cp is not None:
                f_cov.append(covered(sp.f_cp, tr["f"]))
                if sp.f_cp.status == "identified" and sp.f_cp.stderr:
                    z_f.append((sp.f_cp.value - tr["f"]) / sp.f_cp.stderr)

    def rate(xs: list[bool]) -> dict[str, Any]:
        k, m = int(sum(xs)), len(xs)
        lo, hi = wilson(k, m) if m else (math.nan, math.nan)
        return {"rate": k / m if m else None, "n": m, "wilson_95": [round(lo, 4), round(hi, 4)]}

    return {
        "campaigns": n,
        "friction_chosen": fric,
        "p_within_0.2mm": rate(p02),
        "p_within_2_sigma_or_bound": rate(p_cov),
        "f_cp_within_2_sigma_or_bound": rate(f_cov),
        "f_cp_z_mean": round(float(np.mean(z_f)), 3) if z_f else None,
        "f_cp_z_sd": round(float(np.std(z_f)), 3) if z_f else None,
        "round_trip_t_imp_within_2_sigma": round(float(np.mean(rt_t)), 4),
        "round_trip_u_rel_f_within_2_sigma": round(float(np.mean(rt_u)), 4),
    }


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 60
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    out: dict[str, Any] = {"seed": seed, "noise": "2 ms on t_imp, 0.2 mm/s on u_rel_f (given)"}
    for kind, mixed in (("friction", False), ("mixed", True)):
        out[kind] = study(n, rng, mixed)
        print(kind, json.dumps(out[kind]), flush=True)
    out["seconds"] = round(time.perf_counter() - t0, 1)
    tmp = OUT.with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    tmp.replace(OUT)


if __name__ == "__main__":
    main()
