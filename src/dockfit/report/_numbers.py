"""Small conversions shared by the report's steps: unknown values are NaN, never errors.

:func:`stable` and :func:`stable_frame` round every number the report writes to
:data:`STABLE_DIGITS` significant digits first, so that the last-bit differences of floating
point (another BLAS, another order of summation) never flip a printed digit: two values that
differ by less than half a unit in the 12th digit print the same at any shorter precision.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

#: Significant digits every written number is rounded to before it is formatted.
STABLE_DIGITS = 12


def stable(x: Any) -> Any:
    """Round floats to :data:`STABLE_DIGITS` significant digits, inside lists and dicts too.

    Parameters
    ----------
    x : object
        A float, or a JSON-like structure holding floats; other values pass unchanged.

    Returns
    -------
    object
        The same structure with its finite floats rounded.
    """
    if isinstance(x, bool):
        return x
    if isinstance(x, float):
        return float(f"{x:.{STABLE_DIGITS}g}") if math.isfinite(x) else x
    if isinstance(x, dict):
        return {k: stable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return type(x)(stable(v) for v in x)
    return x


def stable_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy of a table with its float columns rounded as :func:`stable` does.

    Parameters
    ----------
    frame : pandas.DataFrame
        The table.

    Returns
    -------
    pandas.DataFrame
        The rounded copy (other columns unchanged).
    """
    out = frame.copy()
    for c in out.columns:
        if out[c].dtype.kind == "f":
            out[c] = [stable(float(v)) for v in out[c]]
        elif out[c].dtype == object:
            out[c] = [stable(v) for v in out[c]]
    return out


def as_float(x: Any) -> float:
    """``float(x)``, NaN when ``x`` is None or not a number."""
    try:
        f = float(x)
    except (TypeError, ValueError):
        return math.nan
    return f


def pct_error(pred: float, meas: float) -> float:
    """``100 |pred - meas| / |meas|`` (the paper's e), NaN when either is unknown or meas is 0."""
    if not (math.isfinite(pred) and math.isfinite(meas)) or meas == 0:
        return math.nan
    return 100.0 * abs(pred - meas) / abs(meas)


def scaled(v: Any, s: float) -> float:
    """``v * s``; NaN when ``v`` is unknown."""
    f = as_float(v)
    return f * s if math.isfinite(f) else math.nan


def to_mm(v: Any) -> float:
    """A length in m as mm; NaN when unknown."""
    return scaled(v, 1e3)


def yes_no(b: Any) -> str:
    """``"yes"`` or ``"no"``."""
    return "yes" if bool(b) else "no"


def fmt_pct(v: Any) -> str:
    """A percentage for a sentence (``"3.2 %"``), ``"n/a"`` when unknown."""
    f = as_float(v)
    return f"{f:.1f} %" if math.isfinite(f) else "n/a"


def fmt_mm(v: Any, se: Any) -> str:
    """A length in m with its standard error, for a sentence, in mm (``"10.3 ± 0.4 mm"``)."""
    f = as_float(v)
    if not math.isfinite(f):
        return "unknown"
    s = as_float(se)
    return f"{1e3 * f:.3g} ± {1e3 * s:.2g} mm" if math.isfinite(s) else f"{1e3 * f:.3g} mm"


def docked(t_tot: Any, t_d: Any) -> str:
    """Eq. 2's verdict ``t_tot >= t_d`` as ``"yes"``/``"no"``; empty when either is unknown."""
    a, b = as_float(t_tot), as_float(t_d)
    return yes_no(a >= b) if math.isfinite(a) and math.isfinite(b) else ""
