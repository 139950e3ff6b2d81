r"""Statistics of normalised scores after Agarwal et al. (2021), on NumPy and SciPy only.

This module implements the methods of the ``rliable`` library (R. Agarwal, M. Schwarzer, P. S. Castro,
A. Courville, M. G. Bellemare, "Deep Reinforcement Learning at the Edge of the Statistical Precipice",
NeurIPS 2021): the median, interquartile mean (IQM), mean and optimality gap of run scores, per task
and aggregated over tasks; percentile confidence intervals from a stratified bootstrap over runs;
performance profiles with bootstrap bands; and the probability of improvement of one algorithm over
another. ``rliable`` 1.2 itself needs ``arch < 8``, which does not import beside pandas >= 2.2, so its
definitions (``rliable/metrics.py`` and ``rliable/library.py``) are written again here.

Score layout
------------
Scores are normalised by the optimum (1 is optimal, 0 is a failed episode). One algorithm's scores
on one problem are a mapping ``task -> ndarray[n_runs, n_episodes]``: row ``r`` holds the per-episode
scores of run (training seed) ``r`` on that task's test episodes. A 1-D ``ndarray[n_runs]`` means one
score per run. :class:`ScoreTable` checks and freezes such a mapping. Every function first reduces
each run to **one run score**, the mean (default) or the median of its episodes (the
``episode_statistic`` argument), and then treats the runs as the independent samples. The bootstrap
resamples runs, never episodes: the intervals measure how the result would change with other training
seeds on the same tasks and the same test episodes (rliable's default, ``task_bootstrap=False``).

Aggregates over tasks (rliable's definitions)
---------------------------------------------
With :math:`x_{r,m}` the score of run :math:`r` on task :math:`m` (:math:`M` tasks, :math:`n_m` runs)
and :math:`\bar x_m` the mean over the runs of task :math:`m`:

- ``"iqm"``: ``scipy.stats.trim_mean(pooled, 0.25)`` over the pooled runs x tasks, which drops
  ``int(0.25 N)`` of the :math:`N = \sum_m n_m` values at each end (so at :math:`N < 4` it is the
  plain mean). Pooling weights tasks by their run counts, so the aggregate IQM requires equal run
  counts on every task, as rliable's ``(n_runs, n_tasks)`` matrix does.
- ``"median"``: the median over tasks of :math:`\bar x_m` (for one task this is the mean of its runs;
  the per-task median, :func:`task_estimates`, is the median over runs).
- ``"mean"``: the mean over tasks of :math:`\bar x_m`.
- ``"optimality_gap"``: :math:`\gamma - \frac1M \sum_m \frac1{n_m}\sum_r \min(x_{r,m}, \gamma)` with
  :math:`\gamma = 1` (the optimum); with equal run counts this is rliable's pooled definition.

Per task (:func:`task_estimates`, :func:`task_intervals`) the same names mean the median, the 25 %
trimmed mean, the mean and the optimality gap over that task's runs.

When an interval may be called a confidence interval
----------------------------------------------------
A percentile bootstrap never leaves the range of what it resamples: with :math:`n` runs the interval
of the mean lies in [min, max] of the runs, and it *is* [min, max] whatever the data as soon as the
bootstrap probability :math:`n^{-n}` of drawing the smallest run :math:`n` times reaches
:math:`\alpha/2 = (1 - \text{level})/2` (at 95 %: :math:`3^{-3} = 0.037 \ge 0.025`, so the "95 %
interval" of 3 seeds is their range). Even above that bound the percentile interval of a mean covers
less than its level at small :math:`n`: for normal runs its large-sample coverage is about
:math:`P(|t_{n-1}| < z_{0.975}\sqrt{(n-1)/n})` = 0.75, 0.81, 0.85, 0.90, 0.94 at n = 3, 4, 5, 10, 30.

The rule used here: an :class:`Interval` (or :class:`Profile`) states a confidence level only when
every task has at least :func:`minimum_runs` ``(level)`` runs, which is the larger of
:data:`MIN_RUNS_FOR_CI` (5, the number of seeds issue 26 asks for) and the smallest :math:`n` with
:math:`n^{-n} < (1 - \text{level})/2`. Below that the interval is still computed, but its ``level``
is ``None``, its ``method`` says it is a range of resamples, and its text form says "not a CI". An
``Interval`` that claims a level with too few runs cannot be constructed. The rule is necessary, not
sufficient: at n = 5 a 95 % interval covers roughly 85 % of the time, which is why ``n_runs`` is
carried beside every interval and printed with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.stats

__all__ = [
    "AGGREGATE_METRICS",
    "DEFAULT_LEVEL",
    "DEFAULT_REPS",
    "MIN_RUNS_FOR_CI",
    "TASK_METRICS",
    "Interval",
    "Profile",
    "ScoreTable",
    "aggregate_estimate",
    "aggregate_interval",
    "minimum_runs",
    "performance_profile",
    "probability_of_improvement",
    "probability_of_improvement_estimate",
    "run_scores",
    "task_estimates",
    "task_intervals",
    "task_probabilities_of_improvement",
]

DEFAULT_REPS = 2000
"""Bootstrap replications used unless told otherwise (rliable's default for profiles)."""

DEFAULT_LEVEL = 0.95
"""Confidence level used unless told otherwise."""

MIN_RUNS_FOR_CI = 5
"""Fewest runs per task with which an interval may state a confidence level (see the module docstring)."""

OPTIMAL_SCORE = 1.0
"""The normalised score of the optimum, the threshold of the optimality gap."""

EpisodeStatistic = Literal["mean", "median"]
SeedLike = int | np.random.Generator

_EPISODE_STATISTICS: dict[str, Callable[..., npt.NDArray[np.float64]]] = {"mean": np.mean, "median": np.median}


# ----------------------------------------------------------------------------------------------- layout


@dataclass(frozen=True, eq=False)
class ScoreTable:
    """One algorithm's normalised scores on a problem's tasks: ``task -> ndarray[n_runs, n_episodes]``.

    Parameters
    ----------
    episodes : Mapping[str, ndarray]
        Per task, a float array of shape ``(n_runs, n_episodes)`` (row ``r``: the test-episode scores
        of run ``r``) or ``(n_runs,)`` (one score per run, stored as ``(n_runs, 1)``). Scores must be
        finite; a failed episode is scored 0 by the caller, never dropped or NaN. The arrays are
        copied and made read-only; tasks keep the caller's order.

    Raises
    ------
    ValueError
        If there is no task, a task name is not a non-empty string, an array is not 1-D or 2-D, has
        no run or no episode, or holds a non-finite value.
    """

    episodes: Mapping[str, npt.NDArray[np.float64]] = field()

    def __post_init__(self) -> None:
        if isinstance(self.episodes, ScoreTable):
            raise TypeError("episodes must be a mapping task -> array; pass the ScoreTable itself instead")
        if not isinstance(self.episodes, Mapping) or len(self.episodes) == 0:
            raise ValueError("scores must be a non-empty mapping task -> ndarray[n_runs, n_episodes]")
        frozen: dict[str, npt.NDArray[np.float64]] = {}
        for task, values in self.episodes.items():
            if not isinstance(task, str) or not task:
                raise ValueError(f"scores: task names must be non-empty strings, got {task!r}")
            array = np.array(values, dtype=np.float64, copy=True)
            if array.ndim == 1:
                array = array[:, np.newaxis]
            if array.ndim != 2:
                raise ValueError(
                    f"scores[{task!r}] must have shape (n_runs,) or (n_runs, n_episodes), got shape {array.shape}"
                )
            if array.shape[0] < 1 or array.shape[1] < 1:
                raise ValueError(f"scores[{task!r}] needs at least 1 run and 1 episode, got shape {array.shape}")
            if not np.all(np.isfinite(array)):
                raise ValueError(f"scores[{task!r}] must be finite (score a failed episode 0), got a NaN or inf")
            array.setflags(write=False)
            frozen[task] = array
        object.__setattr__(self, "episodes", MappingProxyType(frozen))

    @classmethod
    def of(cls, scores: ScoreTable | Mapping[str, npt.ArrayLike]) -> ScoreTable:
        """Return ``scores`` itself if it is a ``ScoreTable``, else a checked ``ScoreTable`` of it."""
        return scores if isinstance(scores, ScoreTable) else cls(scores)  # type: ignore[arg-type]

    @property
    def tasks(self) -> tuple[str, ...]:
        """Task names, in the order given."""
        return tuple(self.episodes)

    @property
    def n_runs(self) -> dict[str, int]:
        """Number of runs per task."""
        return {task: int(array.shape[0]) for task, array in self.episodes.items()}

    @property
    def n_episodes(self) -> dict[str, int]:
        """Number of episodes per run, per task."""
        return {task: int(array.shape[1]) for task, array in self.episodes.items()}

    def run_scores(self, episode_statistic: EpisodeStatistic = "mean") -> dict[str, npt.NDArray[np.float64]]:
        """Each run's score, the mean or median over its episodes: ``task -> ndarray[n_runs]``."""
        reduce = _episode_reducer(episode_statistic)
        return {task: np.asarray(reduce(array, axis=1), dtype=np.float64) for task, array in self.episodes.items()}


def run_scores(
    scores: ScoreTable | Mapping[str, npt.ArrayLike], episode_statistic: EpisodeStatistic = "mean"
) -> dict[str, npt.NDArray[np.float64]]:
    """Reduce per-episode scores to one score per run.

    Parameters
    ----------
    scores : ScoreTable or Mapping[str, array_like]
        ``task -> ndarray[n_runs, n_episodes]`` (or ``ndarray[n_runs]``), see :class:`ScoreTable`.
    episode_statistic : {"mean", "median"}
        How a run's episodes are reduced to its score.

    Returns
    -------
    dict[str, ndarray]
        ``task -> ndarray[n_runs]``.
    """
    return ScoreTable.of(scores).run_scores(episode_statistic)


# ----------------------------------------------------------------------------------------------- intervals


def minimum_runs(level: float) -> int:
    r"""Fewest runs per task with which a percentile-bootstrap interval may claim ``level``.

    The larger of :data:`MIN_RUNS_FOR_CI` and the smallest :math:`n` with :math:`n^{-n} < (1 - \text{level})/2`;
    below the latter the percentile interval of a mean of :math:`n` runs is [min, max] whatever the
    data (see the module docstring).

    Parameters
    ----------
    level : float
        Confidence level in (0, 1).

    Returns
    -------
    int
        The minimum number of runs.
    """
    _check_level(level)
    half_alpha = (1.0 - level) / 2.0
    n = 2
    # n ** -n falls faster than geometrically, so this loop ends after a handful of steps for any level
    while n * math.log(n) <= -math.log(half_alpha):
        n += 1
    return max(MIN_RUNS_FOR_CI, n)


@dataclass(frozen=True)
class Interval:
    """A point estimate with its percentile-bootstrap interval and the number of runs behind it.

    Attributes
    ----------
    estimate : float
        The statistic on the observed runs.
    low, high : float
        The interval's ends: the ``(1 - requested_level) / 2`` and ``(1 + requested_level) / 2``
        quantiles of the bootstrap estimates.
    level : float or None
        The confidence level the interval may claim, or ``None`` when there are fewer than
        :func:`minimum_runs` runs per task: then it is a range of resamples and not a confidence interval.
    n_runs : int
        Runs per task behind the interval (the smallest count over the tasks, and over both algorithms
        for a probability of improvement).
    method : str
        How the interval was made, e.g. ``"stratified percentile bootstrap"``.
    n_tasks : int
        Number of tasks the runs were resampled within.
    requested_level : float
        The level whose quantiles were taken.
    reps : int
        Bootstrap replications.

    Raises
    ------
    ValueError
        If ``level`` is given with fewer than ``minimum_runs(level)`` runs, or disagrees with
        ``requested_level``, or ``low > high``.
    """

    estimate: float
    low: float
    high: float
    level: float | None
    n_runs: int
    method: str
    n_tasks: int = 1
    requested_level: float = DEFAULT_LEVEL
    reps: int = DEFAULT_REPS

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ValueError(f"Interval: low must not exceed high, got [{self.low}, {self.high}]")
        if self.level is not None:
            if self.level != self.requested_level:
                raise ValueError(f"Interval: level {self.level} differs from requested_level {self.requested_level}")
            needed = minimum_runs(self.level)
            if self.n_runs < needed:
                raise ValueError(
                    f"Interval: a {_percent(self.level)} interval needs n_runs >= {needed} per task, got {self.n_runs}; "
                    "pass level=None (a range of resamples, not a confidence interval)"
                )

    @property
    def is_confidence_interval(self) -> bool:
        """Whether the interval may be called a confidence interval at ``level``."""
        return self.level is not None

    @property
    def label(self) -> str:
        """What the interval is, with n: ``"95 % CI, n = 10 runs"`` or ``"bootstrap range, n = 3 runs: not a CI"``."""
        runs = f"n = {self.n_runs} run{'s' if self.n_runs != 1 else ''}" + (
            f" x {self.n_tasks} tasks" if self.n_tasks > 1 else ""
        )
        if self.level is None:
            return f"bootstrap range, {runs}: not a CI"
        return f"{_percent(self.level)} CI, {runs}"

    def __str__(self) -> str:
        return f"{self.estimate:.4f} [{self.low:.4f}, {self.high:.4f}] ({self.label})"

    def to_dict(self) -> dict[str, float | int | str | None]:
        """Plain JSON-ready fields (``level`` is ``None`` when the interval is not a confidence interval)."""
        return {
            "estimate": self.estimate,
            "low": self.low,
            "high": self.high,
            "level": self.level,
            "n_runs": self.n_runs,
            "n_tasks": self.n_tasks,
            "method": self.method,
            "requested_level": self.requested_level,
            "reps": self.reps,
        }


@dataclass(frozen=True, eq=False)
class Profile:
    """A performance profile: the fraction of runs scoring above each threshold, with bootstrap bands.

    Attributes
    ----------
    taus : ndarray
        Thresholds, shape ``(K,)``.
    fraction : ndarray
        Per threshold, the fraction of runs with score strictly above it (averaged over tasks).
    low, high : ndarray
        Pointwise percentile-bootstrap band.
    level : float or None
        The confidence level the band may claim, ``None`` below :func:`minimum_runs` runs per task.
    n_runs : int
        Runs per task (the smallest count over tasks).
    n_tasks : int
        Number of tasks.
    method : str
        How the band was made.
    requested_level : float
        The level whose quantiles were taken.
    reps : int
        Bootstrap replications.
    """

    taus: npt.NDArray[np.float64]
    fraction: npt.NDArray[np.float64]
    low: npt.NDArray[np.float64]
    high: npt.NDArray[np.float64]
    level: float | None
    n_runs: int
    n_tasks: int
    method: str
    requested_level: float
    reps: int

    def __post_init__(self) -> None:
        if self.level is not None and self.n_runs < minimum_runs(self.level):
            raise ValueError(
                f"Profile: a {_percent(self.level)} band needs n_runs >= {minimum_runs(self.level)} per task, "
                f"got {self.n_runs}"
            )
        for name in ("taus", "fraction", "low", "high"):
            array = np.array(getattr(self, name), dtype=np.float64, copy=True)
            array.setflags(write=False)
            object.__setattr__(self, name, array)


# ----------------------------------------------------------------------------------------------- metrics
#
# A metric maps a list of per-task arrays of shape (reps, n_runs_of_task) to one value per replication,
# shape (reps,). The point estimate is the metric on the observed runs (reps = 1).

TaskBatch = Sequence[npt.NDArray[np.float64]]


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


# ----------------------------------------------------------------------------------------------- profiles


def performance_profile(
    scores: ScoreTable | Mapping[str, npt.ArrayLike],
    taus: npt.ArrayLike,
    *,
    level: float = DEFAULT_LEVEL,
    reps: int = DEFAULT_REPS,
    seed: SeedLike = 0,
    episode_statistic: EpisodeStatistic = "mean",
) -> Profile:
    r"""Run-score distribution :math:`\hat F(\tau) = \frac1M\sum_m \frac1{n_m}\sum_r [x_{r,m} > \tau]` with bands.

    With equal run counts this is rliable's ``create_performance_profile`` with
    ``use_score_distribution=True``: the fraction of all runs x tasks scoring strictly above
    :math:`\tau`. The band is the pointwise stratified percentile bootstrap.

    Parameters
    ----------
    scores : ScoreTable or Mapping[str, array_like]
        ``task -> ndarray[n_runs, n_episodes]``, see :class:`ScoreTable`.
    taus : array_like
        Thresholds, a non-empty 1-D finite array (e.g. ``np.linspace(0, 1, 101)``).
    level, reps, seed, episode_statistic
        As for :func:`aggregate_interval`.

    Returns
    -------
    Profile
        The profile and its band, with ``level=None`` below ``minimum_runs(level)`` runs per task.
    """
    runs = run_scores(scores, episode_statistic)
    thresholds = np.array(taus, dtype=np.float64, copy=True)
    if thresholds.ndim != 1 or thresholds.size == 0 or not np.all(np.isfinite(thresholds)):
        raise ValueError(f"taus must be a non-empty 1-D array of finite thresholds, got shape {thresholds.shape}")
    _check_level(level)
    rng = _generator(seed)

    def fraction_above(batch: TaskBatch) -> npt.NDArray[np.float64]:
        # (reps, K): per threshold, the mean over tasks of the fraction of that task's runs above it
        per_task = [np.mean(runs_[:, :, np.newaxis] > thresholds, axis=1) for runs_ in batch]
        return np.mean(np.stack(per_task, axis=0), axis=0)

    fraction = fraction_above([values[np.newaxis, :] for values in runs.values()])[0]
    replicates = fraction_above(_resample(runs.values(), reps, rng))
    half_alpha = (1.0 - level) / 2.0
    low, high = np.quantile(replicates, [half_alpha, 1.0 - half_alpha], axis=0)
    n_runs = min(len(v) for v in runs.values())
    claimed = level if n_runs >= minimum_runs(level) else None
    return Profile(
        taus=thresholds,
        fraction=fraction,
        low=low,
        high=high,
        level=claimed,
        n_runs=n_runs,
        n_tasks=len(runs),
        method=_method_name(claimed, stratified=len(runs) > 1),
        requested_level=level,
        reps=reps,
    )


# ----------------------------------------------------------------------------------------------- improvement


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
        raise ValueError(
            f"scores_x and scores_y must have the same tasks, got {sorted(runs_x)} and {sorted(runs_y)}"
        )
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


# ----------------------------------------------------------------------------------------------- helpers


def _resample(
    tasks: Iterable[npt.NDArray[np.float64]], reps: int, rng: np.random.Generator
) -> list[npt.NDArray[np.float64]]:
    """Per task, ``reps`` resamples of its runs with replacement: a list of ``(reps, n_runs)`` arrays."""
    _check_reps(reps)
    return [values[rng.integers(0, len(values), size=(reps, len(values)))] for values in tasks]


def _interval(
    estimate: float, replicates: npt.NDArray[np.float64], level: float, n_runs: int, n_tasks: int, reps: int
) -> Interval:
    half_alpha = (1.0 - level) / 2.0
    low, high = (float(q) for q in np.quantile(replicates, [half_alpha, 1.0 - half_alpha]))
    claimed = level if n_runs >= minimum_runs(level) else None
    return Interval(
        estimate=estimate,
        low=low,
        high=high,
        level=claimed,
        n_runs=n_runs,
        method=_method_name(claimed, stratified=n_tasks > 1),
        n_tasks=n_tasks,
        requested_level=level,
        reps=reps,
    )


def _method_name(claimed: float | None, *, stratified: bool) -> str:
    name = ("stratified " if stratified else "") + "percentile bootstrap"
    if claimed is None:
        return f"{name} (too few runs: a range of resamples, not a confidence interval)"
    return name


def _percent(level: float) -> str:
    return f"{100.0 * level:g} %"


def _check_level(level: float) -> None:
    if isinstance(level, bool) or not isinstance(level, int | float) or not 0.0 < float(level) < 1.0:
        raise ValueError(f"level must be a confidence level in the open interval (0, 1), got {level!r}")


def _check_reps(reps: int) -> None:
    if isinstance(reps, bool) or not isinstance(reps, int | np.integer) or reps < 1:
        raise ValueError(f"reps must be an integer >= 1 (bootstrap replications), got {reps!r}")


def _generator(seed: SeedLike) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0 or a numpy.random.Generator, got {seed!r}")
    return np.random.default_rng(int(seed))


def _episode_reducer(episode_statistic: str) -> Callable[..., npt.NDArray[np.float64]]:
    return _lookup(_EPISODE_STATISTICS, episode_statistic, "episode_statistic")


def _lookup(table: Mapping[str, Callable[..., Any]], name: str, parameter: str) -> Callable[..., Any]:
    if name not in table:
        raise ValueError(f"{parameter} must be one of {sorted(table)}, got {name!r}")
    return table[name]
