"""The goal set of the rest-to-rest task and the time grid it is reached on: plain inputs of the env and the solvers.

:class:`GoalBox` and :func:`in_box` are the one definition of the goal set that the environments, the
LP of :mod:`optimal.rest_to_rest.discrete` and the scoring all use; :class:`Discretisation` is what a
discrete-time solver needs of a task (its step, goal box and time limit), built by the task
(:meth:`envs.rest_to_rest_task.RestToRestTask.discretisation`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from envs.models import validation

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class GoalBox:
    """The goal set: the box ``|x - center| <= half_widths`` in the decoupled state ``(r, phi, r', phi')``.

    The centre is rest at the target, ``(r_f, 0, 0, 0)``; the test itself is :func:`in_box`, the one
    definition of the goal set that the environments, the LP and the scoring all use.
    """

    center: FloatArray
    half_widths: FloatArray

    def __post_init__(self) -> None:
        """Check that the centre is a rest state."""
        if np.any(np.asarray(self.center)[1:] != 0.0):
            raise ValueError(f"the goal box is centred on a rest state (r_f, 0, 0, 0), got {self.center!r}")

    def contains(self, state: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether states ``(..., 4)`` lie in the box (boundary included)."""
        x = np.asarray(state)
        return in_box(x[..., 0], x[..., 1], x[..., 2], x[..., 3], self.center[0], tuple(self.half_widths))

    @property
    def lower(self) -> FloatArray:
        """Lower corner of the box."""
        return self.center - self.half_widths

    @property
    def upper(self) -> FloatArray:
        """Upper corner of the box."""
        return self.center + self.half_widths


def in_box(r: Any, phi: Any, v: Any, w: Any, target: Any, half_widths: tuple[float, float, float, float]) -> Any:
    """The goal test ``|r - r_f| <= h_r, |phi| <= h_phi, |r'| <= h_v, |phi'| <= h_w`` on floats or arrays."""
    h_r, h_phi, h_v, h_w = half_widths
    return (abs(r - target) <= h_r) & (abs(phi) <= h_phi) & (abs(v) <= h_v) & (abs(w) <= h_w)


@dataclass(frozen=True)
class Discretisation:
    """The environment's time grid and goal set: the step ``dt`` (s), the goal box and the time limit in steps."""

    dt: float
    goal_box: GoalBox
    max_steps: int

    def __post_init__(self) -> None:
        """Validate the step, the box and the limit, by name."""
        object.__setattr__(self, "dt", validation.positive("dt", self.dt))
        if not isinstance(self.goal_box, GoalBox):
            raise ValueError(f"goal_box must be a GoalBox, got {type(self.goal_box).__name__}")
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int | np.integer) or self.max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")
        object.__setattr__(self, "max_steps", int(self.max_steps))

    @property
    def target(self) -> float:
        """The centre of the goal box in ``r``: the target :math:`r_f` (m)."""
        return float(self.goal_box.center[0])

    def in_goal(self, r: Any, phi: Any, v: Any, w: Any) -> Any:
        """The goal test of the environment on floats or arrays (:func:`in_box` with this box)."""
        return in_box(r, phi, v, w, self.goal_box.center[0], tuple(float(h) for h in self.goal_box.half_widths))
