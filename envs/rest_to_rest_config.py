r"""The arguments of the rest-to-rest task of seed 000: presets, defaults, :class:`RestToRestConfig`, composite checks."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from envs.models import validation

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


@dataclass(frozen=True, kw_only=True)
class RestToRestConfig:
    """The arguments of the rest-to-rest task as given (SI units), shared by the environments and the task builder.

    :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, its vector version and
    :func:`envs.rest_to_rest_task.make_rest_to_rest_task` take these fields as keyword arguments (``case`` also
    positionally); each is checked, with its admissible range in the message, when the task is built. Explicit
    ``m, b, k, d, target`` override the ``case`` preset.
    """

    case: str | None = None
    """Preset of Sect. V of seed 000 (:data:`PRESETS`): ``"A"``, ``"B"`` or ``"C"``, any case of letter; ``None``: A."""
    m: float | None = None
    """Link mass in kg, > 0 (``None``: the case's, 0.5 kg)."""
    b: float | None = None
    """Motor mass in kg, > 0 (``None``: the case's, 0.5 kg)."""
    k: float | None = None
    """Spring stiffness in N/m, > 0 (``None``: the case's, 0.5, 1 or 2 N/m)."""
    d: float | None = None
    """Damping in N s/m, >= 0 (``None``: the case's, 1 N s/m)."""
    u_max: float = 1.0
    """Force bound in N, > 0: the action 1 is the force ``u_max`` on the motor."""
    target: float | None = None
    """Displacement :math:`r_f` of the centre of mass in m, nonzero (``None``: the case's, 10 m)."""
    dt: float = DEFAULT_DT
    """Control period in s, > 0 and at most the time limit (:data:`DEFAULT_DT`)."""
    time_limit: float | None = None
    """Truncation time in s, > 0 (``None``: :data:`DEFAULT_TIME_LIMIT_FACTOR` rigid-body minimum times of the
    slowest, farthest episode)."""
    tolerance: float | Sequence[float] = DEFAULT_TOLERANCE
    """Goal-box half-widths as fractions in (0, 1) of the natural scales: one number, or four (distance,
    deflection, speed, deflection rate)."""
    shaping: Shaping = "none"
    """Potential-based shaping: ``"none"``, ``"distance"`` (minus the normalised distance to the goal) or
    ``"time"`` (minus a lower estimate of the time to go)."""
    shaping_weight: float = 1.0
    """Weight of the shaping potential, >= 0 (s per unit of normalised distance, or s per s)."""
    shaping_gamma: float = 1.0
    """Discount of the shaping term, in (0, 1]; the agent's ``gamma`` keeps its optimal policy."""
    target_range: tuple[float, float] | None = None
    """``(low, high)`` in m on one side of 0: each episode draws :math:`r_f` uniformly in it (``None``: the target)."""
    parameter_spread: float | Mapping[str, float] = 0.0
    """Relative spread in [0, 1) for all of ``m, b, k, d``, or a mapping of some of them to their own: each episode
    draws each uniformly in ``nominal * [1 - spread, 1 + spread]`` (0: nominal)."""
    observe_parameters: bool = True
    """Whether the observation carries the randomised quantities (``False``: a partially observed task)."""
    start_range: tuple[float, float] | None = None
    """``(low, high)`` in m, low < high: each episode starts at rest, undeformed, at the centre-of-mass position
    :math:`r(0)` drawn uniformly in it, after every other draw (``None``: at the origin; the fixed presets' start region)."""
    force_noise: float = 0.0
    """Standard deviation, >= 0, of a Gaussian force added to the motor's at every step, as a fraction of ``u_max``
    (N per N; 0: off)."""
    impulse: tuple[float, tuple[float, float]] | None = None
    """``(velocity, (t_low, t_high))``: a kick of ``velocity`` m/s (nonzero) to the motor speed once per episode, at a
    step time drawn uniformly in ``[t_low, t_high]`` s (``None``: off)."""
    model_mismatch: float = 0.0
    """Relative spread in [0, 1) of the simulated plant's ``m, b, k, d`` around the episode's joint (0: off)."""
