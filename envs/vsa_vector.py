"""A NumPy-batched ``VectorEnv`` of the energy-pumping task, on the same model and task code as the single env."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.actions import batch_actions
from envs.rest_to_rest_vector import autoreset_mode_of
from envs.vsa_task import make_vsa_task


class VSAEnergyPumpingVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`envs.vsa_energy_pumping.VSAEnergyPumpingEnv`, stepped as one batch.

    Same arguments as the single environment, plus ``num_envs`` and ``autoreset_mode``
    (``"next_step"`` or ``"same_step"``, see :class:`envs.rest_to_rest_vector.ViscoElasticRestToRestVectorEnv`).
    All copies share the horizon, so they finish together. ``infos`` holds per-copy arrays ``time``,
    ``state``, ``deflection``, ``deflection_rate``, ``link_velocity``, ``potential_energy_soft``,
    ``potential_energy_stiff`` and ``objective``. No rendering.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = "next_step",
        render_mode: str | None = None,
        **task_kwargs: Any,
    ) -> None:
        """Build ``num_envs`` copies of the task; ``task_kwargs`` are the single env's arguments."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the vector environment does not render; use the single environment for rendering")
        self.task = make_vsa_task(**task_kwargs)
        self.joint = self.task.joint
        self.num_envs = int(num_envs)
        self.autoreset_mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.single_observation_space = spaces.Box(
            self.task.observation_low.astype(np.float32), self.task.observation_high.astype(np.float32), dtype=np.float32
        )
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._deflection = np.zeros(self.num_envs)
        self._rate = np.zeros(self.num_envs)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._all = np.ones(self.num_envs, dtype=bool)
        self._all.setflags(write=False)  # shared by every "_key" mask of the infos

    def _start(self, indices: npt.NDArray[np.intp], state: npt.NDArray[np.float64] | None = None) -> None:
        initial = self.task.initial_state if state is None else state
        self._deflection[indices] = initial[0]
        self._rate[indices] = initial[1]
        self._steps[indices] = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every copy (``options["initial_state"]`` applies to all of them)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"initial_state"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; expected initial_state")
        state = None
        if "initial_state" in options:
            state = np.asarray(options["initial_state"], dtype=np.float64)
            if state.shape != (2,) or not np.all(np.isfinite(state)) or np.all(state == 0.0):
                raise ValueError("initial_state must be 2 finite numbers (phi, phi_dot), not both zero")
        self._start(np.arange(self.num_envs), state)
        self._autoreset[:] = False
        return self._observe(), self._infos()

    def step(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]]:
        """Step every copy; finished copies restart in the next step or the same one (``autoreset_mode``)."""
        task = self.task
        u = batch_actions(actions, self.num_envs)
        restarting = self._autoreset.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        before = task.reward_value(self._deflection, self._rate)
        if self.joint.exact_kind is not None:
            self._deflection, self._rate = self.joint.propagate_components(self._deflection, self._rate, u, task.dt)
        else:
            state = self.joint.propagate(np.stack([self._deflection, self._rate], axis=-1), u, task.dt)
            self._deflection, self._rate = state[:, 0].copy(), state[:, 1].copy()
        self._steps += 1
        terminated = self._steps >= task.steps
        truncated = np.zeros(self.num_envs, dtype=bool)
        after = task.reward_value(self._deflection, self._rate)
        rewards = task.reward_gamma * after - before if task.reward == "dense" else np.where(terminated, after, 0.0)
        if restarting is not None and restarting.any():
            indices = np.flatnonzero(restarting)
            self._start(indices)
            rewards[indices] = 0.0
            terminated[indices] = False
        observations = self._observe()
        infos = self._infos()
        if self.autoreset_mode == AutoresetMode.SAME_STEP and terminated.any():
            indices = np.flatnonzero(terminated)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in indices:
                final_obs[i] = observations[i]
            final_info: dict[str, Any] = {}
            for key, value in infos.items():
                if not key.startswith("_"):
                    final_info[key], final_info[f"_{key}"] = value, terminated
            self._start(indices)
            observations = self._observe()
            infos = self._infos()
            infos.update(final_obs=final_obs, _final_obs=terminated, final_info=final_info, _final_info=terminated)
        self._autoreset = terminated
        return observations, rewards, terminated, truncated, infos

    def _observe(self) -> npt.NDArray[np.float32]:
        return self.task.observe(self._deflection, self._rate, self._steps)

    def _infos(self) -> dict[str, Any]:
        task = self.task
        values = {
            "time": self._steps * task.dt,
            "state": np.stack([self._deflection, self._rate], axis=-1),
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
