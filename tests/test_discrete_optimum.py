"""The discrete-time optimum N* of the rest-to-rest environment: replay in the real env, infeasibility of N* - 1."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linprog

from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_task import make_rest_to_rest_task
from optimal.rest_to_rest import RestToRestProblem, solve_rest_to_rest
from optimal.rest_to_rest.discrete import solve_discrete_rest_to_rest


def lp_problem(task):  # type: ignore[no-untyped-def]
    """The rest-to-rest problem of ``task`` with its grid (dt, goal box, time limit), for the discrete-time methods."""
    return RestToRestProblem(task.joint, task.target, task.discretisation())


def independent_zoh(joint: ViscoElasticJoint, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi, Gamma of eq. (6) by scipy's expm of the augmented matrix (not the model's closed form)."""
    M, mu = joint.m + joint.b, joint.m * joint.b / (joint.m + joint.b)
    augmented = np.zeros((5, 5))
    augmented[:4, :4] = [[0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, -joint.k / mu, 0, -joint.d / mu]]
    augmented[:4, 4] = joint.u_max * np.array([0.0, 0.0, 1.0 / M, 1.0 / joint.b])
    step = scipy.linalg.expm(augmented * dt)
    return step[:4, :4], step[:4, 4]


def independently_feasible(joint, dt, steps, initial_state, box) -> bool:
    """Plain LP feasibility lower <= x_N <= upper, |u| <= 1, built from scipy's expm."""
    phi, gamma = independent_zoh(joint, dt)
    columns = np.empty((4, steps))
    vector = gamma.copy()
    for k in range(steps):
        columns[:, steps - 1 - k] = vector
        vector = phi @ vector
    free = np.linalg.matrix_power(phi, steps) @ initial_state
    a_ub = np.vstack([columns, -columns])
    b_ub = np.concatenate([box.upper - free, free - box.lower])
    result = linprog(np.zeros(steps), A_ub=a_ub, b_ub=b_ub, bounds=[(-1, 1)] * steps, method="highs")
    assert result.status in (0, 2)
    return result.status == 0


def replay_in_env(env: ViscoElasticRestToRestEnv, actions: np.ndarray, options=None) -> tuple[int, bool]:
    env.reset(seed=0, options=options)
    for step, action in enumerate(actions, start=1):
        _, _, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float32))
        if terminated or truncated:
            return step, terminated
    return len(actions), False


CASES = [("A", 0.05), ("B", 0.05), ("C", 0.05), ("A", 0.02), ("C", 0.1)]


@pytest.mark.parametrize(("case", "dt"), CASES)
def test_replay_through_the_env_reaches_the_goal_in_exactly_n_star_steps(case, dt):
    task = make_rest_to_rest_task(case, dt=dt)
    optimum = solve_discrete_rest_to_rest(lp_problem(task))
    assert optimum.success, optimum.message
    assert optimum.final_time == pytest.approx(optimum.diagnostics.steps * dt)
    actions = optimum.env_actions()
    assert actions.dtype == np.float32 and actions.shape == (optimum.diagnostics.steps, 1)
    assert np.all(np.abs(actions) <= 1.0)
    steps, terminated = replay_in_env(ViscoElasticRestToRestEnv(case=case, dt=dt), actions)
    assert terminated and steps == optimum.diagnostics.steps


@pytest.mark.parametrize(("case", "dt"), CASES[:3])
def test_one_step_fewer_is_infeasible(case, dt):
    task = make_rest_to_rest_task(case, dt=dt)
    optimum = solve_discrete_rest_to_rest(lp_problem(task))
    box = task.goal_box()
    assert optimum.diagnostics.inflation <= 1.0 < optimum.diagnostics.inflation_below
    assert not independently_feasible(task.joint, dt, optimum.diagnostics.steps - 1, np.zeros(4), box)
    assert independently_feasible(task.joint, dt, optimum.diagnostics.steps, np.zeros(4), box)


def test_random_joint_replay_and_infeasibility():
    rng = np.random.default_rng(7)
    for _ in range(3):
        joint_kwargs = {"m": 10 ** rng.uniform(-1, 1), "b": 10 ** rng.uniform(-1, 1), "k": 10 ** rng.uniform(-1, 1)}
        joint_kwargs["d"] = float(10 ** rng.uniform(-1, 1))
        target = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-0.5, 1))
        rigid = ViscoElasticJoint(**joint_kwargs).rigid_body_time(target)
        dt = rigid / 120
        task = make_rest_to_rest_task(**joint_kwargs, target=target, dt=dt)
        optimum = solve_discrete_rest_to_rest(lp_problem(task))
        assert optimum.success, optimum.message
        env = ViscoElasticRestToRestEnv(**joint_kwargs, target=target, dt=dt)
        steps, terminated = replay_in_env(env, optimum.env_actions())
        assert terminated and steps == optimum.diagnostics.steps
        assert not independently_feasible(task.joint, dt, optimum.diagnostics.steps - 1, np.zeros(4), task.goal_box())


def test_from_a_moving_initial_state_the_search_goes_upward():
    task = make_rest_to_rest_task("B", dt=0.05)
    initial = np.array([1.0, 0.5, 0.8, -0.3])
    optimum = solve_discrete_rest_to_rest(lp_problem(task), initial_state=initial)
    assert optimum.success and not optimum.diagnostics.monotone
    env = ViscoElasticRestToRestEnv(case="B", dt=0.05)
    steps, terminated = replay_in_env(env, optimum.env_actions(), options={"initial_decoupled_state": initial})
    assert terminated and steps == optimum.diagnostics.steps
    for fewer in range(1, optimum.diagnostics.steps):
        assert not independently_feasible(task.joint, 0.05, fewer, initial, task.goal_box())


def test_n_star_dt_converges_to_the_continuous_optimum():
    """With a tight box, N* dt is within about a step of t_f* (the box and the grid both shrink)."""
    continuous = solve_rest_to_rest(RestToRestProblem(ViscoElasticJoint(k=2.0), 10.0)).final_time
    errors = []
    for dt in (0.05, 0.02, 0.01):
        optimum = solve_discrete_rest_to_rest(lp_problem(make_rest_to_rest_task("C", dt=dt, tolerance=1e-4)))
        errors.append(abs(optimum.final_time - continuous))
        assert errors[-1] <= 1.5 * dt
    # The loose default box lets the discrete optimum arrive early, never later than t_f* + dt.
    loose = solve_discrete_rest_to_rest(lp_problem(make_rest_to_rest_task("C", dt=0.01)))
    assert loose.final_time <= continuous + 0.01


def test_unreachable_within_the_step_limit_says_so():
    task = make_rest_to_rest_task("A", dt=0.05)
    optimum = solve_discrete_rest_to_rest(lp_problem(task), max_steps=50)
    assert not optimum.success and optimum.diagnostics.steps == 0 and "not reachable" in optimum.message
    assert math.isnan(optimum.final_time)


def test_bad_input_raises_value_error():
    task = make_rest_to_rest_task("A")
    with pytest.raises(ValueError, match="problem"):
        solve_discrete_rest_to_rest("A")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="max_steps"):
        solve_discrete_rest_to_rest(lp_problem(task), max_steps=0)
    with pytest.raises(ValueError, match="initial_state"):
        solve_discrete_rest_to_rest(lp_problem(task), initial_state=[0.0, 1.0])
    with pytest.raises(ValueError, match="target"):
        solve_discrete_rest_to_rest(RestToRestProblem(task.joint, 0.0, task.discretisation(0.0)))
