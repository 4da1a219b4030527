"""Coverage of dockfit's identification on twin campaigns with known truth.

Run from the repository root (takes a few minutes):

    python reports/coverage/identify_coverage.py [N_SEEDS]

Writes ``reports/coverage/coverage.json``: for each scenario the fraction of estimates within
2 (and 1) reported standard errors of the truth, the planted-outlier detection rate and the
false-flag rate on clean campaigns. Truth: the paper's 11-case design, p = 2 / 1 / 1.2 mm and
b = 3 / 6 / 5 N s/m for springs k_cp = 130 / 220 / 270 N/m, d_dc = 10.3 mm; noise
sigma(t_imp) = 10 ms, sigma(u_rel_f) = 0.5 mm/s, sigma(t_tot) = 20 ms.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from dockfit._atomic import atomic_write_text
from dockfit.identify import identify_campaign, make_twin_campaign

P = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0012}
B = {130.0: 3.0, 220.0: 6.0, 270.0: 5.0}
D = 0.0103


def scenario(n: int, **kw: object) -> dict[str, object]:
    z: dict[str, list[float]] = {"p": [], "b": [], "d_dc": []}
    flags = cases = 0
    for seed in range(n):
        c = make_twin_campaign(p=P, b=B, d_dc=D, seed=seed, **kw)  # type: ignore[arg-type]
        r = identify_campaign(c, cv=False)
        for s in r.springs:
            k = s["k_cp_nominal"]
            z["p"].append(abs(s["p"] - P[k]) / s["p_stderr"] if s["p_stderr"] else np.inf)
            z["b"].append(abs(s["b"] - B[k]) / s["b_stderr"] if s["b_stderr"] else np.inf)
        z["d_dc"].append(abs(r.d_dc - D) / r.d_dc_stderr if r.d_dc_stderr else np.inf)
        flags += sum(x["outlier"] for x in r.cases)
        cases += len(r.cases)
    out: dict[str, object] = {"seeds": n}
    for k, v in z.items():
        a = np.asarray(v)
        out[k] = {"within_2_sigma": float(np.mean(a < 2)), "within_1_sigma": float(np.mean(a < 1)), "n": int(a.size)}
    out["false_flag_rate"] = flags / cases
    return out


def outliers(n: int) -> dict[str, object]:
    res: dict[str, object] = {}
    for case, f in (("A-1", 0.85), ("B-2", 1.2), ("C-2", 1.15), ("E", 1.25)):
        for ws in (True, False):
            hit = 0
            for seed in range(n):
                c = make_twin_campaign(p=P, b=B, d_dc=D, seed=1000 + seed, outliers={case: f}, with_stderr=ws)
                r = identify_campaign(c, cv=False)
                hit += any(x["case"] == case and x["outlier"] for x in r.cases)
            res[f"{case} t_imp x{f} ({'stderr' if ws else 'scatter'})"] = hit / n
    return res


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 150
    t0 = time.time()
    out = {
        "closed_form_with_stderr": scenario(n, with_stderr=True),
        "closed_form_scale_from_scatter": scenario(n, with_stderr=False),
        "exact_simulator_with_stderr": scenario(max(n // 4, 10), with_stderr=True, simulator=True),
        "planted_outlier_detection_rate": outliers(max(n // 5, 10)),
    }
    out["seconds"] = round(time.time() - t0, 1)
    path = Path(__file__).with_name("coverage.json")
    atomic_write_text(path, json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
