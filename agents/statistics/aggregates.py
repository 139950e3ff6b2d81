"""Estimates over a problem's tasks and per task (rliable's metrics), as points and with bootstrap intervals."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np
import numpy.typing as npt
import scipy.stats

from agents.statistics.bootstrap import (
    DEFAULT_LEVEL,
    DEFAULT_REPS,
    Interval,
    SeedLike,
    TaskBatch,
    _check_level,
    _generator,
    _interval,
    _resample,
)
from agents.statistics.scores import EpisodeStatistic, ScoreTable, _lookup, run_scores

OPTIMAL_SCORE = 1.0
"""The normalised score of the optimum, the threshold of the optimality gap."""


# A metric maps a list of per-task arrays of shape (reps, n_runs_of_task) to one value per replication,
# shape (reps,). The point estimate is the metric on the observed runs (reps = 1).


def _task_means(batch: TaskBatch) -> npt.NDArray[np.float64]:
    return np.stack([runs.mean(axis=1) for runs in batch], axis=1)  # (reps, n_tasks)


def _aggregate_iqm(batch: TaskBatch) -> npt.NDArray[np.float64]:
    counts = {runs.shape[1] for runs in batch}
    if len(counts) > 1:
        raise ValueError(
            f"scores: the aggregate IQM pools runs x tasks and needs the same n_runs on every task, got {sorted(counts)}"
        )
    return np.asarray(scipy.stats.trim_mean(np.concatenate(batch, axis=1), 0.25, axis=1), dtype=np.float64)


def _aggregate_optimality_gap(batch: TaskBatch) -> npt.NDArray[np.float64]:
    clipped = [np.minimum(runs, OPTIMAL_SCORE) for runs in batch]
    return OPTIMAL_SCORE - _task_means(clipped).mean(axis=1)


AGGREGATE_METRICS: Mapping[str, Callable[[TaskBatch], npt.NDArray[np.float64]]] = MappingProxyType(
    {
        "iqm": _aggregate_iqm,
        "median": lambda batch: np.median(_task_means(batch), axis=1),
        "mean": lambda batch: _task_means(batch).mean(axis=1),
        "optimality_gap": _aggregate_optimality_gap,
    }
)
"""Aggregates over a problem's tasks, by name (rliable's ``aggregate_*``; see the module docstring)."""

TASK_METRICS: Mapping[str, Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]] = MappingProxyType(
    {
        "iqm": lambda runs: np.asarray(scipy.stats.trim_mean(runs, 0.25, axis=1), dtype=np.float64),
        "median": lambda runs: np.median(runs, axis=1),
        "mean": lambda runs: runs.mean(axis=1),
        "optimality_gap": lambda runs: OPTIMAL_SCORE - np.minimum(runs, OPTIMAL_SCORE).mean(axis=1),
    }
)
"""Statistics over one task's runs, by name: each maps ``(reps, n_runs)`` to ``(reps,)``."""


def aggregate_estimate(
    scores: ScoreTable | Mapping[str, npt.ArrayLike], metric: str = "iqm", *, episode_statistic: EpisodeStatistic = "mean"
) -> float:
    """Aggregate ``metric`` over all tasks of ``scores`` (rliable's point estimate).

    Parameters
    ----------
    scores : ScoreTable or Mapping[str, array_like]
        ``task -> ndarray[n_runs, n_episodes]``, see :class:`ScoreTable`.
    metric : {"iqm", "median", "mean", "optimality_gap"}
        See :data:`AGGREGATE_METRICS`.
    episode_statistic : {"mean", "median"}
        How a run's episodes are reduced to its score.

    Returns
    -------
    float
        The aggregate.
    """
    function = _lookup(AGGREGATE_METRICS, metric, "metric")
    runs = run_scores(scores, episode_statistic)
    return float(function([values[np.newaxis, :] for values in runs.values()])[0])


