"""Probes with guide friction, recorded through MCAP, analysed and identified end to end.

The main study of ``identify_coverage.py`` with the losses of the probe in its guide's Coulomb
friction instead of a damper: N campaigns of 2 springs x 3 closing speeds written by the testbed
twin (``record_twin_campaign``, as ``dockfit simulate --mode passive --f-cp F --record`` writes
them), each run analysed by ``analyze`` and the campaign identified with ``--loss-model auto``.
Truth per spring: k_cp 100-400 N/m, p 0-3 mm (15 % none), u0 10-50 mm/s (``random_design``),
f_cp 0.02-0.12 N, no damper (b_c = 0).

Reported: how often identify chooses friction; p within 0.2 mm and within 2 sigma (or on the
right side of a one-sided bound); f_cp within 2 sigma; analyze's t_imp error against the twin's
truth (its pulse model is the viscous preloaded spring's, so a friction pulse is a model error
for it); and the same identification with analyze's t_imp replaced by the truth plus Gaussian
noise of analyze's stated standard error (a control that isolates analyze's share).

Run from the repository root (about 10 s per campaign)::

    python reports/coverage/friction_mcap.py [N_CAMPAIGNS]

writes ``reports/coverage/friction_mcap.json``.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from identify_coverage import D, _with_true_t_imp, covered, frac, wilson

from dockfit._atomic import atomic_write_text
from dockfit.identification import identify_campaign
from dockfit.pipeline.manifest import load_campaign
from dockfit.twin.campaign import random_design, record_twin_campaign
from dockfit.twin.recording import ApproachConfig

OUT = Path(__file__).with_name("friction_mcap.json")


def _spring_rows(res: Any, p_true: dict, f_true: dict, seed: int) -> list[dict[str, Any]]:
    rows = []
    for s in res.springs:
        k = s.k_cp_nominal
        rows.append(
            {
                "seed": seed,
                "k_cp": k,
                "p_true": p_true[k],
                "f_cp_true": f_true[k],
                "loss_model": res.loss_model.selected,
                "p": s.p.value,
                "p_stderr": s.p.stderr,
                "p_status": s.p.status,
                "p_covered": covered(s.p, p_true[k]),
                "p_within_0.2mm": s.p.value is not None and abs(s.p.value - p_true[k]) < 2e-4,
                "f_cp": s.f_cp.value,
                "f_cp_stderr": s.f_cp.stderr,
                "f_cp_covered": covered(s.f_cp, f_true[k])
                if res.loss_model.selected == "friction"
                else None,
            }
        )
    return rows


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    pc = [bool(r["p_covered"]) for r in rows]
    fc = [bool(r["f_cp_covered"]) for r in rows if r["f_cp_covered"] is not None]
    zp = [
        (r["p"] - r["p_true"]) / r["p_stderr"]
        for r in rows
        if r["p_status"] == "identified" and r["p_stderr"]
    ]
    zf = [
        (r["f_cp"] - r["f_cp_true"]) / r["f_cp_stderr"]
        for r in rows
        if r["f_cp_covered"] is not None and r["f_cp_stderr"]
    ]
    return {
        "springs": len(rows),
        "friction_selected": sum(r["loss_model"] == "friction" for r in rows),
        "p_within_0.2mm": frac([bool(r["p_within_0.2mm"]) for r in rows]),
        "p_within_2_sigma_or_bound": frac(pc),
        "p_within_2_sigma_or_bound_95ci": wilson(pc),
        "p_z_mean": float(np.mean(zp)) if zp else None,
        "p_z_sd": float(np.std(zp)) if zp else None,
        "f_cp_within_2_sigma": frac(fc),
        "f_cp_within_2_sigma_95ci": wilson(fc),
        "f_cp_z_mean": float(np.mean(zf)) if zf else None,
        "f_cp_z_sd": float(np.std(zf)) if zf else None,
    }


def main(n: int) -> dict[str, Any]:
    t_start = time.time()
    rows: list[dict[str, Any]] = []
    control: list[dict[str, Any]] = []
    err_t: list[float] = []
    z_t: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(n):
            rng = np.random.default_rng(5000 + seed)
            design, p_true, _ = random_design(rng)
            f_true = {k: float(rng.uniform(0.02, 0.12)) for k in p_true}
            t0 = time.perf_counter()
            tc = record_twin_campaign(
                Path(tmp) / f"c{seed}", design=design, p=p_true, b_c={k: 0.0 for k in p_true},
                d_dc=D, seed=1000 * seed + 7, f_cp=f_true, approach=ApproachConfig(duration_s=8.0),
            )  # fmt: skip
            camp = load_campaign(tc.manifest, progress=False)
            res = identify_campaign(camp, cv=False)
            for case, tr in tc.truth.items():
                row = camp.row(case)
                err_t.append(row["t_imp"] - tr["t_imp"])
                z_t.append((row["t_imp"] - tr["t_imp"]) / row["t_imp_stderr"])
            rows += _spring_rows(res, p_true, f_true, seed)
            ctl = identify_campaign(
                _with_true_t_imp(camp, tc.truth, np.random.default_rng(seed)), cv=False
            )
            control += _spring_rows(ctl, p_true, f_true, seed)
            print(
                f"campaign {seed + 1}/{n}: {time.perf_counter() - t0:.1f} s "
                + json.dumps(rows[-len(res.springs) :]),
                file=sys.stderr,
            )
    zt = np.abs(np.asarray(z_t))
    out = {
        "campaigns": n,
        "design": "2 springs x 3 speeds; k_cp 100-400 N/m, p 0-3 mm (15 % none), u0 10-50 mm/s, "
        "f_cp 0.02-0.12 N, b_c 0; recorded through MCAP (testbed twin), analysed, identified "
        "(loss model auto)",
        "all": _summary(rows),
        "control_true_t_imp": _summary(control),
        "analyze_vs_truth": {
            "cases": len(err_t),
            "t_imp_mean_error_ms": 1e3 * float(np.mean(err_t)),
            "t_imp_median_error_ms": 1e3 * float(np.median(err_t)),
            "t_imp_rms_error_ms": 1e3 * float(np.sqrt(np.mean(np.square(err_t)))),
            "t_imp_within_2_stderr": float(np.mean(zt < 2)),
            "t_imp_z_mean": float(np.mean(z_t)),
        },
        "springs": rows,
        "seconds": round(time.time() - t_start, 1),
    }
    atomic_write_text(OUT, json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    result = main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
    print(json.dumps({k: v for k, v in result.items() if k != "springs"}, indent=1))
