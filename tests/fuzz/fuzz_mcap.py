"""Mutation fuzzer for the MCAP loader and the analysis behind it (issue 5, acceptance 2).

Takes valid MCAP recordings made by dockfit's testbed twin (ROS 2 ``PoseStamped`` with zstd
chunks, ``TFMessage`` on ``/tf`` with lz4 chunks, foxglove ``PoseInFrame`` as JSON without
compression and as protobuf, ``TransformStamped``), mutates them (bit flips, byte
overwrites, insertions, deletions, truncation, duplicated spans, zeroed spans, garbled
chunk payloads, patched record lengths, several at once), and runs what ``dockfit analyze
--json -`` runs on each mutant: :func:`dockfit.io.open_recording`, the parameter
validation, :func:`dockfit.analysis.analyze`, ``to_dict`` and the JSON encoder.

A mutant passes when it is analysed or raises a :class:`dockfit.errors.DockfitError`
whose message is one non-empty line. Anything else is a failure: another exception
escaping, a Python/numpy warning (it would reach the user's terminal), a case running
longer than the per-case timeout (hang), or a multi-line / empty error message. Failing
mutants are kept for replay (``--keep DIR``; replay one with ``--replay FILE``).

Usage::

    python tests/fuzz/fuzz_mcap.py --n 2000 --seed 1 [--keep DIR]
    python tests/fuzz/fuzz_mcap.py --replay DIR/fail_00017_flip.mcap

The test suite runs a smaller number of cases through :func:`run_fuzz`.
"""

from __future__ import annotations

import argparse
import signal
import struct
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dockfit.errors import DockfitError

#: Mutation kinds drawn uniformly.
KINDS = (
    "flip",
    "overwrite",
    "insert",
    "delete",
    "truncate",
    "dup",
    "zero",
    "chunkgarble",
    "length",
    "multi",
)

#: (pose_format, compression) of the seed recordings.
SEED_FORMATS = (
    ("pose", "zstd"),
    ("tf", "lz4"),
    ("foxglove_json", "none"),
    ("foxglove_pb", "zstd"),
    ("transform", "none"),
)


class _Hang(BaseException):
    """Raised by the alarm; a BaseException so that no ``except Exception`` swallows it."""


def _alarm(signum: int, frame: object) -> None:
    raise _Hang()


@dataclass
class Failure:
    """One failing mutant.

    Attributes
    ----------
    index : int
        Mutant number.
    kind : str
        Mutation.
    seed_format : str
        Pose format of the seed it was made from.
    klass : str
        Failure class (exception type and where it was raised, ``hang``, ``warning``...).
    detail : str
        Message and short traceback.
    replay : str
        Path of the kept mutant ("" without ``keep``).
    """

    index: int
    kind: str
    seed_format: str
    klass: str
    detail: str
    replay: str = ""


@dataclass
class FuzzStats:
    """Result of :func:`run_fuzz`.

    Attributes
    ----------
    n : int
        Mutants run.
    ok : int
        Mutants analysed to a result.
    dockfit_errors : int
        Mutants answered with a clean dockfit error.
    failures : list of Failure
        Everything else.
    seconds : float
        Wall time, s (seeds included).
    kinds : dict
        Mutants per mutation kind.
    error_classes : dict
        Clean dockfit errors per error class name.
    """

    n: int = 0
    ok: int = 0
    dockfit_errors: int = 0
    failures: list[Failure] = field(default_factory=list)
    seconds: float = 0.0
    kinds: dict[str, int] = field(default_factory=dict)
    error_classes: dict[str, int] = field(default_factory=dict)

    def classes(self) -> dict[str, list[Failure]]:
        """Group the failures by class.

        Returns
        -------
        dict
            Failure class to its failures.
        """
        out: dict[str, list[Failure]] = {}
        for f in self.failures:
            out.setdefault(f.klass, []).append(f)
        return out


def make_seeds(folder: Path) -> list[tuple[str, Path]]:
    """Write small valid recordings (one per seed format) to mutate.

    Parameters
    ----------
    folder : Path
        Where to write them.

    Returns
    -------
    list of (str, Path)
        Pose format and file of each seed.
    """
    from dockfit.params import Params
    from dockfit.twin.mcap_writer import write_mcap
    from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin

    cases = [
        (Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, p=0.002, d_dc=0.0103, t_d=1.5), 0.038),
        (Params(m_c=19.2, m_t=15.1, m_pt=0.003, k_cp=220.0, p=0.0, d_dc=0.0103, t_d=1.5), 0.022),
    ]
    seeds = []
    for i, (fmt, comp) in enumerate(SEED_FORMATS):
        params, u0 = cases[i % len(cases)]
        twin = make_twin(
            params,
            u0,
            seed=100 + i,
            mocap=MocapConfig(rate_hz=120.0),
            ft=ForceSensorConfig(rate_hz=500.0),
            approach=ApproachConfig(duration_s=6.0, t_contact_s=3.0),
        )
        path = folder / f"seed{i}_{fmt}.mcap"
        write_mcap(
            twin, path, pose_format=fmt, compression=comp, chunk_size=32 * 1024, write_truth=False
        )
        seeds.append((fmt, path))
    return seeds


