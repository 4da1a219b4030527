"""Without --mode, the parameters decide the probe model, and the JSON names it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import dockfit

ROOT = Path(__file__).resolve().parents[1]
SPRING = str(ROOT / "data/paper/spring_A.toml")  # k_cp and p, no k_c: a passive spring


def _json(*argv: str) -> dict:
    r = subprocess.run([sys.executable, "-m", "dockfit", *argv, "--json", "-"],
                       capture_output=True, text=True, cwd=ROOT, check=True)  # fmt: skip
    return json.loads(r.stdout)


@pytest.mark.parametrize(
    ("extra", "mode"),
    [
        ((), "passive"),  # the spring file: k_cp, p, b_c
        (("--k-c", "147"), "impedance"),  # an equivalent stiffness: the controller of eq. 12
        (("--k-f", "147", "--b-f", "1.3"), "impedance"),  # impedance gains
        (("--mode", "impedance"), "impedance"),  # said explicitly
    ],
)
def test_simulate_mode_follows_the_parameters(extra, mode):
    d = _json("simulate", "--params", SPRING, "--u0", "0.038", *extra)
    assert d["mode"] == mode


def test_the_passive_default_gives_a3_measured():
    """The README's A-3 example: spring A as identified, passive, gives the measured 0.788 s."""
    d = _json("simulate", "--params", SPRING, "--u0", "0.038")
    assert d["t_imp"] == pytest.approx(0.79, abs=0.01)
    assert d["t_imp"] == pytest.approx(
        _json("simulate", "--params", SPRING, "--u0", "0.038", "--mode", "passive")["t_imp"]
    )


def test_sweep_and_montecarlo_follow_too():
    s = _json("sweep", "--params", SPRING, "--vary", "u0=0.02:0.04:2")
    assert s["mode"] == "passive"
    s = _json("sweep", "--params", SPRING, "--u0", "0.03", "--vary", "k_c=130:200:2")
    assert s["mode"] == "impedance"  # varying k_c means the controller
    m = _json("montecarlo", "--params", SPRING, "--dist", "u0=truncnormal:0.025:0.005:0.005:inf",
              "--samples", "200")  # fmt: skip
    assert m["mode"] == "passive"


def test_library_default_is_the_same_rule():
    p = dockfit.load_params_toml(SPRING)
    assert dockfit.simulate(p, 0.038, dense=False).mode == "passive"
    assert dockfit.simulate(p.merged({"k_c": 147.0}), 0.038, dense=False).mode == "impedance"
