"""Identified parameters as a distribution: one spring of ``dockfit identify --json``.

The identify output has a ``springs`` list, one object per distinct ``k_cp``. Each spring
gives, for each identified simulate parameter ``NAME`` (``p``, the damping ``b_c`` or the
friction ``f_cp``), the
value ``NAME``, its one-sigma ``NAME_stderr`` and ``NAME_status`` (``"identified"``,
``"bound"`` with ``NAME_bound``, or ``"not identifiable"``), and
``"covariance": {"names": [...], "matrix": [[...]]}`` over the identified names (SI). The
campaign's ``d_dc`` and ``d_dc_stderr`` are top-level keys (and ``d_dc`` may appear in a
spring's covariance). ``p_eq13`` (eq. 13's, which the passive simulation does not use) is
not sampled.

:func:`load_identified` picks the spring with the requested ``k_cp`` and returns an
:class:`IdentifiedDistribution`: the multivariate normal of those names, truncated to the
physical range (``p >= 0``, dampings ``>= 0``, ``d_dc > 0``) by rejection: normal vectors
are drawn in blocks and those outside the range discarded, in order, until the chunk has
its samples (refused when fewer than 1 in 1000 would be kept). ``--dist`` flags override
single names: such a name is dropped from the normal, whose other names keep their
marginal distribution.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import InputError, ParameterError

__all__ = ["IdentifiedDistribution", "identified_point", "load_identified"]

FArr = NDArray[np.float64]

_MIN_ACCEPT = 1e-3


@dataclass(frozen=True)
class IdentifiedDistribution:
    """A truncated multivariate normal over identified parameters.

    Attributes
    ----------
    names : tuple of str
        The sampled parameter keys.
    mean : ndarray
        Identified values (SI), shape (k,).
    cov : ndarray
        Covariance (SI), shape (k, k).
    k_cp : float
        The spring, N/m.
    source : str
        Where it came from (file and spring), for messages.
    fixed : dict
        Identified values without uncertainty information that the simulation still uses.
    bounded : dict
        Names the campaign only bounds (``NAME_status`` ``"bound"``): ``name -> (lo, hi)``,
        sampled uniformly over that interval, independently of the normal.
    """

    names: tuple[str, ...]
    mean: FArr
    cov: FArr
    k_cp: float
    source: str
    fixed: Mapping[str, float]
    bounded: Mapping[str, tuple[float, float]] = dataclasses.field(default_factory=dict)

    def without(self, drop: Sequence[str]) -> IdentifiedDistribution:
        """The marginal over the names not in ``drop``.

        Parameters
        ----------
        drop : sequence of str
            Names sampled otherwise (``--dist``).

        Returns
        -------
        IdentifiedDistribution
            The marginal distribution.
        """
        keep = [i for i, n in enumerate(self.names) if n not in drop]
        return IdentifiedDistribution(
            names=tuple(self.names[i] for i in keep),
            mean=self.mean[keep],
            cov=self.cov[np.ix_(keep, keep)],
            k_cp=self.k_cp,
            source=self.source,
            fixed={k: v for k, v in self.fixed.items() if k not in drop},
            bounded={k: v for k, v in self.bounded.items() if k not in drop},
        )

    @property
    def sampled(self) -> tuple[str, ...]:
        """Every name drawn: the normal's, then the bounded ones."""
        return (*self.names, *self.bounded)

    @property
    def label(self) -> str:
        """A short description."""
        parts = [
            f"{n}={m:.4g}±{math.sqrt(max(self.cov[i, i], 0.0)):.2g}"
            for i, (n, m) in enumerate(zip(self.names, self.mean, strict=True))
        ]
        parts += [f"{n} in [{lo:.4g}, {hi:.4g}] (bound)" for n, (lo, hi) in self.bounded.items()]
        return f"identified k_cp = {self.k_cp:g} N/m: " + ", ".join(parts)

    def _chol(self) -> FArr:
        k = len(self.names)
        if k == 0:
            return np.zeros((0, 0))
        try:
            L: FArr = np.linalg.cholesky(self.cov).astype(float)
            return L
        except np.linalg.LinAlgError:
            w, V = np.linalg.eigh(self.cov)
            out: FArr = np.asarray(V * np.sqrt(np.clip(w, 0.0, None))[None, :], dtype=float)
            return out

    def sample(self, rng: np.random.Generator, n: int) -> dict[str, FArr]:
        """``n`` draws inside the physical range (rejection).

        Parameters
        ----------
        rng : numpy.random.Generator
            The stream.
        n : int
            Number of draws.

        Returns
        -------
        dict of ndarray
            One array per name.

        Raises
        ------
        ParameterError
            When fewer than 1 in 1000 draws fall in the physical range.
        """
        from dockfit.probability.dists import lower_bound

        out = self._sample_normal(rng, n, lower_bound)
        for nm, (lo, hi) in self.bounded.items():
            out[nm] = rng.uniform(lo, hi, n)
        return out

    def _sample_normal(self, rng: np.random.Generator, n: int, lower_bound: Any) -> dict[str, FArr]:
        k = len(self.names)
        if k == 0 or n == 0:
            return {nm: np.zeros(n) for nm in self.names}
        L = self._chol()
        got: list[FArr] = []
        have = 0
        tried = 0
        while have < n:
            m = max(64, int(1.25 * (n - have)) + 16)
            z = rng.standard_normal((m, k))
            x = self.mean[None, :] + z @ L.T
            ok = np.ones(m, bool)
            for j, nm in enumerate(self.names):
                lo, strict = lower_bound(nm)
                ok &= (x[:, j] > lo) if strict else (x[:, j] >= lo)
            tried += m
            got.append(x[ok])
            have += int(ok.sum())
            if tried >= 4096 and have < _MIN_ACCEPT * tried:
                raise ParameterError(
                    f"{self.source}: fewer than 1 in {1 / _MIN_ACCEPT:.0f} draws of the identified "
                    f"{', '.join(self.names)} are physical (>= 0); give them with --dist instead"
                )
        xs = np.concatenate(got)[:n]
        return {nm: np.ascontiguousarray(xs[:, j]) for j, nm in enumerate(self.names)}

    def center(self) -> dict[str, float]:
        """Identified values, clipped into the physical range (a bounded name: its middle).

        Returns
        -------
        dict of float
            One value per name.
        """
        out = {n: max(float(v), 1e-12) for n, v in zip(self.names, self.mean, strict=True)}
        out.update({n: 0.5 * (lo + hi) for n, (lo, hi) in self.bounded.items()})
        return out


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, (int, float)) and math.isfinite(float(v)):
        return float(v)
    return None


