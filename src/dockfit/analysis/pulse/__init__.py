"""The model-based fit of the contact force pulse and the edge times with their errors.

§IV of the paper treats the contact as half a period of the slow two-body mode. With the
spring deflection ``y`` and ``Y = mu y``, the probe force of the pretensioned spring is
``F = P + k y + b y'`` with ``Y'' + 2 sigma Y' + w0^2 Y = -P``, ``Y(0) = 0``, ``Y'(0) = A``
(``P = k_cp p`` the preload, ``A = mu u_rel_0``), so during the contact
``F(tau) = exp(-sigma tau) (c1 cos w tau + c2 sin w tau)`` with ``c1 = P + 2 sigma A`` (the
jump at lift-off) and ``c2 = (w0^2 A - sigma c1) / w``. The contact ends where the physics ends
it: the tip lands back on its stop (``y = 0``: a jump of ``P + b y'``) or the force returns to
zero first (large damping or small preload: a smooth end), whichever comes first
(:func:`dockfit.theory.pretensioned_spring_impact` with ``mu = 1``). ``P = 0`` is the linear
spring. This ``"spring"`` model has five parameters ``(ts, w, sigma, P, A)``; the end follows
from them, so a small end jump or a smooth end is timed by the shape of the whole pulse, not
by a few samples near the noise. A ``"friction"`` model adds the Coulomb friction ``f`` of the
probe's guide (``simulate --f-cp``): the compression is the spring model's with ``P + f`` for
``P``, at the peak deflection the force drops by ``2 f`` (a ramp ``TURN_EDGE_S`` wide), and the
extension is the free damped oscillator from rest, ending on the stop or at the force zero
(:func:`dockfit.theory.pretensioned_spring_impact` with ``f_cp``); it is fitted from a grid of
starts around the spring fits and enters with the Occam factor of ``f``. A ``"pedestal"``
model with a free end time (no physics at the end) is the fallback for pulses the physics
does not describe; it must beat the spring model clearly (BIC) and show both edge jumps.

Both are fitted by Levenberg–Marquardt (numpy only,
:func:`dockfit._optimize.levenberg_marquardt`) with soft edges one sample interval wide,
from several starts (the linear-spring and the pedestal fits, and a scan over ``P / A`` at
fixed ``(ts, w, sigma)``, which finds the right end when two ends, a stop landing and a force
zero, fit nearly as well).

Errors of the edge times: the edges are jumps on a sampled trace, so near them the cost is
neither smooth nor quadratic (a soft edge would lend them a sub-sample precision they do not
have; with a jump near the noise the profile is a random walk several ms wide). The
posterior of ``(start, end)`` is therefore evaluated on a grid: the exact likelihood of the
samples around each edge as a function of its position (the shape held at the fit), times
the Gaussian information that the rest of the pulse gives about the two edges through the
physics (the Jacobian of the shape alone, edge weights held fixed, residual scatter inflated
for serially correlated residuals, plus a small model error of the physical end). ``t_imp``
is the posterior mean of ``end - start`` and its standard error the posterior standard
deviation; where the two models both fit, their estimates are averaged with BIC weights and
their spread enters the variance.

Modules: :mod:`~dockfit.analysis.pulse.models` (:class:`PulseModel`, the shapes and the
closed forms of their ends), :mod:`~dockfit.analysis.pulse.fit` (the per-model fits and
their starts), :mod:`~dockfit.analysis.pulse.timing` (the edge times' posterior: grid
likelihoods, Monte Carlo draws, Occam factors), :mod:`~dockfit.analysis.pulse.select` (the
candidates, their average, :func:`fit_pulse`).
"""

from __future__ import annotations

from dockfit.analysis.pulse.models import PulseModel
from dockfit.analysis.pulse.select import PulseFit, fit_pulse

__all__ = ["PulseFit", "PulseModel", "fit_pulse"]
