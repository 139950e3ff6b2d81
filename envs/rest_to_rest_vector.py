"""A NumPy-batched ``VectorEnv`` of the rest-to-rest task, on the same model and task code as the single env."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.actions import batch_actions
from envs.models.visco_elastic import ZohCoefficients, zoh_step
from envs.rest_to_rest_task import make_rest_to_rest_task


def autoreset_mode_of(value: str | AutoresetMode) -> AutoresetMode:
    """Parse ``'next_step'``/``'same_step'`` (or an :class:`AutoresetMode`)."""
    if isinstance(value, AutoresetMode):
        mode = value
    else:
        modes = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
        if value not in modes:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {value!r}")
        mode = modes[value]
    if mode == AutoresetMode.DISABLED:
        raise ValueError("autoreset_mode must be 'next_step' or 'same_step'; DISABLED is not supported")
    return mode


class ViscoElasticRestToRestVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`, stepped as one batch.

    Same arguments as the single environment (its docstring documents the task), plus
    ``num_envs`` and ``autoreset_mode`` (``"next_step"``, Gymnasium's default, or ``"same_step"``,
    which the stable-baselines3 adapter :class:`envs.sb3.VectorEnvAdapter` uses; in same-step mode
    the last observation and info of a finished episode are in ``infos["final_obs"]`` and
    ``infos["final_info"]``). The physics is the single env's: one ZOH matrix shared by all copies,
    or one per copy when parameters are randomised. ``infos`` holds per-copy arrays ``time``,
    ``state``, ``physical_state``, ``is_success`` and ``target``. No rendering.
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
        self.task = make_rest_to_rest_task(**task_kwargs)
        self.num_envs = int(num_envs)
        self.autoreset_mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        bound = self.task.observation_bound().astype(np.float32)
        self.single_observation_space = spaces.Box(-bound, bound, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n = self.num_envs
        self._state = np.zeros((4, n))  # rows r, phi, r', phi': each a contiguous array of the copies
        self._steps = np.zeros(n, dtype=np.int64)
        self._targets = np.full(n, self.task.target)
        self._joints = [self.task.joint] * n
        self._extras = np.zeros((n, len(self.task.extra_names)))
        self._zoh: ZohCoefficients = self.task.joint.zoh(self.task.dt)
        self._own_joints = False  # whether copies have joints other than the nominal one
        self._to_physical_transposed = self.task.joint.decoupled_to_physical.T
        self._errors = self.task.errors(*self._state, self._targets)
        self._autoreset = np.zeros(n, dtype=bool)
        self._all = np.ones(n, dtype=bool)
        self._all.setflags(write=False)  # shared by every "_key" mask of the infos

    def set_tolerance(self, tolerance: float | Sequence[float]) -> None:
        """Change the goal box's tolerance at once (a curriculum tightens it during training)."""
        self.task = self.task.with_tolerance(tolerance)

    # ------------------------------------------------------------------ episodes
    def _start(self, indices: npt.NDArray[np.intp], options: dict[str, Any] | None) -> None:
        """Start new episodes in the copies ``indices`` (drawing from ``self.np_random``)."""
        task = self.task
        if task.randomized or options:
            for i in indices:
                target, joint, state = task.episode_options(options, self.np_random)
                self._targets[i] = target
                self._joints[i] = joint
                self._state[:, i] = state
                self._extras[i] = task.episode_extras(target, joint)
        else:
            self._targets[indices] = task.target
            for i in indices:
                self._joints[i] = task.joint
            self._state[:, indices] = 0.0
        self._steps[indices] = 0
        own = any(joint is not task.joint for joint in self._joints)
        if own or self._own_joints:
            # One set of ZOH coefficients per copy (each joint caches its own).
            self._zoh = ZohCoefficients.stack([joint.zoh(task.dt) for joint in self._joints])
        self._own_joints = own
        if not own:
            self._zoh = task.joint.zoh(task.dt)
        self._errors = task.errors(*self._state, self._targets)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every copy; ``options`` (as for the single env) apply to all of them."""
        super().reset(seed=seed)
        self._start(np.arange(self.num_envs), options)
        self._autoreset[:] = False
        success = self.task.in_goal(*self._state, self._targets)
        return self.task.observe(self._errors, self._extras), self._infos(success)

    def step(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]]:
        """Step every copy; finished copies reset in the next step or the same one (``autoreset_mode``)."""
        task = self.task
        u = batch_actions(actions, self.num_envs)
        restarting = self._autoreset if self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        self._state = np.array(zoh_step(*self._state, u, self._zoh))
        self._steps += 1
        terminated = task.in_goal(*self._state, self._targets)
        truncated = ~terminated & (self._steps >= task.max_steps)
        errors = task.errors(*self._state, self._targets)
        rewards = np.full(self.num_envs, -task.dt)
        if task.shaping != "none":
            after = np.where(terminated, 0.0, task.shaping_potential(errors))
            rewards += task.shaping_gamma * after - task.shaping_potential(self._errors)
        self._errors = errors
        if restarting is not None and restarting.any():
            # Next-step autoreset: the copies that finished last step ignore their action and restart.
            indices = np.flatnonzero(restarting)
            self._start(indices, None)
            rewards[indices] = 0.0
            terminated[indices] = False
            truncated[indices] = False
        done = terminated | truncated
        observations = task.observe(self._errors, self._extras)
        infos = self._infos(terminated)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            indices = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in indices:
                final_obs[i] = observations[i]
            final_info: dict[str, Any] = {}
            for key, value in infos.items():
                if not key.startswith("_"):
                    final_info[key], final_info[f"_{key}"] = value, done
            self._start(indices, None)
            observations = task.observe(self._errors, self._extras)
            infos = self._infos(task.in_goal(*self._state, self._targets))
            infos.update(final_obs=final_obs, _final_obs=done, final_info=final_info, _final_info=done)
        self._autoreset = done
        return observations, rewards, terminated, truncated, infos

    def _infos(self, success: npt.NDArray[np.bool_]) -> dict[str, Any]:
        state = self._state
        if self._own_joints:
            r, phi, v, w = state
            nu = np.array([joint.mass_ratio for joint in self._joints])
            physical = np.stack([r - (1.0 - nu) * phi, r + nu * phi, v - (1.0 - nu) * w, v + nu * w], axis=1)
        else:
            physical = state.T @ self._to_physical_transposed
        mask = self._all
        return {
            "time": self._steps * self.task.dt,
            "_time": mask,
            # astype of the transposed view is NumPy's fast path for a contiguous (n, 4) copy.
            "state": state.T.astype(np.float64),
            "_state": mask,
            "physical_state": physical,
            "_physical_state": mask,
            "is_success": np.array(success, dtype=bool),
            "_is_success": mask,
            "target": self._targets.copy(),
            "_target": mask,
        }
