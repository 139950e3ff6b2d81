r"""The VSA energy-pumping problem of seed 001 (Sect. 4.4) as one object, whatever method solves it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from envs.models import validation
from envs.models.vsa import DEFAULT_INITIAL_STATE, VariableStiffnessJoint
from envs.models.vsa_limits import finite_step_violation

Objective = Literal["deflection", "link_velocity"]
r"""``'deflection'``: maximise :math:`|\phi(T)|`; ``'link_velocity'``: maximise :math:`|\dot q(T)|` (throwing)."""

OBJECTIVES: tuple[str, ...] = ("deflection", "link_velocity")

__all__ = ["OBJECTIVES", "Objective", "PumpingProblem", "validate_objective"]


def validate_objective(objective: object) -> Objective:
    """Return ``objective`` if it is one of :data:`OBJECTIVES`, else raise a ``ValueError`` naming it."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be 'deflection' or 'link_velocity', got {objective!r}")
    return objective  # type: ignore[return-value]


@dataclass(frozen=True)
class PumpingProblem:
    r"""Maximise :math:`|\phi(T)|` or :math:`|\dot\phi(T)|` of the VSA joint at a fixed final time."""

    joint: VariableStiffnessJoint
    """Inertia and the two profiles (validated by the model: odd, increasing, soft < stiff)."""
    final_time: float
    """:math:`T` in s, ``> 0``."""
    initial_state: tuple[float, float] = DEFAULT_INITIAL_STATE
    r""":math:`(\phi(0), \dot\phi(0))` in rad and rad/s, not both zero."""
    objective: Objective = "deflection"
    """``'deflection'`` (stored energy, Sect. 4.4) or ``'link_velocity'`` (throwing)."""

    def __post_init__(self) -> None:
        """Validate the final time, the initial state and the objective."""
        if not isinstance(self.joint, VariableStiffnessJoint):
            raise ValueError(f"joint must be a VariableStiffnessJoint, got {self.joint!r}")
        object.__setattr__(self, "final_time", validation.positive("final_time", self.final_time))
        state = validation.finite_vector("initial_state", self.initial_state, 2)
        if np.all(state == 0.0):
            raise ValueError(
                "initial_state must not be (0, 0): at rest at zero deflection the spring exerts no torque "
                "whatever its stiffness, so no energy can be pumped"
            )
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below, by name
            energy = float(self.joint.energy(state, -1.0))
        if not (math.isfinite(energy) and energy > 0.0):
            raise ValueError(
                f"initial_state {tuple(state.tolist())} carries no usable energy (E = {energy!r} J under the soft profile): "
                "at rest at zero deflection, or so close to it that the energy underflows"
            )
        # The model's own limits (derived once, in envs.models, for the env and the solvers alike): the step over
        # the whole horizon from the initial state must be finite (e.g. a soft stiffness whose frequency underflows).
        reason = finite_step_violation(self.joint, self.final_time, float(state[0]), float(state[1]))
        if reason is not None:
            raise ValueError(
                f"{self.joint!r} from initial_state {tuple(state.tolist())} over final_time {self.final_time:g} s: {reason}"
            )
        object.__setattr__(self, "initial_state", (float(state[0]), float(state[1])))
        validate_objective(self.objective)
