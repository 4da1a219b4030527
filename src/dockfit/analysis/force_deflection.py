"""Force against deflection through the contact: the preloaded spring and damper of a run.

During the contact the probe force the F/T sensor reads and the relative displacement of
the two bodies obey, for a (pretensioned) passive probe spring,

    F = P + k y + b y'

with ``y`` the deflection (the change of the Chaser-CoM-minus-Target-CoM distance along
the approach axis since the contact start, positive when the bodies close), ``P = k_cp p``
the preload step of a pretensioned spring (0 for a linear one), ``k`` the probe stiffness
(``k_cp``, in series with the very stiff probe-drogue contact ``k_i``: ``k_cp k_i / (k_cp +
k_i)``, 0.1-0.4 % below ``k_cp`` for ``k_i = 1e5 N/m``) and ``b`` the probe damping
(``b_c``). :func:`fit_force_deflection` estimates ``P, k, b`` with standard errors by linear
least squares from one recording.

The two sensors and their clocks
--------------------------------
The F/T sensor samples at 0.5-7 kHz with about 0.01-0.05 N of noise; the mocap samples
each body at 120-960 Hz with about 0.2-0.5 mm of noise per coordinate, which is 5-10 % of
a deflection of a few mm and, differentiated sample to sample, a velocity noise far above
the closing speed. The mocap is therefore not interpolated sample by sample onto the F/T
clock: each body's axial position over the contact is fitted by a low-order Chebyshev
series (least squares; the degree, :data:`MIN_DEGREE` to :data:`MAX_DEGREE`, chosen by BIC; one 5-sigma
clipping pass), which represents the smooth damped half-oscillation of the contact to far
below the noise, and that series and its derivative are evaluated at the F/T stamps. The
zero of ``y`` (the distance at the contact start) comes from the two bodies' straight-line
fits BEFORE the impact (free flight, long windows, so it is known to a few hundredths of
a mm), not from the end of the in-contact series, where a polynomial fit is least certain.

Which samples
-------------
The F/T samples within ``guard`` of either end of the contact interval are left out
(``guard = max(GUARD_S, 3 sigma)`` of the contact-edge times): in the first milliseconds
the probe tip (a few grams on the stiff contact) rings and the Kelvin-Voigt contact
damping adds a ``b_i u0`` jump, at the end a pretensioned tip lands on its stop (the force
drops by ``P`` in a few ms), and the contact edges themselves are known to about a
millisecond only. In between the relation above holds to the F/T noise (checked against
the exact simulator, :mod:`dockfit.sim`).

Standard errors
---------------
The covariance of ``(P, k, b)`` adds (a) the F/T noise (residual scatter, inflated for
serially correlated residuals), (b) the uncertainty of both bodies' in-contact series
(propagated through the regression by its Jacobian), (c) the uncertainty of the zero of
``y`` (the pre-impact line fits and the contact-start time), and (d) for a CSV run with an
estimated F/T clock offset, that offset's uncertainty (a shift of ``y`` against ``F``).

Only numpy is imported (this runs on the ``analyze --json`` path). Times are float seconds
from the analysis reference stamp, positions m, forces N.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev as C  # noqa: N812
from numpy.typing import NDArray

from dockfit._robust import mad_sigma
from dockfit.analysis.kinematics import BodyKinematics, LineFit
from dockfit.errors import AnalysisError, NoImpactError

__all__ = ["GUARD_S", "MAX_DEGREE", "ForceDeflectionFit", "fit_force_deflection"]

FloatArray = NDArray[np.float64]

#: Shortest exclusion at each end of the contact, s (tip ringing, the b_i u0 jump, the
#: stop landing of a pretensioned tip all last a few ms).
GUARD_S = 0.015
#: Lowest and highest degree of the Chebyshev series of a body's position over the contact.
#: Degree 4 represents the contact's damped half-oscillation to below 1e-3 of the
#: deflection (checked noise-free against the simulator); degrees 2-3 bias k by 1-2 %.
MIN_DEGREE = 6
MAX_DEGREE = 8
#: Fewest samples of each kind the fit needs.
MIN_POSE_SAMPLES = 12
MIN_FORCE_SAMPLES = 20


@dataclass(frozen=True)
class ForceDeflectionFit:
    """The preloaded spring and damper ``F = P + k y + b y'`` fitted through one contact.

    Attributes
    ----------
    preload : float
        ``P``, the force at zero deflection (the preload step ``k_cp p`` of a
        pretensioned spring; 0 for a linear one), N.
    stiffness : float
        ``k``, N/m (the probe spring ``k_cp`` in series with the contact ``k_i``).
    damping : float
        ``b``, N·s/m (the probe damping ``b_c``).
    preload_stderr, stiffness_stderr, damping_stderr : float
        One-sigma standard errors, same units.
    covariance : tuple of tuple of float
        3x3 covariance of ``(P, k, b)`` (N, N/m, N·s/m).
    pretension : float
        ``P / k``, the spring pretension length ``p`` it implies, m.
    pretension_stderr : float
        Its standard error, m.
    contact_start, contact_end : float
        Contact interval used, s from the analysis reference.
    guard_s : float
        Exclusion at each end of the contact, s.
    fit_start, fit_end : float
        First and last F/T sample used, s.
    n_force : int
        F/T samples used.
    n_chaser, n_target : int
        Mocap samples of each body in the contact (after clipping).
    degree_chaser, degree_target : int
        Degrees of the Chebyshev series.
    rms_residual_n : float
        RMS of the force residuals, N.
    t_ref_ns : int
        Stamp of time zero of the float times, ns.
    t : ndarray
        Times of the F/T samples in the contact, s (for plotting).
    y : ndarray
        Deflection at those samples, m.
    ydot : ndarray
        Deflection rate, m/s.
    force : ndarray
        Probe force along the impact axis (bias removed), N.
    used : ndarray of bool
        Samples used by the fit (False in the guards).
    """

    preload: float
    stiffness: float
    damping: float
    preload_stderr: float
    stiffness_stderr: float
    damping_stderr: float
    covariance: tuple[tuple[float, float, float], ...]
    pretension: float
    pretension_stderr: float
    contact_start: float
    contact_end: float
    guard_s: float
    fit_start: float
    fit_end: float
    n_force: int
    n_chaser: int
    n_target: int
    degree_chaser: int
    degree_target: int
    rms_residual_n: float
    t_ref_ns: int = 0
    t: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    y: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    ydot: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    force: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    used: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False)

    def model(self, y: FloatArray, ydot: FloatArray) -> FloatArray:
        """The fitted force ``P + k y + b y'``.

        Parameters
        ----------
        y : ndarray
            Deflection, m.
        ydot : ndarray
            Deflection rate, m/s.

        Returns
        -------
        ndarray
            Force, N.
        """
        return np.asarray(
            self.preload
            + self.stiffness * np.asarray(y, dtype=float)
            + self.damping * np.asarray(ydot, dtype=float)
        )

    def _ns(self, t: float) -> int:
        return int(self.t_ref_ns + round(t * 1e9))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (the ``force_deflection`` object of ``analyze --json``).

        Returns
        -------
        dict
            ``preload`` (N), ``stiffness`` (N/m), ``damping`` (N·s/m), ``pretension`` (m),
            each with ``*_stderr``; the samples used (``fit_start_ns``, ``fit_end_ns``,
            ``guard_s``, counts) and the force residual.
        """
        return {
            "preload": self.preload,
            "preload_stderr": self.preload_stderr,
            "stiffness": self.stiffness,
            "stiffness_stderr": self.stiffness_stderr,
            "damping": self.damping,
            "damping_stderr": self.damping_stderr,
            "pretension": self.pretension,
            "pretension_stderr": self.pretension_stderr,
            "fit_start_ns": self._ns(self.fit_start),
            "fit_end_ns": self._ns(self.fit_end),
            "guard_s": self.guard_s,
            "n_force_samples": self.n_force,
            "n_pose_samples": {"chaser": self.n_chaser, "target": self.n_target},
            "smoother_degree": {"chaser": self.degree_chaser, "target": self.degree_target},
            "rms_residual_n": self.rms_residual_n,
        }

    def summary(self) -> str:
        """One line: ``P, k, b`` with their standard errors.

        Returns
        -------
        str
            ``"P = ... ± ... N, k = ... ± ... N/m, b = ... ± ... N·s/m"``.
        """
        return (
            f"P = {self.preload:.4g} ± {self.preload_stderr:.2g} N, "
            f"k = {self.stiffness:.4g} ± {self.stiffness_stderr:.2g} N/m, "
            f"b = {self.damping:.3g} ± {self.damping_stderr:.2g} N·s/m "
            f"(p = P/k = {self.pretension * 1e3:.3g} ± {self.pretension_stderr * 1e3:.2g} mm; "
            f"{self.n_force} F/T samples)"
        )


