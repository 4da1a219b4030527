"""JSON conversion shared by every command: numpy scalars and arrays, NaN/inf as null."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["dumps", "to_jsonable"]


def to_jsonable(obj: Any) -> Any:
    """Convert ``obj`` to plain JSON types.

    numpy scalars become Python numbers, arrays become lists, non-finite floats become
    ``None`` (JSON ``null``), dataclasses and mappings become dicts, paths become strings.

    Parameters
    ----------
    obj : object
        Any nesting of dicts, lists, tuples, numbers, strings, numpy values, dataclasses.

    Returns
    -------
    object
        A structure that :func:`json.dumps` accepts with ``allow_nan=False``.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, Path):
        return str(obj)
    if is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(asdict(obj))
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict())
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in obj]
    return str(obj)


def dumps(obj: Any, *, indent: int | None = 2) -> str:
    """Serialise ``obj`` to strict JSON (see :func:`to_jsonable`).

    Parameters
    ----------
    obj : object
        What to serialise.
    indent : int or None, optional
        Indentation, default 2.

    Returns
    -------
    str
        The JSON text.
    """
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)
