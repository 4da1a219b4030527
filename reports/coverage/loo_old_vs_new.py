"""Leave-one-out errors of ``identify`` now against the eq. 13 identification it replaced.

Issue 9 asks that the leave-one-out (LOO) errors stay at least as good as those of the
identification it replaced (commit 802abff: eq. 13's describing function fitted as ``p``), which
on the paper's 11 cases were t_imp 3.35 %, u_rel_f 6.79 % (now 3.32 %, 6.89 %). Eleven cases
cannot tell 0.1 point apart, so this script compares the two on many campaigns whose truth is
known, simulated with the independent physics of ``independent_physics.py`` (a separate
fixed-step model of the preloaded probe, contact parameters unknown to ``identify``), and on
the paper's own campaign, case by case (the paired difference and its standard error).

The old identification runs from a checkout of 802abff (``git worktree add /tmp/old 802abff``),
in a subprocess with ``PYTHONPATH=/tmp/old/src``; both get the same campaign CSVs (no
``*_stderr`` columns: the error scale comes from the scatter, as on the paper).

Run from the repository root (a few minutes)::

    git worktree add /tmp/old 802abff
    python reports/coverage/loo_old_vs_new.py [N_CAMPAIGNS] [SEED] [OLD_SRC]

writes ``reports/coverage/loo_old_vs_new.json``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = HERE / "loo_old_vs_new.json"
sys.path.insert(0, str(HERE))

from independent_physics import draw, simulate  # noqa: E402

OLD_RUNNER = r"""
import json, sys, warnings
warnings.simplefilter("ignore")
from dockfit.pipeline.manifest import load_campaign
from dockfit.identification import cross_validate
out = {}
for path in sys.argv[1:]:
    cv = cross_validate(load_campaign(path))
    out[path] = {
        "errors": {q: cv["errors"][q]["identified"]["mean_abs_pct"] for q in ("t_imp", "u_rel_f")},
        "cases": [[r["case"], r.get("e_t_imp_identified_pct"), r.get("e_u_rel_f_identified_pct")]
                  for r in cv["cases"]],
    }
json.dump(out, sys.stdout)
"""

# (noise of t_imp in s, noise of u_rel_f in m/s): the study's small noise, and the paper's
# scatter (its residual scales about the viscous model: 24 ms, 1.2 mm/s)
NOISE = {
    "small noise (2 ms, 0.2 mm/s)": (2e-3, 2e-4),
    "paper-like noise (20 ms, 1 mm/s)": (2e-2, 1e-3),
}


def _campaign_csvs(n_camp: int, seed: int, tmp: Path) -> dict[str, list[Path]]:
    rng = np.random.default_rng(seed)
    rows = draw(n_camp, rng)
    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    t_imp, u_rel_f = simulate(col["m_c"], col["m_t"], col["m_pt"], col["k"], col["p"], col["b"],
                              col["u0"], col["k_i"], col["b_i"])  # fmt: skip
    out: dict[str, list[Path]] = {}
    for label, (se_t, se_u) in NOISE.items():
        nt = t_imp + rng.normal(0, se_t, t_imp.size)
        nu = u_rel_f + rng.normal(0, se_u, u_rel_f.size)
        paths = []
        for c in range(n_camp):
            idx = [i for i, r in enumerate(rows) if r["c"] == c]
            path = tmp / f"{label[:5]}-{c:03d}.csv"
            with path.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["case", "m_c", "m_t", "m_pt", "k_cp", "u_rel_0", "t_imp", "u_rel_f"])
                for j, i in enumerate(idx):
                    r = rows[i]
                    w.writerow([f"S{r['s']}-{j}", r["m_c"], r["m_t"], r["m_pt"], r["k"],
                                repr(r["u0"]), repr(float(nt[i])), repr(float(nu[i]))])  # fmt: skip
            paths.append(path)
        out[label] = paths
    return out


def _new(paths: list[Path]) -> dict[str, Any]:
    from dockfit.identification import cross_validate
    from dockfit.pipeline.manifest import load_campaign

    out = {}
    for path in paths:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cv = cross_validate(load_campaign(path))
        out[str(path)] = {
            "errors": {q: cv.errors[q]["identified"].mean_abs_pct for q in ("t_imp", "u_rel_f")},
            "cases": [
                [
                    r.case,
                    r.errors.get("e_t_imp_identified_pct"),
                    r.errors.get("e_u_rel_f_identified_pct"),
                ]
                for r in cv.cases
            ],
        }
    return out


def _old(paths: list[Path], old_src: str) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=old_src)
    res = subprocess.run(
        [sys.executable, "-c", OLD_RUNNER, *map(str, paths)],
        env=env, capture_output=True, text=True, check=True, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    return json.loads(res.stdout)  # type: ignore[no-any-return]


def _paired(old: list[float], new: list[float]) -> dict[str, Any]:
    a, b = np.asarray(old), np.asarray(new)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    d = b - a
    return {
        "n": int(d.size),
        "old_mean_pct": round(float(a.mean()), 3),
        "new_mean_pct": round(float(b.mean()), 3),
        "new_minus_old_pct": round(float(d.mean()), 3),
        "stderr_pct": round(float(d.std(ddof=1) / math.sqrt(d.size)), 3) if d.size > 1 else None,
        "new_better_fraction": round(float(np.mean(d < 0)), 3),
    }


def _compare(old: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, q in ((1, "t_imp"), (2, "u_rel_f")):
        # every held-out case of every campaign, paired
        a, b = [], []
        for path, o in old.items():
            n = new[path]
            oc = {c[0]: c[k] for c in o["cases"]}
            for c in n["cases"]:
                if c[k] is not None and oc.get(c[0]) is not None:
                    a.append(float(oc[c[0]]))
                    b.append(float(c[k]))
        per_case = _paired(a, b)
        per_campaign = _paired(
            [
                float(o["errors"][q]) if o["errors"][q] is not None else math.nan
                for o in old.values()
            ],
            [
                float(new[p]["errors"][q]) if new[p]["errors"][q] is not None else math.nan
                for p in old
            ],
        )
        out[q] = {"cases": per_case, "campaigns": per_campaign}
    return out


def main() -> None:
    n_camp = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    old_src = sys.argv[3] if len(sys.argv) > 3 else "/tmp/old/src"
    t0 = time.perf_counter()
    result: dict[str, Any] = {"campaigns": n_camp, "seed": seed, "old": "802abff (eq. 13 as p)"}
    with tempfile.TemporaryDirectory() as tmp:
        sets = _campaign_csvs(n_camp, seed, Path(tmp))
        paper = ROOT / "data" / "paper" / "campaign.csv"
        sets["the paper's campaign"] = [paper]
        for label, paths in sets.items():
            cmp = _compare(_old(paths, old_src), _new(paths))
            result[label] = cmp
            print(label, json.dumps(cmp), flush=True)
    result["seconds"] = round(time.perf_counter() - t0, 1)
    buf = io.StringIO()
    json.dump(result, buf, indent=2)
    tmp_out = OUT.with_suffix(".tmp")
    tmp_out.write_text(buf.getvalue() + "\n")
    tmp_out.replace(OUT)


if __name__ == "__main__":
    main()
