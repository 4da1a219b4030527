"""Bulk CDR encoders of the layouts :mod:`dockfit.io._cdr` reads (the testbed twin's writers).

Each encoder builds one message template (encapsulation header, frame ids, XCDR1 padding)
and writes the stamps and float64 values of all rows into copies of it with numpy, so a
whole series is serialised at once. The type names and ``.msg`` definitions stay with the
readers in :mod:`dockfit.io._cdr`.
"""

from __future__ import annotations

import struct

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "encode_pose_stamped",
    "encode_tf_message",
    "encode_transform_stamped",
    "encode_wrench_stamped",
]


def _cdr_string(s: str) -> bytes:
    b = s.encode("utf-8") + b"\x00"
    return struct.pack("<I", len(b)) + b


def _pad_to(buf: bytearray, n: int) -> None:
    rel = len(buf) - 4
    buf.extend(b"\x00" * ((-rel) % n))


def _encode_blocks(
    bodies: list[tuple[str, str | None]],
    t_ns: list[NDArray[np.int64]],
    vals: list[NDArray[np.float64]],
    seq_count: bool,
) -> list[bytes]:
    """Encode messages with one header/(child)/float64-block per body, fixed layout."""
    tmpl = bytearray(b"\x00\x01\x00\x00")
    if seq_count:
        tmpl.extend(struct.pack("<I", len(bodies)))
    stamp_offs: list[int] = []
    val_offs: list[int] = []
    for frame_id, child in bodies:
        _pad_to(tmpl, 4)
        stamp_offs.append(len(tmpl))
        tmpl.extend(b"\x00" * 8)
        tmpl.extend(_cdr_string(frame_id))
        if child is not None:
            _pad_to(tmpl, 4)
            tmpl.extend(_cdr_string(child))
        _pad_to(tmpl, 8)
        val_offs.append(len(tmpl))
        tmpl.extend(b"\x00" * 8 * vals[len(val_offs) - 1].shape[1])
    n = int(t_ns[0].shape[0])
    size = len(tmpl)
    out = np.tile(np.frombuffer(bytes(tmpl), dtype=np.uint8), (n, 1))
    for so, vo, t, v in zip(stamp_offs, val_offs, t_ns, vals, strict=True):
        t = np.asarray(t, dtype=np.int64)
        sec = np.floor_divide(t, 1_000_000_000).astype("<i4")
        nsec = (t - sec.astype(np.int64) * 1_000_000_000).astype("<u4")
        out[:, so : so + 4] = sec.view(np.uint8).reshape(n, 4)
        out[:, so + 4 : so + 8] = nsec.view(np.uint8).reshape(n, 4)
        vv = np.ascontiguousarray(v, dtype="<f8")
        out[:, vo : vo + vv.shape[1] * 8] = vv.view(np.uint8).reshape(n, vv.shape[1] * 8)
    flat = out.tobytes()
    return [flat[i * size : (i + 1) * size] for i in range(n)]


def _pose_block(
    position_m: NDArray[np.float64], quat_wxyz: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    n = position_m.shape[0]
    q = np.zeros((n, 4)) if quat_wxyz is None else np.asarray(quat_wxyz, dtype=float)
    if quat_wxyz is None:
        q[:, 0] = 1.0
    return np.column_stack([position_m, q[:, 1], q[:, 2], q[:, 3], q[:, 0]])


def encode_pose_stamped(
    t_ns: NDArray[np.int64],
    position_m: NDArray[np.float64],
    quat_wxyz: NDArray[np.float64] | None,
    frame_id: str,
) -> list[bytes]:
    """Serialise PoseStamped messages in bulk (little-endian CDR).

    Parameters
    ----------
    t_ns : ndarray of int64, shape (n,)
        Header stamps, ns.
    position_m : ndarray, shape (n, 3)
        Positions, m.
    quat_wxyz : ndarray, shape (n, 4), or None
        Orientations ``(w, x, y, z)``; identity when None.
    frame_id : str
        ``header.frame_id``.

    Returns
    -------
    list of bytes
        One serialised message per row.
    """
    return _encode_blocks(
        [(frame_id, None)], [t_ns], [_pose_block(position_m, quat_wxyz)], seq_count=False
    )


def encode_transform_stamped(
    t_ns: NDArray[np.int64],
    position_m: NDArray[np.float64],
    quat_wxyz: NDArray[np.float64] | None,
    frame_id: str,
    child_frame_id: str,
) -> list[bytes]:
    """Serialise TransformStamped messages in bulk (little-endian CDR).

    Parameters
    ----------
    t_ns : ndarray of int64, shape (n,)
        Header stamps, ns.
    position_m : ndarray, shape (n, 3)
        Translations, m.
    quat_wxyz : ndarray, shape (n, 4), or None
        Rotations ``(w, x, y, z)``; identity when None.
    frame_id, child_frame_id : str
        Parent and child frames.

    Returns
    -------
    list of bytes
        One serialised message per row.
    """
    return _encode_blocks(
        [(frame_id, child_frame_id)],
        [t_ns],
        [_pose_block(position_m, quat_wxyz)],
        seq_count=False,
    )


def encode_tf_message(
    t_ns: list[NDArray[np.int64]],
    position_m: list[NDArray[np.float64]],
    quat_wxyz: list[NDArray[np.float64] | None],
    frame_id: str,
    child_frame_ids: list[str],
) -> list[bytes]:
    """Serialise TFMessage messages holding one transform per body, in bulk.

    Parameters
    ----------
    t_ns : list of ndarray of int64
        Header stamps of each body's transform, all of the same length n.
    position_m : list of ndarray, shape (n, 3)
        Translations, m.
    quat_wxyz : list of ndarray or None
        Rotations ``(w, x, y, z)``.
    frame_id : str
        Parent frame.
    child_frame_ids : list of str
        One child frame per body.

    Returns
    -------
    list of bytes
        One serialised TFMessage per row.
    """
    return _encode_blocks(
        [(frame_id, c) for c in child_frame_ids],
        t_ns,
        [_pose_block(p, q) for p, q in zip(position_m, quat_wxyz, strict=True)],
        seq_count=True,
    )


def encode_wrench_stamped(
    t_ns: NDArray[np.int64],
    force_n: NDArray[np.float64],
    torque_nm: NDArray[np.float64],
    frame_id: str,
) -> list[bytes]:
    """Serialise WrenchStamped messages in bulk (little-endian CDR).

    Parameters
    ----------
    t_ns : ndarray of int64, shape (n,)
        Header stamps, ns.
    force_n, torque_nm : ndarray, shape (n, 3)
        Force (N) and torque (N·m).
    frame_id : str
        Sensor frame.

    Returns
    -------
    list of bytes
        One serialised message per row.
    """
    return _encode_blocks(
        [(frame_id, None)], [t_ns], [np.column_stack([force_n, torque_nm])], seq_count=False
    )
