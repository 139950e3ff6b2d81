r"""The arguments of the energy-pumping task of seed 001: defaults, kinds and :class:`VSAConfig`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.vsa import DEFAULT_INITIAL_STATE, SpringProfile

DEFAULT_DT = 0.01
"""Default control period in s: 200 steps over the default horizon, 1/44 of the soft linear
spring's period; a switching instant inside a step is approximated by a blended stiffness."""

DEFAULT_FINAL_TIME = 2.0
"""Default horizon in s (the paper's Fig. 7 uses 2 s; Fig. 6 spans (0, 4] s)."""


Objective = Literal["deflection", "link_velocity"]
Reward = Literal["dense", "terminal"]
RewardMeasure = Literal["objective", "energy", "total_energy"]


@dataclass(frozen=True, kw_only=True)
class VSAConfig:
    """The arguments of the energy-pumping task as given (SI units), shared by the environments and the task builder.

    :class:`envs.vsa_energy_pumping.VSAEnergyPumpingEnv`, its vector version and :func:`envs.vsa_task.make_vsa_task`
    take these fields as keyword arguments (``spring`` also positionally); each is checked, with its admissible
    range in the message, when the task is built. The randomisation and the disturbances are off by default.
    """

    spring: str = "linear"
    r"""Preset of Sect. 4.4 of seed 001 (:data:`envs.models.vsa.SPRING_PRESETS`): ``"linear"`` (:math:`k\phi`, k = 2
    and 8 N m/rad) or ``"cubic"`` (:math:`c\phi^3`, c = 4 and 16 N m/rad^3); ignored with ``soft`` and ``stiff``."""
    k_soft: float | None = None
    """Soft spring constant of the preset, > 0, in N m/rad (linear) or N m/rad^3 (cubic); ``None``: the preset's."""
    k_stiff: float | None = None
    """Stiff spring constant of the preset, > 0, in the same unit; ``None``: the preset's."""
    soft: SpringProfile | Callable[[npt.NDArray[np.float64]], Any] | None = None
    """Any soft profile (a :class:`envs.models.vsa.SpringProfile` or a vectorised ``phi -> torque`` in N m), given
    with ``stiff``; the spring is then ``"custom"``."""
    stiff: SpringProfile | Callable[[npt.NDArray[np.float64]], Any] | None = None
    """The stiff profile that goes with ``soft``."""
    inertia: float = 1.0
    """Link inertia :math:`M` in kg m^2, > 0."""
    final_time: float = DEFAULT_FINAL_TIME
    """Horizon :math:`T` in s, > 0, a whole number of steps ``dt``."""
    dt: float = DEFAULT_DT
    """Control period in s, > 0."""
    initial_deflection: float = DEFAULT_INITIAL_STATE[0]
    r""":math:`\phi(0)` in rad (not 0 together with ``initial_rate``)."""
    initial_rate: float = DEFAULT_INITIAL_STATE[1]
    r""":math:`\dot\phi(0)` in rad/s."""
    objective: Objective = "deflection"
    r"""``"deflection"``: maximise :math:`|\phi(T)|`; ``"link_velocity"``: maximise :math:`|\dot q(T)|` (throwing)."""
    reward: Reward = "dense"
    """``"dense"``: the change of the reward measure each step; ``"terminal"``: the measure at the final step only."""
    reward_gamma: float = 1.0
    """Discount of the dense reward, in (0, 1]."""
    reward_measure: RewardMeasure = "objective"
    """What the reward measures: ``"objective"``, ``"energy"`` or ``"total_energy"`` (see :class:`envs.vsa_task.VSATask`)."""
    integrator_rtol: float = 1e-10
    """Relative tolerance in [1e-14, 1e-2] of the integrator of general profiles (and of disturbed cubic steps)."""
    final_time_range: tuple[float, float] | None = None
    """``(low, high)`` in s, 0 < low <= high: each episode draws its final time, a whole number of steps, in it."""
    inertia_spread: float = 0.0
    """Relative spread in [0, 1): each episode draws its inertia uniformly in ``inertia * [1 - s, 1 + s]``."""
    initial_rate_range: tuple[float, float] | None = None
    r"""``(low, high)`` in rad/s, low < high: each episode draws :math:`\dot\phi(0)` uniformly in it."""
    initial_angle_range: tuple[float, float] | None = None
    r"""``(low, high)`` in rad, low < high: each episode draws :math:`\phi(0)` uniformly in it (after every other draw;
    with ``initial_rate_range``, the start region of the fixed presets)."""
    observe_parameters: bool = True
    """Whether the observation carries the randomised final time and inertia (``False``: partially observed)."""
    torque_noise: float = 0.0
    """Standard deviation in N m, >= 0, of a Gaussian torque on the link, drawn for each step and held over it."""
    model_mismatch: float = 0.0
    """Relative spread, >= 0 and below the one that keeps the soft constant under the stiff one (power springs
    only), of the plant's inertia and spring constants around the episode's."""


def number_in(name: str, value: Any, admissible: str, valid: Callable[[float], bool]) -> float:
    """``value`` as a float if ``valid``; otherwise a ``ValueError`` naming ``name`` and the ``admissible`` range."""
    try:
        number = validation.real_number(name, value)
    except ValueError:
        raise ValueError(f"{name} must be a finite real number in {admissible}, got {value!r}") from None
    if not valid(number):
        raise ValueError(f"{name} must lie in {admissible}, got {number!r}")
    return number


def range_in(name: str, value: Any, admissible: str, valid: Callable[[float, float], bool]) -> tuple[float, float] | None:
    """``None``, or ``(low, high)`` as floats if ``valid(low, high)``; otherwise a ``ValueError`` naming ``name``."""
    if value is None:
        return None
    try:
        pair = list(value)
    except TypeError:
        pair = []
    try:
        if len(pair) != 2:
            raise ValueError
        low, high = validation.real_number(name, pair[0]), validation.real_number(name, pair[1])
    except ValueError:
        raise ValueError(f"{name} must be {admissible}, got {value!r}") from None
    if not valid(low, high):
        raise ValueError(f"{name} must be {admissible}, got {value!r}")
    return (low, high)
