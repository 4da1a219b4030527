"""rosbag2 backend: the bag ``ros2 bag record`` leaves, in any of its forms.

A bag is a folder with ``metadata.yaml`` and one or more storage files: ``.db3``
(sqlite3 storage, Humble's default) or ``.mcap`` (Jazzy's). dockfit opens it given as

- the folder, or its ``metadata.yaml``: every file ``metadata.yaml`` lists, in its
  order, as one run (a split bag); a folder without ``metadata.yaml`` is read file by
  file in name order, with a warning;
- any one of its files: that file alone; when the bag has several, with a warning that
  names the folder.

Compression: rosbag2's *file* mode (``.db3.zstd`` / ``.mcap.zstd``, decompressed in
memory), *message* mode (each message a zstd frame, decompressed in bulk) and the MCAP
storage's own chunk compression. ``metadata.yaml``'s ``custom_data`` entries named
``dockfit.<key>`` are experiment parameters (rosbag2's ``custom_data`` storage option,
since Iron); unknown ``dockfit.*`` keys are an error.

The ``.db3`` storage is read with the standard library's :mod:`sqlite3`, read-only: the
rows of each needed topic come out in large batches and are joined into one buffer, so
the fixed-layout messages are decoded with numpy (:mod:`dockfit.io.messages`) without
Python work per message.
"""

from __future__ import annotations

import contextlib
import io
import operator
import re
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import FormatError, InputError, ParameterError
from dockfit.io.backend import BackendEntrypoint, file_starts_with
from dockfit.io.messages import ChannelInfo, SchemaInfo
from dockfit.io.recording import Recording
from dockfit.io.sources import Batch, Container
from dockfit.params import Params, parse_params_mapping
from dockfit.warn import warn

__all__ = [
    "BagInfo",
    "Db3Container",
    "MultiContainer",
    "Rosbag2Backend",
    "open_rosbag2",
    "read_metadata",
]

_SQLITE_MAGIC = b"SQLite format 3\x00"
#: Rows fetched per query batch.
ROWS_PER_BATCH = 200_000
#: Read the ``messages`` table from the file's pages (False: always through SQL).
BULK_PAGES = True
_G0, _G1, _G2 = operator.itemgetter(0), operator.itemgetter(1), operator.itemgetter(2)
#: Prefix of the ``custom_data`` keys that hold experiment parameters.
CUSTOM_PREFIX = "dockfit."


def _storage_files(folder: Path) -> list[Path]:
    """The storage files of a bag folder without ``metadata.yaml`` (a recorder that was
    killed): files named as ``ros2 bag record`` names them, ``<folder>_<N>.db3|mcap``,
    in the order of N."""
    pat = re.compile(re.escape(folder.name) + r"_(\d+)\.(db3|mcap)(\.zstd)?$", re.IGNORECASE)
    try:
        found = [(pat.match(p.name), p) for p in folder.iterdir() if p.is_file()]
    except OSError:
        return []
    return [p for _n, p in sorted((int(m.group(1)), p) for m, p in found if m is not None)]


def _listed_in(meta: Path, file: Path) -> bool:
    try:
        return file.name in meta.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False


@dataclass
class BagInfo:
    """What ``metadata.yaml`` says about a bag (the fields dockfit uses).

    Attributes
    ----------
    folder : Path
        The bag folder.
    files : list of Path
        Storage files, in order.
    storage : str
        ``sqlite3`` or ``mcap`` (from the metadata, else from the file names).
    compression_mode : str
        ``""``, ``"file"`` or ``"message"``.
    compression_format : str
        ``""`` or ``"zstd"``.
    custom_data : dict
        ``custom_data`` entries.
    has_metadata : bool
        Whether the folder has a ``metadata.yaml``.
    """

    folder: Path
    files: list[Path] = field(default_factory=list)
    storage: str = ""
    compression_mode: str = ""
    compression_format: str = ""
    custom_data: dict[str, str] = field(default_factory=dict)
    has_metadata: bool = False


