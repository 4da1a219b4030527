"""ROS 1 backend: ``.bag`` files (format 2.0), written by ``rosbag record`` or ``rosbags``.

The file is read record by record only at the top level (bag header, chunks, their
index records, the connection and chunk-info records of the index section). Each chunk
is decompressed (``none``, ``bz2``, ``lz4``) on its own; the index-data records after it
give the offset of every message of a connection inside the decompressed bytes, and the
message records' header and data lengths are then read with numpy gathers, so the
fixed-layout messages are decoded in bulk (:mod:`dockfit.io.messages`) without Python
work per message. Connections carry their message definitions (``message_definition``),
used by the general decoder (``rosbags``) when a layout is not fixed.

Damaged files: a bag without its index section (a recorder that was killed: ``rosbag
reindex`` would be needed) or with a garbled one is scanned linearly; a truncated file
yields its complete chunks; a chunk that does not decompress is skipped; every such
event is reported with :func:`dockfit.warn.warn`.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import FormatError, InputError
from dockfit.io.backend import BackendEntrypoint, file_starts_with
from dockfit.io.messages import ChannelInfo, SchemaInfo
from dockfit.io.recording import Recording
from dockfit.io.sources import Batch, Container
from dockfit.warn import warn

__all__ = ["MAGIC", "Bag1Container", "Rosbag1Backend", "open_rosbag1"]

MAGIC = b"#ROSBAG V2.0\n"

OP_MSG_DATA = 0x02
OP_BAG_HEADER = 0x03
OP_INDEX_DATA = 0x04
OP_CHUNK = 0x05
OP_CHUNK_INFO = 0x06
OP_CONNECTION = 0x07

#: Largest record header dockfit accepts (bytes); longer ones are garbled.
MAX_HEADER = 1 << 20


def parse_header(raw: bytes) -> dict[str, bytes]:
    """Split a record header into its ``name=value`` fields.

    Parameters
    ----------
    raw : bytes
        The header bytes (after its length).

    Returns
    -------
    dict
        Field name -> raw value.

    Raises
    ------
    ValueError
        If a field runs past the header or has no ``=``.
    """
    out: dict[str, bytes] = {}
    p = 0
    n = len(raw)
    while p + 4 <= n:
        (ln,) = struct.unpack_from("<I", raw, p)
        p += 4
        if p + ln > n:
            raise ValueError("header field overruns the header")
        item = raw[p : p + ln]
        p += ln
        k, sep, v = item.partition(b"=")
        if not sep:
            raise ValueError("header field without '='")
        out[k.decode("latin-1")] = v
    if p != n:
        raise ValueError("trailing bytes in a record header")
    return out


def _u32(v: bytes | None) -> int:
    if v is None or len(v) != 4:
        raise ValueError("not a uint32 field")
    return int(struct.unpack("<I", v)[0])


def _u64(v: bytes | None) -> int:
    if v is None or len(v) != 8:
        raise ValueError("not a uint64 field")
    return int(struct.unpack("<Q", v)[0])


def _time(v: bytes | None) -> int:
    if v is None or len(v) != 8:
        raise ValueError("not a time field")
    sec, nsec = struct.unpack("<II", v)
    return int(sec) * 1_000_000_000 + int(nsec)


@dataclass
class _Chunk:
    """A chunk record and the index-data records after it."""

    pos: int
    #: end of the chunk record (where its index-data records start)
    data_end: int = 0
    #: where the next chunk (or the index section) starts
    limit: int = 0


@dataclass
class _Layout:
    """The structure of a bag found before decoding messages."""

    chunks: list[_Chunk] = field(default_factory=list)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)


class Bag1Container(Container):
    """A ROS 1 bag as a :class:`~dockfit.io.sources.Container`.

    Parameters
    ----------
    path : Path
        The ``.bag`` file.

    Raises
    ------
    FormatError
        If it is not a ROS 1 bag (format 2.0).
    InputError
        If it cannot be read.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.name = path.name
        try:
            self._f: IO[bytes] = path.open("rb")
        except OSError as exc:
            raise InputError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
        self.size = os.fstat(self._f.fileno()).st_size
        self._skipped = 0
        try:
            head = self._read(0, len(MAGIC))
            if self.size == 0:
                raise FormatError(f"{self.name!r} is empty; give a ROS 1 bag")
            if head != MAGIC:
                if head.startswith(b"#ROSBAG V"):
                    raise FormatError(
                        f"{self.name}: ROS bag format {head[9:].strip().decode('latin-1')!r} "
                        "is not supported; convert it with rosbag (format 2.0)"
                    )
                raise FormatError(
                    f"{self.name!r} is not a ROS 1 bag (no '#ROSBAG V2.0' line); give a "
                    ".bag, an MCAP file or a rosbag2 bag"
                )
            self.lay = self._structure()
        except BaseException:
            self._f.close()
            raise
        self.channels = self.lay.channels
        self.meta = {"format": "rosbag1", "chunks": len(self.lay.chunks)}

    # -- raw reading -------------------------------------------------------------------

    def _read(self, offset: int, n: int) -> bytes:
        if offset < 0 or offset >= self.size or n <= 0:
            return b""
        self._f.seek(offset)
        return self._f.read(min(n, self.size - offset))

    def _record(
        self, pos: int, *, with_data: bool = True
    ) -> tuple[dict[str, bytes], int, int, int] | None:
        """Parse the record at ``pos``: (header, data offset, data length, next position)."""
        hl = self._read(pos, 4)
        if len(hl) < 4:
            return None
        (hlen,) = struct.unpack("<I", hl)
        if hlen > MAX_HEADER or pos + 8 + hlen > self.size:
            return None
        raw = self._read(pos + 4, hlen + 4)
        if len(raw) < hlen + 4:
            return None
        try:
            hdr = parse_header(raw[:hlen])
        except ValueError:
            return None
        (dlen,) = struct.unpack_from("<I", raw, hlen)
        d0 = pos + 8 + hlen
        if d0 + dlen > self.size:
            return None
        return hdr, d0, dlen, d0 + dlen

    # -- structure ---------------------------------------------------------------------

    def _structure(self) -> _Layout:
        rec = self._record(len(MAGIC))
        index_pos = 0
        if rec is not None and rec[0].get("op") == bytes([OP_BAG_HEADER]):
            try:
                index_pos = _u64(rec[0].get("index_pos"))
            except ValueError:
                index_pos = 0
        lay = None
        if 0 < index_pos < self.size:
            lay = self._from_index(index_pos)
        if lay is None:
            why = (
                "has no index (the recorder did not close it)"
                if index_pos == 0
                else "has a damaged index"
            )
            lay = self._scan(start=rec[3] if rec is not None else len(MAGIC))
            warn(f"{self.name}: the bag {why}; scanned it linearly")
        return lay

    def _connection(self, lay: _Layout, hdr: dict[str, bytes], d0: int, dlen: int) -> None:
        try:
            cid = _u32(hdr.get("conn"))
            fields = parse_header(self._read(d0, dlen))
        except ValueError:
            warn(f"{self.name}: a corrupt connection record at byte {d0} was ignored")
            return
        if cid in lay.channels:
            return
        topic = (fields.get("topic") or hdr.get("topic") or b"").decode("utf-8", "replace")
        typ = (fields.get("type") or b"").decode("utf-8", "replace")
        msgdef = fields.get("message_definition") or b""
        ch = ChannelInfo(cid, topic, "ros1", cid)
        ch.schema = SchemaInfo(cid, typ, "ros1msg", msgdef)
        lay.channels[cid] = ch

    def _from_index(self, index_pos: int) -> _Layout | None:
        lay = _Layout()
        pos = index_pos
        infos: list[int] = []
        while pos < self.size:
            rec = self._record(pos)
            if rec is None:
                return None
            hdr, d0, dlen, nxt = rec
            op = hdr.get("op")
            if op == bytes([OP_CONNECTION]):
                self._connection(lay, hdr, d0, dlen)
            elif op == bytes([OP_CHUNK_INFO]):
                try:
                    cpos = _u64(hdr.get("chunk_pos"))
                    data = self._read(d0, dlen)
                    pairs = np.frombuffer(data[: len(data) // 8 * 8], dtype="<u4").reshape(-1, 2)
                    for c, n in pairs.tolist():
                        lay.counts[int(c)] = lay.counts.get(int(c), 0) + int(n)
                except ValueError:
                    return None
                infos.append(cpos)
            pos = nxt
        if not lay.channels:
            return None
        starts = sorted(set(infos))
        for k, cpos in enumerate(starts):
            if not 0 < cpos < index_pos:
                return None
            lay.chunks.append(_Chunk(cpos, 0, starts[k + 1] if k + 1 < len(starts) else index_pos))
        return lay

    def _scan(self, start: int) -> _Layout:
        lay = _Layout()
        pos = start
        truncated = False
        while pos < self.size:
            rec = self._record(pos)
            if rec is None:
                truncated = True
                break
            hdr, d0, dlen, nxt = rec
            op = hdr.get("op")
            if op == bytes([OP_CHUNK]):
                if lay.chunks:
                    lay.chunks[-1].limit = pos
                lay.chunks.append(_Chunk(pos, nxt, self.size))
            elif op == bytes([OP_CONNECTION]):
                self._connection(lay, hdr, d0, dlen)
            elif op == bytes([OP_CHUNK_INFO]) and lay.chunks:
                lay.chunks[-1].limit = min(lay.chunks[-1].limit, pos)
            pos = nxt
        if truncated:
            warn(
                f"{self.name}: the file is truncated or damaged at byte {pos} of {self.size}; "
                f"used the {len(lay.chunks)} chunk(s) before it"
            )
        # connections are also stored inside the chunks (before their first message)
        known = set(lay.channels)
        for c in lay.chunks:
            got = self._chunk(c, quiet=True)
            if got is None:
                continue
            buf, _idx = got
            for hdr, d0, dlen in _walk(buf):
                if hdr.get("op") == bytes([OP_CONNECTION]):
                    try:
                        cid = _u32(hdr.get("conn"))
                        fields = parse_header(buf[d0 : d0 + dlen])
                    except ValueError:
                        continue
                    if cid in known:
                        continue
                    known.add(cid)
                    ch = ChannelInfo(
                        cid, (fields.get("topic") or b"").decode("utf-8", "replace"), "ros1", cid
                    )
                    ch.schema = SchemaInfo(
                        cid,
                        (fields.get("type") or b"").decode("utf-8", "replace"),
                        "ros1msg",
                        fields.get("message_definition") or b"",
                    )
                    lay.channels[cid] = ch
        return lay

    # -- chunks ------------------------------------------------------------------------

    def _chunk(
        self, c: _Chunk, *, quiet: bool = False
    ) -> tuple[bytes, dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] | None] | None:
        """Decompress a chunk; return its bytes and its index (log ns, offsets) per connection."""
        rec = self._record(c.pos)
        try:
            if rec is None or rec[0].get("op") != bytes([OP_CHUNK]):
                raise ValueError("no chunk record at the indexed position")
            hdr, d0, dlen, nxt = rec
            comp = (hdr.get("compression") or b"").decode("latin-1")
            usize = _u32(hdr.get("size"))
            if usize > max(1 << 28, 2000 * dlen):
                raise ValueError(f"implausible uncompressed size {usize}")
            data = self._read(d0, dlen)
            if comp == "none":
                buf = data
            elif comp == "bz2":
                import bz2

                buf = bz2.decompress(data)
            elif comp == "lz4":
                import lz4.frame

                buf = bytes(lz4.frame.decompress(data))
            else:
                raise ValueError(f"unsupported chunk compression {comp!r}")
            if len(buf) != usize:
                raise ValueError("decompressed size differs from the chunk header")
        except Exception as exc:  # bz2 / lz4 raise their own error types on garbage
            if not quiet:
                self._skipped += 1
                warn(
                    f"{self.name}: skipped a corrupt chunk at byte {c.pos} ({exc}); its messages are lost"
                )
            return None
        c.data_end = nxt
        return buf, self._index_after(c)

    def _index_after(
        self, c: _Chunk
    ) -> dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] | None:
        region = self._read(c.data_end, max(0, c.limit - c.data_end))
        out: dict[int, tuple[list[NDArray[np.int64]], list[NDArray[np.int64]]]] = {}
        p = 0
        while p + 8 <= len(region):
            (hlen,) = struct.unpack_from("<I", region, p)
            if hlen > MAX_HEADER or p + 8 + hlen > len(region):
                break
            try:
                hdr = parse_header(region[p + 4 : p + 4 + hlen])
            except ValueError:
                return None
            (dlen,) = struct.unpack_from("<I", region, p + 4 + hlen)
            d0 = p + 8 + hlen
            if d0 + dlen > len(region):
                return None
            if hdr.get("op") != bytes([OP_INDEX_DATA]):
                break
            try:
                cid = _u32(hdr.get("conn"))
                count = _u32(hdr.get("count"))
            except ValueError:
                return None
            if dlen != 12 * count:
                return None
            e = np.frombuffer(region, dtype=np.uint8, count=dlen, offset=d0).reshape(count, 12)
            sec = e[:, 0:4].copy().view("<u4").reshape(-1).astype(np.int64)
            nsec = e[:, 4:8].copy().view("<u4").reshape(-1).astype(np.int64)
            off = e[:, 8:12].copy().view("<u4").reshape(-1).astype(np.int64)
            lg, of = out.setdefault(cid, ([], []))
            lg.append(sec * 1_000_000_000 + nsec)
            of.append(off)
            p = d0 + dlen
        if not out:
            return None
        return {k: (np.concatenate(v[0]), np.concatenate(v[1])) for k, v in out.items()}

    # -- Container ---------------------------------------------------------------------

    @property
    def skipped(self) -> int:
        """Corrupt chunks skipped so far."""
        return self._skipped

    def message_count(self, channel_id: int) -> int:
        """Messages of a connection, from the chunk-info records.

        Parameters
        ----------
        channel_id : int
            The connection.

        Returns
        -------
        int
            Expected messages (0 when unknown).
        """
        return min(self.lay.counts.get(channel_id, 0), max(1024, self.size // 8))

    def batches(self, channel_ids: set[int]) -> Iterator[Batch]:
        """The wanted connections' messages, chunk by chunk.

        Parameters
        ----------
        channel_ids : set of int
            Connections wanted.

        Yields
        ------
        tuple
            ``(buf, {connection: (log_ns, data start, data length)})``.
        """
        for c in self.lay.chunks:
            got = self._chunk(c)
            if got is None:
                continue
            buf, index = got
            sel = None
            if index is not None:
                sel = _spans(buf, {k: v for k, v in index.items() if k in channel_ids})
            if sel is None:
                sel = _walked_spans(buf, channel_ids)
            if sel:
                yield buf, sel

    def close(self) -> None:
        """Close the file."""
        self._f.close()


def _walk(buf: bytes) -> Iterator[tuple[dict[str, bytes], int, int]]:
    """Every record of a decompressed chunk (per-record Python: the fallback)."""
    p = 0
    n = len(buf)
    while p + 8 <= n:
        (hlen,) = struct.unpack_from("<I", buf, p)
        if hlen > MAX_HEADER or p + 8 + hlen > n:
            return
        try:
            hdr = parse_header(buf[p + 4 : p + 4 + hlen])
        except ValueError:
            return
        (dlen,) = struct.unpack_from("<I", buf, p + 4 + hlen)
        d0 = p + 8 + hlen
        if d0 + dlen > n:
            return
        yield hdr, d0, dlen
        p = d0 + dlen


def _walked_spans(
    buf: bytes, channel_ids: set[int]
) -> dict[int, tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]]:
    per: dict[int, tuple[list[int], list[int], list[int]]] = {}
    for hdr, d0, dlen in _walk(buf):
        if hdr.get("op") != bytes([OP_MSG_DATA]):
            continue
        try:
            cid = _u32(hdr.get("conn"))
            t = _time(hdr.get("time"))
        except ValueError:
            continue
        if cid in channel_ids:
            lg, st, ln = per.setdefault(cid, ([], [], []))
            lg.append(t)
            st.append(d0)
            ln.append(dlen)
    return {
        k: (np.array(a, np.int64), np.array(b, np.int64), np.array(c, np.int64))
        for k, (a, b, c) in per.items()
    }


def _gather_u32(arr: NDArray[np.uint8], offs: NDArray[np.int64]) -> NDArray[np.int64]:
    win = np.lib.stride_tricks.sliding_window_view(arr, 4)
    return win[offs].copy().view("<u4").reshape(-1).astype(np.int64)


def _spans(
    buf: bytes, index: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]]
) -> dict[int, tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]] | None:
    """Message data positions from the index (numpy gathers); None if they do not fit."""
    arr = np.frombuffer(buf, dtype=np.uint8)
    n = arr.shape[0]
    out = {}
    for cid, (log_ns, offs) in index.items():
        if offs.size == 0:
            continue
        if n < 8 or (offs < 0).any() or (offs + 8 > n).any():
            return None
        hlen = _gather_u32(arr, offs)
        dpos = offs + 4 + hlen
        if (dpos + 4 > n).any():
            return None
        dlen = _gather_u32(arr, dpos)
        data0 = dpos + 4
        if (data0 + dlen > n).any():
            return None
        out[cid] = (log_ns, data0, dlen)
    return out


