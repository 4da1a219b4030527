"""The vectorised exact simulator against run_exact (event by event) and solve_ivp."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from dockfit.errors import ParameterError
from dockfit.params import Params
from dockfit.sim import batch as batch_mod
from dockfit.sim.batch import ModelBatch, run_batch_exact
from dockfit.sim.core import Model, run_exact
from dockfit.sim.model import RESOLVE_NAMES, resolve_batch, resolve_model
from dockfit.sim.reference import run_ivp

PAPER = dict(m_c=23.0, m_t=15.1)


def _random_models(seed: int, n: int) -> tuple[list[Model], np.ndarray, list[str]]:
    """Both modes over the whole range: p 0-3 mm, k 100-400 N/m, u0 10-50 mm/s,
    m_pt 3 g-3 kg, k_i 1e4-1e7 N/m, b_i_frac 0.01-0.1, some eq. 8 feed-through."""
    rng = np.random.default_rng(seed)
    models, u0s, kinds = [], [], []
    for _ in range(n):
        kind = str(rng.choice(["impedance", "passive", "pretension"]))
        m_pt = float(10 ** rng.uniform(math.log10(0.003), math.log10(3.0)))
        k = float(rng.uniform(100.0, 400.0))
        common = dict(PAPER, m_pt=m_pt, k_i=float(10 ** rng.uniform(4, 7)),
                      b_i_frac=float(rng.uniform(0.01, 0.1)))  # fmt: skip
        u0 = float(rng.uniform(0.01, 0.05))
        if kind == "pretension":
            p = Params(**common, k_cp=k, p=float(rng.uniform(0.0, 0.003)))
            m, _ = resolve_model(p, u0, mode="passive")
        elif kind == "impedance" and rng.random() < 0.3:
            m, _ = resolve_model(Params(**common, k_c=k), u0, m_f=m_pt * float(rng.uniform(0.5, 3)))
        else:
            m, _ = resolve_model(Params(**common, k_c=k), u0, mode=kind)
        models.append(m)
        u0s.append(u0)
        kinds.append(kind)
    return models, np.array(u0s), kinds


def _exact_outputs(m: Model, u0: float) -> tuple[list[tuple[float, str]], float, float, float]:
    tr = run_exact(m, u0)
    y = tr.final_state
    v_cm = (m.m_c * y[1] + m.m_pt * y[3]) / m.M_c
    return tr.events, float(tr.contact_intervals[-1, 1]), float(y[5] - v_cm), tr.peak_force


def _assert_same(b: object, i: int, m: Model, u0: float) -> None:
    ev, t_imp, u_rel_f, peak = _exact_outputs(m, u0)
    assert b.ok[i]  # type: ignore[attr-defined]
    got = b.events[i]  # type: ignore[attr-defined]
    assert [k for _, k in got] == [k for _, k in ev], (m, u0)
    te = np.array([t for t, _ in ev])
    tb = np.array([t for t, _ in got])
    assert np.allclose(tb, te, rtol=1e-9, atol=1e-12), (m, u0)
    assert b.t_imp[i] == pytest.approx(t_imp, rel=1e-9)  # type: ignore[attr-defined]
    assert b.u_rel_f[i] == pytest.approx(u_rel_f, rel=1e-9)  # type: ignore[attr-defined]
    assert b.peak_force[i] == pytest.approx(peak, rel=1e-9)  # type: ignore[attr-defined]


@pytest.mark.parametrize("seed", [0, 1])
def test_same_events_and_results_as_run_exact_across_the_range(seed: int) -> None:
    models, u0, _ = _random_models(seed, 120)
    b = run_batch_exact(models, u0, record_events=True)
    assert b.n_fallback == 0
    n_contacts = np.asarray(b.n_contacts)
    assert (n_contacts > 1).any() and (n_contacts == 1).any()  # chatter and single contacts
    seen = {k for ev in b.events or [] for _, k in ev}
    assert {"contact_start", "contact_end", "stop_lift", "stop_hit"} <= seen
    for i, (m, u) in enumerate(zip(models, u0, strict=True)):
        _assert_same(b, i, m, float(u))


CASES = {
    # the Kelvin-Voigt force b_i u0 exceeds the preload: the tip lifts at contact start
    "instant-lift": (Params(**PAPER, m_pt=0.003, k_cp=130.0, p=0.002), 0.038, "passive", {}),
    # a large preload holds the tip on its stop while in contact first
    "stuck-contact": (
        Params(**PAPER, m_pt=0.003, k_cp=400.0, p=0.003, b_i_frac=0.01),
        0.01,
        "passive",
        {},
    ),
    "pretension-no-bi": (
        Params(**PAPER, m_pt=0.003, k_cp=130.0, p=0.002, b_i=0.0),
        0.025,
        "passive",
        {},
    ),
    "heavy-tip-chatter": (Params(**PAPER, m_pt=3.0, k_c=147.0), 0.038, "impedance", {}),
    "heavy-tip-pretension": (Params(**PAPER, m_pt=3.0, k_cp=130.0, p=0.002), 0.03, "passive", {}),
    "soft-contact": (
        Params(**PAPER, m_pt=0.003, k_c=147.0, k_i=1e4, b_i_frac=0.01),
        0.03,
        "impedance",
        {},
    ),
    "eq8-feed-through": (Params(**PAPER, m_pt=0.003, k_c=147.0), 0.025, "impedance", {"m_f": 0.01}),
    "kf-bf": (Params(**PAPER, m_pt=0.003), 0.02, "impedance", {"k_f": 250.0, "b_f": 3.0}),
    "passive-no-pretension": (Params(**PAPER, m_pt=0.003, k_cp=220.0), 0.018, "passive", {}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_named_cases_match_run_exact_and_solve_ivp(name: str) -> None:
    p, u0, mode, kw = CASES[name]
    m, _ = resolve_model(p, u0, mode=mode, **kw)
    b = run_batch_exact([m], np.array([u0]), record_events=True)
    assert b.n_fallback == 0
    _assert_same(b, 0, m, u0)
    ref = run_ivp(m, u0)
    assert [k for _, k in b.events[0]] == [k for _, k in ref.events]  # type: ignore[index]
    ci = ref.contact_intervals
    y = ref.final_state
    u_ref = y[5] - (m.m_c * y[1] + m.m_pt * y[3]) / m.M_c
    assert b.t_imp[0] == pytest.approx(ci[-1, 1], rel=1e-6)
    assert b.u_rel_f[0] == pytest.approx(u_ref, rel=1e-6)
    if name == "instant-lift":
        assert [k for _, k in b.events[0]][:2] == ["contact_start", "stop_lift"]  # type: ignore[index]
        assert b.events[0][1][0] == 0.0  # type: ignore[index]
    if name == "stuck-contact":
        assert b.events[0][1][1] == "stop_lift" and b.events[0][1][0] > 0  # type: ignore[index]
    if "chatter" in name:
        assert b.n_contacts[0] > 2


def test_a_sample_does_not_depend_on_its_batch() -> None:
    models, u0, _ = _random_models(3, 40)
    whole = run_batch_exact(models, u0)
    for i in (0, 7, 19, 39):
        alone = run_batch_exact([models[i]], u0[i : i + 1])
        assert alone.t_imp[0] == whole.t_imp[i]  # bit for bit
        assert alone.u_rel_f[0] == whole.u_rel_f[i]
        assert alone.peak_force[0] == whole.peak_force[i]
    rev = run_batch_exact(models[::-1], u0[::-1])
    assert np.array_equal(rev.t_imp[::-1], whole.t_imp)
    assert np.array_equal(rev.u_rel_f[::-1], whole.u_rel_f)


def test_samples_beyond_the_event_cap_fall_back_to_run_exact(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    p, u0, mode, kw = CASES["heavy-tip-chatter"]
    m, _ = resolve_model(p, u0, mode=mode, **kw)
    m2, _ = resolve_model(*CASES["instant-lift"][:2], mode="passive")
    monkeypatch.setattr(batch_mod, "MAX_BATCH_EVENTS", 4)
    b = run_batch_exact([m, m2], np.array([u0, 0.038]), record_events=True)
    assert b.fallback.tolist() == [True, False] and b.n_fallback == 1
    _assert_same(b, 0, m, u0)
    _assert_same(b, 1, m2, 0.038)
    off = run_batch_exact([m], np.array([u0]), fallback=False)
    assert not off.ok[0] and np.isnan(off.t_imp[0]) and off.error[0]


def test_model_batch_round_trip() -> None:
    models, _, _ = _random_models(5, 5)
    mb = ModelBatch.from_models(models)
    assert len(mb) == 5 and [mb.model(i) for i in range(5)] == models
    assert mb.take(np.array([3, 1])).model(0) == models[3]


# ---------------------------------------------------------------------------------------
# vectorised parameter resolution
# ---------------------------------------------------------------------------------------


def _random_param_sets(seed: int, n: int, mode: str) -> list[dict[str, float | None]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        d: dict[str, float | None] = {k: None for k in RESOLVE_NAMES}
        d.update(m_c=float(rng.uniform(5, 50)), m_t=float(rng.uniform(5, 50)),
                 m_pt=float(10 ** rng.uniform(-3, 0.5)), u0=float(rng.uniform(0.005, 0.1)))  # fmt: skip
        choice = rng.integers(0, 5) if mode == "impedance" or rng.random() < 0.1 else 4
        if choice == 4:
            d[str(rng.choice(["k_c", "k_cp"]))] = float(rng.uniform(50, 500))
            d["p"] = float(rng.choice([0.0, 0.002])) if rng.random() < 0.7 else None
        if choice == 0:
            d["k_c"] = float(rng.uniform(50, 500))
        elif choice == 1:
            d.update(k_cp=float(rng.uniform(50, 500)), p=float(rng.uniform(0, 0.004)))
        elif choice == 2:
            d.update(k_f=float(rng.uniform(50, 500)), b_f=float(rng.uniform(0, 5)))
        elif choice == 3:
            d["k_f"] = float(rng.uniform(50, 500))
        if rng.random() < 0.5:
            d["b_c"] = float(rng.uniform(0, 20))
        if rng.random() < (0.3 if mode == "impedance" else 0.02):
            d["m_f"] = float(rng.uniform(0.5, 3)) * float(d["m_pt"])  # type: ignore[arg-type]
        if rng.random() < 0.3:
            d["b_i"] = float(rng.uniform(0, 200))
        elif rng.random() < 0.5:
            d["b_i_frac"] = float(rng.uniform(0.01, 0.1))
        if rng.random() < 0.5:
            d["k_i"] = float(10 ** rng.uniform(4, 7))
        if rng.random() < 0.15:  # something wrong
            bad = str(rng.choice(["m_t", "u0", "k_c", "b_c", "k_i", "m_pt"]))
            d[bad] = float(rng.choice([-1.0, 0.0, 1e300, math.inf]))
        if rng.random() < 0.05:
            d["m_c"] = None
        out.append(d)
    return out


@pytest.mark.parametrize("mode", ["impedance", "passive"])
def test_resolve_batch_equals_resolve_model(mode: str) -> None:
    sets = _random_param_sets(11 if mode == "passive" else 12, 300, mode)
    cols = {k: np.array([math.nan if s[k] is None else s[k] for s in sets]) for k in RESOLVE_NAMES}
    rb = resolve_batch(cols, mode)
    n_bad = 0
    for i, s in enumerate(sets):
        params = Params(**{k: s[k] for k in RESOLVE_NAMES if k not in ("u0", "k_f", "b_f", "m_f")})
        try:
            m, res = resolve_model(params, s["u0"], mode=mode, k_f=s["k_f"], b_f=s["b_f"],
                                   m_f=s["m_f"])  # type: ignore[arg-type]  # fmt: skip
        except ParameterError as exc:
            n_bad += 1
            assert not rb.ok[i], s
            assert rb.error[i] == exc.message
            continue
        assert rb.ok[i], (s, rb.error[i])
        for k in ("k_p", "k_d", "gamma", "preload", "k_i", "b_i"):
            assert rb.values[k][i] == getattr(m, k), k  # the same formulas, bit for bit
        for k in ("k_c", "b_c", "b_i_frac", "mu", "mu_c_ef"):
            assert rb.values[k][i] == res[k], k
    assert 10 < n_bad < 200


def test_the_sim_package_has_no_import_cycle() -> None:
    """Every sim module imports only modules below it, never the package itself."""
    import dockfit.sim

    root = Path(dockfit.sim.__file__).parent
    graph: dict[str, set[str]] = {}
    for f in root.glob("*.py"):
        name = "dockfit.sim" if f.stem == "__init__" else f"dockfit.sim.{f.stem}"
        deps: set[str] = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.module.startswith("dockfit.sim")
            ):
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("dockfit.sim")}
        graph[name] = deps
    for name, deps in graph.items():
        if name != "dockfit.sim":
            assert "dockfit.sim" not in deps, f"{name} imports the sim package (a cycle)"
    state: dict[str, int] = {}

    def visit(n: str, path: list[str]) -> None:
        if state.get(n) == 1:
            raise AssertionError(f"import cycle: {' -> '.join([*path, n])}")
        if state.get(n) == 2:
            return
        state[n] = 1
        for d in graph.get(n, ()):
            visit(d, [*path, n])
        state[n] = 2

    for n in graph:
        visit(n, [])
