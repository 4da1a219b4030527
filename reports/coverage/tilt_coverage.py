"""Coverage of the body velocities at the impact instants on tilted and level twin tables.

Usage: ``python reports/coverage/tilt_coverage.py N [OUT.json]`` (N runs of each kind; default
output ``reports/coverage/tilt_coverage.json``). Each run is a testbed twin
(:func:`dockfit.twin.make_twin`, in memory) analysed with :func:`dockfit.analysis.analyze`:

- ``tilted``: a table acceleration of magnitude uniform in 0.5e-4 .. 3e-4 m/s² in a random
  direction of the table plane, with and without pretension, u0 15-40 mm/s, Target drift;
- ``level``: the same draws with no tilt (the tilt test's false alarms, and the estimator as
  before);
- ``drag``: N/2 runs with a velocity-proportional post-impact drag of 0.005 .. 0.1 /s, every
  other one also tilted (the drag must be named and modelled).

The share of runs with a drag (``drag_named``) or a touch (``touch_named``) named in the
warnings, or a failed momentum balance (``momentum_failed``; ``momentum_max_abs_z`` its
largest |z|), is the false-alarm rate of those checks on the ``tilted`` and ``level`` runs.

For every velocity it reports the share of runs within 2 standard errors of the truth, the
largest |error| (mm/s) and the largest |error| over the issue's tolerance (1 % of the speed,
0.1 mm/s near zero), and for the tilt test the share of runs where it fired.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from dockfit.analysis import analyze
from dockfit.io.recording import Recording
from dockfit.params import Params
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin

VEL = ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "u_rel_f")


def case(
    i: int, rng: np.random.Generator, tilted: bool, drag: bool = False
) -> tuple[Params, float, dict]:
    """The i-th run's parameters, closing speed and twin settings."""
    p = 0.0 if i % 2 == 0 else float(rng.choice([0.001, 0.002, 0.003]))
    params = Params(
        m_c=float(rng.uniform(19, 23)),
        m_t=float(rng.uniform(15, 17.2)),
        m_pt=0.003,
        k_cp=float(rng.uniform(130, 400)),
        p=p,
        d_dc=0.02,
        t_d=1.5,
    )
    u0 = float(rng.uniform(0.015, 0.040))
    mag = float(rng.uniform(0.5e-4, 3e-4))
    ang = float(rng.uniform(-math.pi, math.pi))
    acc = (mag * math.cos(ang), mag * math.sin(ang)) if tilted else (0.0, 0.0)
    drift = float(rng.uniform(-2e-3, 2e-3)) if i % 3 else 0.0
    k = float(rng.uniform(0.005, 0.1)) if drag else 0.0
    kw = dict(
        seed=int(rng.integers(1 << 30)),
        mocap=MocapConfig(
            rate_hz=480.0 if i % 3 else 960.0, noise_m=float(rng.uniform(2e-4, 5e-4))
        ),
        ft=ForceSensorConfig(rate_hz=2000.0, noise_n=0.03),
        approach=ApproachConfig(
            duration_s=14.0, target_drift_mps=drift, table_accel_mps2=acc, drag_per_s=k
        ),
    )
    return params, u0, kw


def run(n: int, tilted: bool, seed: int, drag: bool = False) -> dict:
    """Analyse n twins; the coverage figures (``drag``: every other run tilted)."""
    rng = np.random.default_rng(seed)
    z = {k: [] for k in VEL}
    err = {k: [] for k in VEL}
    over = {k: [] for k in VEL}
    fired, failed, acc_z, dragged, touched = 0, 0, [], 0, 0
    mom_failed, mom_z = 0, []
    for i in range(n):
        params, u0, kw = case(i, rng, tilted if not drag else bool(i % 2), drag)
        tw = make_twin(params, u0, **kw)
        rec = Recording(chaser=tw.chaser, target=tw.target, wrench=tw.wrench, params=tw.params)
        try:
            d = analyze(rec).to_dict()
        except Exception as exc:
            failed += 1
            print(f"run {i}: {exc}", file=sys.stderr)
            continue
        ta = d["table_accel"]
        fired += bool(ta["significant"])
        dragged += any("on its own after the impact" in w for w in d["warnings"])
        touched += any("a touch or a push" in w for w in d["warnings"])
        mom_failed += not d["momentum"]["consistent"]
        mom_z.append(abs(d["momentum"]["z"]))
        truth_acc = tw.truth.get("table_accel_mps2", [0.0, 0.0])
        acc_z.append((ta["along"] - truth_acc[0]) / ta["stderr"]["along"])
        for k in VEL:
            e = d[k] - tw.truth[k]
            z[k].append(e / d["stderr"][k])
            err[k].append(abs(e))
            over[k].append(abs(e) / max(0.01 * abs(tw.truth[k]), 1e-4))
    ok = max(n - failed, 1)
    out: dict = {
        "runs": n,
        "failed": failed,
        "tilt_test_fired": fired / ok,
        "drag_named": dragged / ok,
        "touch_named": touched / ok,
        "momentum_failed": mom_failed / ok,
        "momentum_max_abs_z": float(max(mom_z, default=0.0)),
    }
    for k in VEL:
        zz = np.abs(np.asarray(z[k]))
        out[k] = {
            "within_2sigma": float(np.mean(zz <= 2.0)),
            "max_abs_z": float(zz.max()),
            "max_abs_err_mm_s": float(np.max(err[k]) * 1e3),
            "max_err_over_tolerance": float(np.max(over[k])),
        }
    az = np.abs(np.asarray(acc_z))
    out["accel_along_within_2sigma"] = float(np.mean(az <= 2.0))
    return out


def main() -> None:
    """Run both kinds and write the JSON."""
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    path = (
        Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).with_name("tilt_coverage.json")
    )
    t0 = time.perf_counter()
    res = {
        "command": f"python reports/coverage/tilt_coverage.py {n}",
        "tilted": run(n, True, 24),
        "level": run(n, False, 24),
        "drag": run(max(n // 2, 1), False, 25, drag=True),
    }
    res["level"]["false_alarm_rate"] = res["level"]["tilt_test_fired"]
    res["runtime_s"] = round(time.perf_counter() - t0, 1)
    path.write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
