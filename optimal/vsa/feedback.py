r"""A state feedback for the VSA energy pumping of seed 001: eq. (31) on the extremal through the measured state.

Eq. (31) writes the optimal control in terms of the state,

.. math::

    u^* = -\mathrm{sgn}\bigl(\bar x_1\,\lambda'_{20}\,[I(\bar x_1) + r]\bigr), \qquad
    u^* = -\mathrm{sgn}(\bar x_1\lambda_{20}) \ \text{ if } \lambda'_{20} = 0,

but the costate ratio :math:`r` and :math:`\mathrm{sgn}\,\lambda'_{20}` are those of the optimal extremal,
which depend on the state and on the time left. :class:`FeedbackPolicy` closes the loop the honest way:
at every decision it solves the problem from the measured state over the remaining time with the indirect
method (:class:`optimal.vsa.IndirectSolver`), reads :math:`r(0)` and :math:`\mathrm{sgn}\,\lambda'_{20}`
of the first arc of that optimum, and evaluates (31) at the measured :math:`\bar x_1` (the normalised
deflection of that arc). Between decisions (an environment step) the control may switch; the step's
action is that of the re-solved optimum rounded to the nearest step boundary
(:meth:`optimal.vsa.PumpingSolution.env_actions`). Without disturbances it reproduces the open-loop
optimum; after a disturbance it follows the optimum from the disturbed state. One decision costs one
solve, so it is a reference, not a fast controller: :meth:`FeedbackPolicy.cost_per_decision` reports the
median and the largest wall time of the decisions made (``ejgym bench energy-pumping --feedback`` measures
one episode at ``dt = 0.01``).

**Reuse along the last optimum** (``reuse=True``, the default). By Bellman's principle the optimum from a
state that lies on the last re-solved optimum, at the time the optimum passes through it, is that
optimum's tail. So a decision whose measured state agrees with the last solution's state at the same
time (to ``reuse_tolerance`` of the state's size, at a whole number of steps of the same ``dt`` after
that solve) takes the step's action from the last solution (:meth:`optimal.vsa.PumpingSolution.env_actions`
of the tail: the same nearest-boundary rounding) instead of solving again. A step that rounds a switching
away, an exploration noise, a disturbance, or any step off the plan moves the state off it, and the next
decision solves. Along an undisturbed episode the policy thus solves once per step that rounds a
switching, plus once at the start (:attr:`FeedbackPolicy.reused` counts the others). :meth:`decide`
always solves (it returns the re-solved extremal's costate).

In an environment, :meth:`FeedbackPolicy.act` takes the ``info`` dictionary the VSA environment returns
(its ``state`` and ``time``, the unnormalised physical state), so the policy needs no observation scaling.
"""

from __future__ import annotations

import math
import time as clock
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.vsa import VariableStiffnessJoint
from optimal.vsa.costate import kernel_for
from optimal.vsa.indirect import IndirectSolver
from optimal.vsa.problem import Objective, validate_objective
from optimal.vsa.result import IndirectDiagnostics, PumpingSolution

__all__ = ["Decision", "FeedbackPolicy"]


@dataclass(frozen=True)
class Decision:
    """One decision of :class:`FeedbackPolicy`."""

    control: int
    """:math:`u^*` of eq. (31) at the measured state (-1 soft, +1 stiff)."""
    action: float
    """The action for the coming step (``control`` unless the optimum switches in the first half of the step)."""
    normalised_deflection: float
    r""":math:`\bar x_1 = \phi/\phi_{max}` on the first arc of the re-solved optimum."""
    ratio: float
    """:math:`r = \\lambda_{20}/\\lambda'_{20}` of that arc (:math:`\\pm\\infty` when :math:`\\lambda'_{20} = 0`)."""
    slope_sign: int
    r""":math:`\mathrm{sgn}\,\lambda'_{20}`."""
    solution: PumpingSolution
    """The optimum from the measured state over the remaining time."""


