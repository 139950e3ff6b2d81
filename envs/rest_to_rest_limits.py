r"""When the steps of a rest-to-rest task stay finite: motion bounds, the box of simulated joints, the refusals' checks."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import replace
from typing import Protocol

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.visco_elastic import ViscoElasticJoint
from envs.models.visco_elastic_limits import finite_step_violation
from envs.rest_to_rest_disturbances import Disturbances

FloatArray = npt.NDArray[np.float64]


class _Scales(Protocol):
    """The task's natural scales (:class:`envs.rest_to_rest_task.Scales`)."""

    def as_array(self) -> FloatArray:
        """``(distance, deflection, speed, deflection rate)``."""
        ...


class LimitsTask(Protocol):
    """What these limits read of a task: :class:`envs.rest_to_rest_task.RestToRestTask` offers it.

    A protocol rather than the task class, so that the task module imports this one and not the other way round.
    """

    joint: ViscoElasticJoint
    """The nominal joint."""
    target: float
    """The nominal target :math:`r_f` in m."""
    dt: float
    """The step in s."""
    max_steps: int
    """Steps until truncation."""
    target_range: tuple[float, float] | None
    """The range episodes draw their target from, or ``None``."""
    parameter_spread: tuple[float, float, float, float]
    """The relative spreads of ``m, b, k, d``."""
    observe_parameters: bool
    """Whether the randomised quantities are observed."""
    disturbances: Disturbances
    """Force noise, impulse and model mismatch."""
    start_range: tuple[float, float] | None
    """The range episodes draw their start :math:`r(0)` from (at rest), or ``None`` (the origin)."""
    scales: _Scales
    """The natural scales of the errors."""

    def observation_bound(self) -> FloatArray:
        """Observation bounds from rest within the time limit (:func:`observation_bound`)."""
        ...


def worst_motion(joint: ViscoElasticJoint, target: float, horizon: float, kick: float) -> list[float]:
    r"""Bounds on :math:`|r - r_f|, |\phi|, |\dot r|, |\dot\phi|` from rest within ``horizon`` for any :math:`|u| \le 1`.

    See :meth:`RestToRestTask.observation_bound` (``kick`` is the impulse's velocity, 0 without).
    """
    gain = joint.u_max / joint.b
    amplitude = gain * horizon + kick
    return [
        abs(target) + joint.u_max * horizon**2 / (2.0 * joint.total_mass) + kick * horizon,
        amplitude / joint.natural_frequency,
        joint.u_max * horizon / joint.total_mass + kick,
        amplitude,
    ]


def check_deflection_box(joint: ViscoElasticJoint, target: float, tolerance: FloatArray, time_limit: float) -> None:
    r"""Refuse a goal box whose deflection half-widths exceed every deflection reachable within the time limit.

    From rest, with :math:`|u| \le 1`, the deflection energy :math:`e = (\dot\phi^2 + \omega^2\phi^2)/2` obeys
    :math:`\dot e \le g|\dot\phi| \le g\sqrt{2e}` (:math:`g = u_{max}/b`; damping only removes energy), so
    within :math:`t \le H` (the time limit) :math:`|\dot\phi| \le gH` and
    :math:`|\phi| \le \min(gH/\omega,\ gH^2/2)`. A half-width ``tolerance * scale`` above that bound makes that
    part of the goal test vacuous: for a soft spring (:math:`\omega H \ll 1`) the static deflection
    :math:`g/\omega^2`, the scale of the box, is far larger than any deflection the motion can build, the
    task silently becomes the rigid body's, and scores against the elastic optimum become meaningless
    (e.g. ``k=1e-6``: box 5e3 m for deflections below 1e3 m). Such a task is refused, not warned about:
    a benchmark whose goal test cannot fail is not the task it claims to be; a smaller ``tolerance``
    (as the message says) or a stiffer joint makes it one.
    """
    g, omega = joint.deflection_gain, joint.natural_frequency
    reachable = {"deflection": min(g * time_limit / omega, 0.5 * g * time_limit**2), "deflection_rate": g * time_limit}
    scales = dict(zip(("deflection", "deflection_rate"), joint.scales(target)[1:4:2], strict=True))
    for index, name in ((1, "deflection"), (3, "deflection_rate")):
        half_width = tolerance[index] * scales[name]
        if half_width > reachable[name]:
            raise ValueError(
                f"tolerance = {tolerance[index]:g} gives a {name} half-width of {half_width:.3g} (k = {joint.k:g} N/m), "
                f"larger than any {name} reachable from rest within the time limit {time_limit:.3g} s "
                f"({reachable[name]:.3g}): the goal test would not bound it; tolerance must be < "
                f"{reachable[name] / scales[name]:.3g} for this joint (or k larger)"
            )


