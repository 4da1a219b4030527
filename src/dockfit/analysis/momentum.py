"""The impact's momentum balance as a check of the four body velocities.

The contact forces between the probe and the drogue are internal to the Chaser + Target
system, so along the approach axis ``m_c (xdot_c_f - xdot_c_0) + m_t (xdot_t_f - xdot_t_0)``
equals the external impulse during the contact: the table's acceleration (both bodies,
``(m_c + m_t) a tau``, ``tau`` the contact's length) and a drag's (``-m k v tau``; whether a
drag seen after the impact acts through the contact is not known, so it is an uncertainty).
Each velocity comes from its own free-flight window, so the balance is a check that none of
the windows sees: a body touched so close to the impact that the stretch before the touch is
within the noise (no change-point test can name it) moves that body's velocity by the touch,
and the balance by its mass times the touch.

:func:`momentum_balance` computes the residual with its standard error (the velocities'
shared acceleration included: their errors are correlated through it) and, where the
residual is beyond :data:`MOMENTUM_Z` standard errors (:data:`MOMENTUM_Z_TOUCHED` where a
touch was named and its window cut) and :data:`MOMENTUM_REL` of the
Chaser's momentum change (a weighing error of that size would explain it), the extra
standard error each velocity must carry. The balance cannot say which velocity is off, so
each carries the whole discrepancy it would hold if it alone were off, unless its window's
data exclude that (:meth:`MomentumBalance.attributed`: a hidden velocity step of that size
is :data:`EXCLUDE_BF` times less likely there than in the likeliest window, by
:func:`dockfit.analysis.kinematics.step_evidence` and the windows' lengths, a touch being as
likely in any second); the estimates are not changed.
Pure numpy.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

__all__ = [
    "EXCLUDE_BF",
    "MOMENTUM_REL",
    "MOMENTUM_Z",
    "MOMENTUM_Z_TOUCHED",
    "MomentumBalance",
    "momentum_balance",
]

#: |residual| / its standard error above which the momentum balance fails. On 500 level,
#: tilted and dragged twin runs without a touch the largest was below 4.
MOMENTUM_Z = 5.0

#: The same where a touch was named and its window cut: the touch's instant is known only to
#: tens of ms, and a cut a little late leaves a bias the short stretch's error does not cover.
MOMENTUM_Z_TOUCHED = 3.0

#: |residual| / ``m_c |dv_c|`` above which it fails (a mass weighed 0.5 % off explains less).
MOMENTUM_REL = 0.005

#: A window whose posterior weight for the hidden step is this many times below the largest
#: one's does not carry the discrepancy.
EXCLUDE_BF = 100.0


@dataclass(frozen=True)
class MomentumBalance:
    """The momentum balance of one impact.

    Attributes
    ----------
    residual : float
        ``m_c dv_c + m_t dv_t`` less the external impulse during the contact, N·s.
    residual_stderr : float
        Its standard error, N·s.
    relative : float
        ``residual / (m_c |dv_c|)``, 1.
    consistent : bool
        False when the residual is beyond both thresholds.
    extra_stderr : tuple of float
        Standard error to add (in quadrature) to ``xdot_c_0, xdot_c_f, xdot_t_0, xdot_t_f``,
        m/s: ``|residual| / m`` of the body each belongs to when not consistent, else 0.
    shifts : tuple of float
        For each velocity, what it would be off by if it alone made the residual, m/s
        (``residual / coefficient``: the true velocity would be the estimate less it).
    """

    residual: float
    residual_stderr: float
    relative: float
    consistent: bool
    extra_stderr: tuple[float, float, float, float]
    shifts: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def attributed(self, weights: tuple[float, float, float, float]) -> MomentumBalance:
        """The balance with the velocities whose windows exclude the discrepancy cleared.

        Parameters
        ----------
        weights : tuple of float
            Each window's posterior weight for a hidden velocity step of its ``shift``
            (the Bayes factor of :func:`dockfit.analysis.kinematics.step_evidence` times the
            prior odds, as the window's length).

        Returns
        -------
        MomentumBalance
            ``extra_stderr`` 0 for each velocity whose weight is :data:`EXCLUDE_BF` times
            below the largest.
        """
        if self.consistent:
            return self
        top = max(weights)
        extra = tuple(
            e if bf * EXCLUDE_BF >= top else 0.0
            for e, bf in zip(self.extra_stderr, weights, strict=True)
        )
        return dataclasses.replace(self, extra_stderr=extra)  # type: ignore[arg-type]

    @property
    def z(self) -> float:
        """``residual / residual_stderr``."""
        return self.residual / self.residual_stderr if self.residual_stderr > 0 else 0.0


def momentum_balance(
    m_c: float,
    m_t: float,
    velocities: tuple[float, float, float, float],
    stderrs: tuple[float, float, float, float],
    *,
    contact_s: float,
    accel: float = 0.0,
    accel_stderr: float = 0.0,
    accel_cov: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    external: float = 0.0,
    external_stderr: float = 0.0,
    z_limit: float = MOMENTUM_Z,
) -> MomentumBalance:
    """The momentum balance of the impact and the errors it implies.

    Parameters
    ----------
    m_c, m_t : float
        Chaser and Target masses, kg.
    velocities : tuple of float
        ``xdot_c_0, xdot_c_f, xdot_t_0, xdot_t_f``, m/s, at the contact's start (``_0``)
        and end (``_f``).
    stderrs : tuple of float
        Their standard errors, m/s.
    contact_s : float
        The contact's length, s (the time between the instants of the velocities).
    accel, accel_stderr : float, optional
        The acceleration both bodies share in free flight (the table's), m/s², when the
        velocities come from its parabolas (else 0).
    accel_cov : tuple of float, optional
        Each velocity's covariance with ``accel``, m²/s³ (0 for a velocity fitted without it).
    external, external_stderr : float, optional
        Any further external impulse during the contact (a fitted drag's), N·s.
    z_limit : float, optional
        The |z| beyond which the balance fails (:data:`MOMENTUM_Z`, or
        :data:`MOMENTUM_Z_TOUCHED` where a touch was named).

    Returns
    -------
    MomentumBalance
        The residual, its standard error, and the extra standard errors.
    """
    coef = (-m_c, m_c, -m_t, m_t)
    impulse = (m_c + m_t) * accel * contact_s + external
    residual = sum(c * v for c, v in zip(coef, velocities, strict=True)) - impulse
    var_a = accel_stderr * accel_stderr
    # the velocities' errors share the acceleration's: given it they are independent
    lam = [cv / var_a if var_a > 0 else 0.0 for cv in accel_cov]
    own = sum(
        c * c * max(se * se - lk * lk * var_a, 0.0)
        for c, se, lk in zip(coef, stderrs, lam, strict=True)
    )
    shared = (sum(c * lk for c, lk in zip(coef, lam, strict=True)) - (m_c + m_t) * contact_s) ** 2
    var = own + shared * var_a + external_stderr * external_stderr
    se_r = math.sqrt(max(var, 0.0))
    dv_c = velocities[1] - velocities[0]
    relative = residual / max(m_c * abs(dv_c), 1e-12)
    bad = abs(residual) > z_limit * se_r and abs(relative) > MOMENTUM_REL
    extra = (0.0, 0.0, 0.0, 0.0)
    if bad:
        w_c, w_t = abs(residual) / m_c, abs(residual) / m_t
        extra = (w_c, w_c, w_t, w_t)
    shifts = (residual / coef[0], residual / coef[1], residual / coef[2], residual / coef[3])
    return MomentumBalance(residual, se_r, relative, not bad, extra, shifts)
