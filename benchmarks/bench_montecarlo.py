"""Benchmark: ``dockfit montecarlo`` throughput against ``solve_ivp`` per sample, and scale.

Scenario: the paper's hardware (passive mode, spring A: k_cp = 130 N/m, paper masses, 3 g
tip), with every draw a different model: u0 ~ truncnormal(25, 5 mm/s, >= 5 mm/s), the
pretension p ~ truncnormal(2, 0.4 mm, >= 0), the probe damping b_c ~ truncnormal(1, 0.3
N·s/m, >= 0) and d_dc ~ truncnormal(10.3, 0.5 mm, >= 0); t_d = 1.5 s.

Measured in one run:

* samples per second on one core (``workers=1``, in this process) and with two local
  worker processes (the 1 -> 2 worker speed-up);
* the baseline a user would otherwise write: one ``solve_ivp`` (LSODA, max_step 1e-4) per
  draw on the same physics (``bench_sim.baseline_point``: unilateral Kelvin-Voigt contact,
  the pretension stop as a stiff penalty), timed on a sample of draws; the ratio is per
  sample;
* with ``--million``: ``dockfit montecarlo --samples 1000000`` as a command (two worker
  processes), its wall time and the peak resident memory of its whole process tree
  (polled every 0.1 s), against the same with 10^5 samples (memory must not grow).

Run: ``python benchmarks/bench_montecarlo.py [--samples 65536] [--baseline 20] [--million]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import contextlib

from bench_sim import baseline_point

DISTS = [
    "u0=truncnormal:0.025:0.005:0.005:inf",
    "p=truncnormal:0.002:0.0004:0:inf",
    "b_c=truncnormal:1.0:0.3:0:inf",
    "d_dc=truncnormal:0.0103:0.0005:0:inf",
]
TARGET = 1000.0


def _params():  # type: ignore[no-untyped-def]
    from dockfit.params import Params

    return Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, t_d=1.5)


def _cpu() -> float:
    import resource

    a = resource.getrusage(resource.RUSAGE_SELF)
    b = resource.getrusage(resource.RUSAGE_CHILDREN)  # pool workers, once joined
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def _run(samples: int, workers: int, out: Path | None = None) -> tuple[float, object, float]:
    from dockfit.probability import montecarlo

    c0 = _cpu()
    t0 = time.perf_counter()
    r = montecarlo(_params(), DISTS, samples=samples, seed=0, mode="passive", workers=workers,
                   samples_out=out, progress=False)  # fmt: skip
    return time.perf_counter() - t0, r, _cpu() - c0


def _tree_rss(pid: int) -> int:
    import psutil

    try:
        p = psutil.Process(pid)
        procs = [p, *p.children(recursive=True)]
    except psutil.NoSuchProcess:
        return 0
    total = 0
    for q in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            total += q.memory_info().rss
    return total


def _command(samples: int) -> tuple[float, float]:
    cmd = [sys.executable, "-m", "dockfit", "montecarlo", "--mode", "passive", "--m-c", "23",
           "--m-t", "15.1", "--m-pt", "0.003", "--k-cp", "130", "--t-d", "1.5",
           "--samples", str(samples), "--workers", "2", "--quiet"]  # fmt: skip
    for d in DISTS:
        cmd += ["--dist", d]
    with tempfile.TemporaryDirectory() as td:
        cmd += ["--json", str(Path(td) / "r.json")]
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd)
        peak = 0
        while p.poll() is None:
            peak = max(peak, _tree_rss(p.pid))
            time.sleep(0.1)
        wall = time.perf_counter() - t0
        assert p.returncode == 0
    return wall, peak / 2**20


#: The identified spring A of the paper's campaign (identify's two loss models): the same
#: draws of u0, p and d_dc, the loss either the guide's friction or the viscous damper.
FRICTION_DISTS = [
    "u0=truncnormal:0.025:0.005:0.005:inf",
    "p=truncnormal:0.00082:0.00017:0:inf",
    "d_dc=truncnormal:0.0114:0.00044:0:inf",
]


def bench_friction(samples: int) -> tuple[float, int]:
    """montecarlo throughput with the friction spring against the viscous one (1 worker).

    Returns (friction time / viscous time, draws via the one-by-one solver).
    """
    from dockfit.probability import montecarlo

    base = _params()
    runs = {
        "viscous": (base, [*FRICTION_DISTS, "b_c=truncnormal:2.98:0.85:0:inf"]),
        "friction": (base.merged({"b_c": 0.0}), [*FRICTION_DISTS,
                                                 "f_cp=truncnormal:0.0617:0.016:0:inf"]),
    }  # fmt: skip
    best: dict[str, float] = {}
    n_fb = 0
    for name, (prm, dists) in runs.items():
        montecarlo(prm, dists, samples=500, seed=0, mode="passive", workers=1, progress=False)
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            r = montecarlo(prm, dists, samples=samples, seed=0, mode="passive", workers=1,
                           progress=False)  # fmt: skip
            times.append(time.perf_counter() - t0)
        best[name] = min(times)
        n_fb += int(r.n_fallback)
        print(f"[{name}] {samples} draws in {best[name]:.2f} s = {samples / best[name]:,.0f} "
              f"samples/s (1 worker, best of 2); P(docked) = {r.p_docked[0]:.4f}, "
              f"{r.n_fallback} draws via the one-by-one solver")  # fmt: skip
    ratio = best["friction"] / best["viscous"]
    print(f"friction / viscous time per draw: {ratio:.2f}x  (target <= 3x)")
    return ratio, n_fb


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=65536, help="draws per throughput run")
    ap.add_argument("--baseline", type=int, default=20, help="draws timed with solve_ivp")
    ap.add_argument("--million", action="store_true", help="also the 10^6-sample command")
    ap.add_argument("--friction", action="store_true", help="only the friction/viscous ratio")
    a = ap.parse_args()
    if a.friction:
        fr, fb = bench_friction(a.samples)
        ok_f = fr <= 3.0 and fb == 0
        print("PASS" if ok_f else "FAIL")
        return 0 if ok_f else 1

    _run(500, 1)  # warm-up (imports)
    t1, r1, c1 = _run(a.samples, 1)
    t2, r2, c2 = _run(a.samples, 2)
    assert np.array_equal(r1.n_docked, r2.n_docked)  # type: ignore[attr-defined]
    sps1 = a.samples / t1
    sps2 = a.samples / t2
    print(f"scenario: passive, k_cp = 130 N/m, {len(DISTS)} uncertain parameters "
          f"(every draw a distinct model); P(docked) = {r1.p_docked[0]:.4f} "  # type: ignore[attr-defined]
          f"[{r1.p_docked_lo[0]:.4f}, {r1.p_docked_hi[0]:.4f}], "  # type: ignore[attr-defined]
          f"{r1.n_fallback} draws via the one-by-one solver")  # type: ignore[attr-defined]  # fmt: skip
    print(
        f"1 worker (this process): {a.samples} draws in {t1:.2f} s = {sps1:,.0f} samples/s; "
        f"{c1:.2f} CPU-s ({a.samples / c1:,.0f} samples per CPU-second, {c1 / t1:.2f} cores busy)"
    )
    print(f"2 worker processes:      {a.samples} draws in {t2:.2f} s = {sps2:,.0f} samples/s; "
          f"{c2:.2f} CPU-s ({a.samples / c2:,.0f} samples per CPU-second, {c2 / t2:.2f} cores busy) "
          f"-> speed-up {t1 / t2:.2f}x (identical result)")  # fmt: skip
    print("  (cores busy < workers means other jobs held the cores: the speed-up is bounded by it)")

    # the baseline on draws of the same distributions
    with tempfile.TemporaryDirectory() as td:
        out = Path(td) / "draws.csv"
        _run(a.baseline, 1, out)
        import pandas as pd

        df = pd.read_csv(out)
    baseline_point(130.0, 0.02, "passive")  # warm-up
    t0 = time.perf_counter()
    errs = []
    for row in df.itertuples():
        t_b, _u_b = baseline_point(
            130.0, float(row.u0), "passive", p=float(row.p), b_c=float(row.b_c)
        )
        errs.append(abs(t_b - row.t_imp) / row.t_imp)
    per = (time.perf_counter() - t0) / len(df)
    ratio = per * sps1
    print(f"solve_ivp LSODA max_step=1e-4 on {len(df)} draws: {per * 1e3:.1f} ms/sample "
          f"(t_imp max rel. diff {max(errs) * 100:.3g} %)")  # fmt: skip
    print(f"throughput ratio per sample (1 worker): {ratio:.0f}x  (target >= {TARGET:.0f}x)")
    ok = ratio >= TARGET
    if a.million:
        w5, m5 = _command(100_000)
        w6, m6 = _command(1_000_000)
        print(f"dockfit montecarlo --samples 100000 --workers 2: {w5:.1f} s, peak RSS {m5:.0f} MiB")
        print(f"dockfit montecarlo --samples 1000000 --workers 2: {w6:.1f} s, peak RSS {m6:.0f} MiB "
              f"(process tree; {1e6 / w6:,.0f} samples/s)")  # fmt: skip
        ok &= m6 < 1.5 * m5 + 100
    fr, fb = bench_friction(a.samples)
    ok &= fr <= 3.0 and fb == 0
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