def read_metadata(meta: Path) -> BagInfo:
    """Read a bag's ``metadata.yaml``.

    Parameters
    ----------
    meta : Path
        The ``metadata.yaml`` file.

    Returns
    -------
    BagInfo
        Files (resolved against the folder), storage, compression, ``custom_data``.

    Raises
    ------
    FormatError
        If it is not a rosbag2 metadata file.
    InputError
        If it names files that are missing.
    """
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    try:
        text = meta.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {str(meta)!r}: {exc}") from None
    try:
        doc = YAML(typ="safe").load(text)
    except (YAMLError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise FormatError(
            f"{str(meta)!r} is not valid YAML ({first}); is it a bag's metadata?"
        ) from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise FormatError(
            f"{str(meta)!r} is not a rosbag2 metadata file (no rosbag2_bagfile_information); "
            "give the bag folder written by ros2 bag record"
        )
    folder = meta.parent
    paths = info.get("relative_file_paths")
    if not isinstance(paths, list) or not paths or not all(isinstance(x, str) for x in paths):
        raise FormatError(f"{str(meta)!r} lists no storage files (relative_file_paths)")
    files = [folder / x for x in paths]
    missing = [x for x, f in zip(paths, files, strict=True) if not f.is_file()]
    if missing:
        raise InputError(
            f"{str(meta)!r} names {len(missing)} storage file(s) that are missing "
            f"({', '.join(missing[:3])}); copy the whole bag folder"
        )
    custom = info.get("custom_data") or {}
    if not isinstance(custom, dict):
        custom = {}
    return BagInfo(
        folder=folder,
        files=files,
        storage=str(info.get("storage_identifier") or ""),
        compression_mode=str(info.get("compression_mode") or "").lower(),
        compression_format=str(info.get("compression_format") or "").lower(),
        custom_data={str(k): str(v) for k, v in custom.items()},
        has_metadata=True,
    )


def params_from_custom_data(custom: dict[str, str], where: str) -> Params:
    """Experiment parameters from ``custom_data`` entries named ``dockfit.<key>``.

    Parameters
    ----------
    custom : dict
        The ``custom_data`` mapping (other keys are ignored).
    where : str
        Source name for messages.

    Returns
    -------
    Params
        The parameters.

    Raises
    ------
    ParameterError
        On an unknown ``dockfit.*`` key or a bad value.
    """
    ours = {k[len(CUSTOM_PREFIX) :]: v for k, v in custom.items() if k.startswith(CUSTOM_PREFIX)}
    if not ours:
        return Params()
    p, _ = parse_params_mapping(ours, f"{where} custom_data")
    return p


def _zstd_decompress(data: bytes, what: str) -> bytes:
    import zstandard

    try:
        with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data)) as r:
            return bytes(r.read())
    except zstandard.ZstdError as exc:
        raise FormatError(
            f"{what}: the zstd compression is damaged ({exc}); re-copy the bag"
        ) from None


# ---------------------------------------------------------------------------
# sqlite3 storage


