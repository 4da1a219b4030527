"""SimResult: dict/JSON, DataFrame, plot, HTML, attributes and exact evaluation."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.cli import cli_json
from helpers.params import PAPER_MASS_FLAGS, WORKED_EXAMPLE

from dockfit.params import Params
from dockfit.sim import SimResult, simulate

SPEC = ("t_imp", "u_rel_f", "restitution", "peak_force", "t_en", "t_ex", "t_tot", "docked")


@pytest.fixture(scope="module")
def res() -> SimResult:
    return simulate(WORKED_EXAMPLE, 0.038)


def test_to_dict_has_spec_keys_and_is_json(res: SimResult) -> None:
    d = res.to_dict()
    for k in SPEC:
        assert k in d
    assert d["docked"] is False
    assert d["t_tot"] == pytest.approx(d["t_en"] + d["t_imp"] + d["t_ex"])
    assert d["t_en"] == pytest.approx(0.0103 / 0.038)
    assert d["t_ex"] == pytest.approx(0.0103 / d["u_rel_f"])
    assert d["params"]["k_c"] == 147.0 and d["params"]["b_i"] > 0
    assert d["events"][0] == {"t": 0.0, "kind": "contact_start"}
    back = json.loads(json.dumps(d, allow_nan=False))  # plain, strict JSON as it is
    assert back["n_contacts"] == len(res.contact_intervals)


def test_nulls_without_cavity_length(capsys: pytest.CaptureFixture[str]) -> None:
    r = simulate(Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_c=147.0), 0.02, dense=False)
    d = r.to_dict()
    assert d["t_en"] is None and d["t_ex"] is None and d["t_tot"] is None and d["docked"] is None
    # and as null in the command's JSON
    d = cli_json(capsys, "simulate", *PAPER_MASS_FLAGS, "--k-c", "147", "--u0", "0.02")
    assert d["t_en"] is None and d["t_ex"] is None and d["t_tot"] is None and d["docked"] is None


def test_histories_dataframe_and_evaluate(res: SimResult) -> None:
    df = res.to_pandas()
    assert list(df.columns) == ["x_c", "v_c", "x_pt", "v_pt", "x_t", "v_t", "F_i", "F_c"]
    assert df.index.name == "t" and np.all(np.diff(df.index.values) > 0)
    assert df.index[0] < 0 < res.t_imp < df.index[-1]
    ev = res.evaluate(res.t[::97])
    assert np.allclose(ev["F_i"], res.F_i[::97]) and np.allclose(ev["x_t"], res.x_t[::97])
    # contact and controller forces are almost identical for the 3 g tip (Fig. 7a/d)
    mid = (res.t > 0.1 * res.t_imp) & (res.t < 0.9 * res.t_imp)
    assert np.allclose(res.F_c[mid], res.F_i[mid], rtol=2e-2, atol=1e-3)
    assert res.peak_force_controller < res.peak_force  # the KV damping spike at first contact


def test_attributes_and_repr(res: SimResult) -> None:
    assert res.k_c == 147.0 and res.k_i == 1e5 and res.m_f == 0.003
    assert res.k_f == pytest.approx(147.0192, abs=1e-4)
    with pytest.raises(AttributeError):
        _ = res.no_such_thing
    html = res._repr_html_()
    assert "t_imp" in html and "<table>" in html
    assert "SimResult" in repr(res)


def test_plot_fig7(res: SimResult) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = res.plot()
    assert isinstance(fig, matplotlib.figure.Figure)
    axes = fig.axes
    assert len(axes) == 2
    assert axes[0].get_lines()[0].get_ydata().max() == pytest.approx(res.F_i.max())
    fig2, ax = plt.subplots()
    assert res.plot(ax=ax) is fig2
    assert len(ax.get_lines()) == 2
    plt.close("all")
