"""Write a logged run (the testbed twin's :class:`~dockfit.twin.recording.TwinRun`) as MCAP.

:func:`write_mcap` writes the two pose series, the wrench and the ``dockfit.experiment``
metadata record: poses as ROS 2 CDR (``PoseStamped``, ``TransformStamped``, ``TFMessage``)
or foxglove ``PoseInFrame`` / ``FrameTransform`` as JSON or protobuf, the wrench as
``WrenchStamped``; messages in log-time order; atomically, with the truth beside it as
``OUT.truth.json``. The default topics are the testbed's (:mod:`dockfit.twin.topics`,
re-exported here). The bulk CDR encoders live in :mod:`dockfit.twin._cdr_encode` (the type
names and schemas in :mod:`dockfit.io._cdr`); the reader is :mod:`dockfit.io.mcap_`.
``mcap``, ``mcap_ros2`` and protobuf are imported when writing.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dockfit._atomic import atomic_path, atomic_write_json
from dockfit.errors import ParameterError
from dockfit.io.recording import PoseSeries, WrenchSeries
from dockfit.params import Params
from dockfit.twin.topics import TOPIC_CHASER, TOPIC_TARGET, TOPIC_WRENCH

__all__ = [
    "POSE_FORMATS",
    "TOPIC_CHASER",
    "TOPIC_TARGET",
    "TOPIC_WRENCH",
    "write_mcap",
]

FArr = NDArray[np.float64]
IArr = NDArray[np.int64]

#: ``pose_format`` values of :func:`write_mcap`.
POSE_FORMATS = (
    "pose",
    "transform",
    "tf",
    "tf_split",
    "foxglove_json",
    "foxglove_pb",
    "frametransform_json",
    "frametransform_pb",
)

_COMPRESSIONS = ("zstd", "lz4", "none")


class _LoggedRun(Protocol):
    """What the MCAP writer needs of a run: its series, parameters and truth.

    :class:`dockfit.twin.recording.TwinRun` is one.

    Attributes
    ----------
    chaser, target : PoseSeries
        The bodies' poses, m.
    wrench : WrenchSeries
        The F/T trace, N and N·m.
    params : Params
        The experiment parameters (the ``dockfit.experiment`` record).
    truth : dict
        The ground truth (``OUT.truth.json``).
    """

    @property
    def chaser(self) -> PoseSeries:
        """The Chaser's poses, m."""

    @property
    def target(self) -> PoseSeries:
        """The Target's poses, m."""

    @property
    def wrench(self) -> WrenchSeries:
        """The F/T trace, N and N·m."""

    @property
    def params(self) -> Params:
        """The experiment parameters (embedded)."""

    @property
    def truth(self) -> dict[str, Any]:
        """The ground truth (written beside the recording)."""


@dataclass(frozen=True)
class _Stream:
    """One channel's messages: topic, schema, encodings, payloads and their times (ns)."""

    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    schema_data: bytes
    payloads: list[bytes]
    publish_ns: IArr
    log_ns: IArr


# ---------------------------------------------------------------------------------------
# payloads


def _metadata(params: Params) -> dict[str, str]:
    return {k: repr(float(v)) for k, v in params.known().items()}


def _foxglove_json_schema(kind: str) -> bytes:
    import json

    num = {"type": "number"}
    vec = {"type": "object", "properties": {"x": num, "y": num, "z": num}}
    quat = {"type": "object", "properties": {"x": num, "y": num, "z": num, "w": num}}
    time = {
        "type": "object",
        "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
    }
    if kind == "pose":
        props: dict[str, Any] = {
            "timestamp": time,
            "frame_id": {"type": "string"},
            "pose": {"type": "object", "properties": {"position": vec, "orientation": quat}},
        }
    else:
        props = {
            "timestamp": time,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": vec,
            "rotation": quat,
        }
    return json.dumps({"type": "object", "properties": props}).encode()


