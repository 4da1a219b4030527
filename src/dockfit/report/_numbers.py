"""Small conversions shared by the report's steps: unknown values are NaN, never errors."""

from __future__ import annotations

import math
from typing import Any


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
