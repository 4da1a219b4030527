"""Coverage of dockfit's identification on twin campaigns with known truth.

Run from the repository root:

    python reports/coverage/identify_coverage.py [N_CAMPAIGNS] [--csv-seeds N]

Writes ``reports/coverage/coverage.json``.

Main study (``mcap``): N campaigns recorded through MCAP the way ``dockfit simulate --mode passive
--record`` writes them (``dockfit.twin.campaign.record_twin_campaign``: the testbed twin with
mocap and F/T noise, dropouts, clock jitter), analysed run by run (``analyze``) through a campaign
manifest and identified (``identify_campaign``). Each campaign: 2 springs x 3 closing speeds, the
truth drawn uniformly (``random_design``): k_cp 100-400 N/m, p 0-3 mm (15 % of springs without
pretension), u0 10-50 mm/s, b_c 0.5-6 N s/m; m_c 23 kg, m_t 15.1 kg, m_pt 3 g, d_dc 10.3 mm.
Reported: the fraction of springs whose p is within 0.2 mm of the truth, and within 2 reported
standard errors (or, at a bound, on the right side of the one-sided 95 % bound), the same for
b_c and d_dc, split by the size of p; analyze's own t_imp / u_rel_f errors against the twin's
truth (what the identification receives); and a control: the same campaigns with analyze's
t_imp replaced by the truth plus Gaussian noise of analyze's stated standard error.

CSV-level scenarios (``csv_*``): the paper's 11-case design with the simulator's values plus
Gaussian noise (10 ms on t_imp, 0.5 mm/s on u_rel_f, 20 ms on t_tot), with and without the
stderr columns, and planted t_imp outliers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dockfit._atomic import atomic_write_text
from dockfit.identification import identify_campaign
from dockfit.pipeline.manifest import load_campaign
from dockfit.twin.campaign import make_twin_campaign, random_design, record_twin_campaign
from dockfit.twin.recording import ApproachConfig

P = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0012}
B = {130.0: 3.0, 220.0: 6.0, 270.0: 5.0}
D = 0.0103


def covered(est, truth: float, k: float = 2.0) -> bool:
    if est.status == "identified":
        return abs(est.value - truth) < k * est.stderr
    if est.status == "bound" and est.bound is not None:
        return truth <= est.bound if est.bound_side == "upper" else truth >= est.bound
    return False


def frac(xs: list[bool]) -> float | None:
    return float(np.mean(xs)) if xs else None


def wilson(xs: list[bool], z: float = 1.96) -> list[float] | None:
    """95 % Wilson interval of a rate (the binomial uncertainty of a coverage)."""
    n = len(xs)
    if n == 0:
        return None
    p = float(np.mean(xs))
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [c - h, c + h]


#: Nominal rate of |estimate - truth| < 2 sigma.
NOMINAL = math.erf(2 / math.sqrt(2))


def _with_true_t_imp(camp, truth: dict[str, dict[str, object]], rng: np.random.Generator):
    """The same campaign with analyze's t_imp replaced by the truth plus N(0, its stderr)."""
    from dockfit.campaign import campaign_from_rows

    t = camp.table.copy()
    for i, case in enumerate(t["case"]):
        se = float(t.loc[i, "t_imp_stderr"])
        t.loc[i, "t_imp"] = float(truth[case]["t_imp"]) + rng.normal(0.0, se)
    return campaign_from_rows(t.to_dict("records"))