class Db3Container(Container):
    """One ``.db3`` storage file (sqlite3), opened read-only.

    Parameters
    ----------
    path : Path
        The file (``.db3``; ``.db3.zstd`` is decompressed in memory).
    name : str, optional
        Name for messages.

    Raises
    ------
    FormatError
        If it is not a rosbag2 sqlite3 file, or is damaged.
    InputError
        If it cannot be read or is locked by a writer.
    """

    def __init__(self, path: Path, name: str | None = None) -> None:
        self.path = path
        self.name = name or path.name
        self.meta = {"format": "rosbag2", "storage": "sqlite3"}
        #: the file's bytes (memory map, or the decompressed copy) for the page reader
        self._raw: Any = None
        self._map: Any = None
        self._skipped = 0
        self._con = self._connect(path)
        try:
            self.channels = self._topics()
        except BaseException:
            self._con.close()
            raise

    def _fail(self, exc: Exception) -> InputError:
        msg = " ".join((str(exc) or type(exc).__name__).split())
        msg = msg if len(msg) <= 160 else msg[:157] + "..."
        if "locked" in msg or "busy" in msg:
            return InputError(
                f"{self.name}: the database is locked ({msg}); a recorder may still be "
                "writing it: wait for ros2 bag record to finish, or copy the file"
            )
        return FormatError(
            f"{self.name}: not a readable rosbag2 sqlite3 file ({msg}); it may be truncated "
            "or damaged: re-copy the bag"
        )

    def _connect(self, path: Path) -> sqlite3.Connection:
        try:
            if path.name.lower().endswith(".zstd"):
                data = _zstd_decompress(path.read_bytes(), self.name)
                con = sqlite3.connect(":memory:")
                con.deserialize(data)
                self._raw = data
            else:
                uri = "file:" + str(path.resolve()).replace("?", "%3f").replace("#", "%23")
                con = sqlite3.connect(uri + "?mode=ro", uri=True, timeout=0.0)
            con.text_factory = _text
            con.execute("SELECT count(*) FROM sqlite_master").fetchone()
        except sqlite3.Error as exc:
            raise self._fail(exc) from None
        except OSError as exc:
            raise InputError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
        return con

    def _query(self, sql: str, args: tuple[Any, ...] = ()) -> list[Any]:
        try:
            return self._con.execute(sql, args).fetchall()
        except sqlite3.Error as exc:
            raise self._fail(exc) from None

    def _topics(self) -> dict[int, ChannelInfo]:
        tables = {r[0] for r in self._query("SELECT name FROM sqlite_master WHERE type='table'")}
        if "topics" not in tables or "messages" not in tables:
            raise FormatError(
                f"{self.name}: an sqlite3 file without the rosbag2 tables (topics, messages); "
                "give a bag written by ros2 bag record"
            )
        defs: dict[str, tuple[str, str]] = {}
        if "message_definitions" in tables:
            for typ, enc, text in self._query(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
            ):
                if isinstance(typ, str) and isinstance(text, str):
                    defs[typ] = (str(enc or ""), text)
        out: dict[int, ChannelInfo] = {}
        for tid, name, typ, fmt in self._query(
            "SELECT id, name, type, serialization_format FROM topics"
        ):
            if not isinstance(tid, int) or not isinstance(name, str) or not isinstance(typ, str):
                continue
            enc, text = defs.get(typ, ("", ""))
            if enc not in ("ros2msg", "ros2idl"):
                enc, text = "", ""
            ch = ChannelInfo(tid, name, str(fmt or "cdr"), tid)
            ch.schema = SchemaInfo(tid, typ, enc, text.encode("utf-8"))
            out[tid] = ch
        return out

    def message_count(self, channel_id: int) -> int:
        """Rows of a topic: unknown without a table scan (the arrays grow as needed).

        Parameters
        ----------
        channel_id : int
            The topic id.

        Returns
        -------
        int
            0.
        """
        return 0

    def batches(self, channel_ids: set[int]) -> Iterator[Batch]:
        """The wanted topics' rows, topic by topic, in large batches.

        Parameters
        ----------
        channel_ids : set of int
            Topic ids wanted.

        Yields
        ------
        tuple
            ``(buf, {topic id: (timestamps, data start, data length)})``.
        """
        ids = sorted(c for c in channel_ids if c in self.channels)
        if not ids:
            return
        got = self._pages(set(ids)) if BULK_PAGES else None
        if got is not None:
            yield got
            return
        cur = self._con.cursor()
        marks = ",".join("?" * len(ids))
        try:
            cur.execute(
                f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({marks}) "
                "ORDER BY id",
                tuple(ids),
            )
            while True:
                rows = cur.fetchmany(ROWS_PER_BATCH)
                if not rows:
                    break
                yield _rows_batch(rows)
        except sqlite3.Error as exc:
            self._skipped += 1
            warn(
                f"{self.name}: reading the messages stopped early ({exc}); the rest are lost "
                "(a truncated or damaged sqlite3 file)"
            )
        finally:
            cur.close()

    @property
    def skipped(self) -> int:
        """Reads that stopped early on a damaged file."""
        return self._skipped

    def _pages(self, ids: set[int]) -> Batch | None:
        """The rows read from the file's pages (:mod:`dockfit.io._sqlite_pages`), or None."""
        from dockfit.io._sqlite_pages import read_messages

        try:
            row = self._con.execute(
                "SELECT sql, rootpage FROM sqlite_master WHERE type = 'table' AND name = 'messages'"
            ).fetchone()
            (n_rows,) = self._con.execute("SELECT count(*) FROM messages").fetchone()
        except sqlite3.Error:
            return None
        if row is None or not isinstance(row[0], str) or not isinstance(row[1], int):
            return None
        raw = self._raw
        if raw is None:
            for side in ("-wal", "-journal"):
                extra = self.path.with_name(self.path.name + side)
                if extra.exists() and extra.stat().st_size > 0:
                    return None  # changes not in the main file yet: let SQLite read them
            try:
                import mmap

                with self.path.open("rb") as fh:
                    self._map = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            except (OSError, ValueError):
                return None
            raw = self._map
        return read_messages(raw, row[0], row[1], int(n_rows), ids)

    def close(self) -> None:
        """Close the database (and its memory map)."""
        self._con.close()
        if self._map is not None:
            with contextlib.suppress(BufferError):  # arrays still view it: they keep it
                self._map.close()
            self._map = None


