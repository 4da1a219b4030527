"""MCAP reading without per-message Python work: catalog, chunks and bulk CDR decoding.

The file is read record by record only at the top level (a few hundred records: chunks,
indexes, summary). Each needed chunk is read and decompressed on its own (one chunk in
memory at a time); the message index records that follow it give the offset of every
message of a channel inside the decompressed bytes, and fixed-layout CDR messages are
then decoded with numpy gathers (``np.frombuffer`` + fancy indexing). Channels that are not
requested are never decoded; chunks that hold none of them are never decompressed.

The messages themselves are decoded by :mod:`dockfit.io.messages` (shared with the other
containers); a chunk without message indexes is walked record by record.

Damaged files: without a usable summary the top-level records are scanned linearly;
a truncated file yields its complete chunks; a chunk with a bad CRC or undecodable
compression is skipped. Every such event is reported with :func:`dockfit.warn.warn`.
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


@dataclass
class Catalog:
    """Everything known about a file before any message is decoded."""

    size: int
    profile: str = ""
    library: str = ""
    schemas: dict[int, SchemaInfo] = field(default_factory=dict)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    chunks: list[ChunkRef] = field(default_factory=list)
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
            f, cat, name, quiet=True, chunks=not cat.chunks, metadata=not cat.metadata_indexed
        )
    if _missing_records(cat):
        _channels_from_chunks(f, cat, name)
    for ch in cat.channels.values():
        ch.schema = cat.schemas.get(ch.schema_id)
    return cat


def _incomplete_summary(cat: Catalog) -> bool:
    """Whether records the reader needs may be outside the summary."""
    if not cat.chunks:
        return True  # unchunked messages, or chunks without chunk indexes
    if not cat.metadata_indexed and cat.metadata_count != 0:
        return True
    return _missing_schemas(cat) or not cat.channels


def _missing_schemas(cat: Catalog) -> bool:
    return any(ch.schema_id != 0 and ch.schema_id not in cat.schemas for ch in cat.channels.values())


def _missing_records(cat: Catalog) -> bool:
    """Whether chunks must be looked into for schema / channel records."""
    if not cat.chunks:
        return False
    if _missing_schemas(cat) or not cat.channels:
        return True
    indexed = {ch for c in cat.chunks for ch in (c.index_offsets or {})}
    if indexed - set(cat.channels):
        return True
    # chunks without message indexes may hold channels the summary does not list
    return any(c.walk for c in cat.chunks) and not cat.channels_complete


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
    try:
        pos = 0
        while pos < len(data):
            op = data[pos]
            (rl,) = struct.unpack_from("<Q", data, pos + 1)
            body = _Buf(memoryview(data)[pos + 9 : pos + 9 + rl])
            if pos + 9 + rl > len(data):
                raise ValueError("summary record overruns")
            if op == OP_SCHEMA:
                s = _parse_schema(body)
                cat.schemas[s.id] = s
            elif op == OP_CHANNEL:
                c = _parse_channel(body)
                cat.channels[c.id] = c
            elif op == OP_CHUNK_INDEX:
                t0 = body.u64()
                t1 = body.u64()
                off = body.u64()
                clen = body.u64()
                idx = body.map_u16_u64()
                ilen = body.u64()
                cat.chunks.append(
                    ChunkRef(
                        offset=off,
                        length=clen,
                        index_start=off + clen,
                        index_length=ilen,
                        index_offsets=idx if idx else None,
                        walk=not idx,
                        start_ns=t0,
                        end_ns=t1,
                    )
                )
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
    except (ValueError, struct.error, IndexError):
        cat.schemas.clear()
        cat.channels.clear()
        cat.chunks.clear()
        cat.message_counts.clear()
        warn(f"{name}: the summary section is corrupt; scanned the file instead")
        return False
    if not cat.chunks and not cat.channels and cat.metadata_count is None:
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
    cat.chunks.sort(key=lambda c: c.offset)
    cat.indexed = True
    return True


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


def iter_chunks(f: IO[bytes], cat: Catalog, name: str, channel_ids: set[int]) -> Any:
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

    Yields
    ------
    tuple
        The decompressed chunk (bytes); per wanted channel present, the log times and
        the offsets of its message records (int64 arrays); whether these come from the
        file's message index (else from walking the chunk); the chunk's file offset.
    """
    for c in cat.chunks:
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


def batches(f: IO[bytes], cat: Catalog, name: str, channel_ids: set[int]) -> Any:
    """Yield every wanted channel's messages, chunk by chunk, then the unchunked ones.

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
    for buf, sel, indexed, offset in iter_chunks(f, cat, name, channel_ids):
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
    for cid in sorted(channel_ids):
        loose = cat.loose.get(cid)
        if loose:
            datas = [_read_at(f, off, ln) for _lg, off, ln in loose]
            blob = b"".join(datas)
            lens = np.array([len(d) for d in datas], dtype=np.int64)
            starts = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
            logs = np.array([lg for lg, _o, _l in loose], dtype=np.int64)
            yield blob, {cid: (logs, starts, lens)}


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
