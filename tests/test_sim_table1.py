"""Acceptance: the paper's Table 1 simulated u_rel,f column, and its insensitivity to the contact model."""

from __future__ import annotations

import numpy as np
import pytest

from dockfit.params import DEFAULT_B_I_FRAC, DEFAULT_K_I, Params
from dockfit.sim import simulate

# (case, m_c kg, m_t kg, k_c N/m, u0 mm/s, printed simulated u_rel_f mm/s); m_pt = 3 g.
TABLE1 = [
    ("A-1", 23.0, 15.1, 168.0, 19.0, 17.96),
    ("A-2", 23.0, 15.1, 157.0, 25.0, 23.63),
    ("A-3", 23.0, 15.1, 147.0, 38.0, 35.92),
    ("B-1", 23.0, 15.1, 268.0, 15.0, 14.18),
    ("B-2", 23.0, 15.1, 262.0, 18.0, 17.02),
    ("B-3", 23.0, 15.1, 242.0, 38.0, 35.92),
    ("C-1", 23.0, 15.1, 335.0, 16.0, 15.12),
    ("C-2", 23.0, 15.1, 398.0, 25.0, 23.63),
    ("C-3", 23.0, 15.1, 298.0, 29.0, 27.41),
    ("D", 19.2, 15.1, 253.0, 22.0, 20.75),
    ("E", 23.0, 17.15, 260.0, 18.0, 17.05),
]


def _case(m_c: float, m_t: float, k_c: float, **kw: float) -> Params:
    return Params(m_c=m_c, m_t=m_t, m_pt=0.003, k_c=k_c, **kw)


def test_defaults_are_the_documented_ones() -> None:
    assert DEFAULT_K_I == 1e5
    assert DEFAULT_B_I_FRAC == 0.05
    r = simulate(_case(23.0, 15.1, 147.0), 0.038, dense=False)
    assert r.k_i == DEFAULT_K_I
    assert r.b_i_frac == pytest.approx(DEFAULT_B_I_FRAC)
    # b_c from eq. 20 and the gains of eq. 12
    assert r.b_c == pytest.approx(2.0 * np.sqrt(0.003 * 147.0))
    assert r.k_p == 147.0 and r.k_d == r.b_c


@pytest.mark.parametrize("case", TABLE1, ids=[c[0] for c in TABLE1])
def test_table1_u_rel_f_within_005_mm_s(
    case: tuple[str, float, float, float, float, float],
) -> None:
    _, m_c, m_t, k_c, u0, expected = case
    r = simulate(_case(m_c, m_t, k_c), u0 * 1e-3, mode="impedance", dense=False)
    assert abs(r.u_rel_f * 1e3 - expected) < 0.05
    # the separation is the slow mode's: one contact interval at these parameters
    assert len(r.contact_intervals) >= 1
    assert 0.9 < r.restitution < 1.0


@pytest.mark.parametrize("case", TABLE1, ids=[c[0] for c in TABLE1])
def test_table1_insensitive_to_contact_model(
    case: tuple[str, float, float, float, float, float],
) -> None:
    """k_i over 1e4..1e7 N/m and b_i_frac over 0.01..0.1 barely move u_rel_f."""
    _, m_c, m_t, k_c, u0, expected = case
    vals = {}
    for k_i in (1e4, 1e5, 1e6, 1e7):
        for frac in (0.01, 0.05, 0.1):
            r = simulate(_case(m_c, m_t, k_c, k_i=k_i, b_i_frac=frac), u0 * 1e-3, dense=False)
            vals[(k_i, frac)] = r.u_rel_f * 1e3
    v = np.array(list(vals.values()))
    # whole range: spread below 0.3 % of the value (k_i = 1e4 N/m is only 25 k_c)
    assert (v.max() - v.min()) / expected < 3e-3
    # k_i >= 1e5 N/m: every combination reproduces the printed value within 0.05 mm/s
    stiff = np.array([x for (k_i, _), x in vals.items() if k_i >= 1e5])
    assert np.all(np.abs(stiff - expected) < 0.05)
