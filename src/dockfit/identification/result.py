"""Typed results of identification: parameters, springs, cases, cross-validation.

Everything is SI inside; :meth:`IdentifyResult.to_dict` is the ``identify --json`` object of
the spec, ``IdentifyResult.to_pandas(kind)`` gives the same as DataFrames (SI units, units in
``DataFrame.attrs["units"]``), :meth:`IdentifyResult.fit_report` a text report like lmfit's.
"""

from __future__ import annotations

import html as _html
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from dockfit._result import ResultBase

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "PAPER_MEAN_ERRORS",
    "STATUS",
    "CVCase",
    "CaseFit",
    "CrossValidation",
    "ErrorSummary",
    "IdentifyResult",
    "NoiseModel",
    "ParameterEstimate",
    "RoundTrip",
    "SpringFit",
]

#: The statuses of an identified parameter.
STATUS: tuple[str, ...] = ("identified", "bound", "not identifiable", "given")
#: The paper's own mean errors (%, relative to the experiment), Tables 1-3.
PAPER_MEAN_ERRORS: dict[str, float] = {"u_rel_f": 12.5, "t_imp": 8.7, "t_tot": 10.3}

_UNITS_SPRING = {
    "k_cp": "N/m",
    "k_cp_nominal": "N/m",
    "k_cp_stderr": "N/m",
    "p": "m",
    "p_stderr": "m",
    "p_bound": "m",
    "b_c": "N s/m",
    "b_c_stderr": "N s/m",
    "b_c_bound": "N s/m",
    "f_cp": "N",
    "f_cp_stderr": "N",
    "f_cp_bound": "N",
    "p_eq13": "m",
    "p_eq13_stderr": "m",
    "p_eq13_k_c": "m",
    "p_eq13_k_c_stderr": "m",
    "p_eq13_t_imp": "m",
    "p_eq13_t_imp_stderr": "m",
    "p_campaign": "m",
    "chi2": "1",
    "dof": "1",
}
_UNITS_CASE = {
    "k_cp": "N/m",
    "u_rel_0": "m/s",
    "mu": "kg",
    "mu_slow": "kg",
    "t_imp": "s",
    "t_imp_sigma": "s",
    "t_imp_sim": "s",
    "z_t_imp": "1",
    "u_rel_f": "m/s",
    "u_rel_f_sigma": "m/s",
    "u_rel_f_sim": "m/s",
    "z_u_rel_f": "1",
    "k_c": "N/m",
    "k_c_stderr": "N/m",
    "k_c_given": "N/m",
    "k_c_eq13": "N/m",
    "restitution": "1",
    "zeta": "1",
    "b_eq19": "N s/m",
    "b_c_eq20": "N s/m",
    "b_i_eq19": "N s/m",
    "d_dc": "m",
}


def _f(v: Any) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _fmt(v: float | None, scale: float, unit: str, se: float | None = None) -> str:
    if v is None or not math.isfinite(v):
        return "unknown"
    s = f"{v * scale:.4g}"
    if se is not None and math.isfinite(se):
        s += f" ± {se * scale:.2g}"
    return f"{s} {unit}"


