"""MCAP reading without per-message Python work: catalog, chunks and bulk CDR decoding.

The file is read record by record only at the top level (a few hundred records: chunks,
indexes, summary). Each needed chunk is read and decompressed on its own (one chunk in
memory at a time); the message index records that follow it give the offset of every
message of a channel inside the decompressed bytes, and fixed-layout CDR messages are
then decoded with numpy gathers (``np.frombuffer`` + fancy indexing). Channels that are not
requested are never decoded; chunks that hold none of them are never decompressed.

Anything the fast path cannot do (variable layouts, protobuf, JSON, a chunk without
message indexes) goes through the general decoders, message by message.

Damaged files: without a usable summary the top-level records are scanned linearly;
a truncated file yields its complete chunks; a chunk with a bad CRC or undecodable
compression is skipped. Every such event appends a warning.
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import FormatError
from dockfit.io import _cdr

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

#: Stamps beyond this (ns) do not fit int64 arithmetic: such messages are undecodable.
_MAX_STAMP_NS = 9_000_000_000_000_000_000

#: Distinct fixed layouts per channel decoded in bulk; further ones go the general way.
MAX_LAYOUTS = 8

#: Message record prefix: opcode(1) length(8) channel(2) sequence(4) log(8) publish(8).
MSG_PREFIX = 31

POSE_KINDS = {
    _cdr.POSE_STAMPED: "pose",
    _cdr.TRANSFORM_STAMPED: "transform",
    _cdr.TF_MESSAGE: "tf",
    "foxglove.PoseInFrame": "pose",
    "foxglove.FrameTransform": "transform",
    "foxglove.FrameTransforms": "tf",
}
WRENCH_KINDS = {_cdr.WRENCH_STAMPED: "wrench"}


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
class SchemaInfo:
    """A schema record (id, name, encoding, data)."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class ChannelInfo:
    """A channel record and its schema."""

    id: int
    topic: str
    message_encoding: str
    schema_id: int
    metadata: dict[str, str] = field(default_factory=dict)
    schema: SchemaInfo | None = None

    @property
    def type_name(self) -> str:
        """Message type, normalised (``pkg/msg/Type`` for ROS 2)."""
        if self.schema is None:
            return ""
        if self.schema.encoding in ("ros2msg", "ros2idl"):
            return _cdr.normalize_type(self.schema.name)
        return self.schema.name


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
    warnings: list[str] = field(default_factory=list)
    skipped_chunks: int = 0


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
        The catalog; ``warnings`` says what was damaged.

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
    elif not cat.chunks:
        # a valid but unchunked file: the messages sit in the data section
        cat.schemas.clear()
        cat.channels.clear()
        cat.metadata.clear()
        _linear_scan(f, cat, name, quiet=True)
    for ch in cat.channels.values():
        ch.schema = cat.schemas.get(ch.schema_id)
    return cat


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
        cat.warnings.append(f"{name}: the summary offset is invalid; scanned the file instead")
        return False
    end = (
        summary_offset_start if summary_start <= summary_offset_start <= footer_pos else footer_pos
    )
    data = _read_at(f, summary_start, end - summary_start)
    meta_idx: list[tuple[int, int]] = []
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
                body.u16()
                body.u32()
                body.u32()
                body.u32()
                body.u32()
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
        cat.warnings.append(f"{name}: the summary section is corrupt; scanned the file instead")
        return False
    if not cat.chunks and not cat.channels:
        return False
    for moff, mlen in meta_idx:
        rec = _read_at(f, moff, mlen)
        if len(rec) == mlen and mlen >= 9 and rec[0] == OP_METADATA:
            try:
                cat.metadata.append(_parse_metadata(_Buf(memoryview(rec)[9:])))
            except (ValueError, struct.error):
                cat.warnings.append(f"{name}: a metadata record is corrupt and was ignored")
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
    unknown = {ch for c in cat.chunks for ch in (c.index_offsets or {})} - set(cat.channels)
    if unknown:
        # channels only inside chunks: look for their records in the chunks
        _channels_from_chunks(f, cat, name)
    cat.indexed = True
    return True


