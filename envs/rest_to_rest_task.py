r"""The rest-to-rest task of seed 000 as data: scales, goal set, observation and reward.

Everything here is shared by :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, its vector
version and the solvers of :mod:`optimal` (the discrete-time optimum reaches the goal set defined by
:meth:`RestToRestTask.goal_box`), so that an agent and its yardstick are scored on the same task.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from envs import rest_to_rest_episodes as episodes
from envs.models import validation
from envs.models.goal_box import Discretisation, GoalBox, in_box
from envs.models.numerics import maximum, sqrt, steps_covering
from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_config import (
    DEFAULT_DT,
    DEFAULT_TIME_LIMIT_FACTOR,
    DEFAULT_TOLERANCE,
    NO_SPREAD,
    PRESETS,
    RANDOMISED_PARAMETERS,
    RestToRestConfig,
    Shaping,
    spread_vector,
    tolerance_vector,
)
from envs.rest_to_rest_disturbances import Disturbances, EpisodeDisturbance, make_disturbances
from envs.rest_to_rest_limits import (
    NUMERIC_ARGUMENTS,
    check_deflection_box,
    episode_joint_violation,
    finite_task_violation,
    observation_bound,
    reachable_error_bound,
    start_error_limit,
    worst_motion,
)
from envs.task_config import config_arguments

__all__ = [  # the task and its builder, and the names of its parts that were defined here before the split
    "DEFAULT_DT",
    "DEFAULT_TIME_LIMIT_FACTOR",
    "DEFAULT_TOLERANCE",
    "NUMERIC_ARGUMENTS",
    "PRESETS",
    "RANDOMISED_PARAMETERS",
    "Discretisation",
    "Disturbances",
    "EpisodeDisturbance",
    "GoalBox",
    "RestToRestConfig",
    "RestToRestTask",
    "Scales",
    "Shaping",
    "argument_ranges",
    "build_rest_to_rest_task",
    "check_deflection_box",
    "episode_joint_violation",
    "finite_task_violation",
    "make_disturbances",
    "make_rest_to_rest_task",
    "reachable_error_bound",
    "spread_vector",
    "start_error_limit",
    "tolerance_vector",
    "worst_motion",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Scales:
    r"""Natural scales of the joint and task, used to normalise observations and the goal box.

    ``distance`` is :math:`|r_f|`; ``deflection`` the static deflection
    :math:`u_{max} m/(M k)`; ``speed`` the peak speed of the rigid bang-bang motion,
    :math:`\sqrt{u_{max}|r_f|/M}`; ``deflection_rate`` is :math:`\omega` times the static deflection.
    """

    distance: float
    deflection: float
    speed: float
    deflection_rate: float

    @classmethod
    def of(cls, joint: ViscoElasticJoint, target: float) -> Scales:
        """Scales of ``joint`` moving over ``target``."""
        distance, deflection, speed, deflection_rate = (float(v) for v in joint.scales(target))
        return cls(distance=distance, deflection=deflection, speed=speed, deflection_rate=deflection_rate)

    def as_array(self) -> FloatArray:
        """``(distance, deflection, speed, deflection_rate)``, in the order of the decoupled state."""
        return np.array([self.distance, self.deflection, self.speed, self.deflection_rate])


@dataclass(frozen=True)
class RestToRestTask:
    """Every setting of the rest-to-rest task; built by :func:`make_rest_to_rest_task`."""

    joint: ViscoElasticJoint
    """Nominal joint (the one of every episode unless parameters are randomised)."""
    target: float
    """Nominal displacement :math:`r_f` in m (nonzero; negative mirrors the motion)."""
    dt: float
    """Control period in s."""
    time_limit: float
    """Truncation time in s; an episode lasts at most :attr:`max_steps` steps."""
    tolerance: FloatArray
    """Goal-box half-widths as fractions of the scales ``(distance, deflection, speed, deflection_rate)``."""
    shaping: Shaping = "none"
    """Potential-based shaping: ``'none'``, ``'distance'`` (minus the normalised distance to the goal) or
    ``'time'`` (minus a lower estimate of the time to go, see :meth:`shaping_potential`)."""
    shaping_weight: float = 1.0
    """Weight of the shaping potential (seconds per unit of normalised distance, or per second)."""
    shaping_gamma: float = 1.0
    """Discount of the shaping term; set it to the agent's ``gamma`` to keep its optimal policy."""
    target_range: tuple[float, float] | None = None
    """If set, each episode draws :math:`r_f` uniformly from this range (domain randomisation)."""
    parameter_spread: tuple[float, float, float, float] = NO_SPREAD
    """Relative spreads of ``(m, b, k, d)``: each episode draws each within ``(1 +- spread)`` of nominal
    (uniformly; a spread of 0 keeps the parameter nominal)."""
    observe_parameters: bool = True
    """Whether the observation carries the randomised quantities (False: a partially observed task)."""
    disturbances: Disturbances = field(default_factory=Disturbances)
    """Force noise, impulse and model mismatch (:class:`Disturbances`; off by default)."""
    start_range: tuple[float, float] | None = None
    """If set, each episode starts at rest, undeformed, at :math:`r(0)` drawn uniformly in this range (m), after
    every other draw (:meth:`sample_start`); ``None``: at the origin."""
    scales: Scales = field(init=False)
    """Natural scales of the nominal joint and target (fixed for the whole environment)."""

    def __post_init__(self) -> None:
        """Derive the scales and the constants of :meth:`errors`, :meth:`in_goal` and :meth:`observe`."""
        object.__setattr__(self, "scales", Scales.of(self.joint, self.target))
        object.__setattr__(self, "_inverse_scales", tuple(float(v) for v in 1.0 / self.scales.as_array()))
        object.__setattr__(self, "_half_widths", tuple(float(v) for v in self.tolerance * self.scales.as_array()))
        bound = self.observation_bound()
        object.__setattr__(self, "_bound", bound)
        object.__setattr__(self, "_core_bound", tuple(float(v) for v in bound[:4]))
        object.__setattr__(self, "_core_bound_column", bound[:4, None].copy())
        object.__setattr__(self, "_time_scale", self.joint.time_scale(self.target))
        object.__setattr__(self, "_inverse_frequency", 1.0 / self.joint.natural_frequency)

    # ------------------------------------------------------------------ derived settings
    @property
    def max_steps(self) -> int:
        """Steps until truncation: ``time_limit / dt`` rounded up (so no episode is cut short)."""
        return steps_covering(self.time_limit, self.dt)

    @property
    def randomized(self) -> bool:
        """Whether episodes draw their own target or parameters."""
        return self.target_range is not None or any(self.parameter_spread)

    @property
    def randomized_names(self) -> tuple[str, ...]:
        """Names of the quantities each episode draws: ``target`` and those of ``m, b, k, d`` with a spread."""
        names = ["target"] if self.target_range is not None else []
        return (*names, *(name for name, s in zip(RANDOMISED_PARAMETERS, self.parameter_spread, strict=True) if s > 0.0))

    @property
    def extra_names(self) -> tuple[str, ...]:
        """Names of the randomised quantities appended to the observation (none if not ``observe_parameters``)."""
        return self.randomized_names if self.observe_parameters else ()

    @property
    def observation_size(self) -> int:
        """Length of the observation vector."""
        return 4 + len(self.extra_names)

    def with_tolerance(self, tolerance: float | Sequence[float]) -> RestToRestTask:
        """The same task with another goal-box tolerance (e.g. for a curriculum)."""
        return replace(self, tolerance=tolerance_vector(tolerance))

    def goal_box(self, target: float | None = None) -> GoalBox:
        """The goal set for ``target`` (the nominal one by default): rest at ``r_f``, joint undeformed."""
        r_f = self.target if target is None else float(target)
        return GoalBox(center=np.array([r_f, 0.0, 0.0, 0.0]), half_widths=self.tolerance * self.scales.as_array())

    def discretisation(self, target: float | None = None) -> Discretisation:
        """What the discrete-time solvers need of this task: its step, the goal set for ``target``, its time limit."""
        return Discretisation(dt=self.dt, goal_box=self.goal_box(target), max_steps=self.max_steps)

    def observation_bound(self) -> FloatArray:
        """Observation bounds from rest within the time limit (:func:`envs.rest_to_rest_limits.observation_bound`)."""
        return observation_bound(self)

    # ------------------------------------------------------------------ episodes
    def sample_episode(self, rng: np.random.Generator) -> tuple[float, ViscoElasticJoint]:
        """Draw an episode's target and joint (:func:`envs.rest_to_rest_episodes.sample_episode`)."""
        return episodes.sample_episode(self, rng)

    def sample_start(self, options: Mapping[str, Any] | None, rng: np.random.Generator) -> FloatArray | None:
        """Draw an episode's start from :attr:`start_range`, or ``None`` (:func:`envs.rest_to_rest_episodes.sample_start`)."""
        return episodes.sample_start(self, options, rng)

    def episode_extras(self, target: float, joint: ViscoElasticJoint) -> FloatArray:
        """The observed randomised quantities of an episode (:func:`envs.rest_to_rest_episodes.episode_extras`)."""
        return episodes.episode_extras(self, target, joint)

    def sample_disturbance(self, joint: ViscoElasticJoint, rng: np.random.Generator) -> EpisodeDisturbance:
        """Draw an episode's impulse step, then its plant (:func:`envs.rest_to_rest_episodes.sample_disturbance`)."""
        return episodes.sample_disturbance(self, joint, rng)

    def episode_options(
        self, options: Mapping[str, Any] | None, rng: np.random.Generator
    ) -> tuple[float, ViscoElasticJoint, FloatArray]:
        """Resolve ``reset(options=...)`` into ``(target, joint, initial decoupled state)`` (see the function)."""
        return episodes.episode_options(self, options, rng)

    # ------------------------------------------------------------------ observation and reward
    # The three methods below are written with arithmetic only, on the components of the
    # decoupled state, so that the single environment runs them on Python floats and the vector
    # environment on arrays with identical results.
    def errors(self, r: Any, phi: Any, v: Any, w: Any, target: Any) -> tuple[Any, Any, Any, Any]:
        """Errors to the goal ``(r - r_f, phi, r', phi')`` divided by the scales (floats or arrays)."""
        s_r, s_phi, s_v, s_w = self._inverse_scales  # type: ignore[attr-defined]
        return (r - target) * s_r, phi * s_phi, v * s_v, w * s_w

    def in_goal(self, r: Any, phi: Any, v: Any, w: Any, target: Any) -> Any:
        """Whether the state lies in the goal box of :meth:`goal_box` (floats or arrays)."""
        return in_box(r, phi, v, w, target, self._half_widths)  # type: ignore[attr-defined]

    def observe(self, errors: tuple[Any, Any, Any, Any], extras: FloatArray) -> npt.NDArray[np.float32]:
        """The observation: normalised errors, then the randomised quantities, clipped to the bounds.

        ``errors`` as returned by :meth:`errors`; floats give one observation ``(n_obs,)``, arrays
        of shape ``(n,)`` a batch ``(n, n_obs)``.
        """
        bounds = self._core_bound  # type: ignore[attr-defined]
        if isinstance(errors[0], float):
            core = [-b if e < -b else b if e > b else e for e, b in zip(errors, bounds, strict=True)]
            if extras.shape[-1]:
                core += extras.tolist()
            return np.array(core, dtype=np.float32)
        stacked = np.array(errors)  # (4, n)
        np.minimum(stacked, self._core_bound_column, out=stacked)  # type: ignore[attr-defined]
        np.maximum(stacked, -self._core_bound_column, out=stacked)  # type: ignore[attr-defined]
        observation = stacked.T.astype(np.float32)
        if extras.shape[-1]:
            observation = np.concatenate([observation, extras.astype(np.float32)], axis=-1)
        return observation

    def shaping_potential(self, errors: tuple[Any, Any, Any, Any]) -> Any:
        r"""Shaping potential :math:`\Phi` of the normalised errors (floats or arrays).

        ``'distance'``: :math:`\Phi = -w\lVert e\rVert_2`. ``'time'``: :math:`\Phi = -w\max(T_r, T_\phi)`
        with :math:`T_r` the minimum time of the rigid double integrator from :math:`(r - r_f, \dot r)`
        to rest at the goal (bang-bang with one switch on the curve :math:`e = -v|v|/2a`),
        :math:`T_r = \tau(\sigma e_v + 2\sqrt{\sigma e_r + e_v^2/2})` in the normalised errors,
        :math:`\tau = \sqrt{M|r_f|/u_{max}}`, :math:`\sigma = \operatorname{sign}(e_r + e_v|e_v|/2)`;
        and :math:`T_\phi = \sqrt{\dot\phi^2 + \omega^2\phi^2}/g = \sqrt{e_\phi^2 + e_w^2}/\omega`, the
        time the force needs to remove the deflection energy undamped. Both are lower estimates of the
        time still needed, so :math:`-\Phi` approximates the optimal cost to go and the shaped reward
        is near zero along near-optimal motions.
        """
        e_r, e_phi, e_v, e_w = errors
        if self.shaping == "distance":
            return -self.shaping_weight * sqrt(e_r * e_r + e_phi * e_phi + e_v * e_v + e_w * e_w)
        side = 2.0 * (e_r + 0.5 * e_v * abs(e_v) >= 0.0) - 1.0
        rigid = self._time_scale * (side * e_v + 2.0 * sqrt(side * e_r + 0.5 * e_v * e_v))  # type: ignore[attr-defined]
        deflection = sqrt(e_phi * e_phi + e_w * e_w) * self._inverse_frequency  # type: ignore[attr-defined]
        return -self.shaping_weight * maximum(rigid, deflection)


