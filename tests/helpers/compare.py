"""Comparisons: the numbers of two JSON objects within a tolerance, a recording's series exactly."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def assert_same_numbers(got: Any, want: Any, where: str = "", rel: float = 1e-9) -> None:
    """Every number of ``want`` is in ``got`` (recursively), equal to ``rel``."""
    if isinstance(want, dict):
        assert isinstance(got, dict), where
        for k, v in want.items():
            if k == "warnings":
                continue
            assert k in got, f"{where}.{k} missing"
            assert_same_numbers(got[k], v, f"{where}.{k}", rel)
    elif isinstance(want, bool) or want is None or isinstance(want, str):
        assert got == want, (where, got, want)
    elif isinstance(want, int | float):
        assert isinstance(got, int | float), (where, got)
        assert math.isclose(got, want, rel_tol=rel, abs_tol=1e-12), (where, got, want)
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (a, b) in enumerate(zip(got, want, strict=True)):
            assert_same_numbers(a, b, f"{where}[{i}]", rel)


def count_numbers(d: Any) -> int:
    """How many numbers a JSON object holds (to check that a comparison compared some)."""
    if isinstance(d, dict):
        return sum(count_numbers(v) for k, v in d.items() if k != "warnings")
    if isinstance(d, list):
        return sum(count_numbers(v) for v in d)
    return int(isinstance(d, int | float) and not isinstance(d, bool))


def assert_same_series(rec: Any, ref: Any) -> None:
    """Two recordings hold the same poses (stamps, positions, orientations) and wrench
    (stamps, force, torque), exactly."""
    for a, b in ((rec.chaser, ref.chaser), (rec.target, ref.target)):
        np.testing.assert_array_equal(a.t_ns, b.t_ns)
        np.testing.assert_array_equal(a.position_m, b.position_m)
        np.testing.assert_array_equal(a.quat_wxyz, b.quat_wxyz)
    np.testing.assert_array_equal(rec.wrench.t_ns, ref.wrench.t_ns)
    np.testing.assert_array_equal(rec.wrench.force_n, ref.wrench.force_n)
    np.testing.assert_array_equal(rec.wrench.torque_nm, ref.wrench.torque_nm)
