r"""When the exact step of the visco-elastic joint (:mod:`envs.models.visco_elastic`) stays finite in double precision."""

from __future__ import annotations

import math

import numpy as np

from envs.models import validation
from envs.models.visco_elastic import ViscoElasticJoint


def finite_step_violation(joint: ViscoElasticJoint, dt: float) -> str | None:
    r"""Why one exact zero-order-hold step of ``joint`` over ``dt`` would not be finite in double precision, or ``None``.

    Derived from the formulas of :meth:`ViscoElasticJoint.transition` (the one step of the environments and
    the solvers), in the order they are formed:

    1. the derived parameters :math:`M = m + b`, :math:`\mu = mb/M`, :math:`\omega^2 = k/\mu`, the gains
       :math:`u_{max}/M`, :math:`u_{max}/b` and the static deflection :math:`u_{max}m/(Mk)` are normal
       doubles (finite, and not below :data:`~envs.models.validation.FLOAT_TINY`, where they would round
       to 0 and be divided by), and :math:`\zeta = d/(2\mu)` is finite;
    2. the transition squares the rates: :math:`\omega^2`, :math:`\kappa^2 = (\zeta - \omega)(\zeta + \omega)`
       and :math:`z = \kappa^2 dt^2` are at most :math:`((\zeta + \omega)\max(1, dt))^2`, so
       :math:`(\zeta + \omega)\max(1, dt) \le` :data:`~envs.models.validation.SQUARE_LIMIT`;
    3. the overdamped closed form divides by the slow decay rate :math:`\omega^2/(\zeta + \kappa) \ge
       \omega^2/(2\zeta) = k/d`, so :math:`k/d` is a normal double;
    4. what is left (e.g. :math:`\Gamma_r = u_{max}dt^2/(2M)` overflowing for a huge ``dt``) shows in the
       coefficients themselves: every entry of :math:`\Phi(dt)` and :math:`\Gamma(dt)` is finite.

    These are the limits of the model itself; the solvers of :mod:`optimal` add their own of precision.
    """
    reason = _derived_violation(joint)
    if reason is not None:
        return reason
    limit, tiny = validation.SQUARE_LIMIT, validation.FLOAT_TINY
    m, b, k, d, u_max = joint.m, joint.b, joint.k, joint.d, joint.u_max
    total = m + b
    reduced = m * b / total
    zeta = d / (2.0 * reduced)
    omega = math.sqrt(k / reduced)
    rates = zeta + omega
    if not rates * max(1.0, dt) <= limit:
        return (
            f"the rates of the joint, zeta + omega = {rates:.3g} 1/s (damping d (m + b) / (2 m b) = {zeta:.3g}, natural "
            f"frequency {omega:.3g}), times max(1, dt) = {max(1.0, dt):.3g} s exceed {limit:.3g}: the exact step squares them"
        )
    if d > 0.0 and not k / d >= tiny:
        return (
            f"the slow decay rate k / d = {k / d:.3g} 1/s of the overdamped joint rounds to 0 (below {tiny:.3g}); "
            "the exact step divides by it"
        )
    with np.errstate(all="ignore"):
        phi, gamma = joint.transition(dt)
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(gamma))):
        gain = 0.5 * u_max / total * dt * dt
        return (
            f"the exact transition over dt = {dt:.3g} s is not finite (its input gain u_max dt^2 / (2 (m + b)) = {gain:.3g} m)"
        )
    return None


def _derived_violation(joint: ViscoElasticJoint) -> str | None:
    """Check 1 of :func:`finite_step_violation`: the derived masses, gains and static deflection are normal doubles."""
    tiny, huge = validation.FLOAT_TINY, validation.FLOAT_MAX
    m, b, k, u_max = joint.m, joint.b, joint.k, joint.u_max
    total = m + b
    if not total <= huge:
        return f"the total mass m + b = {total:.3g} kg overflows"
    reduced = m * b / total
    if not tiny <= reduced <= huge:
        return (
            f"the reduced mass m b / (m + b) = {reduced:.3g} kg is not a normal double "
            f"(it lies outside [{tiny:.3g}, {huge:.3g}])"
        )
    derived = {
        "the squared natural frequency omega^2 = k (m + b) / (m b)": (k / reduced, "1/s^2"),
        "the rigid-body gain u_max / (m + b)": (u_max / total, "m/s^2"),
        "the deflection gain u_max / b": (u_max / b, "m/s^2"),
        "the static deflection u_max m / ((m + b) k)": (u_max * m / (total * k), "m"),
    }
    for name, (value, unit) in derived.items():
        if not tiny <= value <= huge:
            return f"{name} = {value:.3g} {unit} is not a normal double (it lies outside [{tiny:.3g}, {huge:.3g}])"
    return None
