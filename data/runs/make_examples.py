"""Regenerate the example recordings of this folder (deterministic: fixed seeds).

Run from the repository root: ``python data/runs/make_examples.py``.
"""

from __future__ import annotations

from pathlib import Path

from dockfit.params import Params, load_params_toml
from dockfit.sim.twin import make_twin, write_csv_run, write_mcap

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def main() -> None:
    a = load_params_toml(ROOT / "data/paper/spring_A.toml")
    # paper case A-3: k_cp = 130 N/m with 2 mm pretension, u_rel_0 = 38 mm/s
    tw = make_twin(a, 0.038, seed=3, mode="passive", duration_s=11.0, mocap_hz=480, ft_hz=1000)
    write_mcap(tw, HERE / "A3_passive.mcap")
    write_csv_run(tw, HERE / "A3_passive_csv", wrench_format="ati")
    # paper case C-2 (k_cp = 270 N/m, 2 mm pretension assumed), 25 mm/s, Target drifting
    # at 1 mm/s, both bodies on /tf (tf2_msgs/msg/TFMessage)
    c = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=270.0, p=0.002, d_dc=0.0103, t_d=1.5)
    tw = make_twin(
        c,
        0.025,
        seed=4,
        mode="passive",
        duration_s=11.0,
        mocap_hz=480,
        ft_hz=1000,
        target_drift_mps=0.001,
    )
    write_mcap(tw, HERE / "C2_drift_tf.mcap", pose_format="tf")


if __name__ == "__main__":
    main()
