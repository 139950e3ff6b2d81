"""Performance profiles: the fraction of runs scoring above each threshold, with bootstrap bands."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from agents.statistics.bootstrap import (
    DEFAULT_LEVEL,
    DEFAULT_REPS,
    SeedLike,
    TaskBatch,
    _check_level,
    _generator,
    _method_name,
    _percent,
    _percentile_band,
    _resample,
    minimum_runs,
)
from agents.statistics.scores import EpisodeStatistic, ScoreTable, run_scores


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
    n_runs = min(len(v) for v in runs.values())
    low, high, claimed = _percentile_band(replicates, level, n_runs, axis=0)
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