def _fds_bytes(message_cls: Any) -> bytes:
    from google.protobuf.descriptor_pb2 import FileDescriptorSet

    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(fd: Any) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        fd.CopyToProto(fds.file.add())

    add(message_cls.DESCRIPTOR.file)
    return bytes(fds.SerializeToString())


def _unit_quats(s: PoseSeries) -> FArr:
    return s.quat_wxyz if s.quat_wxyz is not None else np.tile([1.0, 0, 0, 0], (len(s), 1))


def _cdr_pose_payloads(
    fmt: str, s: PoseSeries, child: str
) -> tuple[str, str, str, bytes, list[bytes]]:
    """CDR formats (pose, transform, tf_split): the schema and the bulk-encoded payloads."""
    from dockfit.io import _cdr
    from dockfit.twin import _cdr_encode

    q = s.quat_wxyz
    if fmt == "pose":
        name = _cdr.POSE_STAMPED
        out = _cdr_encode.encode_pose_stamped(s.t_ns, s.position_m, q, s.frame_id)
    elif fmt == "transform":
        name = _cdr.TRANSFORM_STAMPED
        out = _cdr_encode.encode_transform_stamped(s.t_ns, s.position_m, q, s.frame_id, child)
    else:
        name = _cdr.TF_MESSAGE
        out = _cdr_encode.encode_tf_message([s.t_ns], [s.position_m], [q], s.frame_id, [child])
    return name, "ros2msg", "cdr", _cdr.ROS2_MSGDEFS[name].encode(), out


def _json_pose_payloads(
    fmt: str, s: PoseSeries, child: str
) -> tuple[str, str, str, bytes, list[bytes]]:
    """foxglove ``PoseInFrame`` / ``FrameTransform`` as JSON (``foxglove_json`` / ``frametransform_json``)."""
    import json

    out = []
    rows = zip(s.t_ns.tolist(), s.position_m.tolist(), _unit_quats(s).tolist(), strict=True)
    for t, p, r in rows:
        ts = {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}
        pv = dict(zip("xyz", p, strict=True))
        rv = {"x": r[1], "y": r[2], "z": r[3], "w": r[0]}
        if fmt == "foxglove_json":
            m: dict[str, Any] = {
                "timestamp": ts,
                "frame_id": s.frame_id,
                "pose": {"position": pv, "orientation": rv},
            }
        else:
            m = {
                "timestamp": ts,
                "parent_frame_id": s.frame_id,
                "child_frame_id": child,
                "translation": pv,
                "rotation": rv,
            }
        out.append(json.dumps(m, allow_nan=True).encode())
    name = "foxglove.PoseInFrame" if fmt == "foxglove_json" else "foxglove.FrameTransform"
    kind = "pose" if fmt == "foxglove_json" else "transform"
    return name, "jsonschema", "json", _foxglove_json_schema(kind), out


def _protobuf_pose_payloads(
    fmt: str, s: PoseSeries, child: str
) -> tuple[str, str, str, bytes, list[bytes]]:
    """foxglove ``PoseInFrame`` / ``FrameTransform`` as protobuf (``*_pb``)."""
    Cls: Any
    if fmt == "foxglove_pb":
        from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

        Cls = PoseInFrame
    else:
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

        Cls = FrameTransform
    out = []
    rows = zip(s.t_ns.tolist(), s.position_m.tolist(), _unit_quats(s).tolist(), strict=True)
    for t, p, r in rows:
        msg = Cls()
        msg.timestamp.seconds = t // 1_000_000_000
        msg.timestamp.nanos = t % 1_000_000_000
        if fmt == "foxglove_pb":
            msg.frame_id = s.frame_id
            pos, ori = msg.pose.position, msg.pose.orientation
        else:
            msg.parent_frame_id = s.frame_id
            msg.child_frame_id = child
            pos, ori = msg.translation, msg.rotation
        pos.x, pos.y, pos.z = p
        ori.w, ori.x, ori.y, ori.z = r
        out.append(msg.SerializeToString())
    return Cls.DESCRIPTOR.full_name, "protobuf", "protobuf", _fds_bytes(Cls), out