# ---------------------------------------------------------------------- finite steps
NUMERIC_ARGUMENTS: dict[str, str] = {
    "m": "kg",
    "b": "kg",
    "k": "N/m",
    "d": "N s/m",
    "u_max": "N",
    "target": "m",
    "dt": "s",
    "time_limit": "s",
    "force_noise": "N per N",
}
"""The numeric arguments of :func:`make_rest_to_rest_task` a refusal for a non-finite step gives the range of."""


def factor_ranges(spreads: Sequence[float], mismatch: float) -> list[tuple[float, ...]]:
    """For each relative spread, the extreme factors ``((1 - s)(1 - mismatch), (1 + s)(1 + mismatch))``, or ``(1,)``."""
    return [
        ((1.0 - spread) * (1.0 - mismatch), (1.0 + spread) * (1.0 + mismatch)) if spread > 0.0 or mismatch > 0.0 else (1.0,)
        for spread in spreads
    ]


def _box_joints(task: LimitsTask) -> list[ViscoElasticJoint]:
    """The corners of the box of joints the task can simulate: randomised ``m, b, k, d``, widened by ``model_mismatch``.

    Each check of :func:`envs.models.visco_elastic_limits.finite_step_violation` is monotone in each parameter, so
    the corners bound the whole box.
    """
    mismatch = task.disturbances.model_mismatch
    joint = task.joint
    return [joint.scaled(f) for f in itertools.product(*factor_ranges(task.parameter_spread, mismatch))]


def reachable_error_bound(task: LimitsTask, joint: ViscoElasticJoint | None = None) -> float:
    r"""A bound on the normalised errors (observation entries 0-3, before clipping) over an episode from rest.

    For the task's own joints, the observation bounds of :meth:`RestToRestTask.observation_bound` (proven for
    any policy from rest, the impulse and the mismatched plants included); for the ``joint`` of reset
    options, :func:`worst_motion` of its mismatched corners in the task's (nominal) scales, doubled for the
    shift of the centre of mass under ``model_mismatch``. Times :math:`1 + \sigma z_{max}` for the force
    noise of standard deviation :math:`\sigma` (a force of at most :math:`(1 + \sigma z_{max})u_{max}`,
    :math:`z_{max}` = :data:`~envs.models.validation.GAUSSIAN_MAX`; the response is linear in the force).
    """
    disturbances = task.disturbances
    if joint is None:
        core = float(np.max(task.observation_bound()[:4]))
    else:
        horizon = task.max_steps * task.dt
        kick = 0.0 if disturbances.impulse is None else abs(disturbances.impulse[0])
        scales = task.scales.as_array()
        core = max(
            float(np.max(np.asarray(worst_motion(j, task.target, horizon, kick)) / scales)) for j in _mismatched(task, joint)
        )
        core *= 2.0 if disturbances.model_mismatch > 0.0 else 1.0
    return core * (1.0 + disturbances.force_noise * validation.GAUSSIAN_MAX)


def _mismatched(task: LimitsTask, joint: ViscoElasticJoint) -> list[ViscoElasticJoint]:
    """The corners of the plants ``model_mismatch`` makes of ``joint`` (``joint`` alone without mismatch)."""
    spread = task.disturbances.model_mismatch
    if spread == 0.0:
        return [joint]
    factors = ((1.0 - spread, 1.0 + spread),) * 4
    return [joint.scaled(f) for f in itertools.product(*factors)]