def task_estimates(
    scores: ScoreTable | Mapping[str, npt.ArrayLike], metric: str = "iqm", *, episode_statistic: EpisodeStatistic = "mean"
) -> dict[str, float]:
    """``metric`` over each task's runs separately.

    Parameters
    ----------
    scores : ScoreTable or Mapping[str, array_like]
        ``task -> ndarray[n_runs, n_episodes]``, see :class:`ScoreTable`.
    metric : {"iqm", "median", "mean", "optimality_gap"}
        See :data:`TASK_METRICS`.
    episode_statistic : {"mean", "median"}
        How a run's episodes are reduced to its score.

    Returns
    -------
    dict[str, float]
        ``task -> estimate``.
    """
    function = _lookup(TASK_METRICS, metric, "metric")
    runs = run_scores(scores, episode_statistic)
    return {task: float(function(values[np.newaxis, :])[0]) for task, values in runs.items()}


def aggregate_interval(
    scores: ScoreTable | Mapping[str, npt.ArrayLike],
    metric: str = "iqm",
    *,
    level: float = DEFAULT_LEVEL,
    reps: int = DEFAULT_REPS,
    seed: SeedLike = 0,
    episode_statistic: EpisodeStatistic = "mean",
) -> Interval:
    """Aggregate ``metric`` over the tasks with a stratified percentile-bootstrap interval.

    Each replication draws, independently for every task, ``n_runs`` of that task's runs with
    replacement (stratified: a resample never moves a run from one task to another), computes the
    aggregate, and the interval's ends are the ``(1 - level)/2`` and ``(1 + level)/2`` quantiles of the
    ``reps`` aggregates (rliable's ``get_interval_estimates(..., method="percentile")``).

    Parameters
    ----------
    scores : ScoreTable or Mapping[str, array_like]
        ``task -> ndarray[n_runs, n_episodes]``, see :class:`ScoreTable`.
    metric : {"iqm", "median", "mean", "optimality_gap"}
        See :data:`AGGREGATE_METRICS`.
    level : float
        Confidence level in (0, 1).
    reps : int
        Bootstrap replications, >= 1.
    seed : int or numpy.random.Generator
        Seed of (or the) generator for the resampling; the same seed gives the same interval.
    episode_statistic : {"mean", "median"}
        How a run's episodes are reduced to its score.

    Returns
    -------
    Interval
        With ``level=None`` when some task has fewer than ``minimum_runs(level)`` runs.
    """
    function = _lookup(AGGREGATE_METRICS, metric, "metric")
    runs = run_scores(scores, episode_statistic)
    _check_level(level)
    rng = _generator(seed)
    estimate = float(function([values[np.newaxis, :] for values in runs.values()])[0])
    replicates = function(_resample(runs.values(), reps, rng))
    return _interval(estimate, replicates, level, min(len(v) for v in runs.values()), len(runs), reps)


def task_intervals(
    scores: ScoreTable | Mapping[str, npt.ArrayLike],
    metric: str = "iqm",
    *,
    level: float = DEFAULT_LEVEL,
    reps: int = DEFAULT_REPS,
    seed: SeedLike = 0,
    episode_statistic: EpisodeStatistic = "mean",
) -> dict[str, Interval]:
    """``metric`` over each task's runs with a percentile-bootstrap interval per task.

    Parameters are those of :func:`aggregate_interval`, with ``metric`` taken from :data:`TASK_METRICS`.
    One generator made from ``seed`` serves the tasks in their order.

    Returns
    -------
    dict[str, Interval]
        ``task -> Interval``.
    """
    function = _lookup(TASK_METRICS, metric, "metric")
    runs = run_scores(scores, episode_statistic)
    _check_level(level)
    rng = _generator(seed)
    intervals = {}
    for task, values in runs.items():
        estimate = float(function(values[np.newaxis, :])[0])
        replicates = function(_resample([values], reps, rng)[0])
        intervals[task] = _interval(estimate, replicates, level, len(values), 1, reps)
    return intervals
