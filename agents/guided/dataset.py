"""The imitation methods' data: rollouts labelled by the expert, the model's observation statistics, the replay buffer.

:func:`collect` rolls out episodes in which each decision executes an action chosen from the
expert's label (the expert's own, a noisy one, or the learner's) and records every labelled
decision: the raw observation, the label, the discounted return-to-go of the episode as it was run
(the value fit's target) and, where the executed action was the label, the transition (for an
off-policy replay buffer, :func:`fill_replay_buffer`). When the model has a ``VecNormalize``, its
observation statistics are moved on by the collected observations (:func:`update_normalizer`, each
observation once, as if the training env had seen them), and after pretraining they can be frozen
(:func:`freeze_observation_statistics`) so that RL keeps the statistics the clone was fitted under.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from stable_baselines3.common.running_mean_std import RunningMeanStd

from agents.guided.experts import Expert

FloatArray = npt.NDArray[np.float64]


@dataclass
class Dataset:
    """Decisions labelled by the expert: raw observations, expert actions and what RL needs of them."""

    observations: list[FloatArray] = field(default_factory=list)
    """The env's observations (not normalised)."""
    labels: list[float] = field(default_factory=list)
    """The expert's action at each observation."""
    returns: list[float] = field(default_factory=list)
    """The discounted return-to-go of the rollout from each observation (the value fit's target)."""
    transitions: list[tuple[Any, ...]] = field(default_factory=list)
    """``(obs, next_obs, executed action, reward, terminated, truncated)`` of the expert's own decisions."""

    def __len__(self) -> int:
        return len(self.labels)

    def record(self, observation: Any, label: float, action: float, step: tuple[Any, ...]) -> None:
        """A labelled decision; ``step`` is ``(next_obs, reward, terminated, truncated)`` of executing ``action``."""
        next_observation, reward, terminated, truncated = step
        self.observations.append(np.asarray(observation, dtype=np.float64).copy())
        self.labels.append(label)
        if action == label:
            self.transitions.append(
                (np.asarray(observation).copy(), np.asarray(next_observation).copy(), action, float(reward),
                 bool(terminated), bool(truncated))
            )  # fmt: skip


@dataclass
class _Episode:
    """One rollout of :func:`collect`: its rewards, which of its decisions were labelled, how it ended."""

    rewards: list[float] = field(default_factory=list)
    labelled: list[int] = field(default_factory=list)
    """The step index of each recorded decision."""
    terminated: bool = False
    late: bool = False
    """Whether ``out_of_time()`` cut it short."""


def _run_episode(
    env: gym.Env,
    expert: Expert,
    act: Callable[[FloatArray, float | None], float],
    seed: int,
    spent: Callable[[], bool],
    out_of_time: Callable[[], bool],
    dataset: Dataset,
) -> _Episode:
    """Reset with ``seed`` and run to the episode's end, ``spent()`` (the expert's budget) or ``out_of_time()``."""
    episode = _Episode()
    observation, _ = env.reset(seed=seed)
    expert.start()
    while not spent():
        if out_of_time():
            episode.late = True
            break
        label = expert.label()
        action = float(np.clip(act(observation, label), -1.0, 1.0))
        next_observation, reward, terminated, truncated, _ = env.step(np.array([action], dtype=np.float32))
        if label is not None:
            dataset.record(observation, label, action, (next_observation, reward, terminated, truncated))
            episode.labelled.append(len(episode.rewards))
        episode.rewards.append(float(reward))
        observation = next_observation
        if terminated or truncated:
            episode.terminated = bool(terminated)
            break
    return episode


def returns_to_go(rewards: list[float], gamma: float) -> FloatArray:
    """The discounted sum of the rewards from each step to the end (no bootstrap at the end)."""
    to_go, returns = 0.0, np.zeros(len(rewards))
    for step in range(len(rewards) - 1, -1, -1):
        to_go = rewards[step] + gamma * to_go
        returns[step] = to_go
    return returns


