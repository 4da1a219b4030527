"""Which of the official writer's layouts the official ``mcap`` reader reads (not CI).

Writes the twin run in every layout of ``tests/test_io_layouts.py`` (the official
``mcap.writer.Writer`` with each option and their combinations) and reads each with
``mcap.reader.make_reader(...).iter_messages()``. dockfit reads all of them (the test);
this prints which ones the ``mcap`` package's reader fails on, the reason some MCAP
parsing in dockfit stays hand-written.

Usage::

    python benchmarks/mcap_reader_layouts.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def main() -> int:
    """Write every layout, read it with mcap's reader, print the failures."""
    from helpers.writers import base_twin, twin_streams, write_mcap_official
    from mcap.reader import make_reader
    from test_io_layouts import DEFAULT, LAYOUTS

    st = twin_streams(base_twin(), "tf")
    want = sum(len(s.messages) for s in st)
    bad = []
    with tempfile.TemporaryDirectory() as td:
        for name, opts in sorted(LAYOUTS.items()):
            p = write_mcap_official(st, Path(td) / f"{name}.mcap", **{**DEFAULT, **opts})
            try:
                with p.open("rb") as f:
                    n = sum(1 for _ in make_reader(f).iter_messages())
                if n != want:
                    bad.append((name, f"{n} of {want} messages"))
            except Exception as exc:  # what the reader raises is the finding
                bad.append((name, f"{type(exc).__name__}: {str(exc)[:80]}"))
    print(f"{len(LAYOUTS)} layouts; mcap's reader fails on {len(bad)}:")
    for name, why in bad:
        print(f"  {name}: {why}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
