r"""What double precision can solve: the tolerances of a certified answer and the limits on the stiffness and damping.

Used by the certified solver (:class:`optimal.rest_to_rest.problem.RestToRestProblem`) and the env's discrete
optimum (:func:`optimal.rest_to_rest.discrete.solve_discrete_rest_to_rest`); see ``docs/rest_to_rest_solver.md``.
"""

from __future__ import annotations

import math

import numpy as np

from envs.models.visco_elastic import ViscoElasticJoint
from envs.models.visco_elastic_limits import finite_step_violation

RESIDUAL_TOLERANCE = 1e-9
"""Largest normalised boundary-condition residual of a certified answer."""
ZERO_TOLERANCE = 1e-9
"""Largest :math:`|\\sigma(t_i)|` and :math:`|H(t_f)|` (with :math:`|\\sigma(t_f)| = 1`) of a certified answer
(or 64 ulps of the sum of the magnitudes of the terms of :math:`\\sigma(t_i)`, if larger: round-off)."""
SIGN_NOISE = 1e-12
"""Values of :math:`|\\sigma|` below this are round-off: a wrong sign there is not evidence."""

MAX_PHASE = RESIDUAL_TOLERANCE / np.finfo(float).eps
r"""Largest :math:`\omega t_R` (rad, :math:`t_R = 2T` the rigid-body time) the solver accepts, about 4.5e6.

Double precision holds a switching time near :math:`t_f` only to :math:`\varepsilon t_f`, which moves
the phase of the oscillation by :math:`\varepsilon\omega t_f`, and the normalised residual by as much; beyond
``RESIDUAL_TOLERANCE / eps`` rad not even the exact switching times rounded to doubles meet the tolerance."""
MAX_DECAY = 1.0 / np.finfo(float).eps
r"""Largest :math:`\eta_f t_R` (:math:`\eta_f \le 2\zeta` the fast decay rate) the solver accepts, about 4.5e15.

Beyond it the fast mode decays within :math:`\varepsilon t_R`, less than the spacing of the doubles near
the switching times: its transient cannot be represented (and for much larger :math:`\zeta` the
eigenvalue formulas overflow)."""


CERTIFIED_PHASE = 1850.0
r"""Largest :math:`\omega t_R` (rad) up to which the certified solver is tested to certify.

Checked at :math:`\zeta t_R` = 0, 1.26, 12.6, 37.9 and 126 (``tests/test_rest_to_rest_limits.py``). Between it
and :data:`MAX_PHASE` an input is accepted and solved, but certification may fail: with case A's masses
and :math:`d` = 1 N s/m (:math:`\zeta t_R` = 12.6) it fails from :math:`\omega t_R` ≈ 2.7e3 rad (k ≈ 4.6e4 N/m),
where the optimum's switchings bunch within less than half a damped period, which the certificate cannot yet
separate, and the LP guess (at most 6000 steps of 16 per damped period) no longer covers the horizon; with
:math:`d` = 0 or 0.1 it still certifies at 4e3 rad. The env's discrete optimum (the LP) needs no certificate."""


def phase(joint: ViscoElasticJoint, target: float) -> float:
    r""":math:`\omega t_R`, the joint's oscillation (rad) over the rigid-body time :math:`t_R = 2T`."""
    return float(joint.natural_frequency * 2.0 * joint.time_scale(target))


def check_solvable(joint: ViscoElasticJoint, target: float) -> None:
    r"""Refuse, by name and with the admissible range, a joint that double precision cannot solve.

    The problem depends on the parameters only through :math:`\omega T` and :math:`\zeta T`
    (:class:`RestToRestProblem`); the limits are :data:`MAX_PHASE` on :math:`2\omega T` (a bound on
    ``k``) and :data:`MAX_DECAY` on :math:`2\zeta_{fast} T` (a bound on ``d``). Inside them every joint is
    either certified or answered with ``success=False`` and the reason.
    """
    rigid_time = 2.0 * joint.time_scale(target)
    mu = joint.reduced_mass
    phase = joint.natural_frequency * rigid_time
    if not phase <= MAX_PHASE:
        k_max = mu * (MAX_PHASE / rigid_time) ** 2
        raise ValueError(
            f"k = {joint.k:g} N/m makes the joint oscillate {phase:.3g} rad over the rigid-body time {rigid_time:.3g} s; "
            f"double precision resolves switching times only to the phase {MAX_PHASE:.2g} rad at the residual tolerance "
            f"{RESIDUAL_TOLERANCE:g}: k must lie in (0, {k_max:.3g}] N/m for m = {joint.m:g}, b = {joint.b:g}, "
            f"u_max = {joint.u_max:g}, r_f = {target:g}"
        )
    decay = 2.0 * joint.damping_rate * rigid_time
    if not (decay <= MAX_DECAY and math.isfinite(joint.damping_rate**2)):
        d_max = min(MAX_DECAY / rigid_time * mu, math.sqrt(np.finfo(float).max) * mu)
        raise ValueError(
            f"d = {joint.d:g} N s/m gives a fast decay rate 2 zeta = {2.0 * joint.damping_rate:.3g} 1/s, whose transient "
            f"is shorter than the resolution of double precision near the rigid-body time {rigid_time:.3g} s: d must lie "
            f"in [0, {d_max:.3g}] N s/m for m = {joint.m:g}, b = {joint.b:g}, u_max = {joint.u_max:g}, r_f = {target:g}"
        )
    # Then the model's own limits (derived once, in envs.models, for the env and the solvers alike): one exact
    # step over the whole rigid-body time must be finite, and so must the natural scales the solvers divide by.
    reason = finite_step_violation(joint, rigid_time)
    if reason is None and not np.all(np.isfinite(joint.scales(target))):
        reason = f"the natural scales {joint.scales(target).tolist()} of (r, phi, r', phi') are not all finite"
    if reason is not None:
        raise ValueError(
            f"m = {joint.m:g}, b = {joint.b:g}, k = {joint.k:g}, d = {joint.d:g}, u_max = {joint.u_max:g}, "
            f"r_f = {target:g}: {reason}"
        )
