"""The exact pretensioned-spring model (theory) against the simulator and its own limits."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dockfit import theory as T
from dockfit.params import Params
from dockfit.sim import simulate

M_C, M_T, M_PT = 23.0, 15.1, 0.003
MU = float(T.slow_mode_mass(M_C, M_T, M_PT))


def test_slow_mode_mass_is_eq22_without_tip():
    assert T.slow_mode_mass(M_C, M_T, 0.0) == pytest.approx(T.two_body_mass(M_C, M_T))
    assert pytest.approx(M_C * (M_T + M_PT) / (M_C + M_T + M_PT)) == MU


def test_limits_of_the_closed_form():
    # p = 0: the Kelvin-Voigt contact (force-zero end)
    b = 3.0
    z = b / (2 * math.sqrt(130.0 * MU))
    r = T.pretensioned_spring_impact(130.0, 0.0, b, 0.038, MU)
    w_d = math.sqrt(130.0 / MU) * math.sqrt(1 - z * z)
    assert r.t_imp == pytest.approx(T.contact_phase(z) / w_d, rel=1e-12)
    assert r.u_rel_f == pytest.approx(T.kelvin_voigt_restitution(z) * 0.038, rel=1e-12)
    assert not r.on_stop
    # b_c = 0: the undamped atan relation, energy conserved, the tip lands on its stop
    r = T.pretensioned_spring_impact(130.0, 0.002, 0.0, 0.038, MU)
    assert r.t_imp == pytest.approx(T.pretensioned_impact_time_undamped(130.0, 0.002, 0.038, MU))
    assert r.u_rel_f == pytest.approx(0.038, rel=1e-12)
    assert r.on_stop
    # p = 0, b_c = 0: eq. 14's half period
    r = T.pretensioned_spring_impact(130.0, 0.0, 0.0, 0.038, MU)
    assert r.t_imp == pytest.approx(math.pi * math.sqrt(MU / 130.0), rel=1e-12)
    # overdamped slow mode: outside the closed form
    assert math.isnan(T.pretensioned_spring_impact(130.0, 0.002, 100.0, 0.038, MU).t_imp)


def test_integrators_worked_example_A3():
    """k 130, p 2 mm, 23/15.1 kg, 3 g, 38 mm/s: 0.7278 s exact, eq. 13 gives 0.773 s."""
    mu_base = float(T.two_body_mass(M_C + M_PT, M_T))  # the integrator's tip-on-the-base mass
    t = T.pretensioned_impact_time_undamped(130.0, 0.002, 0.038, mu_base)
    # the brief quotes 0.7278 s; the formula gives 0.72801 s with either mass convention
    assert t == pytest.approx(0.72801, abs=1e-5)
    assert T.pretensioned_impact_time_undamped(130.0, 0.002, 0.038, MU) == pytest.approx(
        t, abs=3e-4
    )
    r = simulate(
        Params(m_c=M_C, m_t=M_T, m_pt=M_PT, k_cp=130.0, p=0.002), 0.038, mode="passive", dense=False
    )
    assert r.t_imp == pytest.approx(0.7263, abs=2e-4)
    mu22 = T.two_body_mass(M_C, M_T)
    k_c = T.equivalent_stiffness_self_consistent(130.0, 0.002, 0.038, mu22)
    # eq. 14 with eq. 13's k_c = 147 N/m: 0.781 s (data/paper/README.md item 2: 0.782 s with
    # eq. 20's damping); the brief's 0.773 s does not follow from eq. 13/14
    assert math.pi * math.sqrt(mu22 / k_c) == pytest.approx(0.781, abs=1e-3)
    assert math.pi * math.sqrt(mu22 / k_c) - t > 0.05  # eq. 13 is 50 ms too long here


@pytest.mark.parametrize("k_cp", [100.0, 250.0, 400.0])
@pytest.mark.parametrize("p", [0.0, 0.0007, 0.003])
@pytest.mark.parametrize("b_c", [0.5, 3.0, 8.0])
def test_closed_form_is_the_simulators_slow_mode(k_cp, p, b_c):
    """Against simulate --mode passive: within 1.2 ms and 2 % of u0 (tip mass, finite k_i, b_i)."""
    for u0 in (0.010, 0.050):
        s = simulate(
            Params(m_c=M_C, m_t=M_T, m_pt=M_PT, k_cp=k_cp, p=p, b_c=b_c),
            u0,
            mode="passive",
            dense=False,
        )
        r = T.pretensioned_spring_impact(k_cp, p, b_c, u0, MU)
        assert abs(r.t_imp - s.t_imp) < 1.2e-3
        assert abs(r.u_rel_f - s.u_rel_f) < 0.02 * u0


def test_pretension_from_one_impact():
    for p in (0.0002, 0.001, 0.003):
        for u0 in (0.01, 0.03, 0.05):
            t = T.pretensioned_impact_time_undamped(220.0, p, u0, MU)
            assert T.pretension_from_impact_time(t, 220.0, u0, MU) == pytest.approx(p, rel=1e-9)
    # longer than the half period: less than no pretension
    assert T.pretension_from_impact_time(0.9, 130.0, 0.02, MU) < 0


def test_eq13_pretension_is_twice_the_physical_one_for_small_preloads():
    """Same t_imp: eq. 13 (with eq. 14, undamped) needs 2 p in the small-p limit."""
    mu22 = float(T.two_body_mass(M_C, M_T))
    for p, tol in ((1e-6, 1e-3), (1e-5, 1e-2)):
        t = T.pretensioned_impact_time_undamped(130.0, p, 0.02, mu22)
        k = mu22 * (math.pi / t) ** 2
        p13 = T.pretension_from_stiffness(k, 130.0, 0.02, mu22)
        assert p13 / p == pytest.approx(2.0, rel=tol)


@given(
    k=st.floats(50.0, 500.0),
    p=st.floats(0.0, 0.004),
    b=st.floats(0.0, 10.0),
    u0=st.floats(0.005, 0.06),
    dp=st.floats(1e-5, 1e-3),
)
def test_more_pretension_shortens_the_impact(k, p, b, u0, dp):
    mu = MU
    if b >= 1.8 * math.sqrt(k * mu):
        return
    a = T.pretensioned_spring_impact(k, p, b, u0, mu)
    c = T.pretensioned_spring_impact(k, p + dp, b, u0, mu)
    assert c.t_imp < a.t_imp
    assert 0 < a.u_rel_f <= u0 * (1 + 1e-12)


@given(k=st.floats(50.0, 500.0), p=st.floats(0.0, 0.004), u0=st.floats(0.005, 0.06))
def test_more_damping_means_lower_restitution(k, p, u0):
    lo = T.pretensioned_spring_impact(k, p, 1.0, u0, MU)
    hi = T.pretensioned_spring_impact(k, p, 4.0, u0, MU)
    assert hi.u_rel_f < lo.u_rel_f


def test_vectorised_shapes():
    P = np.linspace(0, 0.003, 4)[:, None]
    B = np.array([0.0, 1.0, 5.0])[None, :]
    r = T.pretensioned_spring_impact(200.0, P, B, 0.02, MU)
    assert np.shape(r.t_imp) == (4, 3) and np.shape(r.on_stop) == (4, 3)
    for i in range(4):
        for j in range(3):
            one = T.pretensioned_spring_impact(200.0, float(P[i, 0]), float(B[0, j]), 0.02, MU)
            assert one.t_imp == pytest.approx(r.t_imp[i, j], rel=1e-13)


# --- inversions of the paper's model (moved from identify) ---------------------------------


@pytest.mark.parametrize("zeta", [0.0, 1e-4, 0.01, 0.05, 0.2, 0.5, 0.9])
def test_damping_ratio_inverts_the_restitution(zeta):
    e = T.kelvin_voigt_restitution(zeta)
    assert T.damping_ratio_from_restitution(e) == pytest.approx(zeta, abs=1e-9)


def test_damping_ratio_edge_cases():
    assert T.damping_ratio_from_restitution(1.2) == 0.0
    assert math.isnan(T.damping_ratio_from_restitution(-0.1))
    assert math.isnan(T.damping_ratio_from_restitution(float("nan")))


@pytest.mark.parametrize("k_c", [80.0, 150.0, 400.0, 2000.0])
@pytest.mark.parametrize("zeta", [0.0, 0.03, 0.3])
@pytest.mark.parametrize("k_i", [math.inf, 1e5])
def test_stiffness_inverts_eq14(k_c, zeta, k_i):
    mu = float(T.two_body_mass(19.2, 17.15))
    k = float(T.series_stiffness(k_c, k_i))
    t = math.pi / (math.sqrt(k / mu) * math.sqrt(1 - zeta**2))
    assert T.stiffness_from_impact_time(t, mu, zeta, k_i) == pytest.approx(k_c, rel=1e-9)
    if zeta == 0:
        assert t == pytest.approx(
            T.impact_time_from_params(k_c, 0.0, k_i, 0.0, 19.2, 17.15), rel=1e-12
        )


def test_contact_damping_from_series():
    b_i = T.contact_damping_from_series(1.5, 2.0)
    assert float(T.series_damping(2.0, b_i)) == pytest.approx(1.5)
    assert math.isnan(T.contact_damping_from_series(2.5, 2.0))
    assert math.isnan(T.contact_damping_from_series(2.0, 2.0))


def test_cavity_length_inverts_eq1():
    d, u0, uf, t = 0.0103, 0.02, 0.017, 0.6
    tt = T.total_time(T.entering_time(d, u0), t, T.exiting_time(d, uf))
    assert T.cavity_length_from_times(tt, t, u0, uf) == pytest.approx(d, rel=1e-12)
    assert math.isnan(T.cavity_length_from_times(tt, t, u0, 0.0))


def test_describing_function_times_match_the_impedance_simulator():
    """Eq. 13's equivalent linear spring is what simulate --mode impedance solves with k_c."""
    mu = float(T.two_body_mass(23.0, 15.1))
    for k_c, b in ((150.0, 3.0), (300.0, 7.0)):
        r = simulate(
            Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_c=k_c, b_c=b), 0.025, mode="impedance",
            dense=False,
        )  # fmt: skip
        _, _, t, uf = T.describing_function_times(k_cp=k_c, p=0.0, b=b, u_rel_0=0.025, mu=mu)
        assert r.t_imp == pytest.approx(t, rel=3e-3)
        assert r.u_rel_f == pytest.approx(uf, rel=1e-3)
