"""The one type every loader returns: a :class:`Recording` of two poses and a wrench.

Timestamps are integer nanoseconds on the header-stamp clock (``t_ns``); the log (receive)
time is kept beside them where the format has one (``log_ns``). Values are SI: positions
in m, forces in N, torques in N·m. Quaternions are ``(w, x, y, z)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dockfit.params import Params

__all__ = ["PoseSeries", "Recording", "WrenchSeries"]


@dataclass
class PoseSeries:
    """Pose history of one rigid body.

    Attributes
    ----------
    t_ns : ndarray of int64, shape (n,)
        Header stamps, ns, strictly increasing after loading.
    position_m : ndarray of float64, shape (n, 3)
        Position in the lab (mocap) frame, m.
    quat_wxyz : ndarray of float64, shape (n, 4), or None
        Orientation quaternion ``(w, x, y, z)`` where known.
    log_ns : ndarray of int64, shape (n,), or None
        Log (receive) time, ns, where the format has one.
    topic : str
        Topic or file the series came from.
    frame_id : str
        Frame of the positions (``header.frame_id``), may be empty.
    """

    t_ns: NDArray[np.int64]
    position_m: NDArray[np.float64]
    quat_wxyz: NDArray[np.float64] | None = None
    log_ns: NDArray[np.int64] | None = None
    topic: str = ""
    frame_id: str = ""

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays.

        Returns
        -------
        int
            Total ``nbytes`` of the arrays.
        """
        n = self.t_ns.nbytes + self.position_m.nbytes
        for a in (self.quat_wxyz, self.log_ns):
            if a is not None:
                n += a.nbytes
        return n


@dataclass
class WrenchSeries:
    """Force/torque sensor trace, in the sensor frame.

    Attributes
    ----------
    t_ns : ndarray of int64, shape (n,)
        Header stamps, ns.
    force_n : ndarray of float64, shape (n, 3)
        Force, N.
    torque_nm : ndarray of float64, shape (n, 3), or None
        Torque, N·m, where recorded.
    log_ns : ndarray of int64, shape (n,), or None
        Log (receive) time, ns.
    topic : str
        Topic or file the trace came from.
    frame_id : str
        Sensor frame name, may be empty.
    """

    t_ns: NDArray[np.int64]
    force_n: NDArray[np.float64]
    torque_nm: NDArray[np.float64] | None = None
    log_ns: NDArray[np.int64] | None = None
    topic: str = ""
    frame_id: str = ""

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays.

        Returns
        -------
        int
            Total ``nbytes`` of the arrays.
        """
        n = self.t_ns.nbytes + self.force_n.nbytes
        for a in (self.torque_nm, self.log_ns):
            if a is not None:
                n += a.nbytes
        return n


@dataclass
class Recording:
    """One docking run: Chaser and Target poses and the probe's F/T trace.

    Attributes
    ----------
    chaser : PoseSeries
        Chaser base pose history.
    target : PoseSeries
        Target pose history.
    wrench : WrenchSeries
        Probe F/T sensor trace.
    params : Params
        Experiment parameters found in the file (MCAP ``dockfit.experiment`` metadata or
        the run manifest); empty when none.
    source : str
        Path of the file the recording was read from.
    warnings : list of str
        What was partly unusable and how it was handled (dropouts, truncation, ...).
    clock_offset_ns : int or None
        For CSV runs with unsynchronised clocks: the offset added to the wrench clock
        to bring it onto the pose clock, estimated from the impact; None otherwise.
    clock_offset_stderr_ns : float or None
        One-sigma uncertainty of ``clock_offset_ns``.
    meta : dict
        Format-specific extras (profile, library, topic names, counts).
    """

    chaser: PoseSeries
    target: PoseSeries
    wrench: WrenchSeries
    params: Params = field(default_factory=Params)
    source: str = ""
    warnings: list[str] = field(default_factory=list)
    clock_offset_ns: int | None = None
    clock_offset_stderr_ns: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def nbytes(self) -> int:
        """Bytes held by the decoded arrays.

        Returns
        -------
        int
            Sum over the three series.
        """
        return self.chaser.nbytes + self.target.nbytes + self.wrench.nbytes
