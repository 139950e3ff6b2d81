"""A NumPy-batched ``VectorEnv`` of the energy-pumping task, on the same model and task code as the single env."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

from envs.models.vsa import VariableStiffnessJoint
from envs.models.vsa_steps import power_spring_step
from envs.reset_options import vsa_initial_state, vsa_start_step
from envs.vector_base import Advance, TaskVectorEnv, copy_seeds
from envs.vsa_task import VSATask, check_start, make_vsa_task


class VSAEnergyPumpingVectorEnv(TaskVectorEnv):
    """``num_envs`` copies of :class:`envs.vsa_energy_pumping.VSAEnergyPumpingEnv`, stepped as one batch.

    Same arguments as the single environment, plus ``num_envs`` and ``autoreset_mode``
    (``"next_step"`` or ``"same_step"``, see :class:`envs.vector_base.TaskVectorEnv`). A copy never
    steps past its own final time: it restarts (autoreset). ``infos`` holds per-copy arrays ``time``,
    ``state``, ``deflection``, ``deflection_rate``, ``link_velocity``, ``potential_energy_soft``,
    ``potential_energy_stiff`` and ``objective`` (and ``disturbance`` with its per-copy ``torque``
    when a disturbance is on). No rendering.

    ``reset(options=...)`` takes the single env's options (``initial_state``, ``start_step``, ``start``) and applies
    them to every copy; the copies restarted by the autoreset start at the task's own start, at t = 0.

    When the task draws anything (a randomised family, torque noise, model mismatch), each copy has
    its own random generator: ``reset(seed=s)`` seeds copy ``i`` with ``s + i``, as
    ``gymnasium.vector.SyncVectorEnv`` seeds its copies, and each copy draws its episodes exactly as
    :meth:`envs.vsa_task.VSATask.sample_episode` does in the single env. So copy ``i`` is, bit for bit,
    a single env reset with seed ``s + i`` (its episodes, noise and trajectory), with or without
    disturbances. ``episode_tasks[i]`` and ``plant_joints[i]`` are copy ``i``'s ``episode_task`` and
    ``plant_joint``.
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
        self.episode_tasks: list[VSATask] = [task] * n
        """Each copy's ``episode_task`` (see the single env)."""
        self.plant_joints: list[VariableStiffnessJoint] = [task.joint] * n
        """Each copy's ``plant_joint``: the joint its physics steps this episode."""
        self._rngs: list[np.random.Generator] | None = None
        self._optioned = False  # whether some copy's episode task was made from reset options
        self._deflection = np.zeros(n)
        self._rate = np.zeros(n)
        # Step counts as floats (exact integers): steps * dt and steps / N as in the single env's float arithmetic.
        self._steps = np.zeros(n)
        self._observation = np.zeros((task.observation_size, n))  # rows phi/phi_s, phi_dot/rate_s, time remaining, extras
        # 0-d arrays: faster ufunc operands than Python floats, the same numbers.
        self._deflection_scale = np.asarray(task.deflection_scale)
        self._rate_scale = np.asarray(task.rate_scale)
        self._total_steps: npt.NDArray[np.float64] = np.asarray(float(task.steps))
        # Per-copy constants of the plant (exact kinds) when the plants differ between copies.
        # (Custom profiles of a randomised task too: stepped one copy at a time, as the single env does, they stay
        # bit-identical to it; the fixed task's batched integration agrees with it to the last bits only.)
        self._per_copy = task.inertia_spread > 0.0 or task.disturbed or (task.randomized and task.joint.exact_kind is None)
        self._kind = task.joint.exact_kind
        if self._per_copy:
            self._total_steps = np.full(n, float(task.steps))
            self._inertia = np.full(n, task.joint.inertia)
            if self._kind is not None:
                self._soft_constant = np.full(n, task.joint.soft.coefficient)  # type: ignore[attr-defined]
                self._stiff_constant = np.full(n, task.joint.stiff.coefficient)  # type: ignore[attr-defined]
        elif task.final_time_range is not None:
            self._total_steps = np.full(n, float(task.steps))
        noisy = task.torque_noise > 0.0
        # One row of torques per copy, one column per step (and one more: a finished copy is stepped once
        # more before its next-step autoreset, and its result thrown away).
        self._noise = np.zeros((n, task.step_range[1] + 1)) if noisy else None
        self._torque = np.zeros(n)
        self._copies = np.arange(n)
        self._one = np.asarray(1.0)
        self._bound = np.asarray(task.observation_bound)
        self._dt = np.asarray(task.dt)
        self._value = task.reward_value(self._deflection, self._rate)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every copy (copy ``i`` seeded with ``seed + i``, or ``seed[i]`` from a list, when the task draws)."""
        seeds = copy_seeds(seed, self.num_envs)
        if self.task.draws and (seeds is not None or self._rngs is None):
            each = seeds if seeds is not None else [None] * self.num_envs
            self._rngs = [seeding.np_random(value)[0] for value in each]
        return super().reset(seed=seed, options=options)

    def _start(self, indices: npt.NDArray[np.intp], options: dict[str, Any] | None) -> None:
        """Start at the task's initial state (or as ``options`` say, ``initial_state`` and ``start_step``: from reset only)."""
        task = self.task
        start_step = 0
        if not task.draws and options is None:
            state = task.initial_state
            self._deflection[indices] = state[0]
            self._rate[indices] = state[1]
            if self._optioned:  # back from episodes started with reset options
                for i in indices:
                    self.episode_tasks[i] = task
                self._optioned = len(indices) < self.num_envs
        else:
            chosen = None if options is None else vsa_initial_state(options, None, task.initial_state)
            if chosen is not None:
                check_start(task, chosen)
            start_step = 0 if options is None else vsa_start_step(options, task.step_range[0])
            self._optioned = self._optioned or chosen is not None or start_step > 0
            for i in indices:
                rng = self._rngs[i] if self._rngs is not None else None
                episode, plant, noise = task.sample_episode(rng, chosen)  # type: ignore[arg-type]
                if self._total_steps.ndim:
                    self._total_steps[i] = episode.steps
                self._observation[3:, i] = task.episode_extras(episode)
                if start_step:  # the rest of the episode, as the single env's episode_task
                    episode = replace(episode, final_time=(episode.steps - start_step) * episode.dt)
                self.episode_tasks[i] = episode
                self.plant_joints[i] = plant
                self._deflection[i], self._rate[i] = episode.initial_state
                if self._per_copy:
                    self._inertia[i] = plant.inertia
                    if self._kind is not None:
                        self._soft_constant[i] = plant.soft.coefficient  # type: ignore[attr-defined]
                        self._stiff_constant[i] = plant.stiff.coefficient  # type: ignore[attr-defined]
                if self._noise is not None:
                    self._noise[i, : noise.size] = noise
        self._steps[indices] = start_step
        self._torque[indices] = 0.0
        self._value = self.task.reward_value(self._deflection, self._rate)

    def _advance(self, u: npt.NDArray[np.float64]) -> Advance:
        task, joint = self.task, self.joint
        before = self._value  # the reward measure of the current states, kept from the last step
        if self._per_copy:
            self._step_plants(u)
        elif joint.exact_kind is not None:
            self._deflection, self._rate = joint.propagate_components(self._deflection, self._rate, u, task.dt)
        else:
            state = joint.propagate(np.stack([self._deflection, self._rate], axis=-1), u, task.dt)
            self._deflection, self._rate = state[:, 0].copy(), state[:, 1].copy()
        self._steps += 1
        terminated = self._steps >= self._total_steps
        truncated = np.zeros(self.num_envs, dtype=bool)
        after = self._value = task.reward_value(self._deflection, self._rate, terminated)
        rewards = task.reward_gamma * after - before if task.reward == "dense" else np.where(terminated, after, 0.0)
        return rewards, terminated, truncated

    def _step_plants(self, u: npt.NDArray[np.float64]) -> None:
        """One step of each copy's own plant, with the operations of the single env's step on that plant."""
        dt = self.task.dt
        torque = None
        if self._noise is not None:
            # Each copy's torque of this step (a finished copy reads the padding column; its step is discarded).
            torque = self._torque = self._noise[self._copies, self._steps.astype(np.intp)]
        if self._kind == "linear" or (self._kind == "cubic" and torque is None):
            self._deflection, self._rate = power_spring_step(
                self._kind,
                self._deflection,
                self._rate,
                u,
                dt,
                self._soft_constant,
                self._stiff_constant,
                self._inertia,
                torque,
            )
            return
        # An integrated step (a cubic spring under torque noise, or custom profiles): one copy at a time, as the
        # single env integrates it. A copy past its final time is about to restart: its step is skipped.
        deflection, rate = self._deflection.copy(), self._rate.copy()
        for i in np.flatnonzero(self._steps < self._total_steps):
            plant = self.plant_joints[i]
            if torque is not None:
                deflection[i], rate[i] = plant.propagate_disturbed(
                    float(deflection[i]), float(rate[i]), float(u[i]), dt, float(torque[i])
                )
            else:
                deflection[i], rate[i] = plant.propagate((float(deflection[i]), float(rate[i])), float(u[i]), dt)
        self._deflection, self._rate = deflection, rate

    def _observe(self) -> npt.NDArray[np.float32]:
        # The task's observe() on a batch, with the single env's operations, into one buffer (the extras rows
        # are written when an episode starts).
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
        if task.disturbed:
            values["disturbance"] = {"torque": self._torque.copy(), "_torque": self._all}
        infos: dict[str, Any] = {}
        for key, value in values.items():
            infos[key], infos[f"_{key}"] = value, self._all
        return infos
