"""Robust scale: the median absolute deviation, scaled to a standard deviation (numpy only).

One function for the robust noise estimates of the analysis (the F/T trace, the line fits,
the pulse and force-deflection residuals) and of the identification (the outlier screens).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["MAD_SCALE", "mad_sigma"]

#: ``1 / Phi^-1(3/4)`` to four figures: the MAD of a normal sample times this estimates its
#: standard deviation. Kept at exactly 1.4826 (the value used throughout), so results do not
#: move with a longer constant.
MAD_SCALE = 1.4826


def mad_sigma(x: ArrayLike) -> float:
    """Robust standard deviation ``1.4826 * median(|x - median(x)|)``.

    Parameters
    ----------
    x : array_like
        Sample (flattened).

    Returns
    -------
    float
        The scaled median absolute deviation; 0.0 for an empty sample (no scatter seen),
        not NaN.
    """
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return 0.0
    return float(MAD_SCALE * np.median(np.abs(a - np.median(a))))
