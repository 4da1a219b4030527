"""The backend registry: which backend opens a given path, and :func:`open_recording`.

:data:`BACKENDS` lists one instance of each backend (:class:`~dockfit.io.backend.BackendEntrypoint`
subclasses: :class:`~dockfit.io.csv_.CsvBackend`, :class:`~dockfit.io.rosbag2.Rosbag2Backend`,
:class:`~dockfit.io.rosbag1.Rosbag1Backend`, :class:`~dockfit.io.mcap_.McapBackend`) in the
order they are asked: the first whose ``guess_can_open(path)`` says yes opens the path (as
xarray guesses an engine). A file that none recognises goes to the last one, so that its
error says what it expected. This module is imported by :func:`dockfit.io.open_recording`
when a run is opened, so ``import dockfit.io`` stays light.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from dockfit.errors import InputError
from dockfit.io.backend import BackendEntrypoint
from dockfit.io.csv_ import CsvBackend
from dockfit.io.mcap_ import McapBackend
from dockfit.io.recording import Recording
from dockfit.io.rosbag1 import Rosbag1Backend
from dockfit.io.rosbag2 import Rosbag2Backend

__all__ = ["BACKENDS", "backend_for", "open_recording"]

#: The backends, in the order they are asked (a rosbag2 bag's ``.mcap`` file before MCAP).
BACKENDS: tuple[BackendEntrypoint, ...] = (
    CsvBackend(),
    Rosbag2Backend(),
    Rosbag1Backend(),
    McapBackend(),
)


def backend_for(path: Path) -> BackendEntrypoint | None:
    """The first backend that can open ``path``.

    Parameters
    ----------
    path : Path
        A file or folder.

    Returns
    -------
    BackendEntrypoint or None
        None when no backend recognises it.
    """
    for b in BACKENDS:
        if b.guess_can_open(path):
            return b
    return None


def open_recording(path: str | os.PathLike[str], **options: Any) -> Recording:
    """Open a run with the backend that recognises it (see :func:`dockfit.io.open_recording`).

    Parameters
    ----------
    path : path-like
        A file, or a rosbag2 bag folder.
    **options
        Reader options (:data:`~dockfit.io.backend.OPEN_OPTIONS`); each backend takes those
        it declares.

    Returns
    -------
    Recording
        The run.

    Raises
    ------
    dockfit.errors.InputError
        When the path does not exist, is a folder that is not a bag, or cannot be read.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"run file {path!r} does not exist; check the path")
    b = backend_for(p)
    if b is None:
        if p.is_dir():
            raise InputError(
                f"{path!r} is a folder but not a rosbag2 bag (no metadata.yaml, .db3 or .mcap "
                "file in it); give a bag folder, an MCAP, .db3 or .bag file, or a run "
                "manifest TOML"
            )
        b = BACKENDS[-1]  # the most general: its error says what it expected
    return b.open_recording(p, **options)