def start_error_limit(task: LimitsTask, joint: ViscoElasticJoint | None = None) -> float:
    r"""The largest normalised error to the goal a start set by ``reset(options=...)`` may have in each entry.

    By linearity the state from a start :math:`x_0` is :math:`\Phi(t)x_0` plus the motion from rest. In the
    normalised errors :math:`e`, the rigid part moves :math:`e_r` by :math:`e_v t/\tau`
    (:math:`\tau = \sqrt{M|r_f|/u_{max}}`, the nominal time scale) and keeps :math:`e_v`; the deflection's
    energy norm :math:`\sqrt{\dot\phi^2 + \omega_p^2\phi^2}` never grows without input (damping only removes
    energy), so :math:`e_\phi, e_w` stay within :math:`(1 + \rho)\max|e_0|`, :math:`\rho` the largest ratio of
    the simulated joints' :math:`\omega_p` to the nominal :math:`\omega` or back. With the horizon
    :math:`H` and :func:`reachable_error_bound` :math:`R`, every error stays below
    :math:`\max|e_0|(2 + H/\tau + 2\rho) + R`, which must not exceed
    :data:`~envs.models.validation.SQUARE_LIMIT` (the shaped rewards square the errors); and the start's
    physical coordinates (error times scale) must stay finite. ``joint`` is the episode's joint when reset
    options set it (the task's joints otherwise).
    """
    horizon = task.max_steps * task.dt
    tau = task.joint.time_scale(task.target)
    nominal = task.joint.natural_frequency
    joints = _box_joints(task) if joint is None else _mismatched(task, joint)
    ratio = max(max(j.natural_frequency / nominal, nominal / j.natural_frequency) for j in joints)
    room = validation.SQUARE_LIMIT - reachable_error_bound(task, joint)
    growth = 2.0 + horizon / tau + 2.0 * ratio
    largest_scale = float(np.max(task.scales.as_array()))
    return max(0.0, min(room / growth, validation.FLOAT_MAX / (4.0 * largest_scale)))


def episode_joint_violation(task: LimitsTask, joint: ViscoElasticJoint) -> str | None:
    """Why the steps of an episode of ``task`` with the joint ``joint`` (of reset options) would not be finite, or ``None``."""
    for plant in _mismatched(task, joint):
        reason = finite_step_violation(plant, task.dt)
        if reason is not None:
            return reason
    reach = reachable_error_bound(task, joint)
    if not reach <= validation.SQUARE_LIMIT:
        return (
            f"the errors it can reach within the time limit, {reach:.3g} natural scales of the task, exceed "
            f"{validation.SQUARE_LIMIT:.3g} (the shaped reward squares them)"
        )
    return None


def finite_task_violation(task: LimitsTask) -> str | None:
    """Why the steps of ``task`` (its observations, rewards and states) would not all be finite, or ``None``.

    Every simulated joint (the corners of :func:`_box_joints`) must pass
    :func:`envs.models.visco_elastic_limits.finite_step_violation`; the natural scales must be normal doubles (the
    errors are divided by them); the observation bounds must be finite in float32 (the observation space);
    and the errors reachable from rest (:func:`reachable_error_bound`) must have finite squares (the shaping).
    """
    for joint in _box_joints(task):
        reason = finite_step_violation(joint, task.dt)
        if reason is not None:
            suffix = (
                ""
                if joint == task.joint
                else f" (for the simulated joint m={joint.m:.3g}, b={joint.b:.3g}, k={joint.k:.3g}, d={joint.d:.3g})"
            )
            return reason + suffix
    for name, scale in zip(("distance", "deflection", "speed", "deflection rate"), task.scales.as_array(), strict=True):
        if not validation.FLOAT_TINY <= scale <= validation.FLOAT_MAX:
            return f"the natural {name} scale {scale:.3g} is not a normal double (the errors are divided by it)"
    bound = task.observation_bound()
    if not np.all(bound <= validation.FLOAT32_MAX):
        return (
            f"the observation bounds {bound.max():.3g} overflow float32 "
            "(the largest motion within the time limit, in natural scales)"
        )
    reach = reachable_error_bound(task)
    if not reach <= validation.SQUARE_LIMIT:
        return (
            f"the errors reachable within the time limit, {reach:.3g} natural scales, exceed "
            f"{validation.SQUARE_LIMIT:.3g} (the shaped reward squares them)"
        )
    return None


