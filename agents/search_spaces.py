"""The hyperparameter search spaces of the off-policy algorithms, for :mod:`experiments.tuning` (issue 13).

Each algorithm's entry in :data:`agents.algorithms.ALGORITHMS` names its sampler (``search_space``).
They follow rl-baselines3-zoo's ``hyperparams_opt.py`` (SAC, TQC, CrossQ), trimmed to what a 2-core
CPU can afford and extended by what an equal wall-clock budget makes a choice: the number of envs
per gradient step and the update-to-data ratio (``train_freq``, ``gradient_steps``).
"""

from __future__ import annotations

from typing import Any


def _net(trial: Any, name: str = "net_arch") -> str:
    width = trial.suggest_categorical(name, ["64x64", "256x256"])
    return {"64x64": "[64, 64]", "256x256": "[256, 256]"}[width]


def _off_policy_common(trial: Any) -> dict[str, Any]:
    """What SAC, TQC and CrossQ share: learning rate, batch, discount, envs per update, updates per data."""
    n_envs = trial.suggest_categorical("n_envs", [1, 4])
    train_freq = trial.suggest_categorical("train_freq", [1, 4])
    ratio = trial.suggest_categorical("updates_per_step", [0.25, 1.0])
    # gradient steps per collection of train_freq steps of n_envs envs: ratio x the decisions collected
    gradient_steps = max(1, round(ratio * train_freq * n_envs))
    return {
        "n_envs": n_envs,
        "train_freq": train_freq,
        "gradient_steps": gradient_steps,
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995]),
        "learning_starts": trial.suggest_categorical("learning_starts", [1000, 5000]),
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
