"""The state feedback of eq. (31): it reproduces the optimum, and after a disturbance it follows the new one."""

from __future__ import annotations

import numpy as np
import pytest

from optimal.vsa import PumpingProblem, preset_joint, solve_indirect
from optimal.vsa.feedback import FeedbackPolicy


def simulate(joint, policy_or_actions, final_time, dt, disturb_at=None, kick=0.0):
    """Step the shared model like the environment does; optionally add ``kick`` to phi_dot at step ``disturb_at``."""
    state, decisions = np.array([0.0, 1.0]), []
    for k in range(round(final_time / dt)):
        if k == disturb_at:
            state = state + np.array([0.0, kick])
        if callable(getattr(policy_or_actions, "decide", None)):
            decision = policy_or_actions.decide(state, k * dt, dt)
            decisions.append(decision)
            action = decision.action
        else:
            action = float(policy_or_actions[k, 0])
        state = joint.propagate(state, action, dt)
    return state, decisions


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_feedback_after_a_disturbance_reaches_the_new_optimum(spring):
    joint, final_time, dt = preset_joint(spring), 2.0, 0.02
    nominal = solve_indirect(PumpingProblem(joint, final_time))
    open_loop = nominal.env_actions(dt)
    disturb_at, kick = 30, -0.4  # at t = 0.6 s the link is hit: phi_dot -= 0.4 rad/s
    state_open, _ = simulate(joint, open_loop, final_time, dt, disturb_at, kick)
    policy = FeedbackPolicy(joint, final_time)
    state_feedback, decisions = simulate(joint, policy, final_time, dt, disturb_at, kick)
    # the optimum from the disturbed state over the remaining second, computed independently of the loop
    before, _ = simulate(joint, open_loop[:disturb_at], disturb_at * dt, dt)
    disturbed = (float(before[0]), float(before[1]) + kick)
    best = solve_indirect(PumpingProblem(joint, final_time - disturb_at * dt, disturbed))
    assert best.success
    assert abs(state_feedback[0]) >= 0.999 * best.max_deflection
    assert abs(state_feedback[0]) <= best.max_deflection * (1 + 1e-9)
    assert abs(state_open[0]) < 0.99 * best.max_deflection  # the open-loop plan no longer fits (3 % and 7 % short)
    # eq. (31) with the re-solved costate ratio gives the re-solved optimum's first control at every decision
    assert all(d.control == d.solution.control_signs[0] for d in decisions)


def test_feedback_without_disturbance_is_the_open_loop_optimum():
    joint, final_time, dt = preset_joint("linear"), 1.5, 0.02
    policy = FeedbackPolicy(joint, final_time)
    state, decisions = simulate(joint, policy, final_time, dt)
    optimum = solve_indirect(PumpingProblem(joint, final_time))
    open_loop, _ = simulate(joint, optimum.env_actions(dt), final_time, dt)
    np.testing.assert_allclose(state, open_loop, rtol=1e-9, atol=1e-12)
    assert policy.solves == len(decisions) == round(final_time / dt)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"final_time": 0.0}, "final_time"), ({"objective": "energy"}, "objective")],
)
def test_bad_policy_parameters(kwargs, name):
    arguments = {"joint": preset_joint("linear"), "final_time": 1.0, **kwargs}
    with pytest.raises(ValueError, match=name):
        FeedbackPolicy(**arguments)


def test_decisions_after_the_final_time_are_refused():
    policy = FeedbackPolicy(preset_joint("linear"), 1.0)
    with pytest.raises(ValueError, match="time"):
        policy.decide((0.0, 1.0), 1.0, 0.01)
    with pytest.raises(ValueError, match="state"):
        policy.decide((0.0, np.nan), 0.5, 0.01)


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_feedback_in_the_env_reproduces_the_open_loop_optimum(spring):
    """From the nominal start, re-solving at every step of dt = 0.01 s in the env keeps >= 0.999 of |phi(T)|*.

    The reference is the continuous optimum of the indirect method; no policy that holds a constant
    action per step can beat it (up to rounding).
    """
    import gymnasium as gym

    import envs  # noqa: F401

    final_time, dt = 2.0, 0.01
    env = gym.make("VSAEnergyPumping-v0", spring=spring, final_time=final_time, dt=dt)
    optimum = solve_indirect(PumpingProblem(preset_joint(spring), final_time))
    policy = FeedbackPolicy(preset_joint(spring), final_time)
    _, info = env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(policy.act(info, dt))
    env.close()
    decisions = round(final_time / dt)
    assert terminated and policy.solves + policy.reused == decisions
    assert 1 <= policy.solves < decisions  # on the plan the later decisions read the last optimum's tail
    assert abs(info["deflection"]) >= 0.999 * optimum.max_deflection
    assert abs(info["deflection"]) <= optimum.max_deflection * (1 + 1e-9)
    median, largest = policy.cost_per_decision()
    assert 0.0 < median <= largest and len(policy.decision_seconds) == decisions


