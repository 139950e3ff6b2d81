r"""The rest-to-rest task of seed 000 as data: scales, goal set, observation and reward.

Everything here is shared by :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, its vector
version and the solvers of :mod:`optimal` (the discrete-time optimum reaches the goal set defined by
:meth:`RestToRestTask.goal_box`), so that an agent and its yardstick are scored on the same task.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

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
    joint_accepted,
    start_error_limit,
    worst_motion,
)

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
        r"""Bounds on the observation, guaranteed from rest within the time limit.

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
        horizon = self.max_steps * self.dt
        scales = self.scales.as_array()
        kick = 0.0 if self.disturbances.impulse is None else abs(self.disturbances.impulse[0])
        worst = np.zeros(4)
        corners = self._corners()
        for joint, target in corners:
            worst = np.maximum(worst, worst_motion(joint, target, horizon, kick))
        if self.disturbances.model_mismatch > 0.0:
            ratios = [joint.b / joint.total_mass for joint, _ in corners]
            shift = max(ratios) - min(ratios)
            worst[0] += shift * worst[1]
            worst[2] += shift * worst[3]
        bound = np.ceil(1.05 * worst / scales + 1.0)
        extras = []
        if self.observe_parameters:
            if self.target_range is not None:
                extras.append(max(abs(self.target_range[0]), abs(self.target_range[1])) / abs(self.target))
            extras += [1.0 + spread for spread in self.parameter_spread if spread > 0.0]
        return np.concatenate([bound, np.ceil(np.asarray(extras, dtype=np.float64) * 100.0) / 100.0])

    def _corners(self) -> list[tuple[ViscoElasticJoint, float]]:
        """The corners of the box of simulated joints (randomised, widened by ``model_mismatch``), with each target."""
        targets = [self.target] if self.target_range is None else list(self.target_range)
        mismatch = self.disturbances.model_mismatch
        if not any(self.parameter_spread[:3]) and mismatch == 0.0:  # d does not enter the bounds (damping only helps)
            return [(self.joint, t) for t in targets]
        ranges = [
            ((1.0 - spread) * (1.0 - mismatch), (1.0 + spread) * (1.0 + mismatch))
            if spread > 0.0 or mismatch > 0.0
            else (1.0,)
            for spread in self.parameter_spread[:3]
        ]
        corners = []
        for factors in itertools.product(*ranges):
            joint = replace(self.joint, m=self.joint.m * factors[0], b=self.joint.b * factors[1], k=self.joint.k * factors[2])
            corners += [(joint, t) for t in targets]
        return corners

    # ------------------------------------------------------------------ episodes
    def sample_episode(self, rng: np.random.Generator) -> tuple[float, ViscoElasticJoint]:
        """Draw an episode's target and joint (the nominal ones when nothing is randomised)."""
        target = self.target
        if self.target_range is not None:
            target = float(rng.uniform(*self.target_range))
        joint = self.joint
        spreads = self.parameter_spread
        if any(spreads):
            if spreads[0] == spreads[1] == spreads[2] == spreads[3]:  # the one-number form, drawn as ever
                factors = rng.uniform(1.0 - spreads[0], 1.0 + spreads[0], size=4)
            else:  # a spread of 0 gives the factor 1 + 0 * U = 1 exactly
                factors = rng.uniform(1.0 - np.asarray(spreads), 1.0 + np.asarray(spreads))
            joint = replace(
                joint, m=joint.m * factors[0], b=joint.b * factors[1], k=joint.k * factors[2], d=joint.d * factors[3]
            )
        return target, joint

    def episode_extras(self, target: float, joint: ViscoElasticJoint) -> FloatArray:
        """The observed randomised quantities of an episode (:attr:`extra_names`), normalised by their nominal values."""
        extras: list[float] = []
        if not self.observe_parameters:
            return np.asarray(extras, dtype=np.float64)
        if self.target_range is not None:
            extras.append(target / abs(self.target))
        nominal = self.joint
        ratios = (
            joint.m / nominal.m,
            joint.b / nominal.b,
            joint.k / nominal.k,
            joint.d / nominal.d if nominal.d > 0 else joint.d,
        )
        extras += [ratio for ratio, spread in zip(ratios, self.parameter_spread, strict=True) if spread > 0.0]
        return np.asarray(extras, dtype=np.float64)

    def sample_disturbance(self, joint: ViscoElasticJoint, rng: np.random.Generator) -> EpisodeDisturbance:
        """Draw an episode's impulse step, then its plant (``joint`` perturbed by ``model_mismatch``).

        Nothing is drawn for a disturbance that is off, so that the draws of the others (and of an
        undisturbed task) stay the same.
        """
        disturbances = self.disturbances
        step, velocity = -1, 0.0
        if disturbances.impulse is not None:
            low, high = disturbances.impulse_steps
            step = int(rng.integers(low, high + 1))
            velocity = disturbances.impulse[0]
        plant = joint
        spread = disturbances.model_mismatch
        if spread > 0.0:
            factors = rng.uniform(1.0 - spread, 1.0 + spread, size=4)
            plant = replace(
                joint, m=joint.m * factors[0], b=joint.b * factors[1], k=joint.k * factors[2], d=joint.d * factors[3]
            )
        return EpisodeDisturbance(plant_joint=plant, impulse_step=step, impulse_velocity=velocity)

    def episode_options(
        self, options: Mapping[str, Any] | None, rng: np.random.Generator
    ) -> tuple[float, ViscoElasticJoint, FloatArray]:
        """Resolve ``reset(options=...)`` into ``(target, joint, initial decoupled state)``.

        Recognised keys: ``target`` (m), ``parameters`` (a mapping of ``m, b, k, d, u_max``
        overriding the episode's joint), ``initial_state`` (physical ``(q, theta, q', theta')``) or
        ``initial_decoupled_state`` (``(r, phi, r', phi')``). Anything not given is drawn as in
        :meth:`sample_episode` (or nominal).
        """
        options = dict(options or {})
        unknown = set(options) - {"target", "parameters", "initial_state", "initial_decoupled_state"}
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}; "
                "expected target, parameters, initial_state, initial_decoupled_state"
            )
        target, joint = self.sample_episode(rng)
        if "target" in options:
            target = validation.nonzero("target", options["target"])
        if "parameters" in options:
            parameters = dict(options["parameters"])
            bad = set(parameters) - {"m", "b", "k", "d", "u_max"}
            if bad:
                raise ValueError(f"unknown parameter(s) {sorted(bad)} in reset options; expected m, b, k, d, u_max")
            joint = replace(joint, **parameters)
        if "initial_state" in options and "initial_decoupled_state" in options:
            raise ValueError("give initial_state or initial_decoupled_state, not both")
        state = np.zeros(4)
        if "initial_state" in options:
            state = joint.to_decoupled(validation.finite_vector("initial_state", options["initial_state"], 4))
        elif "initial_decoupled_state" in options:
            state = validation.finite_vector("initial_decoupled_state", options["initial_decoupled_state"], 4)
        if options:
            self._check_options_finite(options, target, joint, state)
        return target, joint, state

    def _check_options_finite(
        self, options: Mapping[str, Any], target: float, joint: ViscoElasticJoint, state: FloatArray
    ) -> None:
        """Refuse reset options whose episode's steps would not be finite, naming the option and its range."""
        if "parameters" in options:
            reason = episode_joint_violation(self, joint)
            if reason is not None:
                remedies = []
                for name in options["parameters"]:
                    value = float(getattr(joint, name))
                    interval = validation.positive_admissible(lambda x, name=name: joint_accepted(self, joint, name, x), value)
                    if interval is not None and not interval[0] <= value <= interval[1]:
                        text = validation.interval_text(interval, NUMERIC_ARGUMENTS[name])
                        remedies.append(f"options['parameters']['{name}'] = {value:.6g} must lie in {text}")
                advice = "; or ".join(remedies) if remedies else "change the parameters together"
                raise ValueError(
                    f"the exact step of the episode would not be finite: {reason}. {advice} (the others as given)"
                )
        with np.errstate(all="ignore"):
            errors = np.abs(np.asarray(self.errors(*(float(v) for v in state), target)))
            limit = start_error_limit(self, joint if "parameters" in options else None)
        if not np.all(errors <= limit):
            widths = limit * self.scales.as_array()
            given = ", ".join(
                f"{name}={options[name]!r}"
                for name in ("target", "initial_state", "initial_decoupled_state")
                if name in options
            )
            raise ValueError(
                f"reset options {given} start the episode at the errors (r - r_f, phi, r', phi') = "
                f"{tuple(float(v) for v in state - [target, 0, 0, 0])}, "
                f"which must lie within +-({widths[0]:.3g} m, {widths[1]:.3g} m, {widths[2]:.3g} m/s, {widths[3]:.3g} m/s) "
                f"({limit:.3g} natural scales) for every step of the episode to stay finite"
            )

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


