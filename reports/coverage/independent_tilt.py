"""Coverage of ``analyze``'s velocities on recordings simulated with independent physics.

``tilt_coverage.py`` measures the velocities at the impact instants on dockfit's own testbed
twin. Here the recordings come from a different implementation written only for this study:
the three bodies (Chaser base, probe tip, Target) along the approach axis integrated through
the contact by a fixed-step Runge-Kutta method (step 10 us; the tip's stop a stiff penalty
spring, 3e6 N/m and 20 N s/m, instead of dockfit's exact constraint; a Kelvin-Voigt contact of
a stiffness and damping drawn per run, k_i log-uniform 5e4-1e6 N/m, b_i 1-20 N s/m), the free
flights before and after in closed form. The table's acceleration and a velocity-proportional
drag act on every body all the time, through the contact too (the twin's drag acts only in
free flight); the Chaser coasts from the start (no thruster phase); the cross-axis motion has
its own drift and acceleration. Poses are sampled at 240-960 Hz with 0.1-0.5 mm noise in a lab
frame of random orientation; the F/T sensor reads the contact force at 1-5 kHz with 0.03 N
noise and a bias. Masses m_c 18-26 kg, m_t 12-18 kg, m_pt 2-10 g; k_cp 100-400 N/m, p 0-3 mm,
b_c 0.5-6 N s/m; u0 10-50 mm/s; Target drift up to 2 mm/s.

Kinds of run: ``level``; ``tilted`` (0.5e-4 .. 3e-4 m/s² in a random direction); ``drag``
(0.005 .. 0.05 /s, every other one tilted). For every velocity: the share within 2 standard
errors of the truth (the velocities at the first and last instants of contact force, the
Chaser's as the centre of mass of base and tip), the largest |z| and the largest error over
the issue's tolerance (1 % of the speed, 0.1 mm/s near zero); the share of runs where the
tilt test fired, a drag or a touch was named, or the momentum balance failed.

Run from the repository root (about 2.5 minutes for 100 runs of each kind)::

    python reports/coverage/independent_tilt.py [N] [SEED]

writes ``reports/coverage/independent_tilt.json``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

OUT = Path(__file__).with_name("independent_tilt.json")
VEL = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f")
FArr = np.ndarray
T0_NS = 1_796_083_200_000_000_000
DURATION = 14.0
DT = 1e-5
STORE = 10  # store every 10th step (0.1 ms)


def _free(x0: FArr, v0: FArr, a: FArr, k: FArr, dt: FArr) -> tuple[FArr, FArr]:
    """Closed-form motion under ``dv/dt = a - k v`` from (x0, v0) after dt (any sign)."""
    small = np.abs(k) < 1e-12
    ks = np.where(small, 1.0, k)
    e = np.exp(-ks * dt)
    x = np.where(
        small, x0 + v0 * dt + 0.5 * a * dt * dt, x0 + (a / ks) * dt + (v0 - a / ks) * (1 - e) / ks
    )
    v = np.where(small, v0 + a * dt, a / ks + (v0 - a / ks) * e)
    return x, v


def contacts(runs: list[dict[str, float]]) -> list[dict[str, Any]]:
    """Integrate every run's three bodies through its contact at once (vectorised RK4).

    The integration starts 50 ms before the tip meets the drogue and runs until every contact
    ended 0.3 s before (at most 1.5 s); the state is stored every :data:`STORE` steps. Returns per run the stored times (s from the start),
    states ``[x_c, v_c, x_pt, v_pt, x_t, v_t]``, contact forces and the first and last
    instants of contact force.
    """
    col = {k: np.array([r[k] for r in runs], dtype=float) for k in runs[0] if k != "ft_bias"}
    m_c, m_t, m_pt = col["m_c"], col["m_t"], col["m_pt"]
    k_cp, p, b_c, k_i, b_i = col["k_cp"], col["p"], col["b_c"], col["k_i"], col["b_i"]
    a, k = col["a_along"], col["drag"]
    k_stop, b_stop = 3e6, 20.0
    s0 = -k_cp * p / k_stop  # the tip resting on its stop, the preload balanced
    v_t0 = col["drift"]
    v_c0 = v_t0 + col["u0"]
    lead = 0.05 * col["u0"]
    y = np.stack([s0 - lead, v_c0, -lead, v_c0, np.zeros_like(lead), v_t0])

    def rates(y: FArr) -> tuple[FArr, FArr]:
        x_c, v_c, x_pt, v_pt, x_t, v_t = y
        s, sd = x_c - x_pt, v_c - v_pt
        f_spring = k_cp * (s + p) + b_c * sd
        f_stop = np.where(s < 0, np.maximum(-k_stop * s - b_stop * sd, 0.0), 0.0)
        d = x_pt - x_t
        f_con = np.where(d > 0, np.maximum(k_i * d + b_i * (v_pt - v_t), 0.0), 0.0)
        dy = np.stack([
            v_c, (f_stop - f_spring) / m_c + a - k * v_c,
            v_pt, (f_spring - f_stop - f_con) / m_pt + a - k * v_pt,
            v_t, f_con / m_t + a - k * v_t,
        ])  # fmt: skip
        return dy, f_con

    n_steps = int(1.5 / DT)
    ts, ys, fs = [], [], []
    first = np.full(len(runs), np.nan)
    last = np.full(len(runs), np.nan)
    y_first = np.full_like(y, np.nan)
    y_last = np.full_like(y, np.nan)
    for i in range(n_steps):
        k1, fc = rates(y)
        on = fc > 0
        new = on & np.isnan(first)
        first = np.where(new, i * DT, first)
        last = np.where(on, i * DT, last)
        # the states at the first and last instants of contact force (the truth's instants)
        y_first = np.where(new, y, y_first)
        y_last = np.where(on, y, y_last)
        if i % STORE == 0:
            ts.append(i * DT)
            ys.append(y.copy())
            fs.append(fc)
        if i % 1000 == 0 and np.all(np.isfinite(last)) and np.all(i * DT > last + 0.3):
            break  # every contact ended 0.3 s ago: the free flights take over from here
        k2, _ = rates(y + 0.5 * DT * k1)
        k3, _ = rates(y + 0.5 * DT * k2)
        k4, _ = rates(y + DT * k3)
        y = y + DT / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    if np.any(~np.isfinite(last)) or np.any(last > 1.5 - 0.2):
        raise RuntimeError("a contact did not end within the simulated time")
    T, Y, F = np.array(ts), np.stack(ys), np.stack(fs)  # (n_t,), (n_t, 6, n), (n_t, n)
    return [
        {
            "t": T,
            "y": Y[:, :, j],
            "f": F[:, j],
            "first": float(first[j]),
            "last": float(last[j]),
            "y_first": y_first[:, j],
            "y_last": y_last[:, j],
        }
        for j in range(len(runs))
    ]


def make_run(
    run: dict[str, float], c: dict[str, Any], rng: np.random.Generator
) -> tuple[Any, dict[str, float]]:
    """The recording and the truth of one run from its contact (:func:`contacts`)."""
    from dockfit.io.recording import PoseSeries, Recording, WrenchSeries
    from dockfit.params import Params

    a_al, a_ac, k = run["a_along"], run["a_across"], run["drag"]
    t_contact = float(rng.uniform(5.5, 7.0))  # the integration's t = 0.05 s before contact
    t_a = t_contact - 0.05
    t_b = t_a + float(c["t"][-1])
    m_c, m_pt = run["m_c"], run["m_pt"]
    y = c["y"]
    # the Chaser as base and tip's centre of mass
    xc = (m_c * y[:, 0] + m_pt * y[:, 2]) / (m_c + m_pt)
    vc = (m_c * y[:, 1] + m_pt * y[:, 3]) / (m_c + m_pt)
    xt, vt = y[:, 4], y[:, 5]

    def along(t: FArr, x: FArr, v: FArr) -> FArr:
        out = np.empty_like(t)
        pre, post = t < t_a, t > t_b
        mid = ~pre & ~post
        out[pre] = _free(np.full(pre.sum(), x[0]), np.full(pre.sum(), v[0]), a_al, k, t[pre] - t_a)[
            0
        ]
        out[post] = _free(np.full(post.sum(), x[-1]), np.full(post.sum(), v[-1]), a_al, k,
                          t[post] - t_b)[0]  # fmt: skip
        out[mid] = np.interp(t[mid] - t_a, c["t"], x)
        return out

    rate = run["rate_hz"]
    t = np.arange(0.0, DURATION, 1.0 / rate)
    theta = run["theta"]
    axis = np.array([math.cos(theta), math.sin(theta), 0.0])
    lat = np.array([-math.sin(theta), math.cos(theta), 0.0])
    origin = np.array([0.4, -0.3, 0.1])
    pos = {}
    for name, x, v, off, lat_v in (
        ("chaser", xc, vc, -0.25, run["lat_c"]),
        ("target", xt, vt, 0.05, run["lat_t"]),
    ):
        s = along(t, x, v) + off
        # across the axis: its own drift and the table's acceleration, 0 at the contact (the
        # approach axis is the line through the centres at the impact)
        yl = _free(np.zeros(t.size), np.full(t.size, lat_v), a_ac, k, t - t_contact)[0]
        p3 = origin + s[:, None] * axis + yl[:, None] * lat
        p3 = p3 + rng.normal(0, run["noise_m"], p3.shape)
        pos[name] = p3
    q = np.tile([math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)], (t.size, 1))
    t_ns = T0_NS + np.round(t * 1e9).astype(np.int64)
    ft_t = np.arange(0.0, DURATION, 1.0 / run["ft_hz"])
    f = np.interp(ft_t - t_a, c["t"], c["f"], left=0.0, right=0.0)
    force = np.zeros((ft_t.size, 3))
    force[:, 2] = -f
    force += run["ft_bias"] + rng.normal(0, 0.03, force.shape)
    rec = Recording(
        chaser=PoseSeries(t_ns, pos["chaser"], q.copy(), topic="/chaser/pose"),
        target=PoseSeries(t_ns.copy(), pos["target"], q.copy(), topic="/target/pose"),
        wrench=WrenchSeries(
            T0_NS + np.round(ft_t * 1e9).astype(np.int64),
            force,
            np.zeros_like(force),
            topic="/probe/wrench",
        ),
        params=Params(m_c=m_c, m_t=run["m_t"], m_pt=m_pt, k_cp=run["k_cp"], p=run["p"]),
    )
    y0, y1 = c["y_first"], c["y_last"]
    truth = {
        "xdot_c_0": float((m_c * y0[1] + m_pt * y0[3]) / (m_c + m_pt)),
        "xdot_t_0": float(y0[5]),
        "xdot_c_f": float((m_c * y1[1] + m_pt * y1[3]) / (m_c + m_pt)),
        "xdot_t_f": float(y1[5]),
        "t_imp": c["last"] - c["first"],
    }
    truth["u_rel_0"] = truth["xdot_c_0"] - truth["xdot_t_0"]
    truth["u_rel_f"] = truth["xdot_t_f"] - truth["xdot_c_f"]
    return rec, truth


def draw(i: int, rng: np.random.Generator, kind: str) -> dict[str, float]:
    """The i-th run's draw."""
    tilted = kind == "tilted" or (kind == "drag" and i % 2 == 1)
    mag = float(rng.uniform(0.5e-4, 3e-4))
    ang = float(rng.uniform(-math.pi, math.pi))
    return {
        "m_c": float(rng.uniform(18, 26)),
        "m_t": float(rng.uniform(12, 18)),
        "m_pt": float(rng.uniform(0.002, 0.01)),
        "k_cp": float(rng.uniform(100, 400)),
        "p": 0.0 if rng.random() < 0.3 else float(rng.uniform(0, 3e-3)),
        "b_c": float(rng.uniform(0.5, 6.0)),
        "k_i": float(10 ** rng.uniform(math.log10(5e4), 6.0)),
        "b_i": float(rng.uniform(1.0, 20.0)),
        "u0": float(rng.uniform(0.010, 0.050)),
        "drift": float(rng.uniform(-2e-3, 2e-3)) if rng.random() < 0.6 else 0.0,
        "a_along": mag * math.cos(ang) if tilted else 0.0,
        "a_across": mag * math.sin(ang) if tilted else 0.0,
        "drag": float(rng.uniform(0.005, 0.05)) if kind == "drag" else 0.0,
        "rate_hz": float(rng.choice([240.0, 480.0, 960.0])),
        "noise_m": float(rng.uniform(1e-4, 5e-4)),
        "ft_hz": float(rng.choice([1000.0, 2000.0, 5000.0])),
        "ft_bias": rng.normal(0, 0.5, 3),
        "theta": float(rng.uniform(-math.pi, math.pi)),
        "lat_c": float(rng.uniform(-3e-4, 3e-4)),
        "lat_t": float(rng.uniform(-3e-4, 3e-4)),
    }


