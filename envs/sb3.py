"""A thin adapter from our NumPy-batched Gymnasium ``VectorEnv`` to stable-baselines3's ``VecEnv``.

stable-baselines3 cannot train on a Gymnasium ``VectorEnv`` directly; this adapter lets PPO, SAC and
``evaluate_policy`` use the batched environments, which step all copies in one NumPy call::

    import gymnasium as gym
    import envs
    from envs.sb3 import make_sb3_vec_env

    vec_env = make_sb3_vec_env("ViscoElasticRestToRest-v0", num_envs=8, case="B")

Wrap the result in ``VecMonitor`` (episode statistics) and ``VecNormalize`` as usual.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn


def _split(infos: dict[str, Any], num_envs: int) -> list[dict[str, Any]]:
    """Gymnasium's dict of arrays (with ``_key`` masks) as one dict per copy."""
    per_copy: list[dict[str, Any]] = [{} for _ in range(num_envs)]
    for key, values in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos.get(f"_{key}")
        nested = _split(values, num_envs) if isinstance(values, dict) else None  # e.g. "parameters" at reset
        for i in range(num_envs):
            if mask is None or mask[i]:
                per_copy[i][key] = nested[i] if nested is not None else values[i]
    return per_copy


class VectorEnvAdapter(VecEnv):
    """Present a Gymnasium ``VectorEnv`` with same-step autoreset as a stable-baselines3 ``VecEnv``.

    stable-baselines3 resets a finished copy in the same step and reports the last observation in
    ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` for truncation; Gymnasium's
    ``SAME_STEP`` mode reports them in ``infos["final_obs"]`` and ``infos["final_info"]``, so the
    translation is one-to-one. The info of a finished copy is its final info (``is_success``,
    ``time``, ...), as stable-baselines3 expects.
    """

    def __init__(self, vector_env: VectorEnv) -> None:
        """Wrap ``vector_env``, which must use ``AutoresetMode.SAME_STEP``."""
        mode = vector_env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"the vector env must use autoreset_mode='same_step' for stable-baselines3, got {mode!r}")
        self.vector_env = vector_env
        self._actions: np.ndarray | None = None
        super().__init__(vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space)

    def reset(self) -> VecEnvObs:
        """Reset every copy (with the seed set by :meth:`seed` and the options of :meth:`set_options`)."""
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        options = self._options[0] if self._options and self._options[0] else None
        observations, infos = self.vector_env.reset(seed=seed, options=options)
        self.reset_infos = _split(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return observations

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions of every copy, shape ``(num_envs, 1)``."""
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every copy; finished copies are reset in the same step."""
        observations, rewards, terminated, truncated, infos = self.vector_env.step(self._actions)
        dones = terminated | truncated
        per_copy = _split(infos, self.num_envs)
        if dones.any():
            final_infos = _split(infos["final_info"], self.num_envs)
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = per_copy[i]
                per_copy[i] = final_infos[i]
                per_copy[i]["terminal_observation"] = infos["final_obs"][i]
        for i in range(self.num_envs):
            per_copy[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return observations, rewards.astype(np.float32), dones, per_copy

    def close(self) -> None:
        """Close the vector env."""
        self.vector_env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of the (shared) vector env, once per requested copy."""
        return [getattr(self.vector_env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the vector env (it is shared by all copies)."""
        setattr(self.vector_env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector env once (it acts on every copy) and report it per copy."""
        result = getattr(self.vector_env, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """No copy is wrapped in a Gymnasium wrapper."""
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """The batched environments do not render."""
        return [None] * self.num_envs

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices


def make_sb3_vec_env(env_id: str, num_envs: int, **env_kwargs: Any) -> VectorEnvAdapter:
    """``gym.make_vec(env_id, ..., vectorization_mode="vector_entry_point")`` in same-step mode, adapted."""
    vector_env = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", autoreset_mode="same_step", **env_kwargs
    )
    return VectorEnvAdapter(vector_env)