def open_rosbag1(
    path: str | Path,
    *,
    chaser_topic: str | None = None,
    target_topic: str | None = None,
    wrench_topic: str | None = None,
    fast_path: bool = True,
) -> Recording:
    """Load a testbed run from a ROS 1 bag.

    Parameters
    ----------
    path : str or Path
        The ``.bag`` file.
    chaser_topic, target_topic, wrench_topic : str, optional
        Topic flags (``TOPIC:NAME`` for a body of a multi-body topic).
    fast_path : bool, optional
        Decode fixed layouts in bulk (default); ``False`` forces the general decoders.

    Returns
    -------
    Recording
        Poses (m), wrench (N, N·m) and warnings (a ROS 1 bag holds no parameters: give
        ``--params``).

    Raises
    ------
    InputError
        For a file that is not a bag, a damaged one with nothing readable, or missing
        topics.
    """
    return Rosbag1Backend().open_recording(
        Path(path),
        chaser_topic=chaser_topic,
        target_topic=target_topic,
        wrench_topic=wrench_topic,
        fast_path=fast_path,
    )


class Rosbag1Backend(BackendEntrypoint):
    """The ROS 1 bag backend (the registry's entry point); see :func:`open_rosbag1`."""

    name = "rosbag1"
    description = "a ROS 1 .bag file"

    def guess_can_open(self, path: Path) -> bool:
        """Whether ``path`` is a ROS 1 bag (the ``.bag`` suffix, or its magic line).

        Parameters
        ----------
        path : Path
            A file.

        Returns
        -------
        bool
            True for a ROS 1 bag.
        """
        if path.is_dir():
            return False
        return path.suffix.lower() == ".bag" or file_starts_with(path, MAGIC)

    def open_container(self, path: Path) -> Container:
        """Open the bag's structure.

        Parameters
        ----------
        path : Path
            The ``.bag`` file.

        Returns
        -------
        Container
            A :class:`Bag1Container`.
        """
        return Bag1Container(path)
