"""Aggregate scores the way rliable recommends: median, interquartile mean, bootstrap confidence intervals.

A small, tested implementation of our own (rliable pulls in arch and a pinned SciPy stack; the
statistics needed here are a few lines).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt


def interquartile_mean(values: npt.ArrayLike) -> float:
    """Mean of the middle 50 % of the values (trimming 25 % at each end, fractional weights at the cuts).

    This is rliable's IQM: ``scipy.stats.trim_mean(values, 0.25)`` generalised to sizes that are not
    multiples of four by weighting the two boundary samples.
    """
    x = np.sort(np.asarray(values, dtype=np.float64).reshape(-1))
    n = x.size
    if n == 0:
        return math.nan
    low, high = 0.25 * n, 0.75 * n
    # weight of sample i = length of [i, i+1) intersected with [low, high)
    edges = np.arange(n + 1, dtype=np.float64)
    weights = np.clip(np.minimum(edges[1:], high) - np.maximum(edges[:-1], low), 0.0, None)
    return float(np.sum(weights * x) / np.sum(weights))


def bootstrap_interval(
    values: npt.ArrayLike, statistic: str = "iqm", confidence: float = 0.95, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the median, mean or IQM of ``values``."""
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    if x.size == 0:
        return (math.nan, math.nan)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    functions = {"iqm": interquartile_mean, "median": lambda v: float(np.median(v)), "mean": lambda v: float(np.mean(v))}
    if statistic not in functions:
        raise ValueError(f"statistic must be one of {sorted(functions)}, got {statistic!r}")
    rng = np.random.default_rng(seed)
    samples = rng.choice(x, size=(resamples, x.size), replace=True)
    estimates = np.array([functions[statistic](row) for row in samples])
    alpha = (1.0 - confidence) / 2.0
    return float(np.quantile(estimates, alpha)), float(np.quantile(estimates, 1.0 - alpha))


@dataclass(frozen=True)
class Summary:
    """Aggregate of per-episode (or per-seed) scores; failed episodes count with score 0."""

    count: int
    mean: float
    median: float
    iqm: float
    ci95_low: float
    ci95_high: float
    success_rate: float
    minimum: float
    maximum: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict for JSON."""
        return asdict(self)


def summarize(scores: Sequence[float], successes: Sequence[bool] | None = None, statistic: str = "iqm") -> Summary:
    """Summary of ``scores`` with a 95 % bootstrap interval of ``statistic``."""
    x = np.asarray(scores, dtype=np.float64).reshape(-1)
    if x.size == 0:
        raise ValueError("summarize needs at least one score")
    if not np.all(np.isfinite(x)):
        raise ValueError("scores must be finite (score a failed episode as 0, not NaN)")
    success = np.ones(x.size, dtype=bool) if successes is None else np.asarray(successes, dtype=bool).reshape(-1)
    if success.size != x.size:
        raise ValueError("successes must have one entry per score")
    low, high = bootstrap_interval(x, statistic=statistic)
    return Summary(
        count=int(x.size),
        mean=float(np.mean(x)),
        median=float(np.median(x)),
        iqm=interquartile_mean(x),
        ci95_low=low,
        ci95_high=high,
        success_rate=float(np.mean(success)),
        minimum=float(np.min(x)),
        maximum=float(np.max(x)),
    )
