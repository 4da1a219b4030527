"""Mutation fuzzer for the MCAP loader and the analysis behind it.

Takes valid MCAP recordings made by dockfit's testbed twin, mutates them (bit flips, byte
overwrites, insertions, deletions, truncation, duplicated or shuffled spans, garbled chunk
payloads, zeroed CRCs), and runs ``open_recording`` and ``analyze`` on each mutant. Anything
but a :class:`dockfit.errors.DockfitError` escaping, or a case running longer than the
per-case timeout, is a failure. Mutants that fail are kept for replay.

Usage::

    python tests/fuzz/fuzz_mcap.py --n 2000 --seed 1 [--keep DIR]

The test suite runs a smaller number of cases through :func:`run_fuzz`.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dockfit.errors import DockfitError


class _Hang(Exception):
    pass


def _alarm(signum: int, frame: object) -> None:
    raise _Hang()


@dataclass
class FuzzStats:
    n: int = 0
    ok: int = 0
    dockfit_errors: int = 0
    failures: list[tuple[int, str, str]] = field(default_factory=list)
    seconds: float = 0.0
    kinds: dict[str, int] = field(default_factory=dict)


def make_seeds(folder: Path) -> list[Path]:
    """Write a few small valid recordings to mutate."""
    from dockfit.params import Params
    from dockfit.sim.twin import make_twin, write_mcap

    seeds = []
    cases = [
        (Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, p=0.002, d_dc=0.0103, t_d=1.5), 0.038),
        (Params(m_c=19.2, m_t=15.1, m_pt=0.003, k_cp=220.0, p=0.0, d_dc=0.0103, t_d=1.5), 0.022),
    ]
    for i, (params, u0) in enumerate(cases):
        twin = make_twin(params, u0, seed=i, mocap_hz=240, ft_hz=1000, duration_s=8.0)
        path = folder / f"seed{i}.mcap"
        write_mcap(twin, path)
        seeds.append(path)
    return seeds


def mutate(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    """Return one mutant of ``data`` and the name of the mutation."""
    b = bytearray(data)
    n = len(b)
    kind = str(
        rng.choice(
            ["flip", "overwrite", "insert", "delete", "truncate", "dup", "zero", "chunkgarble", "multi"]
        )
    )
    if kind == "flip":
        for _ in range(int(rng.integers(1, 16))):
            i = int(rng.integers(0, n))
            b[i] ^= 1 << int(rng.integers(0, 8))
    elif kind == "overwrite":
        i = int(rng.integers(0, n))
        ln = int(rng.integers(1, 64))
        b[i : i + ln] = rng.integers(0, 256, size=min(ln, n - i), dtype=np.uint8).tobytes()
    elif kind == "insert":
        i = int(rng.integers(0, n))
        b[i:i] = rng.integers(0, 256, size=int(rng.integers(1, 256)), dtype=np.uint8).tobytes()
    elif kind == "delete":
        i = int(rng.integers(0, n))
        del b[i : i + int(rng.integers(1, 4096))]
    elif kind == "truncate":
        b = b[: int(rng.integers(0, n))]
    elif kind == "dup":
        i = int(rng.integers(0, n))
        j = min(n, i + int(rng.integers(1, 4096)))
        k = int(rng.integers(0, n))
        b[k:k] = b[i:j]
    elif kind == "zero":
        i = int(rng.integers(0, n))
        ln = int(rng.integers(1, 2048))
        b[i : i + ln] = bytes(min(ln, n - i))
    elif kind == "chunkgarble":
        # garble a span in the middle of the file, where chunk payloads live
        i = int(rng.integers(n // 8, max(n // 8 + 1, 7 * n // 8)))
        ln = int(rng.integers(16, 512))
        b[i : i + ln] = rng.integers(0, 256, size=min(ln, n - i), dtype=np.uint8).tobytes()
    else:
        for _ in range(3):
            b2, _k = mutate(bytes(b), rng)
            b = bytearray(b2)
    return bytes(b), kind


def run_one(path: Path, *, timeout_s: float) -> str:
    """Open and analyse one file; return 'ok' or 'dockfit-error'; raise on anything else."""
    from dockfit.analysis import analyze
    from dockfit.io import open_recording

    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        rec = open_recording(str(path))
        analyze(rec, rec.params)
        return "ok"
    except DockfitError:
        return "dockfit-error"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


def run_fuzz(
    n: int, seed: int = 0, *, timeout_s: float = 20.0, keep: Path | None = None
) -> FuzzStats:
    """Run ``n`` mutants; return the statistics (failures listed, not raised)."""
    import warnings

    rng = np.random.default_rng(seed)
    stats = FuzzStats()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as td:
        folder = Path(td)
        seeds = [p.read_bytes() for p in make_seeds(folder)]
        target = folder / "mutant.mcap"
        for i in range(n):
            data, kind = mutate(seeds[i % len(seeds)], rng)
            stats.kinds[kind] = stats.kinds.get(kind, 0) + 1
            target.write_bytes(data)
            stats.n += 1
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    res = run_one(target, timeout_s=timeout_s)
            except _Hang:
                stats.failures.append((i, kind, f"hang > {timeout_s} s"))
                res = "fail"
            except Exception as exc:  # noqa: BLE001 - this is what the fuzzer looks for
                tb = traceback.format_exc(limit=4)
                stats.failures.append((i, kind, f"{type(exc).__name__}: {exc}\n{tb}"))
                res = "fail"
            if res == "ok":
                stats.ok += 1
            elif res == "dockfit-error":
                stats.dockfit_errors += 1
            elif keep is not None:
                keep.mkdir(parents=True, exist_ok=True)
                (keep / f"fail_{i:05d}_{kind}.mcap").write_bytes(data)
    stats.seconds = time.perf_counter() - t0
    return stats


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--keep", type=Path, default=None, help="folder for failing mutants")
    a = ap.parse_args(argv)
    s = run_fuzz(a.n, a.seed, timeout_s=a.timeout, keep=a.keep)
    print(
        f"fuzz_mcap: {s.n} mutants in {s.seconds:.1f} s ({s.seconds / max(s.n, 1) * 1e3:.1f} ms each): "
        f"{s.ok} analysed, {s.dockfit_errors} clean dockfit errors, {len(s.failures)} failures"
    )
    print("mutations:", dict(sorted(s.kinds.items())))
    for i, kind, msg in s.failures[:20]:
        print(f"--- mutant {i} ({kind}): {msg}")
    return 1 if s.failures else 0


if __name__ == "__main__":
    sys.exit(main())