def load_identified(
    path: str | Path,
    k_cp: float | None,
    *,
    needed_from_elsewhere: Sequence[str] = (),
    dist_names: Sequence[str] = (),
) -> IdentifiedDistribution:
    """Read one spring of an ``identify --json`` file as a distribution.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    k_cp : float
        Which spring (its ``k_cp``, N/m; matched to 1e-6 relative).
    needed_from_elsewhere : sequence of str
        Names the user gives otherwise (``--dist``, ``--params``, flags): they need not be
        identified.
    dist_names : sequence of str
        Names sampled by ``--dist``. A name the campaign only bounds is sampled uniformly
        over its bound unless it is here: a value from ``--params`` does not replace what
        the campaign says of that spring.

    Returns
    -------
    IdentifiedDistribution
        The truncated normal of the spring's identified names (and the campaign's
        ``d_dc``).

    Raises
    ------
    InputError
        When the file is unreadable, not JSON, or not of the identify shape (exit 4).
    ParameterError
        When no spring has that ``k_cp`` (exit 3), or a needed parameter (``p``, the
        damping, ``d_dc``) is not identified and not given otherwise.
    """
    p = Path(path)
    doc, springs = _read_identify_json(p)
    spring = _pick_spring(springs, k_cp, p.name)
    assert k_cp is not None
    source = f"{p.name}, spring k_cp = {k_cp:g} N/m"
    names, mean, C = _covariance(doc, spring, source)
    cand = _reported_names(spring)
    names, mean, C = _add_independent(doc, spring, cand, names, mean, C)
    _check_covariance(C, names, source)
    fixed, bounded = _the_rest(doc, spring, cand, names, source, needed_from_elsewhere, dist_names)
    return IdentifiedDistribution(
        names=tuple(names), mean=np.asarray(mean, dtype=float), cov=C, k_cp=float(k_cp),
        source=source, fixed=fixed, bounded=bounded,
    )  # fmt: skip


_HINT = "give the file 'dockfit identify CAMPAIGN --json FILE' wrote"

#: The spring's keys that ``simulate`` and ``design`` take from ``--identified`` (and the
#: campaign's ``d_dc``).
POINT_KEYS: tuple[str, ...] = ("k_cp", "p", "p_eq13", "b_c", "f_cp", "b_i", "b_i_frac")