def _text(raw: bytes) -> str:
    """Text columns of a damaged file may not be UTF-8: decode what can be."""
    return raw.decode("utf-8", errors="replace")


def _rows_batch(rows: list[Any]) -> Batch:
    """Join sqlite rows ``(topic_id, timestamp, data)`` into one buffer, split by topic.

    Transposing, measuring and joining the rows are C loops (``map`` with
    ``itemgetter``, ``bytes.join``): there is no Python bytecode run per message.
    """
    n = len(rows)
    tids = map(_G0, rows)
    stamps = map(_G1, rows)
    try:
        tid = np.fromiter(tids, dtype=np.int64, count=n)
        ts = np.fromiter(stamps, dtype=np.int64, count=n)
    except (TypeError, ValueError, OverflowError):
        tid = np.array([x if isinstance(x, int) else -1 for x in map(_G0, rows)], dtype=np.int64)
        ts = np.array(
            [x if isinstance(x, int) and abs(x) < 2**63 else 0 for x in map(_G1, rows)],
            dtype=np.int64,
        )
    blobs = list(map(_G2, rows))
    try:
        buf = b"".join(blobs)
    except TypeError:  # a row whose data is not a blob
        blobs = [b if isinstance(b, bytes) else b"" for b in blobs]
        buf = b"".join(blobs)
    lens = np.fromiter(map(len, blobs), dtype=np.int64, count=n)
    starts = np.zeros(lens.shape[0], dtype=np.int64)
    np.cumsum(lens[:-1], out=starts[1:])
    out = {}
    for cid in np.unique(tid).tolist():
        m = tid == cid
        out[int(cid)] = (ts[m], starts[m], lens[m])
    return buf, out


# ---------------------------------------------------------------------------
# containers of a bag


def _mcap_container(path: Path, name: str) -> Container:
    from dockfit.io.mcap_ import McapContainer

    if path.name.lower().endswith(".zstd"):
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise InputError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
        return McapContainer(path, name, fileobj=io.BytesIO(_zstd_decompress(raw, name)))
    return McapContainer(path, name)


def _file_container(path: Path) -> Container:
    low = path.name.lower()
    if low.endswith((".mcap", ".mcap.zstd")):
        c = _mcap_container(path, path.name)
    else:
        c = Db3Container(path)
    return c


class MessageDecompressor(Container):
    """A container whose messages are each a zstd frame (rosbag2 *message* compression).

    Parameters
    ----------
    inner : Container
        The storage container.
    """

    def __init__(self, inner: Container) -> None:
        self.inner = inner
        self.name = inner.name
        self.channels = inner.channels
        self.meta = dict(inner.meta, compression_mode="message")
        self.n_bad = 0

    @property
    def params(self) -> Params:
        """The inner container's parameters."""
        return self.inner.params

    @property
    def skipped(self) -> int:
        """The inner container's skipped parts."""
        return self.inner.skipped

    def message_count(self, channel_id: int) -> int:
        """The inner container's count.

        Parameters
        ----------
        channel_id : int
            The channel.

        Returns
        -------
        int
            Expected messages.
        """
        return self.inner.message_count(channel_id)

    def batches(self, channel_ids: set[int]) -> Iterator[Batch]:
        """The inner batches with every message decompressed (in bulk, by zstandard).

        Parameters
        ----------
        channel_ids : set of int
            Channels wanted.

        Yields
        ------
        tuple
            ``(buf, {channel: (log_ns, data start, data length)})``.
        """
        for buf, sel in self.inner.batches(channel_ids):
            for cid, (log_ns, data0, dlen) in sel.items():
                yield _decompress_spans(cid, buf, log_ns, data0, dlen, self.name)

    def close(self) -> None:
        """Close the inner container."""
        self.inner.close()


