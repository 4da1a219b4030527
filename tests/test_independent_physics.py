"""Issue #24 on recordings simulated with independent physics (``reports/coverage/independent_tilt.py``).

A different implementation of the testbed (the three bodies integrated through the contact by
fixed-step Runge-Kutta with a penalty stop; closed-form free flights; a table acceleration and
a drag acting on every body at all times, through the contact too; no thruster phase) gives
recordings with known truth. ``analyze`` must give every velocity at the impact instants
within its tolerance or its standard error, name a drag that acts before the impact as after
it, and raise no false alarm on level and tilted runs. The long study is ``slow``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from dockfit.analysis import analyze

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reports/coverage"))
try:
    import independent_tilt
finally:
    sys.path.pop(0)

VEL = independent_tilt.VEL
_DRAG = "both bodies slow down in proportion to their velocity"


@pytest.fixture(scope="module")
def runs():
    """4 drag runs, 3 level and 3 tilted: one integration, then each analysed."""
    rng = np.random.default_rng(11)
    kinds = ["drag"] * 4 + ["level"] * 3 + ["tilted"] * 3
    drawn = [independent_tilt.draw(i, rng, kind) for i, kind in enumerate(kinds)]
    out = []
    for kind, run, c in zip(kinds, drawn, independent_tilt.contacts(drawn), strict=True):
        rec, truth = independent_tilt.make_run(run, c, rng)
        out.append((kind, run, truth, analyze(rec).to_dict()))
    return out


@pytest.fixture(scope="module")
def drag_runs(runs):
    return [r[1:] for r in runs if r[0] == "drag"]


@pytest.fixture(scope="module")
def level_runs(runs):
    return [r[1:] for r in runs if r[0] != "drag"]


def test_a_drag_before_and_after_the_impact_is_named_and_modelled(drag_runs):
    for run, truth, d in drag_runs:
        msg = [w for w in d["warnings"] if w.startswith(_DRAG)]
        assert len(msg) == 1, d["warnings"]
        for k in VEL:
            err = abs(d[k] - truth[k])
            assert err < 3.5 * d["stderr"][k], (k, run["drag"], d[k], truth[k], d["stderr"][k])
            assert err < max(0.01 * abs(truth[k]), 1e-4), (k, err)
        # the drag rate named is the one simulated
        rate = float(msg[0].split("a drag of about ")[1].split(" ")[0])
        assert rate == pytest.approx(run["drag"], rel=0.25)


def test_level_and_tilted_runs_name_no_drag_and_keep_their_velocities(level_runs):
    for run, truth, d in level_runs:
        assert not any(w.startswith(_DRAG) for w in d["warnings"]), d["warnings"]
        assert d["momentum"]["consistent"]
        assert bool(d["table_accel"]["significant"]) == (run["a_along"] != 0.0)
        for k in VEL:
            assert abs(d[k] - truth[k]) < 4 * d["stderr"][k], (k, d[k], truth[k])


@pytest.mark.slow
def test_independent_coverage_over_60_runs_of_each_kind():
    for kind, n in (("level", 60), ("tilted", 60), ("drag", 40)):
        r = independent_tilt.study(n, kind, 21)
        assert r["failed"] == 0, r["failures"]
        for k in VEL:
            assert r[k]["within_2sigma"] > 0.85, (kind, k, r[k])
            assert r[k]["max_err_over_tolerance"] < 1.0, (kind, k, r[k])
        if kind != "drag":
            assert r["drag_named"] == 0.0 and r["momentum_failed"] == 0.0, r
        else:
            assert r["tilt_test_fired"] < 0.7, r  # half the drag runs are tilted
