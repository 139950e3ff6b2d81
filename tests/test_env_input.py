"""Bad input to the environments (issue 12): complex actions, malformed reset options, stepping after the end."""

from __future__ import annotations

import numpy as np
import pytest

from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_vector import VSAEnergyPumpingVectorEnv

SINGLE = [ViscoElasticRestToRestEnv, VSAEnergyPumpingEnv]
VECTOR = [ViscoElasticRestToRestVectorEnv, VSAEnergyPumpingVectorEnv]


@pytest.mark.parametrize("env_class", SINGLE)
@pytest.mark.parametrize("action", [np.array([0.5 + 0.5j]), np.array([0.5 + 0j], dtype=np.complex64), [0.3 + 1j]])
def test_a_complex_action_is_refused_not_truncated_to_its_real_part(env_class, action):
    env = env_class()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action.*complex"):
        env.step(action)


@pytest.mark.parametrize("env_class", VECTOR)
def test_complex_actions_are_refused_by_the_vector_envs(env_class):
    env = env_class(num_envs=3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action.*complex"):
        env.step(np.full((3, 1), 0.2 + 0.1j))
    with pytest.raises(ValueError, match=r"action.*complex"):
        env.step(np.zeros((3, 1), dtype=np.complex128))  # even with a zero imaginary part


REST_TO_REST = [ViscoElasticRestToRestEnv, lambda: ViscoElasticRestToRestVectorEnv(num_envs=2)]
VSA = [VSAEnergyPumpingEnv, lambda: VSAEnergyPumpingVectorEnv(num_envs=2)]


@pytest.mark.parametrize("make", REST_TO_REST)
@pytest.mark.parametrize("parameters", [[1, 2], None, "m", 3.0, (("m", 1.0),)])
def test_reset_parameters_must_be_a_mapping_of_the_joints_names(make, parameters):
    env = make()
    with pytest.raises(ValueError, match=r"parameters.*mapping.*m, b, k, d, u_max"):
        env.reset(options={"parameters": parameters})


@pytest.mark.parametrize("make", REST_TO_REST)
def test_reset_parameters_name_the_bad_entry(make):
    env = make()
    with pytest.raises(ValueError, match=r"'mass'.*parameters.*m, b, k, d, u_max"):
        env.reset(options={"parameters": {"mass": 1.0}})
    with pytest.raises(ValueError, match=r"parameters.*'k'.*real number"):
        env.reset(options={"parameters": {"k": [1.0, 2.0]}})
    with pytest.raises(ValueError, match=r"k must be > 0"):
        env.reset(options={"parameters": {"k": -1.0}})
    obs, _ = env.reset(options={"parameters": {"k": 2.0, "d": 0.0}})  # a good mapping still works
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize("make", REST_TO_REST + VSA)
@pytest.mark.parametrize("options", [[1, 2], "initial_state", 3, [("initial_state", (0.0, 1.0))]])
def test_reset_options_must_be_a_mapping(make, options):
    env = make()
    with pytest.raises(ValueError, match=r"options must be None or a mapping.*initial_state"):
        env.reset(options=options)


@pytest.mark.parametrize("make", REST_TO_REST + VSA)
def test_reset_options_name_an_unknown_key_and_the_admissible_ones(make):
    env = make()
    with pytest.raises(ValueError, match=r"unknown reset option.*'initial_stat'.*expected.*initial_state"):
        env.reset(options={"initial_stat": (0.0, 1.0)})


@pytest.mark.parametrize("make", REST_TO_REST)
@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"target": [1.0, 2.0]}, "target"),
        ({"target": 0.0}, "target"),
        ({"initial_state": [1.0, 2.0]}, "initial_state"),
        ({"initial_decoupled_state": None}, "initial_decoupled_state"),
    ],
)
def test_other_rest_to_rest_reset_options_name_themselves(make, options, name):
    with pytest.raises(ValueError, match=name):
        make().reset(options=options)


@pytest.mark.parametrize("make", VSA)
@pytest.mark.parametrize("state", [(0.0, 0.0), (1.0,), None, "ab", (1j, 0.0), (np.nan, 1.0)])
def test_vsa_initial_state_option_names_itself(make, state):
    with pytest.raises(ValueError, match="initial_state"):
        make().reset(options={"initial_state": state})


@pytest.mark.parametrize(
    ("env", "options", "ending"),
    [
        (ViscoElasticRestToRestEnv(time_limit=0.2), None, "truncated"),
        (ViscoElasticRestToRestEnv(), {"initial_decoupled_state": [10.0, 0.0, 0.0, 0.0]}, "terminated"),  # at the goal
        (VSAEnergyPumpingEnv(final_time=0.2), None, "terminated"),
    ],
)
def test_stepping_after_the_end_raises_in_both_envs_until_reset(env, options, ending):
    env.reset(seed=0, options=options)
    for _ in range(1000):
        _, _, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
        if terminated or truncated:
            break
    assert {"terminated": terminated, "truncated": truncated}[ending]
    for _ in range(2):
        with pytest.raises(RuntimeError, match=r"ended.*reset\(\)"):
            env.step(np.zeros(1, dtype=np.float32))
    env.reset()
    env.step(np.zeros(1, dtype=np.float32))  # a new episode steps again


@pytest.mark.parametrize(
    "env",
    [ViscoElasticRestToRestVectorEnv(num_envs=2, time_limit=0.2), VSAEnergyPumpingVectorEnv(num_envs=2, final_time=0.04)],
)
def test_the_vector_envs_keep_autoresetting_past_the_end(env):
    env.reset(seed=0)
    ends = 0
    for _ in range(25):  # five episodes of four steps plus the restarts
        _, _, terminated, truncated, infos = env.step(np.zeros((2, 1), dtype=np.float32))
        ends += int(np.all(terminated | truncated))
        assert np.all(infos["time"] <= 4 * env.task.dt + 1e-12)
    assert ends == 5


def test_vector_actions_are_clipped_without_touching_the_callers_array():
    env = ViscoElasticRestToRestVectorEnv(num_envs=2)
    env.reset(seed=0)
    actions = np.array([[3.0], [-0.5]])
    env.step(actions)
    np.testing.assert_array_equal(actions, [[3.0], [-0.5]])