def _record_offsets(b: bytes | bytearray) -> list[int]:
    """Offsets of the top-level MCAP records' length fields (best effort)."""
    out = []
    i = 8
    while i + 9 <= len(b):
        (ln,) = struct.unpack_from("<Q", b, i + 1)
        out.append(i + 1)
        if ln > len(b):
            break
        i += 9 + ln
    return out


def mutate(data: bytes, rng: np.random.Generator, kind: str | None = None) -> tuple[bytes, str]:
    """Return one mutant of ``data`` and the name of the mutation.

    Parameters
    ----------
    data : bytes
        A valid recording.
    rng : numpy.random.Generator
        Random source.
    kind : str, optional
        Mutation (default: drawn from :data:`KINDS`).

    Returns
    -------
    bytes, str
        The mutant and its mutation kind.
    """
    b = bytearray(data)
    n = len(b)
    kind = kind or str(rng.choice(KINDS))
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
    elif kind == "length":
        # patch a record length (or a length inside it) to a huge, zero or off-by-some value
        offs = _record_offsets(b)
        i = int(rng.choice(offs)) if offs and rng.random() < 0.7 else int(rng.integers(0, n - 8))
        if i + 8 <= len(b):
            choice = int(rng.integers(0, 4))
            (old,) = struct.unpack_from("<Q", b, i)
            new = [0, 2**63 - 1, 2**32 + old, max(0, old + int(rng.integers(-64, 64)))][choice]
            struct.pack_into("<Q", b, i, new % 2**64)
    else:  # multi
        for _ in range(3):
            b2, _k = mutate(bytes(b), rng, str(rng.choice(KINDS[:-1])))
            b = bytearray(b2)
    return bytes(b), kind


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    frames = [f for f in tb if "/dockfit/" in f.filename] or list(tb)
    if not frames:
        return "?"
    f = frames[-1]
    return f"{Path(f.filename).name}:{f.lineno} {f.name}"


def run_one(path: Path, *, timeout_s: float) -> str:
    """Open and analyse one file as ``dockfit analyze --json -`` does (its JSON object
    serialised as the result shape promises: plain JSON types, NaN allowed).

    Parameters
    ----------
    path : Path
        The recording.
    timeout_s : float
        Time limit, s (SIGALRM raises :class:`_Hang`).

    Returns
    -------
    str
        ``"ok"`` or ``"dockfit-error:<class>"``; anything else raises.
    """
    import json

    from dockfit.analysis import analyze
    from dockfit.io import open_recording

    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        rec = open_recording(str(path))
        params = rec.params.validate()
        res = analyze(rec, params)
        json.dumps(res.to_dict(), allow_nan=True)
        return "ok"
    except DockfitError as exc:
        msg = exc.message
        if not msg.strip() or "\n" in msg:
            raise AssertionError(f"dockfit error message is not one line: {msg!r}") from exc
        return f"dockfit-error:{type(exc).__name__}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


