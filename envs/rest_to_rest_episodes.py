r"""The episodes of a rest-to-rest task: what each draws (target, joint, disturbances, start) and what reset options set.

The functions behind :meth:`envs.rest_to_rest_task.RestToRestTask.sample_episode`, ``episode_extras``,
``sample_disturbance`` and ``episode_options``; every draw comes from the generator passed in, in a fixed order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.visco_elastic import PARAMETER_NAMES, ViscoElasticJoint
from envs.rest_to_rest_disturbances import EpisodeDisturbance
from envs.rest_to_rest_limits import (
    NUMERIC_ARGUMENTS,
    LimitsTask,
    episode_joint_violation,
    joint_accepted,
    start_error_limit,
)

FloatArray = npt.NDArray[np.float64]


class EpisodeTask(LimitsTask, Protocol):
    """What these functions read of a task: :class:`envs.rest_to_rest_limits.LimitsTask`, its draw and its errors.

    :class:`envs.rest_to_rest_task.RestToRestTask` offers it; a protocol rather than the task class, so that the
    task module imports this one and not the other way round.
    """

    def sample_episode(self, rng: np.random.Generator) -> tuple[float, ViscoElasticJoint]:
        """An episode's target and joint (:func:`sample_episode`)."""
        ...

    def errors(self, r: Any, phi: Any, v: Any, w: Any, target: Any) -> tuple[Any, Any, Any, Any]:
        """Errors to the goal ``(r - r_f, phi, r', phi')`` divided by the scales (floats or arrays)."""
        ...


def sample_episode(task: EpisodeTask, rng: np.random.Generator) -> tuple[float, ViscoElasticJoint]:
    """Draw an episode's target and joint (the nominal ones when nothing is randomised)."""
    target = task.target
    if task.target_range is not None:
        target = float(rng.uniform(*task.target_range))
    joint = task.joint
    spreads = task.parameter_spread
    if any(spreads):
        if spreads[0] == spreads[1] == spreads[2] == spreads[3]:  # the one-number form, drawn as ever
            factors = rng.uniform(1.0 - spreads[0], 1.0 + spreads[0], size=4)
        else:  # a spread of 0 gives the factor 1 + 0 * U = 1 exactly
            factors = rng.uniform(1.0 - np.asarray(spreads), 1.0 + np.asarray(spreads))
        joint = joint.scaled(factors)
    return target, joint


def episode_extras(task: EpisodeTask, target: float, joint: ViscoElasticJoint) -> FloatArray:
    """The observed randomised quantities of an episode (:attr:`extra_names`), normalised by their nominal values."""
    extras: list[float] = []
    if not task.observe_parameters:
        return np.asarray(extras, dtype=np.float64)
    if task.target_range is not None:
        extras.append(target / abs(task.target))
    nominal = task.joint
    ratios = (
        joint.m / nominal.m,
        joint.b / nominal.b,
        joint.k / nominal.k,
        joint.d / nominal.d if nominal.d > 0 else joint.d,
    )
    extras += [ratio for ratio, spread in zip(ratios, task.parameter_spread, strict=True) if spread > 0.0]
    return np.asarray(extras, dtype=np.float64)


def sample_disturbance(task: EpisodeTask, joint: ViscoElasticJoint, rng: np.random.Generator) -> EpisodeDisturbance:
    """Draw an episode's impulse step, then its plant (``joint`` perturbed by ``model_mismatch``).

    Nothing is drawn for a disturbance that is off, so that the draws of the others (and of an
    undisturbed task) stay the same.
    """
    disturbances = task.disturbances
    step, velocity = -1, 0.0
    if disturbances.impulse is not None:
        low, high = disturbances.impulse_steps
        step = int(rng.integers(low, high + 1))
        velocity = disturbances.impulse[0]
    plant = joint
    spread = disturbances.model_mismatch
    if spread > 0.0:
        factors = rng.uniform(1.0 - spread, 1.0 + spread, size=4)
        plant = joint.scaled(factors)
    return EpisodeDisturbance(plant_joint=plant, impulse_step=step, impulse_velocity=velocity)


START_OPTIONS = ("initial_state", "initial_decoupled_state", "start")
"""The reset options that set an episode's start themselves (no start is then taken from ``start_range``)."""


def sample_start(task: EpisodeTask, options: Mapping[str, Any] | None, rng: np.random.Generator) -> FloatArray | None:
    """Draw an episode's start, at rest and undeformed at :math:`r(0)` uniform in ``start_range``; or ``None``.

    Drawn after every other draw of the episode (target, parameters, disturbances), so that those are the draws of
    a task without ``start_range``; nothing is drawn without it. The start is drawn, then replaced, when a reset
    option sets it (``initial_state``, ``initial_decoupled_state`` or ``start="nominal"``): ``None`` is returned
    then, and the generator moves on as after a drawn start.
    """
    if task.start_range is None:
        return None
    position = float(rng.uniform(*task.start_range))
    if options and any(name in options for name in START_OPTIONS):
        return None
    return np.array([position, 0.0, 0.0, 0.0])