@dataclass(frozen=True)
class _Series:
    """A body's axial position over the contact as a Chebyshev series on ``[a, b]``."""

    a: float
    b: float
    coef: FloatArray
    cov: FloatArray
    n: int

    @property
    def degree(self) -> int:
        return int(self.coef.size - 1)

    def _x(self, t: FloatArray) -> FloatArray:
        return np.asarray(2.0 * (np.asarray(t) - self.a) / (self.b - self.a) - 1.0)

    def basis(self, t: FloatArray, order: int = 0) -> FloatArray:
        """Design matrix of the ``order``-th time derivative at ``t`` (n x (degree + 1))."""
        x = self._x(t)
        if order == 0:
            return np.asarray(C.chebvander(x, self.degree))
        scale = (2.0 / (self.b - self.a)) ** order
        return np.asarray(
            C.chebvander(x, self.degree - order) @ _cheb_der_matrix(self.degree, order) * scale
        )

    def __call__(self, t: FloatArray, order: int = 0) -> FloatArray:
        return np.asarray(self.basis(t, order) @ self.coef)


def _lag1(r: FloatArray) -> float:
    if r.size <= 10:
        return 0.0
    rc = r - r.mean()
    den = float(rc @ rc)
    return float((rc[1:] @ rc[:-1]) / den) if den > 0 else 0.0


