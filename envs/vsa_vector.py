"""A NumPy-batched ``VectorEnv`` of the energy-pumping task, on the same model and task code as the single env."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode

from envs.reset_options import vsa_initial_state
from envs.vector_base import Advance, TaskVectorEnv
from envs.vsa_task import OBSERVATION_BOUND, make_vsa_task


class VSAEnergyPumpingVectorEnv(TaskVectorEnv):
    """``num_envs`` copies of :class:`envs.vsa_energy_pumping.VSAEnergyPumpingEnv`, stepped as one batch.

    Same arguments as the single environment, plus ``num_envs`` and ``autoreset_mode``
    (``"next_step"`` or ``"same_step"``, see :class:`envs.vector_base.TaskVectorEnv`). All copies
    share the horizon, so they finish together and restart (autoreset): a copy never steps past its
    final time. ``infos`` holds per-copy arrays ``time``, ``state``, ``deflection``,
    ``deflection_rate``, ``link_velocity``, ``potential_energy_soft``, ``potential_energy_stiff`` and
    ``objective``. No rendering.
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
        task = make_vsa_task(**task_kwargs)
        super().__init__(num_envs, autoreset_mode, render_mode, task.observation_low, task.observation_high)
        self.task = task
        self.joint = task.joint
        n = self.num_envs
        self._deflection = np.zeros(n)
        self._rate = np.zeros(n)
        # Step counts as floats (exact integers): steps * dt and steps / N as in the single env's float arithmetic.
        self._steps = np.zeros(n)
        self._observation = np.zeros((3, n))  # rows phi/phi_s, phi_dot/rate_s, time remaining
        # 0-d arrays: faster ufunc operands than Python floats, the same numbers.
        self._deflection_scale = np.asarray(task.deflection_scale)
        self._rate_scale = np.asarray(task.rate_scale)
        self._total_steps = np.asarray(float(task.steps))
        self._one = np.asarray(1.0)
        self._bound = np.asarray(OBSERVATION_BOUND)
        self._dt = np.asarray(task.dt)
        self._value = task.reward_value(self._deflection, self._rate)

    def _start(self, indices: npt.NDArray[np.intp], options: dict[str, Any] | None) -> None:
        """Start at the task's initial state (or ``options["initial_state"]``, from :meth:`reset` only)."""
        state = self.task.initial_state if options is None else vsa_initial_state(options, self.task.initial_state)
        self._deflection[indices] = state[0]
        self._rate[indices] = state[1]
        self._steps[indices] = 0
        self._value = self.task.reward_value(self._deflection, self._rate)

    def _advance(self, u: npt.NDArray[np.float64]) -> Advance:
        task, joint = self.task, self.joint
        before = self._value  # the reward measure of the current states, kept from the last step
        if joint.exact_kind is not None:
            self._deflection, self._rate = joint.propagate_components(self._deflection, self._rate, u, task.dt)
        else:
            state = joint.propagate(np.stack([self._deflection, self._rate], axis=-1), u, task.dt)
            self._deflection, self._rate = state[:, 0].copy(), state[:, 1].copy()
        self._steps += 1
        terminated = self._steps >= task.steps
        truncated = np.zeros(self.num_envs, dtype=bool)
        after = self._value = task.reward_value(self._deflection, self._rate)
        rewards = task.reward_gamma * after - before if task.reward == "dense" else np.where(terminated, after, 0.0)
        return rewards, terminated, truncated

    def _observe(self) -> npt.NDArray[np.float32]:
        # The task's observe() on a batch, with the single env's operations, into one buffer.
        rows = self._observation
        np.divide(self._deflection, self._deflection_scale, out=rows[0])
        np.divide(self._rate, self._rate_scale, out=rows[1])
        np.divide(self._steps, self._total_steps, out=rows[2])
        np.subtract(self._one, rows[2], out=rows[2])
        np.minimum(rows[:2], self._bound, out=rows[:2])
        np.maximum(rows[:2], -self._bound, out=rows[:2])
        return rows.T.astype(np.float32)

    def _infos(self) -> dict[str, Any]:
        task = self.task
        values = {
            "time": self._steps * self._dt,
            "state": np.array([self._deflection, self._rate]).T,  # (n, 2), a view of one fresh copy
            "deflection": self._deflection.copy(),
            "deflection_rate": self._rate.copy(),
            "link_velocity": -self._rate,
            "potential_energy_soft": task.joint.soft.potential(self._deflection),
            "potential_energy_stiff": task.joint.stiff.potential(self._deflection),
            "objective": task.objective_value(self._deflection, self._rate),
        }
        infos: dict[str, Any] = {}
        for key, value in values.items():
            infos[key], infos[f"_{key}"] = value, self._all
        return infos