def episode_options(
    task: EpisodeTask, options: Mapping[str, Any] | None, rng: np.random.Generator
) -> tuple[float, ViscoElasticJoint, FloatArray]:
    """Resolve ``reset(options=...)`` into ``(target, joint, initial decoupled state)``.

    Recognised keys: ``target`` (m), ``parameters`` (a mapping of ``m, b, k, d, u_max``
    overriding the episode's joint), ``initial_state`` (physical ``(q, theta, q', theta')``) or
    ``initial_decoupled_state`` (``(r, phi, r', phi')``), ``start`` (``"nominal"``: at rest at the origin, not
    drawn from ``start_range``; checked by :func:`envs.reset_options.rest_to_rest_options`). Anything not given is
    drawn as in :meth:`sample_episode` (or nominal); the start of ``start_range`` comes later, from
    :func:`sample_start`.
    """
    options = dict(options or {})
    unknown = set(options) - {"target", "parameters", "initial_state", "initial_decoupled_state", "start"}
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {sorted(unknown)}; expected target, parameters, initial_state, "
            "initial_decoupled_state, start"
        )
    target, joint = task.sample_episode(rng)
    if "target" in options:
        target = validation.nonzero("target", options["target"])
    if "parameters" in options:
        parameters = dict(options["parameters"])
        bad = set(parameters) - set(PARAMETER_NAMES)
        if bad:
            raise ValueError(f"unknown parameter(s) {sorted(bad)} in reset options; expected {', '.join(PARAMETER_NAMES)}")
        joint = replace(joint, **parameters)
    if "initial_state" in options and "initial_decoupled_state" in options:
        raise ValueError("give initial_state or initial_decoupled_state, not both")
    state = np.zeros(4)
    if "initial_state" in options:
        state = joint.to_decoupled(validation.finite_vector("initial_state", options["initial_state"], 4))
    elif "initial_decoupled_state" in options:
        state = validation.finite_vector("initial_decoupled_state", options["initial_decoupled_state"], 4)
    if options:
        _check_options_finite(task, options, target, joint, state)
    return target, joint, state


def _check_options_finite(
    task: EpisodeTask, options: Mapping[str, Any], target: float, joint: ViscoElasticJoint, state: FloatArray
) -> None:
    """Refuse reset options whose episode's steps would not be finite, naming the option and its range."""
    if "parameters" in options:
        reason = episode_joint_violation(task, joint)
        if reason is not None:
            remedies = []
            for name in options["parameters"]:
                value = float(getattr(joint, name))
                interval = validation.positive_admissible(lambda x, name=name: joint_accepted(task, joint, name, x), value)
                if interval is not None and not interval[0] <= value <= interval[1]:
                    text = validation.interval_text(interval, NUMERIC_ARGUMENTS[name])
                    remedies.append(f"options['parameters']['{name}'] = {value:.6g} must lie in {text}")
            advice = "; or ".join(remedies) if remedies else "change the parameters together"
            raise ValueError(f"the exact step of the episode would not be finite: {reason}. {advice} (the others as given)")
    with np.errstate(all="ignore"):
        errors = np.abs(np.asarray(task.errors(*(float(v) for v in state), target)))
        limit = start_error_limit(task, joint if "parameters" in options else None)
    if not np.all(errors <= limit):
        widths = limit * task.scales.as_array()
        given = ", ".join(
            f"{name}={options[name]!r}" for name in ("target", "initial_state", "initial_decoupled_state") if name in options
        )
        raise ValueError(
            f"reset options {given} start the episode at the errors (r - r_f, phi, r', phi') = "
            f"{tuple(float(v) for v in state - [target, 0, 0, 0])}, "
            f"which must lie within +-({widths[0]:.3g} m, {widths[1]:.3g} m, {widths[2]:.3g} m/s, {widths[3]:.3g} m/s) "
            f"({limit:.3g} natural scales) for every step of the episode to stay finite"
        )


def checked_start_range(start_range: Any) -> tuple[float, float] | None:
    """``start_range`` checked: ``None`` or ``(low, high)`` of finite positions in m with ``low < high``."""
    if start_range is None:
        return None
    admissible = "None or a pair (low, high) of centre-of-mass positions in m with low < high"
    try:
        pair = list(start_range)
        if len(pair) != 2:
            raise ValueError
        low = validation.real_number("start_range[0]", pair[0])
        high = validation.real_number("start_range[1]", pair[1])
    except (TypeError, ValueError):
        raise ValueError(f"start_range must be {admissible}, got {start_range!r}") from None
    if not low < high:
        raise ValueError(f"start_range must be {admissible}, got {start_range!r}")
    return (low, high)


def check_start_range(task: EpisodeTask) -> None:
    """Refuse a ``start_range`` whose ends would start an episode too far for its steps to stay finite."""
    if task.start_range is None:
        return
    targets = [task.target] if task.target_range is None else list(task.target_range)
    with np.errstate(all="ignore"):
        limit = start_error_limit(task)
    distance = float(task.scales.as_array()[0])
    widest = limit * distance
    for end in task.start_range:
        for target in targets:
            if not abs(end - target) / distance <= limit:
                raise ValueError(
                    f"start_range = {task.start_range!r} must keep every start within {widest:.3g} m of the target "
                    f"{target:g} m for the steps of the episode to stay finite, got the end {end:g} m"
                )
