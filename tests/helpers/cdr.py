"""The tests' own CDR encoder and raw MCAP writer, for files no dockfit writer makes.

:func:`encode_pose_stamped` and :func:`encode_wrench_stamped` serialise whole series at once
(little-endian XCDR1, numpy); tests/test_io_mcap.py holds them byte for byte against
rosbags' ``serialize_cdr``. :func:`write_cdr_mcap` writes such messages with the official
``mcap`` writer, the schemas being the ``.msg`` definitions rosbags generates. Nothing here
uses dockfit's encoders or its type tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"

#: One topic: ``(topic, type name, [(log_ns, serialised message), ...])``.
Stream = tuple[str, str, Sequence[tuple[int, bytes]]]


def msgdef(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type, as rosbags generates it."""
    from helpers.writers import typestore

    text, _ = typestore(False).generate_msgdef(type_name, ros_version=2)
    return str(text)


def _encode(t_ns: Any, values: NDArray[np.float64], frame_id: str) -> list[bytes]:
    """Messages ``std_msgs/Header header`` followed by float64 values, one per row."""
    t = np.asarray(t_ns, dtype=np.int64)
    sec = t // 1_000_000_000
    assert t.size == 0 or (sec.min() >= -(2**31) and sec.max() < 2**31), "stamp beyond int32 s"
    frame = frame_id.encode("utf-8") + b"\x00"
    # offsets from the start of the body (after the 4-byte encapsulation header)
    at_frame = 12  # int32 sec, uint32 nanosec, uint32 string length
    at_values = at_frame + len(frame)
    at_values += (-at_values) % 8  # float64 alignment
    n, k = values.shape
    out = np.zeros((n, 4 + at_values + 8 * k), dtype=np.uint8)
    out[:, 1] = 1  # CDR_LE
    out[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
    out[:, 8:12] = (t - sec * 1_000_000_000).astype("<u4").view(np.uint8).reshape(n, 4)
    out[:, 12:16] = np.frombuffer(np.uint32(len(frame)).astype("<u4").tobytes(), np.uint8)
    out[:, 4 + at_frame : 4 + at_frame + len(frame)] = np.frombuffer(frame, np.uint8)
    vals = np.ascontiguousarray(values, dtype="<f8")
    out[:, 4 + at_values :] = vals.view(np.uint8).reshape(n, 8 * k)
    flat, size = out.tobytes(), out.shape[1]
    return [flat[i * size : (i + 1) * size] for i in range(n)]


def encode_pose_stamped(
    t_ns: Any, position_m: Any, quat_wxyz: Any | None, frame_id: str
) -> list[bytes]:
    """``geometry_msgs/msg/PoseStamped`` messages; identity orientations when ``quat_wxyz``
    is None."""
    p = np.asarray(position_m, dtype=float)
    if quat_wxyz is None:
        q = np.zeros((p.shape[0], 4))
        q[:, 0] = 1.0
    else:
        q = np.asarray(quat_wxyz, dtype=float)
    return _encode(t_ns, np.column_stack([p, q[:, 1], q[:, 2], q[:, 3], q[:, 0]]), frame_id)


def encode_wrench_stamped(t_ns: Any, force_n: Any, torque_nm: Any, frame_id: str) -> list[bytes]:
    """``geometry_msgs/msg/WrenchStamped`` messages."""
    return _encode(t_ns, np.column_stack([force_n, torque_nm]), frame_id)


def stamped(t_ns: Any, messages: Sequence[bytes]) -> list[tuple[int, bytes]]:
    """``(log_ns, message)`` pairs: each message logged at its own stamp."""
    return list(zip((int(x) for x in np.asarray(t_ns).tolist()), messages, strict=True))


def write_cdr_mcap(
    path: Path,
    streams: Sequence[Stream],
    *,
    metadata: dict[str, str] | None = None,
    **writer_options: Any,
) -> Path:
    """An MCAP file (ros2 profile, ``cdr`` channels) written with the official ``mcap``
    writer and ``writer_options``: each stream's messages in turn, in the order given,
    then the ``dockfit.experiment`` metadata record when given."""
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh, **writer_options)
        w.start(profile="ros2", library="dockfit tests (helpers.cdr)")
        schemas: dict[str, int] = {}
        for topic, type_name, msgs in streams:
            if type_name not in schemas:
                schemas[type_name] = w.register_schema(
                    type_name, "ros2msg", msgdef(type_name).encode()
                )
            ch = w.register_channel(topic, "cdr", schemas[type_name])
            for t, m in msgs:
                w.add_message(ch, log_time=int(t), publish_time=int(t), data=m)
        if metadata is not None:
            w.add_metadata("dockfit.experiment", metadata)
        w.finish()
    return path
