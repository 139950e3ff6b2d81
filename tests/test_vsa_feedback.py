"""The state feedback of eq. (31): it reproduces the optimum, and after a disturbance it follows the new one."""

from __future__ import annotations

import numpy as np
import pytest

from optimal.vsa import PumpingProblem, preset_joint, solve_indirect
from optimal.vsa_feedback import FeedbackPolicy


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
    assert terminated and policy.solves == round(final_time / dt)
    assert abs(info["deflection"]) >= 0.999 * optimum.max_deflection
    assert abs(info["deflection"]) <= optimum.max_deflection * (1 + 1e-9)
    median, largest = policy.cost_per_decision()
    assert 0.0 < median <= largest and len(policy.decision_seconds) == policy.solves


def test_act_needs_the_env_info():
    policy = FeedbackPolicy(preset_joint("linear"), 1.0)
    with pytest.raises(ValueError, match="state"):
        policy.act({"time": 0.0}, 0.01)
    with pytest.raises(ValueError, match="decision"):
        policy.cost_per_decision()
