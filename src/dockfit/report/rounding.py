"""Stable rounding of every number the report writes.

:func:`stable` and :func:`stable_frame` round to :data:`STABLE_DIGITS` significant digits
first, so that the last-bit differences of floating point (another BLAS, another order of
summation) never flip a printed digit: two values that differ by less than half a unit in
the 12th digit print the same at any shorter precision.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["STABLE_DIGITS", "stable", "stable_frame"]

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
