"""The names the NTUA testbed's recorder uses: its topics and frame ids.

The testbed twin (:mod:`dockfit.twin.recording`) labels its series with them and the writers
(:mod:`dockfit.twin.mcap_writer`) take them as defaults; the readers never rely on them (they
find topics by type and by name, :mod:`dockfit.io.sources`).
"""

from __future__ import annotations

__all__ = ["FRAME_FT", "FRAME_MOCAP", "TOPIC_CHASER", "TOPIC_TARGET", "TOPIC_WRENCH"]

#: The Chaser's PhaseSpace rigid body (``geometry_msgs/msg/PoseStamped``).
TOPIC_CHASER = "/phasespace/chaser/pose"
#: The Target's PhaseSpace rigid body.
TOPIC_TARGET = "/phasespace/target/pose"
#: The F/T sensor at the probe base (``geometry_msgs/msg/WrenchStamped``).
TOPIC_WRENCH = "/ft_sensor/wrench"
#: Frame id of the mocap poses (the lab frame).
FRAME_MOCAP = "phasespace"
#: Frame id of the wrench (the sensor frame).
FRAME_FT = "ft_sensor"
