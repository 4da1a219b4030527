"""Shared test configuration.

Hypothesis profiles
-------------------
``ci`` (the default): derandomized, so a commit gives the same examples, and the same
result, on every run; no example database; no deadline (CI machines are slow and loaded).
``explore``: fresh random draws and more of them, to look for new failures by hand::

    HYPOTHESIS_PROFILE=explore .venv/bin/python -m pytest tests -k propert

Every failure found that way is kept as an explicit ``@example`` beside its test.
"""

import os

from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "explore",
    derandomize=False,
    deadline=None,
    max_examples=500,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
