"""Run dockfit's MCAP reader over the official conformance suite (not part of CI).

The suite lives in the foxglove/mcap repository (``tests/conformance/data/**.mcap``, each
with a ``.json`` of the records it holds). Every file there is valid. For each one this
script opens it with :class:`dockfit.io.mcap.McapContainer`, reads every message of every
channel through the same batches the analysis uses, and checks that

- nothing is called corrupt, truncated or damaged (no such warning, no error),
- the channels (topic, message encoding, schema name) are those of the ``.json``,
- the messages (channel, log time, bytes) are exactly those of the ``.json``, each once.

Usage::

    python benchmarks/mcap_conformance.py PATH/TO/mcap/tests/conformance/data

Exit status 0 when every file passes.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

_BAD_WORDS = ("corrupt", "truncat", "damaged", "inconsistent", "invalid")


def expected(js: dict[str, Any]) -> tuple[Counter[tuple[int, int, bytes]], dict[int, tuple[str, str, str]]]:
    """Messages and channels listed by a conformance ``.json``."""
    schemas: dict[int, str] = {}
    chans: dict[int, tuple[str, str, str]] = {}
    msgs: Counter[tuple[int, int, bytes]] = Counter()
    seen_msgs = set()
    for rec in js["records"]:
        f = dict(rec["fields"])
        if rec["type"] == "Schema":
            schemas[int(f["id"])] = f["name"]
        elif rec["type"] == "Channel":
            sid = int(f["schema_id"])
            chans[int(f["id"])] = (f["topic"], f["message_encoding"], schemas.get(sid, ""))
        elif rec["type"] == "Message":
            key = (int(f["channel_id"]), int(f["log_time"]), bytes(int(x) for x in f["data"]))
            # a message appears once in the data (records are listed once each)
            seen_msgs.add(id(rec))
            msgs[key] += 1
    return msgs, chans


def check(path: Path) -> str | None:
    """Return None when ``path`` reads as its ``.json`` says, else what differs."""
    from dockfit.errors import DockfitError
    from dockfit.io.mcap import McapContainer
    from dockfit.warn import collect

    js = json.loads(path.with_suffix(".json").read_text())
    want_msgs, want_chans = expected(js)
    got: Counter[tuple[int, int, bytes]] = Counter()
    with collect() as warns:
        try:
            c = McapContainer(path)
        except DockfitError as exc:
            return f"error: {exc}"
        try:
            chans = {
                cid: (ch.topic, ch.message_encoding, ch.schema.name if ch.schema else "")
                for cid, ch in c.channels.items()
            }
            for buf, sel in c.batches(set(c.channels)):
                for cid, (log_ns, data0, dlen) in sel.items():
                    for lg, a, n in zip(log_ns.tolist(), data0.tolist(), dlen.tolist(), strict=True):
                        got[(cid, lg, bytes(buf[a : a + n]))] += 1
        finally:
            c.close()
    bad = [w for w in warns if any(k in w.lower() for k in _BAD_WORDS)]
    if bad:
        return f"warned: {bad[0]}"
    if chans != want_chans:
        return f"channels {chans} != {want_chans}"
    if got != want_msgs:
        return f"messages {sorted(got)[:3]} != {sorted(want_msgs)[:3]}"
    return None


def main(argv: list[str]) -> int:
    """Check every conformance file under ``argv[0]``."""
    root = Path(argv[0]) if argv else Path("mcap/tests/conformance/data")
    files = sorted(root.rglob("*.mcap"))
    if not files:
        print(f"no .mcap files under {root}", file=sys.stderr)
        return 2
    failed = 0
    for p in files:
        why = check(p)
        if why is not None:
            failed += 1
            print(f"FAIL {p.relative_to(root)}: {why}")
    print(f"{len(files) - failed} of {len(files)} conformance files read as specified")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
