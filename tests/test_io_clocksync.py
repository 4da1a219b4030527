"""Clock offset from the impact: recovered within a few ms across the parameter range."""

from __future__ import annotations

import numpy as np
import pytest

from dockfit.errors import NoImpactError
from dockfit.io.clocksync import estimate_clock_offset, force_pulse
from dockfit.io.recording import WrenchSeries
from dockfit.params import Params
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin

CASES = [
    # (m_c, m_t, k_cp, p, k_c, u0, mocap_hz, ft_hz, seed, drift)
    (23.0, 15.1, 130.0, 0.002, None, 0.019, 480, 1000, 1, 0.0),
    (23.0, 15.1, 220.0, 0.002, None, 0.038, 960, 7000, 2, 0.002),
    (19.2, 15.1, 270.0, 0.0, 300.0, 0.016, 480, 2000, 3, -0.001),
    (23.0, 17.15, 220.0, 0.002, None, 0.025, 960, 1000, 4, 0.0),
    (21.0, 16.0, 400.0, 0.0, 400.0, 0.040, 480, 5000, 5, 0.001),
]


@pytest.mark.parametrize("case", CASES)
def test_offset_recovered_within_a_few_ms(case):
    m_c, m_t, k_cp, p, k_c, u0, mhz, fhz, seed, drift = case
    params = Params(m_c=m_c, m_t=m_t, m_pt=0.003, k_cp=k_cp, p=p, k_c=k_c)
    tw = make_twin(
        params,
        u0,
        seed=seed,
        mocap=MocapConfig(rate_hz=mhz),
        ft=ForceSensorConfig(rate_hz=fhz),
        approach=ApproachConfig(duration_s=9.0, target_drift_mps=drift),
    )
    rng = np.random.default_rng(seed)
    true_off = int(rng.integers(-50, 50) * 1e9 + rng.integers(0, 10**9))
    w = tw.wrench
    shifted = WrenchSeries(t_ns=w.t_ns - true_off, force_n=w.force_n, torque_nm=w.torque_nm)
    ok_c = np.isfinite(tw.chaser.position_m).all(axis=1)
    ok_t = np.isfinite(tw.target.position_m).all(axis=1)
    from dockfit.io.recording import PoseSeries

    c = PoseSeries(t_ns=tw.chaser.t_ns[ok_c], position_m=tw.chaser.position_m[ok_c])
    t = PoseSeries(t_ns=tw.target.t_ns[ok_t], position_m=tw.target.position_m[ok_t])
    cs = estimate_clock_offset(c, t, shifted)
    err_ms = (cs.offset_ns - true_off) / 1e6
    assert abs(err_ms) < 4.0, f"offset error {err_ms:.2f} ms (stderr {cs.stderr_ns / 1e6:.2f})"
    assert 0 < cs.stderr_ns < 4e6
    assert abs(err_ms) < 4 * cs.stderr_ns / 1e6 + 0.3


def test_no_pulse_is_no_impact():
    rng = np.random.default_rng(0)
    n = 20000
    w = WrenchSeries(
        t_ns=np.arange(n, dtype=np.int64) * 1_000_000,
        force_n=rng.normal(0.3, 0.05, (n, 3)),
    )
    with pytest.raises(NoImpactError):
        force_pulse(w)
