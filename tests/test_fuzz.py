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

#: Mutants ``(mutation seed, index)`` that failed in a run (the 150-mutant CI run has
#: seed 0, the 2,000-mutant run seed 1), with the failure seen. Those fixed since are plain
#: regression tests; the others are strict xfails naming the bug.
REGRESSIONS: dict[tuple[int, int], str] = {
    (0, 66): "InvalidFieldDefinition from mcap_ros2 on a garbled ros2msg schema",
    (0, 134): "IndexError in _rows: negative gather index from a garbled CDR length",
    (0, 135): "IndexError in _gap_records: record offset past the buffer end",
    (1, 33): "protobuf DecodeError on a garbled FileDescriptorSet",
    (1, 513): "TypeError from protobuf: unresolvable type name in the schema",
    (1, 809): "IndexError in _rows (as (0, 134))",
    (1, 924): "UnicodeDecodeError on a garbled schema text",
    (1, 1576): "InvalidFieldDefinition (as (0, 66))",
    (1, 763): "MemoryError: a garbled chunk length made _read_at allocate the declared size",
    (1, 1140): "OSError [Errno 22] from f.seek at a garbled offset beyond 2**63",
}
OPEN_BUGS: dict[tuple[int, int], str] = {}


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


@pytest.fixture(scope="module")
def recorded(seeds: list[tuple[str, bytes]]) -> dict[tuple[int, int], bytes]:
    """The mutants of :data:`REGRESSIONS` and :data:`OPEN_BUGS`, regenerated."""
    want = {**REGRESSIONS, **OPEN_BUGS}
    out = {}
    for seed in {s for s, _ in want}:
        last = max(i for s, i in want if s == seed)
        for i, _fmt, _kind, data in iter_mutants(seeds, last + 1, seed):
            if (seed, i) in want:
                out[seed, i] = data
    return out


def _cases() -> list[Any]:
    out = [pytest.param(k, id=f"seed{k[0]}-{k[1]}") for k in REGRESSIONS]
    out += [
        pytest.param(k, id=f"seed{k[0]}-{k[1]}", marks=pytest.mark.xfail(strict=True, reason=r))
        for k, r in OPEN_BUGS.items()
    ]
    return out


@pytest.mark.parametrize("key", _cases())
def test_recorded_mutant(
    key: tuple[int, int], recorded: dict[tuple[int, int], bytes], tmp_path: Path
) -> None:
    """Mutants that once failed give an analysis or a clean dockfit error."""
    p = tmp_path / "mutant.mcap"
    p.write_bytes(recorded[key])
    res, klass, detail = _classify(recorded[key], p, 20.0)
    assert res != "fail", f"{klass}: {detail[:300]}"


@pytest.mark.slow
@pytest.mark.parametrize("n", [150])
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


@pytest.mark.slow
def test_csv_fuzz_no_uncaught_exception() -> None:
    """100 mutated CSV runs (cells, lines, truncation, manifest values): clean answers only."""
    from fuzz.fuzz_csv import run_csv_fuzz

    stats = run_csv_fuzz(100, seed=0, timeout_s=20.0)
    assert stats.n == 100
    assert stats.ok > 20 and stats.dockfit_errors > 10
    assert stats.failures == [], "\n".join(
        f"{f.index} {f.kind}: {f.klass}: {f.detail[:200]}" for f in stats.failures
    )


@pytest.mark.slow
def test_bag_fuzz_no_uncaught_exception() -> None:
    """30 mutated .db3 / ROS 1 .bag files: each analysed or a clean dockfit error."""
    from fuzz.fuzz_bags import run_bag_fuzz

    stats = run_bag_fuzz(30, seed=0, timeout_s=20.0)
    assert stats.n == 30
    assert stats.ok + stats.dockfit_errors + len(stats.failures) == 30
    assert stats.ok > 3 and stats.dockfit_errors > 3
    assert stats.failures == [], "\n".join(
        f"{f.index} {f.kind} {f.seed_format}: {f.klass}: {f.detail[:200]}" for f in stats.failures
    )


@pytest.mark.slow
def test_bag_fuzz_long() -> None:
    """300 bag mutants (slow)."""
    from fuzz.fuzz_bags import run_bag_fuzz

    stats = run_bag_fuzz(300, seed=3, timeout_s=20.0)
    assert stats.failures == [], "\n".join(
        f"{f.index} {f.kind} {f.seed_format}: {f.klass}: {f.detail[:200]}" for f in stats.failures
    )


#: Bag mutants ``(seed, index)`` of ``fuzz_bags.py`` that once failed (now regression tests).
BAG_REGRESSIONS: dict[tuple[int, int], str] = {
    (2, 447): "multi-line error message: sqlite's UTF-8 decode error quoted a garbled definition",
}


@pytest.mark.parametrize("key", list(BAG_REGRESSIONS), ids=lambda k: f"seed{k[0]}-{k[1]}")
def test_recorded_bag_mutant(key: tuple[int, int], tmp_path: Path) -> None:
    """Bag mutants that once failed give an analysis or a clean dockfit error."""
    from fuzz.fuzz_bags import iter_bag_mutants, make_bag_seeds

    seeds = make_bag_seeds(tmp_path)
    for i, _name, suffix, _kind, data in iter_bag_mutants(seeds, key[1] + 1, key[0]):
        if i == key[1]:
            p = tmp_path / f"mutant{suffix}"
            p.write_bytes(data)
            res, klass, detail = _classify(data, p, 20.0)
            assert res != "fail", f"{klass}: {detail[:300]}"
