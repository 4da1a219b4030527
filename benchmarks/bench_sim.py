"""Benchmark: ``dockfit sweep`` (vectorised exact solver) against a plain ``solve_ivp`` LSODA.

Grid: 31 stiffnesses (130-400 N/m) x 41 u0 (15-40 mm/s) = 1271 points, paper masses
(m_c = 23 kg, m_t = 15.1 kg, m_pt = 3 g), default contact (k_i = 1e5 N/m, b_i = 5 % of
eq. 21), in both modes:

* impedance: ``k_c`` swept, eq. 12 gains (b_c from eq. 20);
* passive: the paper's hardware, a pretensioned spring (p = 2 mm) with ``k_cp`` swept
  (b_c from eq. 20 with k_cp), tip on its stop until the contact force lifts it.

The baseline is what one would write without the exact solver: one ``solve_ivp`` call per
point with ``method="LSODA", max_step=1e-4`` on the unilateral Kelvin-Voigt right-hand side
(``F_i = max(0, k_i delta + b_i delta')`` for ``delta > 0``), integrated over 1.5 slow
half-periods; in passive mode the pretension stop is a stiff one-sided penalty (1e6 N/m,
critically damped on the tip) under the preloaded spring. ``t_imp`` is the span of the
steps with ``F_i > 0`` and ``u_rel_f`` the momentum-based separation speed at the end.
Because it takes tens of milliseconds per point, it is timed on a random sample of points
(``--sample``, default 40 per mode) and scaled per point to the 1271; the output says so.
Everything runs in this process, on one core, in the same run.

Run: ``python benchmarks/bench_sim.py [--sample 40] [--seed 0] [--mode both] [--cli]``
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

M_C, M_T, M_PT = 23.0, 15.1, 0.003
K_I = 1e5
B_I_FRAC = 0.05
P = 0.002
K_STOP = 1e6
TARGET = 1000.0


def baseline_point(
    k: float, u0: float, mode: str, *, p: float = P, b_c: float | None = None
) -> tuple[float, float]:
    """One plain LSODA run; returns (t_imp s, u_rel_f m/s)."""
    from scipy.integrate import solve_ivp

    mu = M_C * M_T / (M_C + M_T)
    if b_c is None:
        b_c = 2.0 * math.sqrt(M_PT * k)
    b_i = B_I_FRAC * 2.0 * math.sqrt(mu * K_I)
    b_stop = 2.0 * math.sqrt(M_PT * K_STOP)
    pre = mode == "passive"

    def rhs(t: float, y: np.ndarray) -> list[float]:
        xc, vc, xp, vp, xt, vt = y
        d = xp - xt
        Fi = max(0.0, K_I * d + b_i * (vp - vt)) if d > 0 else 0.0
        s, sd = xc - xp, vc - vp
        if pre:
            # preloaded spring; the stop pushes back when the tip would pass it (s < 0)
            Fc = k * (s + p) + b_c * sd
            if s < 0:
                Fc += K_STOP * s + b_stop * sd
        else:
            Fc = k * s + b_c * sd
        return [vc, -Fc / M_C, vp, (Fc - Fi) / M_PT, vt, Fi / M_T]

    T = 1.5 * math.pi * math.sqrt(mu / k)
    y0 = [0.0, u0, 0.0, u0, 0.0, 0.0]
    if pre:  # at rest on the stop: the preload compresses it by k p / K_STOP
        y0[0] = -k * p / (K_STOP + k)
    sol = solve_ivp(rhs, (0.0, T), y0, method="LSODA", max_step=1e-4, rtol=1e-6, atol=1e-10)
    y = sol.y
    d = y[2] - y[4]
    F = np.where(d > 0, np.maximum(0.0, K_I * d + b_i * (y[3] - y[5])), 0.0)
    on = np.flatnonzero(F > 0)
    t_imp = float(sol.t[on[-1]] - sol.t[0]) if on.size else 0.0
    vcm = (M_C * y[1, -1] + M_PT * y[3, -1]) / (M_C + M_PT)
    return t_imp, float(y[5, -1] - vcm)


def bench_mode(mode: str, sample: int, seed: int) -> tuple[float, float, float, float, int]:
    """Time the sweep and the baseline in one mode; returns (ratio, t_sweep, errs, n_fb)."""
    from dockfit.params import Params
    from dockfit.sim import sweep

    ks = np.linspace(130.0, 400.0, 31)
    u0 = np.linspace(0.015, 0.040, 41)
    base = Params(m_c=M_C, m_t=M_T, m_pt=M_PT, k_i=K_I, b_i_frac=B_I_FRAC)
    name = "k_c"
    if mode == "passive":
        base = base.merged({"p": P})
        name = "k_cp"
    n = ks.size * u0.size
    sweep(base, {name: ks[:2], "u0": u0[:2]}, mode=mode)  # warm-up (imports)
    times = []
    for _ in range(3):  # best of three: the machine is shared
        t0 = time.perf_counter()
        df = sweep(base, {name: ks, "u0": u0}, mode=mode, workers=1)
        times.append(time.perf_counter() - t0)
    t_exact = min(times)
    assert len(df) == n and not df["t_imp"].isna().any()

    rng = np.random.default_rng(seed)
    idx = rng.choice(n, size=min(sample, n), replace=False)
    baseline_point(200.0, 0.02, mode)  # warm-up
    errs_t, errs_u = [], []
    t0 = time.perf_counter()
    for i in idx:
        row = df.iloc[int(i)]
        t_b, u_b = baseline_point(float(row[name]), float(row["u0"]), mode)
        errs_t.append(abs(t_b - row["t_imp"]) / row["t_imp"])
        errs_u.append(abs(u_b - row["u_rel_f"]) / row["u_rel_f"])
    t_base_sample = time.perf_counter() - t0
    per_point = t_base_sample / idx.size
    t_base = per_point * n
    ratio = t_base / t_exact
    print(f"[{mode}] grid: {ks.size} {name} (130-400 N/m) x {u0.size} u0 (15-40 mm/s) = {n} "
          f"points{', p = 2 mm' if mode == 'passive' else ''}, paper masses; "
          f"{int((df['n_contacts'] > 1).sum())} points with repeated contacts")  # fmt: skip
    print(f"[{mode}] dockfit sweep (vectorised exact, 1 process, best of 3): {t_exact:.3f} s "
          f"({t_exact / n * 1e6:.1f} us/point)")  # fmt: skip
    print(
        f"[{mode}] solve_ivp LSODA max_step=1e-4: timed on a random sample of {idx.size} points "
        f"(seed {seed}): {t_base_sample:.2f} s = {per_point * 1e3:.1f} ms/point, "
        f"scaled to {n} points: {t_base:.1f} s"
    )
    print(f"[{mode}] speed-up: {ratio:.0f}x  (target >= {TARGET:.0f}x)")
    print(
        f"[{mode}] agreement on the sampled points: t_imp max rel. diff "
        f"{max(errs_t) * 100:.3g} %, u_rel_f max rel. diff {max(errs_u) * 100:.3g} % "
        "(the baseline's own error: max_step, rtol 1e-6"
        + (", and its penalty stop)" if mode == "passive" else ")")
    )
    return ratio, t_exact, max(errs_t), max(errs_u), n


def bench_friction() -> float:
    """The passive spring A grid with the guide's Coulomb friction against the viscous damper.

    Same grid, same process, best of three each: p = 0.82 mm, either ``b_c = 0, f_cp =
    0.062 N`` (identify's friction model of spring A) or ``b_c = 2.98 N·s/m`` (its viscous
    model). Returns friction time / viscous time.
    """
    from dockfit.params import Params
    from dockfit.sim import sweep

    ks = np.linspace(130.0, 400.0, 31)
    u0 = np.linspace(0.015, 0.040, 41)
    base = Params(m_c=M_C, m_t=M_T, m_pt=M_PT, k_i=K_I, b_i_frac=B_I_FRAC, p=0.00082)
    cases = {"viscous": base.merged({"b_c": 2.98}),
             "friction": base.merged({"b_c": 0.0, "f_cp": 0.062})}  # fmt: skip
    best: dict[str, float] = {}
    for name, prm in cases.items():
        sweep(prm, {"k_cp": ks[:2], "u0": u0[:2]}, mode="passive")  # warm-up
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            df = sweep(prm, {"k_cp": ks, "u0": u0}, mode="passive", workers=1)
            times.append(time.perf_counter() - t0)
        best[name] = min(times)
        assert not df["t_imp"].isna().any()
    n = ks.size * u0.size
    ratio = best["friction"] / best["viscous"]
    print(f"[friction] passive grid {n} points, p = 0.82 mm: viscous b_c = 2.98 "
          f"{best['viscous']:.3f} s, friction f_cp = 0.062 N {best['friction']:.3f} s "
          f"-> friction / viscous time {ratio:.2f}x (target <= 3x)")  # fmt: skip
    return ratio


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=40, help="baseline points timed per mode")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mode", choices=("both", "impedance", "passive"), default="both")
    ap.add_argument("--cli", action="store_true", help="also time the dockfit sweep command")
    ap.add_argument("--friction", action="store_true", help="only the friction/viscous ratio")
    a = ap.parse_args()
    modes = ("impedance", "passive") if a.mode == "both" else (a.mode,)
    ok = True
    fr = bench_friction()
    ok &= fr <= 3.0
    if a.friction:
        print("PASS" if ok else "FAIL")
        return 0 if ok else 1
    for mode in modes:
        ratio, _t, e_t, e_u, _n = bench_mode(mode, a.sample, a.seed)
        tol_t, tol_u = (0.015, 0.005) if mode == "impedance" else (0.05, 0.05)
        ok &= ratio >= TARGET and e_t < tol_t and e_u < tol_u
    if a.cli:
        with tempfile.TemporaryDirectory() as td:
            out = Path(td) / "s.csv"
            cmd = [sys.executable, "-m", "dockfit", "sweep", "--m-c", str(M_C), "--m-t", str(M_T),
                   "--m-pt", str(M_PT), "--vary", "k_c=130:400:31", "--vary", "u0=0.015:0.04:41",
                   "--workers", "1", "--csv", str(out), "--quiet"]  # fmt: skip
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True)
            t_cli = time.perf_counter() - t0
        print(
            f"dockfit sweep command (informational; includes ~1 s of interpreter and library "
            f"start-up and the CSV write): {t_cli:.2f} s"
        )
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
