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


def _varints(
    arr: NDArray[np.uint8], pos: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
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


def _be_int(
    arr: NDArray[np.uint8], pos: NDArray[np.int64], size: NDArray[np.int64]
) -> NDArray[np.int64]:
    """Big-endian two's-complement integers of 0-8 bytes (per element) at ``pos``.

    Built from one 1-D byte gather per byte (much cheaper than a gather of 2-D windows);
    the widths present are found with one ``bincount``.
    """
    out = np.zeros(pos.shape[0], dtype=np.int64)
    if not pos.shape[0]:
        return out
    counts = np.bincount(size, minlength=9)
    for sz in np.flatnonzero(counts).tolist():
        if sz == 0:
            continue
        whole = counts[sz] == pos.shape[0]
        p = pos if whole else pos[size == sz]
        v = arr[p].astype(np.int64)
        for k in range(1, sz):
            v = (v << 8) | arr[p + k]
        if sz < 8:  # sign-extend (8 bytes wrap into int64 by themselves)
            sign = 1 << (8 * sz - 1)
            v = (v ^ sign) - sign
        if whole:
            return v
        out[size == sz] = v
    return out


def _interior_children(arr: NDArray[np.uint8], pg: int, page: int) -> list[int] | None:
    """Child pages of one interior page, left to right (the right-most last)."""
    base = (pg - 1) * page
    h = base + (100 if pg == 1 else 0)
    ncell = int(arr[h + 3]) << 8 | int(arr[h + 4])
    right = int.from_bytes(bytes(arr[h + 8 : h + 12]), "big")
    ptrs = arr[h + 12 : h + 12 + 2 * ncell].astype(np.int64)
    if ptrs.shape[0] != 2 * ncell:
        return None
    offs = base + (ptrs[0::2] << 8 | ptrs[1::2])
    if (offs + 4 > base + page).any():
        return None
    kids = arr[offs].astype(np.int64) << 24 | arr[offs + 1].astype(np.int64) << 16
    kids |= arr[offs + 2].astype(np.int64) << 8 | arr[offs + 3]
    return [*kids.tolist(), right]


def _leaves(arr: NDArray[np.uint8], root: int, page: int, n_pages: int) -> list[int] | None:
    """Leaf pages of the table b-tree, in rowid order (None on anything unexpected).

    A SQLite table b-tree keeps every leaf at the same depth, so the tree is walked level
    by level, left to right: only interior pages are visited one by one, and the page
    types of a whole level are checked at once.
    """
    level = [root]
    seen: set[int] = set()
    while True:
        pages = np.asarray(level, dtype=np.int64)
        if (pages < 1).any() or (pages > n_pages).any() or seen.intersection(level):
            return None
        if len(set(level)) != len(level):
            return None
        seen.update(level)
        heads = (pages - 1) * page + np.where(pages == 1, 100, 0)
        kinds = arr[heads]
        if (kinds == _LEAF).all():
            return level
        if not (kinds == _INTERIOR).all():
            return None  # a mixed level: not a table b-tree as SQLite writes it
        nxt: list[int] = []
        for pg in level:
            kids = _interior_children(arr, pg, page)
            if kids is None:
                return None
            nxt.extend(kids)
        level = nxt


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
    ptr = arr[pp].astype(np.int64) << 8 | arr[pp + 1]
    page_base = base[grp]
    cell = page_base + ptr
    if (cell >= page_base + page).any():
        return None
    psize, l1 = _varints(arr, cell)
    l2 = _varint_len(arr, cell + l1)  # the rowid (the id column's value) is not needed
    s = cell + l1 + l2
    hsize, l3 = _varints(arr, s)
    if (s + l3 + 4 > arr.shape[0]).any():
        return None
    q = s + l3
    st_id = arr[q].astype(np.int64)
    st_topic = arr[q + 1].astype(np.int64)
    st_time = arr[q + 2].astype(np.int64)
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
    if (end[sel] > page_base[sel] + usable).any():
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