class FeedbackPolicy:
    """Eq. (31) with the costate of the optimum re-solved from the measured state (see the module docstring)."""

    def __init__(
        self,
        joint: VariableStiffnessJoint,
        final_time: float,
        objective: Objective = "deflection",
        *,
        grid_points: int = 128,
        reuse: bool = True,
        reuse_tolerance: float = 1e-9,
    ) -> None:
        """A policy for the joint, the final time :math:`T` and the objective of the task.

        ``reuse``: take the action from the last re-solved optimum while the state stays on it (see the
        module docstring); ``reuse_tolerance``: how close (largest component of the difference) relative
        to the largest component of the predicted state or of the last solve's initial state, in (0, 1e-3].
        """
        if not isinstance(joint, VariableStiffnessJoint):
            raise ValueError(f"joint must be a VariableStiffnessJoint, got {joint!r}")
        if not isinstance(reuse, bool):
            raise ValueError(f"reuse must be True or False, got {reuse!r}")
        tolerance = validation.positive("reuse_tolerance", reuse_tolerance)
        if tolerance > 1e-3:
            raise ValueError(f"reuse_tolerance must lie in (0, 1e-3], got {reuse_tolerance!r}")
        self.joint = joint
        self.final_time = validation.positive("final_time", final_time)
        self.objective: Objective = validate_objective(objective)
        self.grid_points = grid_points
        self.reuse = reuse
        self.reuse_tolerance = tolerance
        self.solves = 0
        """Indirect solves made."""
        self.reused = 0
        """Decisions answered from the last solve's optimum (``reuse``), without solving."""
        self.decision_seconds: list[float] = []
        """Wall time of each decision made (solved or reused), s."""
        self._last: tuple[float, float, PumpingSolution] | None = None
        """``(time, dt, solution)`` of the last solve that answered a decision."""

    def decide(self, state: Sequence[float] | npt.ArrayLike, time: float, dt: float) -> Decision:
        """The control of eq. (31) at ``state`` and ``time`` and the action for a step of ``dt``."""
        state = validation.finite_vector("state", state, 2)
        dt = validation.positive("dt", dt)
        remaining = self.final_time - validation.real_number("time", time)
        if remaining <= 0.0:
            raise ValueError(f"time must be before the final time {self.final_time:g} s, got {time!r}")
        started = clock.perf_counter()
        solver = IndirectSolver(self.joint, (float(state[0]), float(state[1])), self.objective, grid_points=self.grid_points)
        solution = solver.solve(remaining)
        self.solves += 1
        self.decision_seconds.append(clock.perf_counter() - started)
        if not solution.success:
            self._last = None
            raise RuntimeError(f"the re-solved optimum failed at t = {time:g} s: {solution.message}")
        self._last = (float(time), dt, solution)
        first = solution.control_signs[0]
        profile = self.joint.stiff if first > 0 else self.joint.soft
        energy = float(self.joint.energy(state, float(first)))
        amplitude = float(profile.amplitude(energy))
        normalised = float(np.clip(state[0] / amplitude, -1.0, 1.0))
        # sign of x_1 just after now: the deflection, or its rate at the zero crossing
        lead = normalised if normalised != 0.0 else math.copysign(1.0, state[1])
        diagnostics = solution.diagnostics
        assert isinstance(diagnostics, IndirectDiagnostics)
        ratio, slope_sign = diagnostics.initial_ratio, diagnostics.slope_sign
        if slope_sign != 0 and math.isfinite(ratio):
            integral = float(kernel_for(profile).integral(normalised, amplitude))
            control = -int(np.sign(lead * slope_sign * (integral + ratio)))  # eq. (31)
        else:
            control = -int(np.sign(lead * ratio))  # lambda'_20 = 0: the sign of lambda_20 is that of r = +-inf
        action = float(solution.env_actions(dt, 1)[0, 0])
        return Decision(control, action, normalised, ratio, slope_sign, solution)

    def __call__(self, state: Sequence[float] | npt.ArrayLike, time: float, dt: float) -> npt.NDArray[np.float32]:
        """The action (shape ``(1,)``, float32) for an environment step of ``dt`` from ``state`` at ``time``.

        With ``reuse``, from the last solve's optimum while ``state`` lies on it; otherwise by :meth:`decide`.
        """
        if self.reuse:
            started = clock.perf_counter()
            action = self._on_last_optimum(state, time, dt)
            if action is not None:
                self.reused += 1
                self.decision_seconds.append(clock.perf_counter() - started)
                return np.array([action], dtype=np.float32)
        return np.array([self.decide(state, time, dt).action], dtype=np.float32)

    def _on_last_optimum(self, state: Sequence[float] | npt.ArrayLike, time: float, dt: float) -> float | None:
        """The last solve's action for the step from ``state`` at ``time``, if ``state`` lies on its optimum."""
        if self._last is None:
            return None
        state = validation.finite_vector("state", state, 2)
        dt = validation.positive("dt", dt)
        time = validation.real_number("time", time)
        if time >= self.final_time:
            raise ValueError(f"time must be before the final time {self.final_time:g} s, got {time!r}")
        solved_at, solved_dt, solution = self._last
        offset = time - solved_at
        steps = round(offset / dt)
        if dt != solved_dt or steps < 0 or abs(offset - steps * dt) > 1e-9 * dt or offset >= solution.final_time:
            return None
        _, predicted, _ = solution.sample([offset])
        expected = predicted[0]
        scale = max(float(np.max(np.abs(expected))), float(np.max(np.abs(solution.initial_state))))
        if float(np.max(np.abs(state - expected))) > self.reuse_tolerance * scale:
            return None
        return float(solution.env_actions(dt, steps + 1)[steps, 0])

    def act(self, info: Mapping[str, Any], dt: float) -> npt.NDArray[np.float32]:
        """The action for the VSA environment's next step from its ``info`` (``state`` and ``time``)."""
        for key in ("state", "time"):
            if key not in info:
                raise ValueError(f"info must carry {key!r} (the VSA environment's info does), got keys {sorted(info)}")
        return self(info["state"], float(info["time"]), dt)

    def cost_per_decision(self) -> tuple[float, float]:
        """``(median, max)`` wall time of the decisions made so far, s."""
        if not self.decision_seconds:
            raise ValueError("no decision has been made yet")
        seconds = np.asarray(self.decision_seconds)
        return float(np.median(seconds)), float(np.max(seconds))
