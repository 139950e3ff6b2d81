r"""The energy-pumping task of seed 001 (Sect. 4.4) as data: springs, horizon, scales, objective."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.numerics import whole_steps
from envs.models.vsa import (
    DEFAULT_INITIAL_STATE,
    SPRING_PRESETS,
    SpringProfile,
    VariableStiffnessJoint,
    preset_joint,
)

FloatArray = npt.NDArray[np.float64]

DEFAULT_DT = 0.01
"""Default control period in s: 200 steps over the default horizon, 1/44 of the soft linear
spring's period; a switching instant inside a step is approximated by a blended stiffness."""

DEFAULT_FINAL_TIME = 2.0
"""Default horizon in s (the paper's Fig. 7 uses 2 s; Fig. 6 spans (0, 4] s)."""

OBSERVATION_BOUND = 100.0
"""Deflection and rate observations are clipped to +-100 scales (documented; the optimum at
``T = 4 s`` stays below 20)."""

Objective = Literal["deflection", "link_velocity"]
Reward = Literal["dense", "terminal"]
RewardMeasure = Literal["objective", "energy"]


@dataclass(frozen=True)
class VSATask:
    """Every setting of the energy-pumping task; built by :func:`make_vsa_task`."""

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
    energy by a roughly constant factor, the deflection of a cubic spring only by its fourth root)."""
    steps: int = field(init=False)
    """Number of steps of an episode, ``T / dt``."""
    deflection_scale: float = field(init=False)
    """Amplitude of the soft spring at the initial energy, in rad."""
    initial_energy: float = field(init=False)
    """:math:`E_0`, the total energy at the start under the soft profile, in J."""
    rate_scale: float = field(init=False)
    """Peak rate at the initial energy, :math:`\\sqrt{2E_0/M}` in rad/s."""

    def __post_init__(self) -> None:
        """Derive the number of steps and the scales."""
        object.__setattr__(self, "steps", whole_steps(self.final_time, self.dt))
        energy = float(self.joint.energy(self.initial_state, -1.0))
        object.__setattr__(self, "deflection_scale", float(self.joint.soft.amplitude(energy)))
        object.__setattr__(self, "rate_scale", math.sqrt(2.0 * energy / self.joint.inertia))
        object.__setattr__(self, "initial_energy", energy)

    def objective_value(self, deflection: Any, rate: Any) -> Any:
        r"""The normalised objective: :math:`|\phi|/\phi_s` or :math:`|\dot\phi|/\dot\phi_s` (floats or arrays)."""
        if self.objective == "deflection":
            return abs(deflection) / self.deflection_scale
        return abs(rate) / self.rate_scale

    def reward_value(self, deflection: Any, rate: Any) -> Any:
        """What the dense reward is the change of, and the terminal reward (see ``reward_measure``)."""
        if self.reward_measure == "objective":
            return self.objective_value(deflection, rate)
        if self.objective == "deflection":
            return self.joint.stiff.potential(abs(deflection)) / self.initial_energy
        return 0.5 * self.joint.inertia * rate * rate / self.initial_energy

    def observe(self, deflection: Any, rate: Any, steps: Any) -> npt.NDArray[np.float32]:
        """Observation ``(phi/phi_s, phi_dot/rate_s, time remaining / T)``, clipped to the bounds."""
        if isinstance(deflection, float):  # the single environment: plain float arithmetic
            bound = OBSERVATION_BOUND
            phi = deflection / self.deflection_scale
            rate = rate / self.rate_scale
            return np.array(
                [
                    -bound if phi < -bound else bound if phi > bound else phi,
                    -bound if rate < -bound else bound if rate > bound else rate,
                    1.0 - steps / self.steps,
                ],
                dtype=np.float32,
            )
        observation = np.stack(
            np.broadcast_arrays(
                np.asarray(deflection) / self.deflection_scale,
                np.asarray(rate) / self.rate_scale,
                1.0 - np.asarray(steps) / self.steps,
            ),
            axis=-1,
        )
        return np.clip(observation, self.observation_low, self.observation_high).astype(np.float32)

    @property
    def observation_low(self) -> FloatArray:
        """Lower bounds of the observation."""
        return np.array([-OBSERVATION_BOUND, -OBSERVATION_BOUND, 0.0])

    @property
    def observation_high(self) -> FloatArray:
        """Upper bounds of the observation."""
        return np.array([OBSERVATION_BOUND, OBSERVATION_BOUND, 1.0])


def make_vsa_task(
    spring: str = "linear",
    *,
    k_soft: float | None = None,
    k_stiff: float | None = None,
    soft: SpringProfile | Callable[[FloatArray], Any] | None = None,
    stiff: SpringProfile | Callable[[FloatArray], Any] | None = None,
    inertia: float = 1.0,
    final_time: float = DEFAULT_FINAL_TIME,
    dt: float = DEFAULT_DT,
    initial_deflection: float = DEFAULT_INITIAL_STATE[0],
    initial_rate: float = DEFAULT_INITIAL_STATE[1],
    objective: Objective = "deflection",
    reward: Reward = "dense",
    reward_gamma: float = 1.0,
    reward_measure: RewardMeasure = "objective",
    integrator_rtol: float = 1e-10,
) -> VSATask:
    r"""Build and validate a :class:`VSATask`.

    ``spring`` selects a preset (``'linear'``: :math:`k\phi`, ``'cubic'``: :math:`c\phi^3`);
    ``k_soft``/``k_stiff`` override its constants. ``soft`` and ``stiff`` (a
    :class:`envs.models.vsa.SpringProfile` or a vectorised ``phi -> torque`` function) give any
    other pair and make the spring ``'custom'``.
    """
    if soft is not None or stiff is not None:
        if soft is None or stiff is None:
            raise ValueError("give both soft and stiff profiles, or neither (and a spring preset)")
        if k_soft is not None or k_stiff is not None:
            raise ValueError("k_soft/k_stiff set the constants of a preset; they cannot be combined with soft/stiff profiles")
        kind = "custom"
        joint = VariableStiffnessJoint(inertia=inertia, soft=soft, stiff=stiff, rtol=integrator_rtol)
    elif spring in SPRING_PRESETS:
        kind = spring
        joint = preset_joint(spring, k_soft, k_stiff, inertia, rtol=integrator_rtol)
    else:
        raise ValueError(f"spring must be one of {sorted(SPRING_PRESETS)} (or give soft and stiff profiles), got {spring!r}")
    final_time = validation.positive("final_time", final_time)
    dt = validation.positive("dt", dt)
    whole_steps(final_time, dt)
    initial = np.array(
        [
            validation.real_number("initial_deflection", initial_deflection),
            validation.real_number("initial_rate", initial_rate),
        ]
    )
    if np.all(initial == 0.0):
        raise ValueError(
            "initial_deflection and initial_rate must not both be 0: at rest at zero deflection the spring "
            "exerts no torque whatever its stiffness, so no energy can be pumped"
        )
    if objective not in ("deflection", "link_velocity"):
        raise ValueError(f"objective must be 'deflection' or 'link_velocity', got {objective!r}")
    if reward not in ("dense", "terminal"):
        raise ValueError(f"reward must be 'dense' or 'terminal', got {reward!r}")
    reward_gamma = validation.real_number("reward_gamma", reward_gamma)
    if not 0.0 < reward_gamma <= 1.0:
        raise ValueError(f"reward_gamma must lie in (0, 1], got {reward_gamma!r}")
    if reward_measure not in ("objective", "energy"):
        raise ValueError(f"reward_measure must be 'objective' or 'energy', got {reward_measure!r}")
    return VSATask(
        joint=joint,
        spring=kind,
        final_time=final_time,
        dt=dt,
        initial_state=initial,
        objective=objective,
        reward=reward,
        reward_gamma=reward_gamma,
        reward_measure=reward_measure,
    )