class _TooManySteps(ValueError):
    """More steps than float64 counts exactly: refused like a step that is not finite, with the ranges that fix it."""


def _preset_joint(config: RestToRestConfig) -> tuple[ViscoElasticJoint, float]:
    """The nominal joint and target of ``config``: its explicit values over its ``case`` preset (A without a case)."""
    case = config.case
    if case is None:
        preset = PRESETS["A"]
    elif isinstance(case, str) and case.upper() in PRESETS:
        preset = PRESETS[case.upper()]
    else:
        raise ValueError(f"case must be one of {sorted(PRESETS)} or None, got {case!r}")
    joint = ViscoElasticJoint(
        m=preset["m"] if config.m is None else config.m,
        b=preset["b"] if config.b is None else config.b,
        k=preset["k"] if config.k is None else config.k,
        d=preset["d"] if config.d is None else config.d,
        u_max=config.u_max,
    )
    return joint, validation.nonzero("target", preset["target"] if config.target is None else config.target)


def _target_range(target_range: Any) -> tuple[float, float] | None:
    """``target_range`` checked: ``None`` or ``(low, high)`` with ``low < high`` on one side of 0."""
    if target_range is None:
        return None
    if len(target_range) != 2:
        raise ValueError(f"target_range must be a pair (low, high), got {target_range!r}")
    low = validation.nonzero("target_range[0]", target_range[0])
    high = validation.nonzero("target_range[1]", target_range[1])
    if not low < high or low * high <= 0.0:
        raise ValueError(f"target_range must satisfy low < high on one side of 0 (0 is excluded), got {target_range!r}")
    return (low, high)


