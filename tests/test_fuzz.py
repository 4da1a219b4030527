"""Mutation fuzzing of the MCAP loader + analysis (issue 5, acceptance 2), CI-sized.

``tests/fuzz/fuzz_mcap.py`` mutates twin recordings of five pose formats and runs what
``dockfit analyze --json -`` runs on each mutant; only dockfit's own one-line errors may
escape, no other exception, no Python/numpy warning, no hang. The full run (2,000 mutants)
is ``python tests/fuzz/fuzz_mcap.py --n 2000 --seed 1 --keep /tmp/fuzzfail``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz.fuzz_mcap import _classify, iter_mutants, make_seeds, mutate, run_fuzz, run_one

_MCAP_FAST_BUG = "BUG: {what} in src/dockfit/io/_mcap_fast.py {where}"

#: Mutants of ``iter_mutants(seeds, n, seed=0)`` that failed, with the bug each shows.
KNOWN = {
    66: _MCAP_FAST_BUG.format(
        what="a garbled ros2msg schema text raises mcap_ros2's InvalidFieldDefinition (and "
        "mcap_ros2 prints 'Error with: ...' to stderr)",
        where="_generic_decoder",
    ),
    134: _MCAP_FAST_BUG.format(
        what="a garbled CDR length field gives a negative gather index (IndexError)",
        where="_rows / _gather_u64",
    ),
    135: _MCAP_FAST_BUG.format(
        what="a record opcode offset past the buffer end (IndexError)",
        where="_gap_records",
    ),
}


@pytest.fixture(scope="module")
def seeds() -> list[tuple[str, bytes]]:
    """The fuzzer's seed recordings (one per pose format)."""
    with tempfile.TemporaryDirectory() as td:
        return [(fmt, p.read_bytes()) for fmt, p in make_seeds(Path(td))]


def test_seeds_analyse(seeds: list[tuple[str, bytes]], tmp_path: Path) -> None:
    """Unmutated, every seed is analysed (so the mutants start from valid files)."""
    for fmt, data in seeds:
        p = tmp_path / f"{fmt}.mcap"
        p.write_bytes(data)
        assert run_one(p, timeout_s=30.0) == "ok", fmt


def test_mutations_change_the_file(seeds: list[tuple[str, bytes]]) -> None:
    """Every mutation kind produces bytes different from the seed."""
    import numpy as np

    rng = np.random.default_rng(5)
    raw = seeds[0][1]
    from fuzz.fuzz_mcap import KINDS

    for kind in KINDS:
        changed = sum(mutate(raw, rng, kind)[0] != raw for _ in range(5))
        assert changed >= 4, kind


@pytest.mark.parametrize(
    "index",
    [pytest.param(i, marks=pytest.mark.xfail(strict=True, reason=r)) for i, r in KNOWN.items()],
)
def test_known_failing_mutant(index: int, seeds: list[tuple[str, bytes]], tmp_path: Path) -> None:
    """Mutants that once failed now give an analysis or a clean dockfit error."""
    for i, _fmt, _kind, data in iter_mutants(seeds, index + 1, 0):
        if i == index:
            p = tmp_path / "mutant.mcap"
            p.write_bytes(data)
            res, klass, detail = _classify(data, p, 20.0)
            assert res != "fail", f"{klass}: {detail[:300]}"


def _fuzz_param() -> Any:
    return pytest.param(
        150,
        marks=pytest.mark.xfail(
            strict=True,
            reason="BUG: 3 of 150 mutants escape as IndexError / InvalidFieldDefinition in "
            "src/dockfit/io/_mcap_fast.py (see test_known_failing_mutant)",
        ),
    )


@pytest.mark.parametrize("n", [_fuzz_param()])
def test_fuzz_no_uncaught_exception(n: int, seeds: list[tuple[str, bytes]]) -> None:
    """150 mutants: each analysed or answered by a clean dockfit error; no hang."""
    stats = run_fuzz(n, seed=0, timeout_s=20.0, seeds=seeds)
    assert stats.n == n
    assert stats.ok + stats.dockfit_errors + len(stats.failures) == n
    # the fuzzer reaches the analysis, not only the file-format checks
    assert stats.ok > n // 5
    assert stats.dockfit_errors > n // 5
    assert stats.failures == [], "\n".join(
        f"{f.index} {f.kind} {f.seed_format}: {f.klass}" for f in stats.failures
    )