@dataclass
class ParameterEstimate:
    """One identified parameter with its uncertainty and status.

    Attributes
    ----------
    name : str
        The ``simulate`` parameter key (``p``, ``b_c``, ``k_cp``, ``d_dc``).
    value : float or None
        The estimate, SI (None when not identifiable).
    stderr : float or None
        One-sigma standard error (None unless ``status == "identified"``).
    status : str
        ``"identified"``, ``"bound"`` (the estimate sits on a limit: only a one-sided
        ``bound`` is known), ``"not identifiable"`` or ``"given"`` (held at the campaign's
        value).
    unit : str
        SI unit.
    bound : float or None
        For ``"bound"``: the one-sided 95 % bound that the data set.
    bound_side : str or None
        ``"upper"`` (the parameter is at most ``bound``) or ``"lower"`` (at least).
    note : str
        Why, in words, where the status is not ``"identified"``.
    """

    name: str
    value: float | None
    stderr: float | None
    status: str
    unit: str
    bound: float | None = None
    bound_side: str | None = None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The spec's keys: ``NAME``, ``NAME_stderr``, ``NAME_status``, ``NAME_bound`` ...

        Returns
        -------
        dict
            JSON-able.
        """
        n = self.name
        out: dict[str, Any] = {
            n: _f(self.value),
            f"{n}_stderr": _f(self.stderr) if self.status == "identified" else None,
            f"{n}_status": self.status,
            f"{n}_bound": _f(self.bound),
            f"{n}_bound_side": self.bound_side,
        }
        if self.note:
            out[f"{n}_note"] = self.note
        return out

    def text(self, scale: float = 1.0, unit: str | None = None) -> str:
        """The estimate as text, e.g. ``1.02 ± 0.03 mm`` or ``<= 0.12 mm (bound)``.

        Parameters
        ----------
        scale : float, optional
            Multiplier for display (1e3 for mm).
        unit : str, optional
            Display unit (default the SI unit).

        Returns
        -------
        str
            One line.
        """
        u = self.unit if unit is None else unit
        if self.status == "bound" and self.bound is not None:
            op = "<=" if self.bound_side == "upper" else ">="
            lim = _fmt(self.value, scale, u)
            return (
                f"{op} {self.bound * scale:.3g} {u} (one-sided 95 %; the fit is at its limit {lim})"
            )
        if self.status == "not identifiable":
            return "not identifiable" + (
                f" (used {_fmt(self.value, scale, u)})" if self.value is not None else ""
            )
        return _fmt(self.value, scale, u, self.stderr)

    def labelled(self, scale: float = 1.0, unit: str | None = None) -> str:
        """The estimate with its name: ``p = 1.02 ± 0.03 mm`` or ``p <= 0.12 mm (...)``.

        Parameters
        ----------
        scale : float, optional
            Multiplier for display.
        unit : str, optional
            Display unit.

        Returns
        -------
        str
            One line.
        """
        t = self.text(scale, unit)
        if self.status == "bound" and self.bound is not None:
            return f"{self.name} {t}"
        if self.status == "not identifiable":
            return f"{self.name} {t}"
        return f"{self.name} = {t}"


@dataclass
class NoiseModel:
    """The measurement-error model of one measured quantity.

    Attributes
    ----------
    quantity : str
        ``t_imp``, ``u_rel_f`` or ``d_dc``.
    source : str
        ``"stderr"``, ``"scatter"``, ``"stderr + scatter"`` or ``"unknown"``.
    sigma : float or None
        The common absolute error where estimated from the scatter (SI).
    factor : float
        Scale factor applied to given standard errors (PDG rule, >= 1).
    dof : float
        Degrees of freedom of the scatter.
    widening : float or None
        Factor on the standard errors of the parameters resting on this quantity: the
        Student-t widening of ``dof`` with an estimated scale (two standard errors stay a
        95 % interval with few cases), 1 with given errors.
    """

    quantity: str
    source: str
    sigma: float | None
    factor: float
    dof: float
    widening: float | None = 1.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form.

        Returns
        -------
        dict
            ``source, sigma, birge_factor, dof, stderr_widening``.
        """
        return {
            "source": self.source,
            "sigma": _f(self.sigma),
            "birge_factor": self.factor,
            "dof": _f(self.dof),
            "stderr_widening": _f(self.widening),
        }


