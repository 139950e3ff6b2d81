"""The environments of a training run: the batched training ``VecEnv`` and the single evaluation env."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecMonitor

import envs  # noqa: F401  (registers the ids)
from agents.hyperparams import Hyperparams
from envs.sb3 import make_sb3_vec_env


def make_training_env(
    env_id: str,
    hyperparams: Hyperparams,
    env_kwargs: dict[str, Any],
    seed: int,
    inner: Callable[[gym.Env], gym.Env] | None = None,
) -> Any:
    """The training ``VecEnv``: our batched env (no wrappers) or SB3's DummyVecEnv (with wrappers), monitored.

    ``inner`` wraps each env before the hyperparameters' wrappers (a guided method's, :mod:`agents.guided`).
    """
    if hyperparams.env_wrappers or inner is not None:

        def wrap(env: gym.Env) -> gym.Env:
            if inner is not None:
                env = inner(env)
            for wrapper, kwargs in hyperparams.env_wrappers:
                env = wrapper(env, **kwargs)
            return env

        vec_env = make_vec_env(env_id, n_envs=hyperparams.n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=wrap)
    else:
        vec_env = VecMonitor(make_sb3_vec_env(env_id, hyperparams.n_envs, **env_kwargs))
        vec_env.seed(seed)
    return vec_env


def make_evaluation_env(
    env_id: str, hyperparams: Hyperparams, env_kwargs: dict[str, Any], inner: Callable[[gym.Env], gym.Env] | None = None
) -> gym.Env:
    """One environment with the training wrappers, for deterministic evaluation episodes (``inner``: see above)."""
    env = gym.make(env_id, **env_kwargs)
    if inner is not None:
        env = inner(env)
    for wrapper, kwargs in hyperparams.env_wrappers:
        env = wrapper(env, **kwargs)
    return env