def _decompress_spans(
    cid: int,
    buf: bytes,
    log_ns: NDArray[np.int64],
    data0: NDArray[np.int64],
    dlen: NDArray[np.int64],
    name: str,
) -> Batch:
    import zstandard

    mv = memoryview(buf)
    frames: list[bytes | bytearray | memoryview[int]] = [
        bytes(mv[a : a + n]) if a >= 0 else b""
        for a, n in zip(data0.tolist(), dlen.tolist(), strict=True)
    ]
    dctx = zstandard.ZstdDecompressor()
    try:
        coll = dctx.multi_decompress_to_buffer(frames)
        outs = [coll[i].tobytes() for i in range(len(coll))]
    except (zstandard.ZstdError, ValueError, TypeError):
        outs = []
        bad = 0
        for fr in frames:
            try:
                # a streaming decoder also takes frames without their content size
                outs.append(dctx.decompressobj().decompress(fr))
            except zstandard.ZstdError:
                outs.append(b"")
                bad += 1
        if bad:
            warn(f"{name}: {bad} message(s) whose zstd compression is damaged were skipped")
    lens = np.fromiter(map(len, outs), dtype=np.int64, count=len(outs))
    starts = np.zeros(lens.shape[0], dtype=np.int64)
    np.cumsum(lens[:-1], out=starts[1:])
    starts[lens == 0] = -1
    return b"".join(outs), {cid: (log_ns, starts, lens)}


class MultiContainer(Container):
    """Several storage files of one bag (a split bag) as one container.

    Channels of the same topic and type in different files are one channel; messages
    come file by file, in the order given.

    Parameters
    ----------
    parts : list of Container
        The files' containers, in order.
    name : str
        Name for messages (the bag folder).
    params : Params
        Parameters of the bag (``custom_data``), over those stored in the files.
    """

    def __init__(self, parts: list[Container], name: str, params: Params) -> None:
        self.parts = parts
        self.name = name
        self._params = params
        self.channels = {}
        self._map: list[dict[int, int]] = []
        keys: dict[tuple[str, str, str], int] = {}
        for part in parts:
            m: dict[int, int] = {}
            for cid, ch in sorted(part.channels.items()):
                key = (ch.topic, ch.type_name, ch.message_encoding)
                gid = keys.get(key)
                if gid is None:
                    gid = len(keys) + 1
                    keys[key] = gid
                    g = ChannelInfo(gid, ch.topic, ch.message_encoding, gid, dict(ch.metadata))
                    g.schema = ch.schema
                    self.channels[gid] = g
                elif ch.schema is not None and ch.schema.data:
                    g = self.channels[gid]
                    if g.schema is None or not g.schema.data:
                        g.schema = ch.schema
                m[cid] = gid
            self._map.append(m)
        meta0 = parts[0].meta if parts else {}
        self.meta = dict(meta0, files=len(parts))

    @property
    def params(self) -> Params:
        """Parameters stored in the files, overridden by the bag's ``custom_data``."""
        p = Params()
        for part in self.parts:
            p = p.merged(part.params)
        return p.merged(self._params)

    @property
    def skipped(self) -> int:
        """Damaged parts skipped in all files."""
        return sum(p.skipped for p in self.parts)

    def _local(self, k: int, gids: set[int]) -> dict[int, int]:
        return {cid: gid for cid, gid in self._map[k].items() if gid in gids}

    def message_count(self, channel_id: int) -> int:
        """Messages of a channel over all files.

        Parameters
        ----------
        channel_id : int
            The channel.

        Returns
        -------
        int
            Expected messages.
        """
        return sum(
            p.message_count(cid)
            for k, p in enumerate(self.parts)
            for cid in self._local(k, {channel_id})
        )

    def peek(self, channel_id: int, limit: int) -> list[bytes]:
        """The first messages of a channel, file by file.

        Parameters
        ----------
        channel_id : int
            The channel.
        limit : int
            Largest number of messages.

        Returns
        -------
        list of bytes
            Message data.
        """
        out: list[bytes] = []
        for k, p in enumerate(self.parts):
            for cid in self._local(k, {channel_id}):
                out.extend(p.peek(cid, limit - len(out)))
            if len(out) >= limit:
                break
        return out

    def batches(self, channel_ids: set[int]) -> Iterator[Batch]:
        """Every file's batches, with channel ids mapped to the bag's.

        Parameters
        ----------
        channel_ids : set of int
            Channels wanted.

        Yields
        ------
        tuple
            ``(buf, {channel: (log_ns, data start, data length)})``.
        """
        for k, p in enumerate(self.parts):
            local = self._local(k, channel_ids)
            if not local:
                continue
            for buf, sel in p.batches(set(local)):
                yield buf, {local[cid]: v for cid, v in sel.items() if cid in local}

    def close(self) -> None:
        """Close every file."""
        for p in self.parts:
            p.close()


