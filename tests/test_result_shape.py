"""Every result has one shape: to_dict, summary -> dict, fit_report -> str, _repr_html_,
to_pandas(kind), plot(kind) (lmfit's ModelResult, python-control's TimeResponseData)."""

from __future__ import annotations

import json

import matplotlib
import pandas as pd
import pytest

import dockfit

SPRING = dockfit.Params(
    m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, p=0.0008, k_c=147.0, d_dc=0.0103, t_d=1.5
)


@pytest.fixture(scope="module")
def results(paper_identified_full: object) -> dict[str, object]:
    from dockfit.identification import identify_campaign

    assert dockfit.identify is identify_campaign  # the shared paper result is dockfit.identify's
    return {
        "SimResult": dockfit.simulate(SPRING, 0.038),
        "MonteCarloResult": dockfit.montecarlo(
            SPRING, {"u0": "truncnormal:0.025:0.005:0.005:inf"}, samples=500, workers=1
        ),
        "DesignResult": dockfit.design(SPRING, u0=0.025),
        "IdentifyResult": paper_identified_full,  # dockfit.identify(load_campaign(paper))
    }


NAMES = ["SimResult", "MonteCarloResult", "DesignResult", "IdentifyResult"]


@pytest.mark.parametrize("name", NAMES)
def test_shape(results: dict[str, object], name: str) -> None:
    r = results[name]
    assert type(r).__name__ == name
    d = r.to_dict()
    json.dumps(d, allow_nan=True)  # JSON-able
    s = r.summary()
    assert isinstance(s, dict) and s
    json.dumps(s, allow_nan=True)
    rep = r.fit_report()
    assert isinstance(rep, str) and rep.strip()
    assert "<table" in r._repr_html_()
    kinds = type(r).table_kinds
    assert kinds, f"{name} has no tables"
    for kind in kinds:
        if name == "IdentifyResult" and kind == "cross_validation" and r.cv is None:
            continue
        assert isinstance(r.to_pandas(kind), pd.DataFrame)
    assert r.to_pandas().equals(r.to_pandas(next(iter(kinds))))
    with pytest.raises(ValueError, match="unknown table kind"):
        r.to_pandas("nonsense")


@pytest.mark.parametrize("name", NAMES)
def test_plot_kinds(results: dict[str, object], name: str) -> None:
    import matplotlib.pyplot as plt

    r = results[name]
    kinds = type(r).plot_kinds()
    if name == "DesignResult":
        assert kinds == ()
        with pytest.raises(ValueError, match="no figures"):
            r.plot()
        return
    assert kinds
    for kind in kinds:
        if name == "IdentifyResult" and kind == "cv" and r.cv is None:
            continue
        fig = r.plot(kind)
        assert isinstance(fig, matplotlib.figure.Figure)
        plt.close(fig)
    with pytest.raises(ValueError, match="unknown plot kind"):
        r.plot("nonsense")


def test_summary_is_a_subset_of_to_dict(results: dict[str, object]) -> None:
    for name in ("SimResult", "DesignResult"):
        r = results[name]
        d, s = r.to_dict(), r.summary()
        assert all(d[k] == v for k, v in s.items()), name


def test_montecarlo_summary_is_the_headline(results: dict[str, object]) -> None:
    r = results["MonteCarloResult"]
    s = r.summary()
    assert s["samples"] == 500 and s["n_points"] == 1
    assert s["p_docked"] == r.to_dict()["p_docked"]
    assert "P(docked)" in r.fit_report()
