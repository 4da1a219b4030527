"""The corpus's cases (tests/corpus) as pytest parameters, and their expected messages."""

from __future__ import annotations

from typing import Any


def case_param(case: Any) -> Any:
    """A corpus case as a pytest parameter named after it; a strict xfail naming its bug when
    dockfit does not answer it correctly yet."""
    import pytest

    marks = [pytest.mark.xfail(strict=True, reason=case.bug)] if case.bug else []
    return pytest.param(case, id=case.name, marks=marks)


def message_matches(pattern: str, text: str) -> bool:
    """Whether ``text`` holds one of the ``|``-separated alternatives of ``pattern``
    (case-insensitive)."""
    return any(alt.strip().lower() in text.lower() for alt in pattern.split("|"))