def _linear_scan(f: IO[bytes], cat: Catalog, name: str, *, quiet: bool = False) -> None:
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
                    cat.metadata.append(_parse_metadata(b))
                else:
                    cat.profile = b.string()
                    cat.library = b.string()
            except (ValueError, struct.error):
                cat.warnings.append(f"{name}: a corrupt record at byte {pos} was ignored")
            last_chunk = None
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
    if truncated_at is not None:
        if cat.chunks:
            cat.chunks[-1].walk = True  # its message indexes may be cut
        cat.warnings.append(
            f"{name}: the file is truncated or damaged at byte {truncated_at} of {size}; "
            f"used the {len(cat.chunks)} chunk(s) before it"
        )
    elif not clean_end:
        cat.warnings.append(f"{name}: the file has no footer; scanned it linearly")
    elif not quiet:
        cat.warnings.append(f"{name}: the file has no summary; scanned it linearly")
    _channels_from_chunks(f, cat, name)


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
                cat.warnings.append(f"{name}: a corrupt record inside a chunk was ignored")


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


def _rows(arr: NDArray[np.uint8], offs: NDArray[np.int64], width: int) -> NDArray[np.uint8]:
    """Copy ``width`` bytes at each offset into an ``(n, width)`` array (row gather).

    Indexing a sliding-window view copies whole rows (one memcpy each), several times
    faster than gathering single bytes with an ``(n, width)`` index array.
    """
    if arr.shape[0] < width:
        return np.zeros((0, width), dtype=np.uint8)
    win = np.lib.stride_tricks.sliding_window_view(arr, width)
    return win[offs]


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
            cat.warnings.append(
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


# ---------------------------------------------------------------------------
# per-body accumulation


class BodyArrays:
    """Growable arrays of one body's samples: stamps, log times and value groups.

    Parameters
    ----------
    n_values : int
        Values per message (7 for a pose: x y z qx qy qz qw; 6 for a wrench).
    capacity : int
        Initial number of rows.

    Notes
    -----
    Values are stored straight into their final arrays (groups): for a pose the
    position ``(n, 3)`` and the quaternion reordered to ``(w, x, y, z)``; for a wrench
    force and torque. No second copy is made when the series is assembled.
    """

    def __init__(self, n_values: int, capacity: int) -> None:
        cap = max(int(capacity), 16)
        self.n = 0
        self.t_ns = np.empty(cap, dtype=np.int64)
        self.log_ns = np.empty(cap, dtype=np.int64)
        self.cols: list[list[int]] = (
            [[0, 1, 2], [6, 3, 4, 5]] if n_values == 7 else [[0, 1, 2], [3, 4, 5]]
        )
        self.groups = [np.empty((cap, len(c)), dtype=np.float64) for c in self.cols]
        self.frame_id = ""

    def _reserve(self, extra: int) -> None:
        need = self.n + extra
        cap = self.t_ns.shape[0]
        if need <= cap:
            return
        new = max(need, int(cap * 1.5) + 16)
        self.t_ns = np.resize(self.t_ns, new)
        self.log_ns = np.resize(self.log_ns, new)
        grown = []
        for g in self.groups:
            v = np.empty((new, g.shape[1]), dtype=np.float64)
            v[: self.n] = g[: self.n]
            grown.append(v)
        self.groups = grown

    def add(self, t: NDArray[np.int64], log: NDArray[np.int64], vals: NDArray[np.float64]) -> None:
        """Append rows.

        Parameters
        ----------
        t, log : ndarray of int64
            Header stamps and log times, ns.
        vals : ndarray, shape (k, n_values)
            Values in message order.
        """
        k = int(t.shape[0])
        self._reserve(k)
        self.t_ns[self.n : self.n + k] = t
        self.log_ns[self.n : self.n + k] = log
        for g, c in zip(self.groups, self.cols, strict=True):
            g[self.n : self.n + k] = vals[:, c]
        self.n += k

    def trimmed(self) -> tuple[NDArray[np.int64], NDArray[np.int64], list[NDArray[np.float64]]]:
        """Return the filled part of the arrays.

        Returns
        -------
        tuple
            ``t_ns, log_ns, [group arrays]`` (the arrays themselves when full, else copies).
        """
        if self.n == self.t_ns.shape[0]:
            return self.t_ns, self.log_ns, self.groups
        n = self.n
        return self.t_ns[:n].copy(), self.log_ns[:n].copy(), [g[:n].copy() for g in self.groups]


# ---------------------------------------------------------------------------
# general (per-message) decoders


def _stamp_ns(sec: Any, nsec: Any) -> int:
    return int(sec) * 1_000_000_000 + int(nsec)


def _generic_decoder(ch: ChannelInfo) -> Callable[[bytes], Any]:
    from mcap.records import Schema

    sch = ch.schema
    if sch is None:
        raise FormatError(f"channel {ch.topic!r} has no schema; cannot decode it")
    rec = Schema(id=sch.id, name=sch.name, encoding=sch.encoding, data=sch.data)
    enc = ch.message_encoding
    if enc == "json":
        return json.loads
    import contextlib
    import io

    dec = None
    # the decoder libraries may print parse errors; keep stdout (--json -) and stderr clean
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            if enc == "cdr":
                from mcap_ros2.decoder import DecoderFactory as Ros2Factory

                dec = Ros2Factory().decoder_for(enc, rec)
            elif enc == "protobuf":
                from mcap_protobuf.decoder import DecoderFactory as PbFactory

                dec = PbFactory().decoder_for(enc, rec)
    except Exception as exc:  # a garbled schema: any parser error
        raise FormatError(
            f"topic {ch.topic!r}: its schema {sch.name!r} cannot be parsed "
            f"({type(exc).__name__}); the recording is damaged"
        ) from None
    if dec is None:
        raise FormatError(
            f"topic {ch.topic!r}: message encoding {enc!r} with schema encoding "
            f"{sch.encoding!r} is not supported"
        )
    return dec


def _g(obj: Any, name: str, default: Any = 0.0) -> Any:
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _json_int(value: Any) -> int:
    """An integer field of a JSON message (an integral number; anything else is garbled)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError("not a number")
    if isinstance(value, float) and not value.is_integer():
        raise ValueError("not an integer")
    return int(value)


def _json_vec(obj: Any, names: str) -> list[float]:
    """A vector of a JSON message whose every component must be a number."""
    if not isinstance(obj, dict):
        raise ValueError("missing vector")
    out = []
    for n in names:
        v = obj.get(n)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ValueError(f"component {n!r} is not a number")
        out.append(float(v))
    return out


def _time_of(obj: Any) -> int:
    if isinstance(obj, dict):
        # JSON: a message without a numeric stamp cannot be placed in time (undecodable)
        return _stamp_ns(
            _json_int(obj.get("sec")), _json_int(obj.get("nsec", obj.get("nanosec", 0)))
        )
    if obj is None:
        return 0
    if hasattr(obj, "seconds"):  # google.protobuf.Timestamp
        return _stamp_ns(obj.seconds, obj.nanos)
    return _stamp_ns(_g(obj, "sec", 0), _g(obj, "nanosec", _g(obj, "nsec", 0)))


def _vec(obj: Any, names: str) -> list[float]:
    return [float(_g(obj, n, 0.0)) for n in names]


def _quat(obj: Any) -> list[float]:
    if obj is None:
        return [0.0, 0.0, 0.0, 1.0]
    if isinstance(obj, dict):
        return [float(obj.get(k, 1.0 if k == "w" else 0.0)) for k in "xyzw"]
    return _vec(obj, "xyzw")


def generic_bodies(kind: str, msg: Any) -> list[tuple[str, str, int, list[float]]]:
    """Extract ``(child_frame_id, frame_id, stamp_ns, values)`` from a decoded message.

    Parameters
    ----------
    kind : str
        ``"pose"``, ``"transform"``, ``"tf"`` or ``"wrench"``.
    msg : object
        A decoded ROS 2 object, protobuf message or JSON dict.

    Returns
    -------
    list of tuple
        One entry per body; values are x y z qx qy qz qw (pose) or fx fy fz tx ty tz.
    """
    if kind == "tf":
        items = _g(msg, "transforms", []) or []
        out: list[tuple[str, str, int, list[float]]] = []
        for tr in items:
            out.extend(generic_bodies("transform", tr))
        return out
    strict = isinstance(msg, dict)  # JSON: every needed field must be there, as numbers
    vec = _json_vec if strict else _vec
    header = _g(msg, "header", None)
    if header is not None and not isinstance(header, float):
        stamp = _g(header, "stamp", None)
        if strict and not isinstance(stamp, dict):
            raise ValueError("no header.stamp")
        t = _time_of(stamp)
        frame = str(_g(header, "frame_id", ""))
    else:
        stamp = _g(msg, "timestamp", None)
        if strict and not isinstance(stamp, dict):
            raise ValueError("no timestamp")
        t = _time_of(stamp)
        frame = str(_g(msg, "frame_id", _g(msg, "parent_frame_id", "")))
    if kind == "wrench":
        w = _g(msg, "wrench", None)
        return [
            ("", frame, t, vec(_g(w, "force", None), "xyz") + _vec(_g(w, "torque", None), "xyz"))
        ]
    if kind == "pose":
        pose = _g(msg, "pose", None)
        return [
            (
                "",
                frame,
                t,
                vec(_g(pose, "position", None), "xyz") + _quat(_g(pose, "orientation", None)),
            )
        ]
    # transform: ROS TransformStamped or foxglove FrameTransform
    child = str(_g(msg, "child_frame_id", ""))
    tr = _g(msg, "transform", None)
    if tr is not None and not isinstance(tr, float):
        return [
            (
                child,
                frame,
                t,
                vec(_g(tr, "translation", None), "xyz") + _quat(_g(tr, "rotation", None)),
            )
        ]
    return [
        (
            child,
            frame,
            t,
            vec(_g(msg, "translation", None), "xyz") + _quat(_g(msg, "rotation", None)),
        )
    ]


# ---------------------------------------------------------------------------
# channel decoding


class ChannelDecoder:
    """Decode one channel's messages, chunk by chunk, into per-body arrays.

    Parameters
    ----------
    ch : ChannelInfo
        The channel.
    kind : str
        ``"pose"``, ``"transform"``, ``"tf"`` or ``"wrench"``.
    children : set of str or None
        For child-bearing kinds, the ``child_frame_id`` values wanted (``None``: all).
    capacity : int
        Expected number of messages.
    fast : bool
        Use the bulk path where possible (``False`` forces the general decoder).
    """

    def __init__(
        self,
        ch: ChannelInfo,
        kind: str,
        children: set[str] | None,
        capacity: int,
        fast: bool = True,
    ) -> None:
        self.ch = ch
        self.kind = kind
        self.children = children
        self.capacity = capacity
        self.fast = fast and ch.message_encoding == "cdr" and ch.type_name in _cdr.ROS2_MSGDEFS
        self.n_values = 6 if kind == "wrench" else 7
        self.bodies: dict[str, BodyArrays] = {}
        #: fixed layouts seen on this channel: (layout, structure byte offsets, their bytes)
        self.layouts: list[tuple[_cdr.CdrLayout, NDArray[np.int64], NDArray[np.uint8]]] = []
        self._generic: Callable[[bytes], Any] | None = None
        #: why the general decoder is unavailable (garbled schema), if it is
        self.generic_error: str | None = None
        self.n_fast = 0
        self.n_generic = 0
        self.n_bad = 0

    def _body(self, child: str) -> BodyArrays:
        b = self.bodies.get(child)
        if b is None:
            b = BodyArrays(self.n_values, self.capacity)
            self.bodies[child] = b
        return b

    def _wanted(self, child: str) -> bool:
        return self.children is None or child in self.children

    def add_chunk(
        self,
        buf: bytes,
        log_ns: NDArray[np.int64],
        offs: NDArray[np.int64],
        *,
        strict: bool = False,
    ) -> bool:
        """Decode this channel's messages of one decompressed chunk.

        Parameters
        ----------
        buf : bytes
            Decompressed chunk records.
        log_ns, offs : ndarray of int64
            Log times and record offsets of the channel's messages (message index).
        strict : bool, optional
            If any offset does not start one of this channel's messages, add nothing and
            return False (the caller then walks the chunk); otherwise skip such entries.

        Returns
        -------
        bool
            False only when ``strict`` rejected the offsets.
        """
        arr = np.frombuffer(buf, dtype=np.uint8)
        ok = (offs >= 0) & (offs + MSG_PREFIX <= arr.shape[0])
        if not ok.all():
            if strict:
                return False
            self.n_bad += int((~ok).sum())
            offs, log_ns = offs[ok], log_ns[ok]
        if offs.size == 0:
            return True
        prefix = _rows(arr, offs, 11)
        rl = prefix[:, 1:9].copy().view("<u8").reshape(-1).astype(np.int64)
        cid = prefix[:, 9:11].copy().view("<u2").reshape(-1)
        good = (prefix[:, 0] == OP_MESSAGE) & (cid == self.ch.id)
        good &= (rl >= 22) & (offs + 9 + rl <= arr.shape[0])
        if not good.all():
            if strict:
                return False
            self.n_bad += int((~good).sum())
            offs, log_ns, rl = offs[good], log_ns[good], rl[good]
            if offs.size == 0:
                return True
        dlen = rl - 22
        data0 = offs + MSG_PREFIX
        self._decode(buf, arr, log_ns, data0, dlen)
        return True

    def _decode(
        self,
        buf: bytes,
        arr: NDArray[np.uint8],
        log_ns: NDArray[np.int64],
        data0: NDArray[np.int64],
        dlen: NDArray[np.int64],
    ) -> None:
        """Decode messages (fast per layout group, general for the rest), in message order."""
        n = int(data0.shape[0])
        parts: dict[
            str, list[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]]
        ] = {}
        frames: dict[str, str] = {}
        left = np.ones(n, dtype=bool)
        if self.fast:
            self._fast_groups(arr, data0, dlen, left, parts, frames)
            self.n_fast += n - int(left.sum())
        if left.any():
            rest = np.flatnonzero(left)
            self._generic_rows(buf, rest, data0[rest], dlen[rest], parts, frames)
            self.n_generic += int(rest.size)
        for child, plist in parts.items():
            if len(plist) == 1:
                idx, t, vals = plist[0]
            else:
                idx = np.concatenate([p[0] for p in plist])
                order = np.argsort(idx, kind="stable")
                idx = idx[order]
                t = np.concatenate([p[1] for p in plist])[order]
                vals = np.concatenate([p[2] for p in plist])[order]
            body = self._body(child)
            body.frame_id = frames[child]
            body.add(t, log_ns[idx], vals)

    def _fast_groups(
        self,
        arr: NDArray[np.uint8],
        data0: NDArray[np.int64],
        dlen: NDArray[np.int64],
        left: NDArray[np.bool_],
        parts: dict[str, list[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]]],
        frames: dict[str, str],
    ) -> None:
        """Bulk-decode every group of messages sharing a known (or new) fixed layout."""
        li = 0
        while left.any():
            if li == len(self.layouts):
                if len(self.layouts) >= MAX_LAYOUTS:
                    return
                j = int(np.flatnonzero(left)[0])
                first = bytes(arr[data0[j] : data0[j] + dlen[j]])
                try:
                    lay = _cdr.walk_layout(self.ch.type_name, first)
                except _cdr.LayoutError:
                    return
                sidx = lay.structure_index()
                self.layouts.append((lay, sidx, np.frombuffer(first, dtype=np.uint8)[sidx].copy()))
            lay, sidx, tmpl = self.layouts[li]
            li += 1
            cand = np.flatnonzero(left & (dlen == lay.size))
            if cand.size == 0:
                continue
            rows = _rows(arr, data0[cand], lay.size)
            match = (rows[:, sidx] == tmpl[None, :]).all(axis=1)
            if not match.any():
                continue
            sel = cand[match]
            if not match.all():
                rows = rows[match]
            left[sel] = False
            m = int(sel.size)
            e = "<" if lay.little_endian else ">"
            for k, (so, vo) in enumerate(zip(lay.stamps, lay.values, strict=True)):
                child = lay.child_frame_ids[k]
                if not self._wanted(child):
                    continue
                word = rows[:, so : so + 8].copy().view(e + "u8").reshape(m)
                if lay.little_endian:
                    sec = (word & np.uint64(0xFFFFFFFF)).astype(np.uint32).view(np.int32)
                    nsec = (word >> np.uint64(32)).astype(np.int64)
                else:
                    sec = (word >> np.uint64(32)).astype(np.uint32).view(np.int32)
                    nsec = (word & np.uint64(0xFFFFFFFF)).astype(np.int64)
                t = sec.astype(np.int64) * 1_000_000_000 + nsec
                raw = rows[:, vo : vo + 8 * lay.n_values].copy().view(e + "f8")
                vals = raw.astype(np.float64, copy=False).reshape(m, lay.n_values)
                parts.setdefault(child, []).append((sel, t, vals))
                frames.setdefault(child, lay.frame_ids[k])

    def _generic_rows(
        self,
        buf: bytes,
        msg_idx: NDArray[np.int64],
        data0: NDArray[np.int64],
        dlen: NDArray[np.int64],
        parts: dict[str, list[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]]],
        frames: dict[str, str],
    ) -> None:
        """Decode messages one by one with the general decoder (per-message Python)."""
        if self._generic is None:
            if self.generic_error is not None:
                self.n_bad += int(msg_idx.size)
                return
            try:
                self._generic = _generic_decoder(self.ch)
            except FormatError as exc:
                self.generic_error = str(exc)
                self.n_bad += int(msg_idx.size)
                return
        dec = self._generic
        rows: dict[str, tuple[list[int], list[int], list[list[float]], str]] = {}
        mv = memoryview(buf)
        for i, a, ln in zip(msg_idx.tolist(), data0.tolist(), dlen.tolist(), strict=True):
            try:
                msg = dec(bytes(mv[a : a + ln]))
                items = generic_bodies(self.kind, msg)
            except Exception:  # any decoder failure on one message: count it, go on
                self.n_bad += 1
                continue
            for child, frame, t, vals in items:
                if not self._wanted(child) or len(vals) != self.n_values:
                    continue
                if not -_MAX_STAMP_NS < t < _MAX_STAMP_NS:
                    self.n_bad += 1
                    continue
                r = rows.setdefault(child, ([], [], [], frame))
                r[0].append(i)
                r[1].append(t)
                r[2].append(vals)
        for child, (ii, ts, vs, frame) in rows.items():
            parts.setdefault(child, []).append(
                (
                    np.array(ii, dtype=np.int64),
                    np.array(ts, dtype=np.int64),
                    np.array(vs, dtype=np.float64).reshape(-1, self.n_values),
                )
            )
            frames.setdefault(child, frame)

    def add_loose(self, msgs: list[tuple[int, bytes]]) -> None:
        """Decode messages that were stored outside chunks (unchunked files).

        Parameters
        ----------
        msgs : list of (int, bytes)
            ``(log_ns, data)`` pairs.
        """
        if not msgs:
            return
        blob = b"".join(d for _, d in msgs)
        lens = np.array([len(d) for _, d in msgs], dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
        logs = np.array([lg for lg, _ in msgs], dtype=np.int64)
        arr = np.frombuffer(blob, dtype=np.uint8)
        self._decode(blob, arr, logs, starts, lens)


def decode_channels(
    f: IO[bytes], cat: Catalog, name: str, decoders: dict[int, ChannelDecoder]
) -> None:
    """Run every chunk holding a requested channel through its decoder.

    Parameters
    ----------
    f : binary file
        The open MCAP file.
    cat : Catalog
        Its catalog.
    name : str
        File name for messages.
    decoders : dict
        Channel id to :class:`ChannelDecoder`.
    """
    wanted = set(decoders)
    for buf, sel, indexed, offset in iter_chunks(f, cat, name, wanted):
        redo = [
            cid
            for cid, (log_ns, offs) in sel.items()
            if not decoders[cid].add_chunk(buf, log_ns, offs, strict=indexed)
        ]
        if redo:
            # the file's message index does not match the chunk: walk the records instead
            cat.warnings.append(
                f"{name}: the message index of the chunk at byte {offset} is inconsistent; "
                "read that chunk record by record instead"
            )
            walked = _index_by_walking(buf, set(redo))
            for cid in redo:
                if cid in walked:
                    decoders[cid].add_chunk(buf, walked[cid][0], walked[cid][1])
    for cid, dec in decoders.items():
        loose = cat.loose.get(cid)
        if loose:
            dec.add_loose([(lg, _read_at(f, off, ln)) for lg, off, ln in loose])


def peek_children(
    f: IO[bytes],
    cat: Catalog,
    name: str,
    ch: ChannelInfo,
    kind: str,
    limit: int = 256,
    chunks: int = 4,
) -> list[str]:
    """List the ``child_frame_id`` values in the first messages of a channel.

    Parameters
    ----------
    f : binary file
        The open MCAP file.
    cat : Catalog
        Its catalog.
    name : str
        File name for messages.
    ch : ChannelInfo
        A transform-like channel.
    kind : str
        ``"transform"`` or ``"tf"``.
    limit : int, optional
        Messages to look at per chunk.
    chunks : int, optional
        Chunks to look into until two child frames are seen.

    Returns
    -------
    list of str
        Child frames, in order of first appearance.
    """
    seen: dict[str, None] = {}
    try:
        dec = _generic_decoder(ch)
    except FormatError:
        return []

    def visit(data: bytes) -> None:
        try:
            for child, _fr, _t, _v in generic_bodies(kind, dec(data)):
                seen.setdefault(child, None)
        except Exception:  # undecodable message: ignore while peeking
            return

    for _lg, off, ln in cat.loose.get(ch.id, [])[:limit]:
        visit(_read_at(f, off, ln))
    if len(seen) < 2:
        # the first messages of up to `chunks` chunks (bodies may appear a bit later)
        n_chunks = 0
        for buf, sel, _indexed, _off in iter_chunks(f, cat, name, {ch.id}):
            arr = np.frombuffer(buf, dtype=np.uint8)
            _lg, offs = sel[ch.id]
            for o in offs[:limit].tolist():
                if o < 0 or o + MSG_PREFIX > len(buf) or buf[o] != OP_MESSAGE:
                    continue
                rl = int(_gather_u64(arr, np.array([o + 1], dtype=np.int64))[0])
                if rl < 22 or o + 9 + rl > len(buf):
                    continue
                visit(bytes(buf[o + MSG_PREFIX : o + 9 + rl]))
            n_chunks += 1
            if len(seen) >= 2 or n_chunks >= chunks:
                break
    return list(seen)