def mcap_study(n: int, duration_s: float) -> dict[str, object]:
    rows = []
    control = []
    meas: dict[str, list[float]] = {"t_imp": [], "u_rel_f": []}
    err_t: list[float] = []
    se_t: list[float] = []
    d_cov = []
    t_total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(n):
            rng = np.random.default_rng(seed)
            design, p_true, b_true = random_design(rng)
            t0 = time.perf_counter()
            tc = record_twin_campaign(
                Path(tmp) / f"c{seed}", design=design, p=p_true, b_c=b_true, d_dc=D,
                seed=1000 * seed, approach=ApproachConfig(duration_s=duration_s),
            )  # fmt: skip
            camp = load_campaign(tc.manifest, progress=False)
            t1 = time.perf_counter()
            res = identify_campaign(camp, cv=False)
            t_total += time.perf_counter() - t1
            for c in res.cases:
                tr = tc.truth[c.case]
                row = camp.row(c.case)
                for q in meas:
                    se = row[f"{q}_stderr"]
                    meas[q].append((row[q] - tr[q]) / se if se and math.isfinite(se) else math.nan)
                err_t.append(row["t_imp"] - tr["t_imp"])
                se_t.append(row["t_imp_stderr"])
            for s in res.springs:
                k = s.k_cp_nominal
                rows.append(
                    {
                        "seed": seed,
                        "k_cp": k,
                        "p_true": p_true[k],
                        "b_c_true": b_true[k],
                        "p": s.p.value,
                        "p_stderr": s.p.stderr,
                        "p_status": s.p.status,
                        "p_bound": s.p.bound,
                        "p_covered": covered(s.p, p_true[k]),
                        "p_within_0.2mm": s.p.value is not None
                        and abs(s.p.value - p_true[k]) < 2e-4,
                        "b_c": s.b_c.value,
                        "b_c_stderr": s.b_c.stderr,
                        "b_c_status": s.b_c.status,
                        "b_c_covered": covered(s.b_c, b_true[k])
                        if res.loss_model is None or res.loss_model.selected == "viscous"
                        else None,
                        "loss_model": res.loss_model.selected if res.loss_model else "viscous",
                        "f_cp": s.f_cp.value if s.f_cp is not None else None,
                        "speeds_mm_s": [round(u * 1e3, 2) for _, _, _, kk, u in design if kk == k],
                    }
                )
            ctl = identify_campaign(
                _with_true_t_imp(camp, tc.truth, np.random.default_rng(seed)), cv=False
            )
            for s in ctl.springs:
                k = s.k_cp_nominal
                control.append(
                    {
                        "p_true": p_true[k],
                        "p_covered": covered(s.p, p_true[k]),
                        "p_within_0.2mm": s.p.value is not None
                        and abs(s.p.value - p_true[k]) < 2e-4,
                        "b_c_covered": covered(s.b_c, b_true[k])
                        if ctl.loss_model is None or ctl.loss_model.selected == "viscous"
                        else None,
                        "loss_model": ctl.loss_model.selected if ctl.loss_model else "viscous",
                        "p_status": s.p.status,
                    }
                )
            d_cov.append(
                res.d_dc is not None
                and res.d_dc_stderr is not None
                and abs(res.d_dc - D) < 2 * res.d_dc_stderr
            )
            print(
                f"campaign {seed + 1}/{n}: {time.perf_counter() - t0:.1f} s "
                + json.dumps(rows[-len(res.springs) :]),
                file=sys.stderr,
            )

    def summary(sel: list[dict[str, object]]) -> dict[str, object]:
        pc = [bool(r["p_covered"]) for r in sel]
        bc = [bool(r["b_c_covered"]) for r in sel if r["b_c_covered"] is not None]
        return {
            "springs": len(sel),
            "friction_selected": sum(r["loss_model"] == "friction" for r in sel),
            "p_within_0.2mm": frac([bool(r["p_within_0.2mm"]) for r in sel]),
            "p_within_2_sigma_or_bound": frac(pc),
            "p_within_2_sigma_or_bound_95ci": wilson(pc),
            "p_status_bound": sum(r["p_status"] == "bound" for r in sel),
            "b_c_within_2_sigma_or_bound": frac(bc),
            "b_c_within_2_sigma_or_bound_95ci": wilson(bc),
        }

    zt = np.abs(np.asarray(meas["t_imp"], dtype=float))
    zu = np.abs(np.asarray(meas["u_rel_f"], dtype=float))
    return {
        "campaigns": n,
        "design": "2 springs x 3 speeds; k_cp 100-400 N/m, p 0-3 mm (15 % none), u0 10-50 mm/s, "
        "b_c 0.5-6 N s/m; recorded through MCAP (testbed twin), analysed, identified",
        "all": summary(rows),
        "p_below_0.3mm": summary([r for r in rows if r["p_true"] < 3e-4]),
        "p_from_0.3mm": summary([r for r in rows if r["p_true"] >= 3e-4]),
        "control_true_t_imp": {
            "what": "the same campaigns, analyze's t_imp replaced by the twin's truth plus "
            "Gaussian noise of analyze's stated stderr (u_rel_0, u_rel_f as analysed)",
            "all": summary(control),
            "p_below_0.3mm": summary([r for r in control if r["p_true"] < 3e-4]),
            "p_from_0.3mm": summary([r for r in control if r["p_true"] >= 3e-4]),
        },
        "nominal_within_2_sigma": NOMINAL,
        "d_dc_within_2_sigma": frac(d_cov),
        "d_dc_within_2_sigma_95ci": wilson(d_cov),
        "analyze_vs_truth": {
            "t_imp_within_1_stderr": float(np.mean(zt[np.isfinite(zt)] < 1)),
            "t_imp_within_2_stderr": float(np.mean(zt[np.isfinite(zt)] < 2)),
            "t_imp_mean_error_ms": 1e3 * float(np.mean(err_t)),
            "t_imp_median_error_ms": 1e3 * float(np.median(err_t)),
            "t_imp_median_stderr_ms": 1e3 * float(np.median(se_t)),
            "u_rel_f_within_2_stderr": float(np.mean(zu[np.isfinite(zu)] < 2)),
            "cases": int(np.isfinite(zt).sum()),
        },
        "identify_seconds_per_campaign": t_total / max(n, 1),
        "springs": rows,
    }


