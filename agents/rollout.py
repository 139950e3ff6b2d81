"""Run episodes of any policy with stable-baselines3's ``predict`` interface and record what scoring needs."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.problems import problem_of
from agents.problems.records import EpisodeRecord

__all__ = ["EpisodeRecord", "applied_action", "decision_period", "run_episodes"]


def run_episodes(
    policy: Any,
    env: gym.Env,
    episodes: int,
    seed: int = 0,
    normalize_observation: Callable[[np.ndarray], np.ndarray] | None = None,
    deterministic: bool = True,
    record_actions: bool = False,
    record_states: bool = False,
    reset_options: dict[str, Any] | None = None,
) -> list[EpisodeRecord]:
    """Run ``episodes`` episodes of ``policy`` in ``env`` (reset with seeds ``seed, seed+1, ...``).

    ``policy.predict`` receives the observation (normalised by ``normalize_observation`` if given,
    e.g. ``VecNormalize.normalize_obs``), the recurrent ``state`` it returned last and the
    ``episode_start`` flag, as in ``evaluate_policy``. ``reset_options`` go to every reset (e.g.
    ``{"start": "nominal"}``: a preset's paper start).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    problem = problem_of(env)
    records = []
    for episode in range(episodes):
        observation, reset_info = env.reset(seed=seed + episode, options=reset_options)
        spec = problem.episode(env)
        disturbed = problem.realised_disturbance(env) is not None
        applied: list[float] = []  # each decision's action, for the clairvoyant bound of a disturbed episode
        state, start = None, np.ones(1, dtype=bool)
        total, steps, actions = 0.0, 0, []
        states = [[float(v) for v in reset_info["state"]]] if record_states else []
        while True:
            network_input = normalize_observation(observation) if normalize_observation is not None else observation
            action, state = policy.predict(network_input, state=state, episode_start=start, deterministic=deterministic)
            start = np.zeros(1, dtype=bool)
            action = np.asarray(action).reshape(env.action_space.shape).astype(env.action_space.dtype)
            if record_actions:
                actions.append(_recorded_action(env, action))
            if disturbed:
                applied.append(_recorded_action(env, action))
            observation, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            if record_states:
                states.append([float(v) for v in info["state"]])
            if terminated or truncated:
                break
        outcome = problem.outcome(spec, bool(terminated), bool(truncated), info)
        disturbance = None
        if disturbed:  # what the episode drew, read once it is over (noise drawn step by step included)
            disturbance = {
                "drawn": problem.realised_disturbance(env),
                "actions": applied,
                "decision_period": decision_period(env),
            }
        records.append(
            EpisodeRecord(
                episode=episode,
                seed=seed + episode,
                task=problem.name,
                steps=steps,
                time=float(info["time"]),
                episode_return=total,
                success=outcome.success,
                final_state=[float(v) for v in info["state"]],
                outcome=outcome.fields,
                actions=actions,
                states=states,
                disturbance=disturbance,
                episode_spec=spec,
            )
        )
    return records


def _recorded_action(env: gym.Env, action: Any) -> float:
    """The first component of ``action`` as the env itself receives it, clipped to [-1, 1] for a Box action."""
    applied = applied_action(env, action)  # what the env itself receives (DiscreteActions maps choices)
    first = float(np.asarray(applied).reshape(-1)[0])
    bounded = isinstance(env.unwrapped.action_space, gym.spaces.Box)
    return float(np.clip(first, -1.0, 1.0)) if bounded else first


def applied_action(env: gym.Env, action: Any) -> Any:
    """``action`` as the unwrapped env receives it: mapped by every ``ActionWrapper`` around it, outermost first."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.ActionWrapper):
            action = env.action(action)
        env = env.env
    return action


def decision_period(env: gym.Env) -> int:
    """Env steps per agent decision: the product of the ``repeat`` of the wrappers around ``env`` (1 without)."""
    period = 1
    while isinstance(env, gym.Wrapper):
        period *= int(vars(env).get("repeat", 1))
        env = env.env
    return period
