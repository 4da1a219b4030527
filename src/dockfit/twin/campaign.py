"""Twin campaigns: sets of impacts with known truth, for testing identification.

Two kinds, both of the passive pretensioned spring that ``dockfit simulate --mode passive``
solves:

* :func:`make_twin_campaign`: a campaign *table* (as a campaign CSV would give), each row the
  simulator's (or the slow-mode closed form's) ``t_imp``, ``u_rel_f`` and ``t_tot`` plus
  Gaussian noise of stated size, with the noise as the ``*_stderr`` columns;
* :func:`record_twin_campaign`: a campaign *manifest* of MCAP recordings made by the testbed
  twin (:func:`dockfit.twin.recording.make_twin` and :func:`dockfit.twin.mcap_writer.write_mcap`,
  what ``dockfit simulate --record`` writes), to be analysed run by run like a lab's. The truth
  (``p``, ``b_c``) is kept out of the recordings' embedded parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dockfit import theory as T  # noqa: N812

if TYPE_CHECKING:  # pragma: no cover
    from dockfit.campaign import Campaign

__all__ = [
    "PAPER_DESIGN",
    "TwinCampaign",
    "make_twin_campaign",
    "random_design",
    "record_twin_campaign",
]

#: The paper's campaign design: (case, m_c, m_t, k_cp, u_rel_0).
PAPER_DESIGN: tuple[tuple[str, float, float, float, float], ...] = (
    ("A-1", 23.0, 15.1, 130.0, 0.019),
    ("A-2", 23.0, 15.1, 130.0, 0.025),
    ("A-3", 23.0, 15.1, 130.0, 0.038),
    ("B-1", 23.0, 15.1, 220.0, 0.015),
    ("B-2", 23.0, 15.1, 220.0, 0.018),
    ("B-3", 23.0, 15.1, 220.0, 0.038),
    ("C-1", 23.0, 15.1, 270.0, 0.016),
    ("C-2", 23.0, 15.1, 270.0, 0.025),
    ("C-3", 23.0, 15.1, 270.0, 0.029),
    ("D", 19.2, 15.1, 220.0, 0.022),
    ("E", 23.0, 17.15, 220.0, 0.018),
)

Design = Sequence[tuple[str, float, float, float, float]]


def _truth(
    m_c: float,
    m_t: float,
    m_pt: float,
    k_cp: float,
    u0: float,
    p: float,
    b_c: float,
    *,
    simulator: bool,
    contact: Mapping[str, float],
    f_cp: float = 0.0,
) -> tuple[float, float]:
    if simulator:
        from dockfit.params import Params
        from dockfit.sim.single import simulate

        fr = {"f_cp": f_cp} if f_cp > 0 else {}
        prm = Params(m_c=m_c, m_t=m_t, m_pt=m_pt, k_cp=k_cp, p=p, b_c=b_c, **fr, **contact)
        r = simulate(prm, u0, mode="passive", dense=False)
        return float(r.t_imp), float(r.u_rel_f)
    mu = float(T.slow_mode_mass(m_c, m_t, m_pt))
    imp = T.pretensioned_spring_impact(k_cp, p, b_c, u0, mu, f_cp)
    return float(imp.t_imp), float(imp.u_rel_f)


def make_twin_campaign(
    *,
    p: Mapping[float, float],
    b_c: Mapping[float, float],
    d_dc: float,
    seed: int = 0,
    design: Design = PAPER_DESIGN,
    m_pt: float = 0.003,
    sigma_t_imp: float = 0.01,
    sigma_u_rel_f: float = 0.0005,
    sigma_t_tot: float = 0.02,
    with_stderr: bool = True,
    outliers: Mapping[str, float] | None = None,
    simulator: bool = True,
    contact: Mapping[str, float] | None = None,
    f_cp: Mapping[float, float] | None = None,
) -> Campaign:
    """A campaign table with known truth: the passive pretensioned spring plus Gaussian noise.

    Parameters
    ----------
    p : mapping
        True pretension per spring ``{k_cp: p}``, m.
    b_c : mapping
        True probe damping per spring ``{k_cp: b_c}``, N·s/m.
    d_dc : float
        True cavity length, m.
    seed : int, optional
        Random seed.
    design : sequence, optional
        ``(case, m_c, m_t, k_cp, u_rel_0)`` rows (default the paper's 11 cases).
    m_pt : float, optional
        Probe-tip mass, kg.
    sigma_t_imp, sigma_u_rel_f, sigma_t_tot : float, optional
        One-sigma noise of the measured columns (s, m/s, s).
    with_stderr : bool, optional
        Write the ``*_stderr`` columns (the true sigmas).
    outliers : mapping, optional
        ``{case: factor}``: multiply that case's measured ``t_imp`` by ``factor``.
    simulator : bool, optional
        Use :func:`dockfit.sim.simulate` (passive mode; default) instead of the slow-mode
        closed form :func:`dockfit.theory.pretensioned_spring_impact`.
    contact : mapping, optional
        Contact parameters for the simulator (``k_i``, ``b_i`` or ``b_i_frac``); default
        ``simulate``'s defaults (not written to the table).
    f_cp : mapping, optional
        True Coulomb friction of the probe's guide per spring ``{k_cp: f_cp}``, N (default
        none).

    Returns
    -------
    Campaign
        The noisy campaign (no ``p``, ``b_c`` or ``k_c`` columns: to be identified).
    """
    from dockfit.campaign import campaign_from_rows

    rng = np.random.default_rng(seed)
    rows = []
    for case, m_c, m_t, k_cp, u0 in design:
        t_imp, uf = _truth(
            m_c, m_t, m_pt, k_cp, u0, p[k_cp], b_c[k_cp], simulator=simulator,
            contact=dict(contact or {}), f_cp=float((f_cp or {}).get(k_cp, 0.0)),
        )  # fmt: skip
        t_tot = float(T.total_time(T.entering_time(d_dc, u0), t_imp, T.exiting_time(d_dc, uf)))
        row: dict[str, Any] = {
            "case": case,
            "m_c": m_c,
            "m_t": m_t,
            "m_pt": m_pt,
            "k_cp": k_cp,
            "u_rel_0": u0,
            "t_imp": t_imp + rng.normal(0, sigma_t_imp),
            "u_rel_f": uf + rng.normal(0, sigma_u_rel_f),
            "t_tot": t_tot + rng.normal(0, sigma_t_tot),
            "t_d": 1.5,
        }
        if outliers and case in outliers:
            row["t_imp"] *= outliers[case]
        if with_stderr:
            row.update(
                t_imp_stderr=sigma_t_imp, u_rel_f_stderr=sigma_u_rel_f, t_tot_stderr=sigma_t_tot
            )
        rows.append(row)
    return campaign_from_rows(rows, source="twin campaign")


def random_design(
    rng: np.random.Generator,
    *,
    n_springs: int = 2,
    speeds: int = 3,
    k_cp: tuple[float, float] = (100.0, 400.0),
    u0: tuple[float, float] = (0.010, 0.050),
    p: tuple[float, float] = (0.0, 0.003),
    p_zero_fraction: float = 0.15,
    b_c: tuple[float, float] = (0.5, 6.0),
    m_c: float = 23.0,
    m_t: float = 15.1,
) -> tuple[list[tuple[str, float, float, float, float]], dict[float, float], dict[float, float]]:
    """A random campaign design and truth across the identification's parameter range.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random source.
    n_springs, speeds : int, optional
        Springs, and closing speeds per spring.
    k_cp, u0, p, b_c : (float, float), optional
        Uniform ranges (N/m, m/s, m, N·s/m).
    p_zero_fraction : float, optional
        Probability that a spring has no pretension at all.
    m_c, m_t : float, optional
        Masses, kg.

    Returns
    -------
    design : list of (case, m_c, m_t, k_cp, u0)
        The rows.
    p_true, b_c_true : dict
        ``{k_cp: value}``.
    """
    design = []
    p_true: dict[float, float] = {}
    b_true: dict[float, float] = {}
    for s in range(n_springs):
        k = round(float(rng.uniform(*k_cp)), 3)
        while k in p_true:
            k += 1.0
        p_true[k] = 0.0 if rng.uniform() < p_zero_fraction else float(rng.uniform(*p))
        b_true[k] = float(rng.uniform(*b_c))
        us = np.sort(rng.uniform(*u0, size=speeds))
        for j, u in enumerate(us):
            design.append((f"{chr(65 + s)}-{j + 1}", m_c, m_t, k, round(float(u), 6)))
    return design, p_true, b_true


@dataclass
class TwinCampaign:
    """A recorded twin campaign.

    Attributes
    ----------
    manifest : Path
        The campaign manifest TOML (load it with :func:`dockfit.pipeline.manifest.load_campaign`).
    p, b_c : dict
        True pretension (m) and probe damping (N·s/m) per spring ``k_cp``.
    d_dc : float
        True cavity length, m.
    truth : dict
        Per case, the twin's truth (``t_imp``, ``u_rel_f``, ... as in the analyze JSON).
    """

    manifest: Path
    p: dict[float, float]
    b_c: dict[float, float]
    d_dc: float
    truth: dict[str, dict[str, Any]] = field(default_factory=dict)


def record_twin_campaign(
    folder: str | Path,
    *,
    design: Design,
    p: Mapping[float, float],
    b_c: Mapping[float, float],
    d_dc: float = 0.0103,
    t_d: float = 1.5,
    m_pt: float = 0.003,
    seed: int = 0,
    f_cp: Mapping[float, float] | None = None,
    **twin_options: Any,
) -> TwinCampaign:
    """Record a campaign with the testbed twin: one MCAP per case and a campaign manifest.

    Each case is ``make_twin(params, u0, mode="passive")`` written by ``write_mcap`` (what
    ``dockfit simulate --mode passive --record`` does); the embedded parameters are those a lab
    knows (``m_c, m_t, m_pt, k_cp, d_dc, t_d``), not the truth ``p``, ``b_c``.

    Parameters
    ----------
    folder : str or Path
        Output folder (created).
    design : sequence
        ``(case, m_c, m_t, k_cp, u_rel_0)`` rows.
    p, b_c : mapping
        True pretension (m) and probe damping (N·s/m) per spring ``k_cp``.
    d_dc : float, optional
        True cavity length, m (embedded: ``analyze`` computes ``t_tot`` with it).
    t_d : float, optional
        Required docking time, s.
    m_pt : float, optional
        Probe-tip mass, kg.
    seed : int, optional
        Seed of the first run (the others follow).
    f_cp : mapping, optional
        True Coulomb friction of the probe's guide per spring ``k_cp``, N (default none).
    **twin_options
        Further keyword arguments of :func:`dockfit.twin.recording.make_twin` (its settings:
        ``mocap``, ``ft``, ``frame``, ``approach``).

    Returns
    -------
    TwinCampaign
        The manifest path and the truth.
    """
    from dockfit._atomic import atomic_write_text
    from dockfit.params import Params
    from dockfit.twin.mcap_writer import write_mcap
    from dockfit.twin.recording import make_twin

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    truth: dict[str, dict[str, Any]] = {}
    for i, (case, m_c, m_t, k_cp, u0) in enumerate(design):
        known = {"m_c": m_c, "m_t": m_t, "m_pt": m_pt, "k_cp": k_cp, "d_dc": d_dc, "t_d": t_d}
        fr = float((f_cp or {}).get(k_cp, 0.0))
        prm = Params(**known, p=p[k_cp], b_c=b_c[k_cp], f_cp=fr if fr > 0 else None)
        twin = make_twin(prm, u0, seed=seed + i, mode="passive", **twin_options)
        twin.params = Params(**known)
        name = f"run_{i:03d}.mcap"
        write_mcap(twin, out / name)
        truth[case] = dict(twin.truth)
        lines += ["[[run]]", f'case = "{case}"', f'file = "{name}"', ""]
    manifest = out / "campaign.toml"
    atomic_write_text(manifest, "\n".join(lines))
    return TwinCampaign(manifest, dict(p), dict(b_c), d_dc, truth)


def _finite(v: Any) -> bool:
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False