def _make_task(
    case: str | None = None,
    *,
    m: float | None = None,
    b: float | None = None,
    k: float | None = None,
    d: float | None = None,
    u_max: float = 1.0,
    target: float | None = None,
    dt: float = DEFAULT_DT,
    time_limit: float | None = None,
    tolerance: float | Sequence[float] = DEFAULT_TOLERANCE,
    shaping: Shaping = "none",
    shaping_weight: float = 1.0,
    shaping_gamma: float = 1.0,
    target_range: tuple[float, float] | None = None,
    parameter_spread: float | Mapping[str, float] = 0.0,
    observe_parameters: bool = True,
    force_noise: float = 0.0,
    impulse: tuple[float, tuple[float, float]] | None = None,
    model_mismatch: float = 0.0,
) -> RestToRestTask:
    """Build and validate a :class:`RestToRestTask`; explicit parameters override the ``case`` preset.

    Without a case, the parameters default to case A. ``parameter_spread`` is one relative spread
    for all of ``m, b, k, d`` or a mapping of some of them to their own (the others stay nominal);
    ``observe_parameters``, ``force_noise``, ``impulse`` and ``model_mismatch`` are documented with
    :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv` (Arguments).
    """
    if case is None:
        preset = PRESETS["A"]
    elif isinstance(case, str) and case.upper() in PRESETS:
        preset = PRESETS[case.upper()]
    else:
        raise ValueError(f"case must be one of {sorted(PRESETS)} or None, got {case!r}")
    joint = ViscoElasticJoint(
        m=preset["m"] if m is None else m,
        b=preset["b"] if b is None else b,
        k=preset["k"] if k is None else k,
        d=preset["d"] if d is None else d,
        u_max=u_max,
    )
    r_f = validation.nonzero("target", preset["target"] if target is None else target)
    dt = validation.positive("dt", dt)
    if target_range is not None:
        if len(target_range) != 2:
            raise ValueError(f"target_range must be a pair (low, high), got {target_range!r}")
        low = validation.nonzero("target_range[0]", target_range[0])
        high = validation.nonzero("target_range[1]", target_range[1])
        if not low < high or low * high <= 0.0:
            raise ValueError(f"target_range must satisfy low < high on one side of 0 (0 is excluded), got {target_range!r}")
        target_range = (low, high)
    spreads = spread_vector(parameter_spread)
    if not isinstance(observe_parameters, bool | np.bool_):
        raise ValueError(f"observe_parameters must be True or False, got {observe_parameters!r}")
    given_limit = time_limit is not None
    if time_limit is None:
        farthest = max(abs(r_f), *(abs(t) for t in target_range)) if target_range else abs(r_f)
        slowest = joint
        if spreads[0] > 0.0 or spreads[1] > 0.0:
            slowest = replace(joint, m=joint.m * (1 + spreads[0]), b=joint.b * (1 + spreads[1]))
        time_limit = DEFAULT_TIME_LIMIT_FACTOR * slowest.rigid_body_time(farthest)
    time_limit = validation.positive("time_limit", time_limit)
    if dt > time_limit:
        which = (
            "time_limit" if given_limit else "the default time limit (five rigid-body times 2 sqrt((m + b) |target| / u_max))"
        )
        raise ValueError(f"dt must be <= {which} = {time_limit:g} s, got {dt!r}")
    if shaping not in ("none", "distance", "time"):
        raise ValueError(f"shaping must be 'none', 'distance' or 'time', got {shaping!r}")
    shaping_weight = validation.non_negative("shaping_weight", shaping_weight)
    shaping_gamma = validation.real_number("shaping_gamma", shaping_gamma)
    if not 0.0 < shaping_gamma <= 1.0:
        raise ValueError(f"shaping_gamma must lie in (0, 1], got {shaping_gamma!r}")
    tolerance = tolerance_vector(tolerance)
    check_deflection_box(joint, r_f, tolerance, time_limit)
    if not time_limit / dt <= validation.MAX_STEPS:
        raise _TooManySteps(
            f"time_limit / dt = {time_limit / dt:.3g} steps exceeds 2^53 (float64 counts steps exactly only up to it): "
            f"dt = {dt!r} must lie in [{time_limit / validation.MAX_STEPS:.3g}, {time_limit:.3g}] s, or time_limit = "
            f"{time_limit!r} in [{dt:.3g}, {dt * validation.MAX_STEPS:.3g}] s"
        )
    disturbances = make_disturbances(force_noise, impulse, model_mismatch, dt, steps_covering(time_limit, dt))
    return RestToRestTask(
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
        observe_parameters=bool(observe_parameters),
        disturbances=disturbances,
    )


