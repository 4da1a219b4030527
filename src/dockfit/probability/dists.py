"""Distributions of uncertain parameters: parsing ``--dist``, physical ranges, sampling.

``--dist NAME=KIND:ARGS`` with ``NAME`` a parameter key or ``u0``:

=============================  ======================================================
``normal:MEAN:SD``             normal; unbounded, so refused for every dockfit name (all
                               are non-negative): use ``truncnormal`` or ``lognormal``
``uniform:LO:HI``              uniform on ``[LO, HI]``
``lognormal:MEDIAN:SIGMA``     ``exp(N(log MEDIAN, SIGMA))`` (SIGMA of the log)
``truncnormal:MEAN:SD:LO:HI``  normal truncated to ``[LO, HI]`` (``HI`` may be ``inf``)
=============================  ======================================================

A distribution must stay inside the physical range of its quantity (masses, stiffnesses,
speeds, lengths and times positive; dampings and the pretension non-negative); one that
can leave it is refused with a line that says how to truncate it. Draws are made by
inverse transform from uniforms, so they depend only on the generator's stream.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import ParameterError, UsageError

__all__ = [
    "DIST_KINDS",
    "Distribution",
    "lower_bound",
    "parse_dist",
    "parse_dists",
]

FArr = NDArray[np.float64]

#: The kinds of ``--dist`` and their arguments.
DIST_KINDS: dict[str, tuple[str, ...]] = {
    "normal": ("MEAN", "SD"),
    "uniform": ("LO", "HI"),
    "lognormal": ("MEDIAN", "SIGMA"),
    "truncnormal": ("MEAN", "SD", "LO", "HI"),
}

#: Quantities that are positive (> 0); the other sampled names are non-negative (>= 0).
_POSITIVE = frozenset(
    {"m_c", "m_t", "m_pt", "k_cp", "k_c", "k_i", "d_dc", "t_d", "u0", "k_f", "m_f"}
)
_NON_NEGATIVE = frozenset({"p", "b_c", "b_i", "b_i_frac", "b_f"})

_UNITS = {
    "m_c": "kg", "m_t": "kg", "m_pt": "kg", "m_f": "kg", "k_cp": "N/m", "k_c": "N/m",
    "k_i": "N/m", "k_f": "N/m", "b_c": "N·s/m", "b_i": "N·s/m", "b_f": "N·s/m", "b_i_frac": "1",
    "p": "m", "d_dc": "m", "t_d": "s", "u0": "m/s",
}  # fmt: skip

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf"
_SPEC = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_-]*)\s*=\s*([A-Za-z]+)\s*((?::\s*[^:]*)*)$")


def lower_bound(name: str) -> tuple[float, bool]:
    """Physical lower bound of a sampled quantity.

    Parameters
    ----------
    name : str
        A parameter key or ``u0``.

    Returns
    -------
    (float, bool)
        The bound (0) and whether it is excluded (positive quantities).
    """
    return 0.0, name in _POSITIVE


@dataclass(frozen=True)
class Distribution:
    """One uncertain quantity.

    Attributes
    ----------
    name : str
        The parameter key or ``u0``.
    kind : str
        One of :data:`DIST_KINDS`.
    args : tuple of float
        The kind's arguments (SI units).
    """

    name: str
    kind: str
    args: tuple[float, ...]

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def label(self) -> str:
        """The ``--dist`` text of this distribution."""
        return f"{self.name}={self.kind}:" + ":".join(f"{a:g}" for a in self.args)

    @property
    def center(self) -> float:
        """The median, a value inside the support."""
        return float(self.ppf(np.array([0.5]))[0])

    def ppf(self, u: FArr) -> FArr:
        """Quantile function: the draws for uniforms ``u`` in (0, 1).

        Parameters
        ----------
        u : ndarray
            Uniform variates.

        Returns
        -------
        ndarray
            Values of the quantity (SI).
        """
        from scipy.special import ndtri

        a = self.args
        if self.kind == "uniform":
            return a[0] + (a[1] - a[0]) * u
        if self.kind == "lognormal":
            out: FArr = a[0] * np.exp(a[1] * ndtri(u))
            return out
        if self.kind == "normal":
            out = a[0] + a[1] * ndtri(u)
            return out
        from scipy.stats import truncnorm

        mean, sd, lo, hi = a
        out = np.asarray(truncnorm.ppf(u, (lo - mean) / sd, (hi - mean) / sd, loc=mean, scale=sd))
        return out

    def sample(self, rng: np.random.Generator, n: int) -> FArr:
        """``n`` draws.

        Parameters
        ----------
        rng : numpy.random.Generator
            The stream.
        n : int
            Number of draws.

        Returns
        -------
        ndarray
            The draws.
        """
        u = rng.random(n)
        u = np.where(u > 0.0, u, np.nextafter(0.0, 1.0))
        return self.ppf(u)


def _validate(d: Distribution) -> None:
    name, kind, a = d.name, d.kind, d.args
    unit = _UNITS.get(name, "")
    bound, strict = lower_bound(name)
    rel = ">" if strict else ">="
    if not all(math.isfinite(x) for x in a[:3]) or (
        kind != "truncnormal" and not all(map(math.isfinite, a))
    ):
        raise ParameterError(f"--dist {d.label}: the arguments must be finite numbers")
    if kind == "normal":
        if a[1] <= 0:
            raise ParameterError(f"--dist {d.label}: the standard deviation SD must be > 0")
        raise ParameterError(
            f"--dist {d.label}: a normal distribution can give {name} < 0, which is not physical "
            f"({name} must be {rel} 0); use truncnormal:{a[0]:g}:{a[1]:g}:0:inf or "
            f"lognormal:MEDIAN:SIGMA"
        )
    if kind == "uniform":
        lo, hi = a
        if lo >= hi:
            raise ParameterError(f"--dist {d.label}: LO must be less than HI")
        if lo < bound or (strict and lo <= bound):
            raise ParameterError(
                f"--dist {d.label}: LO = {lo:g} {unit} allows non-physical values ({name} must be "
                f"{rel} 0); give LO {rel} 0"
            )
    elif kind == "lognormal":
        med, sig = a
        if med <= 0:
            raise ParameterError(f"--dist {d.label}: the MEDIAN must be > 0")
        if sig <= 0:
            raise ParameterError(f"--dist {d.label}: SIGMA (of the log) must be > 0")
    elif kind == "truncnormal":
        mean, sd, lo, hi = a
        if sd <= 0:
            raise ParameterError(f"--dist {d.label}: the standard deviation SD must be > 0")
        if math.isnan(hi) or hi == -math.inf:
            raise ParameterError(f"--dist {d.label}: HI must be a number or inf")
        if lo >= hi:
            raise ParameterError(f"--dist {d.label}: LO must be less than HI")
        if lo < bound:
            raise ParameterError(
                f"--dist {d.label}: LO = {lo:g} {unit} allows non-physical values ({name} must be "
                f"{rel} 0); truncate at LO >= 0"
            )
        from scipy.special import ndtr

        mass = float(ndtr((hi - mean) / sd) - ndtr((lo - mean) / sd))
        if not mass > 1e-12:
            raise ParameterError(
                f"--dist {d.label}: [LO, HI] holds almost none of the normal's probability; "
                "check MEAN, SD, LO and HI"
            )
    if name == "b_i_frac" and kind == "uniform" and a[1] > 10:
        raise ParameterError(f"--dist {d.label}: b_i_frac is a fraction of eq. 21 (0.01-0.1)")


def parse_dist(spec: str, names: Sequence[str]) -> Distribution:
    """Parse one ``--dist NAME=KIND:ARGS``.

    Parameters
    ----------
    spec : str
        The option value, e.g. ``u0=truncnormal:0.038:0.004:0:inf``.
    names : sequence of str
        The names that may be sampled.

    Returns
    -------
    Distribution
        The validated distribution.

    Raises
    ------
    UsageError
        On bad syntax (exit 2).
    ParameterError
        On an unknown name, SD <= 0, LO >= HI, or a distribution that can give non-physical
        values (exit 3).
    """
    m = _SPEC.match(spec)
    example = "e.g. --dist u0=truncnormal:0.038:0.004:0:inf"
    if not m:
        raise UsageError(f"--dist {spec!r} is not NAME=KIND:ARGS ({example})")
    name, kind, rest = m.group(1).replace("-", "_"), m.group(2).lower(), m.group(3)
    if kind not in DIST_KINDS:
        raise UsageError(
            f"--dist {spec!r}: unknown kind {kind!r}; use one of {', '.join(DIST_KINDS)} ({example})"
        )
    parts = [p.strip() for p in rest.split(":")[1:]] if rest else []
    want = DIST_KINDS[kind]
    if len(parts) != len(want) or not all(re.fullmatch(_NUM, p) for p in parts):
        raise UsageError(
            f"--dist {spec!r}: {kind} takes {':'.join(want)} as numbers ({kind}:{':'.join(want)})"
        )
    if name not in names:
        raise ParameterError(f"--dist {name!r} is not a parameter; choose from {', '.join(names)}")
    return Distribution(name, kind, tuple(float(p) for p in parts))


def parse_dists(specs: Sequence[str], names: Sequence[str]) -> dict[str, Distribution]:
    """Parse repeated ``--dist`` options.

    Parameters
    ----------
    specs : sequence of str
        The option values.
    names : sequence of str
        The names that may be sampled.

    Returns
    -------
    dict
        ``{name: Distribution}`` in the given order.

    Raises
    ------
    UsageError
        On bad syntax or a name given twice.
    ParameterError
        On an invalid distribution.
    """
    out: dict[str, Distribution] = {}
    for s in specs:
        d = parse_dist(s, names)
        if d.name in out:
            raise UsageError(f"--dist {d.name} is given twice; give each name once")
        out[d.name] = d
    return out
