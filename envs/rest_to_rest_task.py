r"""The rest-to-rest task of seed 000 as data: scales, goal set, observation and reward.

Everything here is shared by :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, its vector
version and the solvers of :mod:`optimal` (the discrete-time optimum reaches the goal set defined by
:meth:`RestToRestTask.goal_box`), so that an agent and its yardstick are scored on the same task.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.goal_box import Discretisation, GoalBox, in_box
from envs.models.numerics import maximum, sqrt, steps_covering
from envs.models.visco_elastic import ViscoElasticJoint
from envs.models.visco_elastic_limits import finite_step_violation

FloatArray = npt.NDArray[np.float64]

PRESETS: dict[str, dict[str, float]] = {
    # Sect. V of seed 000: m = b = 0.5 kg, d = 1 N s/m, r_f = 10 m.
    "A": {"m": 0.5, "b": 0.5, "k": 0.5, "d": 1.0, "target": 10.0},  # real distinct eigenvalues
    "B": {"m": 0.5, "b": 0.5, "k": 1.0, "d": 1.0, "target": 10.0},  # coincident eigenvalues
    "C": {"m": 0.5, "b": 0.5, "k": 2.0, "d": 1.0, "target": 10.0},  # complex eigenvalues
}
"""The three cases of Sect. V of seed 000 (``case="A"``, ``"B"``, ``"C"``)."""

DEFAULT_DT = 0.05
"""Default control period in s: 1/185 of the optimal time of case A and 1/44 of the natural period
of case C, short enough for the bang-bang optimum to be approached closely (the discrete-time
optimum of the environment is within a few per cent of the continuous one) and long enough to keep
episodes at a few hundred steps for learning."""

DEFAULT_TOLERANCE = 0.01
"""Default half-width of the goal box, as a fraction of each natural scale (see :class:`Scales`)."""

DEFAULT_TIME_LIMIT_FACTOR = 5.0
"""Default time limit in units of the rigid-body minimum time :math:`2\\sqrt{M|r_f|/u_{max}}`
(31.6 s for the presets, 3.4 times the optimum of case A): room for a poor policy to still arrive."""

Shaping = Literal["none", "distance", "time"]

RANDOMISED_PARAMETERS = ("m", "b", "k", "d")
"""The joint parameters ``parameter_spread`` may randomise, in the order of their factors and observation entries."""

NO_SPREAD = (0.0, 0.0, 0.0, 0.0)


def spread_vector(parameter_spread: float | Mapping[str, float]) -> tuple[float, float, float, float]:
    """Relative spreads of ``(m, b, k, d)`` from one number (all four) or a mapping, each in ``[0, 1)``."""
    if isinstance(parameter_spread, Mapping):
        unknown = [name for name in parameter_spread if name not in RANDOMISED_PARAMETERS]
        if unknown:
            raise ValueError(
                f"unknown name(s) {', '.join(sorted(map(repr, unknown)))} in parameter_spread; "
                f"expected any of {', '.join(RANDOMISED_PARAMETERS)} (relative spreads in [0, 1))"
            )
        named = {name: parameter_spread.get(name, 0.0) for name in RANDOMISED_PARAMETERS}
        spreads = [validation.non_negative(f"parameter_spread['{name}']", value) for name, value in named.items()]
        names = [f"parameter_spread['{name}']" for name in RANDOMISED_PARAMETERS]
    else:
        spreads = [validation.non_negative("parameter_spread", parameter_spread)] * 4
        names = ["parameter_spread"] * 4
    for name, spread in zip(names, spreads, strict=True):
        if spread >= 1.0:
            raise ValueError(f"{name} must lie in [0, 1) (a relative spread), got {spread!r}")
    return (spreads[0], spreads[1], spreads[2], spreads[3])


@dataclass(frozen=True)
class Disturbances:
    r"""The disturbances of the rest-to-rest task (all off by default); see :func:`make_rest_to_rest_task`.

    Each episode draws its own from the environment's ``np_random``, after its target and joint:
    first the impulse's step, then the mismatch factors; the force noise is drawn at every step.
    """

    force_noise: float = 0.0
    """Standard deviation of the additive Gaussian force noise, as a fraction of ``u_max`` (0: off)."""
    impulse: tuple[float, tuple[float, float]] | None = None
    r"""``(velocity, (t_low, t_high))``: a kick of ``velocity`` m/s to the motor speed :math:`\dot\theta` at a
    time drawn uniformly from the step times :math:`j\,dt` in ``[t_low, t_high]`` s (``None``: off)."""
    model_mismatch: float = 0.0
    """Relative perturbation ``s`` of the plant's ``m, b, k, d``, each by a factor drawn in ``[1 - s, 1 + s]``."""
    impulse_steps: tuple[int, int] = (0, 0)
    """The first and last step index ``j`` the impulse may fire at (derived from ``impulse`` and ``dt``)."""

    @property
    def active(self) -> bool:
        """Whether any disturbance is on."""
        return self.force_noise > 0.0 or self.impulse is not None or self.model_mismatch > 0.0


@dataclass(frozen=True)
class EpisodeDisturbance:
    """What one episode's disturbances drew: the plant and the impulse (drawn by :meth:`RestToRestTask.sample_disturbance`)."""

    plant_joint: ViscoElasticJoint
    """The joint that is simulated (the episode's joint unless ``model_mismatch`` perturbs it)."""
    impulse_step: int
    """Step index ``j`` whose start (time ``j dt``) receives the kick; ``-1`` without impulse."""
    impulse_velocity: float
    """The kick to the motor speed in m/s (0 without impulse)."""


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