def identified_point(path: str | Path, k_cp: float | None) -> tuple[dict[str, float], list[str]]:
    """The identified values of one spring, as parameters (``simulate`` / ``design``).

    Parameters
    ----------
    path : str or Path
        An ``identify --json`` file.
    k_cp : float
        Which spring (its nominal ``k_cp``, N/m).

    Returns
    -------
    values : dict
        ``k_cp`` (the identified one with ``--free-k-cp``), ``p``, ``p_eq13``, the damping
        and the campaign's ``d_dc``, where the file has them (SI).
    notes : list of str
        Warnings: a value the campaign only bounds (the fit's value at its limit is used),
        or one it cannot identify (left out).

    Raises
    ------
    InputError
        When the file is not an identify output.
    ParameterError
        When no spring has that ``k_cp`` (or none is given).
    """
    p = Path(path)
    doc, springs = _read_identify_json(p)
    spring = _pick_spring(springs, k_cp, p.name)
    source = f"{p.name}, spring k_cp = {k_cp:g} N/m"
    values: dict[str, float] = {}
    notes: list[str] = []
    for n in POINT_KEYS:
        v = _num(spring.get(n))
        status = spring.get(f"{n}_status")
        if v is None or status == "not identifiable":
            if status == "not identifiable":
                notes.append(f"{source}: {n} is not identifiable by the campaign; not taken")
            continue
        if status == "bound":
            b = _num(spring.get(f"{n}_bound"))
            side = ">=" if spring.get(f"{n}_bound_side") == "lower" else "<="
            what = f" ({n} {side} {b:.3g}, SI)" if b is not None else ""
            notes.append(f"{source}: {n} is only bounded{what}; the fit's value {v:.3g} is used")
        values[n] = v
    d_dc = _num(doc.get("d_dc"))
    if d_dc is not None:
        values["d_dc"] = d_dc
    return values, notes