def _pose_payloads(fmt: str, s: PoseSeries, child: str) -> tuple[str, str, str, bytes, list[bytes]]:
    """Return (schema name, schema encoding, message encoding, schema data, payloads)."""
    if fmt in ("pose", "transform", "tf_split"):
        return _cdr_pose_payloads(fmt, s, child)
    if fmt in ("foxglove_json", "frametransform_json"):
        return _json_pose_payloads(fmt, s, child)
    if fmt in ("foxglove_pb", "frametransform_pb"):
        return _protobuf_pose_payloads(fmt, s, child)
    raise ParameterError(f"pose_format {fmt!r} is unknown; use one of {', '.join(POSE_FORMATS)}")


# ---------------------------------------------------------------------------------------
# streams


def _tracked(s: PoseSeries) -> PoseSeries:
    """The series without its untracked (NaN) samples."""
    ok = np.isfinite(s.position_m).all(axis=1)
    return PoseSeries(
        t_ns=s.t_ns[ok],
        position_m=s.position_m[ok],
        quat_wxyz=s.quat_wxyz[ok] if s.quat_wxyz is not None else None,
        log_ns=s.log_ns[ok] if s.log_ns is not None else None,
        topic=s.topic,
        frame_id=s.frame_id,
    )


def _log_or_stamp(s: PoseSeries | WrenchSeries) -> IArr:
    return s.log_ns if s.log_ns is not None else s.t_ns


def _tf_stream(c: PoseSeries, t: PoseSeries) -> _Stream:
    """Both bodies in one TFMessage per tick on ``/tf`` (the union of ticks; a missing
    body's transform is written NaN so every message keeps the fixed layout)."""
    from dockfit.io import _cdr
    from dockfit.twin import _cdr_encode

    ticks = np.union1d(c.t_ns, t.t_ns)

    def on(s: PoseSeries) -> tuple[FArr, FArr]:
        p = np.full((ticks.size, 3), np.nan)
        q = np.full((ticks.size, 4), np.nan)
        i = np.searchsorted(ticks, s.t_ns)
        p[i] = s.position_m
        if s.quat_wxyz is not None:
            q[i] = s.quat_wxyz
        return p, q

    pc, qc = on(c)
    pt, qt = on(t)
    log = np.maximum(
        np.interp(ticks, c.t_ns, _log_or_stamp(c)), np.interp(ticks, t.t_ns, _log_or_stamp(t))
    ).astype(np.int64)
    payloads = _cdr_encode.encode_tf_message(
        [ticks, ticks], [pc, pt], [qc, qt], c.frame_id, ["chaser", "target"]
    )
    schema = _cdr.ROS2_MSGDEFS[_cdr.TF_MESSAGE].encode()
    return _Stream("/tf", _cdr.TF_MESSAGE, "ros2msg", "cdr", schema, payloads, ticks, log)


def _pose_stream(fmt: str, s: PoseSeries, topic: str, child: str) -> _Stream:
    """One body's stream in ``fmt`` (``tf_split`` puts it on ``/tf``)."""
    name, senc, menc, sdata, payloads = _pose_payloads(fmt, s, child)
    tp = "/tf" if fmt == "tf_split" else topic
    return _Stream(tp, name, senc, menc, sdata, payloads, s.t_ns, _log_or_stamp(s))


def _wrench_stream(w: WrenchSeries, topic: str) -> _Stream:
    from dockfit.io import _cdr
    from dockfit.twin import _cdr_encode

    tq = w.torque_nm if w.torque_nm is not None else np.zeros_like(w.force_n)
    return _Stream(
        topic,
        _cdr.WRENCH_STAMPED,
        "ros2msg",
        "cdr",
        _cdr.ROS2_MSGDEFS[_cdr.WRENCH_STAMPED].encode(),
        _cdr_encode.encode_wrench_stamped(w.t_ns, w.force_n, tq, w.frame_id),
        w.t_ns,
        _log_or_stamp(w),
    )


