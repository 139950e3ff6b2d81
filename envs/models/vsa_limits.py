r"""When the exact steps of the variable-stiffness joint (:mod:`envs.models.vsa`) stay finite in double precision."""

from __future__ import annotations

import math

import numpy as np

from envs.models import validation
from envs.models.elliptic import MAX_ARGUMENT
from envs.models.vsa import VariableStiffnessJoint


def finite_step_violation(
    joint: VariableStiffnessJoint, dt: float, deflection: float, rate: float, torque: float = 0.0, horizon: float = 0.0
) -> str | None:
    r"""Why one exact step of ``joint`` over ``dt`` from ``(deflection, rate)`` would not be finite, or ``None``.

    Derived for two power springs :math:`c_i\phi^n` (the exact kinds; a general pair is integrated, and only its
    energies are checked). At constant ``u`` the step conserves :math:`E_u = M\dot\phi^2/2 + V_u(\phi)` (eq. (15));
    a change of ``u`` multiplies no profile's energy by more than :math:`c_2/c_1` (:math:`V_1 \le V_u \le V_2 =
    (c_2/c_1)V_1`), so after the step every profile's energy is at most
    :math:`E^* = (c_2/c_1)E_2(\phi_0, \dot\phi_0)`. A constant torque :math:`\tau` (the torque noise, at most
    ``torque`` in magnitude) moves the equilibrium to :math:`\phi_\tau = (\tau/c_1)^{1/n}` at most, and the energy
    about it to at most :math:`4E + 6V_2(\phi_\tau)` (:math:`(a + b)^2 \le 2a^2 + 2b^2`, twice). The step and
    the rewards then form, and must keep finite:

    1. the squared frequencies :math:`c_i/M` (normal doubles: the step divides by their roots);
    2. :math:`E^* \le F/4` (sums and differences of two energies), the powers
       :math:`\phi^{n+1} \le (n+1)E^*/c_1` and :math:`\dot\phi^2 \le 2E^*/M` (at most :math:`F/2`);
    3. the phase of the step: :math:`\sqrt{c_2/M}\,dt` (linear) or :math:`A\sqrt{c_2/M}\,dt` with the amplitude
       :math:`A = (4E^*/c_1)^{1/4}` (cubic, the argument of the Jacobi functions, at most
       :data:`envs.models.elliptic.MAX_ARGUMENT`, where their argument reduction stays exact).

    For two linear springs the bound holds over the whole ``horizon`` (s, at least ``dt``): the stiff energy
    :math:`W = M\dot\phi^2/2 + c_2\phi^2/2` depends on the state alone (it does not jump when ``u`` switches),
    and :math:`\dot W = \dot\phi(\tau_2 - \tau_u - \tau_d) \le |\dot\phi|c_2|\phi| + \tau|\dot\phi|
    \le 2\omega_2 W + \tau\sqrt{2W/M}` (:math:`\omega_2 = \sqrt{c_2/M}`), so by Gronwall
    :math:`\sqrt{W(t)} \le (\sqrt{W_0} + \tau t/\sqrt{2M})e^{\omega_2 t}`, which replaces :math:`E^*` when smaller. A
    sufficient bound: it ignores that a pump needs a quarter oscillation. For the cubic springs the energy can
    grow without bound within a finite time (the optimum of seed 001 says when); there only the step from
    the given state is checked.

    :math:`F` is :data:`~envs.models.validation.FLOAT_MAX`.
    """
    huge, tiny = validation.FLOAT_MAX, validation.FLOAT_TINY
    inertia = joint.inertia
    with np.errstate(all="ignore"):
        stiff_energy = 0.5 * inertia * rate * rate + float(joint.stiff.potential(abs(float(deflection))))
    if not stiff_energy <= huge:
        start = f"({deflection:.3g} rad, {rate:.3g} rad/s)"
        return f"the start (phi, phi') = {start} stores an energy {stiff_energy:.3g} J that overflows"
    if joint.exact_kind is None:
        return None
    soft_constant, stiff_constant = joint.soft.coefficient, joint.stiff.coefficient  # type: ignore[attr-defined]
    exponent = joint.soft.exponent  # type: ignore[attr-defined]
    for name, constant in (("k_soft", soft_constant), ("k_stiff", stiff_constant)):
        squared_frequency = constant / inertia
        if not tiny <= squared_frequency <= huge:
            return (
                f"the squared frequency {name} / inertia = {squared_frequency:.3g} is not a normal double "
                f"(outside [{tiny:.3g}, {huge:.3g}]); the step divides by its root"
            )
    bound = _energy_bound(joint, dt, stiff_energy, torque, horizon)
    if not (
        bound <= huge / 4.0
        and (exponent + 1) * (bound / soft_constant) <= huge / 2.0
        and 2.0 * (bound / inertia) <= huge / 2.0
    ):
        return (
            f"the energy the steps can reach, {bound:.3g} J from the start (phi, phi') = "
            f"({deflection:.3g} rad, {rate:.3g} rad/s), makes phi^{exponent + 1} or phi'^2 overflow "
            f"(at most {huge / 4.0:.3g} J, {huge / 2.0:.3g} for (n + 1) E / k_soft and 2 E / inertia)"
        )
    return _phase_violation(joint, dt, bound)


