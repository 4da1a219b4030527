"""Experiment parameters: the keys of the spec, their validation and their sources.

Parameters come from a TOML file (``--params``), from an MCAP metadata record named
``dockfit.experiment`` (values as decimal strings) and from command-line flags; later
sources override earlier ones (:meth:`Params.merged`). Unknown keys are an error, so a
typo cannot pass silently. All values are SI (kg, m, s, N/m, N·s/m).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from dockfit.errors import ParameterError

__all__ = [
    "DEFAULT_B_I_FRAC",
    "DEFAULT_K_I",
    "PARAM_KEYS",
    "PARAM_UNITS",
    "Params",
    "load_params_toml",
    "parse_params_mapping",
]

#: The experiment-parameter keys of the spec, in order.
PARAM_KEYS: tuple[str, ...] = (
    "m_c",
    "m_t",
    "m_pt",
    "k_cp",
    "p",
    "p_eq13",
    "k_c",
    "b_c",
    "f_cp",
    "k_i",
    "b_i",
    "b_i_frac",
    "d_dc",
    "t_d",
)

#: SI unit of each key (for messages and reports).
PARAM_UNITS: dict[str, str] = {
    "m_c": "kg",
    "m_t": "kg",
    "m_pt": "kg",
    "k_cp": "N/m",
    "p": "m",
    "p_eq13": "m",
    "k_c": "N/m",
    "b_c": "N·s/m",
    "f_cp": "N",
    "k_i": "N/m",
    "b_i": "N·s/m",
    "b_i_frac": "1",
    "d_dc": "m",
    "t_d": "s",
}

#: Probe–drogue contact stiffness used when none is given (N/m). The paper gives none;
#: results are insensitive to it as long as ``k_i >> k_c`` (tested).
DEFAULT_K_I: float = 1.0e5

#: Contact damping as a fraction of eq. 21 when neither ``b_i`` nor ``b_i_frac`` is given
#: (the paper's range is 1-10 %).
DEFAULT_B_I_FRAC: float = 0.05

_POSITIVE = {"m_c", "m_t", "m_pt", "k_cp", "k_c", "k_i", "d_dc", "t_d"}
_NON_NEGATIVE = {"p", "p_eq13", "b_c", "f_cp", "b_i", "b_i_frac"}

#: Keys that run manifests and campaign manifests may hold besides the parameters.
_NON_PARAM_OK: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Params:
    """Experiment parameters, each ``None`` when unknown.

    Attributes
    ----------
    m_c, m_t, m_pt : float or None
        Chaser (base with appendages), Target and probe-tip masses, kg.
    k_cp : float or None
        Probe spring stiffness (the pretensioned spring), N/m.
    p : float or None
        Spring pretension length, m (0 = none): the physical preload of the spring against
        its stop, as the passive simulation solves it (``identify``'s ``p``).
    p_eq13 : float or None
        The pretension eq. 13's describing function uses (``identify``'s ``p_eq13``, the
        value that reproduces the measured ``k_c`` / ``t_imp`` through eqs. 13-14), m; ``p``
        where absent. Only eq. 13 reads it (the theory, ``design``, and ``k_c`` of the
        impedance mode when none is given); the passive simulation always uses ``p``.
    k_c : float or None
        Equivalent probe stiffness, N/m; from eq. 13 when absent.
    b_c : float or None
        Probe damping, N·s/m; eq. 20 when absent.
    f_cp : float or None
        Coulomb (dry) friction force of the probe's guide, N: opposes the sliding of the tip
        against the Chaser base with a constant force while it slides and holds it while the
        other forces on it stay below ``f_cp``. ``None`` or 0: none. It makes the restitution
        rise with the closing speed (the friction takes a fixed share of a small impact's
        energy), which no viscous damping does.
    k_i, b_i : float or None
        Probe–drogue Kelvin–Voigt contact stiffness (N/m) and damping (N·s/m).
    b_i_frac : float or None
        Contact damping as a fraction of eq. 21's critical value, 1.
    d_dc : float or None
        Drogue cavity length, m.
    t_d : float or None
        Required docking (latch) time of eq. 2, s.
    """

    m_c: float | None = None
    m_t: float | None = None
    m_pt: float | None = None
    k_cp: float | None = None
    p: float | None = None
    p_eq13: float | None = None
    k_c: float | None = None
    b_c: float | None = None
    f_cp: float | None = None
    k_i: float | None = None
    b_i: float | None = None
    b_i_frac: float | None = None
    d_dc: float | None = None
    t_d: float | None = None

    def merged(self, other: Params | Mapping[str, float | None] | None) -> Params:
        """Return a copy where every key that ``other`` sets (not ``None``) overrides.

        Parameters
        ----------
        other : Params, mapping or None
            The overriding source.

        Returns
        -------
        Params
            The merged parameters.
        """
        if other is None:
            return self
        items = other.to_dict() if isinstance(other, Params) else dict(other)
        upd = {k: v for k, v in items.items() if v is not None}
        unknown = set(upd) - set(PARAM_KEYS)
        if unknown:
            raise ParameterError(f"unknown parameter(s) {sorted(unknown)}; known: {PARAM_KEYS}")
        if "b_i" in upd and "b_i_frac" in upd:
            raise ParameterError("give the contact damping as b_i or as b_i_frac, not both")
        new = replace(self, **{k: float(v) for k, v in upd.items()})
        # b_i and b_i_frac are two ways of giving one quantity: the later source wins
        if "b_i" in upd:
            new = replace(new, b_i_frac=None)
        elif "b_i_frac" in upd:
            new = replace(new, b_i=None)
        return new

    @property
    def eq13_pretension(self) -> float | None:
        """The pretension eq. 13 uses: ``p_eq13`` where given, else ``p`` (m).

        Returns
        -------
        float or None
            m, None when neither is known.
        """
        return self.p_eq13 if self.p_eq13 is not None else self.p

    def to_dict(self) -> dict[str, float | None]:
        """Return the parameters as a dict of all keys (``None`` where unknown).

        Returns
        -------
        dict
            ``{key: value}`` in :data:`PARAM_KEYS` order.
        """
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def known(self) -> dict[str, float]:
        """Return only the keys that are set.

        Returns
        -------
        dict
            ``{key: value}`` for values that are not ``None``.
        """
        return {k: v for k, v in self.to_dict().items() if v is not None}

    def require(self, *keys: str, what: str = "this computation") -> None:
        """Raise :class:`ParameterError` naming every key of ``keys`` that is unset.

        Parameters
        ----------
        *keys : str
            Keys that must be known.
        what : str, optional
            What needs them, for the message.
        """
        missing = [k for k in keys if getattr(self, k) is None]
        if missing:
            flags = ", ".join("--" + k.replace("_", "-") for k in missing)
            raise ParameterError(
                f"{what} needs {', '.join(missing)}; give them in --params FILE or as {flags}"
            )

    def validate(self) -> Params:
        """Check signs and finiteness; return ``self``.

        Returns
        -------
        Params
            ``self``, unchanged.

        Raises
        ------
        ParameterError
            If a value is not finite, a mass/stiffness/length is not positive or a
            damping/pretension is negative.
        """
        for k, v in self.to_dict().items():
            if v is None:
                continue
            _check_value(k, v, "parameters")
        return self


def _check_value(key: str, value: float, source: str) -> None:
    if not math.isfinite(value):
        raise ParameterError(f"{source}: {key} = {value} is not a finite number")
    if key in _POSITIVE and value <= 0:
        raise ParameterError(f"{source}: {key} = {value:g} {PARAM_UNITS[key]} must be positive")
    if key in _NON_NEGATIVE and value < 0:
        raise ParameterError(f"{source}: {key} = {value:g} {PARAM_UNITS[key]} must not be negative")
    if key == "b_i_frac" and value > 10:
        raise ParameterError(
            f"{source}: b_i_frac = {value:g} is a fraction of eq. 21 (the paper uses 0.01-0.1); "
            "did you mean a damping b_i in N·s/m?"
        )


def _to_float(key: str, value: Any, source: str) -> float:
    if isinstance(value, bool):
        raise ParameterError(f"{source}: {key} must be a number, not a boolean")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value.strip())
        except ValueError:
            raise ParameterError(
                f"{source}: {key} = {value!r} is not a number; write it as e.g. {key} = 0.01"
            ) from None
    raise ParameterError(f"{source}: {key} must be a number, not {type(value).__name__}")


def parse_params_mapping(
    mapping: Mapping[str, Any],
    source: str,
    *,
    extra_keys: Iterable[str] = (),
) -> tuple[Params, dict[str, Any]]:
    """Validate a mapping of parameter keys (TOML table, metadata record, manifest).

    Parameters
    ----------
    mapping : mapping
        Key/value pairs; numbers or decimal strings.
    source : str
        Name of the source for messages (a file name).
    extra_keys : iterable of str, optional
        Further keys that the caller accepts (returned untouched in the second result).

    Returns
    -------
    params : Params
        The validated parameters.
    extra : dict
        The accepted extra keys present in ``mapping``.

    Raises
    ------
    ParameterError
        On an unknown key, a non-number or a value out of range.
    """
    extra_allowed = set(extra_keys)
    values: dict[str, float] = {}
    extra: dict[str, Any] = {}
    unknown = []
    for key, raw in mapping.items():
        if key in PARAM_KEYS:
            v = _to_float(key, raw, source)
            _check_value(key, v, source)
            values[key] = v
        elif key in extra_allowed:
            extra[key] = raw
        else:
            unknown.append(key)
    if "b_i" in values and "b_i_frac" in values:
        raise ParameterError(f"{source}: give the contact damping as b_i or as b_i_frac, not both")
    if unknown:
        hint = ", ".join(sorted(set(PARAM_KEYS) | extra_allowed))
        raise ParameterError(
            f"{source}: unknown key(s) {', '.join(repr(k) for k in unknown)}; known keys: {hint}"
        )
    return Params(**values), extra


def read_toml(path: str | Path, what: str = "parameter file") -> dict[str, Any]:
    """Read a TOML file, turning every failure into a one-line dockfit error.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str, optional
        What the file is, for messages.

    Returns
    -------
    dict
        The parsed document.
    """
    p = Path(path)
    from dockfit._files import read_input_bytes

    raw = read_input_bytes(p, what, folder_hint=", not a TOML file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ParameterError(f"{what} {str(p)!r} is not UTF-8 text; is it a TOML file?") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what} {str(p)!r} is not valid TOML: {exc}") from None


def load_params_toml(path: str | Path) -> Params:
    """Load a ``--params`` TOML file (flat table of the spec's keys).

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    Params
        The validated parameters.
    """
    doc = read_toml(path)
    params, _ = parse_params_mapping(doc, str(path))
    return params
