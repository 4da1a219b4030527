"""The result of one simulation: :class:`SimResult` (histories, events, summary numbers)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dockfit._result import ResultBase

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["SimResult"]

FArr = NDArray[np.float64]

#: History attributes of :class:`SimResult` (arrays on ``t``).
HISTORY_NAMES: tuple[str, ...] = ("x_c", "v_c", "x_pt", "v_pt", "x_t", "v_t", "F_i", "F_c")

#: Keys of the spec's ``dockfit simulate`` JSON.
SPEC_KEYS: tuple[str, ...] = (
    "t_imp",
    "u_rel_f",
    "restitution",
    "peak_force",
    "t_en",
    "t_ex",
    "t_tot",
    "docked",
)

#: Resolved parameters carried by a result.
RESOLVED_NAMES: tuple[str, ...] = (
    "m_c",
    "m_t",
    "m_pt",
    "k_c",
    "b_c",
    "k_p",
    "k_d",
    "k_f",
    "b_f",
    "m_f",
    "gamma",
    "k_cp",
    "p",
    "preload",
    "k_i",
    "b_i",
    "b_i_frac",
    "mu",
    "mu_c_ef",
    "d_dc",
    "t_d",
)


class _Evaluator(Protocol):
    def evaluate(self, t: FArr) -> dict[str, FArr]: ...


@dataclass
class SimResult(ResultBase):
    """One simulated impact (like python-control's ``TimeResponseData``).

    It has the shape of every dockfit result (:class:`dockfit._result.ResultBase`):
    :meth:`to_dict`, :meth:`summary`, :meth:`fit_report`, ``_repr_html_``,
    ``to_pandas(kind)`` (``"history"``) and ``plot(kind)`` (``"forces"``, the paper's Fig. 7).

    Time zero is the first probe-drogue contact. Positions are deviations: at ``t = 0``
    ``x_c = x_pt = x_t = 0``, so ``x_c - x_pt`` is the probe deflection (positive when the
    tip is pushed back) and ``x_pt - x_t`` the contact penetration.

    Attributes
    ----------
    t : ndarray
        Dense output grid, s (for plotting; use :meth:`evaluate` for any other times).
    x_c, v_c, x_pt, v_pt, x_t, v_t : ndarray
        Chaser base, probe tip and Target positions (m) and velocities (m/s) on ``t``.
    F_i : ndarray
        Probe-drogue contact force on the tip, N (positive pushes the tip back).
    F_c : ndarray
        Force of the Chaser base (controller or spring, damper and stop) on the tip, N.
    events : list of (float, str)
        Mode switches: ``contact_start``, ``contact_end``, ``stop_lift``, ``stop_hit``.
    contact_intervals : ndarray, shape (k, 2)
        Start and end of every contact, s.
    t_imp : float
        First contact start to last contact end, s.
    u_rel_f : float
        Separation speed ``v_t - v_cm`` (Chaser base + tip centre of mass), m/s.
    restitution : float
        ``u_rel_f / u0``.
    peak_force : float
        Maximum contact force, N.
    peak_force_controller : float
        Maximum ``|F_c|`` during contact, N.
    t_en, t_ex, t_tot : float or None
        Eqs. 3, 24, 1 (None without ``d_dc``), s.
    docked : bool or None
        Eq. 2 (None without ``d_dc`` or ``t_d``).
    mode : str
        ``"impedance"`` or ``"passive"``.
    method : str
        ``"exact"`` or ``"ivp"``.
    u0 : float
        Closing speed at first contact, m/s.
    resolved : dict
        All resolved parameters (also attributes: ``k_c, b_c, k_p, k_d, k_f, b_f, m_f,
        k_i, b_i, b_i_frac, ...``).
    warnings : list of str
        Warnings.
    """

    mode: str
    method: str
    u0: float
    events: list[tuple[float, str]]
    contact_intervals: FArr
    t_imp: float
    u_rel_f: float
    restitution: float
    peak_force: float
    peak_force_controller: float
    t_en: float | None
    t_ex: float | None
    t_tot: float | None
    docked: bool | None
    resolved: dict[str, float | None]
    _traj: _Evaluator = field(repr=False)
    t: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    x_c: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    v_c: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    x_pt: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    v_pt: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    x_t: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    v_t: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    F_i: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    F_c: FArr = field(default_factory=lambda: np.zeros(0), repr=False)
    warnings: list[str] = field(default_factory=list)

    table_kinds: ClassVar[dict[str, str]] = {"history": "_history_frame"}

    def __getattr__(self, name: str) -> Any:
        # resolved parameters as attributes (k_c, b_c, k_i, ...)
        if name in RESOLVED_NAMES:
            return self.__dict__.get("resolved", {}).get(name)
        raise AttributeError(f"'SimResult' object has no attribute {name!r}")

    # -- histories ------------------------------------------------------------------------
    def evaluate(self, t_s: ArrayLike) -> dict[str, FArr]:
        """Exact states and forces at arbitrary times.

        Parameters
        ----------
        t_s : array_like
            Times, s; ``t < 0`` is the free approach (Chaser and tip at ``u0``, Target at
            rest) and times after the last contact are exact free motion.

        Returns
        -------
        dict of ndarray
            ``t`` and ``x_c, v_c, x_pt, v_pt, x_t, v_t`` (m, m/s), ``F_i, F_c`` (N).
        """
        return self._traj.evaluate(np.asarray(t_s, dtype=float))

    def set_grid(self, t: ArrayLike) -> None:
        """Recompute the dense histories on a new time grid.

        Parameters
        ----------
        t : array_like
            Sorted times, s.
        """
        ev = self.evaluate(t)
        self.t = ev["t"]
        for k in HISTORY_NAMES:
            setattr(self, k, ev[k])

    # -- outputs ----------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """Return the spec's simulate keys.

        Returns
        -------
        dict
            ``t_imp, u_rel_f, restitution, peak_force, t_en, t_ex, t_tot, docked``.
        """
        return {k: getattr(self, k) for k in SPEC_KEYS}

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON object of ``dockfit simulate``.

        Returns
        -------
        dict
            The spec keys, ``mode``, ``method``, ``u0``, ``peak_force_controller``,
            ``n_contacts``, ``contact_intervals`` (s), ``events`` (list of
            ``{"t": s, "kind": str}``), ``params`` (resolved parameters) and ``warnings``.
        """
        d: dict[str, Any] = self.summary()
        d.update(
            {
                "mode": self.mode,
                "method": self.method,
                "u0": self.u0,
                "peak_force_controller": self.peak_force_controller,
                "n_contacts": len(self.contact_intervals),
                "contact_intervals": self.contact_intervals.tolist(),
                "events": [{"t": t, "kind": k} for t, k in self.events],
                "params": dict(self.resolved),
                "warnings": list(self.warnings),
            }
        )
        return d

    def fit_report(self) -> str:
        """Return the text ``dockfit simulate`` prints: parameters, times, verdict.

        Returns
        -------
        str
            Multi-line text.
        """
        from dockfit.printfuncs import format_quantity as q

        r = self.resolved
        lines = [
            f"dockfit simulate ({self.mode} mode, {self.method} solver), u0 = {q(self.u0, 'mm/s', 1e3)}",
            f"  probe: k_c = {q(r.get('k_c'), 'N/m')}, b_c = {q(r.get('b_c'), 'N·s/m')}"
            + (
                f", k_f = {q(r.get('k_f'), 'N/m')}, b_f = {q(r.get('b_f'), 'N·s/m')}, "
                f"m_f = {q(r.get('m_f'), 'kg')}"
                if self.mode == "impedance"
                else ""
            )
            + (
                f", pretension p = {q(r.get('p'), 'mm', 1e3)} (preload {q(r.get('preload'), 'N')})"
                if (r.get("preload") or 0) > 0
                else ""
            )
            + (
                f", guide friction f_cp = {q(r.get('f_cp'), 'N')}"
                if (r.get("f_cp") or 0) > 0
                else ""
            ),
            f"  contact: k_i = {q(r.get('k_i'), 'N/m')}, b_i = {q(r.get('b_i'), 'N·s/m')}"
            f" ({q(r.get('b_i_frac'), '', 100, 3)}% of eq. 21)",
            f"  impact time t_imp    {q(self.t_imp, 's', 1, 5)}  ({len(self.contact_intervals)} contact interval(s))",
            f"  separation u_rel_f   {q(self.u_rel_f, 'mm/s', 1e3, 5)}  (restitution {self.restitution:.4f})",
            f"  peak contact force   {q(self.peak_force, 'N')}",
            f"  t_en / t_ex / t_tot  {q(self.t_en, 's')} / {q(self.t_ex, 's')} / {q(self.t_tot, 's')}",
        ]
        if self.docked is not None:
            lines.append(
                f"  docked (t_tot >= t_d = {q(r.get('t_d'), 's')}): {'yes' if self.docked else 'NO'}"
            )
        elif r.get("d_dc") is None:
            lines.append("  (give --d-dc and --t-d for t_tot and the docking verdict)")
        return "\n".join(lines)

    def _history_frame(self) -> pd.DataFrame:
        """Return the histories as a DataFrame indexed by time.

        Returns
        -------
        pandas.DataFrame
            Columns ``x_c, v_c, x_pt, v_pt, x_t, v_t, F_i, F_c``; index ``t`` (s).
        """
        import pandas as pd

        df = pd.DataFrame({k: getattr(self, k) for k in HISTORY_NAMES}, index=self.t)
        df.index.name = "t"
        return df

    def _repr_html_(self) -> str:
        rows = []
        for k in SPEC_KEYS:
            v = getattr(self, k)
            if isinstance(v, float):
                txt = f"{v:.6g}" if math.isfinite(v) else str(v)
            else:
                txt = "—" if v is None else str(v)
            rows.append(f"<tr><th style='text-align:left'>{k}</th><td>{txt}</td></tr>")
        head = (
            f"<p><b>SimResult</b> ({self.mode}, {self.method}), u0 = {self.u0:.6g} m/s, "
            f"{len(self.contact_intervals)} contact(s)</p>"
        )
        return head + "<table>" + "".join(rows) + "</table>"

    def __repr__(self) -> str:
        return (
            f"SimResult(mode={self.mode!r}, method={self.method!r}, u0={self.u0:.6g}, "
            f"t_imp={self.t_imp:.6g}, u_rel_f={self.u_rel_f:.6g}, "
            f"contacts={len(self.contact_intervals)})"
        )
