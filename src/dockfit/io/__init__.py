"""Loaders: one backend module per container behind :func:`open_recording`.

- :mod:`dockfit.io.mcap_` -- MCAP (ROS 2 and ROS 1 profiles, foxglove JSON/protobuf).
- :mod:`dockfit.io.rosbag2` -- rosbag2 bags: folder, ``metadata.yaml``, ``.db3`` / ``.mcap``
  files, split and compressed bags.
- :mod:`dockfit.io.rosbag1` -- ROS 1 ``.bag`` files.
- :mod:`dockfit.io.csv_` -- PhaseSpace / ATI Net F/T CSV exports through a run manifest TOML.

:mod:`dockfit.io.registry` picks the backend (each says whether it can open a path);
:mod:`dockfit.io.messages` decodes messages for every container and
:mod:`dockfit.io.sources` finds the topics. Every backend returns a
:class:`~dockfit.io.recording.Recording`.
"""

from __future__ import annotations

from dockfit.io.recording import PoseSeries, Recording, WrenchSeries

__all__ = ["PoseSeries", "Recording", "WrenchSeries", "open_recording"]


def open_recording(
    path: str,
    *,
    chaser_topic: str | None = None,
    target_topic: str | None = None,
    wrench_topic: str | None = None,
) -> Recording:
    """Open a docking run: MCAP, rosbag2 bag, ROS 1 bag, or a CSV run manifest (``.toml``).

    Parameters
    ----------
    path : str
        The run: a file, or a rosbag2 bag folder.
    chaser_topic, target_topic, wrench_topic : str, optional
        Topics to use instead of auto-detection (``TOPIC:NAME`` selects a body in a
        multi-body topic); not used for CSV runs.

    Returns
    -------
    Recording
        Poses, wrench, embedded parameters and warnings.

    Raises
    ------
    dockfit.errors.InputError
        When the path cannot be read or lacks what is needed.
    """
    from pathlib import Path

    from dockfit.errors import InputError
    from dockfit.io.registry import BACKENDS, backend_for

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
        b = BACKENDS[-1]  # MCAP says what it expected
    if b.name == "csv":
        return b.load().open_path(p)  # type: ignore[no-any-return]
    return b.load().open_path(  # type: ignore[no-any-return]
        p, chaser_topic=chaser_topic, target_topic=target_topic, wrench_topic=wrench_topic
    )