def study(n: int, kind: str, seed: int) -> dict[str, Any]:
    """Analyse n runs of one kind; the coverage figures."""
    from dockfit.analysis import analyze

    rng = np.random.default_rng(seed)
    z: dict[str, list[float]] = {k: [] for k in VEL}
    over: dict[str, list[float]] = {k: [] for k in VEL}
    counts = {"tilt_test_fired": 0, "drag_named": 0, "touch_named": 0, "momentum_failed": 0}
    failed = []
    runs = [draw(i, rng, kind) for i in range(n)]
    for i, (run, c) in enumerate(zip(runs, contacts(runs), strict=True)):
        rec, truth = make_run(run, c, rng)
        try:
            d = analyze(rec).to_dict()
        except Exception as exc:  # a failure is a finding: counted and listed
            failed.append(f"run {i}: {exc}")
            continue
        for k in VEL:
            e = d[k] - truth[k]
            z[k].append(e / d["stderr"][k])
            over[k].append(abs(e) / max(0.01 * abs(truth[k]), 1e-4))
        counts["tilt_test_fired"] += bool(d["table_accel"]["significant"])
        counts["drag_named"] += any(
            "on its own after the impact" in w or "slow down in proportion" in w
            for w in d["warnings"]
        )
        counts["touch_named"] += any("a touch or a push" in w for w in d["warnings"])
        counts["momentum_failed"] += not d["momentum"]["consistent"]
    ok = max(n - len(failed), 1)
    out: dict[str, Any] = {"runs": n, "failed": len(failed), "failures": failed[:10]}
    out.update({k: v / ok for k, v in counts.items()})
    for k in VEL:
        zz = np.abs(np.asarray(z[k]))
        out[k] = {
            "within_2sigma": float(np.mean(zz <= 2.0)) if zz.size else None,
            "max_abs_z": float(zz.max()) if zz.size else None,
            "mean_z": float(np.mean(z[k])) if zz.size else None,
            "max_err_over_tolerance": float(np.max(over[k])) if zz.size else None,
        }
    return out


def main() -> None:
    """Run the three kinds and write the JSON."""
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    t0 = time.perf_counter()
    res: dict[str, Any] = {
        "command": f"python reports/coverage/independent_tilt.py {n} {seed}",
        "level": study(n, "level", seed),
        "tilted": study(n, "tilted", seed + 1),
        "drag": study(max(n // 2, 1), "drag", seed + 2),
    }
    res["runtime_s"] = round(time.perf_counter() - t0, 1)
    OUT.write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