def _classify(data: bytes, target: Path, timeout_s: float) -> tuple[str, str, str]:
    """Run one mutant; return (result, failure class, detail)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = run_one(target, timeout_s=timeout_s)
        except _Hang:
            return "fail", "hang", f"no answer within {timeout_s} s"
        except MemoryError as exc:
            return "fail", f"MemoryError at {_where(exc)}", "MemoryError"
        except Exception as exc:
            tb = traceback.format_exc(limit=-4)
            return "fail", f"{type(exc).__name__} at {_where(exc)}", f"{exc}\n{tb}"
    # the categories Python hides by default never reach a user's terminal
    hidden = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)
    leaked = [w for w in caught if not issubclass(w.category, hidden)]
    if leaked:
        w = leaked[0]
        where = f"{Path(w.filename).name}:{w.lineno}"
        return "fail", f"warning {w.category.__name__} at {where}", str(w.message)
    return res, "", ""


def iter_mutants(
    seeds: list[tuple[str, bytes]], n: int, seed: int
) -> Iterator[tuple[int, str, str, bytes]]:
    """Yield the mutants of a run, reproducibly: mutant ``i`` depends only on the seeds,
    ``seed`` and ``i``.

    Parameters
    ----------
    seeds : list of (str, bytes)
        Pose format and content of each seed recording (:func:`make_seeds`).
    n : int
        Number of mutants.
    seed : int
        Random seed of the mutations.

    Yields
    ------
    tuple
        ``(i, seed format, mutation kind, mutant bytes)``.
    """
    rng = np.random.default_rng(seed)
    for i in range(n):
        fmt, raw = seeds[i % len(seeds)]
        data, kind = mutate(raw, rng)
        yield i, fmt, kind, data


def run_fuzz(
    n: int,
    seed: int = 0,
    *,
    timeout_s: float = 20.0,
    keep: Path | None = None,
    seeds: list[tuple[str, bytes]] | None = None,
) -> FuzzStats:
    """Run ``n`` mutants; return the statistics (failures listed, not raised).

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
    seeds : list of (str, bytes), optional
        Seed recordings (default: :func:`make_seeds`).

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
            seeds = [(fmt, p.read_bytes()) for fmt, p in make_seeds(folder)]
        target = folder / "mutant.mcap"
        for i, fmt, kind, data in iter_mutants(seeds, n, seed):
            stats.kinds[kind] = stats.kinds.get(kind, 0) + 1
            target.write_bytes(data)
            stats.n += 1
            res, klass, detail = _classify(data, target, timeout_s)
            if res == "ok":
                stats.ok += 1
            elif res.startswith("dockfit-error"):
                stats.dockfit_errors += 1
                name = res.partition(":")[2]
                stats.error_classes[name] = stats.error_classes.get(name, 0) + 1
            else:
                replay = ""
                if keep is not None:
                    keep.mkdir(parents=True, exist_ok=True)
                    dst = keep / f"fail_{i:05d}_{kind}_{fmt}.mcap"
                    dst.write_bytes(data)
                    replay = str(dst)
                stats.failures.append(Failure(i, kind, fmt, klass, detail, replay))
    stats.seconds = time.perf_counter() - t0
    return stats


def replay(path: Path, timeout_s: float = 20.0) -> int:
    """Run one kept mutant and print what happens (with the full traceback).

    Parameters
    ----------
    path : Path
        The mutant.
    timeout_s : float, optional
        Time limit, s.

    Returns
    -------
    int
        0 when it passes, 1 when it fails.
    """
    try:
        print(run_one(path, timeout_s=timeout_s))
    except _Hang:
        print(f"hang: no answer within {timeout_s} s")
        return 1
    except Exception:
        traceback.print_exc()
        return 1
    return 0


def summary(s: FuzzStats) -> str:
    """Human-readable summary of a run.

    Parameters
    ----------
    s : FuzzStats
        The statistics.

    Returns
    -------
    str
        Counts, time, mutation kinds, error classes and every failure class with one replay.
    """
    lines = [
        f"fuzz_mcap: {s.n} mutants in {s.seconds:.1f} s "
        f"({s.seconds / max(s.n, 1) * 1e3:.1f} ms each): {s.ok} analysed, "
        f"{s.dockfit_errors} clean dockfit errors, {len(s.failures)} failures",
        f"mutations: {dict(sorted(s.kinds.items()))}",
        f"clean errors: {dict(sorted(s.error_classes.items()))}",
    ]
    for klass, fails in sorted(s.classes().items(), key=lambda kv: -len(kv[1])):
        f = fails[0]
        lines.append(
            f"--- {len(fails)} x {klass} (e.g. mutant {f.index}, {f.kind}, {f.seed_format}"
            + (f", replay {f.replay}" if f.replay else "")
            + f"):\n    {f.detail.strip().splitlines()[0][:300] if f.detail.strip() else ''}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line of the fuzzer.

    Parameters
    ----------
    argv : list of str, optional
        Arguments.

    Returns
    -------
    int
        0 without failures, else 1.
    """
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--keep", type=Path, default=None, help="folder for failing mutants")
    ap.add_argument("--replay", type=Path, default=None, help="run one kept mutant")
    a = ap.parse_args(argv)
    if a.replay is not None:
        return replay(a.replay, a.timeout)
    s = run_fuzz(a.n, a.seed, timeout_s=a.timeout, keep=a.keep)
    print(summary(s))
    return 1 if s.failures else 0


if __name__ == "__main__":
    sys.exit(main())
