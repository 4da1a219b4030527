"""The paper's equations (theory.py) against the paper's own numbers."""

import numpy as np
import pytest

from dockfit import theory as T

SPRING_A = [(0.019, 168.0), (0.025, 157.0), (0.038, 147.0)]


@pytest.mark.parametrize(("u0", "k_c_table"), SPRING_A)
def test_eq13_reproduces_table1_spring_A(u0, k_c_table):
    mu = T.two_body_mass(23.0, 15.1)
    k_c = T.equivalent_stiffness_self_consistent(130.0, 0.002, u0, mu)
    assert abs(k_c - k_c_table) < 1.0
    # the closed form really is a fixed point of eq. 13 with the spec's amplitude
    A = T.chatter_amplitude(u0, mu, k_c)
    assert T.describing_function_stiffness(130.0, 0.002, A) == pytest.approx(k_c, rel=1e-12)
    assert T.pretension_from_stiffness(k_c, 130.0, u0, mu) == pytest.approx(0.002, rel=1e-12)


def test_worked_example_eq25():
    b_c = T.tip_critical_damping(0.003, 147.0)
    k_f, b_f = T.impedance_parameters(147.0, b_c, 0.003, 0.003, 23.0)
    assert k_f == pytest.approx(147.0192, abs=5e-5)
    assert b_f == pytest.approx(1.32833, abs=5e-6)
    k_p, k_d = T.controller_gains(k_f, b_f, 0.003, 0.003, 23.0)
    assert (k_p, k_d) == pytest.approx((147.0, b_c), rel=1e-12)


def test_eq8_reduces_to_eq10_when_mf_equals_mpt():
    rng = np.random.default_rng(1)
    F_i, dx, dv = rng.normal(size=(3, 50))
    k_p, k_d = T.controller_gains(150.0, 1.3, 0.003, 0.003, 23.0)
    f8 = T.impedance_force(F_i, dx, dv, m_f=0.003, b_f=1.3, k_f=150.0, m_pt=0.003, m_c=23.0)
    f10 = T.controller_force_pd(dx, dv, k_p, k_d)
    np.testing.assert_allclose(f8, f10, rtol=1e-12, atol=1e-14)


def test_vectorised_over_arrays():
    k = np.linspace(130, 400, 7)
    t = T.impact_time_from_params(k, T.tip_critical_damping(0.003, k), np.inf, np.inf, 23.0, 15.1)
    assert t.shape == (7,)
    assert np.all(np.diff(t) < 0)  # stiffer probe -> shorter impact (guideline ii)


def test_mass_effect_guideline_iii():
    t1 = T.impact_time_from_params(250.0, 0.0, np.inf, 0.0, 19.2, 15.1)
    t2 = T.impact_time_from_params(250.0, 0.0, np.inf, 0.0, 23.0, 15.1)
    assert t2 > t1


def test_series_limits():
    assert T.series_stiffness(100.0, np.inf) == 100.0
    assert T.series_stiffness(100.0, 100.0) == pytest.approx(50.0)
    assert T.series_damping(2.0, np.inf) == 2.0
    assert T.series_damping(0.0, 0.0) == 0.0


def test_kelvin_voigt_restitution_matches_table1_ratio():
    # Table 1 (sim.): u_rel_f/u_rel_0 = 0.9453 for m_c=23, m_t=15.1, m_pt=3 g, b_c of eq. 20.
    zeta = np.sqrt(0.003 / T.two_body_mass(23.0, 15.1))
    assert T.kelvin_voigt_restitution(zeta) * 38 == pytest.approx(35.92, abs=0.01)
    assert T.kelvin_voigt_restitution(0.0) == pytest.approx(1.0)


def test_times_and_success():
    assert T.entering_time(0.01, 0.02) == pytest.approx(0.5)
    assert T.exiting_time(0.01, 0.0) == np.inf
    assert T.total_time(0.5, 0.7, 0.6) == pytest.approx(1.8)
    assert T.docking_success(1.5, 1.5) is True
    assert T.docking_success(np.array([1.0, 2.0]), 1.5).tolist() == [False, True]


def test_predict_composes():
    pr = T.predict(
        m_c=23, m_t=15.1, m_pt=0.003, u_rel_0=0.038, k_cp=130, p=0.002, d_dc=0.0103, t_d=1.5
    )
    assert abs(pr.k_c - 147) < 1
    assert pr.t_tot == pytest.approx(pr.t_en + pr.t_imp + pr.t_ex)
    assert pr.docked is (pr.t_tot >= 1.5)