def _streams(
    run: _LoggedRun, pose_format: str, topics: tuple[str, str, str], untracked: str
) -> list[_Stream]:
    """The run's channels: the poses in ``pose_format``, then the wrench."""
    c, t = run.chaser, run.target
    if untracked == "drop":
        c, t = _tracked(c), _tracked(t)
    if pose_format == "tf":
        streams = [_tf_stream(c, t)]
    else:
        streams = [
            _pose_stream(pose_format, c, topics[0], "chaser"),
            _pose_stream(pose_format, t, topics[1], "target"),
        ]
    return [*streams, _wrench_stream(run.wrench, topics[2])]


def _log_order(streams: list[_Stream]) -> list[tuple[int, int]]:
    """``(stream, message)`` indices of every message in log-time order (stable)."""
    logs = np.concatenate([st.log_ns for st in streams])
    which = np.concatenate(
        [np.full(st.log_ns.shape[0], k, dtype=np.int64) for k, st in enumerate(streams)]
    )
    idx = np.concatenate([np.arange(st.log_ns.shape[0]) for st in streams])
    order = np.argsort(logs, kind="stable")
    return list(zip(which[order].tolist(), idx[order].tolist(), strict=True))


# ---------------------------------------------------------------------------------------
# the two writers


def _write_bulk(
    fh: IO[bytes],
    streams: list[_Stream],
    compression: Any,
    chunk_size: int,
    metadata: dict[str, str] | None,
) -> None:
    """Write pre-encoded payloads with ``mcap.writer.Writer``."""
    from mcap.writer import Writer

    wr = Writer(fh, chunk_size=chunk_size, compression=compression)
    wr.start(profile="ros2" if streams[0].message_encoding == "cdr" else "", library="dockfit twin")
    sid: dict[str, int] = {}
    chans: list[int] = []
    for st in streams:
        if st.schema_name not in sid:
            sid[st.schema_name] = wr.register_schema(
                st.schema_name, st.schema_encoding, st.schema_data
            )
        chans.append(wr.register_channel(st.topic, st.message_encoding, sid[st.schema_name]))
    # same topic twice (tf_split): reuse the channel
    topic_ch: dict[str, int] = {}
    for k, st in enumerate(streams):
        chans[k] = topic_ch.setdefault(st.topic, chans[k])
    for k, i in _log_order(streams):
        st = streams[k]
        wr.add_message(
            chans[k],
            log_time=int(st.log_ns[i]),
            publish_time=int(st.publish_ns[i]),
            data=st.payloads[i],
            sequence=i,
        )
    if metadata is not None:
        wr.add_metadata("dockfit.experiment", metadata)
    wr.finish()  # type: ignore[no-untyped-call]


def _write_ros2(
    fh: IO[bytes],
    streams: list[_Stream],
    compression: Any,
    chunk_size: int,
    metadata: dict[str, str] | None,
) -> None:
    """Decode each CDR payload into a ROS object and re-encode it through ``mcap_ros2``."""
    from mcap_ros2._dynamic import generate_dynamic
    from mcap_ros2.writer import Writer as Ros2Writer

    rw = Ros2Writer(fh, chunk_size=chunk_size, compression=compression)
    schemas: dict[str, Any] = {}
    decs: dict[str, Any] = {}
    by_topic: dict[str, Any] = {}
    for st in streams:
        if st.message_encoding != "cdr":
            raise ParameterError("use_ros2_writer needs a CDR pose_format")
        if st.schema_name not in schemas:
            msgdef = st.schema_data.decode()
            schemas[st.schema_name] = rw.register_msgdef(st.schema_name, msgdef)
            decs[st.schema_name] = generate_dynamic(st.schema_name, msgdef)[st.schema_name]
        by_topic[st.topic] = schemas[st.schema_name]
    for k, i in _log_order(streams):
        st = streams[k]
        rw.write_message(
            st.topic,
            by_topic[st.topic],
            decs[st.schema_name](st.payloads[i]),
            log_time=int(st.log_ns[i]),
            publish_time=int(st.publish_ns[i]),
            sequence=i,
        )
    if metadata is not None:
        rw.add_metadata("dockfit.experiment", metadata)
    rw.finish()  # type: ignore[no-untyped-call]


