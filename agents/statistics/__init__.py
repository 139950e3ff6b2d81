r"""Statistics of normalised scores after Agarwal et al. (2021), on NumPy and SciPy only.

This package implements the methods of the ``rliable`` library (R. Agarwal, M. Schwarzer, P. S. Castro,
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

from agents.statistics.aggregates import (
    AGGREGATE_METRICS,
    OPTIMAL_SCORE,
    TASK_METRICS,
    aggregate_estimate,
    aggregate_interval,
    task_estimates,
    task_intervals,
)
from agents.statistics.bootstrap import DEFAULT_LEVEL, DEFAULT_REPS, MIN_RUNS_FOR_CI, Interval, minimum_runs
from agents.statistics.improvement import (
    probability_of_improvement,
    probability_of_improvement_estimate,
    task_probabilities_of_improvement,
)
from agents.statistics.profiles import Profile, performance_profile
from agents.statistics.scores import ScoreTable, run_scores

__all__ = [
    "AGGREGATE_METRICS",
    "DEFAULT_LEVEL",
    "DEFAULT_REPS",
    "MIN_RUNS_FOR_CI",
    "OPTIMAL_SCORE",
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
