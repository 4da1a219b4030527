"""Benchmark: ``dockfit sweep`` (exact solver) against a plain ``solve_ivp`` LSODA per point.

Grid: 31 k_c (130-400 N/m) x 41 u0 (15-40 mm/s) = 1271 points, paper masses (m_c = 23 kg,
m_t = 15.1 kg, m_pt = 3 g), impedance mode with eq. 12 gains (b_c from eq. 20), default
contact (k_i = 1e5 N/m, b_i = 5 % of eq. 21).

The baseline is what one would write without the exact solver: one ``solve_ivp`` call per
point with ``method="LSODA", max_step=1e-4`` on the unilateral Kelvin–Voigt right-hand side
(``F_i = max(0, k_i delta + b_i delta')`` for ``delta > 0``), integrated over 1.5 slow
half-periods; ``t_imp`` is the span of the steps with ``F_i > 0`` and ``u_rel_f`` the
momentum-based separation speed at the end. Because it takes about a second per point, it
is timed on a random sample of points (``--sample``, default 40) and scaled per point to the
1271; the output says so. Both run in this process, one core.

Run: ``python benchmarks/bench_sim.py [--sample 40] [--seed 0] [--cli]``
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


def baseline_point(k_c: float, u0: float) -> tuple[float, float]:
    """One plain LSODA run; returns (t_imp s, u_rel_f m/s)."""
    from scipy.integrate import solve_ivp

    mu = M_C * M_T / (M_C + M_T)
    b_c = 2.0 * math.sqrt(M_PT * k_c)
    b_i = B_I_FRAC * 2.0 * math.sqrt(mu * K_I)

    def rhs(t: float, y: np.ndarray) -> list[float]:
        xc, vc, xp, vp, xt, vt = y
        d = xp - xt
        Fi = max(0.0, K_I * d + b_i * (vp - vt)) if d > 0 else 0.0
        Fc = k_c * (xc - xp) + b_c * (vc - vp)
        return [vc, -Fc / M_C, vp, (Fc - Fi) / M_PT, vt, Fi / M_T]

    T = 1.5 * math.pi * math.sqrt(mu / k_c)
    y0 = [0.0, u0, 0.0, u0, 0.0, 0.0]
    sol = solve_ivp(rhs, (0.0, T), y0, method="LSODA", max_step=1e-4, rtol=1e-6, atol=1e-10)
    y = sol.y
    d = y[2] - y[4]
    F = np.where(d > 0, np.maximum(0.0, K_I * d + b_i * (y[3] - y[5])), 0.0)
    on = np.flatnonzero(F > 0)
    t_imp = float(sol.t[on[-1]] - sol.t[0]) if on.size else 0.0
    vcm = (M_C * y[1, -1] + M_PT * y[3, -1]) / (M_C + M_PT)
    return t_imp, float(y[5, -1] - vcm)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=40, help="baseline points timed (default 40)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cli", action="store_true", help="also time the dockfit sweep command")
    a = ap.parse_args()

    from dockfit.params import Params
    from dockfit.sim import sweep

    k_c = np.linspace(130.0, 400.0, 31)
    u0 = np.linspace(0.015, 0.040, 41)
    base = Params(m_c=M_C, m_t=M_T, m_pt=M_PT, k_i=K_I, b_i_frac=B_I_FRAC)
    n = k_c.size * u0.size
    sweep(base, {"k_c": k_c[:2], "u0": u0[:2]})  # warm-up (imports)
    t0 = time.perf_counter()
    df = sweep(base, {"k_c": k_c, "u0": u0})
    t_exact = time.perf_counter() - t0
    assert len(df) == n

    rng = np.random.default_rng(a.seed)
    idx = rng.choice(n, size=min(a.sample, n), replace=False)
    baseline_point(200.0, 0.02)  # warm-up
    errs_t, errs_u = [], []
    t0 = time.perf_counter()
    for i in idx:
        row = df.iloc[int(i)]
        t_b, u_b = baseline_point(float(row["k_c"]), float(row["u0"]))
        errs_t.append(abs(t_b - row["t_imp"]) / row["t_imp"])
        errs_u.append(abs(u_b - row["u_rel_f"]) / row["u_rel_f"])
    t_base_sample = time.perf_counter() - t0
    per_point = t_base_sample / idx.size
    t_base = per_point * n
    ratio = t_base / t_exact

    print(f"grid: {k_c.size} k_c (130-400 N/m) x {u0.size} u0 (15-40 mm/s) = {n} points, "
          "impedance mode, paper masses")  # fmt: skip
    print(f"dockfit sweep (exact, 1 process): {t_exact:.3f} s  ({t_exact / n * 1e3:.3f} ms/point)")
    print(
        f"solve_ivp LSODA max_step=1e-4: timed on a random sample of {idx.size} points "
        f"(seed {a.seed}): {t_base_sample:.2f} s = {per_point:.3f} s/point, "
        f"scaled to {n} points: {t_base:.1f} s"
    )
    print(f"speed-up: {ratio:.0f}x  (target >= 100x)")
    print(
        f"agreement on the {idx.size} sampled points: t_imp max rel. diff {max(errs_t) * 100:.3g} % "
        f"(target 1.5 %), u_rel_f max rel. diff {max(errs_u) * 100:.3g} % (target 0.5 %)"
    )
    ok = ratio >= 100 and max(errs_t) < 0.015 and max(errs_u) < 0.005
    if a.cli:
        with tempfile.TemporaryDirectory() as td:
            out = Path(td) / "s.csv"
            cmd = [sys.executable, "-m", "dockfit", "sweep", "--m-c", str(M_C), "--m-t", str(M_T),
                   "--m-pt", str(M_PT), "--vary", "k_c=130:400:31", "--vary", "u0=0.015:0.04:41",
                   "--csv", str(out), "--quiet"]  # fmt: skip
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True)
            t_cli = time.perf_counter() - t0
        print(
            f"dockfit sweep command (informational; includes ~1 s of interpreter and library "
            f"start-up and the CSV write): {t_cli:.2f} s -> {t_base / t_cli:.0f}x"
        )
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
