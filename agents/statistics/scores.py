"""The score layout: one algorithm's normalised scores per task and run, and each run reduced to one score."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

EpisodeStatistic = Literal["mean", "median"]

_EPISODE_STATISTICS: dict[str, Callable[..., npt.NDArray[np.float64]]] = {"mean": np.mean, "median": np.median}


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


def _episode_reducer(episode_statistic: str) -> Callable[..., npt.NDArray[np.float64]]:
    return _lookup(_EPISODE_STATISTICS, episode_statistic, "episode_statistic")


def _lookup(table: Mapping[str, Callable[..., Any]], name: str, parameter: str) -> Callable[..., Any]:
    if name not in table:
        raise ValueError(f"{parameter} must be one of {sorted(table)}, got {name!r}")
    return table[name]
