"""Coverage of the body velocities at the impact instants on twin runs with a touched body.

Usage: ``python reports/coverage/touch_coverage.py N [OUT.json]`` (N runs of each kind; default
output ``reports/coverage/touch_coverage.json``). Each run is a testbed twin
(:func:`dockfit.twin.make_twin`, in memory, the draws of ``tilt_coverage.case``) with one
:class:`~dockfit.twin.config.TouchConfig`: a random body, a velocity step of 0.2-2 mm/s of
either sign, 0.2-3 s after the impact's end or before its start; analysed with
:func:`dockfit.analysis.analyze`:

- ``touched_level``: a level table;
- ``touched_tilted``: a table acceleration of 0.5e-4 .. 3e-4 m/s² in a random direction.

For every velocity it reports the share within 2 standard errors of the truth (the velocity
at the impact instant: before the touch after the impact, after it before), the largest |z|
and error; for the touches, the share named in the warnings by time from the impact (and
among them how close the named instant is), and the runs whose velocity of the touched body
and side is more than 2 sigma off (with the touch found or not); for the momentum balance
(:mod:`dockfit.analysis.momentum`), the runs where it failed (``momentum_failed``), how many
of them widened the touched velocity's error (``widened_touched``) and how many velocities
they widened on average (``widened_mean``). The false alarms on untouched runs are
``touch_named`` and ``momentum_failed`` in ``tilt_coverage.json``.
"""

from __future__ import annotations

import dataclasses
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tilt_coverage import VEL, case

from dockfit.analysis import analyze
from dockfit.io.recording import Recording
from dockfit.twin.recording import TouchConfig, make_twin

BINS = ((0.2, 0.6), (0.6, 1.5), (1.5, 3.0))
_TOUCH = re.compile(r"^the (Chaser|Target) was touched about ([0-9.]+) s (after|before) the impact")


def run(n: int, tilted: bool, seed: int) -> dict:
    """Analyse n touched twins; the coverage figures."""
    rng = np.random.default_rng(seed)
    trng = np.random.default_rng(seed + 1000)
    z = {k: [] for k in VEL}
    over = {k: [] for k in VEL}
    found = {b: [0, 0] for b in BINS}
    dt_err: list[float] = []
    miss_z: list[dict] = []
    failed = 0
    mom_failed, widened_touched, n_widened = 0, 0, []
    for i in range(n):
        params, u0, kw = case(i, rng, tilted)
        body = "chaser" if trng.random() < 0.5 else "target"
        after = bool(trng.random() < 0.5)
        when = float(trng.uniform(0.2, 3.0))
        dv = float(trng.uniform(0.2e-3, 2e-3)) * (1.0 if trng.random() < 0.5 else -1.0)
        touch = TouchConfig(body, when if after else -when, dv)
        ap = kw["approach"]
        kw["approach"] = dataclasses.replace(ap, touches=(touch,))
        tw = make_twin(params, u0, **kw)
        rec = Recording(chaser=tw.chaser, target=tw.target, wrench=tw.wrench, params=tw.params)
        try:
            d = analyze(rec).to_dict()
        except Exception as exc:
            failed += 1
            print(f"run {i}: {exc}", file=sys.stderr)
            continue
        for k in VEL:
            e = d[k] - tw.truth[k]
            z[k].append(e / d["stderr"][k])
            over[k].append(abs(e) / max(0.01 * abs(tw.truth[k]), 1e-4))
        named = None
        for w in d["warnings"]:
            m = _TOUCH.match(w)
            if m and m.group(1).lower() == body and (m.group(3) == "after") == after:
                named = float(m.group(2))
                break
        b = next(bb for bb in BINS if bb[0] <= when <= bb[1])
        found[b][1] += 1
        if named is not None:
            found[b][0] += 1
            dt_err.append(abs(named - when))
        key = ("xdot_c_" if body == "chaser" else "xdot_t_") + ("f" if after else "0")
        if not d["momentum"]["consistent"]:
            mom_failed += 1
            widened_touched += key in d["momentum"]["widened"]
            n_widened.append(len(d["momentum"]["widened"]))
        zk = (d[key] - tw.truth[key]) / d["stderr"][key]
        if abs(zk) > 2.0:
            miss_z.append(
                {
                    "run": i,
                    "body": body,
                    "side": "after" if after else "before",
                    "time_s": round(when, 3),
                    "dv_mm_s": round(dv * 1e3, 3),
                    "z": round(float(zk), 2),
                    "named": named is not None,
                }
            )
    ok = max(n - failed, 1)
    out: dict = {"runs": n, "failed": failed}
    for k in VEL:
        zz = np.abs(np.asarray(z[k]))
        out[k] = {
            "within_2sigma": float(np.mean(zz <= 2.0)),
            "max_abs_z": float(zz.max()),
            "max_err_over_tolerance": float(np.max(over[k])),
        }
    out["touch_named"] = {
        f"{lo:g}-{hi:g} s": {"named": f[0], "runs": f[1]} for (lo, hi), f in found.items()
    }
    out["touch_named_share"] = sum(f[0] for f in found.values()) / ok
    dte = np.asarray(dt_err)
    out["named_time_error_s"] = (
        {"median": float(np.median(dte)), "max": float(dte.max())} if dte.size else None
    )
    out["momentum_failed"] = mom_failed
    out["widened_touched"] = widened_touched
    out["widened_mean"] = float(np.mean(n_widened)) if n_widened else None
    out["touched_velocity_beyond_2sigma"] = miss_z
    return out


def main() -> None:
    """Run both kinds and write the JSON."""
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    path = (
        Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).with_name("touch_coverage.json")
    )
    t0 = time.perf_counter()
    res = {
        "command": f"python reports/coverage/touch_coverage.py {n}",
        "touched_level": run(n, False, 124),
        "touched_tilted": run(n, True, 125),
    }
    res["runtime_s"] = round(time.perf_counter() - t0, 1)
    path.write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
