"""Loaders: one backend module per format behind :func:`open_recording`.

- :mod:`dockfit.io.mcap` -- MCAP (ROS 2 CDR, foxglove JSON/protobuf).
- :mod:`dockfit.io.csv` -- PhaseSpace / ATI Net F/T CSV exports through a run manifest TOML.

Every backend returns a :class:`~dockfit.io.recording.Recording`.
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
    """Open a docking run: an MCAP file or a CSV run manifest (``.toml``).

    Parameters
    ----------
    path : str
        The run file.
    chaser_topic, target_topic, wrench_topic : str, optional
        Topics to use instead of auto-detection (MCAP only).

    Returns
    -------
    Recording
        Poses, wrench, embedded parameters and warnings.

    Raises
    ------
    dockfit.errors.InputError
        When the file cannot be read or lacks what is needed.
    """
    from pathlib import Path

    from dockfit.errors import InputError

    p = Path(path)
    if not p.exists():
        raise InputError(f"run file {path!r} does not exist; check the path")
    if p.is_dir():
        raise InputError(f"{path!r} is a folder; give an MCAP file or a run manifest TOML")
    if p.suffix.lower() == ".toml":
        from dockfit.io.csv import open_csv_run

        return open_csv_run(p)
    from dockfit.io.mcap import open_mcap

    return open_mcap(
        p, chaser_topic=chaser_topic, target_topic=target_topic, wrench_topic=wrench_topic
    )
