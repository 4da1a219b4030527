"""The result of analysing one run: :class:`RunAnalysis` and the typed records it holds.

:func:`dockfit.analysis.analyze` computes it; this module presents it: the spec's JSON
(:meth:`RunAnalysis.to_dict`), text and HTML summaries, the figures (``plot(kind)``, drawn by
:mod:`dockfit.plotting.run`) and pandas tables (``to_pandas(kind)``; pandas is imported
inside those methods only, so ``import dockfit`` and ``analyze --json`` never load it).

Units are SI throughout: m, s, m/s, N; event stamps are int ns on the recording's header
clock; "s from the recording start" counts from the first stamp of any of the three
series (:attr:`RunAnalysis.recording_start_ns`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dockfit._result import ResultBase
from dockfit.analysis.force_deflection import ForceDeflectionFit
from dockfit.analysis.impact import ImpactResult
from dockfit.analysis.kinematics import BodyKinematics, Window, usable_pose_mask
from dockfit.errors import AnalysisError
from dockfit.io.recording import PoseSeries, Recording
from dockfit.params import Params

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "SPEC_KEYS",
    "THEORY_KEYS",
    "ApproachAxis",
    "FitWindow",
    "Measurements",
    "Momentum",
    "RunAnalysis",
    "SampleCounts",
    "StandardErrors",
    "TableAccel",
    "TheoryPrediction",
    "format_table",
]

FloatArray = NDArray[np.float64]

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

#: The quantities the theory predicts (always present in the ``theory`` object).
THEORY_KEYS: tuple[str, ...] = (
    "t_imp",
    "u_rel_f",
    "restitution",
    "t_en",
    "t_ex",
    "t_tot",
    "docked",
)
#: The model details given when the theory could be computed.
THEORY_DETAIL_KEYS: tuple[str, ...] = (
    "k_c",
    "b_c",
    "k_i",
    "b_i",
    "k",
    "b",
    "zeta",
    "omega_0",
    "omega_d",
    "mu",
)

#: Spec keys without a standard error of their own (a parameter and a verdict).
_NO_STDERR: tuple[str, ...] = ("t_d", "docked")


@dataclass(frozen=True)
class Measurements:
    """The measured quantities of one run (the spec's analyze keys, in its order).

    Attributes
    ----------
    xdot_c_0, xdot_c_f, xdot_t_0, xdot_t_f : float
        Chaser and Target velocities along the approach axis before and after the
        impact, m/s.
    u_rel_0 : float
        Closing speed before the impact, ``xdot_c_0 - xdot_t_0``, m/s.
    u_rel_f : float
        Separation speed after it, ``xdot_t_f - xdot_c_f``, m/s.
    restitution : float
        ``u_rel_f / u_rel_0``.
    t_imp : float
        Impact duration, model-based estimate, s.
    t_imp_threshold : float
        Impact duration by the paper's threshold method, s.
    impact_start_ns, impact_end_ns : int
        Contact interval, header clock, ns.
    t_en, t_ex, t_tot : float or None
        Eqs. 3, 24, 1 from the measured speeds and ``d_dc``, s (None without ``d_dc``;
        ``inf`` when the bodies do not separate).
    t_d : float or None
        Required docking time (a parameter), s.
    docked : bool or None
        Eq. 2 (None without ``d_dc`` or ``t_d``).
    """

    xdot_c_0: float
    xdot_c_f: float
    xdot_t_0: float
    xdot_t_f: float
    u_rel_0: float
    u_rel_f: float
    restitution: float
    t_imp: float
    t_imp_threshold: float
    impact_start_ns: int
    impact_end_ns: int
    t_en: float | None = None
    t_ex: float | None = None
    t_tot: float | None = None
    t_d: float | None = None
    docked: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        """The spec keys and their values.

        Returns
        -------
        dict
            ``{key: value}`` in :data:`SPEC_KEYS` order.
        """
        return {k: getattr(self, k) for k in SPEC_KEYS}


@dataclass(frozen=True)
class StandardErrors:
    """One-sigma standard errors of :class:`Measurements` (same names and units).

    Attributes
    ----------
    xdot_c_0, xdot_c_f, xdot_t_0, xdot_t_f, u_rel_0, u_rel_f : float
        Of the velocities and relative speeds, m/s.
    restitution : float
        Of the restitution, 1.
    t_imp, t_imp_threshold : float
        Of the impact durations, s (the threshold one: its precision, not its bias).
    impact_start_ns, impact_end_ns : float
        Of the contact stamps on the pose clock, ns (float).
    t_en, t_ex, t_tot : float or None
        Of eqs. 3, 24, 1, s; None where the value is None or infinite.
    t_d, docked : None
        Always None (a parameter and a verdict), kept so the keys match.
    """

    xdot_c_0: float
    xdot_c_f: float
    xdot_t_0: float
    xdot_t_f: float
    u_rel_0: float
    u_rel_f: float
    restitution: float
    t_imp: float
    t_imp_threshold: float
    impact_start_ns: float
    impact_end_ns: float
    t_en: float | None = None
    t_ex: float | None = None
    t_tot: float | None = None
    t_d: float | None = None
    docked: float | None = None

    def to_dict(self) -> dict[str, float | None]:
        """The spec keys and their standard errors.

        Returns
        -------
        dict
            ``{key: stderr or None}`` in :data:`SPEC_KEYS` order.
        """
        return {k: getattr(self, k) for k in SPEC_KEYS}


@dataclass(frozen=True)
class TheoryPrediction:
    """The paper's prediction for the run from its parameters and the measured ``u_rel_0``.

    Attributes
    ----------
    t_imp, u_rel_f, restitution, t_en, t_ex, t_tot : float or None
        Eq. 14, the force-zero Kelvin–Voigt restitution times ``u_rel_0``, that
        restitution, eqs. 3, 24, 1 (s, m/s, 1); None where the parameters do not allow.
    docked : bool or None
        Eq. 2.
    k_c, b_c, k_i, b_i, k, b, zeta, omega_0, omega_d, mu : float or None
        The model behind it (N/m, N·s/m, 1, rad/s, kg; eqs. 13, 20, 18, 19, 17, 16, 15, 22).
    u_rel_0_used : float or None
        The measured closing speed it was computed for, m/s.
    missing : tuple of str or None
        Why it was not computed (the missing parameters, or the parameter error); None
        when it was.
    """

    t_imp: float | None = None
    u_rel_f: float | None = None
    restitution: float | None = None
    t_en: float | None = None
    t_ex: float | None = None
    t_tot: float | None = None
    docked: bool | None = None
    k_c: float | None = None
    b_c: float | None = None
    k_i: float | None = None
    b_i: float | None = None
    k: float | None = None
    b: float | None = None
    zeta: float | None = None
    omega_0: float | None = None
    omega_d: float | None = None
    mu: float | None = None
    u_rel_0_used: float | None = None
    missing: tuple[str, ...] | None = None

    @property
    def computed(self) -> bool:
        """Whether the parameters allowed the prediction."""
        return self.missing is None

    def value(self, key: str) -> Any:
        """The prediction of a measured quantity, None where the theory has none.

        Parameters
        ----------
        key : str
            A spec key (e.g. ``"t_imp"``; ``"xdot_c_0"`` has no prediction).

        Returns
        -------
        float, bool or None
            The predicted value.
        """
        return getattr(self, key) if key in THEORY_KEYS else None

    def to_dict(self) -> dict[str, Any]:
        """The ``theory`` object of the JSON.

        Returns
        -------
        dict
            :data:`THEORY_KEYS`, then ``missing`` (not computed) or the model details
            and ``u_rel_0_used`` (computed).
        """
        out: dict[str, Any] = {k: getattr(self, k) for k in THEORY_KEYS}
        if self.missing is not None:
            out["missing"] = list(self.missing)
            return out
        for k in THEORY_DETAIL_KEYS:
            out[k] = getattr(self, k)
        out["u_rel_0_used"] = self.u_rel_0_used
        return out


@dataclass(frozen=True)
class ApproachAxis:
    """The approach axis of the run (Chaser CoM to Target CoM at the impact).

    Attributes
    ----------
    axis : tuple of float
        Unit vector, lab frame.
    separation_m : float
        Distance of the two CoMs at the impact, m.
    plane_normal : tuple of float or None
        Normal of the plane of motion (the table), lab frame, when known.
    plane_normal_from : str or None
        ``"orientation"`` (the bodies' rotation axis) or ``"motion"`` (the plane of the
        positions); None when unknown.
    """

    axis: tuple[float, float, float]
    separation_m: float
    plane_normal: tuple[float, float, float] | None
    plane_normal_from: str | None

    @property
    def vector(self) -> FloatArray:
        """The axis as an array, shape (3,)."""
        return np.asarray(self.axis, dtype=float)

    @property
    def lateral(self) -> FloatArray:
        """Unit vector across the axis in the plane of motion (a horizontal guess when
        the plane is unknown), shape (3,)."""
        axis = self.vector
        if self.plane_normal is not None:
            lat = np.cross(np.asarray(self.plane_normal, dtype=float), axis)
        else:
            lat = np.cross(np.array([0.0, 0.0, 1.0]), axis)
            if np.linalg.norm(lat) < 1e-6:
                lat = np.cross(np.array([0.0, 1.0, 0.0]), axis)
        return np.asarray(lat / np.linalg.norm(lat), dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """The axis keys of the JSON.

        Returns
        -------
        dict
            ``axis``, ``separation_m``, ``plane_normal``, ``plane_normal_from``.
        """
        return {
            "axis": list(self.axis),
            "separation_m": self.separation_m,
            "plane_normal": None if self.plane_normal is None else list(self.plane_normal),
            "plane_normal_from": self.plane_normal_from,
        }


@dataclass(frozen=True)
class FitWindow:
    """One straight-line fit window (a body before or after the impact).

    Attributes
    ----------
    body : str
        ``"chaser"`` or ``"target"``.
    side : str
        ``"pre"`` (before the impact) or ``"post"``.
    start_ns, end_ns : int
        Window bounds, header clock, ns.
    start_s, end_s : float
        The same, s from the recording start.
    slope : float
        Fitted velocity along the approach axis, m/s.
    slope_stderr : float
        Its standard error, m/s.
    n_used, n_total : int
        Samples kept after clipping, and in the window.
    noise_m : float
        Robust residual scatter, m.
    limited_by : str
        Why the window stopped growing (``"data"``, ``"curvature"``, ``"max"``, or
        ``"touch"``: cut short of a velocity step inside it).
    t_ref_s : float
        Reference time of the line, s from the recording start.
    position_m, position_stderr_m : float
        The line's position along the approach axis at ``t_ref_s`` (the same coordinate as
        ``RunAnalysis.to_pandas("poses")``), and its standard error, m: the line is
        ``position_m + slope * (t - t_ref_s)``.
    accel_m_s2, accel_stderr_m_s2 : float
        The model's constant acceleration and its standard error, m/s² (0 for a straight
        line). When it is not 0 (a table that is not level, or a body accelerating on its
        own) the model is the parabola ``position_m + slope * dt + accel_m_s2 * dt**2 / 2``
        (``dt = t - t_ref_s``) and ``slope`` is the velocity at ``t_ref_s``, the impact
        instant, not the mean velocity over the window.
    drag_per_s : float
        The rate of a velocity-proportional deceleration of the body's own, 1/s (0: none);
        with it ``slope * dt`` becomes ``slope * (1 - exp(-drag_per_s dt)) / drag_per_s``.
    model : str
        ``"line"``, ``"parabola"`` or ``"drag"``.
    """

    body: str
    side: str
    start_ns: int
    end_ns: int
    start_s: float
    end_s: float
    slope: float
    slope_stderr: float
    n_used: int
    n_total: int
    noise_m: float
    limited_by: str
    t_ref_s: float = math.nan
    position_m: float = math.nan
    position_stderr_m: float = math.nan
    accel_m_s2: float = 0.0
    accel_stderr_m_s2: float = 0.0
    drag_per_s: float = 0.0
    model: str = "line"

    @property
    def key(self) -> str:
        """``"<body>_<side>"``, the key in the JSON's ``windows_ns``."""
        return f"{self.body}_{self.side}"


