"""The hyperparameter search spaces of the benchmarked algorithms (and CrossQ), for :mod:`experiments.tuning`.

Each algorithm's entry in :data:`agents.algorithms.ALGORITHMS` names its sampler (``search_space``). They
follow rl-baselines3-zoo's ``hyperparams_opt.py``, trimmed to what a 2-core CPU can afford. What a unit's
budget is made of is not searched (issue 26, item 3): the number of envs and, off policy, the update ratio
(``n_envs``, ``train_freq``, ``gradient_steps``) stay those of the YAML block, so that every trial of a study
spends the same budget in decisions and in gradient steps. Nor is the env side (wrappers, reward, observation
normalisation; item 4): only its discount follows the sampled ``gamma`` (:func:`experiments.tuning.trial_overrides`).
"""

from __future__ import annotations

from typing import Any


def _net(trial: Any, name: str = "net_arch") -> str:
    width = trial.suggest_categorical(name, ["64x64", "256x256"])
    return {"64x64": "[64, 64]", "256x256": "[256, 256]"}[width]


def _off_policy_common(trial: Any) -> dict[str, Any]:
    """What SAC, TQC and CrossQ share: learning rate, batch, discount, the decisions before learning starts."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995]),
        "learning_starts": trial.suggest_categorical("learning_starts", [1000, 5000]),
    }


def sample_ppo(trial: Any) -> dict[str, Any]:
    """PPO: learning rate, rollout length, minibatch, epochs, GAE lambda, discount, entropy bonus, the network.

    The minibatch sizes divide every rollout (``n_steps`` x the block's 16 envs: 1024 to 8192 decisions).
    """
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 1e-3, log=True),
        "n_steps": trial.suggest_categorical("n_steps", [64, 128, 256, 512]),
        "batch_size": trial.suggest_categorical("batch_size", [256, 512, 1024]),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.99]),
        "gamma": trial.suggest_categorical("gamma", [0.99, 0.995, 0.999, 1.0]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 0.05, log=True),
        "policy_kwargs": f"dict(net_arch={_net(trial)})",
    }


def sample_sac(trial: Any) -> dict[str, Any]:
    """SAC: the common space, target smoothing ``tau``, and the network."""
    params = _off_policy_common(trial)
    params["tau"] = trial.suggest_categorical("tau", [0.005, 0.01, 0.02])
    params["policy_kwargs"] = f"dict(net_arch={_net(trial)})"
    return params


def sample_tqc(trial: Any) -> dict[str, Any]:
    """TQC: SAC's space and the number of top quantiles dropped per critic."""
    params = sample_sac(trial)
    params["top_quantiles_to_drop_per_net"] = trial.suggest_categorical("top_quantiles_to_drop_per_net", [0, 2, 5])
    params["policy_kwargs"] = params["policy_kwargs"][:-1] + ", n_quantiles=25)"
    return params


def sample_crossq(trial: Any) -> dict[str, Any]:
    """CrossQ: the common space, the policy delay, the actor's and the (batch-normalised) critic's widths."""
    params = _off_policy_common(trial)
    params["policy_delay"] = trial.suggest_categorical("policy_delay", [1, 3])
    critic = trial.suggest_categorical("critic_width", [256, 512, 1024])
    params["policy_kwargs"] = f"dict(net_arch=dict(pi={_net(trial, 'actor_arch')}, qf=[{critic}, {critic}]))"
    return params
