"""One task configuration per env (issue 29, item 5): the env, its vector version and its task take the same fields."""

from __future__ import annotations

import dataclasses
import inspect
import math

import gymnasium as gym
import numpy as np
import pytest

import envs
from envs.models.visco_elastic import PARAMETER_NAMES, ViscoElasticJoint
from envs.models.vsa import DEFAULT_INITIAL_STATE, preset_joint
from envs.rest_to_rest_config import RestToRestConfig
from envs.rest_to_rest_task import build_rest_to_rest_task, make_rest_to_rest_task
from envs.vsa_config import VSAConfig
from envs.vsa_task import build_vsa_task, make_vsa_task
from optimal.vsa import PumpingProblem

gym.register_envs(envs)


@pytest.mark.parametrize(
    ("env_class", "config_class", "first"),
    [(envs.ViscoElasticRestToRestEnv, RestToRestConfig, "case"), (envs.VSAEnergyPumpingEnv, VSAConfig, "spring")],
)
def test_the_env_signature_is_the_config_fields_with_their_defaults(env_class, config_class, first):
    parameters = inspect.signature(env_class).parameters
    fields = dataclasses.fields(config_class)
    assert list(parameters) == [item.name for item in fields] + ["render_mode"]
    assert all(parameters[item.name].default == item.default for item in fields)
    assert parameters[first].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for name, p in parameters.items() if name != first)


@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0"])
def test_an_unknown_keyword_is_refused_by_name(env_id):
    with pytest.raises(TypeError, match="no_such_argument"):
        gym.make(env_id, no_such_argument=1.0)
    with pytest.raises(TypeError, match="no_such_argument"):
        gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", no_such_argument=1.0)


def test_the_env_keeps_its_config_and_builds_the_same_task_as_the_builder():
    env = gym.make("ViscoElasticRestToRest-v0", case="C", dt=0.02, target=-3.0).unwrapped
    assert env.config == RestToRestConfig(case="C", dt=0.02, target=-3.0)
    task = make_rest_to_rest_task("C", dt=0.02, target=-3.0)
    assert (task.joint, task.target, task.dt, task.time_limit) == (env.task.joint, -3.0, 0.02, env.task.time_limit)
    assert task.joint == ViscoElasticJoint(m=0.5, b=0.5, k=2.0, d=1.0)
    vsa = gym.make("VSAEnergyPumpingCubicT4-v0").unwrapped
    a = envs.START_REGIONS["VSAEnergyPumpingCubicT4-v0"]  # the preset draws its start from its region (issue 26)
    region = {"initial_angle_range": (-a, a), "initial_rate_range": (0.7, 1.3)}
    assert vsa.config == VSAConfig(spring="cubic", final_time=4.0, **region)
    assert vsa.task == build_vsa_task(VSAConfig(spring="cubic", final_time=4.0, **region))
    assert vsa.task == make_vsa_task("cubic", final_time=4.0, **region)


def test_the_energy_pumping_start_defaults_to_the_one_of_the_paper_and_of_the_solvers():
    # The env used to spell (0.0, 1.0) itself while the task and the solvers used DEFAULT_INITIAL_STATE.
    config = VSAConfig()
    assert (config.initial_deflection, config.initial_rate) == DEFAULT_INITIAL_STATE == (0.0, 1.0)
    problem = PumpingProblem(preset_joint("linear"), final_time=2.0)
    assert tuple(build_vsa_task(config).initial_state) == tuple(problem.initial_state)


def test_a_bad_value_is_still_named_with_its_range():
    with pytest.raises(ValueError, match=r"shaping_gamma must lie in \(0, 1\]"):
        build_rest_to_rest_task(RestToRestConfig(shaping_gamma=2.0))
    with pytest.raises(ValueError, match=r"reward_gamma must lie in \(0, 1\]"):
        gym.make("VSAEnergyPumping-v0", reward_gamma=0.0)


@pytest.mark.parametrize("k", [0.5, 1.0, 2.0, 7.3])
def test_derived_quantities_of_the_visco_elastic_joint_agree_with_its_eigenvalues(k):
    joint = ViscoElasticJoint(m=0.5, b=0.5, k=k, d=1.0)
    zeta, omega = joint.damping_rate, joint.natural_frequency  # 2 and 2 sqrt(k)
    eigenvalues = joint.eigenvalues[2:]
    assert joint.damped_frequency == pytest.approx(max(np.abs(eigenvalues.imag)), abs=1e-15)
    assert joint.damped_frequency == pytest.approx(math.sqrt(max(omega**2 - zeta**2, 0.0)), rel=1e-14, abs=1e-15)
    slow, fast = joint.decay_rates
    assert sorted((slow, fast)) == pytest.approx(sorted(-eigenvalues.real), rel=1e-14)
    assert slow * fast == pytest.approx(omega**2 if zeta > omega else zeta**2, rel=1e-14)


def test_joint_parameters_scaling_and_peak_rate():
    joint = ViscoElasticJoint(m=0.5, b=0.4, k=2.0, d=0.3, u_max=2.0)
    assert joint.parameters() == {"m": 0.5, "b": 0.4, "k": 2.0, "d": 0.3, "u_max": 2.0}
    assert tuple(joint.parameters()) == PARAMETER_NAMES
    assert joint.scaled((2.0, 0.5, 1.0, 4.0)) == ViscoElasticJoint(m=1.0, b=0.2, k=2.0, d=1.2, u_max=2.0)
    vsa = preset_joint("cubic", inertia=2.0)
    assert vsa.peak_rate(9.0) == pytest.approx(3.0)  # E = M v^2 / 2
    np.testing.assert_allclose(vsa.peak_rate(np.array([1.0, 4.0])), [1.0, 2.0])
    perturbed = vsa.perturbed(0.5, 2.0, 0.75)
    assert (perturbed.inertia, perturbed.soft.coefficient, perturbed.stiff.coefficient) == (1.0, 8.0, 12.0)