#: Standard gravity, m/s² (the tilt of a table from the acceleration it gives).
G_STANDARD = 9.80665


@dataclass(frozen=True)
class TableAccel:
    """The free-flight acceleration both bodies share (a table that is not level).

    Attributes
    ----------
    along, across : float
        Along and across the approach axis (in the plane of motion), m/s².
    along_stderr, across_stderr : float
        Their standard errors, m/s².
    chi2 : float
        ``(along / se)**2 + (across / se)**2``, chi-square with 2 dof on a level table.
    significant : bool
        ``chi2`` above the threshold of false-alarm probability ``alpha``: the velocities
        at the impact instants then come from the parabolas with this acceleration.
    alpha : float
        False-alarm probability of the test on a level table.
    """

    along: float
    across: float
    along_stderr: float
    across_stderr: float
    chi2: float
    significant: bool
    alpha: float

    @property
    def tilt_urad(self) -> float:
        """The table's tilt that gives this acceleration, ``|a| / g``, µrad."""
        return math.hypot(self.along, self.across) / G_STANDARD * 1e6

    @property
    def tilt_stderr_urad(self) -> float:
        """Standard error of :attr:`tilt_urad` (linearised; the larger one near zero), µrad."""
        a = math.hypot(self.along, self.across)
        if a <= 0:
            return max(self.along_stderr, self.across_stderr) / G_STANDARD * 1e6
        v = (self.along * self.along_stderr) ** 2 + (self.across * self.across_stderr) ** 2
        return math.sqrt(v) / a / G_STANDARD * 1e6

    def to_dict(self) -> dict[str, Any]:
        """The JSON's ``table_accel`` object.

        Returns
        -------
        dict
            ``along``, ``across`` (m/s²), ``stderr`` (``along``, ``across``), ``significant``,
            ``tilt_urad``, ``tilt_stderr_urad``, ``chi2``, ``alpha``.
        """
        return {
            "along": self.along,
            "across": self.across,
            "stderr": {"along": self.along_stderr, "across": self.across_stderr},
            "significant": self.significant,
            "tilt_urad": self.tilt_urad,
            "tilt_stderr_urad": self.tilt_stderr_urad,
            "chi2": self.chi2,
            "alpha": self.alpha,
        }

    def sentence(self) -> str:
        """One line for the text report.

        Returns
        -------
        str
            The acceleration along and across, and the tilt when significant.
        """
        along, across = round(self.along * 1e6, 1) + 0.0, round(self.across * 1e6, 1) + 0.0
        head = (  # (+ 0.0: a value that rounds to zero prints as +0.0, never -0.0)
            f"table acceleration: along {along:+.1f} ± {self.along_stderr * 1e6:.1f}, "
            f"across {across:+.1f} ± {self.across_stderr * 1e6:.1f} µm/s²"
        )
        if self.significant:
            return head + f": the table is not level by about {self.tilt_urad:.0f} µrad"
        return head + " (not significant: straight-line fits)"