def tolerance_vector(tolerance: float | Sequence[float]) -> FloatArray:
    """Four goal-box tolerances (fractions of the scales) from one number or four, validated."""
    values = np.atleast_1d(np.asarray(tolerance, dtype=np.float64)) if not isinstance(tolerance, str) else None
    if values is None or values.shape not in ((1,), (4,)) or not np.all(np.isfinite(values)):
        raise ValueError(f"tolerance must be a number or 4 numbers in (0, 1), got {tolerance!r}")
    values = np.broadcast_to(values, (4,)).copy()
    if np.any(values <= 0.0) or np.any(values >= 1.0):
        raise ValueError(
            f"tolerance must lie in the open interval (0, 1) (fractions of the natural scales), got {tolerance!r}"
        )
    return values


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
                    interval = validation.positive_admissible(
                        lambda x, name=name: _joint_accepted(self, joint, name, x), value
                    )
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


def make_disturbances(
    force_noise: float, impulse: tuple[float, tuple[float, float]] | None, model_mismatch: float, dt: float, max_steps: int
) -> Disturbances:
    """Validate the disturbance arguments (ranges in the messages) and find the impulse's admissible steps.

    The impulse fires at the start of step ``j`` (time ``j dt``), ``j`` drawn uniformly from the
    integers with ``t_low <= j dt <= t_high`` and ``j < max_steps`` (a step that exists); the window
    must contain at least one.
    """
    noise = validation.non_negative("force_noise", force_noise)
    mismatch = validation.non_negative("model_mismatch", model_mismatch)
    if mismatch >= 1.0:
        raise ValueError(f"model_mismatch must lie in [0, 1) (a relative perturbation), got {mismatch!r}")
    if impulse is None:
        return Disturbances(force_noise=noise, model_mismatch=mismatch)
    if isinstance(impulse, str | bytes) or not isinstance(impulse, Sequence) or len(impulse) != 2:
        raise ValueError(f"impulse must be None or (velocity in m/s, (t_low, t_high) in s), got {impulse!r}")
    velocity = validation.nonzero("impulse velocity (impulse[0], m/s)", impulse[0])
    window = impulse[1]
    if isinstance(window, str | bytes) or not isinstance(window, Sequence) or len(window) != 2:
        raise ValueError(f"impulse[1] must be a time window (t_low, t_high) in s, got {window!r}")
    low = validation.non_negative("impulse window start (impulse[1][0], s)", window[0])
    high = validation.non_negative("impulse window end (impulse[1][1], s)", window[1])
    horizon = (max_steps - 1) * dt
    if not low <= high:
        raise ValueError(f"impulse window (t_low, t_high) must have 0 <= t_low <= t_high, got {window!r}")
    first = max(0, math.ceil(low / dt - 1e-9))
    last = min(max_steps - 1, math.floor(high / dt + 1e-9))
    if first > last:
        raise ValueError(
            f"impulse window {window!r} contains no step time j * dt (dt = {dt:g} s) in [0, {horizon:.6g}] s, "
            "the last step's start before the time limit: widen it or move it into the episode"
        )
    return Disturbances(
        force_noise=noise, impulse=(velocity, (low, high)), model_mismatch=mismatch, impulse_steps=(first, last)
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


def _box_joints(task: RestToRestTask) -> list[ViscoElasticJoint]:
    """The corners of the box of joints the task can simulate: randomised ``m, b, k, d``, widened by ``model_mismatch``.

    Each check of :func:`envs.models.visco_elastic_limits.finite_step_violation` is monotone in each parameter, so
    the corners bound the whole box.
    """
    mismatch = task.disturbances.model_mismatch
    ranges = [
        ((1.0 - spread) * (1.0 - mismatch), (1.0 + spread) * (1.0 + mismatch)) if spread > 0.0 or mismatch > 0.0 else (1.0,)
        for spread in task.parameter_spread
    ]
    joint = task.joint
    return [
        replace(joint, m=joint.m * f[0], b=joint.b * f[1], k=joint.k * f[2], d=joint.d * f[3])
        for f in itertools.product(*ranges)
    ]


def reachable_error_bound(task: RestToRestTask, joint: ViscoElasticJoint | None = None) -> float:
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


def _mismatched(task: RestToRestTask, joint: ViscoElasticJoint) -> list[ViscoElasticJoint]:
    """The corners of the plants ``model_mismatch`` makes of ``joint`` (``joint`` alone without mismatch)."""
    spread = task.disturbances.model_mismatch
    if spread == 0.0:
        return [joint]
    factors = ((1.0 - spread, 1.0 + spread),) * 4
    return [
        replace(joint, m=joint.m * f[0], b=joint.b * f[1], k=joint.k * f[2], d=joint.d * f[3])
        for f in itertools.product(*factors)
    ]


def start_error_limit(task: RestToRestTask, joint: ViscoElasticJoint | None = None) -> float:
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


def episode_joint_violation(task: RestToRestTask, joint: ViscoElasticJoint) -> str | None:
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


def finite_task_violation(task: RestToRestTask) -> str | None:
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


def _joint_accepted(task: RestToRestTask, joint: ViscoElasticJoint, name: str, value: float) -> bool:
    try:
        with np.errstate(all="ignore"):
            return episode_joint_violation(task, replace(joint, **{name: value})) is None
    except (ValueError, OverflowError, ZeroDivisionError):
        return False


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
