"""Mutation fuzzer for the rosbag2 ``.db3`` and ROS 1 ``.bag`` loaders (issue 8).

Seeds are valid bags of twin runs written by rosbags' writers (a sqlite3 storage file; a
ROS 1 bag with lz4 chunks and one with bz2 chunks); the mutations are those of
:mod:`fuzz.fuzz_mcap` (bit flips, overwrites, insertions, deletions, truncation,
duplicated and zeroed spans, ...). Each mutant is run as ``dockfit analyze --json -``
runs it; only dockfit's own one-line errors may escape, no other exception, no
Python/numpy warning, no hang.

Usage::

    python tests/fuzz/fuzz_bags.py --n 600 --seed 1 [--keep DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

_TESTS = str(Path(__file__).resolve().parents[1])
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)

from fuzz.fuzz_mcap import Failure, FuzzStats, _classify, mutate  # noqa: E402

#: (name, suffix) of the seed bags.
SEED_KINDS = (("db3", ".db3"), ("ros1_lz4", ".bag"), ("ros1_bz2", ".bag"))


def make_bag_seeds(folder: Path) -> list[tuple[str, str, bytes]]:
    """Write the seed bags; return ``(name, suffix, bytes)`` of each.

    Parameters
    ----------
    folder : Path
        Scratch folder.

    Returns
    -------
    list of tuple
        The seeds.
    """
    from helpers.writers import twin_streams, write_rosbag1, write_rosbag2

    from dockfit.params import Params
    from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin

    params = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, p=0.002, d_dc=0.0103, t_d=1.5)
    tw = make_twin(
        params,
        0.038,
        seed=200,
        mocap=MocapConfig(rate_hz=120.0),
        ft=ForceSensorConfig(rate_hz=500.0),
        approach=ApproachConfig(duration_s=6.0, t_contact_s=3.0),
    )
    out = []
    bag = write_rosbag2(twin_streams(tw, "pose", extras=False), folder / "seed_db3")
    out.append(("db3", ".db3", (bag / "seed_db3.db3").read_bytes()))
    st1 = twin_streams(tw, "tf", ros1=True, extras=False)
    for name, comp in (("ros1_lz4", "lz4"), ("ros1_bz2", "bz2")):
        p = write_rosbag1(st1, folder / f"{name}.bag", compression=comp, chunk_threshold=16 * 1024)
        out.append((name, ".bag", p.read_bytes()))
    return out


def iter_bag_mutants(
    seeds: list[tuple[str, str, bytes]], n: int, seed: int
) -> Iterator[tuple[int, str, str, str, bytes]]:
    """Yield ``(i, seed name, suffix, mutation kind, bytes)``, reproducibly.

    Parameters
    ----------
    seeds : list of tuple
        From :func:`make_bag_seeds`.
    n : int
        Number of mutants.
    seed : int
        Random seed.

    Yields
    ------
    tuple
        One mutant.
    """
    rng = np.random.default_rng(seed)
    for i in range(n):
        name, suffix, raw = seeds[i % len(seeds)]
        data, kind = mutate(raw, rng)
        yield i, name, suffix, kind, data


def run_bag_fuzz(
    n: int,
    seed: int = 0,
    *,
    timeout_s: float = 20.0,
    keep: Path | None = None,
    seeds: list[tuple[str, str, bytes]] | None = None,
) -> FuzzStats:
    """Run ``n`` bag mutants; return the statistics (failures listed, not raised).

    Parameters
    ----------
    n : int
        Number of mutants.
    seed : int, optional
        Random seed of the mutations.
    timeout_s : float, optional
        Per-mutant time limit, s.
    keep : Path, optional
        Folder where failing mutants are written for replay.
    seeds : list of tuple, optional
        Seed bags (default: :func:`make_bag_seeds`).

    Returns
    -------
    FuzzStats
        Counts, failures and timing.
    """
    stats = FuzzStats()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as td:
        folder = Path(td)
        if seeds is None:
            seeds = make_bag_seeds(folder)
        for i, name, suffix, kind, data in iter_bag_mutants(seeds, n, seed):
            target = folder / f"mutant{suffix}"
            target.write_bytes(data)
            stats.kinds[kind] = stats.kinds.get(kind, 0) + 1
            stats.n += 1
            res, klass, detail = _classify(data, target, timeout_s)
            if res == "ok":
                stats.ok += 1
            elif res.startswith("dockfit-error"):
                stats.dockfit_errors += 1
                cls = res.partition(":")[2]
                stats.error_classes[cls] = stats.error_classes.get(cls, 0) + 1
            else:
                replay = ""
                if keep is not None:
                    keep.mkdir(parents=True, exist_ok=True)
                    dst = keep / f"fail_{i:05d}_{kind}_{name}{suffix}"
                    dst.write_bytes(data)
                    replay = str(dst)
                stats.failures.append(Failure(i, kind, name, klass, detail, replay))
    stats.seconds = time.perf_counter() - t0
    return stats


def main() -> int:
    """Command line: run the fuzzer and print a summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=600)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--keep", type=Path, default=None)
    args = ap.parse_args()
    stats = run_bag_fuzz(args.n, args.seed, timeout_s=args.timeout, keep=args.keep)
    print(
        f"{stats.n} mutants in {stats.seconds:.1f} s: {stats.ok} analysed, "
        f"{stats.dockfit_errors} clean dockfit errors {stats.error_classes}, "
        f"{len(stats.failures)} failures"
    )
    for f in stats.failures:
        print(f"  {f.index} {f.kind} {f.seed_format}: {f.klass} {f.replay}")
    return 1 if stats.failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