def _inflation2(rho: float) -> float:
    """Variance inflation ``(1 + rho) / (1 - rho)`` of serially correlated residuals."""
    if rho <= 0:
        return 1.0
    return (1 + rho) / (1 - rho) if rho < 0.99 else 100.0


def _edge_rows(fit: LineFit, t: float, acc_var: float) -> tuple[FloatArray, FloatArray]:
    """Position and velocity of a free-flight line at ``t`` and their 2x2 covariance.

    ``acc_var`` (m²/s⁴ times s²) adds the velocity error of an uncertain edge time.
    """
    dt = t - fit.t_ref
    vs = fit.slope_stderr**2
    val = np.array([float(fit(t)), fit.velocity(t)])
    cov = np.array([[fit.intercept_stderr**2 + dt * dt * vs, dt * vs], [dt * vs, vs + acc_var]])
    # a floor (1 nm, 1 nm/s) keeps a noise-free line's covariance invertible
    return val, cov + np.diag([1e-18, 1e-18])


def _axial_series(
    t: FloatArray,
    s: FloatArray,
    a: float,
    b: float,
    name: str,
    edges: tuple[LineFit, LineFit],
    edge_stderr_s: tuple[float, float],
) -> _Series:
    """Chebyshev series of one body's axial position over the contact ``[a, b]``.

    Weighted least squares on the mocap samples (one 5-sigma clipping pass; noise from the
    residuals, inflated for serial correlation) plus four pseudo-observations: the
    position and velocity of the free-flight lines before (``edges[0]``) and after
    (``edges[1]``) the impact at the contact edges, with their covariances (position and
    velocity are continuous through the contact edges: the forces are finite). The
    degree (:data:`MIN_DEGREE` .. :data:`MAX_DEGREE`) is chosen by BIC.
    """
    m = (t >= a) & (t <= b) & np.isfinite(s)
    tt, ss = t[m], s[m]
    if tt.size < MIN_POSE_SAMPLES:
        raise AnalysisError(
            f"only {tt.size} {name} pose samples during the contact; the force-deflection "
            f"fit needs at least {MIN_POSE_SAMPLES} (record the poses at 120 Hz or more)"
        )
    half = 0.5 * (b - a)
    x = (tt - a) / half - 1.0
    d_max = int(min(MAX_DEGREE, max(MIN_DEGREE, tt.size // 4)))
    coef, *_ = np.linalg.lstsq(C.chebvander(x, d_max), ss, rcond=None)
    r = ss - C.chebval(x, coef)
    sig = mad_sigma(r)
    keep = np.abs(r) <= 5.0 * sig if sig > 0 else np.ones(tt.size, dtype=bool)
    if int(keep.sum()) >= MIN_POSE_SAMPLES:
        x, ss, r = x[keep], ss[keep], r[keep]
    n = int(x.size)
    s2 = max(float(r @ r) / max(n - d_max - 1, 1), 1e-18) * _inflation2(_lag1(r))
    # the acceleration at the edges (from the free fit) times the edge-time error
    acc = C.chebval(np.array([-1.0, 1.0]), C.chebder(coef, 2)) / half**2
    obs: list[tuple[FloatArray, FloatArray]] = [
        _edge_rows(edges[0], a, float(acc[0] * edge_stderr_s[0]) ** 2),
        _edge_rows(edges[1], b, float(acc[1] * edge_stderr_s[1]) ** 2),
    ]
    best: tuple[float, FloatArray, FloatArray] | None = None
    for d in range(MIN_DEGREE, int(min(d_max, n - 3)) + 1):
        V = C.chebvander(x, d) / math.sqrt(s2)
        rows, rhs = [V], [ss / math.sqrt(s2)]
        for (val, cov), xe in zip(obs, (-1.0, 1.0), strict=True):
            E = np.stack([C.chebvander(np.array([xe]), d)[0], _dcheb(xe, d) / half])
            Li = np.linalg.inv(np.linalg.cholesky(cov))
            rows.append(Li @ E)
            rhs.append(Li @ val)
        Aw, yw = np.concatenate(rows), np.concatenate(rhs)
        c, *_ = np.linalg.lstsq(Aw, yw, rcond=None)
        chi2 = float(((yw - Aw @ c) ** 2).sum())
        bic = chi2 + (d + 1) * math.log(n)
        if best is None or bic < best[0]:
            best = (bic, np.asarray(c, dtype=float), np.linalg.pinv(Aw.T @ Aw))
    assert best is not None
    return _Series(a, b, best[1], np.asarray(best[2], dtype=float), n)


@functools.lru_cache(maxsize=64)
def _cheb_der_matrix(d: int, order: int) -> FloatArray:
    """Matrix taking the coefficients of a degree-``d`` Chebyshev series to those of its
    ``order``-th derivative (column j: the derivative of T_j), shape (d + 1 - order, d + 1)."""
    m = np.asarray(C.chebder(np.eye(d + 1), order, axis=0), dtype=float)
    m.setflags(write=False)  # cached: shared by every caller
    return m


def _dcheb(x: float, d: int) -> FloatArray:
    """Derivatives d/dx of the Chebyshev polynomials T_0 .. T_d at ``x``."""
    return np.asarray(C.chebvander(np.array([x]), d - 1)[0] @ _cheb_der_matrix(d, 1))


def fit_force_deflection(
    force_t: FloatArray,
    force_n: FloatArray,
    chaser: BodyKinematics,
    target: BodyKinematics,
    contact: tuple[float, float],
    *,
    contact_stderr_s: tuple[float, float] = (0.0, 0.0),
    clock_stderr_s: float = 0.0,
    guard_s: float | None = None,
    t_ref_ns: int = 0,
) -> ForceDeflectionFit:
    """Fit ``F = P + k y + b y'`` to the probe force and the deflection through one contact.

    Parameters
    ----------
    force_t : ndarray, shape (n,)
        F/T sample times, s (the same reference as the poses).
    force_n : ndarray, shape (n,)
        Probe force along the impact axis, bias removed, positive in compression, N.
    chaser, target : BodyKinematics
        Each body's axial positions (``s_t`` s, ``s_m`` m, on the approach axis from
        Chaser to Target) and its pre-impact straight-line fit (``pre.fit``).
    contact : (float, float)
        Contact start and end, s.
    contact_stderr_s : (float, float), optional
        Standard errors of the contact start and end, s (they widen the guards; the start
        one enters the zero of ``y``).
    clock_stderr_s : float, optional
        Standard error of the offset between the F/T and the pose clocks, s.
    guard_s : float, optional
        Exclusion at each end of the contact, s; default ``max(GUARD_S, 3 sigma)``.
    t_ref_ns : int, optional
        Stamp of time zero, ns (kept on the result for the JSON's ns stamps).

    Returns
    -------
    ForceDeflectionFit
        ``P, k, b`` with standard errors and the samples behind them.

    Raises
    ------
    NoImpactError
        When no F/T sample lies inside the contact (no contact, or an empty trace).
    AnalysisError
        When the contact is too short or too sparsely sampled for the fit.
    """
    t_f = np.asarray(force_t, dtype=float)
    f = np.asarray(force_n, dtype=float)
    a, b = (float(contact[0]), float(contact[1]))
    if not (math.isfinite(a) and math.isfinite(b) and b > a):
        raise NoImpactError("no contact interval: the force-deflection fit needs an impact")
    inside = (t_f >= a) & (t_f <= b) & np.isfinite(f)
    if not inside.any():
        raise NoImpactError(
            "no F/T sample lies inside the contact; the force-deflection fit needs the "
            "force trace through the impact"
        )
    g = guard_s if guard_s is not None else max(GUARD_S, 3.0 * max(contact_stderr_s))
    used = inside & (t_f >= a + g) & (t_f <= b - g)
    if int(used.sum()) < MIN_FORCE_SAMPLES:
        raise AnalysisError(
            f"the contact ({(b - a) * 1e3:.0f} ms) holds only {int(used.sum())} F/T samples "
            f"beyond {g * 1e3:.0f} ms of its edges; the force-deflection fit needs "
            f"{MIN_FORCE_SAMPLES} (record the F/T at 500 Hz or more)"
        )
    sc, st = (
        _axial_series(bk.s_t, bk.s_m, a, b, name, (bk.pre.fit, bk.post.fit), contact_stderr_s)
        for bk, name in ((chaser, "Chaser"), (target, "Target"))
    )
    ta = np.array([a])
    ref = float(sc(ta)[0] - st(ta)[0])
    u0 = float(sc(ta, 1)[0] - st(ta, 1)[0])
    t_in = t_f[inside]
    y_in = sc(t_in) - st(t_in) - ref
    yd_in = sc(t_in, 1) - st(t_in, 1)
    tu = t_f[used]
    y, yd, fu = sc(tu) - st(tu) - ref, sc(tu, 1) - st(tu, 1), f[used]
    X = np.column_stack([np.ones(tu.size), y, yd])
    theta, *_ = np.linalg.lstsq(X, fu, rcond=None)
    P, k, bb = (float(v) for v in theta)
    resid = fu - X @ theta
    XtX_inv = np.linalg.pinv(X.T @ X)
    A = XtX_inv @ X.T  # d theta / d F
    s2 = float(resid @ resid) / max(tu.size - 3, 1)
    cov = XtX_inv * s2 * _inflation2(_lag1(resid))
    for series, sign in ((sc, -1.0), (st, 1.0)):
        dy = series.basis(tu) - series.basis(ta)  # y is relative to the series at the start
        J = sign * (A @ (k * dy + bb * series.basis(tu, 1)))
        cov = cov + J @ series.cov @ J.T
    cov[0, 0] += (k * u0 * contact_stderr_s[0]) ** 2  # the zero of y moves with the start
    if clock_stderr_s > 0:
        J_tau = -(A @ (k * (yd - u0) + bb * (sc(tu, 2) - st(tu, 2))))
        cov = cov + np.outer(J_tau, J_tau) * clock_stderr_s**2
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    grad = np.array([1.0 / k, -P / (k * k), 0.0]) if k != 0 else np.zeros(3)
    p_var = float(grad @ cov @ grad)
    return ForceDeflectionFit(
        preload=P,
        stiffness=k,
        damping=bb,
        preload_stderr=float(se[0]),
        stiffness_stderr=float(se[1]),
        damping_stderr=float(se[2]),
        covariance=tuple(
            (float(r[0]), float(r[1]), float(r[2])) for r in np.asarray(cov, dtype=float)
        ),
        pretension=P / k if k != 0 else math.nan,
        pretension_stderr=math.sqrt(max(p_var, 0.0)),
        contact_start=a,
        contact_end=b,
        guard_s=g,
        fit_start=float(tu[0]),
        fit_end=float(tu[-1]),
        n_force=int(tu.size),
        n_chaser=sc.n,
        n_target=st.n,
        degree_chaser=sc.degree,
        degree_target=st.degree,
        rms_residual_n=math.sqrt(float(resid @ resid) / tu.size),
        t_ref_ns=int(t_ref_ns),
        t=t_in,
        y=np.asarray(y_in, dtype=float),
        ydot=np.asarray(yd_in, dtype=float),
        force=f[inside],
        used=used[inside],
    )
