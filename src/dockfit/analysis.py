"""Analysis of one recorded docking run: velocities, impact time, docking time, verdict.

:func:`analyze` is pure: a :class:`~dockfit.io.recording.Recording` and
:class:`~dockfit.params.Params` in, a :class:`RunAnalysis` out. It combines

- :mod:`dockfit.impact` (contact interval from the F/T trace: threshold and model fit),
- :mod:`dockfit.kinematics` (approach axis, straight-line fits before/after the impact),
- the paper's eqs. 23 (relative speeds), 3, 24, 1 (``t_en``, ``t_ex``, ``t_tot`` from the
  MEASURED speeds and ``t_imp`` with the given ``d_dc``), 2 (the verdict), and
- :func:`dockfit.theory.predict` for the theory column (eq. 14 ``t_imp``, ...) where the
  parameters allow.

Only numpy is imported on this path (no scipy, pandas, matplotlib).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dockfit.errors import AnalysisError, ParameterError
from dockfit.impact import ImpactResult, detect_impact
from dockfit.io.recording import PoseSeries, Recording
from dockfit.kinematics import BodyKinematics, approach_axis, body_velocities
from dockfit.params import DEFAULT_B_I_FRAC, DEFAULT_K_I, Params

__all__ = ["SPEC_KEYS", "RunAnalysis", "analyze", "format_table"]

#: The analyze JSON keys of the spec (besides ``stderr``, ``theory``, ``warnings``).
SPEC_KEYS: tuple[str, ...] = (
    "xdot_c_0",
    "xdot_c_f",
    "xdot_t_0",
    "xdot_t_f",
    "u_rel_0",
    "u_rel_f",
    "restitution",
    "t_imp",
    "t_imp_threshold",
    "impact_start_ns",
    "impact_end_ns",
    "t_en",
    "t_ex",
    "t_tot",
    "t_d",
    "docked",
)

#: Faster than this (m/s) is impossible on an air-bearing testbed: wrong position units.
MAX_PLAUSIBLE_SPEED = 2.0
#: A docking approach moves the Chaser at least this far (m) over a run.
MIN_PLAUSIBLE_TRAVEL_M = 2e-3

#: Width of the prior on the slow mode's damping ratio taken from the measured
#: restitution (linear-spring pulse model): ``sd = REL * zeta_e + ABS``. Other losses
#: (cross-axis motion, the tip's impact) make the restitution a loose guide only.
ZETA_PRIOR_REL = 0.5
ZETA_PRIOR_ABS = 0.005

FloatArray = NDArray[np.float64]


@dataclass
class RunAnalysis:
    """Result of :func:`analyze`.

    Attributes
    ----------
    values : dict
        The spec's analyze keys (:data:`SPEC_KEYS`): velocities (m/s), ``restitution``,
        times (s), ``impact_start_ns``/``impact_end_ns`` (int, header clock), ``docked``.
    stderr : dict
        One-sigma standard error of each estimated quantity (same keys; None where
        not estimated).
    theory : dict
        The paper's prediction (eq. 14 ``t_imp``, ``u_rel_f``, ``restitution``, ``t_tot``,
        ``docked``, ...) from the parameters and the measured ``u_rel_0``; None where the
        parameters do not allow it.
    warnings : list of str
        What was partly unusable or unusual.
    extras : dict
        Further JSON-able details: approach ``axis``, ``clock_offset_ns``, fit windows (ns),
        sample counts, the force axis and pulse model.
    params : Params
        Parameters used.
    impact : ImpactResult
        Contact timing details.
    chaser, target : BodyKinematics
        Window fits of both bodies.
    recording : Recording or None
        The analysed recording (kept for plotting; not serialised).
    t_ref_ns : int
        Stamp of time zero of the float times in ``chaser``/``target``, ns.
    """

    values: dict[str, Any]
    stderr: dict[str, float | None]
    theory: dict[str, Any]
    warnings: list[str]
    extras: dict[str, Any]
    params: Params
    impact: ImpactResult
    chaser: BodyKinematics
    target: BodyKinematics
    recording: Recording | None = field(default=None, repr=False)
    t_ref_ns: int = 0

    def __getitem__(self, key: str) -> Any:
        """Return ``to_dict()[key]``.

        Parameters
        ----------
        key : str
            A JSON key.

        Returns
        -------
        object
            Its value.
        """
        return self.to_dict()[key]

    def to_dict(self) -> dict[str, Any]:
        """The analyze JSON object of the spec (plus extras).

        Returns
        -------
        dict
            Spec keys, ``stderr``, ``theory``, ``warnings``, then the extras.
        """
        out: dict[str, Any] = {k: self.values.get(k) for k in SPEC_KEYS}
        out["stderr"] = {k: self.stderr.get(k) for k in SPEC_KEYS}
        out["theory"] = dict(self.theory)
        out["warnings"] = list(self.warnings)
        for k, v in self.extras.items():
            out.setdefault(k, v)
        return out

    def summary(self) -> dict[str, Any]:
        """Compact JSON-able summary: measured ± stderr, theory, verdict.

        Returns
        -------
        dict
            ``{key: {"value", "stderr", "theory"}}`` for the main quantities, plus
            ``docked`` and ``warnings``.
        """
        rows = {}
        for k in (
            "xdot_c_0",
            "xdot_c_f",
            "xdot_t_0",
            "xdot_t_f",
            "u_rel_0",
            "u_rel_f",
            "restitution",
            "t_imp",
            "t_imp_threshold",
            "t_en",
            "t_ex",
            "t_tot",
        ):
            rows[k] = {
                "value": self.values.get(k),
                "stderr": self.stderr.get(k),
                "theory": self.theory.get(k),
            }
        return {
            "quantities": rows,
            "t_d": self.values.get("t_d"),
            "docked": self.values.get("docked"),
            "theory_docked": self.theory.get("docked"),
            "warnings": list(self.warnings),
        }

    def table_rows(self) -> list[tuple[str, str, str, str]]:
        """Rows ``(quantity, measured ± stderr, theory, unit)`` for text/HTML tables.

        Returns
        -------
        list of tuple of str
            Formatted rows (speeds in mm/s, times in s).
        """
        specs = [
            ("xdot_c_0", "Chaser velocity before", 1e3, "mm/s"),
            ("xdot_t_0", "Target velocity before", 1e3, "mm/s"),
            ("xdot_c_f", "Chaser velocity after", 1e3, "mm/s"),
            ("xdot_t_f", "Target velocity after", 1e3, "mm/s"),
            ("u_rel_0", "closing speed u_rel,0", 1e3, "mm/s"),
            ("u_rel_f", "separation speed u_rel,f", 1e3, "mm/s"),
            ("restitution", "restitution", 1.0, "1"),
            ("t_imp", "impact time t_imp (model fit)", 1.0, "s"),
            ("t_imp_threshold", "impact time (threshold)", 1.0, "s"),
            ("t_en", "entering time t_en (eq. 3)", 1.0, "s"),
            ("t_ex", "exiting time t_ex (eq. 24)", 1.0, "s"),
            ("t_tot", "total time t_tot (eq. 1)", 1.0, "s"),
        ]
        rows = []
        for key, label, scale, unit in specs:
            v = self.values.get(key)
            se = self.stderr.get(key)
            th = self.theory.get(key)
            meas = "n/a" if v is None else f"{v * scale:.4g}"
            if v is not None and se is not None:
                meas += f" ± {se * scale:.2g}"
            theo = "n/a" if th is None else f"{th * scale:.4g}"
            rows.append((label, meas, theo, unit))
        return rows

    def verdict(self) -> str:
        """Eq. 2's verdict as a sentence.

        Returns
        -------
        str
            ``"docked: t_tot = ... >= t_d = ..."``, the failure, or why it is unknown.
        """
        d = self.values.get("docked")
        t_tot = self.values.get("t_tot")
        t_d = self.values.get("t_d")
        if t_tot is None:
            return "docking verdict unknown: give the drogue cavity length d_dc (and t_d)"
        if d is None:
            return f"t_tot = {t_tot:.3f} s; give the required docking time t_d for eq. 2"
        rel = ">=" if d else "<"
        word = "DOCKED" if d else "NOT DOCKED"
        return f"{word}: t_tot = {t_tot:.3f} s {rel} t_d = {t_d:.3f} s (eq. 2)"

    def fit_report(self) -> str:
        """Human-readable report of the fits (windows, noise, model, warnings).

        Returns
        -------
        str
            Multi-line text.
        """
        lines = ["dockfit analysis", "================"]
        if self.recording is not None and self.recording.source:
            lines.append(f"run: {self.recording.source}")
        ax = self.extras.get("axis")
        if ax is not None:
            lines.append("approach axis (lab frame): [" + ", ".join(f"{a:+.4f}" for a in ax) + "]")
        for name, bk in (("Chaser", self.chaser), ("Target", self.target)):
            for side, w in (("pre ", bk.pre), ("post", bk.post)):
                f = w.fit
                lines.append(
                    f"{name} {side}: window {w.t_start:8.3f} .. {w.t_end:8.3f} s "
                    f"({f.n_used}/{f.n_total} samples, stopped by {w.limited_by}), "
                    f"v = {f.slope * 1e3:+.4f} ± {f.slope_stderr * 1e3:.4f} mm/s, "
                    f"noise {f.sigma * 1e3:.3f} mm"
                )
        im = self.impact
        lines.append(
            f"force: axis [{', '.join(f'{a:+.3f}' for a in im.axis)}] (sensor frame), bias "
            f"[{', '.join(f'{b:+.3f}' for b in im.bias_n)}] N, noise {im.noise_n:.4f} N, "
            f"peak {im.peak_force_n:.3f} N"
        )
        if im.model is not None:
            m = im.model
            lines.append(
                f"pulse model: {m.kind}, omega_d = {m.omega:.4f} rad/s, decay {m.sigma:.4f} 1/s,"
                f" rms residual {im.fit_rms_n:.4f} N"
            )
        lines.append(
            f"t_imp = {im.t_imp:.4f} ± {im.t_imp_stderr:.4f} s (model), "
            f"{im.t_imp_threshold:.4f} s (threshold)"
        )
        lines.append("")
        lines.append(format_table(self))
        lines.append(self.verdict())
        lines.extend(f"warning: {msg}" for msg in self.warnings)
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        """Small HTML table for notebooks (values escaped).

        Returns
        -------
        str
            HTML fragment.
        """
        import html

        cells = "".join(
            f"<tr><td>{html.escape(a)}</td><td>{html.escape(b)}</td>"
            f"<td>{html.escape(c)}</td><td>{html.escape(d)}</td></tr>"
            for a, b, c, d in self.table_rows()
        )
        warn = "".join(f"<li>{html.escape(w)}</li>" for w in self.warnings)
        return (
            "<table><thead><tr><th>quantity</th><th>measured ± 1σ</th><th>theory</th>"
            f"<th>unit</th></tr></thead><tbody>{cells}</tbody></table>"
            f"<p>{html.escape(self.verdict())}</p>" + (f"<ul>{warn}</ul>" if warn else "")
        )

    def plot_pose(self, ax: Any = None) -> Any:
        """The paper's Fig. 5: positions along the axis with the fitted lines.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; a new figure if omitted.

        Returns
        -------
        matplotlib Axes
            The axes drawn on.
        """
        from dockfit.plotting.run import plot_pose

        return plot_pose(self, ax=ax)

    def plot_cross_axis(self, ax: Any = None) -> Any:
        """Companion of Fig. 5: motion across the approach axis and the Chaser's yaw.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; a new figure if omitted.

        Returns
        -------
        matplotlib Axes
            The axes drawn on.
        """
        from dockfit.plotting.run import plot_cross_axis

        return plot_cross_axis(self, ax=ax)

    def plot_force(self, ax: Any = None) -> Any:
        """The paper's Fig. 6: F/T trace with the detected contact and the fitted pulse.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; a new figure if omitted.

        Returns
        -------
        matplotlib Axes
            The axes drawn on.
        """
        from dockfit.plotting.run import plot_force

        return plot_force(self, ax=ax)


def format_table(a: RunAnalysis) -> str:
    """Plain-text table of :meth:`RunAnalysis.table_rows`.

    Parameters
    ----------
    a : RunAnalysis
        The analysis.

    Returns
    -------
    str
        Aligned columns.
    """
    rows = [("quantity", "measured ± 1σ", "theory", "unit"), *a.table_rows()]
    w = [max(len(r[i]) for r in rows) for i in range(4)]
    out = []
    for j, r in enumerate(rows):
        out.append("  ".join(r[i].ljust(w[i]) for i in range(4)).rstrip())
        if j == 0:
            out.append("  ".join("-" * w[i] for i in range(4)))
    return "\n".join(out)


def _theory(params: Params, u_rel_0: float) -> tuple[dict[str, Any], list[str]]:
    from dockfit import theory

    keys = ("t_imp", "u_rel_f", "restitution", "t_en", "t_ex", "t_tot", "docked")
    empty: dict[str, Any] = dict.fromkeys(keys)
    missing = [k for k in ("m_c", "m_t") if getattr(params, k) is None]
    if params.k_c is None and params.k_cp is None:
        missing.append("k_c or k_cp")
    if params.b_c is None and params.m_pt is None:
        missing.append("m_pt or b_c")
    if missing:
        empty["missing"] = missing
        return empty, []
    b_i_frac = params.b_i_frac
    if params.b_i is None and b_i_frac is None:
        b_i_frac = DEFAULT_B_I_FRAC
    try:
        pred = theory.predict(
            m_c=float(params.m_c),  # type: ignore[arg-type]
            m_t=float(params.m_t),  # type: ignore[arg-type]
            m_pt=float(params.m_pt) if params.m_pt is not None else 0.0,
            u_rel_0=u_rel_0,
            k_c=params.k_c,
            k_cp=params.k_cp,
            p=params.p,
            b_c=params.b_c,
            k_i=params.k_i if params.k_i is not None else DEFAULT_K_I,
            b_i=params.b_i,
            b_i_frac=b_i_frac,
            d_dc=params.d_dc,
            t_d=params.t_d,
        )
    except ParameterError as exc:
        empty["missing"] = [str(exc)]
        return empty, [f"theory not computed: {exc}"]
    d = pred.to_dict()
    out = {k: d.get(k) for k in keys}
    for k in ("k_c", "b_c", "k_i", "b_i", "k", "b", "zeta", "omega_0", "omega_d", "mu"):
        out[k] = d.get(k)
    out["u_rel_0_used"] = u_rel_0
    return out, []


_DAMAGE_WORDS = ("truncat", "corrupt", "damaged", "lost")


def _with_damage_note(exc: AnalysisError, recording: Recording) -> AnalysisError:
    """The same error, saying that the file is damaged when the loader said so."""
    damage = [w for w in recording.warnings if any(k in w.lower() for k in _DAMAGE_WORDS)]
    if not damage:
        return exc
    return type(exc)(f"{exc.message} (the recording is damaged: {damage[0]})")


def _zeta_from_restitution(e: float) -> float:
    """Invert the force-zero Kelvin–Voigt restitution (:func:`theory.kelvin_voigt_restitution`)."""
    from dockfit.theory import kelvin_voigt_restitution

    lo, hi = 0.0, 0.999
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(kelvin_voigt_restitution(mid)) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _finite_poses(s: PoseSeries, name: str, warnings: list[str]) -> PoseSeries:
    """Drop non-finite (untracked) pose samples and unsorted stamps, with a warning."""
    t = np.asarray(s.t_ns, dtype=np.int64)
    pos = np.asarray(s.position_m, dtype=float)
    ok = np.all(np.isfinite(pos), axis=1)
    if t.size > 1:
        ok[1:] &= np.diff(t) > 0
    if ok.all():
        return s
    warnings.append(f"{name}: {int((~ok).sum())} untracked or out-of-order pose samples ignored")
    q = None if s.quat_wxyz is None else np.asarray(s.quat_wxyz, dtype=float)[ok]
    return PoseSeries(
        t_ns=t[ok], position_m=pos[ok], quat_wxyz=q, topic=s.topic, frame_id=s.frame_id
    )


def _rel_s(t_ns: NDArray[np.int64], t_ref_ns: int) -> FloatArray:
    return np.asarray((np.asarray(t_ns, dtype=np.int64) - t_ref_ns) * 1e-9, dtype=float)


def analyze(recording: Recording, params: Params | None = None) -> RunAnalysis:
    """Analyse one docking run (pure: no I/O, no plotting).

    Parameters
    ----------
    recording : Recording
        Chaser and Target poses (m, lab frame) and the probe F/T trace (N, sensor frame),
        stamps in ns on one clock.
    params : Params, optional
        Experiment parameters; default ``recording.params``. ``d_dc`` enables ``t_en``,
        ``t_ex``, ``t_tot``; ``t_d`` the verdict; masses and stiffness the theory.

    Returns
    -------
    RunAnalysis
        Measurements with standard errors, theory and warnings.

    Raises
    ------
    NoImpactError
        When the F/T trace holds no impact.
    AnalysisError
        When the data cannot give the answer (too few samples, implausible units,
        an impact outside the pose recording).
    """
    import warnings as _pywarnings

    with np.errstate(all="ignore"), _pywarnings.catch_warnings():
        _pywarnings.simplefilter("ignore", RuntimeWarning)
        try:
            res = _analyze(recording, params)
        except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
            raise _with_damage_note(
                AnalysisError(
                    f"the fits did not converge on this recording ({exc}); check that it "
                    "holds free motion before and after one impact"
                ),
                recording,
            ) from None
        except AnalysisError as exc:
            raise _with_damage_note(exc, recording) from None
    for key in ("xdot_c_0", "xdot_c_f", "xdot_t_0", "xdot_t_f", "u_rel_0", "t_imp"):
        v = res.values[key]
        if not math.isfinite(v) or not math.isfinite(res.stderr[key] or 0.0):
            raise AnalysisError(
                f"{key} could not be estimated from this recording (not finite); check the "
                "pose and wrench data around the impact"
            )
    return res


def _analyze(recording: Recording, params: Params | None) -> RunAnalysis:
    p = recording.params if params is None else params
    warnings: list[str] = list(recording.warnings)
    ch = _finite_poses(recording.chaser, "Chaser", warnings)
    tg = _finite_poses(recording.target, "Target", warnings)
    wr = recording.wrench
    for name, s in (("Chaser", ch), ("Target", tg)):
        if len(s) < 20:
            raise AnalysisError(
                f"the {name} pose series has only {len(s)} samples; check the "
                f"{name.lower()} topic or file"
            )
    if len(wr) < 50:
        raise AnalysisError(
            f"the F/T trace has only {len(wr)} samples; check the wrench topic or file"
        )

    # --- impact timing (F/T) ---
    imp = detect_impact(wr.t_ns, wr.force_n)
    warnings.extend(imp.warnings)

    t_ref_ns = int(min(int(ch.t_ns[0]), int(tg.t_ns[0])))
    tc = _rel_s(ch.t_ns, t_ref_ns)
    tt = _rel_s(tg.t_ns, t_ref_ns)
    t_start = (imp.start_ns - t_ref_ns) * 1e-9
    t_end = (imp.end_ns - t_ref_ns) * 1e-9
    for name, ts in (("Chaser", tc), ("Target", tt)):
        if not (ts[0] < t_start and t_end < ts[-1]):
            raise AnalysisError(
                f"the impact ({t_start:.3f} .. {t_end:.3f} s after the first pose) lies "
                f"outside the {name} pose record ({ts[0]:.3f} .. {ts[-1]:.3f} s); are the "
                "pose and F/T clocks the same? (for CSV runs set clocks_synchronized = false)"
            )
    ext_c = float(np.linalg.norm(np.ptp(ch.position_m, axis=0)))
    if ext_c < MIN_PLAUSIBLE_TRAVEL_M:
        raise AnalysisError(
            f"the Chaser moves only {ext_c * 1e3:.3g} mm during the whole run; the positions "
            'look like metres declared as millimetres (set pose_units = "m" in the run '
            "manifest) or the chaser topic is wrong"
        )
    for name, s in (("Chaser", ch), ("Target", tg)):
        ext = float(np.ptp(s.position_m, axis=0).max())
        if ext > 50.0:
            raise AnalysisError(
                f"the {name} positions span {ext:.4g} m, impossible on a testbed; positions "
                'look like millimetres declared as metres (set pose_units = "mm" in the run '
                "manifest, or convert to m)"
            )

    # --- kinematics ---
    rate = min(
        1.0 / float(np.median(np.diff(tc))),
        1.0 / float(np.median(np.diff(tt))),
    )
    margin = max(0.05, 5.0 / rate)
    if recording.clock_offset_stderr_ns is not None:
        margin += 3.0 * recording.clock_offset_stderr_ns * 1e-9
    axis, axis_info = approach_axis(
        tc,
        ch.position_m,
        tt,
        tg.position_m,
        t_start,
        margin_s=margin,
        chaser_quat=ch.quat_wxyz,
        target_quat=tg.quat_wxyz,
    )
    # a later force pulse (second impact) ends the post-impact free flight
    post_limit = None
    if len(imp.pulses_ns) > 1:
        post_limit = (imp.pulses_ns[1][0] - t_ref_ns) * 1e-9 - margin
    kin_c = body_velocities(
        tc,
        ch.position_m,
        axis,
        impact_start=t_start,
        impact_end=t_end,
        margin_s=margin,
        post_limit=post_limit,
    )
    kin_t = body_velocities(
        tt,
        tg.position_m,
        axis,
        impact_start=t_start,
        impact_end=t_end,
        margin_s=margin,
        post_limit=post_limit,
    )
    xc0, xcf = kin_c.pre.fit.slope, kin_c.post.fit.slope
    xt0, xtf = kin_t.pre.fit.slope, kin_t.post.fit.slope
    se = {
        "xdot_c_0": kin_c.pre.fit.slope_stderr,
        "xdot_c_f": kin_c.post.fit.slope_stderr,
        "xdot_t_0": kin_t.pre.fit.slope_stderr,
        "xdot_t_f": kin_t.post.fit.slope_stderr,
    }
    for name, v in (("xdot_c_0", xc0), ("xdot_c_f", xcf), ("xdot_t_0", xt0), ("xdot_t_f", xtf)):
        if not math.isfinite(v) or abs(v) > MAX_PLAUSIBLE_SPEED:
            raise AnalysisError(
                f"{name} = {v:.4g} m/s is impossible on an air-bearing testbed; the positions "
                'are probably in mm declared as m (set pose_units = "mm" or convert to m)'
            )
    u0 = xc0 - xt0
    uf = xtf - xcf
    se["u_rel_0"] = math.hypot(se["xdot_c_0"], se["xdot_t_0"])
    se["u_rel_f"] = math.hypot(se["xdot_c_f"], se["xdot_t_f"])
    if u0 <= 0:
        raise AnalysisError(
            f"the Chaser does not approach the Target before the impact (u_rel_0 = "
            f"{u0 * 1e3:.3f} mm/s); check that the chaser and target topics are not swapped"
        )
    if u0 < 3 * se["u_rel_0"]:
        warnings.append(
            f"the closing speed {u0 * 1e3:.3f} mm/s is within 3 sigma of zero; "
            "the relative speeds are poorly determined"
        )
    e = uf / u0
    se["restitution"] = abs(e) * math.hypot(se["u_rel_f"] / max(abs(uf), 1e-12), se["u_rel_0"] / u0)
    if abs(uf) < 1e-12:
        se["restitution"] = se["u_rel_f"] / u0
    if uf <= 0:
        warnings.append(
            f"the bodies do not separate after the impact (u_rel_f = {uf * 1e3:.3f} mm/s); "
            "t_ex and t_tot are infinite"
        )
    for name, k in (("Chaser", kin_c), ("Target", kin_t)):
        for side, w in (("before", k.pre), ("after", k.post)):
            if w.t_end - w.t_start < 0.5:
                warnings.append(
                    f"the {name} moves in a straight line for only "
                    f"{w.t_end - w.t_start:.2f} s {side} the impact; its velocity is imprecise"
                )
    if kin_c.pre.t_end >= t_start or kin_t.pre.t_end >= t_start:
        raise AnalysisError("a pre-impact fit window overlaps the contact (internal check)")
    if kin_c.post.t_start <= t_end or kin_t.post.t_start <= t_end:
        raise AnalysisError("a post-impact fit window overlaps the contact (internal check)")

    # --- momentum balance (needs the masses): m_c dv_c + m_t dv_t = 0 ---
    momentum: dict[str, Any] | None = None
    if p.m_c is not None and p.m_t is not None:
        dvc, dvt = xcf - xc0, xtf - xt0
        m_c, m_t = float(p.m_c), float(p.m_t)
        imbalance = (m_c * dvc + m_t * dvt) / max(m_c * abs(dvc), 1e-12)
        momentum = {"delta_v_c": dvc, "delta_v_t": dvt, "relative_imbalance": imbalance}
        if dvc < 0 < dvt and abs(math.log(m_c / m_t)) > 0.05:
            r = math.log(abs(dvt / dvc))
            if abs(r - math.log(m_t / m_c)) < abs(r - math.log(m_c / m_t)):
                warnings.append(
                    f"the velocity changes (Target/Chaser = {abs(dvt / dvc):.3f}) match "
                    f"m_t/m_c = {m_t / m_c:.3f}, not m_c/m_t: are the chaser and target "
                    "topics (or masses) swapped?"
                )
            elif abs(imbalance) > 0.1:
                warnings.append(
                    f"momentum is not conserved within 10 % (m_c dv_c + m_t dv_t is "
                    f"{imbalance * 100:.1f} % of m_c |dv_c|); check the masses m_c, m_t"
                )
    # --- refine the linear-spring pulse fit with the damping the kinematics measured ---
    if imp.model is not None and imp.model.kind == "linear" and 0.0 < e < 1.0:
        zeta_e = _zeta_from_restitution(e)
        prior = (zeta_e, ZETA_PRIOR_REL * zeta_e + ZETA_PRIOR_ABS)
        imp2 = detect_impact(wr.t_ns, wr.force_n, zeta_prior=prior)
        if imp2.model is not None and imp2.model.kind == "linear":
            moved = max(abs(imp2.start_ns - imp.start_ns), abs(imp2.end_ns - imp.end_ns))
            if moved * 1e-9 < 0.5 * margin:
                imp = imp2
            else:
                warnings.append(
                    "the force-pulse fit with the damping from the restitution moved the "
                    f"contact by {moved / 1e6:.1f} ms; the unconstrained fit is kept"
                )
    # --- times (eqs. 3, 24, 1) and verdict (eq. 2) ---
    t_imp = imp.t_imp
    se["t_imp"] = imp.t_imp_stderr
    se["t_imp_threshold"] = imp.t_imp_threshold_stderr
    # on the pose clock: a CSV run's estimated F/T clock offset adds its own uncertainty
    clock_se = float(recording.clock_offset_stderr_ns or 0.0)
    se["impact_start_ns"] = math.hypot(imp.start_stderr_s * 1e9, clock_se)
    se["impact_end_ns"] = math.hypot(imp.end_stderr_s * 1e9, clock_se)
    t_en = t_ex = t_tot = None
    docked = None
    if p.d_dc is not None:
        d = float(p.d_dc)
        t_en = d / u0
        se["t_en"] = d * se["u_rel_0"] / (u0 * u0)
        if uf > 0:
            t_ex = d / uf
            se["t_ex"] = d * se["u_rel_f"] / (uf * uf)
            t_tot = t_en + t_imp + t_ex
            se["t_tot"] = math.sqrt(se["t_en"] ** 2 + se["t_imp"] ** 2 + se["t_ex"] ** 2)
        else:
            t_ex = math.inf
            t_tot = math.inf
        if p.t_d is not None:
            docked = bool(t_tot >= float(p.t_d))
            se_tot = se.get("t_tot")
            if se_tot is not None and abs(t_tot - float(p.t_d)) < 2.0 * se_tot:
                warnings.append(
                    f"t_tot = {t_tot:.3f} ± {se_tot:.3f} s is within 2 sigma of t_d = "
                    f"{float(p.t_d):.3f} s: the eq. 2 verdict is uncertain"
                )
    values: dict[str, Any] = {
        "xdot_c_0": xc0,
        "xdot_c_f": xcf,
        "xdot_t_0": xt0,
        "xdot_t_f": xtf,
        "u_rel_0": u0,
        "u_rel_f": uf,
        "restitution": e,
        "t_imp": t_imp,
        "t_imp_threshold": imp.t_imp_threshold,
        "impact_start_ns": imp.start_ns,
        "impact_end_ns": imp.end_ns,
        "t_en": t_en,
        "t_ex": t_ex,
        "t_tot": t_tot,
        "t_d": p.t_d,
        "docked": docked,
    }
    stderr: dict[str, float | None] = {k: se.get(k) for k in SPEC_KEYS}

    theo, theo_warn = _theory(p, u0)
    warnings.extend(theo_warn)

    def ns(x: float) -> int:
        return int(t_ref_ns + round(x * 1e9))

    extras: dict[str, Any] = {
        "axis": axis.tolist(),
        "separation_m": axis_info["separation_m"],
        "plane_normal": axis_info["plane_normal"],
        "plane_normal_from": axis_info["plane_normal_from"],
        "clock_offset_ns": recording.clock_offset_ns,
        "clock_offset_stderr_ns": recording.clock_offset_stderr_ns,
        "windows_ns": {
            "chaser_pre": [ns(kin_c.pre.t_start), ns(kin_c.pre.t_end)],
            "chaser_post": [ns(kin_c.post.t_start), ns(kin_c.post.t_end)],
            "target_pre": [ns(kin_t.pre.t_start), ns(kin_t.pre.t_end)],
            "target_post": [ns(kin_t.post.t_start), ns(kin_t.post.t_end)],
        },
        "window_limits": {
            "chaser_pre": kin_c.pre.limited_by,
            "chaser_post": kin_c.post.limited_by,
            "target_pre": kin_t.pre.limited_by,
            "target_post": kin_t.post.limited_by,
        },
        "n_samples": {
            "chaser": len(ch),
            "target": len(tg),
            "wrench": len(wr),
            "chaser_pre": kin_c.pre.fit.n_used,
            "chaser_post": kin_c.post.fit.n_used,
            "target_pre": kin_t.pre.fit.n_used,
            "target_post": kin_t.post.fit.n_used,
        },
        "position_noise_m": {"chaser": kin_c.pre.fit.sigma, "target": kin_t.pre.fit.sigma},
        "impact": imp.summary(),
        "momentum": momentum,
    }
    return RunAnalysis(
        values=values,
        stderr=stderr,
        theory=theo,
        warnings=warnings,
        extras=extras,
        params=p,
        impact=imp,
        chaser=kin_c,
        target=kin_t,
        recording=recording,
        t_ref_ns=t_ref_ns,
    )
