"""Run episodes of any policy with stable-baselines3's ``predict`` interface and record what scoring needs."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv


@dataclass
class EpisodeRecord:
    """One evaluation episode: its outcome in physical units, enough to score it against its own optimum."""

    episode: int
    seed: int
    task: str
    """``'rest-to-rest'`` or ``'vsa'``."""
    steps: int
    time: float
    """Time at the end of the episode in s (arrival time when ``success``)."""
    episode_return: float
    success: bool
    """Rest-to-rest: the goal box was reached; VSA: the episode ran to its final time (always)."""
    final_state: list[float]
    target: float | None = None
    parameters: dict[str, float] | None = None
    deflection: float | None = None
    link_velocity: float | None = None
    potential_energy_soft: float | None = None
    potential_energy_stiff: float | None = None
    actions: list[float] = field(default_factory=list)
    """The actions taken, when recorded."""
    states: list[list[float]] = field(default_factory=list)
    """The states (``info["state"]``) from the reset to the end, when recorded."""

    def as_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return asdict(self)


def task_kind(env: gym.Env) -> str:
    """``'rest-to-rest'`` or ``'vsa'`` for an environment (wrapped or not)."""
    base = env.unwrapped
    if isinstance(base, ViscoElasticRestToRestEnv):
        return "rest-to-rest"
    if isinstance(base, VSAEnergyPumpingEnv):
        return "vsa"
    raise ValueError(f"not an elastic-joint-gym environment: {type(base).__name__}")


def run_episodes(
    policy: Any,
    env: gym.Env,
    episodes: int,
    seed: int = 0,
    normalize_observation: Callable[[np.ndarray], np.ndarray] | None = None,
    deterministic: bool = True,
    record_actions: bool = False,
    record_states: bool = False,
) -> list[EpisodeRecord]:
    """Run ``episodes`` episodes of ``policy`` in ``env`` (reset with seeds ``seed, seed+1, ...``).

    ``policy.predict`` receives the observation (normalised by ``normalize_observation`` if given,
    e.g. ``VecNormalize.normalize_obs``), the recurrent ``state`` it returned last and the
    ``episode_start`` flag, as in ``evaluate_policy``.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    kind = task_kind(env)
    records = []
    for episode in range(episodes):
        observation, reset_info = env.reset(seed=seed + episode)
        state, start = None, np.ones(1, dtype=bool)
        total, steps, actions = 0.0, 0, []
        states = [[float(v) for v in reset_info["state"]]] if record_states else []
        while True:
            network_input = normalize_observation(observation) if normalize_observation is not None else observation
            action, state = policy.predict(network_input, state=state, episode_start=start, deterministic=deterministic)
            start = np.zeros(1, dtype=bool)
            action = np.asarray(action, dtype=np.float32).reshape(env.action_space.shape)
            if record_actions:
                actions.append(float(np.clip(action[0], -1.0, 1.0)))
            observation, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            if record_states:
                states.append([float(v) for v in info["state"]])
            if terminated or truncated:
                break
        record = EpisodeRecord(
            episode=episode,
            seed=seed + episode,
            task=kind,
            steps=steps,
            time=float(info["time"]),
            episode_return=total,
            success=bool(info["is_success"]) if kind == "rest-to-rest" else bool(terminated),
            final_state=[float(v) for v in info["state"]],
            actions=actions,
            states=states,
        )
        if kind == "rest-to-rest":
            record.target = float(reset_info["target"])
            record.parameters = {key: float(value) for key, value in reset_info["parameters"].items()}
        else:
            record.deflection = float(info["deflection"])
            record.link_velocity = float(info["link_velocity"])
            record.potential_energy_soft = float(info["potential_energy_soft"])
            record.potential_energy_stiff = float(info["potential_energy_stiff"])
        records.append(record)
    return records
