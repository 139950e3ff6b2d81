"""Value-keyed VSA joints (issue 10 item 4): equal joints built separately are equal keys, so caches hit.

Before, ``VariableStiffnessJoint`` compared by identity (``eq=False``): every solution cache keyed by a
joint missed whenever the environment was rebuilt.
"""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the environments)
from envs.models.vsa import CallableSpring, VariableStiffnessJoint, cubic_spring, linear_spring, preset_joint
from envs.vsa_task import make_vsa_task
from optimal.vsa import PumpingProblem, solve_indirect


def test_separately_built_equal_joints_are_equal_keys():
    first, second = preset_joint("cubic"), VariableStiffnessJoint(1.0, cubic_spring(4.0), cubic_spring(16.0))
    assert first is not second
    assert first == second and hash(first) == hash(second)
    assert {first: "solved"}[second] == "solved"
    assert make_vsa_task("linear").joint == make_vsa_task("linear").joint
    assert PumpingProblem(first, 2.0) == PumpingProblem(second, 2.0)
    assert hash(PumpingProblem(first, 2.0)) == hash(PumpingProblem(second, 2.0))


def test_different_joints_are_different_keys():
    base = preset_joint("linear")
    assert base != preset_joint("linear", k_stiff=8.5)
    assert base != preset_joint("linear", inertia=1.1)
    assert base != preset_joint("cubic")
    assert base != VariableStiffnessJoint(1.0, linear_spring(2.0), linear_spring(8.0), rtol=1e-9)


def test_callable_profiles_compare_by_their_functions():
    def soft(phi):
        return 2.0 * phi + phi**3

    def stiff(phi):
        return 8.0 * phi + phi**3

    one = VariableStiffnessJoint(1.0, CallableSpring(soft), CallableSpring(stiff))
    assert one == VariableStiffnessJoint(1.0, CallableSpring(soft), CallableSpring(stiff))
    assert hash(one) == hash(VariableStiffnessJoint(1.0, CallableSpring(soft), CallableSpring(stiff)))
    assert one != VariableStiffnessJoint(1.0, CallableSpring(lambda phi: soft(phi)), CallableSpring(stiff))


def test_a_solution_cache_hits_across_env_rebuilds():
    """A cache keyed by the problem built from each new env's task solves once (it solved three times before)."""
    solves = []

    @functools.cache
    def optimum(problem: PumpingProblem):
        solves.append(problem)
        return solve_indirect(problem)

    answers = []
    for _ in range(3):
        env = gym.make("VSAEnergyPumping-v0", spring="cubic")
        task = env.unwrapped.task
        answers.append(optimum(PumpingProblem(task.joint, task.final_time, tuple(task.initial_state), task.objective)))
        env.close()
    assert len(solves) == 1
    assert answers[0] is answers[1] is answers[2]
    np.testing.assert_allclose(answers[0].max_deflection, 0.836417826, atol=5e-10)
