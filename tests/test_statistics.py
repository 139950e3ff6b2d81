"""Tests of agents/statistics/: rliable's methods against values worked out by hand, against scipy,
and the properties a percentile bootstrap must have."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats
from numpy.testing import assert_allclose, assert_array_equal

from agents import statistics as st

# Three tasks of four runs each (one score per run), used for the hand-computed aggregates.
#   A = 0.1 0.9 0.5 0.3   sorted 0.1 0.3 0.5 0.9   mean 1.8/4 = 0.45   median (0.3+0.5)/2 = 0.40
#   B = 0.7 0.2 1.0 0.6   sorted 0.2 0.6 0.7 1.0   mean 2.5/4 = 0.625  median (0.6+0.7)/2 = 0.65
#   C = 0.0 0.0 0.4 0.4   sorted 0.0 0.0 0.4 0.4   mean 0.8/4 = 0.20   median (0.0+0.4)/2 = 0.20
THREE_TASKS = {
    "A": [0.1, 0.9, 0.5, 0.3],
    "B": [0.7, 0.2, 1.0, 0.6],
    "C": [0.0, 0.0, 0.4, 0.4],
}


# ----------------------------------------------------------------------------------------------- layout


def test_run_score_is_the_mean_or_the_median_of_its_episodes() -> None:
    episodes = {"T": [[1.0, 0.0, 1.0, 1.0], [0.5, 0.5, 0.5, 0.5], [0.2, 0.4, 0.9, 0.9]]}
    # means: 3/4 = 0.75; 0.5; (0.2+0.4+0.9+0.9)/4 = 2.4/4 = 0.6
    assert_allclose(st.run_scores(episodes)["T"], [0.75, 0.5, 0.6], rtol=0, atol=1e-15)
    # medians: sorted 0 1 1 1 -> (1+1)/2 = 1; 0.5; sorted 0.2 0.4 0.9 0.9 -> (0.4+0.9)/2 = 0.65
    assert_allclose(st.run_scores(episodes, "median")["T"], [1.0, 0.5, 0.65], rtol=0, atol=1e-15)
    # the aggregate mean then sees run scores, not episodes: (0.75+0.5+0.6)/3 = 1.85/3
    assert st.aggregate_estimate(episodes, "mean") == pytest.approx(1.85 / 3, abs=1e-15)
    assert st.aggregate_estimate(episodes, "mean", episode_statistic="median") == pytest.approx(2.15 / 3, abs=1e-15)


def test_score_table_layout_is_checked_copied_and_frozen() -> None:
    source = np.array([[0.5, 0.7], [0.1, 0.3]])
    table = st.ScoreTable({"T": source, "U": [0.2, 0.4, 0.6]})
    assert table.tasks == ("T", "U")
    assert table.n_runs == {"T": 2, "U": 3}
    assert table.n_episodes == {"T": 2, "U": 1}
    assert table.episodes["U"].shape == (3, 1)  # runs only: one score per run
    source[0, 0] = 99.0  # the caller's array is copied
    assert table.episodes["T"][0, 0] == 0.5
    assert not table.episodes["T"].flags.writeable
    with pytest.raises(TypeError):
        table.episodes["V"] = np.zeros(2)  # type: ignore[index]
    assert st.ScoreTable.of(table) is table


@pytest.mark.parametrize(
    ("scores", "match"),
    [
        ({}, "non-empty mapping"),
        ({"T": [0.1, np.nan]}, r"scores\['T'\] must be finite"),
        ({"T": [0.1, np.inf]}, r"scores\['T'\] must be finite"),
        ({"T": np.zeros((2, 2, 2))}, r"shape \(n_runs,\) or \(n_runs, n_episodes\)"),
        ({"T": np.zeros((0, 3))}, "at least 1 run and 1 episode"),
        ({"": [0.1]}, "task names must be non-empty strings"),
    ],
)
def test_bad_scores_are_refused_with_one_clear_message(scores: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        st.ScoreTable(scores)


def test_bad_arguments_name_the_parameter_and_its_range() -> None:
    scores = {"T": [0.1, 0.2, 0.3, 0.4, 0.5]}
    with pytest.raises(ValueError, match=r"level must be .* \(0, 1\), got 1.5"):
        st.aggregate_interval(scores, level=1.5)
    with pytest.raises(ValueError, match=r"level must be .* \(0, 1\)"):
        st.minimum_runs(0.0)
    with pytest.raises(ValueError, match=r"reps must be an integer >= 1 \(bootstrap replications\), got 0"):
        st.task_intervals(scores, reps=0)
    with pytest.raises(ValueError, match=r"metric must be one of .*'iqm'.* got 'max'"):
        st.aggregate_estimate(scores, "max")
    with pytest.raises(ValueError, match=r"episode_statistic must be one of \['mean', 'median'\], got 'max'"):
        st.run_scores(scores, "max")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        st.aggregate_interval(scores, seed=-1)
    with pytest.raises(ValueError, match="taus must be a non-empty 1-D array"):
        st.performance_profile(scores, [[0.1, 0.2]])
    with pytest.raises(ValueError, match="scores_x and scores_y must have the same tasks"):
        st.probability_of_improvement(scores, {"U": [0.1, 0.2]})
    with pytest.raises(ValueError, match=r"same n_runs on every task, got \[2, 3\]"):
        st.aggregate_estimate({"T": [0.1, 0.2], "U": [0.1, 0.2, 0.3]}, "iqm")


# ----------------------------------------------------------------------------------------------- point estimates


def test_aggregates_over_tasks_match_hand_computation() -> None:
    # IQM pools the 12 runs: sorted 0 0 0.1 0.2 0.3 0.4 0.4 0.5 0.6 0.7 0.9 1.0; int(0.25*12) = 3 cut at
    # each end leaves 0.2 0.3 0.4 0.4 0.5 0.6, sum 2.4, IQM 2.4/6 = 0.4
    assert st.aggregate_estimate(THREE_TASKS, "iqm") == pytest.approx(0.4, abs=1e-15)
    # median over tasks of the task means 0.45, 0.625, 0.20 -> 0.45 (the median of all 12 runs is 0.4)
    assert st.aggregate_estimate(THREE_TASKS, "median") == pytest.approx(0.45, abs=1e-15)
    # mean of the task means (0.45+0.625+0.20)/3 = 1.275/3 = 0.425
    assert st.aggregate_estimate(THREE_TASKS, "mean") == pytest.approx(0.425, abs=1e-15)
    # optimality gap: no score above 1, so 1 - 0.425 = 0.575
    assert st.aggregate_estimate(THREE_TASKS, "optimality_gap") == pytest.approx(0.575, abs=1e-15)


def test_per_task_estimates_match_hand_computation() -> None:
    # per task the median is over runs (see the comment at THREE_TASKS)
    assert st.task_estimates(THREE_TASKS, "median") == pytest.approx({"A": 0.40, "B": 0.65, "C": 0.20}, abs=1e-15)
    # IQM of 4 runs: int(0.25*4) = 1 cut at each end: A (0.3+0.5)/2, B (0.6+0.7)/2, C (0+0.4)/2
    assert st.task_estimates(THREE_TASKS, "iqm") == pytest.approx({"A": 0.40, "B": 0.65, "C": 0.20}, abs=1e-15)
    assert st.task_estimates(THREE_TASKS, "mean") == pytest.approx({"A": 0.45, "B": 0.625, "C": 0.20}, abs=1e-15)
    # IQM of six runs 0 1 2 3 4 10: int(0.25*6) = 1 cut at each end, (1+2+3+4)/4 = 2.5
    assert st.task_estimates({"T": [10.0, 0.0, 3.0, 1.0, 4.0, 2.0]}, "iqm")["T"] == pytest.approx(2.5, abs=1e-15)
    # IQM of three runs: int(0.75) = 0 cut, the plain mean (0.2+0.5+0.9)/3 = 1.6/3 (rliable's definition)
    assert st.task_estimates({"T": [0.2, 0.5, 0.9]}, "iqm")["T"] == pytest.approx(1.6 / 3, abs=1e-15)


def test_optimality_gap_clips_scores_above_the_optimum() -> None:
    # min(1.2, 1) = 1 and 0.8: gap 1 - (1 + 0.8)/2 = 0.1 (unclipped it would be 1 - 1.0 = 0)
    assert st.task_estimates({"T": [1.2, 0.8]}, "optimality_gap")["T"] == pytest.approx(0.1, abs=1e-15)
    # over tasks: T gap 0.1 as above, U scores 0.5 0.5 gap 0.5; mean (0.1 + 0.5)/2 = 0.3
    assert st.aggregate_estimate({"T": [1.2, 0.8], "U": [0.5, 0.5]}, "optimality_gap") == pytest.approx(0.3, abs=1e-15)


def test_iqm_equals_scipy_trim_mean_of_the_pooled_runs() -> None:
    rng = np.random.default_rng(7)
    for n_runs in (3, 5, 7, 10):
        scores = {f"task{m}": rng.uniform(0.0, 1.0, size=(n_runs, 4)) for m in range(3)}
        pooled = np.concatenate([values.mean(axis=1) for values in scores.values()])
        expected = scipy.stats.trim_mean(pooled, 0.25)
        assert st.aggregate_estimate(scores, "iqm") == pytest.approx(expected, rel=1e-14)
        for task, values in scores.items():
            expected_task = scipy.stats.trim_mean(values.mean(axis=1), 0.25)
            assert st.task_estimates(scores, "iqm")[task] == pytest.approx(expected_task, rel=1e-14)


# ----------------------------------------------------------------------------------------------- probability of improvement


def test_probability_of_improvement_matches_hand_computation() -> None:
    # task P: x = 1 2 3, y = 2 2 0. x=1 beats 0 (1); x=2 beats 0 and ties both 2s (1 + 0.5 + 0.5);
    # x=3 beats all three (3). U = 1 + 2 + 3 = 6, n m = 9, P = 6/9 = 2/3
    # task Q: x = 0.5 0.5, y = 0.5 0.9 0.1. each x ties 0.5 (0.5), loses to 0.9, beats 0.1 (1): 1.5 each,
    # U = 3, n m = 6, P = 0.5
    x = {"P": [1.0, 2.0, 3.0], "Q": [0.5, 0.5]}
    y = {"P": [2.0, 2.0, 0.0], "Q": [0.5, 0.9, 0.1]}
    assert st.task_probabilities_of_improvement(x, y) == pytest.approx({"P": 2 / 3, "Q": 0.5}, abs=1e-15)
    # averaged over tasks: (2/3 + 1/2)/2 = 7/12
    assert st.probability_of_improvement_estimate(x, y) == pytest.approx(7 / 12, abs=1e-15)
    assert st.probability_of_improvement(x, y).estimate == pytest.approx(7 / 12, abs=1e-15)
    # the reverse direction: U_x + U_y = n m, so P(Y > X) = 1 - P(X > Y) per task
    assert st.task_probabilities_of_improvement(y, x) == pytest.approx({"P": 1 / 3, "Q": 0.5}, abs=1e-15)
    # identical samples: 0.5, as rliable special-cases
    assert st.probability_of_improvement_estimate({"P": [0.3, 0.7]}, {"P": [0.3, 0.7]}) == pytest.approx(0.5, abs=1e-15)


def test_probability_of_improvement_equals_mann_whitney_u_over_n_m() -> None:
    rng = np.random.default_rng(11)
    for n, m in ((5, 5), (6, 9), (10, 3)):
        # rounded so that ties occur
        x = np.round(rng.normal(0.6, 0.2, size=n), 1)
        y = np.round(rng.normal(0.5, 0.2, size=m), 1)
        u = scipy.stats.mannwhitneyu(x, y, alternative="greater").statistic
        assert st.task_probabilities_of_improvement({"T": x}, {"T": y})["T"] == pytest.approx(u / (n * m), abs=1e-14)


def test_probability_of_improvement_interval() -> None:
    rng = np.random.default_rng(3)
    x = {"P": rng.uniform(0.9, 1.0, size=6), "Q": rng.uniform(0.9, 1.0, size=6)}
    y = {"P": rng.uniform(0.0, 0.5, size=5), "Q": rng.uniform(0.0, 0.5, size=7)}
    # every run of X beats every run of Y in every resample: estimate 1, zero-width interval
    dominated = st.probability_of_improvement(x, y, reps=500)
    assert (dominated.estimate, dominated.low, dominated.high) == (1.0, 1.0, 1.0)
    assert dominated.n_runs == 5  # the smallest count over tasks and both algorithms
    assert dominated.n_tasks == 2
    assert dominated.level == 0.95
    overlapping_x = {"P": rng.uniform(0.0, 1.0, size=8), "Q": rng.uniform(0.0, 1.0, size=8)}
    overlapping_y = {"P": rng.uniform(0.0, 1.0, size=8), "Q": rng.uniform(0.0, 1.0, size=8)}
    interval = st.probability_of_improvement(overlapping_x, overlapping_y, seed=4)
    assert 0.0 <= interval.low <= interval.estimate <= interval.high <= 1.0
    assert interval.low < interval.high
    assert st.probability_of_improvement(overlapping_x, overlapping_y, seed=4) == interval
    assert st.probability_of_improvement(overlapping_x, overlapping_y, seed=5) != interval


# ----------------------------------------------------------------------------------------------- performance profiles


def test_performance_profile_matches_hand_computation() -> None:
    # one task, runs 0.2 0.5 0.5 0.9: strictly above 0: all 4 -> 1; above 0.5: only 0.9 -> 1/4;
    # above 0.9: none -> 0; above 1: none -> 0
    profile = st.performance_profile({"T": [0.2, 0.5, 0.5, 0.9]}, [0.0, 0.5, 0.9, 1.0], reps=200)
    assert_allclose(profile.fraction, [1.0, 0.25, 0.0, 0.0], rtol=0, atol=1e-15)
    # two tasks: A 0.2 0.8 and B 0.6 0.6 0.9 0.1 at tau 0.5: A 1/2, B 3/4; averaged (0.5+0.75)/2 = 0.625;
    # at tau 0.7: A 1/2, B 1/4 -> 0.375; at tau 0.05: 1 and 1 -> 1
    two = st.performance_profile({"A": [0.2, 0.8], "B": [0.6, 0.6, 0.9, 0.1]}, [0.05, 0.5, 0.7], reps=200)
    assert_allclose(two.fraction, [1.0, 0.625, 0.375], rtol=0, atol=1e-15)
    assert two.n_runs == 2
    assert two.n_tasks == 2


def test_performance_profile_equals_rliable_pooled_fraction_with_equal_runs() -> None:
    rng = np.random.default_rng(5)
    scores = {f"task{m}": rng.uniform(0.0, 1.0, size=6) for m in range(4)}
    taus = np.linspace(0.0, 1.0, 21)
    pooled = np.concatenate(list(scores.values()))
    expected = np.array([np.mean(pooled > tau) for tau in taus])  # rliable's run_score_deviation
    profile = st.performance_profile(scores, taus, reps=300, seed=2)
    assert_allclose(profile.fraction, expected, rtol=0, atol=1e-15)
    assert np.all(profile.low <= profile.fraction + 1e-15)
    assert np.all(profile.fraction <= profile.high + 1e-15)
    assert np.all(np.diff(profile.fraction) <= 0.0)  # a survival function falls with tau
    assert profile.level == 0.95
    repeated = st.performance_profile(scores, taus, reps=300, seed=2)
    assert_array_equal(repeated.low, profile.low)
    assert_array_equal(repeated.high, profile.high)
    few = st.performance_profile({"T": [0.1, 0.5, 0.9]}, taus, reps=300)
    assert few.level is None
    assert "not a confidence interval" in few.method


# ----------------------------------------------------------------------------------------------- bootstrap


def test_bootstrap_is_reproducible_with_a_seed_or_a_generator() -> None:
    rng = np.random.default_rng(1)
    scores = {"A": rng.uniform(size=(8, 3)), "B": rng.uniform(size=(8, 3))}
    first = st.aggregate_interval(scores, "iqm", seed=123)
    assert st.aggregate_interval(scores, "iqm", seed=123) == first
    assert st.aggregate_interval(scores, "iqm", seed=np.random.default_rng(123)) == first
    assert st.aggregate_interval(scores, "iqm", seed=124) != first
    assert st.task_intervals(scores, "median", seed=9) == st.task_intervals(scores, "median", seed=9)


def test_interval_contains_the_point_estimate() -> None:
    rng = np.random.default_rng(2)
    for trial in range(20):
        scores = {f"t{m}": rng.beta(2.0, 1.0, size=(10, 5)) for m in range(3)}
        for metric in st.AGGREGATE_METRICS:
            interval = st.aggregate_interval(scores, metric, reps=500, seed=trial)
            assert interval.low <= interval.estimate <= interval.high, (metric, interval)
            assert interval.estimate == pytest.approx(st.aggregate_estimate(scores, metric), abs=1e-15)
        for task, interval in st.task_intervals(scores, "iqm", reps=500, seed=trial).items():
            assert interval.low <= interval.estimate <= interval.high, (task, interval)


def test_a_constant_sample_gives_a_zero_width_interval() -> None:
    for metric in st.AGGREGATE_METRICS:
        interval = st.aggregate_interval({"A": np.full((6, 4), 0.8), "B": np.full(6, 0.8)}, metric, reps=300)
        expected = 0.2 if metric == "optimality_gap" else 0.8
        assert (interval.low, interval.high) == pytest.approx((expected, expected), abs=1e-15)
        assert interval.estimate == pytest.approx(expected, abs=1e-15)


def test_bootstrap_resamples_runs_within_each_task() -> None:
    # task A all 0 and task B all 1: a stratified resample keeps five runs of each, so the mean is 0.5 and
    # the IQM (int(0.25*10) = 2 cut at each end of 0 0 0 0 0 1 1 1 1 1 -> 0 0 0 1 1 1) is 0.5 in every
    # resample; a bootstrap over the pooled ten runs would move both
    scores = {"A": np.zeros(5), "B": np.ones(5)}
    for metric in ("mean", "iqm"):
        interval = st.aggregate_interval(scores, metric, reps=500)
        assert (interval.estimate, interval.low, interval.high) == (0.5, 0.5, 0.5)
        assert interval.n_tasks == 2
        assert interval.method == "stratified percentile bootstrap"


def test_interval_coverage_on_a_normal_sample_of_30_runs() -> None:
    # 1000 samples of n = 30 runs from N(0.7, 0.1^2); the 95 % percentile interval of the mean should cover
    # 0.7 in about 95 % of them. Its large-sample coverage is P(|t_29| < 1.96 sqrt(29/30)) = 0.936 (it is
    # slightly narrow at n = 30); 1000 samples have a binomial standard error of 0.008. Tolerance: 0.95 +- 0.04.
    # With these fixed seeds the test is deterministic (it gives 0.923). [min, max] would cover in ~100 %,
    # a resample without replacement in 0 %.
    rng = np.random.default_rng(2021)
    covered = 0
    repetitions = 1000
    for repetition in range(repetitions):
        sample = {"T": rng.normal(0.7, 0.1, size=30)}
        interval = st.task_intervals(sample, "mean", seed=repetition)["T"]
        assert interval.level == 0.95
        covered += interval.low <= 0.7 <= interval.high
    assert abs(covered / repetitions - 0.95) <= 0.04, covered / repetitions


# ----------------------------------------------------------------------------------------------- when it is a CI


def test_minimum_runs_rule() -> None:
    # at 95 %: alpha/2 = 0.025; 3**-3 = 0.037 >= 0.025 (degenerate), 4**-4 = 0.0039 < 0.025, so the bound is 4
    # and the floor MIN_RUNS_FOR_CI = 5 decides
    assert st.MIN_RUNS_FOR_CI == 5
    assert st.minimum_runs(0.95) == 5
    assert st.minimum_runs(0.5) == 5
    # at 99.99 %: alpha/2 = 5e-5; 5**-5 = 3.2e-4 >= 5e-5, 6**-6 = 2.1e-5 < 5e-5, so 6
    assert st.minimum_runs(0.9999) == 6


def test_three_seeds_give_their_range_and_it_is_not_called_a_95_percent_ci() -> None:
    # with 3 runs the bootstrap draws all three as the smallest with probability 3**-3 = 0.037 > 0.025,
    # so the 2.5 % and 97.5 % quantiles of the resampled means are the smallest and largest run: [0.2, 0.9]
    interval = st.task_intervals({"T": [0.5, 0.2, 0.9]}, "mean")["T"]
    assert (interval.low, interval.high) == pytest.approx((0.2, 0.9), abs=1e-15)  # (0.2+0.2+0.2)/3 rounds
    assert interval.level is None
    assert not interval.is_confidence_interval
    assert interval.n_runs == 3
    assert "not a CI" in str(interval)
    assert "95" not in interval.label
    assert interval.to_dict()["level"] is None
    aggregate = st.aggregate_interval({"A": [0.5, 0.2, 0.9], "B": [0.1, 0.4, 0.3]}, "iqm")
    assert aggregate.level is None
    assert aggregate.n_runs == 3
    improvement = st.probability_of_improvement({"A": [0.5, 0.2, 0.9, 0.4, 0.6]}, {"A": [0.1, 0.4, 0.3]})
    assert improvement.level is None  # Y has only 3 runs
    assert improvement.n_runs == 3


def test_five_seeds_are_called_a_95_percent_ci_with_n_beside_it() -> None:
    interval = st.task_intervals({"T": [0.5, 0.2, 0.9, 0.6, 0.7]}, "mean")["T"]
    assert interval.level == 0.95
    assert interval.is_confidence_interval
    assert interval.n_runs == 5
    assert str(interval).endswith("(95 % CI, n = 5 runs)")
    aggregate = st.aggregate_interval({"A": np.linspace(0, 1, 5), "B": np.linspace(0, 1, 6)}, "mean", level=0.9)
    assert aggregate.level == 0.9
    assert aggregate.n_runs == 5  # the smallest count over the tasks
    assert aggregate.label == "90 % CI, n = 5 runs x 2 tasks"


def test_an_interval_cannot_claim_a_level_with_too_few_runs() -> None:
    with pytest.raises(ValueError, match="95 % interval needs n_runs >= 5 per task, got 3"):
        st.Interval(estimate=0.5, low=0.2, high=0.9, level=0.95, n_runs=3, method="percentile bootstrap")
    with pytest.raises(ValueError, match="needs n_runs >= 5"):
        st.Profile(
            taus=np.zeros(1), fraction=np.zeros(1), low=np.zeros(1), high=np.zeros(1), level=0.95,
            n_runs=4, n_tasks=1, method="percentile bootstrap", requested_level=0.95, reps=10,
        )  # fmt: skip
    with pytest.raises(ValueError, match=r"level 0\.9 differs from requested_level 0\.95"):
        st.Interval(estimate=0.5, low=0.2, high=0.9, level=0.9, n_runs=5, method="percentile bootstrap")
    allowed = st.Interval(estimate=0.5, low=0.2, high=0.9, level=None, n_runs=3, method="range")
    assert "not a CI" in allowed.label