def _time_limit(
    config: RestToRestConfig,
    joint: ViscoElasticJoint,
    r_f: float,
    target_range: tuple[float, float] | None,
    spreads: Any,
    dt: float,
) -> float:
    """The time limit given, or the default of the slowest, farthest episode; at least ``dt``."""
    time_limit = config.time_limit
    if time_limit is None:
        farthest = max(abs(r_f), *(abs(t) for t in target_range)) if target_range else abs(r_f)
        slowest = joint
        if spreads[0] > 0.0 or spreads[1] > 0.0:
            slowest = joint.scaled((1 + spreads[0], 1 + spreads[1], 1.0, 1.0))
        time_limit = DEFAULT_TIME_LIMIT_FACTOR * slowest.rigid_body_time(farthest)
    time_limit = validation.positive("time_limit", time_limit)
    if dt > time_limit:
        which = (
            "time_limit"
            if config.time_limit is not None
            else "the default time limit (five rigid-body times 2 sqrt((m + b) |target| / u_max))"
        )
        raise ValueError(f"dt must be <= {which} = {time_limit:g} s, got {dt!r}")
    return time_limit


def _shaping(config: RestToRestConfig) -> tuple[Shaping, float, float]:
    """``(shaping, shaping_weight, shaping_gamma)`` checked."""
    if config.shaping not in ("none", "distance", "time"):
        raise ValueError(f"shaping must be 'none', 'distance' or 'time', got {config.shaping!r}")
    weight = validation.non_negative("shaping_weight", config.shaping_weight)
    gamma = validation.real_number("shaping_gamma", config.shaping_gamma)
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"shaping_gamma must lie in (0, 1], got {gamma!r}")
    return config.shaping, weight, gamma


