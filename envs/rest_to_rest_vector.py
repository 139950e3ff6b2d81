"""A NumPy-batched ``VectorEnv`` of the rest-to-rest task, on the same model and task code as the single env."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode

from envs.models.visco_elastic import ZohCoefficients, zoh_step_batch
from envs.reset_options import rest_to_rest_options
from envs.rest_to_rest_task import make_rest_to_rest_task
from envs.vector_base import Advance, TaskVectorEnv, autoreset_mode_of

__all__ = ["ViscoElasticRestToRestVectorEnv", "autoreset_mode_of"]


class ViscoElasticRestToRestVectorEnv(TaskVectorEnv):
    """``num_envs`` copies of :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, stepped as one batch.

    Same arguments as the single environment (its docstring documents the task), plus
    ``num_envs`` and ``autoreset_mode`` (``"next_step"``, Gymnasium's default, or ``"same_step"``;
    see :class:`envs.vector_base.TaskVectorEnv`). The physics is the single env's: one ZOH step
    shared by all copies, or one per copy when parameters are randomised, applied by
    :func:`envs.models.visco_elastic.zoh_step_batch` with the single env's operations, so that
    every copy equals a single env bit for bit. The goal test, errors and observation are the
    task's (:meth:`RestToRestTask.in_goal`, :meth:`~RestToRestTask.errors`,
    :meth:`~RestToRestTask.observe`), computed row by row on the ``(4, num_envs)`` state into
    preallocated buffers, with the same operations; the clip to the observation bounds is skipped
    where they are proven to hold (from rest) and applied after a start set by reset options.
    ``infos`` holds per-copy arrays ``time``, ``state``, ``physical_state``, ``is_success`` and
    ``target``. Episodes never outlive their end: a finished copy restarts (autoreset). No rendering.
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = "next_step",
        render_mode: str | None = None,
        **task_kwargs: Any,
    ) -> None:
        """Build ``num_envs`` copies of the task; ``task_kwargs`` are the single env's arguments."""
        task = make_rest_to_rest_task(**task_kwargs)
        bound = task.observation_bound()
        super().__init__(num_envs, autoreset_mode, render_mode, -bound, bound)
        self.task = task
        n = self.num_envs
        # Rows r, phi, r', phi': each a contiguous array of the copies; a step writes the other buffer.
        self._state = np.zeros((4, n))
        self._next_state = np.zeros((4, n))
        self._work = np.zeros(n)
        self._targets = np.full(n, task.target)
        self._errors = np.zeros((4, n))  # the task's errors (r - r_f, phi, r', phi') / scales
        self._distance = np.zeros(n)
        # Step counts as floats (exact integers): steps * dt is then one float multiply, as in the single env.
        self._steps = np.zeros(n)
        self._oldest = 0
        self._joints = [task.joint] * n
        self._extras = np.zeros((n, len(task.extra_names)))
        self._extras32 = self._extras.astype(np.float32)
        self._own_joints = False  # whether copies have joints other than the nominal one
        self._set_zoh()
        self._set_task_constants()
        self._success = np.zeros(n, dtype=bool)
        self._potential: Any = 0.0
        self._clip = False
        self._rewards = np.full(n, -task.dt)  # copied for every step's rewards

    def _set_task_constants(self) -> None:
        """Goal box, scales, step count and dt as numbers (one per row), the observation's bounds."""
        task = self.task
        # 0-d arrays rather than floats: faster as ufunc operands, the same bits.
        self._half_widths = tuple(np.asarray(v) for v in task.goal_box().half_widths)
        self._other_half_widths = task.goal_box().half_widths[1:, None]  # phi, r', phi' (a column)
        self._inverse_scales = tuple(np.asarray(v) for v in 1.0 / task.scales.as_array())
        self._max_steps = task.max_steps
        self._dt = np.asarray(task.dt)
        self._bound = task.observation_bound()[:4].astype(np.float32)

    def _set_zoh(self) -> None:
        """The ZOH coefficients of :func:`zoh_step_batch`: 0-d arrays for all copies, or arrays, one entry per copy."""
        dt = self.task.dt
        if self._own_joints:
            self._zoh = ZohCoefficients.stack([joint.zoh(dt) for joint in self._joints])
            self._to_physical = np.stack([joint.decoupled_to_physical for joint in self._joints])
        else:
            # 0-d arrays: NumPy multiplies an array by them faster than by Python floats (same bits).
            self._zoh = ZohCoefficients(*(np.asarray(value) for value in self.task.joint.zoh(dt)))
            self._to_physical = self.task.joint.decoupled_to_physical
            self._state_and_physical = np.hstack([np.eye(4), self._to_physical.T])

    def set_tolerance(self, tolerance: float | Sequence[float]) -> None:
        """Change the goal box's tolerance at once (a curriculum tightens it during training)."""
        self.task = self.task.with_tolerance(tolerance)
        self._set_task_constants()
        self._success = self._evaluate()

    # ------------------------------------------------------------------ episodes
    def _start(self, indices: npt.NDArray[np.intp], options: dict[str, Any] | None) -> None:
        """Start new episodes in the copies ``indices`` (drawing from ``self.np_random``)."""
        task = self.task
        if options is not None:
            options = rest_to_rest_options(options)
        if task.randomized or options:
            for i in indices:
                target, joint, state = task.episode_options(options, self.np_random)
                self._targets[i] = target
                self._joints[i] = joint
                self._state[:, i] = state
                self._extras[i] = task.episode_extras(target, joint)
            self._extras32 = self._extras.astype(np.float32)
        else:
            self._targets[indices] = task.target
            if self._own_joints:  # otherwise every copy has the nominal joint already
                for i in indices:
                    self._joints[i] = task.joint
            self._state[:, indices] = 0.0
        self._steps[indices] = 0
        self._oldest = int(self._steps.max())  # the longest-running copy's steps, for the truncation test
        # Observations from rest stay within the task's bounds (RestToRestTask.observation_bound), so the
        # clip is a no-op there; a start set by reset options may be anywhere, so it is clipped until the
        # next reset without options.
        if len(indices) == self.num_envs:
            self._clip = bool(options)
        self._clip = self._clip or bool(options)
        own = (task.randomized or bool(options) or self._own_joints) and any(joint is not task.joint for joint in self._joints)
        if own or self._own_joints:
            self._own_joints = own
            self._set_zoh()
        self._success = self._evaluate()
        if task.shaping != "none":
            self._potential = task.shaping_potential(tuple(self._errors))

    def _evaluate(self) -> npt.NDArray[np.bool_]:
        """The task's errors into ``self._errors`` and its goal test, with the task's operations, row by row.

        Rows times floats rather than whole arrays times arrays of constants (twice the memory traffic).
        """
        state, errors, distance = self._state, self._errors, self._distance
        multiply = np.multiply
        s_r, s_phi, s_v, s_w = self._inverse_scales
        np.subtract(state[0], self._targets, distance)  # r - r_f
        multiply(distance, s_r, errors[0])
        multiply(state[1], s_phi, errors[1])
        multiply(state[2], s_v, errors[2])
        multiply(state[3], s_w, errors[3])
        np.abs(distance, distance)
        inside = np.less_equal(distance, self._half_widths[0])
        self._any_inside = bool(np.count_nonzero(inside))
        if not self._any_inside:  # most steps: no copy is at the target distance, so none is in the box
            return inside
        # The other three conditions only for the few copies at the target distance.
        near = np.flatnonzero(inside)
        inside[near] = np.logical_and.reduce(np.abs(state[1:, near]) <= self._other_half_widths, axis=0)
        return inside

    def _advance(self, u: npt.NDArray[np.float64]) -> Advance:
        task = self.task
        zoh_step_batch(self._state, u, self._zoh, self._next_state, self._work)
        self._state, self._next_state = self._next_state, self._state
        self._steps += 1
        self._oldest += 1
        terminated = self._evaluate()
        if self._oldest >= self._max_steps:
            truncated = self._steps >= self._max_steps
            np.greater(truncated, terminated, out=truncated)  # truncated and not terminated
        else:  # no copy has reached the time limit (the usual case): skip the comparisons
            truncated = np.zeros(self.num_envs, dtype=bool)
        self._maybe_ended = self._any_inside or self._oldest >= self._max_steps
        rewards = self._rewards.copy()
        if task.shaping != "none":
            potential = task.shaping_potential(tuple(self._errors))
            after = np.where(terminated, 0.0, potential)
            rewards += task.shaping_gamma * after - self._potential
            self._potential = potential
        self._success = terminated
        return rewards, terminated, truncated

    def _observe(self) -> npt.NDArray[np.float32]:
        width = self.single_observation_space.shape[0]
        if width == 4:
            observation = self._errors.T.astype(np.float32)
        else:
            observation = np.empty((self.num_envs, width), dtype=np.float32)
            observation[:, :4] = self._errors.T
            observation[:, 4:] = self._extras32
        if self._clip:
            # After the rounding to float32, as good as the single env's clip before it (rounding is monotone).
            core = observation[:, :4]
            np.minimum(core, self._bound, out=core)
            np.maximum(core, -self._bound, out=core)
        return observation

    def _infos(self) -> dict[str, Any]:
        if self._own_joints:
            # astype of the transposed view is NumPy's fast path for a contiguous (n, 4) copy.
            state = self._state.T.astype(np.float64)
            physical = np.einsum("nij,nj->ni", self._to_physical, state)
        else:
            # One product gives both: x [I | T^T] = (x, T x), the identity columns exactly (products
            # by 1 and 0 of finite numbers, sums with 0), and it costs less than a copy and a product.
            both = self._state.T @ self._state_and_physical
            state, physical = both[:, :4], both[:, 4:]
        mask = self._all
        return {
            "time": self._steps * self._dt,
            "_time": mask,
            "state": state,
            "_state": mask,
            "physical_state": physical,
            "_physical_state": mask,
            "is_success": self._success.copy(),
            "_is_success": mask,
            "target": self._targets.copy(),
            "_target": mask,
        }