def _task_or_reason(arguments: Mapping[str, Any]) -> tuple[RestToRestTask | None, str | None]:
    """The task of ``arguments`` and ``None``, or ``None`` and why its steps would not be finite (other errors raise)."""
    try:
        with np.errstate(all="ignore"):
            task = _make_task(**arguments)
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

    ``target`` is given by its magnitude (its sign kept); ``None`` where no value is accepted. Found by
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


def make_rest_to_rest_task(
    case: str | None = None,
    *,
    m: float | None = None,
    b: float | None = None,
    k: float | None = None,
    d: float | None = None,
    u_max: float = 1.0,
    target: float | None = None,
    dt: float = DEFAULT_DT,
    time_limit: float | None = None,
    tolerance: float | Sequence[float] = DEFAULT_TOLERANCE,
    shaping: Shaping = "none",
    shaping_weight: float = 1.0,
    shaping_gamma: float = 1.0,
    target_range: tuple[float, float] | None = None,
    parameter_spread: float | Mapping[str, float] = 0.0,
    observe_parameters: bool = True,
    force_noise: float = 0.0,
    impulse: tuple[float, tuple[float, float]] | None = None,
    model_mismatch: float = 0.0,
) -> RestToRestTask:
    """Build and validate a :class:`RestToRestTask`; explicit parameters override the ``case`` preset.

    Without a case, the parameters default to case A. ``parameter_spread`` is one relative spread
    for all of ``m, b, k, d`` or a mapping of some of them to their own (the others stay nominal);
    ``observe_parameters``, ``force_noise``, ``impulse`` and ``model_mismatch`` are documented with
    :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv` (Arguments). A task whose steps would not be
    finite (:func:`finite_task_violation`) is refused with the range of each argument that would fix it.
    """
    arguments = {
        "case": case, "m": m, "b": b, "k": k, "d": d, "u_max": u_max, "target": target, "dt": dt,
        "time_limit": time_limit, "tolerance": tolerance, "shaping": shaping, "shaping_weight": shaping_weight,
        "shaping_gamma": shaping_gamma, "target_range": target_range, "parameter_spread": parameter_spread,
        "observe_parameters": observe_parameters, "force_noise": force_noise, "impulse": impulse,
        "model_mismatch": model_mismatch,
    }  # fmt: skip
    task, reason = _task_or_reason(arguments)
    if reason is not None:
        raise _refusal(arguments, reason)
    assert task is not None
    return task
