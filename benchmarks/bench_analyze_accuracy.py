"""Accuracy and standard-error coverage of ``dockfit.analyze`` on random testbed twins.

Draws N twin runs across the range of issue 3 (k_cp 130-400 N/m, u0 15-40 mm/s, m_c 19-23
kg, m_t 15-17.2 kg, linear and pretensioned springs p = 0-5 mm, mocap 480/960 Hz with
0.1-0.5 mm noise, F/T 1/2/7 kHz with 0.005-0.05 N noise, random yaw or full 3-D frame
rotations, Target drift up to 3 mm/s), analyses each and prints, per quantity, the
fraction of runs with |estimate - truth| < 1 and 2 standard errors, the largest |z|, the
runs outside the acceptance tolerances (velocities 1 % or 0.1 mm/s, t_imp 2 %, impact
start 10 ms, t_tot 3 %) and the mean |t_imp error| of the model fit against the threshold
method.

Usage::

    python benchmarks/bench_analyze_accuracy.py [--seed 1] [--n 50] [--mcap] [--json OUT]

``--mcap`` writes every run to MCAP and reads it back with ``open_recording`` (slower; the
default analyses the twin's arrays in memory, untracked samples included as NaN).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dockfit.analysis import analyze
from dockfit.io.mcap_writer import write_mcap
from dockfit.io.recording import Recording
from dockfit.params import Params
from dockfit.sim.twin import (
    ApproachConfig,
    ForceSensorConfig,
    LabFrame,
    MocapConfig,
    make_twin,
)

KEYS = (
    "xdot_c_0",
    "xdot_c_f",
    "xdot_t_0",
    "xdot_t_f",
    "u_rel_0",
    "u_rel_f",
    "restitution",
    "t_imp",
    "t_tot",
    "impact_start_ns",
)
VEL = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f")


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def draw(rng: np.random.Generator) -> tuple[Params, float, dict]:
    k = float(rng.uniform(130, 400))
    p = float(rng.choice([0, 0, 0.001, 0.002, 0.003, 0.005]))
    params = Params(
        m_c=float(rng.uniform(19, 23)),
        m_t=float(rng.uniform(15, 17.2)),
        m_pt=0.003,
        k_cp=k,
        p=p,
        d_dc=float(rng.uniform(0.01, 0.04)),
        t_d=1.5,
    )
    u0 = float(rng.uniform(0.015, 0.04))
    # drawn in this order (the runs depend on it)
    seed = int(rng.integers(1_000_000))
    mocap_hz = float(rng.choice([480, 960]))
    ft_hz = float(rng.choice([1000, 2000, 7000]))
    duration_s = float(rng.uniform(10, 20))
    mocap_noise_m = float(rng.uniform(0.1e-3, 0.5e-3))
    ft_noise_n = float(rng.uniform(0.005, 0.05))
    target_drift_mps = float(rng.uniform(-3e-3, 3e-3))
    rotation = random_rotation(rng) if rng.random() < 0.3 else None
    ft_sign = int(rng.choice([-1, 1]))
    kw = dict(
        seed=seed,
        mocap=MocapConfig(rate_hz=mocap_hz, noise_m=mocap_noise_m),
        ft=ForceSensorConfig(rate_hz=ft_hz, noise_n=ft_noise_n, sign=ft_sign),
        frame=LabFrame(rotation=rotation),
        approach=ApproachConfig(duration_s=duration_s, target_drift_mps=target_drift_mps),
    )
    return params, u0, kw


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--mcap", action="store_true", help="go through MCAP files")
    ap.add_argument("--json", type=Path, default=None, help="write the summary as JSON")
    args = ap.parse_args(argv)

    from dockfit.io import open_recording

    rng = np.random.default_rng(args.seed)
    z: dict[str, list[float]] = {k: [] for k in KEYS}
    bad: list[str] = []
    e_model: list[float] = []
    e_thr: list[float] = []
    s_model: list[float] = []
    s_thr: list[float] = []
    t_an: list[float] = []
    tmp = tempfile.TemporaryDirectory()
    for i in range(args.n):
        params, u0, kw = draw(rng)
        tw = make_twin(params, u0, **kw)
        truth = tw.truth
        if args.mcap:
            rec = open_recording(str(write_mcap(tw, Path(tmp.name) / f"r{i}.mcap")))
        else:
            rec = Recording(tw.chaser, tw.target, tw.wrench, params=params)
        t0 = time.perf_counter()
        d = analyze(rec).to_dict()
        t_an.append(time.perf_counter() - t0)
        for k in KEYS:
            z[k].append((d[k] - truth[k]) / d["stderr"][k])
        why = []
        for k in VEL:
            if abs(d[k] - truth[k]) > max(0.01 * abs(truth[k]), 1e-4):
                why.append(f"{k} {1e3 * (d[k] - truth[k]):+.3f} mm/s")
        if abs(d["t_imp"] - truth["t_imp"]) > 0.02 * truth["t_imp"]:
            why.append(f"t_imp {1e3 * (d['t_imp'] - truth['t_imp']):+.1f} ms")
        if abs(d["impact_start_ns"] - truth["impact_start_ns"]) > 10e6:
            why.append(f"start {(d['impact_start_ns'] - truth['impact_start_ns']) / 1e6:+.1f} ms")
        if abs(d["t_tot"] - truth["t_tot"]) > 0.03 * truth["t_tot"]:
            why.append(f"t_tot {1e3 * (d['t_tot'] - truth['t_tot']):+.1f} ms")
        if why:
            bad.append(
                f"run {i} (p={params.p}, k_cp={params.k_cp:.0f}, u0={u0 * 1e3:.1f} mm/s, "
                f"F/T {tw.ft_rate_hz:.0f} Hz): " + "; ".join(why)
            )
        e_model.append(abs(d["t_imp"] - truth["t_imp"]))
        e_thr.append(abs(d["t_imp_threshold"] - truth["t_imp"]))
        s_model.append(abs(d["impact_start_ns"] - truth["impact_start_ns"]) * 1e-9)
        s_thr.append(abs(d["impact"]["threshold_start_ns"] - truth["impact_start_ns"]) * 1e-9)
    summary: dict = {"seed": args.seed, "n": args.n, "mcap": args.mcap, "quantities": {}}
    print(f"{args.n} twin runs (seed {args.seed}{', via MCAP' if args.mcap else ''})")
    print(f"{'quantity':16s} {'|z|<1':>6s} {'|z|<2':>6s} {'max|z|':>7s}")
    allz = []
    for k in KEYS:
        a = np.abs(np.array(z[k]))
        allz.extend(a.tolist())
        summary["quantities"][k] = {
            "cov1": float(np.mean(a < 1)),
            "cov2": float(np.mean(a < 2)),
            "max_abs_z": float(a.max()),
        }
        print(f"{k:16s} {np.mean(a < 1):6.2f} {np.mean(a < 2):6.2f} {a.max():7.1f}")
    allz_a = np.array(allz)
    summary["cov2_all"] = float(np.mean(allz_a < 2))
    summary["cov1_all"] = float(np.mean(allz_a < 1))
    print(
        f"{'all':16s} {np.mean(allz_a < 1):6.2f} {np.mean(allz_a < 2):6.2f}"
        f"   (Gaussian: 0.68, 0.95)"
    )
    summary.update(
        t_imp_err_model_ms=1e3 * float(np.mean(e_model)),
        t_imp_err_threshold_ms=1e3 * float(np.mean(e_thr)),
        start_err_model_ms=1e3 * float(np.mean(s_model)),
        start_err_threshold_ms=1e3 * float(np.mean(s_thr)),
        analyze_s_median=float(np.median(t_an)),
        outside_tolerance=bad,
    )
    print(
        f"mean |t_imp error|: model {summary['t_imp_err_model_ms']:.3f} ms, threshold "
        f"{summary['t_imp_err_threshold_ms']:.3f} ms; mean |start error|: model "
        f"{summary['start_err_model_ms']:.3f} ms, threshold {summary['start_err_threshold_ms']:.3f} ms"
    )
    print(f"median analyze() time {summary['analyze_s_median'] * 1e3:.0f} ms")
    print(f"runs outside the acceptance tolerances: {len(bad)}")
    for b in bad:
        print("  " + b)
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