def _energy_bound(joint: VariableStiffnessJoint, dt: float, stiff_energy: float, torque: float, horizon: float) -> float:
    r"""The energy :math:`E^*` the steps can reach (J), bounded as :func:`finite_step_violation` says (power springs)."""
    huge, inertia = validation.FLOAT_MAX, joint.inertia
    soft_constant, stiff_constant = joint.soft.coefficient, joint.stiff.coefficient  # type: ignore[attr-defined]
    exponent = joint.soft.exponent  # type: ignore[attr-defined]
    ratio = stiff_constant / soft_constant
    energy = stiff_energy
    if torque > 0.0:
        offset = (torque / soft_constant) ** (1.0 / exponent) if torque / soft_constant <= huge else math.inf
        with np.errstate(all="ignore"):
            energy = 4.0 * stiff_energy + 6.0 * float(joint.stiff.potential(offset))
    bound = ratio * energy
    if exponent == 1:
        duration = max(horizon, dt)
        growth = math.sqrt(stiff_constant / inertia) * duration
        root = math.sqrt(stiff_energy) + torque * duration / math.sqrt(2.0 * inertia)
        amplitude = root * math.exp(growth) if growth <= math.log(huge) else math.inf  # sqrt(W) at the end
        episode_bound = amplitude * amplitude
        if horizon > dt:
            bound = episode_bound  # every step of the episode, not just the first
        else:
            bound = min(bound, episode_bound)
    return bound


def _phase_violation(joint: VariableStiffnessJoint, dt: float, bound: float) -> str | None:
    """Check 3 of :func:`finite_step_violation`: the phase of one step at the energy ``bound`` (J)."""
    huge, inertia = validation.FLOAT_MAX, joint.inertia
    soft_constant, stiff_constant = joint.soft.coefficient, joint.stiff.coefficient  # type: ignore[attr-defined]
    exponent = joint.soft.exponent  # type: ignore[attr-defined]
    frequency = math.sqrt(stiff_constant / inertia)
    if exponent > 1:
        frequency *= (4.0 * bound / soft_constant) ** 0.25
        if not frequency * dt <= MAX_ARGUMENT:
            return (
                f"the argument of the Jacobi functions over one step, A sqrt(k_stiff / inertia) dt = {frequency * dt:.3g}, "
                f"exceeds {MAX_ARGUMENT:.3g}, beyond which their argument reduction is not exact"
            )
    if not frequency * dt <= huge:
        return f"the phase of one step, {frequency * dt:.3g} rad, overflows"
    return None