def collect(
    env: gym.Env,
    expert: Expert,
    act: Callable[[FloatArray, float | None], float],
    episodes: int,
    seed: int,
    gamma: float,
    max_queries: int,
    dataset: Dataset,
    out_of_time: Callable[[], bool] = lambda: False,
) -> dict[str, Any]:
    """Roll out ``episodes`` episodes, the executed action ``act(observation, label)``; label every decision.

    Episode ``i`` is reset with the seed ``seed + i``. Decisions the expert cannot label are executed
    but not recorded. Stops early when the expert has answered ``max_queries`` queries in this call, or
    when ``out_of_time()`` (checked at every decision). The return-to-go of a decision sums the rewards
    of the rest of its episode as it was run (no bootstrap at a time-limit truncation, nor where the
    budget cut the episode short). Returns what the rollouts were (episodes run, decisions, how many
    episodes terminated, the expert's queries and time).
    """
    queries_before, seconds_before = expert.queries, expert.seconds

    def spent() -> bool:
        return expert.queries - queries_before >= max_queries

    run, decisions, arrived, late = 0, 0, 0, False
    for index in range(episodes):
        if spent() or late:
            break
        episode = _run_episode(env, expert, act, seed + index, spent, out_of_time, dataset)
        run, decisions, arrived, late = run + 1, decisions + len(episode.rewards), arrived + episode.terminated, episode.late
        returns = returns_to_go(episode.rewards, gamma)
        dataset.returns.extend(float(returns[step]) for step in episode.labelled)
    return {
        "episodes": run,
        "decisions": decisions,
        "terminated": arrived,
        "expert_queries": expert.queries - queries_before,
        "expert_seconds": expert.seconds - seconds_before,
        "out_of_time": late,
    }


class FrozenRunningMeanStd(RunningMeanStd):
    """Observation statistics that RL no longer moves: SB3's ``RunningMeanStd`` with ``update`` a no-op.

    A module-level subclass (``VecNormalize`` checks the type), so that the ``VecNormalize`` holding
    it pickles, saves with the run and loads for evaluation and resume, where it stays frozen.
    """

    def __init__(self, statistics: RunningMeanStd) -> None:
        """Take over the mean, variance and count of ``statistics``."""
        super().__init__(shape=np.shape(statistics.mean))
        self.mean = np.array(statistics.mean, dtype=np.float64)
        self.var = np.array(statistics.var, dtype=np.float64)
        self.count = float(statistics.count)

    def update(self, arr: np.ndarray) -> None:
        """Nothing: the statistics stay those the clone was fitted under."""

    def combine(self, other: RunningMeanStd) -> None:
        """Nothing, as :meth:`update`."""

    def copy(self) -> FrozenRunningMeanStd:
        """A frozen copy."""
        return FrozenRunningMeanStd(self)


def freeze_observation_statistics(model: Any) -> bool:
    """Stop the model's ``VecNormalize`` observation statistics from moving (rewards keep normalising); whether frozen.

    The clone was fitted to inputs normalised by the statistics of the expert's states. RL's first
    rollouts (16 envs of its own states) would outweigh them at once and shift every input the
    clone sees: a clone that scored 0.963 scored 0 under the statistics of the end of its fine-tuning
    run (docs/tuning.md, "Fine-tuning the clone", 2026-12-15).
    """
    normalizer = model.get_vec_normalize_env()
    if normalizer is None or not normalizer.norm_obs or not isinstance(normalizer.obs_rms, RunningMeanStd):
        return False
    normalizer.obs_rms = FrozenRunningMeanStd(normalizer.obs_rms)
    return True


def update_normalizer(model: Any, observations: npt.ArrayLike) -> bool:
    """Move the model's ``VecNormalize`` observation statistics on by ``observations`` (raw); whether it has one."""
    normalizer = model.get_vec_normalize_env()
    if normalizer is None or not normalizer.norm_obs or len(observations) == 0:
        return False
    normalizer.obs_rms.update(np.asarray(observations, dtype=np.float64))
    return True


def observation_statistics(model: Any) -> Any:
    """A copy of the model's ``VecNormalize`` observation statistics (``None`` without them)."""
    normalizer = model.get_vec_normalize_env()
    return None if normalizer is None or not normalizer.norm_obs else normalizer.obs_rms.copy()


def restore_observation_statistics(model: Any, statistics: Any) -> None:
    """Put back statistics taken by :func:`observation_statistics`: a policy is only right under those it was fitted under."""
    normalizer = model.get_vec_normalize_env()
    if statistics is not None and normalizer is not None:
        normalizer.obs_rms = statistics


def fill_replay_buffer(model: Any, dataset: Dataset) -> int:
    """Put the expert's own transitions in an off-policy model's replay buffer, ``n_envs`` at a time; how many."""
    buffer = getattr(model, "replay_buffer", None)
    if buffer is None:
        return 0
    n = model.n_envs
    added = 0
    for start in range(0, len(dataset.transitions) - n + 1, n):
        chunk = dataset.transitions[start : start + n]
        obs, next_obs, actions, rewards, terminated, truncated = (np.asarray(part) for part in zip(*chunk, strict=True))
        done = terminated | truncated
        infos = [{"TimeLimit.truncated": bool(cut and not end)} for cut, end in zip(truncated, terminated, strict=True)]
        buffer.add(obs, next_obs, actions.reshape(n, -1).astype(np.float32), rewards, done, infos)
        added += n
    return added
