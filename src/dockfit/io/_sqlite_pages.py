"""Bulk read of a rosbag2 ``messages`` table straight from the SQLite file's pages.

Python's :mod:`sqlite3` makes a tuple and a bytes object for every row, which costs more
than decoding the messages themselves. A ``.db3`` bag's ``messages`` table is a plain
rowid table (``id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data
BLOB``), so its rows can be read from the table b-tree's leaf pages with numpy: the
pages are found by walking the (few) interior pages, then every cell's varints, record
header and values are decoded in bulk, and the message data stay where they are in the
(memory-mapped) file.

This is only a fast path. It gives up (returns None, and the caller uses SQL) whenever
anything is not exactly as expected: another table layout, a write-ahead log holding
changes, a wanted message spilling into overflow pages, an unexpected page or record,
or a row count that differs from SQLite's own ``count(*)``.

The file format is SQLite's (https://www.sqlite.org/fileformat2.html): big-endian
integers; a table leaf page (type 13) holds cells ``varint payload size, varint rowid,
payload``; an interior page (type 5) holds ``u32 child page, varint rowid`` cells and a
right-most child; a record is ``varint header size, serial types..., values``.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["read_messages"]

_MAGIC = b"SQLite format 3\x00"
_LEAF, _INTERIOR = 13, 5
#: byte size of the integer serial types
_INT_SIZE = {1: 1, 2: 2, 3: 3, 4: 4, 5: 6, 6: 8, 8: 0, 9: 0}
_COLUMNS = re.compile(
    r"\(\s*id\s+integer\s+primary\s+key\s*,\s*topic_id\s+integer[^,]*,\s*timestamp\s+integer"
    r"[^,]*,\s*data\s+blob[^,)]*\)\s*$",
    re.IGNORECASE | re.DOTALL,
)

Spans = dict[int, tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]]


def _varints(arr: NDArray[np.uint8], pos: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Decode SQLite varints (1-9 bytes, big-endian 7-bit groups) at each position.

    Only the still-continuing varints are visited for each further byte, so the usual
    one- and two-byte varints cost one or two vector operations.
    """
    b = arr[pos].astype(np.int64)
    val = b & 0x7F
    length = np.ones(pos.shape[0], dtype=np.int64)
    idx = np.flatnonzero(b >= 0x80)
    k = 1
    while idx.size and k < 9:
        b = arr[pos[idx] + k].astype(np.int64)
        if k < 8:
            val[idx] = (val[idx] << 7) | (b & 0x7F)
            more = b >= 0x80
        else:
            val[idx] = (val[idx] << 8) | b
            more = np.zeros(idx.size, dtype=bool)
        length[idx] += 1
        idx = idx[more]
        k += 1
    return val, length


def _varint_len(arr: NDArray[np.uint8], pos: NDArray[np.int64]) -> NDArray[np.int64]:
    """Lengths only (1-9 bytes) of the varints at each position (no value)."""
    length = np.ones(pos.shape[0], dtype=np.int64)
    idx = np.flatnonzero(arr[pos] >= 0x80)
    k = 1
    while idx.size and k < 9:
        length[idx] += 1
        idx = idx[arr[pos[idx] + k] >= 0x80] if k < 8 else idx[:0]
        k += 1
    return length


_VIEW = {1: ">i1", 2: ">i2", 4: ">i4", 8: ">i8"}


def _be_int(arr: NDArray[np.uint8], pos: NDArray[np.int64], size: NDArray[np.int64]) -> NDArray[np.int64]:
    """Big-endian two's-complement integers of 0-8 bytes (per element) at ``pos``."""
    out = np.zeros(pos.shape[0], dtype=np.int64)
    if pos.shape[0] and size.min() == size.max() and int(size[0]) in _VIEW:
        sz = int(size[0])  # the usual case: one width for every row
        win = np.lib.stride_tricks.sliding_window_view(arr, sz)
        return win[pos].copy().view(_VIEW[sz]).reshape(-1).astype(np.int64)
    for sz in np.unique(size).tolist():
        if sz == 0:
            continue
        m = size == sz
        p = pos[m]
        win = np.lib.stride_tricks.sliding_window_view(arr, sz)
        rows = win[p]
        if sz in _VIEW:
            out[m] = rows.copy().view(_VIEW[sz]).reshape(-1).astype(np.int64)
            continue
        v = np.zeros(p.shape[0], dtype=np.int64)
        for k in range(sz):
            v = (v << 8) | rows[:, k].astype(np.int64)
        sign = 1 << (8 * sz - 1)
        out[m] = (v ^ sign) - sign  # sign-extend
    return out


def _leaves(arr: NDArray[np.uint8], root: int, page: int, n_pages: int) -> list[int] | None:
    """Leaf pages of the table b-tree, in rowid order (None on anything unexpected)."""
    out: list[int] = []
    stack = [root]
    seen: set[int] = set()
    while stack:
        pg = stack.pop()
        if not 1 <= pg <= n_pages or pg in seen:
            return None
        seen.add(pg)
        base = (pg - 1) * page
        h = base + (100 if pg == 1 else 0)
        kind = int(arr[h])
        if kind == _LEAF:
            out.append(pg)
            continue
        if kind != _INTERIOR:
            return None
        ncell = int(arr[h + 3]) << 8 | int(arr[h + 4])
        right = int.from_bytes(bytes(arr[h + 8 : h + 12]), "big")
        ptrs = arr[h + 12 : h + 12 + 2 * ncell].astype(np.int64)
        if ptrs.shape[0] != 2 * ncell:
            return None
        offs = base + (ptrs[0::2] << 8 | ptrs[1::2])
        if (offs + 4 > base + page).any():
            return None
        kids = np.lib.stride_tricks.sliding_window_view(arr, 4)[offs].copy().view(">u4").reshape(-1).tolist()
        # depth first, left to right: push right-most first
        stack.append(right)
        stack.extend(reversed(kids))
    return out


