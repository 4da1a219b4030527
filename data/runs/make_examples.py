"""Regenerate the example recordings of this folder (deterministic: fixed seeds).

Run from the repository root: ``python data/runs/make_examples.py`` (or give another output
folder: ``python data/runs/make_examples.py OUT``; ``tests/test_twin.py`` checks that the
files it writes are byte for byte the bundled ones).
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any

from dockfit.params import Params, load_params_toml
from dockfit.twin.csv_writer import write_csv_run
from dockfit.twin.mcap_writer import write_mcap
from dockfit.twin.recording import ApproachConfig, ForceSensorConfig, MocapConfig, make_twin
from dockfit.twin.topics import TOPIC_CHASER, TOPIC_TARGET, TOPIC_WRENCH

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

#: The bundled files (and folders) :func:`main` writes.
FILES = (
    "A3_passive.mcap",
    "A3_passive.truth.json",
    "A3_passive_csv",
    "A3_passive_bag",
    "C2_drift_tf.mcap",
    "C2_drift_tf.truth.json",
)


def main(out: Path = HERE) -> None:
    """Write every example recording into ``out`` (this folder by default)."""
    a = load_params_toml(ROOT / "data/paper/spring_A.toml")
    mocap, ft = MocapConfig(rate_hz=480), ForceSensorConfig(rate_hz=1000)
    # paper case A-3: spring A as identified from the paper's campaign (k_cp = 130 N/m,
    # physical pretension 0.81 mm, b_c = 2.98 N s/m), u_rel_0 = 38 mm/s
    tw = make_twin(
        a,
        0.038,
        seed=3,
        mode="passive",
        mocap=mocap,
        ft=ft,
        approach=ApproachConfig(duration_s=11.0),
    )
    write_mcap(tw, out / "A3_passive.mcap")
    write_csv_run(tw, out / "A3_passive_csv", wrench_format="ati")
    write_bag(tw, out / "A3_passive_bag")
    # paper case C-2 (k_cp = 270 N/m, 2 mm pretension assumed), 25 mm/s, Target drifting
    # at 1 mm/s, both bodies on /tf (tf2_msgs/msg/TFMessage)
    c = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=270.0, p=0.002, d_dc=0.0103, t_d=1.5)
    tw = make_twin(
        c,
        0.025,
        seed=4,
        mode="passive",
        mocap=mocap,
        ft=ft,
        approach=ApproachConfig(duration_s=11.0, target_drift_mps=0.001),
    )
    write_mcap(tw, out / "C2_drift_tf.mcap", pose_format="tf")


def write_bag(tw: Any, folder: Path) -> None:
    """The run as ``ros2 bag record`` (Jazzy) would leave it: a rosbag2 bag folder with
    mcap storage (zstd chunks), written by rosbags' Writer, the parameters in
    ``custom_data`` (``dockfit.<key>``), and a ``/tf_static`` frame beside the topics."""
    import numpy as np
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    from dockfit.twin import _cdr_encode

    store = get_typestore(Stores.ROS2_JAZZY)
    streams: list[tuple[str, str, list[int], list[bytes]]] = []
    for s, topic in ((tw.chaser, TOPIC_CHASER), (tw.target, TOPIC_TARGET)):
        msgs = _cdr_encode.encode_pose_stamped(s.t_ns, s.position_m, s.quat_wxyz, s.frame_id)
        streams.append((topic, "geometry_msgs/msg/PoseStamped", s.log_ns.tolist(), msgs))
    w = tw.wrench
    msgs = _cdr_encode.encode_wrench_stamped(w.t_ns, w.force_n, w.torque_nm, w.frame_id)
    streams.append((TOPIC_WRENCH, "geometry_msgs/msg/WrenchStamped", w.log_ns.tolist(), msgs))
    t0 = int(w.t_ns[0])
    tip = _cdr_encode.encode_tf_message(
        [np.array([t0])], [np.array([[0.3, 0.0, 0.0]])], [None], "chaser", ["chaser_probe_tip"]
    )
    streams.append(("/tf_static", "tf2_msgs/msg/TFMessage", [t0], tip))
    rows = sorted((lg, k, i) for k, st in enumerate(streams) for i, lg in enumerate(st[2]))
    if folder.exists():
        shutil.rmtree(folder)
    wr = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    wr.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    for k, v in tw.params.known().items():
        wr.set_custom_data(f"dockfit.{k}", repr(float(v)))
    wr.open()
    conns = [wr.add_connection(t, ty, typestore=store) for t, ty, _l, _m in streams]
    for lg, k, i in rows:
        wr.write(conns[k], lg, streams[k][3][i])
    wr.close()


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
