"""Parameter sets that several tests use (all immutable)."""

from __future__ import annotations

from types import MappingProxyType

from dockfit.params import Params

#: The paper's Chaser, Target and probe-tip masses (kg): ``Params(**PAPER_MASSES, ...)``.
PAPER_MASSES = MappingProxyType({"m_c": 23.0, "m_t": 15.1, "m_pt": 0.003})
#: The same masses as command-line flags.
PAPER_MASS_FLAGS = ("--m-c", "23", "--m-t", "15.1", "--m-pt", "0.003")

#: The paper's worked example (impedance, k_c = 147 N/m) with its cavity and docking time.
WORKED_EXAMPLE = Params(**PAPER_MASSES, k_c=147.0, d_dc=0.0103, t_d=1.5)
#: Spring A (k_cp = 130 N/m, 2 mm pretension) with the cavity and docking time: the twin's
#: passive probe of case A-3 and of the loader tests' shared run.
SPRING_A_TWIN = Params(**PAPER_MASSES, k_cp=130.0, p=0.002, d_dc=0.0103, t_d=1.5)
