"""Accuracy and standard-error coverage of the force-deflection fit on random passive twins.

Draws N passive testbed twins (pretensioned or linear spring: k_cp 130-400 N/m, p 0-3 mm,
u0 15-40 mm/s, m_c 19-23 kg, m_t 15-17.2 kg, mocap 120/480/960 Hz with 0.2-0.5 mm noise,
F/T 0.5/1/2/7 kHz with 0.01-0.05 N noise, bias, cross-coupling, random yaw), analyses each
(``dockfit.analyze``) and compares ``RunAnalysis.force_deflection`` with the truth: the
preload ``P = k_cp p`` and the stiffness ``k_cp`` in series with the contact stiffness
``k_i`` (``k_cp k_i / (k_cp + k_i)``; P scales alike). It prints, for P and k, the
fraction of runs within 1 and 2 standard errors, the largest |z|, the median relative
error and standard error, and the same errors of the baseline a user would otherwise
write: the raw mocap linearly interpolated onto the F/T clock, ``numpy.gradient`` for
``y'``, ``y`` from the interpolated distance at the contact start, ordinary least squares
over the same samples.

Usage::

    python benchmarks/bench_force_deflection.py [--seed 1] [--n 60] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from dockfit.analysis import analyze
from dockfit.analysis.result import RunAnalysis
from dockfit.io.recording import Recording
from dockfit.params import DEFAULT_K_I, Params
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin


def naive_fit(res: RunAnalysis) -> tuple[float, float]:
    """P and k by interpolating the raw mocap onto the F/T stamps (the usual first try)."""
    rec = res.recording
    assert rec is not None and res.force_deflection is not None
    fd = res.force_deflection
    axis = res.approach.vector
    w = rec.wrench
    t_f = (w.t_ns - res.t_ref_ns) * 1e-9
    f = res.impact.projected(w.force_n, w.t_ns)
    pos = []
    for s in (rec.chaser, rec.target):
        ok = np.all(np.isfinite(s.position_m), axis=1)
        t = (s.t_ns[ok] - res.t_ref_ns) * 1e-9
        pos.append(np.interp(t_f, t, s.position_m[ok] @ axis))
    d = pos[0] - pos[1]
    d0 = float(np.interp(fd.contact_start, t_f, d))
    m = (t_f >= fd.fit_start) & (t_f <= fd.fit_end)
    y = d[m] - d0
    yd = np.gradient(d, t_f)[m]
    X = np.column_stack([np.ones(y.size), y, yd])
    theta, *_ = np.linalg.lstsq(X, f[m], rcond=None)
    return float(theta[0]), float(theta[1])


def one_run(i: int, rng: np.random.Generator) -> dict[str, float]:
    """One random passive twin, analysed; the fit against its truth."""
    k_cp = float(rng.uniform(130, 400))
    p = float(rng.choice([0.0, 0.001, 0.002, 0.003]))
    params = Params(
        m_c=float(rng.uniform(19, 23)),
        m_t=float(rng.uniform(15, 17.2)),
        m_pt=0.003,
        k_cp=k_cp,
        p=p,
        d_dc=0.02,
        t_d=1.5,
    )
    # drawn in this order (the runs depend on it)
    u0 = float(rng.uniform(0.015, 0.040))
    mocap_hz = float(rng.choice([120.0, 480.0, 960.0]))
    ft_hz = float(rng.choice([500.0, 1000.0, 2000.0, 7000.0]))
    mocap_noise_m = float(rng.uniform(0.2e-3, 0.5e-3))
    ft_noise_n = float(rng.uniform(0.01, 0.05))
    ft_sign = int(rng.choice([-1, 1]))
    tw = make_twin(
        params,
        u0,
        seed=10_000 + i,
        mode="passive",
        mocap=MocapConfig(rate_hz=mocap_hz, noise_m=mocap_noise_m),
        ft=ForceSensorConfig(rate_hz=ft_hz, noise_n=ft_noise_n, sign=ft_sign),
        approach=ApproachConfig(duration_s=12.0),
    )
    t0 = time.perf_counter()
    res = analyze(Recording(tw.chaser, tw.target, tw.wrench, params=params))
    elapsed = time.perf_counter() - t0
    fd = res.require_force_deflection()
    series = DEFAULT_K_I / (DEFAULT_K_I + k_cp)
    P_true, k_true = k_cp * p * series, k_cp * series
    P_naive, k_naive = naive_fit(res)
    return {
        "k_cp": k_cp,
        "p": p,
        "mocap_hz": tw.mocap_rate_hz,
        "ft_hz": tw.ft_rate_hz,
        "P": fd.preload,
        "P_se": fd.preload_stderr,
        "P_true": P_true,
        "k": fd.stiffness,
        "k_se": fd.stiffness_stderr,
        "k_true": k_true,
        "P_naive": P_naive,
        "k_naive": k_naive,
        "analyze_s": elapsed,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the study and print the table.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--json", default=None, help="write the per-run rows here")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    rows = [one_run(i, rng) for i in range(a.n)]
    print(f"{a.n} passive twins (seed {a.seed})")
    print(f"{'':10s} {'|z|<1':>6s} {'|z|<2':>6s} {'max|z|':>7s} {'med |err|':>10s} "
          f"{'med se':>8s} {'naive med |err|':>16s}")  # fmt: skip
    for q, unit, scale in (("P", "N", 1.0), ("k", "N/m", 1.0)):
        z = np.array([(r[q] - r[f"{q}_true"]) / r[f"{q}_se"] for r in rows])
        err = np.array([abs(r[q] - r[f"{q}_true"]) for r in rows]) * scale
        se = np.array([r[f"{q}_se"] for r in rows]) * scale
        naive = np.array([abs(r[f"{q}_naive"] - r[f"{q}_true"]) for r in rows]) * scale
        print(
            f"{q + ' (' + unit + ')':10s} {np.mean(np.abs(z) < 1):6.2f} {np.mean(np.abs(z) < 2):6.2f} "
            f"{np.max(np.abs(z)):7.2f} {np.median(err):10.4g} {np.median(se):8.4g} "
            f"{np.median(naive):16.4g}"
        )
    pre = [r for r in rows if r["p"] >= 0.001]
    rel_se = np.array([r["P_se"] / (r["k_cp"] * r["p"]) for r in pre])
    print(
        f"p >= 1 mm ({len(pre)} runs): sigma_P / (k_cp p) median {np.median(rel_se):.3f}, "
        f"max {np.max(rel_se):.3f}, fraction < 0.3: {np.mean(rel_se < 0.3):.2f}"
    )
    for hz in (120.0, 480.0, 960.0):
        sel = [r for r in rows if r["mocap_hz"] == hz]
        if sel:
            kr = np.array([abs(r["k"] / r["k_true"] - 1) for r in sel])
            ks = np.array([r["k_se"] / r["k_true"] for r in sel])
            kn = np.array([abs(r["k_naive"] / r["k_true"] - 1) for r in sel])
            print(
                f"mocap {hz:4.0f} Hz ({len(sel):2d} runs): |k/k_true - 1| median {np.median(kr):.3f}"
                f" (sigma_k/k median {np.median(ks):.3f}); naive {np.median(kn):.3f}"
            )
    print(f"median analyze() time {np.median([r['analyze_s'] for r in rows]) * 1e3:.0f} ms")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
