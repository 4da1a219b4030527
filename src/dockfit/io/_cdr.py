"""Wire layouts (ROS 2 CDR and ROS 1) of the message types dockfit reads and writes.

A *layout* is found by walking the first message of a channel once: it lists where the
values are (stamps, float64 fields) and which bytes are *structure* (encapsulation header,
string lengths and bytes, sequence counts). When every message of a channel has the same
length and the same structure bytes, all of them share the layout and can be decoded in
bulk with numpy gathers (:mod:`dockfit.io._mcap_fast`). The encoders that write the same
layouts in bulk are the testbed twin's (:mod:`dockfit.twin._cdr_encode`).

Alignment follows XCDR1: primitives are aligned to their size, relative to the byte after
the 4-byte encapsulation header. ROS 1 serialisation is the same walk without the header,
without alignment, always little-endian, and with a ``seq`` number in ``std_msgs/Header``.
Fields that are neither values nor structure (sequence numbers, frame numbers, marker
indexes, covariances, twists) may differ between messages of one layout.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ODOMETRY",
    "POSE_COV_STAMPED",
    "POSE_STAMPED",
    "RIGID_BODIES",
    "ROS1_MSGDEFS",
    "ROS2_MSGDEFS",
    "TF_MESSAGE",
    "TRANSFORM_STAMPED",
    "WRENCH",
    "WRENCH_STAMPED",
    "CdrLayout",
    "LayoutError",
    "normalize_type",
    "walk_layout",
]

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
RIGID_BODIES = "mocap4r2_msgs/msg/RigidBodies"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
WRENCH = "geometry_msgs/msg/Wrench"

#: Other spellings of the same wire layout (ROS 1 ``tf`` and the pre-rename mocap package).
_ALIASES = {
    "tf/msg/tfMessage": TF_MESSAGE,
    "mocap_msgs/msg/RigidBodies": RIGID_BODIES,
}

_SEP = "=" * 80 + "\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TIME = "int32 sec\nuint32 nanosec\n"
_COV = "float64[36] covariance\n"
_DEFS = {
    "std_msgs/Header": _HEADER,
    "builtin_interfaces/Time": _TIME,
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation\n",
    "geometry_msgs/Wrench": "Vector3 force\nVector3 torque\n",
    "geometry_msgs/Twist": "Vector3 linear\nVector3 angular\n",
    "geometry_msgs/PoseWithCovariance": "Pose pose\n" + _COV,
    "geometry_msgs/TwistWithCovariance": "Twist twist\n" + _COV,
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\n"
    "Transform transform\n",
    "mocap4r2_msgs/RigidBody": "string rigid_body_name\nMarker[] markers\n"
    "geometry_msgs/Pose pose\n",
    "mocap4r2_msgs/Marker": "int8 USE_NAME=0\nint8 USE_INDEX=1\nint8 USE_BOTH=2\n\n"
    "int8 id_type\nint32 marker_index\nstring marker_name\ngeometry_msgs/Point translation\n",
}
#: ROS 1 spellings: Header has a sequence number and a ``time`` stamp.
_DEFS1 = {
    **_DEFS,
    "std_msgs/Header": "uint32 seq\ntime stamp\nstring frame_id\n",
    "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
}


def _msgdef(top: str, deps: list[str], defs: dict[str, str] = _DEFS) -> str:
    parts = [top]
    for d in deps:
        if d == "builtin_interfaces/Time" and defs is _DEFS1:
            continue
        parts.append(_SEP + f"MSG: {d}\n" + defs[d])
    return "".join(parts)


_H = ["std_msgs/Header", "builtin_interfaces/Time"]
_P = ["geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"]
_TR = ["geometry_msgs/Transform", "geometry_msgs/Vector3", "geometry_msgs/Quaternion"]
_TOPS: dict[str, tuple[str, list[str]]] = {
    POSE_STAMPED: ("std_msgs/Header header\ngeometry_msgs/Pose pose\n", _H + _P),
    POSE_COV_STAMPED: (
        "std_msgs/Header header\ngeometry_msgs/PoseWithCovariance pose\n",
        [*_H, "geometry_msgs/PoseWithCovariance", *_P],
    ),
    TRANSFORM_STAMPED: (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        _H + _TR,
    ),
    TF_MESSAGE: (
        "geometry_msgs/TransformStamped[] transforms\n",
        ["geometry_msgs/TransformStamped", *_H, *_TR],
    ),
    ODOMETRY: (
        "std_msgs/Header header\nstring child_frame_id\n"
        "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        [
            *_H,
            "geometry_msgs/PoseWithCovariance",
            *_P,
            "geometry_msgs/TwistWithCovariance",
            "geometry_msgs/Twist",
            "geometry_msgs/Vector3",
        ],
    ),
    RIGID_BODIES: (
        "std_msgs/Header header\nuint32 frame_number\nmocap4r2_msgs/RigidBody[] rigidbodies\n",
        [*_H, "mocap4r2_msgs/RigidBody", "mocap4r2_msgs/Marker", *_P],
    ),
    WRENCH_STAMPED: (
        "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
        [*_H, "geometry_msgs/Wrench", "geometry_msgs/Vector3"],
    ),
    WRENCH: (
        "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
        ["geometry_msgs/Vector3"],
    ),
}

#: ROS 2 ``.msg`` definitions (the concatenated form MCAP's ``ros2msg`` schemas carry).
ROS2_MSGDEFS: dict[str, str] = {t: _msgdef(top, deps) for t, (top, deps) in _TOPS.items()}

#: ROS 1 definitions (the concatenated form of a bag connection's ``message_definition``),
#: keyed by the ROS 2 spelling of the type.
ROS1_MSGDEFS: dict[str, str] = {t: _msgdef(top, deps, _DEFS1) for t, (top, deps) in _TOPS.items()}


def normalize_type(name: str) -> str:
    """Return a message type name in ``pkg/msg/Type`` form (ROS 1 and ROS 2 spellings).

    Parameters
    ----------
    name : str
        ``pkg/msg/Type`` (ROS 2) or ``pkg/Type`` (ROS 1).

    Returns
    -------
    str
        ``pkg/msg/Type``; the ROS 1 ``tf/tfMessage`` and the old ``mocap_msgs`` package
        are mapped to the types of the same layout.
    """
    parts = name.strip().split("/")
    out = f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name.strip()
    return _ALIASES.get(out, out)


def ros1_name(name: str) -> str:
    """Return the ROS 1 spelling ``pkg/Type`` of a type name.

    Parameters
    ----------
    name : str
        Any spelling.

    Returns
    -------
    str
        ``pkg/Type``.
    """
    parts = normalize_type(name).split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) == 3 else name


class LayoutError(ValueError):
    """The first message does not parse with the expected layout (internal)."""


@dataclass
class CdrLayout:
    """Where the values and the structure bytes of one fixed-layout CDR message are.

    Attributes
    ----------
    type_name : str
        ROS 2 type.
    size : int
        Message length in bytes (encapsulation header included).
    little_endian : bool
        Byte order from the encapsulation header.
    structure : list of (int, int)
        Byte ranges ``[start, stop)`` that must be identical in every message sharing the
        layout (header, string lengths and bytes, sequence counts).
    stamps : list of int
        Offsets of each ``builtin_interfaces/Time`` (int32 sec then uint32 nanosec; ROS 1
        uint32 sec), one per body (one for PoseStamped, one per transform for TFMessage,
        the header's for every rigid body); ``-1`` for a type without a stamp (Wrench).
    values : list of int
        Offsets of each body's block of consecutive float64 values (7 for poses: x y z
        then quaternion x y z w; 6 for a wrench: force then torque).
    n_values : int
        Number of float64 values per block.
    frame_ids : list of str
        ``header.frame_id`` of each body.
    child_frame_ids : list of str
        ``child_frame_id`` (TF) or ``rigid_body_name`` of each body (empty strings for
        single-body types).
    ros1 : bool
        ROS 1 serialisation (stamps are unsigned seconds).
    odom_child : str
        ``nav_msgs/Odometry``'s ``child_frame_id`` (the body frame), else empty.
    """

    type_name: str
    size: int
    little_endian: bool
    structure: list[tuple[int, int]] = field(default_factory=list)
    stamps: list[int] = field(default_factory=list)
    values: list[int] = field(default_factory=list)
    n_values: int = 7
    frame_ids: list[str] = field(default_factory=list)
    child_frame_ids: list[str] = field(default_factory=list)
    ros1: bool = False
    odom_child: str = ""

    def structure_index(self) -> NDArray[np.int64]:
        """Return the byte offsets of all structure bytes, concatenated.

        Returns
        -------
        ndarray of int64
            Offsets relative to the message start.
        """
        if not self.structure:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([np.arange(a, b, dtype=np.int64) for a, b in self.structure])


class _Walker:
    """Byte walker of one serialised message: CDR (XCDR1) or ROS 1.

    CDR starts with a 4-byte encapsulation header and aligns primitives to their size
    (relative to the byte after that header); ROS 1 is little-endian, unaligned, with no
    header.
    """

    def __init__(self, data: bytes, ros1: bool) -> None:
        self.ros1 = ros1
        self.data = data
        self.structure: list[tuple[int, int]] = []
        if ros1:
            self.le = True
            self.pos = 0
        else:
            if len(data) < 4:
                raise LayoutError("message shorter than the CDR encapsulation header")
            kind = data[1]
            if data[0] != 0 or kind not in (0, 1):
                raise LayoutError(f"unsupported CDR encapsulation {data[:2].hex()}")
            self.le = kind == 1
            self.pos = 4
            self.structure.append((0, 4))
        self.e = "<" if self.le else ">"

    def align(self, n: int) -> None:
        if self.ros1:
            return
        rel = self.pos - 4
        self.pos += (-rel) % n

    def need(self, n: int) -> None:
        if self.pos + n > len(self.data):
            raise LayoutError("message ends inside a field")

    def uint32_struct(self) -> int:
        self.align(4)
        self.need(4)
        (v,) = struct.unpack_from(self.e + "I", self.data, self.pos)
        self.structure.append((self.pos, self.pos + 4))
        self.pos += 4
        return int(v)

    def skip(self, size: int, n: int = 1) -> None:
        """Skip ``n`` primitives of ``size`` bytes that are neither values nor structure."""
        self.align(size)
        self.need(size * n)
        self.pos += size * n

    def string(self) -> str:
        n = self.uint32_struct()
        self.need(n)
        raw = self.data[self.pos : self.pos + n]
        self.structure.append((self.pos, self.pos + n))
        self.pos += n
        return raw.rstrip(b"\x00").decode("utf-8", errors="replace")

    def stamp(self) -> int:
        self.align(4)
        self.need(8)
        off = self.pos
        self.pos += 8
        return off

    def float64s(self, n: int) -> int:
        self.align(8)
        self.need(8 * n)
        off = self.pos
        self.pos += 8 * n
        return off

    def count(self, limit: int, what: str) -> int:
        n = self.uint32_struct()
        if n > limit:
            raise LayoutError(f"implausible {what} count {n}")
        return n


def _header(w: _Walker) -> tuple[int, str]:
    """std_msgs/Header: (ROS 1: uint32 seq), stamp, frame_id."""
    if w.ros1:
        w.skip(4)
    return w.stamp(), w.string()


def walk_layout(type_name: str, data: bytes, *, ros1: bool = False) -> CdrLayout:
    """Find the layout of one serialised message of a supported type.

    Parameters
    ----------
    type_name : str
        Message type, ROS 1 or ROS 2 spelling (``pkg/Type`` or ``pkg/msg/Type``).
    data : bytes
        One serialised message (CDR: encapsulation header included).
    ros1 : bool, optional
        ROS 1 serialisation instead of CDR.

    Returns
    -------
    CdrLayout
        The layout; all messages with the same length and structure bytes share it.

    Raises
    ------
    LayoutError
        If the type is unsupported or the bytes do not parse.
    """
    t = normalize_type(type_name)
    w = _Walker(data, ros1)
    lay = CdrLayout(type_name=t, size=len(data), little_endian=w.le, ros1=ros1)

    def body(stamp: int, frame: str, child: str, n_values: int) -> None:
        lay.stamps.append(stamp)
        lay.frame_ids.append(frame)
        lay.child_frame_ids.append(child)
        lay.values.append(w.float64s(n_values))

    if t in (POSE_STAMPED, POSE_COV_STAMPED):
        so, fr = _header(w)
        body(so, fr, "", 7)
        if t == POSE_COV_STAMPED:
            w.skip(8, 36)
    elif t == TRANSFORM_STAMPED:
        so, fr = _header(w)
        body(so, fr, w.string(), 7)
    elif t == TF_MESSAGE:
        for _ in range(w.count(10_000, "TFMessage transform")):
            so, fr = _header(w)
            body(so, fr, w.string(), 7)
    elif t == ODOMETRY:
        so, fr = _header(w)
        lay.odom_child = w.string()
        body(so, fr, "", 7)
        w.skip(8, 36 + 6 + 36)
    elif t == RIGID_BODIES:
        so, fr = _header(w)
        w.skip(4)  # frame_number
        for _ in range(w.count(10_000, "rigid body")):
            name = w.string()
            for _m in range(w.count(100_000, "marker")):
                w.skip(1)  # id_type
                w.skip(4)  # marker_index
                w.string()  # marker_name
                w.skip(8, 3)  # translation
            body(so, fr, name, 7)
    elif t == WRENCH_STAMPED:
        so, fr = _header(w)
        body(so, fr, "", 6)
        lay.n_values = 6
    elif t == WRENCH:
        body(-1, "", "", 6)
        lay.n_values = 6
    else:
        raise LayoutError(f"no layout for {type_name}")
    # trailing bytes are allowed only as (zero) alignment padding (CDR)
    if w.pos != len(data) and (ros1 or len(data) - w.pos >= 8 or any(data[w.pos :])):
        raise LayoutError("unexpected trailing bytes")
    lay.structure = w.structure
    return lay
