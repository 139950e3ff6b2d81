"""The rest-to-rest optimal feedback: N*(x) from any state, checked against an exhaustive search."""

from __future__ import annotations

import numpy as np
import pytest

from envs.rest_to_rest_task import make_rest_to_rest_task
from experiments.commands.bench_rest_to_rest import benchmark_nominal_episode
from optimal.rest_to_rest import RestToRestProblem
from optimal.rest_to_rest.discrete import least_inflation, solve_discrete_rest_to_rest
from optimal.rest_to_rest.feedback import RestToRestFeedback


def lp_problem(task):  # type: ignore[no-untyped-def]
    """The rest-to-rest problem of ``task`` with its grid (dt, goal box, time limit), for the discrete-time methods."""
    return RestToRestProblem(task.joint, task.target, task.discretisation())


LIMIT = 40


def exhaustive_least_steps(task, state):
    """Every N from 1 to LIMIT by its own LP: the least feasible one, and the whole feasible set.

    The search of the feedback assumes nothing about the shape of the feasible set above N*; here it is
    compared with the least element of the set found by brute force.
    """
    feasible = [n for n in range(1, LIMIT + 1) if least_inflation(task.joint, task.dt, n, state, task.goal_box())[0] <= 1.0]
    return (feasible[0] if feasible else 0), feasible


@pytest.mark.parametrize("case", ["A", "C"])
def test_n_star_from_any_state_matches_an_exhaustive_search(case):
    task = make_rest_to_rest_task(case, dt=0.5)
    scales = task.scales.as_array()
    rng = np.random.default_rng(7)
    for _ in range(6):
        state = rng.uniform(-0.6, 0.6, 4) * scales + np.array([0.5 * task.target, 0, 0, 0])
        expected, feasible = exhaustive_least_steps(task, state)
        assert feasible  # the sampled states can all reach the box within LIMIT steps
        feedback = RestToRestFeedback(lp_problem(task), max_steps=LIMIT)
        decision = feedback.decide(state)
        assert decision.steps == expected
        assert not decision.warm and decision.success
        assert 1 <= feedback.lower_bound(state) <= expected
        assert len(decision.controls) == expected and -1.0 <= decision.action <= 1.0
    # From rest the first decision is the env's discrete optimum (bisection is valid there).
    decision = RestToRestFeedback(lp_problem(task), max_steps=LIMIT).decide(np.zeros(4))
    optimum = solve_discrete_rest_to_rest(lp_problem(task))
    assert decision.steps == optimum.diagnostics.steps == exhaustive_least_steps(task, np.zeros(4))[0]


