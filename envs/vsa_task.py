r"""The energy-pumping task of seed 001 (Sect. 4.4) as data: springs, horizon, scales, objective."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from envs import vsa_episodes as episodes
from envs.models import validation
from envs.models.numerics import whole_steps
from envs.models.vsa import (
    SPRING_PRESETS,
    VariableStiffnessJoint,
    preset_joint,
)
from envs.task_config import config_arguments
from envs.vsa_config import DEFAULT_DT, DEFAULT_FINAL_TIME, Objective, Reward, RewardMeasure, VSAConfig, number_in, range_in
from envs.vsa_limits import NUMERIC_ARGUMENTS, check_start, finite_task_violation, plant_corners, start_violation

__all__ = [  # the task and its builder, and the names of its parts that were defined here before the split
    "DEFAULT_DT",
    "DEFAULT_FINAL_TIME",
    "INERTIA_OBSERVATION_HIGH",
    "NUMERIC_ARGUMENTS",
    "OBSERVATION_BOUND",
    "RANDOMISED_OBSERVATION_BOUND",
    "Objective",
    "Reward",
    "RewardMeasure",
    "VSAConfig",
    "VSATask",
    "argument_ranges",
    "build_vsa_task",
    "check_start",
    "finite_task_violation",
    "make_vsa_task",
    "plant_corners",
    "start_violation",
]

FloatArray = npt.NDArray[np.float64]

OBSERVATION_BOUND = 100.0
"""Deflection and rate observations are clipped to +-100 scales (documented; the optimum at
``T = 4 s`` stays below 20)."""

RANDOMISED_OBSERVATION_BOUND = 1000.0
"""The clipping bound of a randomised task: the optimum of the cubic family's most energetic episode
(inertia 0.8 kg m^2, phi'(0) = 1.5 rad/s, T = 4 s) reaches 13 deflection scales and 190 rate scales
(360 for the throwing objective)."""

INERTIA_OBSERVATION_HIGH = 2.0
r"""Upper bound of the observed inertia ratio :math:`M/M_{nom} \in [1 - s, 1 + s]`, ``s < 1``."""


@dataclass(frozen=True, eq=False)
class VSATask:
    """Every setting of the energy-pumping task; built by :func:`make_vsa_task`.

    Tasks compare and hash by value (the initial state by its two numbers), so an episode's task can
    key a cache of optima, as joints do.
    """

    joint: VariableStiffnessJoint
    """Inertia and the soft and stiff profiles."""
    spring: str
    """``'linear'``, ``'cubic'`` or ``'custom'``."""
    final_time: float
    """Horizon :math:`T` in s, a whole number of steps."""
    dt: float
    """Control period in s."""
    initial_state: FloatArray
    """``(phi(0), phi_dot(0))`` in rad and rad/s (not both zero)."""
    objective: Objective = "deflection"
    """``'deflection'``: maximise :math:`|\\phi(T)|` (the stored energy, seed 001 Sect. 4.4);
    ``'link_velocity'``: maximise :math:`|\\dot q(T)| = |\\dot\\phi(T)|` (the throwing task)."""
    reward: Reward = "dense"
    """``'dense'``: the change of the normalised objective each step (the return telescopes to the
    terminal objective minus its initial value); ``'terminal'``: the objective at the last step only."""
    reward_gamma: float = 1.0
    r"""Discount of the dense reward, :math:`r = \gamma f(s') - f(s)`: with the agent's own discount the
    discounted return is :math:`\gamma^{N} f(s_N) - f(s_0)`, so maximising it maximises the
    objective at the (fixed) final time whatever :math:`\gamma`."""
    reward_measure: RewardMeasure = "objective"
    r"""What the reward measures: ``'objective'``, the normalised objective :math:`f` itself;
    ``'energy'``, the energy that goes with it over the initial energy :math:`E_0` -- the stiff
    potential :math:`V_2(\phi)/E_0` for the deflection, :math:`M\dot\phi^2/(2E_0)` for the link
    velocity. Both increase strictly with :math:`f`, so (at ``reward_gamma = 1``) they rank final
    states, and hence policies, alike; the energy weighs the late pumps more (a pump multiplies the
    energy by a roughly constant factor, the deflection of a cubic spring only by its fourth root);
    ``'total_energy'``, before the final time, the objective that the state's total energy gives at its
    turning point (deflection) or at zero deflection (link velocity), averaged over the soft and the stiff
    profile, and at the final time the objective itself. That value equals the objective at a turning
    point (or at zero deflection), so the return still telescopes to the final objective, while a
    pump pays within its own step (a stiff stroke inwards raises the soft-profile energy, a soft
    stroke outwards the stiff-profile one) instead of at the next turning point."""
    final_time_range: tuple[float, float] | None = None
    r"""If set, each episode draws its final time :math:`T = N\,dt`, ``N`` uniform over the whole
    numbers of steps with ``low <= N dt <= high`` (s)."""
    inertia_spread: float = 0.0
    """If positive, each episode draws its inertia uniformly in ``(1 +- spread)`` times :attr:`joint`'s."""
    initial_rate_range: tuple[float, float] | None = None
    r"""If set, each episode draws :math:`\dot\phi(0)` uniformly from this range (rad/s); :math:`\phi(0)`
    stays ``initial_state[0]`` unless :attr:`initial_angle_range` is set."""
    initial_angle_range: tuple[float, float] | None = None
    r"""If set, each episode draws :math:`\phi(0)` uniformly from this range (rad), after every other draw."""
    observe_parameters: bool = True
    """Whether the observation carries the randomised final time and inertia (fully observed); ``False``
    hides them (partially observed). No effect when neither is randomised."""
    torque_noise: float = 0.0
    """Standard deviation in N m of a Gaussian torque on the link, drawn for each step and held over it."""
    model_mismatch: float = 0.0
    """If positive, the plant's inertia and both spring constants are each multiplied, per episode, by a
    factor uniform in ``[1 - s, 1 + s]``, while the observation, the episode's task and the info keep
    the nominal ones."""
    steps: int = field(init=False)
    """Number of steps of an episode, ``T / dt`` (of the nominal :attr:`final_time`; an episode of a
    randomised horizon has its own, see :meth:`sample_episode`)."""
    observation_bound: float = field(init=False)
    """Clipping bound of the deflection and rate observations, in scales: :data:`OBSERVATION_BOUND`, or
    :data:`RANDOMISED_OBSERVATION_BOUND` for a randomised task."""
    step_range: tuple[int, int] = field(init=False)
    """Least and greatest number of steps of an episode (both :attr:`steps` without ``final_time_range``)."""
    deflection_scale: float = field(init=False)
    """Amplitude of the soft spring at the initial energy, in rad."""
    initial_energy: float = field(init=False)
    """:math:`E_0`, the total energy at the start under the soft profile, in J."""
    rate_scale: float = field(init=False)
    """Peak rate at the initial energy, :math:`\\sqrt{2E_0/M}` in rad/s."""

    def __post_init__(self) -> None:
        """Derive the number of steps and the scales."""
        object.__setattr__(self, "steps", whole_steps(self.final_time, self.dt))
        object.__setattr__(self, "observation_bound", RANDOMISED_OBSERVATION_BOUND if self.family else OBSERVATION_BOUND)
        if self.final_time_range is None:
            object.__setattr__(self, "step_range", (self.steps, self.steps))
        else:
            low, high = self.final_time_range
            object.__setattr__(self, "step_range", (math.ceil(low / self.dt - 1e-9), math.floor(high / self.dt + 1e-9)))
        energy = float(self.joint.energy(self.initial_state, -1.0))
        object.__setattr__(self, "deflection_scale", float(self.joint.soft.amplitude(energy)))
        object.__setattr__(self, "rate_scale", self.joint.peak_rate(energy))
        object.__setattr__(self, "initial_energy", energy)

    def _key(self) -> tuple[Any, ...]:
        return tuple(
            tuple(float(v) for v in self.initial_state) if item.name == "initial_state" else getattr(self, item.name)
            for item in fields(self)
            if item.init
        )

    def __eq__(self, other: object) -> bool:
        """Equal settings (the initial state compared by value)."""
        if not isinstance(other, VSATask):
            return NotImplemented
        return self is other or self._key() == other._key()

    def __hash__(self) -> int:
        """A hash of the settings, consistent with ``==``."""
        return hash(self._key())

    def objective_value(self, deflection: Any, rate: Any) -> Any:
        r"""The normalised objective: :math:`|\phi|/\phi_s` or :math:`|\dot\phi|/\dot\phi_s` (floats or arrays)."""
        if self.objective == "deflection":
            return abs(deflection) / self.deflection_scale
        return abs(rate) / self.rate_scale

    def reward_value(self, deflection: Any, rate: Any, final: Any = False) -> Any:
        """What the dense reward is the change of, and the terminal reward (see ``reward_measure``).

        ``final`` (a bool, or bools beside arrays of states) marks states at the final time, which
        ``'total_energy'`` values by the objective itself.
        """
        if self.reward_measure == "objective":
            return self.objective_value(deflection, rate)
        if self.reward_measure == "total_energy":
            if isinstance(final, bool | np.bool_):  # one state: only the value it needs
                return self.objective_value(deflection, rate) if final else self.energy_reach(deflection, rate)
            return np.where(final, self.objective_value(deflection, rate), self.energy_reach(deflection, rate))
        if self.objective == "deflection":
            return self.joint.stiff.potential(abs(deflection)) / self.initial_energy
        return 0.5 * self.joint.inertia * rate * rate / self.initial_energy

    def energy_reach(self, deflection: Any, rate: Any) -> Any:
        r"""The normalised objective the state's total energy gives, averaged over the two profiles.

        With :math:`E_i = M\dot\phi^2/2 + V_i(\phi)`: :math:`V_i^{-1}(E_i)/\phi_s` for the deflection,
        :math:`\sqrt{2E_i/M}/\dot\phi_s` for the link velocity; equal to :meth:`objective_value` at a
        turning point (:math:`\dot\phi = 0`), respectively at :math:`\phi = 0`.
        """
        joint = self.joint
        kinetic = 0.5 * joint.inertia * np.square(rate)
        reach = 0.0
        for profile in (joint.soft, joint.stiff):
            # eq. (15) on one profile (VariableStiffnessJoint.energy at u = -1 or +1 evaluates both profiles)
            energy = kinetic + profile.potential(deflection)
            if self.objective == "deflection":
                reach = reach + profile.amplitude(energy) / self.deflection_scale
            else:
                reach = reach + joint.peak_rate(energy) / self.rate_scale
        return 0.5 * reach

    # ------------------------------------------------------------------ randomised episodes, disturbances
    @property
    def randomized(self) -> bool:
        """Whether episodes draw their own final time, inertia, initial rate or initial angle."""
        return (
            self.final_time_range is not None
            or self.inertia_spread > 0.0
            or self.initial_rate_range is not None
            or self.initial_angle_range is not None
        )

    @property
    def family(self) -> bool:
        """Whether the task randomises more than a start region: its horizon, inertia, or its rate alone.

        A start region (both :attr:`initial_rate_range` and :attr:`initial_angle_range`, as the fixed presets
        draw it) keeps the fixed task's :data:`OBSERVATION_BOUND`, so that a preset's observation space is the
        same with and without it; an initial-rate range alone keeps the randomised bound it always had.
        """
        rate_alone = self.initial_rate_range is not None and self.initial_angle_range is None
        return self.final_time_range is not None or self.inertia_spread > 0.0 or rate_alone

    @property
    def disturbed(self) -> bool:
        """Whether a disturbance (torque noise, model mismatch) is on."""
        return self.torque_noise > 0.0 or self.model_mismatch > 0.0

    @property
    def draws(self) -> bool:
        """Whether a reset draws anything from the random generator."""
        return self.randomized or self.disturbed

    @property
    def extra_names(self) -> tuple[str, ...]:
        """Names of the randomised quantities appended to the observation (none if hidden)."""
        if not self.observe_parameters:
            return ()
        return (("final_time",) if self.final_time_range is not None else ()) + (
            ("inertia",) if self.inertia_spread > 0.0 else ()
        )

    @property
    def observation_size(self) -> int:
        """Length of the observation vector."""
        return 3 + len(self.extra_names)

    def sample_episode(
        self, rng: np.random.Generator, initial_state: npt.ArrayLike | None = None
    ) -> tuple[VSATask, VariableStiffnessJoint, FloatArray]:
        """Draw an episode: ``(episode task, plant joint, noise torques)`` (:func:`envs.vsa_episodes.sample_episode`)."""
        return episodes.sample_episode(self, rng, initial_state)

    def episode_extras(self, episode: VSATask) -> tuple[float, ...]:
        """The observed randomised quantities of ``episode`` (:func:`envs.vsa_episodes.episode_extras`)."""
        return episodes.episode_extras(self, episode)

    def observe(
        self, deflection: Any, rate: Any, steps: Any, episode_steps: Any = None, extras: Any = ()
    ) -> npt.NDArray[np.float32]:
        """Observation ``(phi/phi_s, phi_dot/rate_s, time remaining / T, *extras)``, clipped to the bounds.

        ``episode_steps`` is the episode's number of steps (the nominal :attr:`steps` by default) and
        ``extras`` :meth:`episode_extras`. The scales are the nominal task's, whatever the episode.
        """
        total = self.steps if episode_steps is None else episode_steps
        if isinstance(deflection, float):  # the single environment: plain float arithmetic
            bound = self.observation_bound
            phi = deflection / self.deflection_scale
            rate = rate / self.rate_scale
            return np.array(
                [
                    -bound if phi < -bound else bound if phi > bound else phi,
                    -bound if rate < -bound else bound if rate > bound else rate,
                    1.0 - steps / total,
                    *extras,
                ],
                dtype=np.float32,
            )
        columns = [
            np.asarray(deflection) / self.deflection_scale,
            np.asarray(rate) / self.rate_scale,
            1.0 - np.asarray(steps) / np.asarray(total),
        ]
        columns += [np.asarray(value, dtype=np.float64) for value in (extras if len(extras) else [])]
        observation = np.stack(np.broadcast_arrays(*columns), axis=-1)
        return np.clip(observation, self.observation_low, self.observation_high).astype(np.float32)

    @property
    def observation_low(self) -> FloatArray:
        """Lower bounds of the observation."""
        bound = self.observation_bound
        return np.array([-bound, -bound, 0.0] + [0.0] * len(self.extra_names))

    @property
    def observation_high(self) -> FloatArray:
        """Upper bounds of the observation (``T/T_max <= 1``, ``M/M_nom < 2``)."""
        extras = [1.0 if name == "final_time" else INERTIA_OBSERVATION_HIGH for name in self.extra_names]
        bound = self.observation_bound
        return np.array([bound, bound, 1.0, *extras])


def _joint(config: VSAConfig) -> tuple[str, VariableStiffnessJoint]:
    """The spring kind (a preset's name or ``'custom'``) and the joint of ``config``."""
    soft, stiff = config.soft, config.stiff
    if soft is not None or stiff is not None:
        if soft is None or stiff is None:
            raise ValueError("give both soft and stiff profiles, or neither (and a spring preset)")
        if config.k_soft is not None or config.k_stiff is not None:
            raise ValueError("k_soft/k_stiff set the constants of a preset; they cannot be combined with soft/stiff profiles")
        return "custom", VariableStiffnessJoint(inertia=config.inertia, soft=soft, stiff=stiff, rtol=config.integrator_rtol)
    spring = config.spring
    if spring in SPRING_PRESETS:
        return spring, preset_joint(spring, config.k_soft, config.k_stiff, config.inertia, rtol=config.integrator_rtol)
    raise ValueError(f"spring must be one of {sorted(SPRING_PRESETS)} (or give soft and stiff profiles), got {spring!r}")


def _horizon(config: VSAConfig) -> tuple[float, float]:
    """``(final_time, dt)`` checked: positive, a whole number of steps, at most 2^53 of them."""
    final_time = validation.positive("final_time", config.final_time)
    dt = validation.positive("dt", config.dt)
    if not final_time / dt <= validation.MAX_STEPS:
        raise ValueError(
            f"final_time / dt = {final_time / dt:.3g} steps exceeds 2^53 (float64 counts steps exactly only up to it): "
            f"dt = {dt!r} must lie in [{final_time / validation.MAX_STEPS:.3g}, {final_time:.3g}] s, or final_time = "
            f"{final_time!r} in (0, {dt * validation.MAX_STEPS:.3g}] s"
        )
    whole_steps(final_time, dt)
    return final_time, dt


def _start(config: VSAConfig) -> FloatArray:
    """``(initial_deflection, initial_rate)`` checked: real numbers, not both 0."""
    initial = np.array(
        [
            validation.real_number("initial_deflection", config.initial_deflection),
            validation.real_number("initial_rate", config.initial_rate),
        ]
    )
    if np.all(initial == 0.0):
        raise ValueError(
            "initial_deflection and initial_rate must not both be 0: at rest at zero deflection the spring "
            "exerts no torque whatever its stiffness, so no energy can be pumped"
        )
    return initial


def _rewards(config: VSAConfig) -> float:
    """Check ``objective``, ``reward`` and ``reward_measure``; ``reward_gamma`` as a float in (0, 1]."""
    if config.objective not in ("deflection", "link_velocity"):
        raise ValueError(f"objective must be 'deflection' or 'link_velocity', got {config.objective!r}")
    if config.reward not in ("dense", "terminal"):
        raise ValueError(f"reward must be 'dense' or 'terminal', got {config.reward!r}")
    reward_gamma = validation.real_number("reward_gamma", config.reward_gamma)
    if not 0.0 < reward_gamma <= 1.0:
        raise ValueError(f"reward_gamma must lie in (0, 1], got {reward_gamma!r}")
    if config.reward_measure not in ("objective", "energy", "total_energy"):
        raise ValueError(f"reward_measure must be 'objective', 'energy' or 'total_energy', got {config.reward_measure!r}")
    return reward_gamma


def _final_time_range(config: VSAConfig, dt: float) -> tuple[float, float] | None:
    """``final_time_range`` checked: ``None``, or a range of times holding a whole number of steps ``dt``."""
    time_range = "None or a pair (low, high) of times in s with 0 < low <= high"
    final_time_range = range_in("final_time_range", config.final_time_range, time_range, lambda low, high: 0.0 < low <= high)
    if final_time_range is not None and not final_time_range[1] / dt <= validation.MAX_STEPS:
        raise ValueError(f"final_time_range must end within 2^53 steps dt = {dt:g} s, got {final_time_range!r}")
    if final_time_range is not None:
        low_steps, high_steps = math.ceil(final_time_range[0] / dt - 1e-9), math.floor(final_time_range[1] / dt + 1e-9)
        if low_steps > high_steps:
            raise ValueError(
                f"final_time_range must be {time_range} containing a whole number of steps dt = {dt:g} s "
                f"(low <= N dt <= high), got {final_time_range!r}"
            )
    return final_time_range


def _initial_rate_range(config: VSAConfig, initial: FloatArray) -> tuple[float, float] | None:
    """``initial_rate_range`` checked: ``None`` or ``low < high``, excluding 0 when the deflection starts at 0."""
    rate_range = "None or a pair (low, high) of rates in rad/s with low < high"
    if initial[0] == 0.0:
        rate_range += ", on one side of 0 when initial_deflection is 0 (at rest at zero deflection nothing can be pumped)"
    return range_in(
        "initial_rate_range",
        config.initial_rate_range,
        rate_range,
        lambda low, high: low < high and (initial[0] != 0.0 or not low <= 0.0 <= high),
    )


def _initial_angle_range(
    config: VSAConfig, initial: FloatArray, rate_range: tuple[float, float] | None
) -> tuple[float, float] | None:
    """``initial_angle_range`` checked: ``None`` or ``low < high``, excluding 0 when the rate can start at 0."""
    rates = (float(initial[1]), float(initial[1])) if rate_range is None else rate_range
    rate_can_vanish = rates[0] <= 0.0 <= rates[1]
    angle_range = "None or a pair (low, high) of angles in rad with low < high"
    if rate_can_vanish:
        angle_range += ", on one side of 0 when the initial rate can be 0 (at rest at zero deflection nothing can be pumped)"
    return range_in(
        "initial_angle_range",
        config.initial_angle_range,
        angle_range,
        lambda low, high: low < high and (not rate_can_vanish or not low <= 0.0 <= high),
    )


def _model_mismatch(config: VSAConfig, joint: VariableStiffnessJoint) -> float:
    """``model_mismatch`` checked: below the spread that keeps the perturbed soft constant under the stiff one."""
    if joint.exact_kind is not None:
        ratio = joint.stiff.coefficient / joint.soft.coefficient  # type: ignore[attr-defined]
        # The plant must keep a soft profile softer than the stiff one: (1 + s) c_1 < (1 - s) c_2.
        limit = min(1.0, (ratio - 1.0) / (ratio + 1.0))
        admissible = f"[0, {limit:.6g}) for these springs (the perturbed soft constant must stay below the stiff one)"
    else:
        admissible = "{0} for custom profiles (it perturbs the spring constants of a linear or cubic preset)"
        limit = 0.0
    return number_in("model_mismatch", config.model_mismatch, admissible, lambda x: x == 0.0 or 0.0 <= x < limit)


def _make_task(config: VSAConfig) -> VSATask:
    r"""Build and validate the :class:`VSATask` of ``config``, each argument in turn (the first bad one named).

    ``spring`` selects a preset (``'linear'``: :math:`k\phi`, ``'cubic'``: :math:`c\phi^3`);
    ``k_soft``/``k_stiff`` override its constants. ``soft`` and ``stiff`` give any other pair and make the
    spring ``'custom'``.
    """
    kind, joint = _joint(config)
    final_time, dt = _horizon(config)
    initial = _start(config)
    reward_gamma = _rewards(config)
    final_time_range = _final_time_range(config, dt)
    inertia_spread = number_in("inertia_spread", config.inertia_spread, "[0, 1)", lambda x: 0.0 <= x < 1.0)
    initial_rate_range = _initial_rate_range(config, initial)
    initial_angle_range = _initial_angle_range(config, initial, initial_rate_range)
    if not isinstance(config.observe_parameters, bool | np.bool_):
        raise ValueError(f"observe_parameters must be True or False, got {config.observe_parameters!r}")
    torque_noise = number_in("torque_noise", config.torque_noise, "[0, inf) N m", lambda x: x >= 0.0)
    return VSATask(
        joint=joint,
        spring=kind,
        final_time=final_time,
        dt=dt,
        initial_state=initial,
        objective=config.objective,
        reward=config.reward,
        reward_gamma=reward_gamma,
        reward_measure=config.reward_measure,
        final_time_range=final_time_range,
        inertia_spread=inertia_spread,
        initial_rate_range=initial_rate_range,
        initial_angle_range=initial_angle_range,
        observe_parameters=bool(config.observe_parameters),
        torque_noise=torque_noise,
        model_mismatch=_model_mismatch(config, joint),
    )


def _task_or_reason(arguments: Mapping[str, Any]) -> tuple[VSATask | None, str | None]:
    config = VSAConfig(**arguments)
    try:
        with np.errstate(all="ignore"):
            task = _make_task(config)
            return task, finite_task_violation(task)
    except (OverflowError, ZeroDivisionError) as error:
        return None, f"the task's derived quantities overflow or vanish ({error})"


def _accepted(arguments: Mapping[str, Any]) -> bool:
    try:
        return _task_or_reason(arguments)[1] is None
    except (ValueError, TypeError):
        return False


def argument_ranges(
    arguments: Mapping[str, Any], names: tuple[str, ...] = tuple(NUMERIC_ARGUMENTS)
) -> dict[str, tuple[float, float] | None]:
    """For each numeric argument of ``names``, the magnitudes :func:`make_vsa_task` accepts (sign kept), the others given.

    ``arguments`` are keyword arguments of :class:`VSAConfig`; those not given take its defaults.
    """
    arguments = {**config_arguments(VSAConfig()), **arguments}
    ranges: dict[str, tuple[float, float] | None] = {}
    for name in names:
        value = arguments.get(name)
        number = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else 1.0
        sign = -1.0 if number < 0 else 1.0
        ranges[name] = validation.positive_admissible(
            lambda x, name=name, sign=sign: _accepted({**arguments, name: sign * x}), abs(number) or 1.0
        )
    return ranges


def build_vsa_task(config: VSAConfig) -> VSATask:
    """Build and validate the :class:`VSATask` of ``config``.

    A task whose first step would not be finite (:func:`envs.vsa_limits.finite_task_violation`) is refused with the
    range of each numeric argument that would fix it; any other bad value raises ``ValueError`` naming it.
    """
    arguments = config_arguments(config)
    task, reason = _task_or_reason(arguments)
    if reason is None:
        assert task is not None
        return task
    given = {name: arguments[name] for name in NUMERIC_ARGUMENTS if arguments[name] is not None}
    remedies = []
    for name, interval in argument_ranges(arguments, tuple(given)).items():
        value = float(given[name])
        if interval is not None and not interval[0] <= abs(value) <= interval[1]:
            what = f"|{name}|" if name in ("initial_deflection", "initial_rate") else name
            remedies.append(f"{what} = {value:.6g} must lie in {validation.interval_text(interval, NUMERIC_ARGUMENTS[name])}")
    advice = "; or ".join(remedies) if remedies else "no single one of " + ", ".join(given) + " can be changed to fix it"
    raise ValueError(f"the steps would not be finite in double precision: {reason}. {advice} (the other arguments as given)")


def make_vsa_task(spring: str = "linear", **arguments: Any) -> VSATask:
    """Build and validate a :class:`VSATask`: ``spring`` and ``arguments`` are the fields of :class:`VSAConfig`.

    An unknown keyword raises ``TypeError`` (as a constructor does); see :func:`build_vsa_task` for the checks.
    """
    return build_vsa_task(VSAConfig(spring=spring, **arguments))