def csv_scenario(n: int, **kw: object) -> dict[str, object]:
    hit: dict[str, list[bool]] = {"p": [], "b_c": [], "d_dc": []}
    flags = cases = fric = 0
    for seed in range(n):
        c = make_twin_campaign(p=P, b_c=B, d_dc=D, seed=seed, **kw)  # type: ignore[arg-type]
        r = identify_campaign(c, cv=False)
        viscous = r.loss_model is None or r.loss_model.selected == "viscous"
        fric += not viscous
        for s in r.springs:
            k = s.k_cp_nominal
            hit["p"].append(covered(s.p, P[k]))
            if viscous:
                hit["b_c"].append(covered(s.b_c, B[k]))
        hit["d_dc"].append(abs(r.d_dc - D) < 2 * r.d_dc_stderr)
        flags += sum(x.outlier for x in r.cases)
        cases += len(r.cases)
    out: dict[str, object] = {"seeds": n}
    for k, v in hit.items():
        out[k] = {"within_2_sigma": frac(v), "n": len(v)}
    out["false_flag_rate"] = flags / cases
    out["friction_selected"] = fric
    return out


def outliers(n: int) -> dict[str, object]:
    res: dict[str, object] = {}
    for case, f in (("A-1", 0.85), ("B-2", 1.2), ("C-2", 1.15), ("E", 1.25)):
        for ws in (True, False):
            hit = 0
            for seed in range(n):
                c = make_twin_campaign(
                    p=P, b_c=B, d_dc=D, seed=1000 + seed, outliers={case: f}, with_stderr=ws
                )
                r = identify_campaign(c, cv=False)
                hit += any(x.case == case and x.outlier for x in r.cases)
            res[f"{case} t_imp x{f} ({'stderr' if ws else 'scatter'})"] = hit / n
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("campaigns", nargs="?", type=int, default=100)
    ap.add_argument("--csv-seeds", type=int, default=100)
    ap.add_argument("--duration", type=float, default=12.0, help="length of each recording, s")
    args = ap.parse_args()
    t0 = time.time()
    out: dict[str, object] = {
        "mcap": mcap_study(args.campaigns, args.duration),
        "csv_simulator_with_stderr": csv_scenario(args.csv_seeds, with_stderr=True),
        "csv_simulator_scale_from_scatter": csv_scenario(args.csv_seeds, with_stderr=False),
        "csv_planted_outlier_detection_rate": outliers(max(args.csv_seeds // 5, 10)),
    }
    out["seconds"] = round(time.time() - t0, 1)
    path = Path(__file__).with_name("coverage.json")
    atomic_write_text(path, json.dumps(out, indent=1) + "\n")
    short = {
        k: (v if k != "mcap" else {kk: vv for kk, vv in v.items() if kk != "springs"})
        for k, v in out.items()
    }  # type: ignore[union-attr]
    print(json.dumps(short, indent=1))


if __name__ == "__main__":
    main()
