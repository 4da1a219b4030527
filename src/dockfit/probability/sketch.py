"""Streaming statistics: the Wilson interval and a mergeable quantile sketch of t_tot.

:class:`LogSketch` is a log-bucket histogram (the DDSketch construction): a positive value
``x`` falls in bucket ``k = ceil(log(x) / log(gamma))`` with
``gamma = (1 + alpha) / (1 - alpha)``, and a quantile is reported as its bucket's
representative ``2 gamma**k / (gamma + 1)``, within relative accuracy ``alpha`` of the
exact sample quantile (the inverted-CDF definition: the smallest sample ``x`` with
``F(x) >= q``). Counts are integers, so merging sketches in any order gives the same
sketch: results do not depend on how the samples were chunked or on arrival order.
``inf`` (a probe that never leaves the drogue) has a bucket of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["ALPHA", "LogSketch", "wilson_interval"]

FArr = NDArray[np.float64]
IArr = NDArray[np.int64]

#: Relative accuracy of the t_tot quantiles.
ALPHA = 1e-3
_GAMMA = (1.0 + ALPHA) / (1.0 - ALPHA)
_LOG_GAMMA = math.log(_GAMMA)
_INF_KEY = np.iinfo(np.int64).max

#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054


def wilson_interval(k: IArr | int, n: IArr | int, z: float = Z95) -> tuple[FArr, FArr, FArr]:
    """Proportion and Wilson score interval.

    Parameters
    ----------
    k : int or ndarray
        Successes.
    n : int or ndarray
        Trials (NaN results where 0).
    z : float, optional
        Normal quantile of the interval (default 95 %).

    Returns
    -------
    p, lo, hi : ndarray
        ``k/n`` and the interval bounds.
    """
    k_ = np.asarray(k, dtype=float)
    n_ = np.asarray(n, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = k_ / n_
        z2 = z * z
        den = 1.0 + z2 / n_
        center = (p + z2 / (2 * n_)) / den
        half = z * np.sqrt(p * (1 - p) / n_ + z2 / (4 * n_ * n_)) / den
        lo = np.clip(center - half, 0.0, 1.0)
        hi = np.clip(center + half, 0.0, 1.0)
    bad = n_ <= 0
    return (np.where(bad, np.nan, p), np.where(bad, np.nan, lo), np.where(bad, np.nan, hi))


def bucket_keys(x: FArr) -> IArr:
    """Bucket index of each positive value (``inf`` gets its own key).

    Parameters
    ----------
    x : ndarray
        Positive values (finite or ``inf``).

    Returns
    -------
    ndarray of int64
        The keys.
    """
    x = np.asarray(x, dtype=float)
    fin = np.isfinite(x)
    out = np.full(x.shape, _INF_KEY, dtype=np.int64)
    out[fin] = np.ceil(np.log(x[fin]) / _LOG_GAMMA).astype(np.int64)
    return out


@dataclass
class LogSketch:
    """Counts of values per log bucket (mergeable, exact in its integer counts).

    Attributes
    ----------
    keys : ndarray of int64
        Sorted bucket keys.
    counts : ndarray of int64
        Values per bucket.
    """

    keys: IArr = field(default_factory=lambda: np.zeros(0, np.int64))
    counts: IArr = field(default_factory=lambda: np.zeros(0, np.int64))

    @classmethod
    def of(cls, x: FArr) -> LogSketch:
        """Sketch of some values.

        Parameters
        ----------
        x : ndarray
            Positive values (NaN are ignored).

        Returns
        -------
        LogSketch
            Their sketch.
        """
        x = np.asarray(x, dtype=float)
        k, c = np.unique(bucket_keys(x[~np.isnan(x)]), return_counts=True)
        return cls(k.astype(np.int64), c.astype(np.int64))

    @property
    def n(self) -> int:
        """Number of values."""
        return int(self.counts.sum())

    def merge(self, other: LogSketch) -> LogSketch:
        """The sketch of both sets of values.

        Parameters
        ----------
        other : LogSketch
            Another sketch.

        Returns
        -------
        LogSketch
            The merged sketch (``self`` and ``other`` unchanged).
        """
        if not other.keys.size:
            return self
        if not self.keys.size:
            return other
        k = np.concatenate([self.keys, other.keys])
        c = np.concatenate([self.counts, other.counts])
        u, inv = np.unique(k, return_inverse=True)
        return LogSketch(u.astype(np.int64), _sum_by(inv.ravel(), c, u.size))

    def quantile(self, q: float) -> float:
        """Quantile ``q`` (inverted CDF), within relative accuracy :data:`ALPHA`.

        Parameters
        ----------
        q : float
            Probability in [0, 1].

        Returns
        -------
        float
            The value (``inf`` when it falls among infinite values; NaN when empty).
        """
        n = self.n
        if n == 0:
            return math.nan
        rank = max(1, math.ceil(q * n - 1e-9))
        j = int(np.searchsorted(np.cumsum(self.counts), rank))
        key = int(self.keys[min(j, self.keys.size - 1)])
        if key == _INF_KEY:
            return math.inf
        return 2.0 * _GAMMA**key / (_GAMMA + 1.0)

    def histogram(self) -> tuple[FArr, FArr, int]:
        """Bucket edges, counts and the number of infinite values (for plots).

        Returns
        -------
        edges : ndarray
            ``gamma**(k-1), gamma**k`` bucket edges of the finite buckets, shape (m, 2).
        counts : ndarray
            Counts of those buckets.
        n_inf : int
            Values that are infinite.
        """
        fin = self.keys != _INF_KEY
        k = self.keys[fin].astype(float)
        edges = np.stack([_GAMMA ** (k - 1), _GAMMA**k], axis=1)
        return edges, self.counts[fin].astype(float), int(self.counts[~fin].sum())


def _sum_by(inv: IArr, c: IArr, m: int) -> IArr:
    out = np.zeros(m, np.int64)
    np.add.at(out, inv, c)
    return out
