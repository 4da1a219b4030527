"""The backend registry: which container module opens a given path.

Each backend module (:mod:`dockfit.io.csv_`, :mod:`dockfit.io.rosbag2`,
:mod:`dockfit.io.rosbag1`, :mod:`dockfit.io.mcap_`) offers ``guess_can_open(path) -> bool``
(as xarray's backends do) and ``open_path(path, **topics) -> Recording``. The registry asks
them in order and opens the path with the first that says yes. Backend modules are
imported only when asked, so ``import dockfit.io`` stays light.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["BACKENDS", "Backend", "backend_for"]


@dataclass(frozen=True)
class Backend:
    """One container format.

    Attributes
    ----------
    name : str
        Short name (``"mcap"``).
    module : str
        Module holding ``guess_can_open`` and ``open_path``.
    what : str
        What it reads, for messages.
    """

    name: str
    module: str
    what: str

    def load(self) -> Any:
        """Import the backend module.

        Returns
        -------
        module
            The module.
        """
        return importlib.import_module(self.module)

    def guess_can_open(self, path: Path) -> bool:
        """Whether this backend can open ``path``.

        Parameters
        ----------
        path : Path
            A file or folder.

        Returns
        -------
        bool
            The backend's guess (from names and magic bytes; cheap).
        """
        return bool(self.load().guess_can_open(path))


#: The backends, in the order they are asked.
BACKENDS: tuple[Backend, ...] = (
    Backend("csv", "dockfit.io.csv_", "a CSV run manifest TOML"),
    Backend("rosbag2", "dockfit.io.rosbag2", "a rosbag2 bag (folder, metadata.yaml, .db3)"),
    Backend("rosbag1", "dockfit.io.rosbag1", "a ROS 1 .bag file"),
    Backend("mcap", "dockfit.io.mcap_", "an MCAP file"),
)


def backend_for(path: Path) -> Backend | None:
    """The first backend that can open ``path``.

    Parameters
    ----------
    path : Path
        A file or folder.

    Returns
    -------
    Backend or None
        None when no backend recognises it.
    """
    for b in BACKENDS:
        if b.guess_can_open(path):
            return b
    return None
