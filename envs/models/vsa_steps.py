r"""The exact constant-``u`` steps of two power springs (harmonic and quartic oscillators), on floats or arrays.

Written once for :class:`envs.models.vsa.VariableStiffnessJoint` and the vector environment, which
steps one joint per copy with :func:`power_spring_step`.
"""

from __future__ import annotations

import numpy as np

from envs.models.elliptic import ellipj_half
from envs.models.numerics import sqrt

# The parameter m of the Jacobi functions that solve the quartic oscillator.
_QUARTIC_PARAMETER = 0.5


def power_spring_step(kind, deflection, rate, u, duration, soft_coefficient, stiff_coefficient, inertia, torque=None):  # type: ignore[no-untyped-def]
    r"""The exact step of :meth:`VariableStiffnessJoint.propagate_components` from the constants themselves.

    ``soft_coefficient``, ``stiff_coefficient`` and ``inertia`` may be arrays (one joint per copy of
    a vector environment): the operations are those of the joint's own step, in the same order, so
    each entry is bit-for-bit the step of a joint with those constants. ``torque`` (N m, constant
    over the step) adds :math:`\tau_d` to the link (:meth:`VariableStiffnessJoint.propagate_disturbed`);
    exact for ``kind='linear'`` only.
    """
    blended = 0.5 * (1.0 + u) * stiff_coefficient + 0.5 * (1.0 - u) * soft_coefficient
    if torque is None:
        step = harmonic_step if kind == "linear" else quartic_step
        return step(deflection, rate, blended / inertia, duration)
    if kind != "linear":
        raise ValueError("a constant extra torque has a closed-form step only for linear springs; integrate otherwise")
    shift = torque / blended  # phi - phi_e with the shifted equilibrium phi_e = -torque / k_u
    phi, rate = harmonic_step(deflection + shift, rate, blended / inertia, duration)
    return phi - shift, rate


def harmonic_step(phi, rate, omega_squared, duration):  # type: ignore[no-untyped-def]
    r"""Exact motion of :math:`\ddot\phi = -\omega^2\phi` over ``duration`` (floats or arrays)."""
    omega = sqrt(omega_squared)
    angle = omega * duration
    cosine, sine = np.cos(angle), np.sin(angle)
    return phi * cosine + rate * sine / omega, rate * cosine - phi * omega * sine


def quartic_step(phi, rate, a, duration):  # type: ignore[no-untyped-def]
    r"""Exact motion of :math:`\ddot\phi = -a\phi^3` over ``duration`` (floats or arrays).

    With :math:`e = \dot\phi^2/2 + a\phi^4/4`, amplitude :math:`A = (4e/a)^{1/4}` and
    :math:`w = A\sqrt a`, the solution is :math:`\phi = A\,\mathrm{cn}(s_0 + w t)` with
    :math:`\dot\phi = -A w\,\mathrm{sn}\,\mathrm{dn}` (parameter :math:`m = 1/2`). The phase
    :math:`s_0` is never computed: :math:`\mathrm{cn}\,s_0 = \phi/A`,
    :math:`\mathrm{dn}\,s_0 = \sqrt{(1 + \mathrm{cn}^2 s_0)/2}` and
    :math:`\mathrm{sn}\,s_0 = -\dot\phi/(A w\,\mathrm{dn}\,s_0)` come from the state directly
    (no square root of a difference, so no loss of accuracy at the turning points), and the addition
    theorems of the Jacobi functions advance them by :math:`w t`: a step costs one evaluation of
    :func:`envs.models.elliptic.ellipj_half` (the Jacobi functions for this one parameter, the same
    operations on floats and arrays) and no inverse elliptic function. The state at rest stays at rest.
    """
    m = _QUARTIC_PARAMETER
    phi2 = phi * phi
    amplitude = sqrt(sqrt(2.0 * rate * rate / a + phi2 * phi2))
    # At rest, cn0 = sn0 = 0 make both numerators below exactly 0; the 1 only avoids 0/0.
    amplitude = amplitude + (amplitude == 0.0)
    frequency = amplitude * sqrt(a)
    cn0 = phi / amplitude
    dn0 = sqrt(0.5 * (1.0 + cn0 * cn0))  # dn^2 = 1 - m sn^2 = (1 + cn^2) / 2 for m = 1/2
    sn0 = -rate / (amplitude * frequency * dn0)
    sn_t, cn_t, dn_t = ellipj_half(frequency * duration)
    # The addition theorems over the common denominator 1 - m sn0^2 sn_t^2.
    product = sn0 * sn_t
    cosines = cn0 * cn_t
    deltas = dn0 * dn_t
    scale = amplitude / (1.0 - m * product * product)
    cn_numerator = cosines - product * deltas
    sn_numerator = sn0 * cn_t * dn_t + sn_t * cn0 * dn0
    dn_numerator = deltas - m * product * cosines
    return scale * cn_numerator, -(frequency * scale) * (sn_numerator * dn_numerator) * (scale / amplitude)