def _make_task(config: RestToRestConfig) -> RestToRestTask:
    """Build and validate the :class:`RestToRestTask` of ``config``, each argument in turn (the first bad one named)."""
    joint, r_f = _preset_joint(config)
    dt = validation.positive("dt", config.dt)
    target_range = _target_range(config.target_range)
    start_range = episodes.checked_start_range(config.start_range)
    spreads = spread_vector(config.parameter_spread)
    if not isinstance(config.observe_parameters, bool | np.bool_):
        raise ValueError(f"observe_parameters must be True or False, got {config.observe_parameters!r}")
    time_limit = _time_limit(config, joint, r_f, target_range, spreads, dt)
    shaping, shaping_weight, shaping_gamma = _shaping(config)
    tolerance = tolerance_vector(config.tolerance)
    check_deflection_box(joint, r_f, tolerance, time_limit)
    if not time_limit / dt <= validation.MAX_STEPS:
        raise _TooManySteps(
            f"time_limit / dt = {time_limit / dt:.3g} steps exceeds 2^53 (float64 counts steps exactly only up to it): "
            f"dt = {dt!r} must lie in [{time_limit / validation.MAX_STEPS:.3g}, {time_limit:.3g}] s, or time_limit = "
            f"{time_limit!r} in [{dt:.3g}, {dt * validation.MAX_STEPS:.3g}] s"
        )
    disturbances = make_disturbances(
        config.force_noise, config.impulse, config.model_mismatch, dt, steps_covering(time_limit, dt)
    )
    task = RestToRestTask(
        joint=joint,
        target=r_f,
        dt=dt,
        time_limit=time_limit,
        tolerance=tolerance,
        shaping=shaping,
        shaping_weight=shaping_weight,
        shaping_gamma=shaping_gamma,
        target_range=target_range,
        parameter_spread=spreads,
        observe_parameters=bool(config.observe_parameters),
        disturbances=disturbances,
        start_range=start_range,
    )
    episodes.check_start_range(task)
    return task


