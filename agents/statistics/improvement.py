"""The probability of improvement of one algorithm over another, per task and averaged, with its interval."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from agents.statistics.bootstrap import (
    DEFAULT_LEVEL,
    DEFAULT_REPS,
    Interval,
    SeedLike,
    _check_level,
    _check_reps,
    _generator,
    _interval,
    _resample,
)
from agents.statistics.scores import EpisodeStatistic, ScoreTable, run_scores


def _improvement(x: npt.NDArray[np.float64], y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Mann-Whitney ``U / (n m)`` of ``x`` over ``y`` per replication; ``x``: (reps, n), ``y``: (reps, m)."""
    greater = np.mean(x[:, :, np.newaxis] > y[:, np.newaxis, :], axis=(1, 2))
    ties = np.mean(x[:, :, np.newaxis] == y[:, np.newaxis, :], axis=(1, 2))
    return greater + 0.5 * ties


def _paired_runs(
    scores_x: ScoreTable | Mapping[str, npt.ArrayLike],
    scores_y: ScoreTable | Mapping[str, npt.ArrayLike],
    episode_statistic: EpisodeStatistic,
) -> tuple[dict[str, npt.NDArray[np.float64]], dict[str, npt.NDArray[np.float64]]]:
    runs_x = run_scores(scores_x, episode_statistic)
    runs_y = run_scores(scores_y, episode_statistic)
    if set(runs_x) != set(runs_y):
        raise ValueError(f"scores_x and scores_y must have the same tasks, got {sorted(runs_x)} and {sorted(runs_y)}")
    return runs_x, {task: runs_y[task] for task in runs_x}


def task_probabilities_of_improvement(
    scores_x: ScoreTable | Mapping[str, npt.ArrayLike],
    scores_y: ScoreTable | Mapping[str, npt.ArrayLike],
    *,
    episode_statistic: EpisodeStatistic = "mean",
) -> dict[str, float]:
    r"""Per task, :math:`P(X > Y) = U / (n m)`: the chance that a run of X beats a run of Y, ties counting one half.

    :math:`U = \sum_{i,j} ([x_i > y_j] + \tfrac12 [x_i = y_j])` is the Mann-Whitney statistic of X
    (``scipy.stats.mannwhitneyu(x, y).statistic``), :math:`n` and :math:`m` the run counts.

    Parameters
    ----------
    scores_x, scores_y : ScoreTable or Mapping[str, array_like]
        The two algorithms' scores on the same tasks; the run counts may differ.
    episode_statistic : {"mean", "median"}
        How a run's episodes are reduced to its score.

    Returns
    -------
    dict[str, float]
        ``task -> P(X > Y)``.
    """
    runs_x, runs_y = _paired_runs(scores_x, scores_y, episode_statistic)
    return {task: float(_improvement(runs_x[task][np.newaxis, :], runs_y[task][np.newaxis, :])[0]) for task in runs_x}


def probability_of_improvement_estimate(
    scores_x: ScoreTable | Mapping[str, npt.ArrayLike],
    scores_y: ScoreTable | Mapping[str, npt.ArrayLike],
    *,
    episode_statistic: EpisodeStatistic = "mean",
) -> float:
    """:math:`P(X > Y)` averaged over tasks (rliable's ``probability_of_improvement``), without interval."""
    per_task = task_probabilities_of_improvement(scores_x, scores_y, episode_statistic=episode_statistic)
    return float(np.mean(list(per_task.values())))


def probability_of_improvement(
    scores_x: ScoreTable | Mapping[str, npt.ArrayLike],
    scores_y: ScoreTable | Mapping[str, npt.ArrayLike],
    *,
    level: float = DEFAULT_LEVEL,
    reps: int = DEFAULT_REPS,
    seed: SeedLike = 0,
    episode_statistic: EpisodeStatistic = "mean",
) -> Interval:
    """Average probability of improvement of X over Y with a stratified, independent bootstrap interval.

    The estimate is the mean over tasks of :func:`task_probabilities_of_improvement`. Each replication
    resamples, for every task, the runs of X and the runs of Y independently with replacement
    (rliable's ``StratifiedIndependentBootstrap``). For one task pass one-task mappings.

    Parameters
    ----------
    scores_x, scores_y : ScoreTable or Mapping[str, array_like]
        The two algorithms' scores on the same tasks; the run counts may differ.
    level, reps, seed, episode_statistic
        As for :func:`aggregate_interval`.

    Returns
    -------
    Interval
        ``n_runs`` is the smallest run count over the tasks and both algorithms.
    """
    runs_x, runs_y = _paired_runs(scores_x, scores_y, episode_statistic)
    _check_level(level)
    rng = _generator(seed)
    _check_reps(reps)
    per_task_estimates = []
    per_task_replicates = []
    for task in runs_x:
        x, y = runs_x[task], runs_y[task]
        per_task_estimates.append(_improvement(x[np.newaxis, :], y[np.newaxis, :])[0])
        resampled_x, resampled_y = _resample([x, y], reps, rng)
        per_task_replicates.append(_improvement(resampled_x, resampled_y))
    estimate = float(np.mean(per_task_estimates))
    replicates = np.mean(np.stack(per_task_replicates, axis=0), axis=0)
    n_runs = min(min(len(v) for v in runs_x.values()), min(len(v) for v in runs_y.values()))
    return _interval(estimate, replicates, level, n_runs, len(runs_x), reps)