def _read_identify_json(p: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The identify JSON and its ``springs`` list (InputError on anything else)."""
    from dockfit._files import read_input_bytes

    raw = read_input_bytes(
        p,
        "--identified file",
        missing_hint=_HINT,
        folder_hint="give the JSON file 'dockfit identify --json FILE' wrote",
    )
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"--identified {str(p)!r} is not JSON ({exc}); {_HINT}") from None
    springs = doc.get("springs") if isinstance(doc, dict) else None
    if not isinstance(springs, list) or not all(isinstance(s, dict) for s in springs):
        raise InputError(f"--identified {str(p)!r} has no 'springs' list; {_HINT}")
    return doc, springs


def _pick_spring(springs: list[dict[str, Any]], k_cp: float | None, name: str) -> dict[str, Any]:
    """The spring named by ``k_cp`` (the k_cp the campaign gave; --free-k-cp fits k_cp too)."""
    have = [_num(s.get("k_cp_nominal", s.get("k_cp"))) for s in springs]
    listed = ", ".join(f"{k:g}" for k in have if k is not None) or "none"
    if k_cp is None:
        raise ParameterError(
            f"--identified needs --k-cp K to choose the spring (in {name}: k_cp = {listed} N/m)"
        )
    match = [
        s
        for s, k in zip(springs, have, strict=True)
        if k is not None and abs(k - k_cp) <= 1e-6 * abs(k_cp)
    ]
    if not match:
        raise ParameterError(
            f"{name} has no spring with k_cp = {k_cp:g} N/m (its springs: k_cp = {listed} N/m); "
            "give one of those to --k-cp"
        )
    return match[0]


#: Parameter keys an identified spring may report that the passive simulation does not use.
_NOT_SAMPLED: frozenset[str] = frozenset({"p_eq13"})


def _covariance(
    doc: Mapping[str, Any], spring: Mapping[str, Any], source: str
) -> tuple[list[str], list[float], FArr]:
    """Names, values and covariance of the spring's joint normal (simulate parameters only)."""
    from dockfit.params import PARAM_KEYS

    cov_obj = spring.get("covariance")
    names: list[str] = []
    C = np.zeros((0, 0))
    if cov_obj is not None:
        try:
            names = [str(n) for n in cov_obj["names"]]
            C = np.asarray(cov_obj["matrix"], dtype=float).reshape(len(names), len(names))
        except (KeyError, TypeError, ValueError):
            raise InputError(
                f"{source}: 'covariance' must be {{'names': [...], 'matrix': [[...]]}}"
            ) from None
    # the parameters of the passive simulation only: p_eq13 (eq. 13's) and the like: no
    keep = [i for i, n in enumerate(names) if n in PARAM_KEYS and n not in _NOT_SAMPLED]
    names = [names[i] for i in keep]
    C = C[np.ix_(keep, keep)] if keep else np.zeros((0, 0))
    mean = []
    for n in names:
        v = _num(spring.get(n)) if n in spring else None
        if v is None and n == "d_dc":
            v = _num(doc.get("d_dc"))
        if v is None:
            raise InputError(f"{source}: {n} is in the covariance but has no value")
        mean.append(v)
    return names, mean, C


def _reported_names(spring: Mapping[str, Any]) -> list[str]:
    """The simulate parameters the spring reports (a ``_status`` or ``_stderr`` key)."""
    from dockfit.params import PARAM_KEYS

    return list(
        dict.fromkeys(
            k.rsplit("_", 1)[0]
            for k in spring
            if k.endswith(("_status", "_stderr"))
            and k.rsplit("_", 1)[0] in PARAM_KEYS
            and k.rsplit("_", 1)[0] not in _NOT_SAMPLED
        )
    )


def _add_independent(
    doc: Mapping[str, Any],
    spring: Mapping[str, Any],
    cand: list[str],
    names: list[str],
    mean: list[float],
    C: FArr,
) -> tuple[list[str], list[float], FArr]:
    """Identified names with a standard error but no covariance entry join, independent."""
    extra = [
        (n, _num(spring.get(n)), _num(spring.get(f"{n}_stderr")))
        for n in cand
        if n not in names and spring.get(f"{n}_status", "identified") == "identified"
    ]
    if "d_dc" not in names:
        extra.append(("d_dc", _num(doc.get("d_dc")), _num(doc.get("d_dc_stderr"))))
    names, mean = list(names), list(mean)
    for n, v, se in extra:
        if v is not None and se is not None:
            names.append(n)
            mean.append(v)
            C = _grow(C, se * se)
    return names, mean, C


def _check_covariance(C: FArr, names: list[str], source: str) -> None:
    """Finite, symmetric and positive semi-definite (InputError otherwise)."""
    if not np.all(np.isfinite(C)) or not np.allclose(C, C.T, rtol=1e-8, atol=0.0):
        raise InputError(f"{source}: the covariance matrix must be finite and symmetric")
    if names and np.min(np.linalg.eigvalsh(C)) < -1e-9 * max(
        float(np.max(np.abs(np.diag(C)))), 1e-300
    ):
        raise InputError(f"{source}: the covariance matrix is not positive semi-definite")


def _the_rest(
    doc: Mapping[str, Any],
    spring: Mapping[str, Any],
    cand: list[str],
    names: list[str],
    source: str,
    needed_from_elsewhere: Sequence[str],
    dist_names: Sequence[str],
) -> tuple[dict[str, float], dict[str, tuple[float, float]]]:
    """What the simulation needs besides the normal: fixed values and bounded intervals.

    p, the damping(s) the spring reports and the campaign's d_dc; a name the campaign does
    not determine must come from elsewhere (``--dist``, ``--params``, a flag), or it is a
    ParameterError naming the flag.
    """
    needed = ["p", *[n for n in cand if n not in ("p", "k_cp", "d_dc")], "d_dc"]
    fixed: dict[str, float] = {}
    bounded: dict[str, tuple[float, float]] = {}
    for n in dict.fromkeys(needed):
        if n in names or n in dist_names:
            continue
        interval = _bound_interval(spring, n)
        if interval is not None:
            bounded[n] = interval
            continue
        if n in needed_from_elsewhere:
            continue
        status = spring.get(f"{n}_status") if n != "d_dc" else None
        if n == "d_dc" and _num(doc.get("d_dc")) is not None:
            fixed[n] = float(doc["d_dc"])  # identified without a standard error
            continue
        if status in (None, "given") and n != "d_dc" and _num(spring.get(n)) is not None:
            fixed[n] = float(spring[n])  # e.g. the loss model's b_c = 0 or f_cp = 0
            continue
        what = {"bound": f"only bounded ({n} <= {spring.get(f'{n}_bound')})"}.get(
            str(status), "not identifiable" if status else "not identified"
        )
        flag = "--" + n.replace("_", "-")
        raise ParameterError(
            f"{source}: {n} is {what} by the campaign; give it with {flag} (or --params) or "
            f"--dist {n}=..."
        )
    return fixed, bounded


def _bound_interval(spring: Mapping[str, Any], n: str) -> tuple[float, float] | None:
    """The interval a one-sided bound leaves for ``n`` (lower limit: the physical 0)."""
    if spring.get(f"{n}_status") != "bound":
        return None
    bound = _num(spring.get(f"{n}_bound"))
    side = spring.get(f"{n}_bound_side", "upper")
    if bound is None or side != "upper" or bound <= 0:
        return None
    return (0.0, bound)


def _grow(C: FArr, var: float) -> FArr:
    k = C.shape[0]
    out = np.zeros((k + 1, k + 1))
    out[:k, :k] = C
    out[k, k] = var
    return out