def write_mcap(
    twin: _LoggedRun,
    path: str | os.PathLike[str],
    *,
    pose_format: str = "pose",
    compression: str = "zstd",
    chunk_size: int = 1 << 20,
    embed_params: bool = True,
    use_ros2_writer: bool = False,
    write_truth: bool = True,
    chaser_topic: str = TOPIC_CHASER,
    target_topic: str = TOPIC_TARGET,
    wrench_topic: str = TOPIC_WRENCH,
    untracked: str = "nan",
) -> Path:
    """Write a run as an MCAP recording (atomically), with its truth beside it.

    Parameters
    ----------
    twin : TwinRun or alike
        The run: a :class:`dockfit.twin.recording.TwinRun`, or any object with its ``chaser``,
        ``target``, ``wrench``, ``params`` and ``truth``.
    path : path-like
        Output ``.mcap``; the truth goes to ``<path>.truth.json`` (suffix replaced).
    pose_format : str, optional
        One of :data:`POSE_FORMATS`: ``pose`` (PoseStamped), ``transform``
        (TransformStamped), ``tf`` (one TFMessage per tick with both bodies on ``/tf``),
        ``tf_split`` (one TFMessage per body sample on ``/tf``), foxglove
        ``PoseInFrame``/``FrameTransform`` as JSON or protobuf.
    compression : {"zstd", "lz4", "none"}, optional
        Chunk compression.
    chunk_size : int, optional
        Target chunk size, bytes.
    embed_params : bool, optional
        Write the ``dockfit.experiment`` metadata record.
    use_ros2_writer : bool, optional
        Encode CDR messages one by one with ``mcap_ros2.writer`` instead of the bulk numpy
        encoder (same bytes; slower; for cross-checks). Only for the CDR formats.
    write_truth : bool, optional
        Also write the truth JSON.
    chaser_topic, target_topic, wrench_topic : str, optional
        Topic names (``tf`` formats use ``/tf`` for both bodies).
    untracked : {"nan", "drop"}, optional
        Write untracked mocap samples as NaN poses (default; the loader drops them with
        a warning) or leave them out like a recorder that skips them.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ParameterError
        For an unknown ``compression``, ``pose_format`` or ``untracked``, or
        ``use_ros2_writer`` with a non-CDR format.
    """
    from mcap.writer import CompressionType

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    if compression not in _COMPRESSIONS:
        raise ParameterError(f"compression {compression!r} is unknown; use zstd, lz4 or none")
    if pose_format not in POSE_FORMATS:
        raise ParameterError(
            f"pose_format {pose_format!r} is unknown; use one of {', '.join(POSE_FORMATS)}"
        )
    if untracked not in ("nan", "drop"):
        raise ParameterError("untracked must be 'nan' or 'drop'")
    dst = Path(path)
    topics = (chaser_topic, target_topic, wrench_topic)
    streams = _streams(twin, pose_format, topics, untracked)
    metadata = _metadata(twin.params) if embed_params else None
    write = _write_ros2 if use_ros2_writer else _write_bulk
    with atomic_path(dst) as tmp, tmp.open("wb") as fh:
        write(fh, streams, comp[compression], chunk_size, metadata)
    if write_truth:
        atomic_write_json(dst.with_suffix(".truth.json"), twin.truth)
    return dst