def _task_or_reason(arguments: Mapping[str, Any]) -> tuple[RestToRestTask | None, str | None]:
    """The task of ``arguments`` and ``None``, or ``None`` and why its steps would not be finite (other errors raise)."""
    config = RestToRestConfig(**arguments)
    try:
        with np.errstate(all="ignore"):
            task = _make_task(config)
    except _TooManySteps as error:
        return None, str(error).split(":")[0]
    except (OverflowError, ZeroDivisionError) as error:
        return None, f"the task's derived quantities overflow or vanish ({error})"
    with np.errstate(all="ignore"):
        return task, finite_task_violation(task)


def _accepted(arguments: Mapping[str, Any]) -> bool:
    try:
        _, reason = _task_or_reason(arguments)
    except (ValueError, TypeError):
        return False
    return reason is None


def argument_ranges(
    arguments: Mapping[str, Any], names: Sequence[str] = tuple(NUMERIC_ARGUMENTS)
) -> dict[str, tuple[float, float] | None]:
    """For each numeric argument of ``names``, the range of values :func:`make_rest_to_rest_task` accepts, the others as given.

    ``arguments`` are keyword arguments of :class:`RestToRestConfig` (the others at their defaults). ``target`` is
    given by its magnitude (its sign kept); ``None`` where no value is accepted. Found by
    :func:`envs.models.validation.positive_admissible` on the constructor's own checks, so a value inside is
    accepted.
    """
    ranges: dict[str, tuple[float, float] | None] = {}
    for name in names:
        value = arguments.get(name)
        sign = -1.0 if name == "target" and isinstance(value, int | float) and value < 0 else 1.0
        ranges[name] = validation.positive_admissible(
            lambda x, name=name, sign=sign: _accepted({**arguments, name: sign * x}),
            abs(float(value)) if isinstance(value, int | float) and not isinstance(value, bool) and value else 1.0,
        )
    return ranges