def _bag_of(path: Path) -> tuple[BagInfo, list[Path]]:
    """The bag a path belongs to, and the files to read."""
    if path.is_dir():
        meta = path / "metadata.yaml"
        if meta.is_file():
            info = read_metadata(meta)
            return info, info.files
        files = _storage_files(path)
        warn(
            f"{path.name}: the bag folder has no metadata.yaml; read its {len(files)} storage "
            "file(s) in name order"
        )
        return BagInfo(folder=path, files=files), files
    if path.name.lower() in ("metadata.yaml", "metadata.yml"):
        info = read_metadata(path)
        return info, info.files
    meta = path.parent / "metadata.yaml"
    if meta.is_file():
        try:
            info = read_metadata(meta)
        except (InputError, ParameterError):
            info = BagInfo(folder=path.parent)
        if info.files and path.name in [f.name for f in info.files]:
            if len(info.files) > 1:
                warn(
                    f"{path.name} is one of the {len(info.files)} files of the split bag "
                    f"{str(info.folder)!r}; analysed this file alone: give the folder to "
                    "analyse the whole run"
                )
            return info, [path]
    return BagInfo(folder=path.parent), [path]


def _open_bag(path: Path) -> Container:
    info, files = _bag_of(path)
    name = path.name if not path.is_dir() else path.name or str(path)
    params = params_from_custom_data(info.custom_data, name)
    parts: list[Container] = []
    try:
        for f in files:
            c = _file_container(f)
            if info.compression_mode == "message":
                c = MessageDecompressor(c)
            parts.append(c)
    except BaseException:
        for c in parts:
            c.close()
        raise
    if not parts:
        raise FormatError(f"{name}: the bag holds no storage files")
    multi = MultiContainer(parts, name, params)
    multi.meta.update(
        {
            "format": "rosbag2",
            "storage": info.storage
            or ("mcap" if files[0].name.lower().endswith((".mcap", ".mcap.zstd")) else "sqlite3"),
            "compression_mode": info.compression_mode,
            "compression_format": info.compression_format,
            "bag": str(info.folder),
        }
    )
    return multi


def open_rosbag2(
    path: str | Path,
    *,
    chaser_topic: str | None = None,
    target_topic: str | None = None,
    wrench_topic: str | None = None,
    fast_path: bool = True,
) -> Recording:
    """Load a testbed run from a rosbag2 bag (folder, ``metadata.yaml`` or one file).

    Parameters
    ----------
    path : str or Path
        The bag folder, its ``metadata.yaml``, or one storage file.
    chaser_topic, target_topic, wrench_topic : str, optional
        Topic flags (``TOPIC:NAME`` for a body of a multi-body topic).
    fast_path : bool, optional
        Decode fixed layouts in bulk (default); ``False`` forces the general decoders.

    Returns
    -------
    Recording
        Poses (m), wrench (N, N·m), parameters from ``custom_data`` and warnings.

    Raises
    ------
    InputError
        For a folder that is not a bag, missing files, damaged or locked storage,
        or missing topics.
    """
    return Rosbag2Backend().open_recording(
        Path(path),
        chaser_topic=chaser_topic,
        target_topic=target_topic,
        wrench_topic=wrench_topic,
        fast_path=fast_path,
    )


class Rosbag2Backend(BackendEntrypoint):
    """The rosbag2 backend (the registry's entry point); see :func:`open_rosbag2`."""

    name = "rosbag2"
    description = "a rosbag2 bag (folder, metadata.yaml, .db3)"

    def guess_can_open(self, path: Path) -> bool:
        """Whether ``path`` is a rosbag2 bag: its folder, ``metadata.yaml`` or a storage file.

        A ``.mcap`` file counts only when a ``metadata.yaml`` beside it lists it (else the
        MCAP backend reads it).

        Parameters
        ----------
        path : Path
            A file or folder.

        Returns
        -------
        bool
            True for a bag.
        """
        if path.is_dir():
            return (path / "metadata.yaml").is_file() or bool(_storage_files(path))
        name = path.name.lower()
        if name in ("metadata.yaml", "metadata.yml"):
            return True
        if name.endswith((".db3", ".db3.zstd", ".mcap.zstd")):
            return True
        if name.endswith(".mcap"):
            meta = path.parent / "metadata.yaml"
            return meta.is_file() and _listed_in(meta, path)
        return file_starts_with(path, _SQLITE_MAGIC)

    def open_container(self, path: Path) -> Container:
        """Open the bag: every storage file it names (or the one file given), as one.

        Parameters
        ----------
        path : Path
            The bag folder, its ``metadata.yaml``, or one storage file.

        Returns
        -------
        Container
            The bag's files joined (:class:`MultiContainer`).
        """
        return _open_bag(path)