def run_policy(joint, policy, final_time, dt, kicks=()):
    """Step the shared model under ``policy``'s actions; ``kicks``: ``(step, phi_dot change)`` disturbances."""
    state, actions = np.array([0.0, 1.0]), []
    for k in range(round(final_time / dt)):
        for step, kick in kicks:
            if k == step:
                state = state + np.array([0.0, kick])
        actions.append(float(policy(state, k * dt, dt)[0]))
        state = joint.propagate(state, actions[-1], dt)
    return state, actions


@pytest.mark.parametrize(
    ("spring", "objective", "kicks"),
    [
        ("linear", "deflection", ()),
        ("linear", "link_velocity", ((37, -0.3), (61, 0.2))),
        ("cubic", "deflection", ((20, 0.3),)),
    ],
)
def test_reusing_the_last_optimum_gives_the_actions_of_solving_at_every_decision(spring, objective, kicks):
    """Bellman: on the last optimum its tail is the optimum, so reuse changes no action, only the solves.

    At T = 4 s the optima switch several times between step boundaries; each rounded switching and
    each kick moves the state off the plan, and the next decision must solve again.
    """
    joint, final_time, dt = preset_joint(spring), 4.0, 0.04
    every = FeedbackPolicy(joint, final_time, objective, reuse=False)
    reusing = FeedbackPolicy(joint, final_time, objective)
    state_every, actions_every = run_policy(joint, every, final_time, dt, kicks)
    state_reusing, actions_reusing = run_policy(joint, reusing, final_time, dt, kicks)
    assert actions_reusing == actions_every
    np.testing.assert_array_equal(state_reusing, state_every)
    decisions = round(final_time / dt)
    assert every.solves == decisions and every.reused == 0
    assert reusing.solves + reusing.reused == decisions
    switchings = len(solve_indirect(PumpingProblem(joint, final_time, objective=objective)).switching_times)
    assert switchings >= 2  # the test needs switchings between the boundaries
    # one solve at the start, one after each rounded switching or kick (and after switchings of re-solved plans)
    assert 1 + len(kicks) <= reusing.solves <= 1 + 2 * (switchings + len(kicks))


def test_a_state_off_the_last_optimum_is_solved_again():
    joint, final_time, dt = preset_joint("linear"), 4.0, 0.04
    policy = FeedbackPolicy(joint, final_time)
    state = np.array([0.0, 1.0])
    first = float(policy(state, 0.0, dt)[0])
    on_plan = joint.propagate(state, first, dt)
    policy(on_plan, dt, dt)
    assert (policy.solves, policy.reused) == (1, 1)
    policy(on_plan * (1 + 1e-6), 2 * dt, dt)  # a different state, and a time the plan is not at
    assert (policy.solves, policy.reused) == (2, 1)
    policy(on_plan, 2.5 * dt, dt)  # half a step off the last solve's grid
    assert (policy.solves, policy.reused) == (3, 1)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"reuse": 1}, "reuse"), ({"reuse_tolerance": 0.0}, "reuse_tolerance"), ({"reuse_tolerance": 0.1}, "reuse_tolerance")],
)
def test_bad_reuse_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        FeedbackPolicy(preset_joint("linear"), 1.0, **kwargs)


def test_act_needs_the_env_info():
    policy = FeedbackPolicy(preset_joint("linear"), 1.0)
    with pytest.raises(ValueError, match="state"):
        policy.act({"time": 0.0}, 0.01)
    with pytest.raises(ValueError, match="decision"):
        policy.cost_per_decision()