@dataclass
class SpringFit:
    """What identification found for one spring (one nominal ``k_cp``).

    Attributes
    ----------
    k_cp_nominal : float
        The campaign's ``k_cp``, N/m.
    cases : list of str
        Its cases.
    k_cp, p, b_c : ParameterEstimate
        The ``simulate`` parameters: spring stiffness (``"given"`` unless ``free_k_cp``),
        physical pretension (the preload length of ``simulate --mode passive --p``) and the
        probe damping in parallel with the spring (``"given"`` 0 in the friction model).
    f_cp : ParameterEstimate or None
        The Coulomb friction of the probe's guide (``simulate --f-cp``), N: identified in the
        friction loss model, ``"given"`` 0 in the viscous one.
    p_eq13, p_eq13_stderr : float or None
        The paper's describing-function pretension (eq. 13, the spec's amplitude), m.
    p_eq13_source : str or None
        ``"campaign k_c"`` or ``"t_imp"``.
    p_eq13_k_c, p_eq13_k_c_stderr : float or None
        Eq. 13 fitted to the campaign's ``k_c`` column, m.
    p_eq13_k_c_outliers : list of str
        Cases whose ``k_c`` is an outlier of that fit.
    p_eq13_t_imp, p_eq13_t_imp_stderr : float or None
        Eq. 13 with eq. 14 fitted to the measured ``t_imp``, m.
    p_campaign : float or None
        The pretension the campaign's ``p`` column states for this spring (its cases agree),
        m; not used by the fit, compared with ``p`` and ``p_eq13`` (a warning when it is far
        from the physical ``p``).
    covariance_names : list of str
        Names of :attr:`covariance` (the identified ones of ``p, b_c, k_cp, d_dc``).
    covariance : list of list of float
        Joint covariance, SI.
    outliers : list of str
        Cases with a measurement left out of the fit.
    n_t_imp, n_u_rel_f : int
        Measurements used.
    chi2 : float or None
        Sum of squared whitened residuals.
    dof : float or None
        Its degrees of freedom.
    lmfit_names : dict of str to str
        The names of this spring's parameters (``p``, ``b_c``, ``k_cp``) in the lmfit
        Parameters of :attr:`IdentifyResult.lmfit_result`.
    """

    k_cp_nominal: float
    cases: list[str]
    k_cp: ParameterEstimate
    p: ParameterEstimate
    b_c: ParameterEstimate
    f_cp: ParameterEstimate | None = None
    p_eq13: float | None = None
    p_eq13_stderr: float | None = None
    p_eq13_source: str | None = None
    p_eq13_k_c: float | None = None
    p_eq13_k_c_stderr: float | None = None
    p_eq13_k_c_outliers: list[str] = field(default_factory=list)
    p_eq13_t_imp: float | None = None
    p_eq13_t_imp_stderr: float | None = None
    p_campaign: float | None = None
    covariance_names: list[str] = field(default_factory=list)
    covariance: list[list[float]] = field(default_factory=list)
    outliers: list[str] = field(default_factory=list)
    n_t_imp: int = 0
    n_u_rel_f: int = 0
    chi2: float | None = None
    dof: float | None = None
    lmfit_names: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The spring object of the ``identify`` JSON.

        Returns
        -------
        dict
            ``k_cp, k_cp_nominal, cases``; per parameter ``NAME, NAME_stderr, NAME_status,
            NAME_bound``; ``covariance {names, matrix}``; the ``p_eq13*`` keys; counts.
        """
        out: dict[str, Any] = {"k_cp_nominal": self.k_cp_nominal, "cases": list(self.cases)}
        for est in self._estimates():
            out.update(est.to_dict())
        out.update(
            {
                "covariance": {"names": list(self.covariance_names), "matrix": self.covariance},
                "p_eq13": _f(self.p_eq13),
                "p_eq13_stderr": _f(self.p_eq13_stderr),
                "p_eq13_source": self.p_eq13_source,
                "p_eq13_k_c": _f(self.p_eq13_k_c),
                "p_eq13_k_c_stderr": _f(self.p_eq13_k_c_stderr),
                "p_eq13_k_c_outliers": list(self.p_eq13_k_c_outliers),
                "p_eq13_t_imp": _f(self.p_eq13_t_imp),
                "p_eq13_t_imp_stderr": _f(self.p_eq13_t_imp_stderr),
                "p_campaign": _f(self.p_campaign),
                "outliers": list(self.outliers),
                "n_t_imp": self.n_t_imp,
                "n_u_rel_f": self.n_u_rel_f,
                "chi2": _f(self.chi2),
                "dof": _f(self.dof),
            }
        )
        return out

    def _estimates(self) -> list[ParameterEstimate]:
        return [e for e in (self.k_cp, self.p, self.b_c, self.f_cp) if e is not None]

    def correlation(self) -> list[list[float]]:
        """The correlation matrix of :attr:`covariance`.

        Returns
        -------
        list of list of float
            Same order as :attr:`covariance_names`.
        """
        c = self.covariance
        n = len(c)
        return [
            [
                c[i][j] / math.sqrt(c[i][i] * c[j][j]) if c[i][i] > 0 and c[j][j] > 0 else math.nan
                for j in range(n)
            ]
            for i in range(n)
        ]

    def fit_report(self) -> str:
        """Text report of this spring, in the manner of lmfit's ``fit_report``.

        Returns
        -------
        str
            Multi-line text.
        """
        lines = [
            f"[[Spring k_cp = {self.k_cp_nominal:g} N/m]] cases {', '.join(self.cases)}",
            f"    # t_imp, u_rel_f used = {self.n_t_imp}, {self.n_u_rel_f}",
            f"    chi-square            = {_fmt(self.chi2, 1.0, '')}".rstrip(),
            f"    degrees of freedom    = {_fmt(self.dof, 1.0, '')}".rstrip(),
            "[[Variables]]",
            f"    p:     {self.p.text(1e3, 'mm')}  [{self.p.status}]",
            f"    b_c:   {self.b_c.text(1.0, 'N s/m')}  [{self.b_c.status}]",
            *(
                [f"    f_cp:  {self.f_cp.text(1.0, 'N')}  [{self.f_cp.status}]"]
                if self.f_cp is not None
                else []
            ),
            f"    k_cp:  {self.k_cp.text(1.0, 'N/m')}  [{self.k_cp.status}]",
            f"    p_eq13 (eq. 13, from {self.p_eq13_source or 'no k_c column and no t_imp'}): "
            f"{_fmt(self.p_eq13, 1e3, 'mm', self.p_eq13_stderr)}",
        ]
        for e in self._estimates():
            if e.note:
                lines.append(f"    note ({e.name}): {e.note}")
        if len(self.covariance_names) > 1:
            lines.append("[[Correlations]]")
            corr = self.correlation()
            for i, a in enumerate(self.covariance_names):
                for j in range(i + 1, len(self.covariance_names)):
                    lines.append(f"    C({a}, {self.covariance_names[j]}) = {corr[i][j]:+.4f}")
        if self.outliers:
            lines.append(f"    outliers: {', '.join(self.outliers)}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><td>{_html.escape(e.name)}</td><td>{_html.escape(e.text(*sc))}</td>"
            f"<td>{_html.escape(e.status)}</td></tr>"
            for e, sc in (
                (self.p, (1e3, "mm")),
                (self.b_c, (1.0, "N s/m")),
                *([(self.f_cp, (1.0, "N"))] if self.f_cp is not None else []),
                (self.k_cp, (1.0, "N/m")),
            )
        )
        return (
            f"<h4>Spring k_cp = {self.k_cp_nominal:g} N/m ({_html.escape(', '.join(self.cases))})</h4>"
            f"<table><tr><th>parameter</th><th>estimate</th><th>status</th></tr>{rows}</table>"
            f"<p>p_eq13 = {_html.escape(_fmt(self.p_eq13, 1e3, 'mm', self.p_eq13_stderr))}</p>"
        )


@dataclass
class CaseFit:
    """Per-case quantities: the round trip and the paper's model inverted.

    Attributes
    ----------
    case : str
        Label.
    k_cp : float
        The spring's nominal stiffness, N/m.
    u_rel_0 : float
        Closing speed, m/s.
    mu, mu_slow : float
        Two-body mass of eq. 22 and of the slow mode with the tip, kg.
    t_imp, t_imp_sigma, t_imp_sim, z_t_imp : float or None
        Measured impact time, its error as used, the simulator's at the identified
        parameters (the round trip), and ``(measured - simulated) / sigma``.
    u_rel_f, u_rel_f_sigma, u_rel_f_sim, z_u_rel_f : float or None
        The same for the separation speed.
    k_c, k_c_stderr : float or None
        Stiffness the measured ``t_imp`` implies by eq. 14 (paper's damping), N/m.
    k_c_given : float or None
        The campaign's ``k_c``.
    k_c_eq13 : float or None
        Eq. 13 with the spring's ``p_eq13``.
    restitution, zeta : float or None
        Measured ``u_rel_f / u_rel_0`` and the Kelvin-Voigt damping ratio it implies.
    b_eq19 : float or None
        The series damping (eq. 19's ``b``) that restitution needs, N·s/m.
    b_c_eq20 : float or None
        Eq. 20's probe damping (or the campaign's ``b_c``), N·s/m.
    b_i_eq19 : float or None
        Eq. 19 inverted for the contact damping (None: eq. 19 cannot explain the losses).
    b_i_eq19_explained : bool or None
        Whether eq. 19's dampers in series can produce the measured losses.
    damping_note : str or None
        The explanation when they cannot.
    d_dc : float or None
        Cavity length this case implies (eqs. 1, 3, 24), m.
    outlier : bool
        Some measurement of this case was left out.
    outlier_reasons : list of str
        Why.
    outlier_k_c : bool
        The campaign's ``k_c`` is an outlier of its spring's eq. 13 fit.
    """

    case: str
    k_cp: float
    u_rel_0: float
    mu: float
    mu_slow: float
    t_imp: float | None = None
    t_imp_sigma: float | None = None
    t_imp_sim: float | None = None
    z_t_imp: float | None = None
    u_rel_f: float | None = None
    u_rel_f_sigma: float | None = None
    u_rel_f_sim: float | None = None
    z_u_rel_f: float | None = None
    k_c: float | None = None
    k_c_stderr: float | None = None
    k_c_given: float | None = None
    k_c_eq13: float | None = None
    restitution: float | None = None
    zeta: float | None = None
    b_eq19: float | None = None
    b_c_eq20: float | None = None
    b_i_eq19: float | None = None
    b_i_eq19_explained: bool | None = None
    damping_note: str | None = None
    d_dc: float | None = None
    outlier: bool = False
    outlier_reasons: list[str] = field(default_factory=list)
    outlier_k_c: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The case object of the ``identify`` JSON.

        Returns
        -------
        dict
            Every field, SI.
        """
        out: dict[str, Any] = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            out[k] = list(v) if isinstance(v, list) else (_f(v) if isinstance(v, float) else v)
        return out


@dataclass
class ErrorSummary:
    """Mean absolute prediction error of one quantity and model.

    Attributes
    ----------
    mean_abs_pct : float or None
        Mean of ``|pred - meas| / meas``, %.
    n : int
        Cases with both values.
    """

    mean_abs_pct: float | None
    n: int


@dataclass
class CVCase:
    """Leave-one-out predictions of one case.

    Attributes
    ----------
    case : str
        Label.
    t_imp, u_rel_f, t_tot : float or None
        Measured, SI.
    t_imp_identified, u_rel_f_identified, t_tot_identified : float or None
        The simulator with the parameters identified on the other cases.
    t_imp_theory, u_rel_f_theory, t_tot_theory : float or None
        The paper's model (eq. 14, eq. 20 Kelvin-Voigt restitution, the campaign's ``k_c``).
    t_imp_sim, u_rel_f_sim, t_tot_sim : float or None
        The simulator with the paper's model parameters.
    d_dc_train : float or None
        ``d_dc`` identified on the other cases, m.
    errors : dict of str to float or None
        ``e_<quantity>_<model>_pct``.
    """

    case: str
    t_imp: float | None
    u_rel_f: float | None
    t_tot: float | None
    t_imp_identified: float | None
    u_rel_f_identified: float | None
    t_tot_identified: float | None
    t_imp_theory: float | None
    u_rel_f_theory: float | None
    t_tot_theory: float | None
    t_imp_sim: float | None
    u_rel_f_sim: float | None
    t_tot_sim: float | None
    d_dc_train: float | None
    errors: dict[str, float | None] = field(default_factory=dict)

    def value(self, quantity: str, model: str | None = None) -> float | None:
        """A measured (``model=None``) or predicted value.

        Parameters
        ----------
        quantity : str
            ``t_imp``, ``u_rel_f`` or ``t_tot``.
        model : str, optional
            ``identified``, ``theory`` or ``sim``.

        Returns
        -------
        float or None
            The value.
        """
        v: float | None = getattr(self, quantity if model is None else f"{quantity}_{model}")
        return v

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (the old ``cv.cases`` rows).

        Returns
        -------
        dict
            Every value and error.
        """
        out: dict[str, Any] = {
            k: (_f(getattr(self, k)) if k != "case" else self.case)
            for k in self.__dataclass_fields__
            if k != "errors"
        }
        out.update({k: _f(v) for k, v in self.errors.items()})
        return out


@dataclass
class CrossValidation:
    """Leave-one-out cross-validated prediction errors.

    Attributes
    ----------
    method : str
        What was done, in words.
    errors : dict
        ``errors[quantity][model]`` (:class:`ErrorSummary`), quantities ``t_imp, u_rel_f,
        t_tot``, models ``theory, sim, identified``.
    cases : list of CVCase
        Per case.
    """

    method: str
    errors: dict[str, dict[str, ErrorSummary]]
    cases: list[CVCase]

    def error(self, quantity: str, model: str) -> float | None:
        """Mean absolute error (%) of one quantity and model.

        Parameters
        ----------
        quantity : str
            ``t_imp``, ``u_rel_f`` or ``t_tot``.
        model : str
            ``theory``, ``sim`` or ``identified``.

        Returns
        -------
        float or None
            %.
        """
        e = self.errors.get(quantity, {}).get(model)
        return e.mean_abs_pct if e is not None else None

    def to_dict(self) -> dict[str, Any]:
        """The ``cv`` object of the ``identify`` JSON.

        Returns
        -------
        dict
            ``method, errors, cases``.
        """
        errs: dict[str, Any] = {}
        for q, per in self.errors.items():
            errs[q] = {m: {"mean_abs_pct": _f(e.mean_abs_pct), "n": e.n} for m, e in per.items()}
            errs[q]["paper_printed_mean_pct"] = PAPER_MEAN_ERRORS.get(q)
        return {"method": self.method, "errors": errs, "cases": [c.to_dict() for c in self.cases]}

    def to_pandas(self) -> pd.DataFrame:
        """Per-case predictions as a DataFrame indexed by ``case`` (SI; units in ``attrs``).

        Returns
        -------
        pandas.DataFrame
            One row per case.
        """
        import pandas as pd

        rows = [c.to_dict() for c in self.cases]
        df = pd.DataFrame(rows).set_index("case")
        df.attrs["units"] = {
            c: (
                "%"
                if c.endswith("_pct")
                else ("m/s" if c.startswith("u_rel") else "m" if c.startswith("d_dc") else "s")
            )
            for c in df.columns
        }
        return df


@dataclass
class RoundTrip:
    """How well simulating the identified parameters reproduces one measured quantity.

    Attributes
    ----------
    quantity : str
        ``t_imp`` or ``u_rel_f``.
    n : int
        Inlier measurements.
    n_within_2_sigma : int
        Of them, within 2 sigma of the simulation.
    max_abs_z : float or None
        Largest ``|z|`` of the inliers.
    chi2 : float or None
        Sum of ``z**2`` of the inliers.
    """

    quantity: str
    n: int
    n_within_2_sigma: int
    max_abs_z: float | None
    chi2: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form.

        Returns
        -------
        dict
            The fields.
        """
        return {
            "n": self.n,
            "n_within_2_sigma": self.n_within_2_sigma,
            "max_abs_z": _f(self.max_abs_z),
            "chi2": _f(self.chi2),
        }


@dataclass
class LossChoice:
    """Which loss model the springs were fitted with, and why.

    Attributes
    ----------
    selected : str
        ``"viscous"`` (the probe damper ``b_c``) or ``"friction"`` (the guide's ``f_cp``).
    how : str
        ``"auto"`` (the better fit of both) or ``"given"`` (asked for).
    chi2 : dict of str to float
        Chi-square of each model fitted, at the viscous fit's error scale.
    rule : str
        The selection rule, in words.
    """

    selected: str
    how: str
    chi2: dict[str, float]
    rule: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The JSON's ``loss_model`` object.

        Returns
        -------
        dict
            ``selected, how, chi2, rule``.
        """
        return {
            "selected": self.selected,
            "how": self.how,
            "chi2": {k: _f(v) for k, v in self.chi2.items()},
            "rule": self.rule,
        }

    def text(self) -> str:
        """One line: the model and the chi-squares.

        Returns
        -------
        str
            E.g. ``friction (auto; chi2 viscous 17.0, friction 15.6)``.
        """
        c = ", ".join(f"{k} {v:.4g}" for k, v in self.chi2.items() if math.isfinite(v))
        return f"{self.selected} ({self.how}" + (f"; chi2 {c})" if c else ")")


@dataclass
class IdentifyResult(ResultBase):
    """What :func:`dockfit.identification.identify_campaign` found.

    It has the shape of every dockfit result (:class:`dockfit._result.ResultBase`):
    :meth:`to_dict`, :meth:`summary`, :meth:`fit_report`, ``_repr_html_``,
    ``to_pandas(kind)`` (``"springs"``, ``"cases"``, ``"cross_validation"``) and
    ``plot(kind)`` (``"stiffness"``, ``"round_trip"``, ``"cv"``).

    Attributes
    ----------
    springs : list of SpringFit
        One per distinct ``k_cp``.
    cases : list of CaseFit
        One per case, in campaign order.
    d_dc, d_dc_stderr : float or None
        Cavity length across the campaign, m.
    d_dc_status : str
        ``"identified"`` or ``"not identifiable"``.
    d_dc_outliers : list of str
        Cases left out of ``d_dc``.
    noise : dict of str to NoiseModel
        Measurement-error model per quantity.
    round_trip : dict of str to RoundTrip
        Simulated against measured, per quantity.
    warnings : list of str
        What the data cannot explain or determine.
    cv : CrossValidation or None
        Leave-one-out cross-validation.
    free_k_cp : bool
        Whether ``k_cp`` was fitted.
    simulated : bool
        Whether the simulator corrected the closed form (and made the round trip).
    model : str
        The model, in words.
    outlier_rule : str
        The outlier rule, in words.
    fit_record : dockfit.identification.solver.FitRecord or None
        The final fit of the springs as plain data (see :attr:`lmfit_result`).
    loss_model : LossChoice or None
        The springs' loss model (viscous ``b_c`` or friction ``f_cp``) and why.
    lmfit_result : lmfit.MinimizerResult or None
        lmfit's result of the final fit of the springs (all springs in one Parameters set,
        names in :attr:`SpringFit.lmfit_names`; parameters that ended on a bound held there);
        None when nothing was fitted. Its ``params`` carry the same values and standard
        errors as :attr:`springs` (the residuals are whitened by the final noise model).
    """

    springs: list[SpringFit]
    cases: list[CaseFit]
    d_dc: float | None
    d_dc_stderr: float | None
    d_dc_status: str
    d_dc_outliers: list[str]
    noise: dict[str, NoiseModel]
    round_trip: dict[str, RoundTrip]
    warnings: list[str]
    cv: CrossValidation | None = None
    free_k_cp: bool = False
    simulated: bool = True
    model: str = ""
    outlier_rule: str = ""
    fit_record: Any = field(default=None, repr=False, compare=False)
    loss_model: LossChoice | None = None

    table_kinds: ClassVar[dict[str, str]] = {
        "springs": "_springs_frame",
        "cases": "_cases_frame",
        "cross_validation": "_cv_frame",
    }

    @property
    def lmfit_result(self) -> Any:
        """lmfit's ``MinimizerResult`` of the final spring fit, or None (lmfit imported here).

        Built from :attr:`fit_record` (:class:`dockfit.identification.solver.FitRecord`): the
        Parameters (named as :attr:`SpringFit.lmfit_names` says) with bounds, ``vary``,
        ``stderr`` and ``correl``, and lmfit's fit statistics.
        """
        return None if self.fit_record is None else self.fit_record.to_lmfit()

    def lmfit_report(self) -> str:
        """lmfit's own ``fit_report`` of the final spring fit.

        Returns
        -------
        str
            :func:`lmfit.fit_report` of :attr:`lmfit_result` (lmfit imported here), or a line
            saying that nothing was fitted.
        """
        if self.lmfit_result is None:
            return "no lmfit fit: the campaign has no t_imp or u_rel_f to fit"
        import lmfit

        return str(lmfit.fit_report(self.lmfit_result))

    def spring(self, k_cp: float) -> SpringFit:
        """The spring with this nominal ``k_cp``.

        Parameters
        ----------
        k_cp : float
            N/m.

        Returns
        -------
        SpringFit
            The spring.
        """
        for s in self.springs:
            if s.k_cp_nominal == k_cp:
                return s
        raise KeyError(k_cp)

    def case(self, label: str) -> CaseFit:
        """The case with this label.

        Parameters
        ----------
        label : str
            Case label.

        Returns
        -------
        CaseFit
            The case.
        """
        for c in self.cases:
            if c.case == label:
                return c
        raise KeyError(label)

    def to_dict(self) -> dict[str, Any]:
        """The ``identify --json`` object of the spec.

        Returns
        -------
        dict
            ``springs, cases, d_dc, d_dc_stderr, d_dc_status, d_dc_outliers, noise,
            round_trip, outlier_rule, model, loss_model, free_k_cp, warnings, cv``.
        """
        from dockfit._jsonutil import to_jsonable

        out: dict[str, Any] = to_jsonable(
            {
                "springs": [s.to_dict() for s in self.springs],
                "cases": [c.to_dict() for c in self.cases],
                "d_dc": self.d_dc,
                "d_dc_stderr": self.d_dc_stderr,
                "d_dc_status": self.d_dc_status,
                "d_dc_outliers": self.d_dc_outliers,
                "free_k_cp": self.free_k_cp,
                "simulated": self.simulated,
                "model": self.model,
                "loss_model": self.loss_model.to_dict() if self.loss_model is not None else None,
                "noise": {q: n.to_dict() for q, n in self.noise.items()},
                "round_trip": {q: r.to_dict() for q, r in self.round_trip.items()},
                "outlier_rule": self.outlier_rule,
                "warnings": self.warnings,
                "cv": self.cv.to_dict() if self.cv is not None else None,
            }
        )
        return out

    def summary(self) -> dict[str, Any]:
        """Same as :meth:`to_dict`.

        Returns
        -------
        dict
            The JSON-able summary.
        """
        return self.to_dict()

    def fit_report(self) -> str:
        """Text report: each spring's fit, ``d_dc``, the noise model and the warnings.

        Returns
        -------
        str
            Multi-line text.
        """
        lines = [s.fit_report() for s in self.springs]
        if self.loss_model is not None:
            lines.append(f"[[Loss model]]\n    {self.loss_model.text()}")
        lines.append(
            "[[Cavity]]\n    d_dc: "
            + (
                _fmt(self.d_dc, 1e3, "mm", self.d_dc_stderr)
                if self.d_dc_status == "identified"
                else "not identifiable"
            )
        )
        if self.d_dc_outliers:
            lines.append(f"    d_dc outliers: {', '.join(self.d_dc_outliers)}")
        lines.append("[[Noise]]")
        for q, n in self.noise.items():
            sig = f", sigma = {n.sigma:.3g}" if n.sigma is not None else ""
            wide = (
                f", stderrs widened x{n.widening:.3g} (Student-t)"
                if n.widening is not None and n.widening > 1.0
                else ""
            )
            lines.append(
                f"    {q}: {n.source}{sig}, scale factor {n.factor:.3g}, dof {n.dof:.3g}{wide}"
            )
        lines.append("[[Round trip]] (the simulator at the identified parameters)")
        for q, r in self.round_trip.items():
            lines.append(
                f"    {q}: {r.n_within_2_sigma} of {r.n} within 2 sigma, max |z| = {_fmt(r.max_abs_z, 1.0, '')}".rstrip()
            )
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def _springs_frame(self) -> pd.DataFrame:
        """One row per spring, indexed by ``k_cp_nominal`` (SI, units in ``attrs["units"]``)."""
        import pandas as pd

        srows = []
        for s in self.springs:
            d = s.to_dict()
            d.pop("covariance")
            d["cases"] = ", ".join(d["cases"])
            d["outliers"] = ", ".join(d["outliers"])
            d["p_eq13_k_c_outliers"] = ", ".join(d["p_eq13_k_c_outliers"])
            srows.append(d)
        springs = pd.DataFrame(srows).set_index("k_cp_nominal")
        springs.attrs["units"] = {
            c: u for c, u in _UNITS_SPRING.items() if c in springs.columns or c == "k_cp_nominal"
        }
        return springs

    def _cases_frame(self) -> pd.DataFrame:
        """One row per case, indexed by ``case`` (SI, units in ``attrs["units"]``)."""
        import pandas as pd

        crows = []
        for c in self.cases:
            d = c.to_dict()
            d["outlier_reasons"] = "; ".join(d["outlier_reasons"])
            crows.append(d)
        cases = pd.DataFrame(crows).set_index("case")
        cases.attrs["units"] = {c: u for c, u in _UNITS_CASE.items() if c in cases.columns}
        return cases

    def _cv_frame(self) -> pd.DataFrame:
        """Leave-one-out predictions, indexed by ``case``."""
        from dockfit.errors import AnalysisError

        if self.cv is None:
            raise AnalysisError(
                "no cross-validation in this result; call identify_campaign(..., cv=True)"
            )
        return self.cv.to_pandas()

    def _repr_html_(self) -> str:
        parts = ["<h4>Springs</h4>", self._springs_frame().to_html(na_rep="")]
        d_txt = (
            _fmt(self.d_dc, 1e3, "mm", self.d_dc_stderr)
            if self.d_dc_status == "identified"
            else "not identifiable"
        )
        parts.append(f"<p>d_dc = {_html.escape(d_txt)}</p>")
        parts += [
            "<h4>Cases</h4>",
            self._cases_frame().to_html(na_rep="", float_format=lambda v: f"{v:.4g}"),
        ]
        if self.warnings:
            parts.append(
                "<ul>" + "".join(f"<li>{_html.escape(w)}</li>" for w in self.warnings) + "</ul>"
            )
        return "\n".join(parts)
