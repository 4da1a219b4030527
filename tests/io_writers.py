"""Moved to :mod:`helpers.writers`; this name is kept only for
``benchmarks/mcap_reader_layouts.py`` (outside ``tests/``), which imports it from here.
Tests import :mod:`helpers.writers`."""

from helpers.writers import base_twin, twin_streams, write_mcap_official

__all__ = ["base_twin", "twin_streams", "write_mcap_official"]
