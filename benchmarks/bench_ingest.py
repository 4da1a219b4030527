"""Ingest benchmark (issue 3, acceptance 3-4).

Writes a 60 s testbed-twin recording (mocap 2 x 960 Hz, F/T 7 kHz, about 0.52 M messages,
zstd chunks) to a temporary folder and times, in the same run:

(a) ``dockfit analyze FILE --json -`` end to end, as a subprocess (interpreter start-up,
    imports, loading, analysis, JSON). If the analyze command is not available, the
    subprocess only runs ``open_recording`` and the output says so.
(b) decoding the three topics to numpy arrays with ``mcap_ros2.decoder.DecoderFactory``
    and ``McapReader.iter_decoded_messages`` (in process).
(c) just reading and decompressing the chunks (the floor; in process).
(d) ``dockfit.io.open_recording`` alone (in process).

and prints the ratios b/a (acceptance: >= 10) and a/c, d/c. It also measures the peak
RSS of the analyze child (``os.wait4`` rusage, ``ru_maxrss``) and of a baseline child that
only starts Python and imports what the ``--json`` path imports (numpy, dockfit's loaders
and analysis), and compares the difference with the size of the decoded arrays analyze
needs (``Recording.nbytes``; acceptance: < 3x).

Usage::

    python benchmarks/bench_ingest.py [--duration 60] [--repeat 3] [--keep DIR] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


#: Prepended to every measured child: at exit it writes its own peak RSS (VmHWM of
#: /proc/self/status, which is per address space, so the benchmark's own memory, inherited
#: through fork before exec, is not counted) to the file named by DOCKFIT_BENCH_HWM.
_HWM = (
    "import atexit, os\n"
    "def _hwm():\n"
    "    for ln in open('/proc/self/status'):\n"
    "        if ln.startswith('VmHWM:'):\n"
    "            open(os.environ['DOCKFIT_BENCH_HWM'], 'w').write(ln.split()[1])\n"
    "atexit.register(_hwm)\n"
)


def _child(code: str, argv: list[str]) -> tuple[float, int, int, str]:
    """Run ``python -c code argv...``; return (wall s, exit status, peak RSS bytes, stdout)."""
    with tempfile.TemporaryDirectory() as d:
        hwm = Path(d) / "hwm"
        env = dict(os.environ, DOCKFIT_BENCH_HWM=str(hwm))
        t0 = time.perf_counter()
        p = subprocess.run(
            [sys.executable, "-c", _HWM + code, *argv], capture_output=True, env=env, check=False
        )
        dt = time.perf_counter() - t0
        peak = int(hwm.read_text()) * 1024 if hwm.exists() else 0
    if p.returncode != 0:
        print(
            f"child failed ({p.returncode}): {p.stderr.decode(errors='replace')[-2000:]}",
            file=sys.stderr,
        )
    return dt, p.returncode, peak, p.stdout.decode(errors="replace")


def _floor(path: Path) -> float:
    from dockfit.io import _mcap_fast as fast

    t0 = time.perf_counter()
    with path.open("rb") as f:
        cat = fast.read_catalog(f, path.stat().st_size, path.name)
        total = 0
        for c in cat.chunks:
            got = fast._load_chunk(f, c, cat, path.name)
            if got is not None:
                total += len(got[0])
    return time.perf_counter() - t0


def _decoder_factory(path: Path, topics: list[str]) -> tuple[float, int]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    t0 = time.perf_counter()
    n = 0
    cols: dict[str, list[list[float]]] = {t: [] for t in topics}
    stamps: dict[str, list[int]] = {t: [] for t in topics}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages(topics=topics):
            st = msg.header.stamp
            stamps[channel.topic].append(st.sec * 1_000_000_000 + st.nanosec)
            if hasattr(msg, "pose"):
                p, q = msg.pose.position, msg.pose.orientation
                cols[channel.topic].append([p.x, p.y, p.z, q.w, q.x, q.y, q.z])
            else:
                fo, to = msg.wrench.force, msg.wrench.torque
                cols[channel.topic].append([fo.x, fo.y, fo.z, to.x, to.y, to.z])
            n += 1
    arrays = {t: (np.array(stamps[t], dtype=np.int64), np.array(cols[t])) for t in topics}
    dt = time.perf_counter() - t0
    assert sum(a[0].size for a in arrays.values()) == n
    return dt, n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="write the recording here and keep it")
    ap.add_argument("--json", type=Path, default=None, help="also write the results as JSON")
    args = ap.parse_args()

    from dockfit.io import open_recording
    from dockfit.params import load_params_toml
    from dockfit.sim.twin import make_twin, write_mcap

    tmp = tempfile.TemporaryDirectory()
    folder = args.keep or Path(tmp.name)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bench_60s.mcap"
    params = load_params_toml(ROOT / "data/paper/spring_A.toml")
    t0 = time.perf_counter()
    twin = make_twin(params, 0.038, seed=7, mocap_hz=960, ft_hz=7000, duration_s=args.duration)
    write_mcap(twin, path)
    t_write = time.perf_counter() - t0
    n_msgs = len(twin.chaser) + len(twin.target) + len(twin.wrench)
    size = path.stat().st_size
    print(
        f"recording: {path.name}, {n_msgs} messages, {size / 1e6:.1f} MB, written in {t_write:.1f} s"
    )

    topics = ["/phasespace/chaser/pose", "/phasespace/target/pose", "/ft_sensor/wrench"]
    floor = min(_floor(path) for _ in range(args.repeat))
    d_times = []
    rec = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        rec = open_recording(str(path))
        d_times.append(time.perf_counter() - t0)
    assert rec is not None
    t_open = min(d_times)
    decoded_bytes = rec.nbytes
    t_df, n_df = _decoder_factory(path, topics)

    analyze_code = "import sys\nfrom dockfit.cli import main\nrc = main(sys.argv[1:])\nsys.exit(rc)"
    try:
        import dockfit.pipeline.analyze  # noqa: F401

        have_analyze = _child(analyze_code, ["analyze", str(path), "--json", "-"])[1] == 0
    except ImportError:
        have_analyze = False
    if have_analyze:
        code, argv = analyze_code, ["analyze", str(path), "--json", "-"]
    else:
        code = "import sys\nfrom dockfit.io import open_recording\nopen_recording(sys.argv[1])"
        argv = [str(path)]
    runs = [_child(code, argv) for _ in range(args.repeat)]
    t_a = min(r[0] for r in runs)
    rss_a = max(r[2] for r in runs)
    base_code = (
        "import numpy, dockfit.cli, dockfit.io, dockfit.io.mcap, dockfit.io._mcap_fast, zstandard\n"
        "try:\n import dockfit.analysis, dockfit.pipeline.analyze\nexcept ImportError:\n pass"
    )
    base = [_child(base_code, []) for _ in range(args.repeat)]
    t_base = min(b[0] for b in base)
    rss_base = min(b[2] for b in base)

    what = (
        "dockfit analyze --json - (subprocess)"
        if have_analyze
        else "open_recording only (subprocess; analyze not available)"
    )
    res = {
        "messages": n_msgs,
        "file_mb": size / 1e6,
        "a_s": t_a,
        "a_what": what,
        "b_decoderfactory_s": t_df,
        "b_messages": n_df,
        "c_floor_s": floor,
        "d_open_recording_s": t_open,
        "startup_imports_s": t_base,
        "ratio_b_over_a": t_df / t_a,
        "ratio_a_over_c": t_a / floor,
        "ratio_d_over_c": t_open / floor,
        "decoded_mb": decoded_bytes / 1e6,
        "peak_rss_mb": rss_a / 1e6,
        "baseline_rss_mb": rss_base / 1e6,
        "rss_delta_mb": (rss_a - rss_base) / 1e6,
        "ratio_peak_over_decoded": rss_a / decoded_bytes,
        "ratio_delta_over_decoded": (rss_a - rss_base) / decoded_bytes,
    }
    print(f"(a) {what}: {t_a:.3f} s (of which interpreter + imports ~{t_base:.3f} s)")
    print(f"(b) DecoderFactory + iter_decoded_messages -> arrays: {t_df:.3f} s ({n_df} messages)")
    print(f"(c) read + decompress chunks (floor): {floor:.3f} s")
    print(f"(d) open_recording in process: {t_open:.3f} s")
    print(
        f"ratios: b/a = {t_df / t_a:.1f} (>= 10 required), a/c = {t_a / floor:.1f}, d/c = {t_open / floor:.1f}"
    )
    print(
        f"memory: decoded arrays {decoded_bytes / 1e6:.1f} MB; analyze peak RSS {rss_a / 1e6:.1f} MB; "
        f"baseline (python + imports) {rss_base / 1e6:.1f} MB; delta {(rss_a - rss_base) / 1e6:.1f} MB "
        f"= {(rss_a - rss_base) / decoded_bytes:.2f}x decoded (< 3 required); "
        f"absolute peak = {rss_a / decoded_bytes:.2f}x decoded"
    )
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
    tmp.cleanup() if args.keep is None else None
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