def joint_accepted(task: LimitsTask, joint: ViscoElasticJoint, name: str, value: float) -> bool:
    """Whether ``joint`` with ``name`` set to ``value`` gives an episode of ``task`` finite steps."""
    try:
        with np.errstate(all="ignore"):
            return episode_joint_violation(task, replace(joint, **{name: value})) is None
    except (ValueError, OverflowError, ZeroDivisionError):
        return False


def observation_bound(task: LimitsTask) -> FloatArray:
    r"""Bounds on the observation, guaranteed from rest within the time limit (from any start of ``start_range``).

    For :math:`|u| \le 1`: :math:`|\dot r| \le u_{max} t / M`, :math:`|r - r_f| \le |r_f| +
    u_{max} t^2/(2M)`, and the deflection energy
    :math:`e = (\dot\phi^2 + \omega^2\phi^2)/2` grows at most as :math:`\sqrt{e} \le g t/\sqrt2`
    (:math:`g = u_{max}/b`, damping only helps), so :math:`|\dot\phi| \le g t` and
    :math:`|\phi| \le g t/\omega`. The worst case over the randomisation box is taken; the
    environments clip to these bounds, which matters only for an initial state set far away
    through ``reset(options=...)``.

    Disturbances: an impulse ``dv`` adds at most :math:`|dv|` to the amplitude
    :math:`\sqrt{\dot\phi^2 + \omega^2\phi^2}` and to :math:`|\dot r|` (:math:`b/M \le 1`),
    and :math:`|dv| t` to the distance; the plants of ``model_mismatch`` widen the box of
    joints, and their state is reported in the nominal coordinates, :math:`r + s\phi` with
    :math:`|s| = |b/M - b'/M'|` at most the width of :math:`b/M` over that box. The force
    noise is unbounded (Gaussian), so with ``force_noise`` the bounds are not guaranteed: the
    observation is clipped to them.
    """
    horizon = task.max_steps * task.dt
    scales = task.scales.as_array()
    kick = 0.0 if task.disturbances.impulse is None else abs(task.disturbances.impulse[0])
    worst = np.zeros(4)
    corners = _corners(task)
    for joint, target in corners:
        worst = np.maximum(worst, worst_motion(joint, target, horizon, kick))
    if task.start_range is not None:  # a start at rest at r(0) moves the distance to the goal by |r(0)| at most
        worst[0] += max(abs(task.start_range[0]), abs(task.start_range[1]))
    if task.disturbances.model_mismatch > 0.0:
        ratios = [joint.b / joint.total_mass for joint, _ in corners]
        shift = max(ratios) - min(ratios)
        worst[0] += shift * worst[1]
        worst[2] += shift * worst[3]
    bound = np.ceil(1.05 * worst / scales + 1.0)
    extras = []
    if task.observe_parameters:
        if task.target_range is not None:
            extras.append(max(abs(task.target_range[0]), abs(task.target_range[1])) / abs(task.target))
        extras += [1.0 + spread for spread in task.parameter_spread if spread > 0.0]
    return np.concatenate([bound, np.ceil(np.asarray(extras, dtype=np.float64) * 100.0) / 100.0])


def _corners(task: LimitsTask) -> list[tuple[ViscoElasticJoint, float]]:
    """The corners of the box of simulated joints (randomised, widened by ``model_mismatch``), with each target."""
    targets = [task.target] if task.target_range is None else list(task.target_range)
    mismatch = task.disturbances.model_mismatch
    if not any(task.parameter_spread[:3]) and mismatch == 0.0:  # d does not enter the bounds (damping only helps)
        return [(task.joint, t) for t in targets]
    ranges = [*factor_ranges(task.parameter_spread[:3], mismatch), (1.0,)]  # d kept nominal
    corners = []
    for factors in itertools.product(*ranges):
        joint = task.joint.scaled(factors)
        corners += [(joint, t) for t in targets]
    return corners
