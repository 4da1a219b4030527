"""MCAP container reading without per-message Python work: catalog, chunks, batches.

The summary's records are walked once; its chunk indexes (one per chunk, tens of
thousands in a file of small chunks) are parsed with numpy into a :class:`ChunkTable`.
The chunks holding a wanted channel are read in file order: consecutive indexed chunks
are decompressed and joined into batches of about :data:`BATCH_BYTES` (zstd frames by
one streaming reader), and the positions of the wanted channels' messages are gathered
from their message index records in bulk, so a file of 1 KB chunks costs little more
than one of 1 MB chunks. Chunks that hold none of the wanted channels are never
decompressed; one batch is in memory at a time.

Where the summary is missing or incomplete (no chunk indexes, schemas or channels not
repeated, no metadata index: all valid), the data section is scanned for what is
missing, and chunks without message indexes are walked record by record. The messages
themselves are decoded by :mod:`dockfit.io.messages` (shared with the other containers).

Damaged files: without a usable summary the top-level records are scanned linearly;
a truncated file yields its complete chunks; a chunk with a bad CRC or undecodable
compression is skipped; a message index that does not match its chunk is replaced by a
walk of the chunk. Every such event is reported with :func:`dockfit.warn.warn`.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import FormatError
from dockfit.io.messages import ChannelInfo, SchemaInfo, _rows
from dockfit.warn import warn

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_DATA_END = 0x0F

_KNOWN_OPS = frozenset(range(0x01, 0x10))

_U64 = struct.Struct("<Q")

#: Message record prefix: opcode(1) length(8) channel(2) sequence(4) log(8) publish(8).
MSG_PREFIX = 31


class _Buf:
    """Little-endian field reader over bytes (MCAP record contents)."""

    __slots__ = ("data", "pos")

    def __init__(self, data: bytes | memoryview, pos: int = 0) -> None:
        self.data = data
        self.pos = pos

    def _take(self, n: int) -> int:
        p = self.pos
        if p + n > len(self.data):
            raise ValueError("record ends inside a field")
        self.pos = p + n
        return p

    def u16(self) -> int:
        return int(struct.unpack_from("<H", self.data, self._take(2))[0])

    def u32(self) -> int:
        return int(struct.unpack_from("<I", self.data, self._take(4))[0])

    def u64(self) -> int:
        return int(struct.unpack_from("<Q", self.data, self._take(8))[0])

    def raw(self, n: int) -> bytes:
        p = self._take(n)
        return bytes(self.data[p : p + n])

    def string(self) -> str:
        return self.raw(self.u32()).decode("utf-8", errors="replace")

    def bytes32(self) -> bytes:
        return self.raw(self.u32())

    def map_str(self) -> dict[str, str]:
        end = self.u32() + self.pos
        out: dict[str, str] = {}
        while self.pos < end:
            k = self.string()
            out[k] = self.string()
        return out

    def map_u16_u64(self) -> dict[int, int]:
        end = self.u32() + self.pos
        out: dict[int, int] = {}
        while self.pos < end:
            k = self.u16()
            out[k] = self.u64()
        return out


@dataclass
class ChunkRef:
    """Where a chunk and its message indexes are in the file."""

    offset: int
    length: int
    index_start: int = 0
    index_length: int = 0
    index_offsets: dict[int, int] | None = None
    walk: bool = False
    start_ns: int = 0
    end_ns: int = 0
    #: uncompressed size (from the chunk index; 0 when unknown)
    usize: int = 0


@dataclass
class ChunkTable:
    """The chunks of a file as arrays (one row per chunk, in file order).

    A file in small chunks has tens of thousands of them: held as numpy arrays they cost
    no Python work per chunk. ``ent_*`` are the message index offsets of the chunk index
    records (one row per chunk and channel, grouped by chunk).
    """

    offset: NDArray[np.int64]
    length: NDArray[np.int64]
    index_length: NDArray[np.int64]
    usize: NDArray[np.int64]
    start_ns: NDArray[np.int64]
    end_ns: NDArray[np.int64]
    walk: NDArray[np.bool_]
    ent_chunk: NDArray[np.int64]
    ent_cid: NDArray[np.int64]
    ent_off: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.offset.shape[0])

    def ref(self, i: int) -> ChunkRef:
        """The chunk ``i`` as a :class:`ChunkRef`."""
        a, b = np.searchsorted(self.ent_chunk, [i, i + 1])
        idx = dict(zip(self.ent_cid[a:b].tolist(), self.ent_off[a:b].tolist(), strict=True))
        o, ln = int(self.offset[i]), int(self.length[i])
        return ChunkRef(
            offset=o,
            length=ln,
            index_start=o + ln,
            index_length=int(self.index_length[i]),
            index_offsets=idx or None,
            walk=bool(self.walk[i]),
            start_ns=int(self.start_ns[i]),
            end_ns=int(self.end_ns[i]),
            usize=int(self.usize[i]),
        )

    @classmethod
    def from_refs(cls, refs: list[ChunkRef]) -> ChunkTable:
        """The table of a list of chunks."""
        ec: list[int] = []
        ei: list[int] = []
        eo: list[int] = []
        for k, c in enumerate(refs):
            for cid, off in (c.index_offsets or {}).items():
                ec.append(k)
                ei.append(cid)
                eo.append(off)

        def col(vals: list[int]) -> NDArray[np.int64]:
            return np.array(vals, dtype=np.int64)

        return cls(
            offset=col([c.offset for c in refs]),
            length=col([c.length for c in refs]),
            index_length=col([c.index_length for c in refs]),
            usize=col([c.usize for c in refs]),
            start_ns=col([c.start_ns for c in refs]),
            end_ns=col([c.end_ns for c in refs]),
            walk=np.array([c.walk or c.index_offsets is None for c in refs], dtype=bool),
            ent_chunk=col(ec),
            ent_cid=col(ei),
            ent_off=col(eo),
        )


@dataclass
class Catalog:
    """Everything known about a file before any message is decoded."""

    size: int
    profile: str = ""
    library: str = ""
    schemas: dict[int, SchemaInfo] = field(default_factory=dict)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    #: the chunks as arrays (from the summary), until someone asks for :attr:`chunks`
    table: ChunkTable | None = None
    _chunks: list[ChunkRef] | None = None
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    message_counts: dict[int, int] = field(default_factory=dict)
    #: messages outside chunks: channel -> [(log_ns, file offset of the data, length)]
    loose: dict[int, list[tuple[int, int, int]]] = field(default_factory=dict)
    indexed: bool = False
    skipped_chunks: int = 0
    #: the summary has metadata index records (so every metadata record is known)
    metadata_indexed: bool = False
    #: Statistics' metadata count (None without Statistics)
    metadata_count: int | None = None
    #: Statistics' channel count equals the channels known
    channels_complete: bool = False

    @property
    def chunks(self) -> list[ChunkRef]:
        """The chunks as a list of :class:`ChunkRef` (made from the table on first use)."""
        if self._chunks is None:
            t = self.table
            self._chunks = [t.ref(i) for i in range(len(t))] if t is not None else []
            self.table = None
        return self._chunks

    @property
    def n_chunks(self) -> int:
        """Number of chunks (without making the list)."""
        if self._chunks is None:
            return len(self.table) if self.table is not None else 0
        return len(self._chunks)

    def chunk_table(self) -> ChunkTable:
        """The chunks as arrays."""
        if self._chunks is None and self.table is not None:
            return self.table
        return ChunkTable.from_refs(self.chunks)


def _file_size(f: IO[bytes]) -> int:
    try:
        return os.fstat(f.fileno()).st_size
    except (OSError, AttributeError, ValueError):
        pos = f.tell()
        end = f.seek(0, 2)
        f.seek(pos)
        return int(end)


def _read_at(f: IO[bytes], offset: int, n: int) -> bytes:
    """Read up to ``n`` bytes at ``offset``; garbled offsets or lengths (from a damaged
    index) give short or empty reads, never a huge allocation or an OSError."""
    size = _file_size(f)
    if offset < 0 or offset >= size or n <= 0:
        return b""
    f.seek(offset)
    return f.read(min(n, size - offset))


def _parse_schema(b: _Buf) -> SchemaInfo:
    sid = b.u16()
    name = b.string()
    enc = b.string()
    return SchemaInfo(sid, name, enc, b.bytes32())


def _parse_channel(b: _Buf) -> ChannelInfo:
    cid = b.u16()
    sid = b.u16()
    topic = b.string()
    enc = b.string()
    return ChannelInfo(cid, topic, enc, sid, b.map_str())


def _parse_metadata(b: _Buf) -> tuple[str, dict[str, str]]:
    name = b.string()
    return name, b.map_str()


def read_catalog(f: IO[bytes], size: int, name: str) -> Catalog:
    """Read the structure of an MCAP file: schemas, channels, chunks and metadata.

    Parameters
    ----------
    f : binary file
        Open file, seekable.
    size : int
        File size, bytes.
    name : str
        File name for messages.

    Returns
    -------
    Catalog
        The catalog; what was damaged is said with :func:`dockfit.warn.warn`.

    Raises
    ------
    FormatError
        If the file is not an MCAP file at all.
    """
    head = _read_at(f, 0, 8)
    if size == 0:
        raise FormatError(f"{name!r} is empty; give an MCAP recording or a run manifest TOML")
    if head != MAGIC:
        raise FormatError(
            f"{name!r} is not an MCAP file (no MCAP magic bytes); give an MCAP recording "
            "or a run manifest TOML"
        )
    cat = Catalog(size=size)
    if not _try_summary(f, cat, name):
        _linear_scan(f, cat, name)
    elif _incomplete_summary(cat):
        # a valid file whose summary does not repeat everything (no chunk indexes, no
        # repeated schemas or channels, no metadata index): the records are in the data
        # section; the summary's own entries are kept
        _linear_scan(
            f, cat, name, quiet=True, chunks=not cat.n_chunks, metadata=not cat.metadata_indexed
        )
    if _missing_records(cat):
        _channels_from_chunks(f, cat, name)
    for ch in cat.channels.values():
        ch.schema = cat.schemas.get(ch.schema_id)
    return cat


def _incomplete_summary(cat: Catalog) -> bool:
    """Whether records the reader needs may be outside the summary."""
    if not cat.n_chunks:
        return True  # unchunked messages, or chunks without chunk indexes
    if not cat.metadata_indexed and cat.metadata_count != 0:
        return True
    return _missing_schemas(cat) or not cat.channels


def _missing_schemas(cat: Catalog) -> bool:
    return any(
        ch.schema_id != 0 and ch.schema_id not in cat.schemas for ch in cat.channels.values()
    )


def _missing_records(cat: Catalog) -> bool:
    """Whether chunks must be looked into for schema / channel records."""
    if not cat.n_chunks:
        return False
    if _missing_schemas(cat) or not cat.channels:
        return True
    t = cat.chunk_table()
    if set(np.unique(t.ent_cid).tolist()) - set(cat.channels):
        return True
    # chunks without message indexes may hold channels the summary does not list
    return bool(t.walk.any()) and not cat.channels_complete


def _try_summary(f: IO[bytes], cat: Catalog, name: str) -> bool:
    size = cat.size
    if size < 8 + 29 + 8:
        return False
    tail = _read_at(f, size - 37, 37)
    if tail[-8:] != MAGIC or tail[0] != OP_FOOTER:
        return False
    (ln,) = struct.unpack_from("<Q", tail, 1)
    if ln != 20:
        return False
    summary_start, summary_offset_start, _crc = struct.unpack_from("<QQI", tail, 9)
    footer_pos = size - 37
    if summary_start == 0:
        return False
    if not 8 <= summary_start <= footer_pos:
        warn(f"{name}: the summary offset is invalid; scanned the file instead")
        return False
    end = (
        summary_offset_start if summary_start <= summary_offset_start <= footer_pos else footer_pos
    )
    data = _read_at(f, summary_start, end - summary_start)
    meta_idx: list[tuple[int, int]] = []
    n_channels: int | None = None
    ci_pos: list[int] = []
    ci_len: list[int] = []
    u64 = _U64.unpack_from
    add_pos, add_len = ci_pos.append, ci_len.append
    n_data = len(data)
    try:
        pos = 0
        while pos < n_data:
            op = data[pos]
            (rl,) = u64(data, pos + 1)
            if pos + 9 + rl > n_data:
                raise ValueError("summary record overruns")
            if op == OP_CHUNK_INDEX:  # the many small records: parsed in bulk below
                add_pos(pos)
                add_len(rl)
                pos += 9 + rl
                continue
            body = _Buf(memoryview(data)[pos + 9 : pos + 9 + rl])
            if op == OP_SCHEMA:
                s = _parse_schema(body)
                cat.schemas[s.id] = s
            elif op == OP_CHANNEL:
                c = _parse_channel(body)
                cat.channels[c.id] = c
            elif op == OP_CHUNK_INDEX:
                ci_pos.append(pos)
                ci_len.append(rl)
            elif op == OP_STATISTICS:
                body.u64()  # message count
                body.u16()  # schema count
                n_channels = body.u32()
                body.u32()  # attachment count
                cat.metadata_count = body.u32()
                body.u32()  # chunk count
                body.u64()
                body.u64()
                end_m = body.u32() + body.pos
                while body.pos < end_m:
                    k = body.u16()
                    cat.message_counts[k] = body.u64()
            elif op == OP_METADATA_INDEX:
                moff = body.u64()
                mlen = body.u64()
                meta_idx.append((moff, mlen))
            pos += 9 + rl
        cat.table = _chunk_indexes(data, ci_pos, ci_len)
    except (ValueError, struct.error, IndexError):
        cat.schemas.clear()
        cat.channels.clear()
        cat.table = None
        cat._chunks = None
        cat.message_counts.clear()
        warn(f"{name}: the summary section is corrupt; scanned the file instead")
        return False
    if not cat.n_chunks and not cat.channels and cat.metadata_count is None:
        return False
    cat.metadata_indexed = bool(meta_idx)
    cat.channels_complete = n_channels is not None and n_channels == len(cat.channels)
    for moff, mlen in meta_idx:
        rec = _read_at(f, moff, mlen)
        if len(rec) == mlen and mlen >= 9 and rec[0] == OP_METADATA:
            try:
                cat.metadata.append(_parse_metadata(_Buf(memoryview(rec)[9:])))
            except (ValueError, struct.error):
                warn(f"{name}: a metadata record is corrupt and was ignored")
    hdr = _read_at(f, 8, 9)
    if len(hdr) == 9 and hdr[0] == OP_HEADER:
        (hl,) = struct.unpack_from("<Q", hdr, 1)
        try:
            hb = _Buf(_read_at(f, 17, min(hl, 1 << 16)))
            cat.profile = hb.string()
            cat.library = hb.string()
        except (ValueError, struct.error):
            pass
    cat.indexed = True
    return True


def _chunk_indexes(data: bytes, ci_pos: list[int], ci_len: list[int]) -> ChunkTable | None:
    """Parse the summary's Chunk Index records with numpy (there is one per chunk).

    Raises
    ------
    ValueError
        If a record's fields do not fit in it.
    """
    if not ci_pos:
        return None
    arr = np.frombuffer(data, dtype=np.uint8)
    p = np.array(ci_pos, dtype=np.int64) + 9
    end = p + np.array(ci_len, dtype=np.int64)
    if (end - p < 36 + 8 + 4 + 16).any():
        raise ValueError("chunk index record too short")
    head = _rows(arr, p, 36)  # start, end, chunk offset, chunk length, map length
    fixed = np.ascontiguousarray(head[:, :32]).view("<u8").astype(np.int64)
    t0, t1, off, clen = fixed[:, 0], fixed[:, 1], fixed[:, 2], fixed[:, 3]
    mlen = np.ascontiguousarray(head[:, 32:36]).view("<u4").reshape(-1).astype(np.int64)
    if (mlen % 10).any() or (p + 36 + mlen + 8 + 4 + 16 > end).any():
        raise ValueError("chunk index map overruns its record")
    ilen = _u64_at(arr, p + 36 + mlen)
    complen = _u32_at(arr, p + 36 + mlen + 8)
    if (p + 36 + mlen + 12 + complen + 16 > end).any():
        raise ValueError("chunk index compression field overruns its record")
    usize = _u64_at(arr, p + 36 + mlen + 12 + complen + 8)
    counts = mlen // 10
    total = int(counts.sum())
    first = np.zeros(counts.size, dtype=np.int64)
    np.cumsum(counts[:-1], out=first[1:])
    grp = np.repeat(np.arange(counts.size, dtype=np.int64), counts)
    epos = p[grp] + 36 + 10 * (np.arange(total, dtype=np.int64) - first[grp])
    if total:
        ecid = _rows(arr, epos, 2).view("<u2").reshape(-1).astype(np.int64)
        eoff = _u64_at(arr, epos + 2)
    else:
        ecid = eoff = np.zeros(0, dtype=np.int64)
    if (np.diff(off) <= 0).any():
        order = np.argsort(off, kind="stable")
        # chunk indexes out of file order: sort the rows and renumber the entries
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        grp = rank[grp]
        eo = np.argsort(grp, kind="stable")
        grp, ecid, eoff = grp[eo], ecid[eo], eoff[eo]
        t0, t1, off, clen, ilen, usize, counts = (
            x[order] for x in (t0, t1, off, clen, ilen, usize, counts)
        )
    return ChunkTable(
        offset=off,
        length=clen,
        index_length=ilen,
        usize=usize,
        start_ns=t0,
        end_ns=t1,
        walk=counts == 0,
        ent_chunk=grp,
        ent_cid=ecid,
        ent_off=eoff,
    )


def _linear_scan(
    f: IO[bytes],
    cat: Catalog,
    name: str,
    *,
    quiet: bool = False,
    chunks: bool = True,
    metadata: bool = True,
) -> None:
    """Read the top-level records one by one (schemas, channels, metadata, chunks, messages).

    ``quiet``: the summary was read (only what it lacks is taken from here); ``chunks`` /
    ``metadata``: also collect chunk records / metadata records.
    """
    size = cat.size
    pos = 8
    f.seek(pos)
    last_chunk: ChunkRef | None = None
    truncated_at: int | None = None
    clean_end = False
    while pos < size:
        hdr = _read_at(f, pos, 9)
        if len(hdr) < 9:
            truncated_at = pos
            break
        op = hdr[0]
        (rl,) = struct.unpack_from("<Q", hdr, 1)
        if (op not in _KNOWN_OPS and op < 0x80) or pos + 9 + rl > size:
            truncated_at = pos
            break
        if op == OP_CHUNK:
            if chunks:
                last_chunk = ChunkRef(offset=pos, length=9 + rl, index_start=pos + 9 + rl)
                last_chunk.index_offsets = {}
                cat.chunks.append(last_chunk)
        elif op == OP_MESSAGE_INDEX and last_chunk is not None:
            chb = _read_at(f, pos + 9, 2)
            if len(chb) == 2:
                (cid,) = struct.unpack_from("<H", chb)
                assert last_chunk.index_offsets is not None
                last_chunk.index_offsets[cid] = pos
                last_chunk.index_length = pos + 9 + rl - last_chunk.index_start
        elif op == OP_MESSAGE:
            # only the record prefix is read now; the data is read if the channel is needed
            pre = _read_at(f, pos + 9, 22)
            if rl >= 22 and len(pre) == 22:
                cid, _seq, log, _pub = struct.unpack_from("<HIQQ", pre)
                cat.loose.setdefault(cid, []).append((log, pos + 9 + 22, rl - 22))
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_METADATA, OP_HEADER):
            body = _read_at(f, pos + 9, rl)
            try:
                b = _Buf(body)
                if op == OP_SCHEMA:
                    s = _parse_schema(b)
                    cat.schemas.setdefault(s.id, s)
                elif op == OP_CHANNEL:
                    chan = _parse_channel(b)
                    cat.channels.setdefault(chan.id, chan)
                elif op == OP_METADATA:
                    if metadata:
                        cat.metadata.append(_parse_metadata(b))
                else:
                    cat.profile = b.string()
                    cat.library = b.string()
            except (ValueError, struct.error):
                warn(f"{name}: a corrupt record at byte {pos} was ignored")
            last_chunk = None
        elif op in (OP_FOOTER, OP_DATA_END) and quiet:
            clean_end = True
            break  # the summary section was read already
        elif op == OP_FOOTER:
            clean_end = True
            break
        elif op not in (OP_MESSAGE_INDEX,):
            last_chunk = None
        pos += 9 + rl
    for c in cat.chunks:
        if not c.index_offsets:
            c.index_offsets = None
            c.walk = True
    if quiet and truncated_at is None:
        return
    if truncated_at is not None:
        if cat.chunks:
            cat.chunks[-1].walk = True  # its message indexes may be cut
        warn(
            f"{name}: the file is truncated or damaged at byte {truncated_at} of {size}; "
            f"used the {len(cat.chunks)} chunk(s) before it"
        )
    elif not clean_end:
        warn(f"{name}: the file has no footer; scanned it linearly")
    # (a complete file without a summary section is valid: nothing to warn about)


def _channels_from_chunks(f: IO[bytes], cat: Catalog, name: str) -> None:
    """Find schema/channel records inside chunks (decompresses each chunk once)."""
    for c in cat.chunks:
        got = _load_chunk(f, c, cat, name, count_skip=False)
        if got is None:
            continue
        buf, offsets = got
        if offsets is None:
            recs = _walk_records(buf, want_messages=False)
        else:
            recs = _gap_records(buf, offsets)
        for op, start, rl in recs:
            try:
                b = _Buf(memoryview(buf)[start + 9 : start + 9 + rl])
                if op == OP_SCHEMA:
                    s = _parse_schema(b)
                    cat.schemas.setdefault(s.id, s)
                elif op == OP_CHANNEL:
                    ch = _parse_channel(b)
                    cat.channels.setdefault(ch.id, ch)
            except (ValueError, struct.error):
                warn(f"{name}: a corrupt record inside a chunk was ignored")


def _gap_records(
    buf: bytes, index: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]]
) -> list[tuple[int, int, int]]:
    """Non-message records of a chunk, found in the gaps between indexed messages."""
    arr = np.frombuffer(buf, dtype=np.uint8)
    if index:
        offs = np.sort(np.concatenate([v[1] for v in index.values()]))
    else:
        offs = np.zeros(0, dtype=np.int64)
    size = len(buf)
    offs = offs[(offs >= 0) & (offs + 9 <= size)]
    if offs.size:
        lens_u = _gather_u64(arr, offs + 1)
        ok = lens_u <= np.uint64(size)  # a garbled index or length: ignore that entry
        offs = offs[ok]
        lens = lens_u[ok].astype(np.int64)
        ok2 = offs + 9 + lens <= size
        offs, lens = offs[ok2], lens[ok2]
    else:
        lens = offs
    ends = offs + 9 + lens
    starts = np.concatenate([[0], ends])
    stops = np.concatenate([offs, [size]])
    out: list[tuple[int, int, int]] = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        p = max(0, int(a))
        while p + 9 <= min(int(b), size):
            op = buf[p]
            (rl,) = struct.unpack_from("<Q", buf, p + 1)
            if p + 9 + rl > len(buf):
                break
            if op != OP_MESSAGE:
                out.append((op, p, rl))
            p += 9 + rl
    return out


def _walk_records(buf: bytes, want_messages: bool = True) -> list[tuple[int, int, int]]:
    """Every record of a chunk, by walking (per-record Python work: fallback only)."""
    out: list[tuple[int, int, int]] = []
    p = 0
    n = len(buf)
    unpack = struct.unpack_from
    while p + 9 <= n:
        op = buf[p]
        (rl,) = unpack("<Q", buf, p + 1)
        if p + 9 + rl > n:
            break
        if want_messages or op != OP_MESSAGE:
            out.append((op, p, rl))
        p += 9 + rl
    return out


def _gather_u64(arr: NDArray[np.uint8], offs: NDArray[np.int64]) -> NDArray[np.uint64]:
    return _rows(arr, offs, 8).view("<u8").reshape(-1)


def _gather_u16(arr: NDArray[np.uint8], offs: NDArray[np.int64]) -> NDArray[np.uint16]:
    return _rows(arr, offs, 2).view("<u2").reshape(-1)


def _gather_words(
    arr: NDArray[np.uint8], offs: NDArray[np.int64], count: int, dtype: str
) -> NDArray[Any]:
    """Gather ``count`` consecutive 8-byte words at each byte offset (any alignment).

    Returns an ``(n, count)`` array of ``dtype`` in native byte order.
    """
    rows = _rows(arr, offs, 8 * count)
    out = rows.view(dtype).reshape(offs.shape[0], count)
    return out.astype(out.dtype.newbyteorder("="), copy=False)


_ZSTD: list[Any] = []


def _decompress(compression: str, data: bytes, usize: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        if not _ZSTD:
            import zstandard

            _ZSTD.append(zstandard.ZstdDecompressor())
        out = _ZSTD[0].decompress(data, max_output_size=usize)
        return out if isinstance(out, bytes) else bytes(out)
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(data))
    raise ValueError(f"unsupported chunk compression {compression!r}")


def _load_chunk(
    f: IO[bytes], c: ChunkRef, cat: Catalog, name: str, *, count_skip: bool = True
) -> tuple[bytes, dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] | None] | None:
    """Read, decompress and CRC-check one chunk; return its bytes and message index."""
    raw = _read_at(f, c.offset, c.length + (c.index_length if not c.walk else 0))
    try:
        if len(raw) < c.length or raw[0] != OP_CHUNK:
            raise ValueError("no chunk record at the indexed offset")
        b = _Buf(memoryview(raw)[9 : c.length])
        b.u64()
        b.u64()
        usize = b.u64()
        crc = b.u32()
        comp = b.string()
        clen = b.u64()
        if b.pos + clen > c.length - 9:
            raise ValueError("chunk data overruns its record")
        data = bytes(raw[9 + b.pos : 9 + b.pos + clen])
        if usize > max(1 << 26, 2000 * clen):
            raise ValueError(f"implausible uncompressed size {usize} for {clen} bytes")
        buf = _decompress(comp, data, usize)
        del data
        if len(buf) != usize:
            raise ValueError("decompressed size differs from the chunk header")
        if crc != 0 and zlib.crc32(buf) != crc:
            raise ValueError("chunk CRC mismatch")
    except Exception as exc:  # zstd/lz4 raise their own error types on garbage
        if count_skip:
            cat.skipped_chunks += 1
            warn(
                f"{name}: skipped a corrupt chunk at byte {c.offset} ({exc}); its messages are lost"
            )
        return None
    if c.walk or c.index_offsets is None:
        return buf, None
    index: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
    for cid, ioff in c.index_offsets.items():
        rel = ioff - c.offset
        if rel + 15 > len(raw) or raw[rel] != OP_MESSAGE_INDEX:
            return buf, None
        (rl,) = struct.unpack_from("<Q", raw, rel + 1)
        (nbytes,) = struct.unpack_from("<I", raw, rel + 11)
        if rel + 15 + nbytes > len(raw) or nbytes % 16 or nbytes + 6 > rl:
            return buf, None
        pairs = np.frombuffer(raw, dtype="<u8", count=nbytes // 8, offset=rel + 15).reshape(-1, 2)
        index[cid] = (pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64))
    return buf, index


def iter_chunks(
    f: IO[bytes],
    cat: Catalog,
    name: str,
    channel_ids: set[int],
    chunks: list[ChunkRef] | None = None,
) -> Any:
    """Yield ``(buf, {channel: (log_ns, offsets)})`` for every chunk holding a wanted channel.

    Parameters
    ----------
    f : binary file
        The open MCAP file.
    cat : Catalog
        Its catalog.
    name : str
        File name for messages.
    channel_ids : set of int
        Channels wanted; chunks without them are not decompressed.
    chunks : list of ChunkRef, optional
        Only these chunks (default: all).

    Yields
    ------
    tuple
        The decompressed chunk (bytes); per wanted channel present, the log times and
        the offsets of its message records (int64 arrays); whether these come from the
        file's message index (else from walking the chunk); the chunk's file offset.
    """
    for c in cat.chunks if chunks is None else chunks:
        if c.index_offsets is not None and not c.walk and not (channel_ids & set(c.index_offsets)):
            continue
        got = _load_chunk(f, c, cat, name)
        if got is None:
            continue
        buf, index = got
        indexed = index is not None
        if index is None:
            index = _index_by_walking(buf, channel_ids)
        sel = {cid: v for cid, v in index.items() if cid in channel_ids and v[1].size}
        if sel:
            yield buf, sel, indexed, c.offset
        del buf


def _index_by_walking(
    buf: bytes, channel_ids: set[int]
) -> dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]]:
    per: dict[int, tuple[list[int], list[int]]] = {}
    for op, p, rl in _walk_records(buf):
        if op != OP_MESSAGE or rl < 22:
            continue
        cid, _seq, log = struct.unpack_from("<HIQ", buf, p + 9)
        if cid in channel_ids:
            lg, of = per.setdefault(cid, ([], []))
            lg.append(log)
            of.append(p)
    return {
        k: (np.array(v[0], dtype=np.int64), np.array(v[1], dtype=np.int64)) for k, v in per.items()
    }


def record_spans(
    buf: bytes,
    cid: int,
    log_ns: NDArray[np.int64],
    offs: NDArray[np.int64],
    *,
    strict: bool,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]] | None:
    """Check message record offsets of one channel and return where their data are.

    Parameters
    ----------
    buf : bytes
        Decompressed chunk records.
    cid : int
        The channel.
    log_ns, offs : ndarray of int64
        Log times and record offsets (message index).
    strict : bool
        If any offset does not start one of this channel's messages, return None (the
        caller then walks the chunk); otherwise mark such entries undecodable
        (data start -1).

    Returns
    -------
    tuple or None
        ``(log_ns, data start, data length)``.
    """
    arr = np.frombuffer(buf, dtype=np.uint8)
    ok = (offs >= 0) & (offs + MSG_PREFIX <= arr.shape[0])
    if not ok.all() and strict:
        return None
    safe = np.where(ok, offs, 0)
    prefix = _rows(arr, safe, 11)
    rl = prefix[:, 1:9].copy().view("<u8").reshape(-1)
    ch = prefix[:, 9:11].copy().view("<u2").reshape(-1)
    good = ok & (prefix[:, 0] == OP_MESSAGE) & (ch == cid) & (rl >= 22)
    good &= rl <= np.uint64(arr.shape[0])
    rl_i = np.where(good, rl, 22).astype(np.int64)
    good &= safe + 9 + rl_i <= arr.shape[0]
    if not good.all() and strict:
        return None
    data0 = np.where(good, safe + MSG_PREFIX, -1)
    return log_ns, data0, rl_i - 22


#: Uncompressed bytes of consecutive chunks decoded together (small chunks are joined).
BATCH_BYTES = 1 << 20
#: Largest gap (bytes) between the chunks of one joined batch (skipped chunks are read).
BATCH_GAP = 1 << 16


def _per_chunk(
    f: IO[bytes], cat: Catalog, name: str, channel_ids: set[int], chunks: list[ChunkRef]
) -> Any:
    """Chunk by chunk, with the message index checked against the records."""
    for buf, sel, indexed, offset in iter_chunks(f, cat, name, channel_ids, chunks):
        out = {}
        redo = []
        for cid, (log_ns, offs) in sel.items():
            spans = record_spans(buf, cid, log_ns, offs, strict=indexed)
            if spans is None:
                redo.append(cid)
            else:
                out[cid] = spans
        if redo:
            # the file's message index does not match the chunk: walk the records instead
            warn(
                f"{name}: the message index of the chunk at byte {offset} is inconsistent; "
                "read that chunk record by record instead"
            )
            walked = _index_by_walking(buf, set(redo))
            for cid in redo:
                if cid in walked:
                    spans = record_spans(buf, cid, *walked[cid], strict=False)
                    assert spans is not None
                    out[cid] = spans
        yield buf, out


def _u64_at(arr: NDArray[np.uint8], offs: NDArray[np.int64]) -> NDArray[np.int64]:
    return _rows(arr, offs, 8).view("<u8").reshape(-1).astype(np.int64)


def _u32_at(arr: NDArray[np.uint8], offs: NDArray[np.int64]) -> NDArray[np.int64]:
    return _rows(arr, offs, 4).view("<u4").reshape(-1).astype(np.int64)


_ZDCTX: list[Any] = []


def _decompress_many(comp: str, frames: list[memoryview], sizes: list[int]) -> list[bytes]:
    if comp == "":
        return [bytes(x) for x in frames]
    if comp == "zstd":
        if not _ZDCTX:
            import zstandard

            _ZDCTX.append(zstandard.ZstdDecompressor())
        dec = _ZDCTX[0].decompress
        return [dec(fr, max_output_size=n) for fr, n in zip(frames, sizes, strict=True)]
    if comp == "lz4":
        import lz4.frame

        d4 = lz4.frame.decompress
        return [bytes(d4(fr)) for fr in frames]
    raise ValueError(f"unsupported chunk compression {comp!r}")


def _zstd_across(frames: list[memoryview], total: int) -> bytes:
    """Decompress consecutive zstd frames with one streaming reader."""
    if not _ZDCTX:
        import zstandard

        _ZDCTX.append(zstandard.ZstdDecompressor())
    src = b"".join(frames)
    parts = []
    got = 0
    with _ZDCTX[0].stream_reader(src, read_across_frames=True) as r:
        while got <= total:
            b = r.read(max(total - got, 0) + 1)
            if not b:
                break
            parts.append(b)
            got += len(b)
    return b"".join(parts) if len(parts) != 1 else parts[0]


def _joined(
    f: IO[bytes],
    t: ChunkTable,
    rows: NDArray[np.int64],
    wanted: NDArray[np.bool_],
) -> tuple[bytes, dict[int, tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]]] | None:
    """Several indexed chunks decompressed and joined, their message indexes read in bulk.

    ``rows`` are the table rows of the chunks (in file order), ``wanted`` marks the table's
    index entries of the wanted channels. Returns None when anything does not check out
    (then the chunks go one by one, where damage is reported precisely).
    """
    first_row, last_row = int(rows[0]), int(rows[-1])
    base = int(t.offset[first_row])
    stop = int(t.offset[last_row] + t.length[last_row] + t.index_length[last_row])
    region = _read_at(f, base, stop - base)
    arr = np.frombuffer(region, dtype=np.uint8)
    n = arr.shape[0]
    rel = t.offset[rows] - base
    clen_rec = t.length[rows]
    if (rel + clen_rec > n).any() or (clen_rec < 9 + 40).any() or (arr[rel] != OP_CHUNK).any():
        return None
    usize = _u64_at(arr, rel + 9 + 16)
    crc = _u32_at(arr, rel + 9 + 24)
    complen = _u32_at(arr, rel + 9 + 28)
    if (complen != complen[0]).any() or complen[0] > 32:
        return None
    k = int(complen[0])
    if k:
        comp_rows = _rows(arr, rel + 9 + 32, k)
        if (comp_rows != comp_rows[0]).any():
            return None
        comp = bytes(comp_rows[0]).decode("latin-1")
    else:
        comp = ""
    clen = _u64_at(arr, rel + 9 + 32 + k)
    d0 = rel + 9 + 32 + k + 8
    if (d0 + clen > rel + clen_rec).any() or (usize > np.maximum(1 << 26, 2000 * clen)).any():
        return None
    mv = memoryview(region)
    # slicing, decompressing and checking go through C-level map() calls: no Python
    # bytecode runs per chunk
    frames = list(map(mv.__getitem__, map(slice, d0.tolist(), (d0 + clen).tolist())))
    try:
        if comp == "zstd":
            # one streaming call decodes the frames back to back (no per-frame setup)
            joined = _zstd_across(frames, int(usize.sum()))
            sizes = usize
        else:
            bufs = _decompress_many(comp, frames, usize.tolist())
            sizes = np.fromiter(map(len, bufs), dtype=np.int64, count=len(bufs))
            joined = b"".join(bufs)
            del bufs
    except Exception:  # zstd / lz4 errors: let the chunk-by-chunk path say which chunk
        return None
    del frames
    if (sizes != usize).any() or len(joined) != int(usize.sum()):
        return None
    starts = np.zeros(rows.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    checked = crc != 0
    if checked.any():
        jv = memoryview(joined)
        pieces = map(jv.__getitem__, map(slice, starts.tolist(), (starts + sizes).tolist()))
        got_crc = np.fromiter(map(zlib.crc32, pieces), dtype=np.int64, count=rows.size)
        del jv
        if (got_crc[checked] != crc[checked]).any():
            return None
    starts = np.zeros(rows.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    # the message index records of the wanted channels, gathered in one go
    a, b = np.searchsorted(t.ent_chunk, [first_row, last_row + 1])
    m = wanted[a:b]
    ech = t.ent_chunk[a:b][m]
    which = np.searchsorted(rows, ech)
    if ech.size == 0:
        return joined, {}
    if (which >= rows.size).any() or (rows[np.minimum(which, rows.size - 1)] != ech).any():
        return None
    cid_arr = t.ent_cid[a:b][m]
    p = t.ent_off[a:b][m] - base
    if (p < 0).any() or (p + 15 > n).any() or (arr[p] != OP_MESSAGE_INDEX).any():
        return None
    ch = _rows(arr, p + 9, 2).view("<u2").reshape(-1).astype(np.int64)
    nbytes = _u32_at(arr, p + 11)
    if (ch != cid_arr).any() or (nbytes % 16).any() or (p + 15 + nbytes > n).any():
        return None
    if (nbytes + 6 > _u64_at(arr, p + 1)).any():
        return None
    counts = nbytes // 16
    total = int(counts.sum())
    first = np.zeros(counts.size, dtype=np.int64)
    np.cumsum(counts[:-1], out=first[1:])
    grp = np.repeat(np.arange(counts.size, dtype=np.int64), counts)
    epos = p[grp] + 15 + 16 * (np.arange(total, dtype=np.int64) - first[grp])
    pairs = _rows(arr, epos, 16).view("<u8").reshape(-1, 2)
    log_all = pairs[:, 0].astype(np.int64)
    chunk_of = which[grp]
    off_all = pairs[:, 1].astype(np.int64) + starts[chunk_of]
    out = {}
    ecid = cid_arr[grp]
    for cid in np.unique(cid_arr).tolist():
        sel = ecid == cid
        # entries are grouped by chunk already (the table's order), in the index's order
        spans = record_spans(joined, int(cid), log_all[sel], off_all[sel], strict=True)
        if spans is None:
            return None
        out[int(cid)] = spans
    return joined, out


def batches(f: IO[bytes], cat: Catalog, name: str, channel_ids: set[int]) -> Any:
    """Yield every wanted channel's messages, chunk by chunk, then the unchunked ones.

    Consecutive indexed chunks are decompressed and joined into batches of about
    :data:`BATCH_BYTES`, whose message indexes are read with numpy: small chunks cost
    little more than large ones. Chunks without (or with damaged) message indexes go one
    by one.

    Parameters
    ----------
    f : binary file
        The open MCAP file.
    cat : Catalog
        Its catalog.
    name : str
        File name for messages.
    channel_ids : set of int
        Channels wanted.

    Yields
    ------
    tuple
        ``(buf, {channel: (log_ns, data start, data length)})``.
    """
    t = cat.chunk_table()
    wanted = np.isin(t.ent_cid, np.array(sorted(channel_ids), dtype=np.int64))
    has = np.zeros(len(t), dtype=bool)
    has[t.ent_chunk[wanted]] = True
    sel = np.flatnonzero(has | t.walk)
    walk_sel = t.walk[sel]
    yield from _planned(f, cat, name, channel_ids, t, sel, walk_sel, wanted) if sel.size else ()
    for cid in sorted(channel_ids):
        loose = cat.loose.get(cid)
        if loose:
            datas = [_read_at(f, off_, ln) for _lg, off_, ln in loose]
            blob = b"".join(datas)
            lens = np.array([len(d) for d in datas], dtype=np.int64)
            starts = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
            logs = np.array([lg for lg, _o, _l in loose], dtype=np.int64)
            yield blob, {cid: (logs, starts, lens)}


def _planned(
    f: IO[bytes],
    cat: Catalog,
    name: str,
    channel_ids: set[int],
    t: ChunkTable,
    sel: NDArray[np.int64],
    walk_sel: NDArray[np.bool_],
    wanted: NDArray[np.bool_],
) -> Any:
    """The selected chunks (table rows ``sel``) in batches."""
    # batches: runs of indexed chunks, cut at walked chunks, at gaps over BATCH_GAP and
    # every BATCH_BYTES of (uncompressed) data
    size_of = np.maximum(np.maximum(t.usize[sel], t.length[sel]), 1)
    stop = t.offset[sel] + t.length[sel] + t.index_length[sel]
    gap = np.zeros(sel.size, dtype=np.int64)
    gap[1:] = t.offset[sel][1:] - stop[:-1]
    cut = walk_sel.copy()
    cut[1:] |= walk_sel[:-1] | (gap[1:] < 0) | (gap[1:] > BATCH_GAP)
    segment = np.cumsum(cut)
    csum = np.cumsum(size_of)
    before = csum - size_of  # data before each chunk
    firsts = np.flatnonzero(np.concatenate([[True], segment[1:] != segment[:-1]]))
    seg_start = np.repeat(before[firsts], np.diff(np.concatenate([firsts, [sel.size]])))
    bucket = (before - seg_start) // BATCH_BYTES
    new_batch = np.zeros(sel.size, dtype=bool)
    new_batch[1:] = (segment[1:] != segment[:-1]) | (bucket[1:] != bucket[:-1])
    for grp in np.split(np.arange(sel.size), np.flatnonzero(new_batch)):
        rows = sel[grp]
        if walk_sel[grp[0]]:
            for r in rows.tolist():
                yield from _per_chunk(f, cat, name, channel_ids, [t.ref(r)])
            continue
        got = _joined(f, t, rows, wanted) if rows.size > 1 else None
        if got is None:
            yield from _per_chunk(f, cat, name, channel_ids, [t.ref(r) for r in rows.tolist()])
        else:
            yield got


def peek(f: IO[bytes], cat: Catalog, name: str, cid: int, limit: int) -> list[bytes]:
    """The first messages of a channel (unchunked ones first, then chunk by chunk).

    Parameters
    ----------
    f : binary file
        The open MCAP file.
    cat : Catalog
        Its catalog.
    name : str
        File name for messages.
    cid : int
        The channel.
    limit : int
        Largest number of messages returned.

    Returns
    -------
    list of bytes
        Message data.
    """
    out = [_read_at(f, off, ln) for _lg, off, ln in cat.loose.get(cid, [])[:limit]]
    if len(out) >= limit:
        return out
    skipped = cat.skipped_chunks
    for buf, sel in batches(f, cat, name, {cid}):
        if cid not in sel:
            continue
        _lg, data0, dlen = sel[cid]
        for a, n in zip(data0.tolist(), dlen.tolist(), strict=True):
            if a >= 0:
                out.append(bytes(buf[a : a + n]))
        if len(out) >= limit:
            break
    cat.skipped_chunks = skipped  # counted again when the messages are decoded
    return out[:limit]