@dataclass(frozen=True)
class SampleCounts:
    """Samples analysed (after dropping untracked or out-of-order ones).

    Attributes
    ----------
    chaser, target, wrench : int
        Pose samples of each body and F/T samples.
    """

    chaser: int
    target: int
    wrench: int


@dataclass(frozen=True)
class Momentum:
    """The momentum balance ``m_c dv_c + m_t dv_t = 0`` of the impact (needs the masses).

    Attributes
    ----------
    delta_v_c, delta_v_t : float
        Velocity changes of Chaser and Target, m/s.
    relative_imbalance : float
        ``(m_c dv_c + m_t dv_t) / (m_c |dv_c|)``, 1.
    z : float
        The imbalance less the external impulse during the contact (the table's
        acceleration, a fitted drag), over its standard error
        (:func:`dockfit.analysis.momentum.momentum_balance`).
    consistent : bool
        False when the balance fails; the velocities' standard errors then carry the
        discrepancy (and ``warnings`` says so).
    widened : tuple of str
        The velocities (``xdot_*`` keys) whose standard errors carry it: those whose
        windows allow a hidden velocity step of the size that would make the balance hold.
    """

    delta_v_c: float
    delta_v_t: float
    relative_imbalance: float
    z: float = 0.0
    consistent: bool = True
    widened: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The JSON's ``momentum`` object.

        Returns
        -------
        dict
            ``delta_v_c``, ``delta_v_t``, ``relative_imbalance``, ``z``, ``consistent``,
            ``widened`` (a list).
        """
        return {
            "delta_v_c": self.delta_v_c,
            "delta_v_t": self.delta_v_t,
            "relative_imbalance": self.relative_imbalance,
            "z": self.z,
            "consistent": self.consistent,
            "widened": list(self.widened),
        }

    def sentence(self) -> str:
        """One line for the text report and the run page.

        Returns
        -------
        str
            The imbalance, its z, and whether it holds (the velocities widened if not).
        """
        head = (
            f"momentum balance: m_c dv_c + m_t dv_t = {self.relative_imbalance * 100:+.2f} % of "
            f"m_c |dv_c| (z = {self.z:+.1f} after the table's impulse)"
        )
        if self.consistent:
            return head + ": holds"
        return head + f": fails; errors widened for {', '.join(self.widened) or 'none'}"


#: Rows of the measurement tables: key, label, display scale, display unit.
_TABLE_ROWS: tuple[tuple[str, str, float, str], ...] = (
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
)

#: Keys of :meth:`RunAnalysis.summary`.
_SUMMARY_KEYS: tuple[str, ...] = (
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
)


@dataclass(frozen=True)
class RunAnalysis(ResultBase):
    """Result of :func:`dockfit.analysis.analyze` (like lmfit's ``ModelResult``).

    It has the shape of every dockfit result (:class:`dockfit._result.ResultBase`):
    :meth:`to_dict`, :meth:`summary`, :meth:`fit_report`, ``_repr_html_``,
    ``to_pandas(kind)`` (``"summary"``: one row; ``"windows"``: the four line fits;
    ``"poses"``: both bodies along and across the axis; ``"force"``: the F/T trace) and
    ``plot(kind)`` (``"pose"``: the paper's Fig. 5; ``"force"``: Fig. 6; ``"cross_axis"``;
    ``"force_deflection"``).

    Attributes
    ----------
    measured : Measurements
        The spec's measured quantities.
    stderr : StandardErrors
        Their one-sigma standard errors.
    theory : TheoryPrediction
        The paper's prediction from the parameters and the measured ``u_rel_0``.
    approach : ApproachAxis
        The approach axis.
    impact : ImpactResult
        Contact timing details (threshold and model fits, force axis, bias).
    chaser, target : BodyKinematics
        Projected positions and the window fits of both bodies (float times are s from
        ``t_ref_ns``).
    counts : SampleCounts
        Samples analysed.
    momentum : Momentum or None
        The momentum balance (None without both masses).
    params : Params
        Parameters used.
    warnings : list of str
        What was partly unusable or unusual.
    clock_offset_ns : int or None
        Offset of the F/T clock estimated by a CSV loader (None when synchronised), ns.
    clock_offset_stderr_ns : float or None
        Its standard error, ns.
    force_deflection : ForceDeflectionFit or None
        The preloaded spring and damper fitted through the contact (None when the run
        does not allow it: see ``force_deflection_error``).
    force_deflection_error : str or None
        Why there is no force-deflection fit.
    recording : Recording or None
        The analysed recording (kept for plotting and the series tables; not serialised).
    t_ref_ns : int
        Stamp of time zero of the float times in ``chaser``/``target``, ns.
    recording_start_ns : int
        First stamp of any series of the recording (the origin of "s from the recording
        start"), ns.
    table_accel : TableAccel or None
        The free-flight acceleration both bodies share (a table that is not level).
    """

    measured: Measurements
    stderr: StandardErrors
    theory: TheoryPrediction
    approach: ApproachAxis
    impact: ImpactResult
    chaser: BodyKinematics
    target: BodyKinematics
    counts: SampleCounts
    momentum: Momentum | None
    params: Params
    warnings: list[str] = field(default_factory=list)
    clock_offset_ns: int | None = None
    clock_offset_stderr_ns: float | None = None
    force_deflection: ForceDeflectionFit | None = None
    force_deflection_error: str | None = None
    recording: Recording | None = field(default=None, repr=False)
    t_ref_ns: int = 0
    recording_start_ns: int = 0
    table_accel: TableAccel | None = None

    table_kinds: ClassVar[dict[str, str]] = {
        "summary": "_summary_frame",
        "windows": "_windows_frame",
        "poses": "_poses_frame",
        "force": "_force_frame",
    }

    # --- times ---------------------------------------------------------------------------

    def _ns(self, t: float) -> int:
        """Header-clock stamp of an analysis time ``t`` (s from ``t_ref_ns``)."""
        return int(self.t_ref_ns + round(t * 1e9))

    def seconds_from_start(self, t_ns: Any) -> Any:
        """Header-clock stamps as s from the recording start.

        Parameters
        ----------
        t_ns : int or ndarray of int64
            Stamps, ns.

        Returns
        -------
        float or ndarray
            Seconds from :attr:`recording_start_ns`.
        """
        if isinstance(t_ns, (int, np.integer)):
            return (int(t_ns) - self.recording_start_ns) * 1e-9
        return np.asarray((np.asarray(t_ns, dtype=np.int64) - self.recording_start_ns) * 1e-9)

    @property
    def time_offset_s(self) -> float:
        """Add to an analysis time (s from ``t_ref_ns``) to get s from the recording start."""
        return (self.t_ref_ns - self.recording_start_ns) * 1e-9

    @property
    def contact_s(self) -> tuple[float, float]:
        """Contact start and end, s from the recording start."""
        return (
            float(self.seconds_from_start(self.measured.impact_start_ns)),
            float(self.seconds_from_start(self.measured.impact_end_ns)),
        )

    @property
    def windows(self) -> tuple[FitWindow, ...]:
        """The four straight-line fit windows (Chaser pre, post; Target pre, post)."""
        out = []
        for body, bk in (("chaser", self.chaser), ("target", self.target)):
            for side, w in (("pre", bk.pre), ("post", bk.post)):
                out.append(self._window(body, side, w, bk.origin_m))
        return tuple(out)

    def _window(self, body: str, side: str, w: Window, origin_m: float) -> FitWindow:
        s_ns, e_ns = self._ns(w.t_start), self._ns(w.t_end)
        return FitWindow(
            body=body,
            side=side,
            start_ns=s_ns,
            end_ns=e_ns,
            start_s=float(self.seconds_from_start(s_ns)),
            end_s=float(self.seconds_from_start(e_ns)),
            slope=w.fit.slope,
            slope_stderr=w.fit.slope_stderr,
            n_used=w.fit.n_used,
            n_total=w.fit.n_total,
            noise_m=w.fit.sigma,
            limited_by=w.limited_by,
            t_ref_s=float(self.seconds_from_start(self._ns(w.fit.t_ref))),
            position_m=w.fit.intercept + origin_m,
            position_stderr_m=w.fit.intercept_stderr,
            accel_m_s2=w.fit.accel,
            accel_stderr_m_s2=w.fit.accel_stderr,
            drag_per_s=w.fit.drag_per_s,
            model=(
                "drag" if w.fit.drag_per_s != 0.0 else "parabola" if w.fit.accel != 0.0 else "line"
            ),
        )

    # --- JSON and text -------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The analyze JSON object of the spec (plus extras).

        Returns
        -------
        dict
            Spec keys, ``stderr``, ``theory``, ``warnings``, then the extras: ``axis``,
            ``separation_m``, ``plane_normal``, ``plane_normal_from``, ``table_accel``,
            ``clock_offset_ns``,
            ``clock_offset_stderr_ns``, ``recording_start_ns`` (the origin of "s from the
            recording start"), ``windows_ns``, ``window_limits``, ``n_samples``,
            ``position_noise_m``, ``impact``, ``momentum``, ``force_deflection``.
        """
        out = self.measured.to_dict()
        out["stderr"] = self.stderr.to_dict()
        out["theory"] = self.theory.to_dict()
        out["warnings"] = list(self.warnings)
        out["table_accel"] = None if self.table_accel is None else self.table_accel.to_dict()
        out.update(self.approach.to_dict())
        out["clock_offset_ns"] = self.clock_offset_ns
        out["clock_offset_stderr_ns"] = self.clock_offset_stderr_ns
        out["recording_start_ns"] = self.recording_start_ns
        wins = self.windows
        out["windows_ns"] = {w.key: [w.start_ns, w.end_ns] for w in wins}
        out["window_limits"] = {w.key: w.limited_by for w in wins}
        out["n_samples"] = {
            "chaser": self.counts.chaser,
            "target": self.counts.target,
            "wrench": self.counts.wrench,
            **{w.key: w.n_used for w in wins},
        }
        out["position_noise_m"] = {
            "chaser": self.chaser.pre.fit.sigma,
            "target": self.target.pre.fit.sigma,
        }
        out["impact"] = self.impact.summary()
        out["momentum"] = None if self.momentum is None else self.momentum.to_dict()
        fd = self.force_deflection
        out["force_deflection"] = None if fd is None else fd.to_dict()
        return out

    def summary(self) -> dict[str, Any]:
        """Compact JSON-able summary: measured ± stderr, theory, verdict.

        Returns
        -------
        dict
            ``{"quantities": {key: {"value", "stderr", "theory"}}, "t_d", "docked",
            "theory_docked", "warnings"}``.
        """
        rows = {
            k: {
                "value": getattr(self.measured, k),
                "stderr": getattr(self.stderr, k),
                "theory": self.theory.value(k),
            }
            for k in _SUMMARY_KEYS
        }
        return {
            "quantities": rows,
            "t_d": self.measured.t_d,
            "docked": self.measured.docked,
            "theory_docked": self.theory.docked,
            "warnings": list(self.warnings),
        }

    def table_rows(self) -> list[tuple[str, str, str, str]]:
        """Rows ``(quantity, measured ± stderr, theory, unit)`` for text/HTML tables.

        Returns
        -------
        list of tuple of str
            Formatted rows (speeds in mm/s, times in s).
        """
        rows = []
        for key, label, scale, unit in _TABLE_ROWS:
            v = getattr(self.measured, key)
            se = getattr(self.stderr, key)
            th = self.theory.value(key)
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
        d, t_tot, t_d = self.measured.docked, self.measured.t_tot, self.measured.t_d
        if t_tot is None:
            return "docking verdict unknown: give the drogue cavity length d_dc (and t_d)"
        if d is None or t_d is None:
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
        ax = self.approach.axis
        lines.append("approach axis (lab frame): [" + ", ".join(f"{a:+.4f}" for a in ax) + "]")
        for name, bk in (("Chaser", self.chaser), ("Target", self.target)):
            for side, w in (("pre ", bk.pre), ("post", bk.post)):
                f = w.fit
                lines.append(
                    f"{name} {side}: window {w.t_start:8.3f} .. {w.t_end:8.3f} s "
                    f"({f.n_used}/{f.n_total} samples, stopped by {w.limited_by}), "
                    f"v = {f.slope * 1e3:+.4f} ± {f.slope_stderr * 1e3:.4f} mm/s"
                    + (" (at the impact instant)" if f.accel != 0.0 else "")
                    + f", noise {f.sigma * 1e3:.3f} mm"
                )
        if self.table_accel is not None:
            lines.append(self.table_accel.sentence())
        if self.momentum is not None:
            lines.append(self.momentum.sentence())
        im = self.impact
        lines.append(
            f"force: axis [{', '.join(f'{a:+.3f}' for a in im.axis)}] (sensor frame), bias "
            f"[{', '.join(f'{b:+.3f}' for b in im.bias_n)}] N, noise {im.noise_n:.4f} N, "
            f"peak {im.peak_force_n:.3f} N"
        )
        if im.model is not None:
            m = im.model
            fric = (
                f", guide friction {m.friction_n:.4f} N (drop {1e3 * m.turn_delay:.1f} ms after "
                "the turn)"
                if m.kind == "friction"
                else ""
            )
            lines.append(
                f"pulse model: {m.kind}, omega_d = {m.omega:.4f} rad/s, decay {m.sigma:.4f} 1/s,"
                f" rms residual {im.fit_rms_n:.4f} N{fric}"
            )
        lines.append(
            f"t_imp = {im.t_imp:.4f} ± {im.t_imp_stderr:.4f} s (model), "
            f"{im.t_imp_threshold:.4f} s (threshold)"
        )
        if self.force_deflection is not None:
            lines.append(f"force-deflection: {self.force_deflection.summary()}")
        else:
            lines.append(f"force-deflection: none ({self.force_deflection_error})")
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

    def require_force_deflection(self) -> ForceDeflectionFit:
        """The force-deflection fit, or the error that says why there is none.

        Returns
        -------
        ForceDeflectionFit
            The fit.

        Raises
        ------
        AnalysisError
            When the run does not allow it.
        """
        if self.force_deflection is None:
            raise AnalysisError(
                "no force-deflection fit for this run: "
                + (self.force_deflection_error or "it was not computed")
            )
        return self.force_deflection

    # --- pandas --------------------------------------------------------------------------

    def _summary_frame(self) -> pd.DataFrame:
        """One row: the spec's keys, their standard errors, and the force-deflection fit.

        Columns are the :data:`SPEC_KEYS` (SI: m/s, s, int ns, bool), each estimated one
        followed by ``<key>_stderr`` (``t_d`` and ``docked`` have none), then
        ``preload, preload_stderr`` (N), ``stiffness, stiffness_stderr`` (N/m),
        ``damping, damping_stderr`` (N·s/m) and ``pretension, pretension_stderr`` (m) of
        :attr:`force_deflection` (NaN without it). The index (``run``) is the
        recording's source.

        Returns
        -------
        pandas.DataFrame
            One row.
        """
        import pandas as pd

        row: dict[str, Any] = {}
        for k in SPEC_KEYS:
            row[k] = getattr(self.measured, k)
            if k not in _NO_STDERR:
                se = getattr(self.stderr, k)
                row[f"{k}_stderr"] = math.nan if se is None else se
        for k in ("t_en", "t_ex", "t_tot", "t_d"):
            if row[k] is None:
                row[k] = math.nan
        fd = self.force_deflection
        for k in ("preload", "stiffness", "damping", "pretension"):
            row[k] = math.nan if fd is None else getattr(fd, k)
            row[f"{k}_stderr"] = math.nan if fd is None else getattr(fd, f"{k}_stderr")
        label = self.recording.source if self.recording is not None else ""
        df = pd.DataFrame([row], index=pd.Index([label], name="run"))
        df["docked"] = df["docked"].astype("boolean")
        return df

    def _windows_frame(self) -> pd.DataFrame:
        """The four straight-line fit windows, one row each.

        Index ``(body, side)``: ``("chaser" | "target", "pre" | "post")``. Columns:
        ``start_s, end_s`` (s from the recording start), ``start_ns, end_ns`` (header
        clock), ``slope_m_s, slope_stderr_m_s`` (velocity along the axis and its error),
        ``n_used, n_total`` (samples), ``noise_m`` (residual scatter), ``limited_by``, and
        the line itself: ``t_ref_s`` (s from the recording start), ``position_m`` and
        ``position_stderr_m`` (along the axis at ``t_ref_s``), so that the fitted line is
        ``position_m + slope_m_s * (t_s - t_ref_s)`` in ``to_pandas("poses")``'s coordinates;
        ``accel_m_s2, accel_stderr_m_s2`` (the model's acceleration, m/s²: when it is not 0
        the model is a parabola, ``+ accel_m_s2 * (t_s - t_ref_s)**2 / 2``, and
        ``slope_m_s`` is the velocity at ``t_ref_s``, the impact instant), ``drag_per_s``
        (a deceleration of the body's own, 1/s) and ``model`` (``"line"``, ``"parabola"``,
        ``"drag"``). The frame's ``attrs["columns"]`` says the same per column.

        Returns
        -------
        pandas.DataFrame
            Four rows.
        """
        import pandas as pd

        recs = [
            {
                "body": w.body,
                "side": w.side,
                "start_s": w.start_s,
                "end_s": w.end_s,
                "start_ns": w.start_ns,
                "end_ns": w.end_ns,
                "slope_m_s": w.slope,
                "slope_stderr_m_s": w.slope_stderr,
                "n_used": w.n_used,
                "n_total": w.n_total,
                "noise_m": w.noise_m,
                "limited_by": w.limited_by,
                "t_ref_s": w.t_ref_s,
                "position_m": w.position_m,
                "position_stderr_m": w.position_stderr_m,
                "accel_m_s2": w.accel_m_s2,
                "accel_stderr_m_s2": w.accel_stderr_m_s2,
                "drag_per_s": w.drag_per_s,
                "model": w.model,
            }
            for w in self.windows
        ]
        df = pd.DataFrame.from_records(recs).set_index(["body", "side"])
        df.attrs["columns"] = {
            "slope_m_s": "velocity along the axis at t_ref_s (the impact instant), m/s; the "
            "line's slope, or the parabola's (drag model's) velocity at t_ref_s",
            "accel_m_s2": "the model's constant acceleration, m/s² (0: a straight line; "
            "otherwise a parabola position_m + slope_m_s dt + accel_m_s2 dt²/2, dt = t_s - "
            "t_ref_s)",
            "drag_per_s": "a velocity-proportional deceleration of the body's own, 1/s",
            "model": "line, parabola or drag",
        }
        return df

    def _require_recording(self, what: str) -> Recording:
        if self.recording is None:
            raise AnalysisError(
                f"{what} needs the recording, and this analysis holds none; analyse the "
                "run again with dockfit.analyze(recording)"
            )
        return self.recording

    def _poses_frame(self) -> pd.DataFrame:
        """Both bodies' positions projected on the approach axis, on the pose clock.

        One row per pose stamp of either body (the two are joined on the stamp; a body
        without a sample at that stamp has NaN). Index ``t_s`` (s from the recording
        start); columns ``t_ns`` (header clock), ``chaser_along_m``, ``chaser_across_m``,
        ``target_along_m``, ``target_across_m``: lab-frame positions along the approach
        axis (Chaser to Target) and across it in the plane of motion, m. Untracked and
        out-of-order samples (those the analysis dropped) are left out.

        Returns
        -------
        pandas.DataFrame
            The projected pose series.

        Raises
        ------
        AnalysisError
            Without a recording.
        """
        import pandas as pd

        rec = self._require_recording("the pose table")
        frames = []
        for name, s in (("chaser", rec.chaser), ("target", rec.target)):
            t_ns, along, across = self._project(s)
            frames.append(
                pd.DataFrame(
                    {f"{name}_along_m": along, f"{name}_across_m": across},
                    index=pd.Index(t_ns, name="t_ns"),
                )
            )
        df = frames[0].join(frames[1], how="outer").sort_index().reset_index()
        df.index = pd.Index(self.seconds_from_start(df["t_ns"].to_numpy()), name="t_s")
        return df

    def _project(self, s: PoseSeries) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
        ok = usable_pose_mask(s)
        pos = np.asarray(s.position_m, dtype=float)[ok]
        t_ns = np.asarray(s.t_ns, dtype=np.int64)[ok]
        return t_ns, pos @ self.approach.vector, pos @ self.approach.lateral

    def _force_frame(self) -> pd.DataFrame:
        """The probe force along the impact axis, on the F/T clock.

        Index ``t_s`` (s from the recording start); columns ``t_ns`` (header clock),
        ``force_n`` (the sensor force minus its local baseline, projected on the dominant
        impact axis, positive in compression, N), ``model_force_n`` (the fitted pulse,
        N) and ``in_contact`` (between the contact start and end). Non-finite samples are
        left out.

        Returns
        -------
        pandas.DataFrame
            The projected force series.

        Raises
        ------
        AnalysisError
            Without a recording.
        """
        import pandas as pd

        w = self._require_recording("the force table").wrench
        F = np.asarray(w.force_n, dtype=float)
        ok = np.all(np.isfinite(F), axis=1)
        t_ns = np.asarray(w.t_ns, dtype=np.int64)[ok]
        im = self.impact
        df = pd.DataFrame(
            {
                "t_ns": t_ns,
                "force_n": im.projected(F[ok], t_ns),
                "model_force_n": im.model_force(t_ns),
                "in_contact": (t_ns >= im.start_ns) & (t_ns <= im.end_ns),
            },
            index=pd.Index(self.seconds_from_start(t_ns), name="t_s"),
        )
        return df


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
