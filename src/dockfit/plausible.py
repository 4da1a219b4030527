"""Plausibility of parameter values: a value no air-bearing docking run can have is a unit
mistake, and is refused with the likely mistake named.

The ranges of :data:`RANGES` are generous (an order of magnitude or more beyond the paper's
testbed and the air-bearing rigs we know of: 0.5-500 kg robots, millimetre cavities, mm/s
approaches) and documented in the README; a rig outside them passes with the commands'
``--no-unit-check``. A value outside its range is checked against the usual unit slips (mm
given as m, mm/s as m/s, g as kg, N/mm as N/m, ms as s): where a slip brings it into range,
the message names it and gives the value to use (``u0 = 38 m/s ...: did you mean mm/s?
give 0.038``). Standard library only.
"""

from __future__ import annotations

import math

from dockfit.errors import ParameterError

__all__ = ["RANGES", "check_plausible", "likely_slip"]

#: key -> (lowest, highest plausible value, SI unit, kind of quantity). ``u0`` is the
#: closing speed; the other keys are the experiment parameters'.
RANGES: dict[str, tuple[float, float, str, str]] = {
    "m_c": (0.05, 5000.0, "kg", "mass"),
    "m_t": (0.05, 5000.0, "kg", "mass"),
    "m_pt": (1e-5, 100.0, "kg", "mass"),
    "k_cp": (0.1, 1e6, "N/m", "stiffness"),
    "k_c": (0.1, 1e6, "N/m", "stiffness"),
    "p": (0.0, 0.1, "m", "length"),
    "p_eq13": (0.0, 0.1, "m", "length"),
    "b_c": (0.0, 1e4, "N·s/m", "damping"),
    "f_cp": (0.0, 100.0, "N", "force"),
    "k_i": (10.0, 1e10, "N/m", "stiffness"),
    "b_i": (0.0, 1e6, "N·s/m", "damping"),
    "b_i_frac": (0.0, 2.0, "1", "fraction"),
    "d_dc": (1e-4, 2.0, "m", "length"),
    "t_d": (1e-3, 120.0, "s", "time"),
    "u0": (1e-5, 2.0, "m/s", "speed"),
}

#: Kind of quantity -> (unit a value may have been given in, factor to the SI unit).
_SLIPS: dict[str, tuple[tuple[str, float], ...]] = {
    "length": (("mm", 1e-3), ("cm", 1e-2)),
    "speed": (("mm/s", 1e-3), ("cm/s", 1e-2)),
    "mass": (("g", 1e-3),),
    "stiffness": (("N/mm", 1e3),),
    "damping": (("N·s/mm", 1e3),),
    "force": (("mN", 1e-3),),
    "time": (("ms", 1e-3),),
    "fraction": (("%", 1e-2),),
}


def likely_slip(key: str, value: float) -> str | None:
    """The unit slip that brings an implausible value into range, as advice.

    Parameters
    ----------
    key : str
        A key of :data:`RANGES`.
    value : float
        The value as given (meant as SI).

    Returns
    -------
    str or None
        ``"did you mean mm/s? give 0.038"``, or None when no usual slip fits.
    """
    lo, hi, _unit, kind = RANGES[key]
    for unit, factor in _SLIPS.get(kind, ()):
        v = value * factor
        if lo <= v <= hi and v != 0.0:
            return f"did you mean {unit}? give {v:.6g}"
    return None


def check_plausible(key: str, value: float | None, source: str = "parameters") -> None:
    """Refuse a value that no air-bearing docking run can have, naming the likely slip.

    Parameters
    ----------
    key : str
        A key of :data:`RANGES` (others are not checked).
    value : float or None
        The value, SI (None: not given, nothing to check).
    source : str, optional
        Where it came from, for the message (``"--u0"``, a file name, ...).

    Raises
    ------
    ParameterError
        When a positive value lies outside its range; the message gives the range, the
        likely unit slip and the ``--no-unit-check`` escape. (Zero, negative and non-finite
        values are left to the parameters' own validation, which names the sign error.)
    """
    if value is None or key not in RANGES or not math.isfinite(value) or value <= 0.0:
        return  # not given, or a sign or finiteness error, which the validation names
    lo, hi, unit, _kind = RANGES[key]
    if lo <= value <= hi:
        return
    slip = likely_slip(key, value)
    shown = f"{value:g}" if unit == "1" else f"{value:g} {unit}"
    what = f"{source}: {key} = {shown}"
    advice = f": {slip}" if slip else ""
    raise ParameterError(
        f"{what} is not a value an air-bearing docking run can have (plausible: "
        f"{lo:g} to {hi:g} {unit}){advice}; for an unusual rig, pass --no-unit-check"
    )