def read_messages(
    data: Any, sql_schema: str, root: int, n_rows: int, wanted: set[int]
) -> tuple[Any, Spans] | None:
    """The wanted topics' rows of the ``messages`` table, decoded from the pages.

    Parameters
    ----------
    data : buffer
        The whole database file (bytes or a memory map).
    sql_schema : str
        The table's ``CREATE TABLE`` statement (from ``sqlite_master``).
    root : int
        Its root page number.
    n_rows : int
        SQLite's ``count(*)`` of the table (every row must be found).
    wanted : set of int
        Topic ids wanted.

    Returns
    -------
    tuple or None
        ``(data, {topic id: (timestamps, data start, data length)})``, rows in rowid
        order; None when the fast path does not apply.
    """
    try:
        return _read(data, sql_schema, root, n_rows, wanted)
    except (IndexError, ValueError, OverflowError):
        return None


def _read(
    data: Any, sql_schema: str, root: int, n_rows: int, wanted: set[int]
) -> tuple[Any, Spans] | None:
    if not _COLUMNS.search(sql_schema.strip()):
        return None
    arr = np.frombuffer(data, dtype=np.uint8)
    if arr.shape[0] < 100 or bytes(arr[:16]) != _MAGIC:
        return None
    page = int(arr[16]) << 8 | int(arr[17])
    page = 65536 if page == 1 else page
    if page < 512 or page & (page - 1):
        return None
    usable = page - int(arr[20])
    n_pages = arr.shape[0] // page
    leaves = _leaves(arr, root, page, n_pages)
    if leaves is None:
        return None
    lp = np.array(leaves, dtype=np.int64)
    base = (lp - 1) * page
    h = base + np.where(lp == 1, 100, 0)
    if (arr[h] != _LEAF).any():
        return None
    ncell = arr[h + 3].astype(np.int64) << 8 | arr[h + 4].astype(np.int64)
    total = int(ncell.sum())
    if total != n_rows:
        return None
    if total == 0:
        return data, {}
    first = np.zeros(ncell.size, dtype=np.int64)
    np.cumsum(ncell[:-1], out=first[1:])
    grp = np.repeat(np.arange(ncell.size, dtype=np.int64), ncell)
    pp = h[grp] + 8 + 2 * (np.arange(total, dtype=np.int64) - first[grp])
    ptr = np.lib.stride_tricks.sliding_window_view(arr, 2)[pp].copy().view(">u2").reshape(-1)
    cell = base[grp] + ptr.astype(np.int64)
    if (cell >= base[grp] + page).any():
        return None
    psize, l1 = _varints(arr, cell)
    l2 = _varint_len(arr, cell + l1)  # the rowid (the id column's value) is not needed
    s = cell + l1 + l2
    hsize, l3 = _varints(arr, s)
    if (s + l3 + 4 > arr.shape[0]).any():
        return None
    st = np.lib.stride_tricks.sliding_window_view(arr, 3)[s + l3].astype(np.int64)
    st_id, st_topic, st_time = st[:, 0], st[:, 1], st[:, 2]
    st_data, l4 = _varints(arr, s + l3 + 3)
    if (hsize != l3 + 3 + l4).any() or (st_id != 0).any():
        return None
    sz_topic = np.array([_INT_SIZE.get(int(x), -1) for x in range(10)])[np.minimum(st_topic, 9)]
    sz_time = np.array([_INT_SIZE.get(int(x), -1) for x in range(10)])[np.minimum(st_time, 9)]
    if (sz_topic < 0).any() or (sz_time < 0).any() or (st_topic > 9).any() or (st_time > 9).any():
        return None
    if (st_data < 12).any() or (st_data % 2).any():
        return None
    v = s + hsize
    topic = _be_int(arr, v, sz_topic)
    topic = np.where(st_topic == 9, 1, topic)
    sel = np.isin(topic, np.array(sorted(wanted), dtype=np.int64))
    if not sel.any():
        return data, {}
    # a wanted row must be wholly on its page (no overflow pages)
    local_max = usable - 35
    if (psize[sel] > local_max).any():
        return None
    end = s + psize
    if (end[sel] > base[grp][sel] + usable).any():
        return None
    if not sel.all():
        v, st_time, sz_time, sz_topic, st_data, topic, end = (
            x[sel] for x in (v, st_time, sz_time, sz_topic, st_data, topic, end)
        )
    t_pos = v + sz_topic
    stamp = _be_int(arr, t_pos, sz_time)
    stamp = np.where(st_time == 9, 1, stamp)
    d0 = t_pos + sz_time
    dlen = (st_data - 12) // 2
    if (d0 + dlen != end).any():
        return None
    out: Spans = {}
    for cid in np.unique(topic).tolist():
        m = topic == cid
        out[int(cid)] = (stamp[m], d0[m], dlen[m])
    return data, out