def test_warm_decisions_agree_with_cold_ones_along_a_nominal_episode():
    task = make_rest_to_rest_task("A", dt=0.2)
    feedback = RestToRestFeedback(lp_problem(task))
    state = np.zeros(4)
    first = feedback.decide(state)
    steps = first.steps
    coefficients = task.joint.zoh(task.dt)
    from envs.models.visco_elastic import zoh_step

    action = first.action
    for k in range(1, steps):
        state = np.array(zoh_step(*state, action, coefficients))
        decision = feedback.decide(state)
        assert decision.warm and decision.steps == steps - k
        if k in (1, steps // 2, steps - 2):
            cold = RestToRestFeedback(lp_problem(task)).decide(state)
            assert not cold.warm and cold.steps == decision.steps
        action = decision.action


def test_a_disturbed_state_is_replanned_cold():
    task = make_rest_to_rest_task("A", dt=0.2)
    feedback = RestToRestFeedback(lp_problem(task))
    feedback.decide(np.zeros(4))
    pushed = np.array([0.3, 0.02, 0.4, -0.05])  # not where the first action leads
    decision = feedback.decide(pushed)
    assert not decision.warm and decision.success
    assert decision.steps == RestToRestFeedback(lp_problem(task)).decide(pushed).steps


def test_a_nominal_episode_arrives_in_exactly_n_star_steps():
    result = benchmark_nominal_episode("A", 0.05)
    assert result["steps_from_rest"] == 182
    assert result["decisions"] == 182 and result["terminated_at_step"] == 182
    assert result["median_s"] <= result["max_s"] <= result["total_s"]


def test_bad_input_is_refused_by_name():
    task = make_rest_to_rest_task("A")
    with pytest.raises(ValueError, match="state"):
        RestToRestFeedback(lp_problem(task)).decide([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="max_steps"):
        RestToRestFeedback(lp_problem(task), max_steps=0)
    from optimal.rest_to_rest.discrete import HorizonLPs

    for bad in ({"max_steps": 0}, {"max_steps": 2.5}, {"hold": 0}, {"hold": True}):
        arguments = {"max_steps": 10, "hold": 1, **bad}
        with pytest.raises(ValueError, match=next(iter(bad))):
            HorizonLPs(task.joint, task.dt, task.goal_box(), **arguments)
    with pytest.raises(ValueError, match=r"steps must lie in \[1, 10\]"):
        HorizonLPs(task.joint, task.dt, task.goal_box(), 10).problem(11, np.zeros(4))


def test_bench_times_the_feedback(capsys):
    import json

    from experiments.cli import main

    assert (
        main(["bench", "rest-to-rest", "--repeats", "1", "--lp-repeats", "1", "--lp-dt", "0.05", "--feedback", "--json"]) == 0
    )
    out = json.loads(capsys.readouterr().out)
    feedback = out["feedback"]
    assert feedback["decisions"] == feedback["terminated_at_step"] == 182
    assert 0.0 < feedback["median_s"] <= feedback["max_s"]
    noisy = out["feedback_force_noise_0.1"]
    assert noisy["terminated_at_step"] == noisy["decisions"] > 0  # it re-plans and arrives
    assert noisy["skipped_by_dual_bounds"] > noisy["linear_programs"]  # most horizons passed without an LP


@pytest.mark.parametrize("hold", [1, 2])
def test_horizons_skipped_by_dual_bounds_are_infeasible(hold):
    """One feedback reused over many states: the dual directions kept from earlier LPs (other states,
    other horizons) skip horizons without an LP, and N* is still the exhaustive search's."""
    task = make_rest_to_rest_task("C", dt=0.5)
    scales = task.scales.as_array()
    rng = np.random.default_rng(11)
    feedback = RestToRestFeedback(lp_problem(task), max_steps=LIMIT, hold=hold)
    skipped = 0
    for _ in range(10):
        state = rng.uniform(-0.6, 0.6, 4) * scales + np.array([rng.uniform(0.2, 0.8) * task.target, 0, 0, 0])
        box = task.goal_box()
        feasible = [n for n in range(1, LIMIT + 1) if least_inflation(task.joint, task.dt, n, state, box, hold)[0] <= 1.0]
        decision = feedback.decide(state)
        assert decision.steps == (feasible[0] if feasible else 0)
        skipped += decision.skipped
    assert skipped > 0  # the bounds were used, so the comparison tested them


def test_the_dual_bound_is_a_lower_bound_and_tight_at_the_lps_own_dual():
    from optimal.rest_to_rest.discrete import HorizonLPs, inflation_bound

    task = make_rest_to_rest_task("A", dt=0.2)
    lps = HorizonLPs(task.joint, task.dt, task.goal_box(), task.max_steps)
    rng = np.random.default_rng(3)
    state = np.array([2.0, 0.1, 1.0, -0.2])
    for steps in (10, 25, 40):
        value, _ = lps.solve(steps, state)
        columns, offset = lps.problem(steps, state)
        own = lps._directions[steps]
        assert inflation_bound(columns, offset, own) == pytest.approx(value, rel=1e-9)  # strong duality
        for _ in range(50):  # weak duality: any y with |y|_1 <= 1 bounds s* from below
            y = rng.normal(size=4)
            y /= np.sum(np.abs(y)) * rng.uniform(1.0, 3.0)
            assert inflation_bound(columns, offset, y) <= value + 1e-9
        assert value == least_inflation(task.joint, task.dt, steps, state, task.goal_box())[0]  # the same LP, to the bit
