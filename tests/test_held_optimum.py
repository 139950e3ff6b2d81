"""The optimum of a policy that holds each control for several env steps (an action repeat), by LP."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from envs.rest_to_rest_task import make_rest_to_rest_task
from envs.wrappers import ActionRepeat
from optimal.rest_to_rest import RestToRestProblem
from optimal.rest_to_rest.discrete import solve_discrete_rest_to_rest, solve_held_rest_to_rest


def lp_problem(task):  # type: ignore[no-untyped-def]
    """The rest-to-rest problem of ``task`` with its grid (dt, goal box, time limit), for the discrete-time methods."""
    return RestToRestProblem(task.joint, task.target, task.discretisation())


def test_holding_one_step_is_the_env_optimum():
    task = gym.make("ViscoElasticRestToRestA-v0").unwrapped.task
    held, unheld = solve_held_rest_to_rest(lp_problem(task), 1), solve_discrete_rest_to_rest(lp_problem(task))
    assert held.diagnostics.steps == unheld.diagnostics.steps == 182


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_the_held_optimum_plays_in_the_env_under_the_action_repeat(case):
    env = ActionRepeat(gym.make(f"ViscoElasticRestToRest{case}-v0"), repeat=4)
    task = env.unwrapped.task
    held = solve_held_rest_to_rest(lp_problem(task), 4)
    assert held.success and held.diagnostics.steps >= solve_discrete_rest_to_rest(lp_problem(task)).diagnostics.steps
    env.reset(seed=0)
    decisions = held.diagnostics.controls[::4]
    played = 0
    for u in decisions:
        _, _, terminated, _, info = env.step(np.array([u], dtype=np.float32))
        played += 1
        if terminated:
            break
    # the wrapper stops the repeat on arrival: the episode ends at N*_4 env steps, inside the last decision
    assert terminated and played == len(decisions)
    assert info["time"] == pytest.approx(held.final_time, abs=1e-12)


def test_against_an_exhaustive_search_of_bang_bang_held_controls():
    # a small joint and a coarse step: every sequence of held bang-bang decisions (u in {-1, 0, 1}) is tried;
    # the LP's N*_h must be no later than the best of them (the LP also allows values in between) and
    # no LP-feasible N below it may exist
    task = make_rest_to_rest_task(m=1.0, b=1.0, k=1.0, d=1.0, target=1.0, dt=0.25, tolerance=0.2)
    hold = 2
    held = solve_held_rest_to_rest(lp_problem(task), hold)
    assert held.success
    best = None
    for decisions in range(1, held.diagnostics.steps // hold + 3):
        for sequence in itertools.product((-1.0, 0.0, 1.0), repeat=decisions):
            env = ActionRepeat(
                gym.make("ViscoElasticRestToRest-v0", m=1.0, b=1.0, k=1.0, d=1.0, target=1.0, dt=0.25, tolerance=0.2),
                repeat=hold,
            )
            env.reset(seed=0)
            for u in sequence:
                _, _, terminated, truncated, info = env.step(np.array([u], dtype=np.float32))
                if terminated or truncated:
                    break
            if terminated:
                steps = round(info["time"] / 0.25)
                best = steps if best is None else min(best, steps)
        if best is not None and best <= held.diagnostics.steps:
            break
    assert best is not None and best >= held.diagnostics.steps  # nothing held arrives earlier than the LP's bound


@pytest.mark.parametrize("hold", [0, -1, 2.5, True, "4"])
def test_a_bad_hold_is_refused_by_name(hold):
    task = gym.make("ViscoElasticRestToRestA-v0").unwrapped.task
    with pytest.raises(ValueError, match="hold must be an integer >= 1"):
        solve_held_rest_to_rest(lp_problem(task), hold)


@pytest.mark.parametrize("case", ["A", "C"])
def test_the_held_feedback_arrives_at_the_held_optimum_under_the_action_repeat(case):
    from optimal.rest_to_rest.feedback import RestToRestFeedback

    env = ActionRepeat(gym.make(f"ViscoElasticRestToRest{case}-v0"), repeat=4)
    task = env.unwrapped.task
    feedback = RestToRestFeedback(lp_problem(task), hold=4)
    env.reset(seed=0, options={"start": "nominal"})  # the held optimum below is from the paper's start
    warm = []
    while True:
        decision = feedback.decide(env.unwrapped.state)
        warm.append(decision.warm)
        _, _, terminated, truncated, info = env.step(np.array([decision.action], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated
    assert round(info["time"] / task.dt) == solve_held_rest_to_rest(lp_problem(task), 4).diagnostics.steps
    assert all(warm[1:])  # nominal: every later decision is the predicted state, one LP each


def test_the_held_feedback_from_a_moving_state_matches_a_cold_search():
    from optimal.rest_to_rest.discrete import least_inflation
    from optimal.rest_to_rest.feedback import RestToRestFeedback

    task = gym.make("ViscoElasticRestToRestB-v0").unwrapped.task
    feedback = RestToRestFeedback(lp_problem(task), hold=4)
    state = np.array([3.0, 0.2, 1.0, -0.3])
    decision = feedback.decide(state)
    box = task.goal_box(None)
    # the first feasible N from 1 up, with the same holding, by the plain LP
    cold = next(n for n in range(1, task.max_steps + 1) if least_inflation(task.joint, task.dt, n, state, box, 4)[0] <= 1.0)
    assert decision.success and decision.steps == cold
    blocks = [decision.controls[i : i + 4] for i in range(0, len(decision.controls), 4)]
    assert all(np.all(block == block[0]) for block in blocks)  # each control held for 4 steps


def test_a_bad_hold_of_the_feedback_is_refused_by_name():
    from optimal.rest_to_rest.feedback import RestToRestFeedback

    task = gym.make("ViscoElasticRestToRestA-v0").unwrapped.task
    with pytest.raises(ValueError, match="hold must be an integer >= 1"):
        RestToRestFeedback(lp_problem(task), hold=0)
