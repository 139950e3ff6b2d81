r"""When the steps of an energy-pumping task stay finite: the box of plants, the starts, the refusals' checks."""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.vsa import VariableStiffnessJoint
from envs.models.vsa_limits import finite_step_violation

FloatArray = npt.NDArray[np.float64]


class LimitsTask(Protocol):
    """What these limits read of a task: :class:`envs.vsa_task.VSATask` offers it.

    A protocol rather than the task class, so that the task module imports this one and not the other way round.
    """

    joint: VariableStiffnessJoint
    """The nominal joint."""
    dt: float
    """Control period in s."""
    step_range: tuple[int, int]
    """Least and greatest number of steps of an episode."""
    initial_state: FloatArray
    """``(phi(0), phi_dot(0))`` in rad and rad/s."""
    initial_rate_range: tuple[float, float] | None
    """The range episodes draw :math:`\\dot\\phi(0)` from, or ``None``."""
    initial_angle_range: tuple[float, float] | None
    """The range episodes draw :math:`\\phi(0)` from, or ``None``."""
    inertia_spread: float
    """The relative spread of the inertia episodes draw."""
    model_mismatch: float
    """The relative spread of the plant's inertia and spring constants."""
    torque_noise: float
    """Standard deviation in N m of the torque noise."""
    initial_energy: float
    """:math:`E_0` in J."""
    deflection_scale: float
    """Amplitude of the soft spring at :math:`E_0`, in rad."""
    rate_scale: float
    """Peak rate at :math:`E_0`, in rad/s."""


# ---------------------------------------------------------------------- finite steps
NUMERIC_ARGUMENTS: dict[str, str] = {
    "k_soft": "N m/rad^n",
    "k_stiff": "N m/rad^n",
    "inertia": "kg m^2",
    "final_time": "s",
    "dt": "s",
    "initial_deflection": "rad",
    "initial_rate": "rad/s",
    "torque_noise": "N m",
}
"""The numeric arguments of :func:`make_vsa_task` a refusal for a non-finite step gives the range of."""


def plant_corners(task: LimitsTask, joint: VariableStiffnessJoint | None = None) -> list[VariableStiffnessJoint]:
    """The corners of the box of plants ``task`` can simulate (``inertia_spread`` and ``model_mismatch``), of ``joint``.

    ``joint`` defaults to the task's; each check of :func:`envs.models.vsa_limits.finite_step_violation` is monotone
    in the inertia and each constant, so the corners bound the box.
    """
    joint = task.joint if joint is None else joint
    spread, mismatch = task.inertia_spread, task.model_mismatch
    inertias = {joint.inertia * (1.0 + a) * (1.0 + b) for a in (-spread, spread) for b in (-mismatch, mismatch)}
    if joint.exact_kind is None or mismatch == 0.0:
        return [replace(joint, inertia=inertia) for inertia in sorted(inertias)]
    return [
        replace(joint, inertia=inertia).perturbed(1.0, 1.0 + a, 1.0 + b)
        for inertia in sorted(inertias)
        for a in (-mismatch, mismatch)
        for b in (-mismatch, mismatch)
    ]


def start_violation(
    task: LimitsTask, deflection: float, rate: float, joint: VariableStiffnessJoint | None = None
) -> str | None:
    """Why the first step of ``task`` from ``(deflection, rate)`` would not be finite for some plant, or ``None``.

    Besides :func:`envs.models.vsa_limits.finite_step_violation` on every plant, the rewards divide the energy
    reached, at most :math:`(c_2/c_1)E_2`, by the initial energy :math:`E_0` (``reward_measure='energy'``):
    the quotient must stay below :math:`F/4`.
    """
    torque = task.torque_noise * validation.GAUSSIAN_MAX
    for plant in plant_corners(task, joint):
        reason = finite_step_violation(plant, task.dt, deflection, rate, torque, task.step_range[1] * task.dt)
        if reason is not None:
            return reason
        if plant.exact_kind is not None:
            with np.errstate(all="ignore"):
                reach = float(plant.energy(np.array([deflection, rate]), 1.0))
                ratio = plant.stiff.coefficient / plant.soft.coefficient * reach / task.initial_energy  # type: ignore[attr-defined]
            if not ratio <= validation.FLOAT_MAX / 4.0:
                return (
                    f"the energy one step can reach is {ratio:.3g} times the initial energy {task.initial_energy:.3g} J, "
                    "which overflows the energy reward"
                )
    return None


def finite_task_violation(task: LimitsTask) -> str | None:
    """Why the first step of ``task`` (its observation and reward) would not be finite, or ``None``.

    The scales (the initial energy :math:`E_0`, the amplitude and the peak rate it gives) are normal doubles, the
    observations and rewards divide by them; and :func:`start_violation` holds at every start the task draws
    (its initial state, with the ends of ``initial_rate_range`` and ``initial_angle_range``).
    """
    tiny, huge = validation.FLOAT_TINY, validation.FLOAT_MAX
    rates = [float(task.initial_state[1])] if task.initial_rate_range is None else list(task.initial_rate_range)
    angles = [float(task.initial_state[0])] if task.initial_angle_range is None else list(task.initial_angle_range)
    horizon = task.step_range[1] * task.dt
    for angle in angles:
        for rate in rates:
            for plant in plant_corners(task):
                reason = finite_step_violation(
                    plant, task.dt, angle, rate, task.torque_noise * validation.GAUSSIAN_MAX, horizon
                )
                if reason is not None:
                    return reason
    for name, value in (
        ("the initial energy E_0 (soft profile)", task.initial_energy),
        ("the deflection scale (the soft amplitude at E_0)", task.deflection_scale),
        ("the rate scale sqrt(2 E_0 / inertia)", task.rate_scale),
    ):
        if not tiny <= value <= huge:
            return (
                f"{name} = {value:.3g} is not a normal double (outside [{tiny:.3g}, {huge:.3g}]); "
                "the observation divides by it"
            )
    for angle in angles:
        for rate in rates:
            reason = start_violation(task, angle, rate)
            if reason is not None:
                return reason
    return None


def check_start(task: LimitsTask, state: npt.ArrayLike, name: str = "options['initial_state']") -> None:
    """Refuse a start ``(phi, phi')`` set by reset options whose steps would not be finite (:func:`start_violation`)."""
    deflection, rate = (float(v) for v in np.asarray(state, dtype=np.float64))
    reason = start_violation(task, deflection, rate)
    if reason is None:
        return
    deflections = validation.positive_admissible(lambda x: start_violation(task, x, rate) is None, abs(deflection) or 1.0)
    rates = validation.positive_admissible(lambda x: start_violation(task, deflection, x) is None, abs(rate) or 1.0)
    raise ValueError(
        f"{name} = ({deflection:.6g}, {rate:.6g}) would not give finite steps: {reason}. |phi| must lie in "
        f"{validation.interval_text(deflections, 'rad')} at phi' = {rate:.6g}, or |phi'| in "
        f"{validation.interval_text(rates, 'rad/s')} at phi = {deflection:.6g}"
    )
