"""MCAP backend: ROS 2 (CDR) and ROS 1 profiles, foxglove JSON / protobuf, parameters.

:class:`McapContainer` reads the file's structure (:mod:`dockfit.io._mcap_fast`: summary,
chunks, message indexes; a linear scan where the summary is missing or damaged) and hands
the messages of the channels needed, chunk by chunk, to the shared reader
(:mod:`dockfit.io.sources`), which picks the topics and decodes them
(:mod:`dockfit.io.messages`). The ``dockfit.experiment`` metadata record holds the
experiment parameters.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from dockfit.errors import InputError
from dockfit.io import _mcap_fast as fast
from dockfit.io.backend import BackendEntrypoint, file_starts_with
from dockfit.io.messages import ChannelInfo
from dockfit.io.recording import Recording
from dockfit.io.sources import Batch, Container, list_container_sources
from dockfit.params import Params, parse_params_mapping
from dockfit.warn import collect

__all__ = ["METADATA_NAME", "McapBackend", "McapContainer", "list_sources", "open_mcap"]

#: Name of the MCAP metadata record holding the experiment parameters.
METADATA_NAME = "dockfit.experiment"


def _params_from_metadata(cat: fast.Catalog, name: str) -> Params:
    params = Params()
    for mname, data in cat.metadata:
        if mname == METADATA_NAME:
            p, _ = parse_params_mapping(data, f"{name} metadata {METADATA_NAME!r}")
            params = params.merged(p)
    return params


def _open(p: Path) -> IO[bytes]:
    try:
        return p.open("rb")
    except FileNotFoundError:
        raise InputError(f"recording {str(p)!r} does not exist; check the path") from None
    except IsADirectoryError:
        raise InputError(f"{str(p)!r} is a folder; give an MCAP file") from None
    except OSError as exc:
        raise InputError(f"cannot read {str(p)!r}: {exc.strerror or exc}") from None


class McapContainer(Container):
    """An open MCAP file as a :class:`~dockfit.io.sources.Container`.

    Parameters
    ----------
    path : path-like
        The MCAP file.
    name : str, optional
        Name for messages (default: the file name).
    fileobj : binary file, optional
        The file's content already open (a decompressed copy in memory); ``path`` then
        only names it.

    Raises
    ------
    FormatError
        If the file is not MCAP.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        name: str | None = None,
        fileobj: IO[bytes] | None = None,
    ) -> None:
        self.path = Path(path)
        self.name = name or self.path.name
        self._f = fileobj if fileobj is not None else _open(self.path)
        try:
            size = fast._file_size(self._f)
            self.cat = fast.read_catalog(self._f, size, self.name)
            self.channels: dict[int, ChannelInfo] = dict(self.cat.channels)
        except BaseException:
            self._f.close()
            raise
        self.meta: dict[str, Any] = {
            "format": "mcap",
            "profile": self.cat.profile,
            "library": self.cat.library,
            "indexed": self.cat.indexed,
        }

    @property
    def params(self) -> Params:
        """The ``dockfit.experiment`` metadata record's parameters (empty without one)."""
        return _params_from_metadata(self.cat, self.name)

    @property
    def skipped(self) -> int:
        """Corrupt chunks skipped so far."""
        return self.cat.skipped_chunks

    def message_count(self, channel_id: int) -> int:
        """Rows to preallocate for a channel.

        The Statistics count, bounded by what the file could hold (a garbled count must
        not allocate gigabytes; the arrays grow if needed).

        Parameters
        ----------
        channel_id : int
            The channel.

        Returns
        -------
        int
            Expected number of messages.
        """
        return min(self.cat.message_counts.get(channel_id, 0), max(1024, self.cat.size // 8))

    def peek(self, channel_id: int, limit: int) -> list[bytes]:
        """The first messages of a channel.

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
        return fast.peek(self._f, self.cat, self.name, channel_id, limit)

    def batches(self, channel_ids: set[int]) -> Iterator[Batch]:
        """The wanted channels' messages, chunk by chunk.

        Parameters
        ----------
        channel_ids : set of int
            Channels wanted.

        Yields
        ------
        tuple
            ``(buf, {channel: (log_ns, data start, data length)})``.
        """
        yield from fast.batches(self._f, self.cat, self.name, channel_ids)

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    def __enter__(self) -> McapContainer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class McapBackend(BackendEntrypoint):
    """The MCAP backend (the registry's entry point); see :func:`open_mcap`."""

    name = "mcap"
    description = "an MCAP file"

    def guess_can_open(self, path: Path) -> bool:
        """Whether ``path`` looks like an MCAP file (its magic bytes, or the ``.mcap`` suffix).

        Parameters
        ----------
        path : Path
            A file.

        Returns
        -------
        bool
            True for MCAP.
        """
        return path.suffix.lower() == ".mcap" or file_starts_with(path, fast.MAGIC)

    def open_container(self, path: Path) -> Container:
        """Open the MCAP file.

        Parameters
        ----------
        path : Path
            The file.

        Returns
        -------
        Container
            A :class:`McapContainer`.
        """
        return McapContainer(path)


def list_sources(path: str | os.PathLike[str]) -> dict[str, list[str]]:
    """List the pose sources and wrench topics of an MCAP file (for messages and tools).

    Parameters
    ----------
    path : path-like
        The MCAP file.

    Returns
    -------
    dict
        ``{"poses": [labels], "wrench": [topics]}``.
    """
    with collect(), McapContainer(path) as c:
        return list_container_sources(c)


def open_mcap(
    path: str | os.PathLike[str],
    *,
    chaser_topic: str | None = None,
    target_topic: str | None = None,
    wrench_topic: str | None = None,
    fast_path: bool = True,
) -> Recording:
    """Load a testbed recording from an MCAP file.

    Parameters
    ----------
    path : path-like
        The MCAP file.
    chaser_topic, target_topic : str, optional
        Pose source of each body: a topic, ``TOPIC:NAME`` or a body name; found
        from the names when not given.
    wrench_topic : str, optional
        The wrench topic; the only one when not given.
    fast_path : bool, optional
        Decode fixed layouts in bulk (default). ``False`` forces the general
        per-message decoders (for testing).

    Returns
    -------
    Recording
        Header-stamped poses (m) and wrench (N, N·m), the embedded parameters and warnings.

    Raises
    ------
    FormatError
        If the file is not MCAP, or nothing readable is left of it.
    TopicError
        If a needed topic is missing or ambiguous.
    InputError
        If a series is empty or implausible after cleaning.
    """
    return McapBackend().open_recording(
        path,
        chaser_topic=chaser_topic,
        target_topic=target_topic,
        wrench_topic=wrench_topic,
        fast_path=fast_path,
    )
