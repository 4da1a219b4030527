"""dockfit.warn: one warning mechanism, private to each thread."""

from __future__ import annotations

import threading
import warnings

import pytest

from dockfit.errors import DockfitWarning
from dockfit.warn import collect, warn, warn_all


def test_collect_records_in_order_once() -> None:
    with collect() as got:
        warn("a")
        warn("b")
        warn("a")
    assert got == ["a", "b"]


def test_inner_block_keeps_its_messages() -> None:
    with collect() as outer:
        warn("outer")
        with collect() as inner:
            warn("inner")
        warn_all(inner, prefix="run 1: ")
    assert inner == ["inner"]
    assert outer == ["outer", "run 1: inner"]


def test_outside_a_block_is_a_python_warning() -> None:
    with pytest.warns(DockfitWarning, match="dropped"):
        warn("3 samples dropped")


def test_threads_do_not_mix() -> None:
    results: dict[int, list[str]] = {}

    def work(i: int) -> None:
        with collect() as got:
            for k in range(200):
                warn(f"{i}-{k}")
        results[i] = got

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for i in range(4):
        assert results[i] == [f"{i}-{k}" for k in range(200)]
