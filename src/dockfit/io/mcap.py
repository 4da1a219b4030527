"""MCAP loader: ROS 2 CDR and foxglove (JSON / protobuf) poses, the F/T wrench, parameters.

:func:`open_mcap` finds the Chaser and Target pose sources and the wrench topic, decodes
only those channels (bulk numpy path for fixed-layout CDR, general decoders otherwise, see
:mod:`dockfit.io._mcap_fast`), reads the ``dockfit.experiment`` metadata record into
:class:`~dockfit.params.Params` and cleans the series (:mod:`dockfit.io._clean`).

Pose sources
------------
``PoseStamped`` and ``foxglove.PoseInFrame`` channels are one source each, named by their
topic. ``TransformStamped``, ``tf2_msgs/msg/TFMessage`` and ``foxglove.FrameTransform(s)``
channels give one source per ``child_frame_id``, named ``TOPIC:CHILD`` when the topic
carries several. Without flags, the Chaser (Target) is the one source whose topic or
child frame contains ``"chaser"`` (``"target"``), any case; the wrench is the one
``WrenchStamped`` topic. A flag may name a topic, ``TOPIC:CHILD`` or a child frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dockfit.errors import FormatError, InputError, TopicError
from dockfit.io import _mcap_fast as fast
from dockfit.io._clean import clean_pose, clean_wrench
from dockfit.io.recording import PoseSeries, Recording, WrenchSeries
from dockfit.params import Params, parse_params_mapping

__all__ = ["METADATA_NAME", "PoseSource", "list_sources", "open_mcap"]

#: Name of the MCAP metadata record holding the experiment parameters.
METADATA_NAME = "dockfit.experiment"


@dataclass(frozen=True)
class PoseSource:
    """One body's pose stream in a recording.

    Attributes
    ----------
    channel_id : int
        MCAP channel id.
    topic : str
        Channel topic.
    type_name : str
        Message type.
    kind : str
        ``"pose"``, ``"transform"`` or ``"tf"``.
    child : str
        ``child_frame_id`` selecting the body ("" for pose types).
    label : str
        ``topic`` or ``topic:child`` when the topic carries several bodies.
    """

    channel_id: int
    topic: str
    type_name: str
    kind: str
    child: str
    label: str

    def text(self) -> str:
        """Return the lower-cased text that topic detection matches against.

        Returns
        -------
        str
            Topic and child frame.
        """
        return f"{self.topic} {self.child}".lower()


def _sources(
    f: Any, cat: fast.Catalog, name: str
) -> tuple[list[PoseSource], list[fast.ChannelInfo]]:
    poses: list[PoseSource] = []
    wrenches: list[fast.ChannelInfo] = []
    for ch in sorted(cat.channels.values(), key=lambda c: c.id):
        t = ch.type_name
        if t in fast.WRENCH_KINDS:
            wrenches.append(ch)
            continue
        kind = fast.POSE_KINDS.get(t)
        if kind is None:
            continue
        if kind == "pose":
            poses.append(PoseSource(ch.id, ch.topic, t, kind, "", ch.topic))
            continue
        children = fast.peek_children(f, cat, name, ch, kind)
        if not children:
            continue
        for c in children:
            label = ch.topic if len(children) == 1 else f"{ch.topic}:{c}"
            poses.append(PoseSource(ch.id, ch.topic, t, kind, c, label))
    return poses, wrenches


def list_sources(path: str | os.PathLike[str]) -> dict[str, list[str]]:
    """List the pose sources and wrench topics of an MCAP file (for messages and tools).

    Parameters
    ----------
    path : path-like
        The MCAP file.

    Returns
    -------
    dict
        ``{"poses": [labels], "wrench": [topics]}``.
    """
    p = Path(path)
    with _open(p) as f:
        cat = fast.read_catalog(f, p.stat().st_size, p.name)
        poses, wrenches = _sources(f, cat, p.name)
    return {"poses": [s.label for s in poses], "wrench": [w.topic for w in wrenches]}


def _open(p: Path) -> Any:
    try:
        return p.open("rb")
    except FileNotFoundError:
        raise InputError(f"recording {str(p)!r} does not exist; check the path") from None
    except IsADirectoryError:
        raise InputError(f"{str(p)!r} is a folder; give an MCAP file") from None
    except OSError as exc:
        raise InputError(f"cannot read {str(p)!r}: {exc.strerror or exc}") from None


def _names(srcs: list[PoseSource]) -> str:
    return ", ".join(repr(s.label) for s in srcs) or "none"


def _pick_pose(flag: str | None, role: str, srcs: list[PoseSource], name: str) -> PoseSource:
    opt = f"--{role}-topic"
    if flag is None:
        hits = [s for s in srcs if role in s.text()]
        if len(hits) == 1:
            return hits[0]
        if not srcs:
            raise TopicError(
                f"{name}: no pose topics (PoseStamped, TransformStamped, TFMessage, "
                "foxglove PoseInFrame/FrameTransform) found; is this a testbed recording?"
            )
        if not hits:
            raise TopicError(
                f"{name}: no pose topic names the {role}; pose topics are {_names(srcs)}: "
                f"choose one with {opt}"
            )
        raise TopicError(
            f"{name}: several pose topics could be the {role} ({_names(hits)}); choose one "
            f"with {opt}"
        )
    exact = [s for s in srcs if flag in (s.label, s.topic)]
    if ":" in flag and not exact:
        topic, _, child = flag.rpartition(":")
        exact = [s for s in srcs if s.topic == topic and s.child == child]
    if len(exact) > 1:
        narrowed = [s for s in exact if role in s.child.lower()]
        if len(narrowed) == 1:
            return narrowed[0]
        raise TopicError(
            f"{name}: topic {flag!r} carries several bodies ({_names(exact)}); give "
            f"{opt} TOPIC:CHILD"
        )
    if len(exact) == 1:
        return exact[0]
    by_child = [s for s in srcs if s.child and s.child == flag]
    if len(by_child) == 1:
        return by_child[0]
    raise TopicError(
        f"{name}: {opt} {flag!r} is not a pose topic of this file; pose topics are {_names(srcs)}"
    )


def _pick_wrench(
    flag: str | None, chans: list[fast.ChannelInfo], cat: fast.Catalog, name: str
) -> fast.ChannelInfo:
    names = ", ".join(repr(c.topic) for c in chans) or "none"
    if flag is not None:
        hit = [c for c in chans if c.topic == flag]
        if hit:
            return hit[0]
        other = [c for c in cat.channels.values() if c.topic == flag]
        if other:
            raise TopicError(
                f"{name}: topic {flag!r} has type {other[0].type_name!r}, not "
                f"geometry_msgs/msg/WrenchStamped; wrench topics are {names}"
            )
        raise TopicError(f"{name}: no topic {flag!r}; wrench topics are {names}")
    if len(chans) == 1:
        return chans[0]
    if not chans:
        raise TopicError(
            f"{name}: no geometry_msgs/msg/WrenchStamped topic found; the F/T sensor trace "
            "is needed (give --wrench-topic if it is there under another type)"
        )
    raise TopicError(f"{name}: several wrench topics ({names}); choose one with --wrench-topic")


def _params_from_metadata(cat: fast.Catalog, name: str) -> Params:
    params = Params()
    for mname, data in cat.metadata:
        if mname == METADATA_NAME:
            p, _ = parse_params_mapping(data, f"{name} metadata {METADATA_NAME!r}")
            params = params.merged(p)
    return params


def _capacity(cat: fast.Catalog, channel_id: int) -> int:
    """Rows to preallocate: the Statistics count, bounded by what the file could hold
    (a garbled count must not allocate gigabytes; the arrays grow if needed)."""
    return max(16, min(cat.message_counts.get(channel_id, 0), max(1024, cat.size // 8)))


def _stamps(
    t: np.ndarray[Any, Any], log: np.ndarray[Any, Any], what: str, warnings: list[str]
) -> np.ndarray[Any, Any]:
    if t.size and not t.any():
        warnings.append(f"{what}: header stamps are all zero; used the log time instead")
        return log.copy()
    return t


def open_mcap(
    path: str | os.PathLike[str],
    *,
    chaser_topic: str | None = None,
    target_topic: str | None = None,
    wrench_topic: str | None = None,
    fast_path: bool = True,
) -> Recording:
    """Load a testbed recording from an MCAP file.

    Parameters
    ----------
    path : path-like
        The MCAP file.
    chaser_topic, target_topic : str, optional
        Pose source of each body: a topic, ``TOPIC:CHILD`` or a child frame id; found
        from the names when not given.
    wrench_topic : str, optional
        The ``WrenchStamped`` topic; the only one when not given.
    fast_path : bool, optional
        Decode fixed-layout CDR in bulk (default). ``False`` forces the general
        per-message decoders (for testing).

    Returns
    -------
    Recording
        Header-stamped poses (m) and wrench (N, N·m), the embedded parameters and warnings.

    Raises
    ------
    FormatError
        If the file is not MCAP, or nothing readable is left of it.
    TopicError
        If a needed topic is missing or ambiguous.
    InputError
        If a series is empty or implausible after cleaning.
    """
    p = Path(path)
    name = p.name
    with _open(p) as f:
        size = os.fstat(f.fileno()).st_size
        cat = fast.read_catalog(f, size, name)
        if not cat.channels:
            raise FormatError(
                f"{name}: no readable channels in this MCAP file (corrupt or empty); "
                "re-export the recording"
            )
        poses, wrenches = _sources(f, cat, name)
        chaser = _pick_pose(chaser_topic, "chaser", poses, name)
        target = _pick_pose(target_topic, "target", poses, name)
        if chaser == target:
            raise TopicError(
                f"{name}: the Chaser and the Target would both be {chaser.label!r}; "
                "give --chaser-topic and --target-topic"
            )
        wrench = _pick_wrench(wrench_topic, wrenches, cat, name)
        decoders: dict[int, fast.ChannelDecoder] = {}
        for src in (chaser, target):
            d = decoders.get(src.channel_id)
            if d is None:
                ch = cat.channels[src.channel_id]
                d = fast.ChannelDecoder(
                    ch,
                    src.kind,
                    set() if src.kind != "pose" else None,
                    _capacity(cat, ch.id),
                    fast=fast_path,
                )
                decoders[src.channel_id] = d
            if d.children is not None:
                d.children.add(src.child)
        decoders[wrench.id] = fast.ChannelDecoder(
            wrench, "wrench", None, _capacity(cat, wrench.id), fast=fast_path
        )
        fast.decode_channels(f, cat, name, decoders)
    warnings: list[str] = list(dict.fromkeys(cat.warnings))
    cat.skipped_chunks = sum("skipped a corrupt chunk" in w for w in warnings)
    for d in decoders.values():
        if d.generic_error:
            warnings.append(d.generic_error)
        if d.n_bad:
            warnings.append(f"{name}: {d.n_bad} undecodable message(s) on {d.ch.topic!r} skipped")

    def pose_of(src: PoseSource, role: str) -> PoseSeries:
        # take the arrays out of the decoder so that only the cleaned copies survive
        body = decoders[src.channel_id].bodies.pop(src.child, None)
        if body is None or body.n == 0:
            raise FormatError(
                f"{name}: no readable {role} poses on {src.label!r}"
                + (" (corrupt chunks were skipped)" if cat.skipped_chunks else "")
                + "; re-export the recording"
            )
        t, log, (pos, quat) = body.trimmed()
        t = _stamps(t, log, role, warnings)
        raw = PoseSeries(
            t_ns=t,
            position_m=pos,
            quat_wxyz=quat,
            log_ns=log,
            topic=src.label,
            frame_id=body.frame_id,
        )
        return clean_pose(raw, role, warnings)

    c_series = pose_of(chaser, "chaser")
    t_series = pose_of(target, "target")
    wbody = decoders[wrench.id].bodies.pop("", None)
    if wbody is None or wbody.n == 0:
        raise FormatError(
            f"{name}: no readable wrench samples on {wrench.topic!r}"
            + (" (corrupt chunks were skipped)" if cat.skipped_chunks else "")
            + "; re-export the recording"
        )
    wt, wlog, (force, torque) = wbody.trimmed()
    wt = _stamps(wt, wlog, "wrench", warnings)
    w_series = clean_wrench(
        WrenchSeries(
            t_ns=wt,
            force_n=force,
            torque_nm=torque,
            log_ns=wlog,
            topic=wrench.topic,
            frame_id=wbody.frame_id,
        ),
        "wrench",
        warnings,
    )
    params = _params_from_metadata(cat, name)
    meta: dict[str, Any] = {
        "format": "mcap",
        "profile": cat.profile,
        "library": cat.library,
        "indexed": cat.indexed,
        "topics": {"chaser": chaser.label, "target": target.label, "wrench": wrench.topic},
        "types": {
            "chaser": chaser.type_name,
            "target": target.type_name,
            "wrench": wrench.type_name,
        },
        "decoded": {
            d.ch.topic: {"fast": d.n_fast, "general": d.n_generic} for d in decoders.values()
        },
        "skipped_chunks": cat.skipped_chunks,
        "pose_units": "m",
    }
    return Recording(
        chaser=c_series,
        target=t_series,
        wrench=w_series,
        params=params,
        source=str(p),
        warnings=warnings,
        meta=meta,
    )
