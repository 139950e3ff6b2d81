"""Percentile-bootstrap intervals: when they may claim a confidence level, the resampling of runs, the checks."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

DEFAULT_REPS = 2000
"""Bootstrap replications used unless told otherwise (rliable's default for profiles)."""

DEFAULT_LEVEL = 0.95
"""Confidence level used unless told otherwise."""

MIN_RUNS_FOR_CI = 5
"""Fewest runs per task with which an interval may state a confidence level (see the module docstring)."""

SeedLike = int | np.random.Generator
TaskBatch = Sequence[npt.NDArray[np.float64]]
"""Per task, an array ``(reps, n_runs_of_task)`` of resampled (or, with ``reps = 1``, observed) run scores."""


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


def _resample(tasks: Iterable[npt.NDArray[np.float64]], reps: int, rng: np.random.Generator) -> list[npt.NDArray[np.float64]]:
    """Per task, ``reps`` resamples of its runs with replacement: a list of ``(reps, n_runs)`` arrays."""
    _check_reps(reps)
    return [values[rng.integers(0, len(values), size=(reps, len(values)))] for values in tasks]


def _interval(
    estimate: float, replicates: npt.NDArray[np.float64], level: float, n_runs: int, n_tasks: int, reps: int
) -> Interval:
    low, high, claimed = _percentile_band(replicates, level, n_runs)
    return Interval(
        estimate=estimate,
        low=float(low),
        high=float(high),
        level=claimed,
        n_runs=n_runs,
        method=_method_name(claimed, stratified=n_tasks > 1),
        n_tasks=n_tasks,
        requested_level=level,
        reps=reps,
    )


def _percentile_band(
    replicates: npt.NDArray[np.float64], level: float, n_runs: int, axis: int | None = None
) -> tuple[Any, Any, float | None]:
    """The ``(1 -/+ level)/2`` quantiles of ``replicates`` (along ``axis``) and the level they may claim."""
    half_alpha = (1.0 - level) / 2.0
    low, high = np.quantile(replicates, [half_alpha, 1.0 - half_alpha], axis=axis)
    return low, high, level if n_runs >= minimum_runs(level) else None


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
