"""Twin runs analysed in memory: the truth and ``analyze``'s JSON object side by side."""

from __future__ import annotations

from typing import Any

from dockfit.analysis import analyze
from dockfit.io.recording import Recording
from dockfit.params import Params
from dockfit.twin.recording import ApproachConfig, MocapConfig, TouchConfig, make_twin


def analyze_twin(
    params: Params,
    u0: float = 0.03,
    *,
    seed: int = 3,
    rate: float = 960.0,
    noise: float = 0.3e-3,
    acc: tuple[float, float] = (0.0, 0.0),
    drag: float = 0.0,
    touches: tuple[TouchConfig, ...] = (),
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A 14 s testbed twin with these settings, analysed: ``(truth, analyze(...).to_dict())``."""
    tw = make_twin(
        params,
        u0,
        seed=seed,
        mocap=MocapConfig(rate_hz=rate, noise_m=noise),
        approach=ApproachConfig(
            duration_s=14.0, table_accel_mps2=acc, drag_per_s=drag, touches=tuple(touches)
        ),
    )
    rec = Recording(chaser=tw.chaser, target=tw.target, wrench=tw.wrench, params=tw.params)
    return tw.truth, analyze(rec).to_dict()