def _refusal(arguments: Mapping[str, Any], reason: str) -> ValueError:
    """A ``ValueError`` with ``reason`` and, for each numeric argument whose change would make the steps finite, its range."""
    given = {name: arguments.get(name) for name in NUMERIC_ARGUMENTS}
    names = [name for name, value in given.items() if value is not None]
    remedies = []
    for name, interval in argument_ranges(arguments, names).items():
        value = float(given[name])  # type: ignore[arg-type]
        magnitude = abs(value)
        if interval is not None and not interval[0] <= magnitude <= interval[1]:
            what = f"|{name}|" if name == "target" else name
            text = validation.interval_text(interval, NUMERIC_ARGUMENTS[name])
            if interval[0] == 0.0 and name not in ("d", "force_noise"):
                text = "(0" + text[2:]
            remedies.append(f"{what} = {value:.6g} must lie in {text}")
    advice = "; or ".join(remedies) if remedies else "no single one of " + ", ".join(names) + " can be changed to fix it"
    return ValueError(f"the steps would not be finite in double precision: {reason}. {advice} (the other arguments as given)")


def build_rest_to_rest_task(config: RestToRestConfig) -> RestToRestTask:
    """Build and validate the :class:`RestToRestTask` of ``config``.

    A task whose steps would not be finite (:func:`envs.rest_to_rest_limits.finite_task_violation`) is refused
    with the range of each numeric argument that would fix it; any other bad value raises ``ValueError`` naming it.
    """
    arguments = config_arguments(config)
    task, reason = _task_or_reason(arguments)
    if reason is not None:
        raise _refusal(arguments, reason)
    assert task is not None
    return task


def make_rest_to_rest_task(case: str | None = None, **arguments: Any) -> RestToRestTask:
    """Build and validate a :class:`RestToRestTask`: ``case`` and ``arguments`` are the fields of :class:`RestToRestConfig`.

    Explicit parameters override the ``case`` preset; without a case, they default to case A. An unknown keyword
    raises ``TypeError`` (as a constructor does); see :func:`build_rest_to_rest_task` for the checks.
    """
    return build_rest_to_rest_task(RestToRestConfig(case=case, **arguments))
