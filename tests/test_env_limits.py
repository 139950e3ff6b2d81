"""Issue 27, envs: parameters and starts whose steps would not be finite are refused by name; vector seeds and infos.

Every refusal here was a NaN, an infinity or a traceback on ``a6ef177``; the vector-env seeds raised and the
reset info lacked ``parameters``; string, object and bool actions were accepted.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import envs
from envs import rest_to_rest_task, vsa_task
from envs.sb3 import VectorEnvAdapter

gym.register_envs(envs)

PUSH = np.array([1.0], dtype=np.float32)


def _steps_are_finite(env: gym.Env, steps: int = 3) -> None:
    observation, _ = env.reset(seed=0)
    assert np.all(np.isfinite(observation))
    for i in range(steps):
        observation, reward, terminated, truncated, _ = env.step(np.array([1.0 if i % 2 else -1.0], dtype=np.float32))
        assert np.all(np.isfinite(observation)) and math.isfinite(reward)
        if terminated or truncated:
            break


# ---------------------------------------------------------------------- the lines
@pytest.mark.parametrize(
    ("env_id", "kwargs", "name"),
    [
        ("VSAEnergyPumping-v0", {"initial_deflection": 1e154}, "initial_deflection"),
        ("VSAEnergyPumping-v0", {"spring": "cubic", "initial_deflection": 1e100}, "initial_deflection"),
        ("VSAEnergyPumping-v0", {"k_stiff": 1e300}, "k_stiff"),
        ("ViscoElasticRestToRest-v0", {"m": 1e-300}, "m"),
        ("ViscoElasticRestToRest-v0", {"d": 1e300}, "d"),
        ("ViscoElasticRestToRest-v0", {"dt": 1e-320}, "dt"),
        ("VSAEnergyPumping-v0", {"dt": 1e-320}, "dt"),
    ],
)
def test_finite_parameters_whose_steps_are_not_finite_are_refused_by_name(env_id, kwargs, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b.*must lie in \["):
        gym.make(env_id, **kwargs)


def test_a_huge_initial_deflection_is_explained_by_its_energy_not_by_rest():
    with pytest.raises(ValueError) as refusal:
        gym.make("VSAEnergyPumping-v0", initial_deflection=1e200)
    message = str(refusal.value)
    assert "at rest" not in message
    assert "|initial_deflection| = 1e+200 must lie in [0, " in message and "energy" in message


def test_the_stated_range_of_initial_deflection_is_accepted_and_finite():
    with pytest.raises(ValueError) as refusal:
        gym.make("VSAEnergyPumping-v0", initial_deflection=1e154)
    high = float(str(refusal.value).split("must lie in [0, ")[1].split("]")[0])
    _steps_are_finite(gym.make("VSAEnergyPumping-v0", initial_deflection=high).unwrapped)
    with pytest.raises(ValueError, match="initial_deflection"):
        gym.make("VSAEnergyPumping-v0", initial_deflection=4.0 * high)


@pytest.mark.parametrize(
    ("env_id", "options", "name"),
    [
        ("ViscoElasticRestToRest-v0", {"parameters": {"m": 1e-300}}, r"options\['parameters'\]\['m'\]"),
        ("ViscoElasticRestToRest-v0", {"parameters": {"u_max": 1e300}}, r"options\['parameters'\]\['u_max'\]"),
        ("ViscoElasticRestToRest-v0", {"initial_state": [1e300, 0.0, 0.0, 0.0]}, "initial_state"),
        ("ViscoElasticRestToRest-v0", {"target": 1e300}, "target"),
        ("VSAEnergyPumping-v0", {"initial_state": [1e200, 0.0]}, r"options\['initial_state'\]"),
        ("VSAEnergyPumpingCubicT2-v0", {"initial_state": [0.0, 1e160]}, r"options\['initial_state'\]"),
    ],
)
def test_reset_options_whose_steps_are_not_finite_are_refused_by_name(env_id, options, name):
    env = gym.make(env_id).unwrapped
    with pytest.raises(ValueError, match=name):
        env.reset(options=options)
    vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match=name):
        vector.reset(options=options)


# ---------------------------------------------------------------------- vector envs
@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRestRandom-v0", "VSAEnergyPumpingLinearRandom-v0"])
def test_vector_env_takes_one_seed_per_copy(env_id):
    seeds = [1, 7]
    vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    observations, _ = vector.reset(seed=seeds)
    singles = [gym.make(env_id).unwrapped for _ in seeds]
    firsts = [single.reset(seed=seed)[0] for single, seed in zip(singles, seeds, strict=True)]
    assert not np.array_equal(firsts[0], firsts[1])  # the seeds matter
    for i in range(2):
        assert np.array_equal(observations[i], firsts[i])
    for step in range(5):
        action = np.array([1.0 if step % 2 else -1.0], dtype=np.float32)
        observations, rewards, *_ = vector.step(np.stack([action, action]))
        for i, single in enumerate(singles):
            observation, reward, *_ = single.step(action)
            assert np.array_equal(observations[i], observation) and rewards[i] == reward
    with pytest.raises(ValueError, match="seed"):
        vector.reset(seed=[1])
    with pytest.raises(ValueError, match="seed"):
        vector.reset(seed=[1, "2"])


def test_vector_reset_info_carries_the_parameters_in_gymnasiums_layout():
    env_id = "ViscoElasticRestToRestRandom-v0"
    vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    _, infos = vector.reset(seed=3)
    assert infos["_parameters"].all()
    for i in range(2):
        _, info = gym.make(env_id).unwrapped.reset(seed=3 + i)
        assert set(info) <= set(infos)
        for name, value in info["parameters"].items():
            assert infos["parameters"][name][i] == value and infos["parameters"][f"_{name}"][i]
    adapter = VectorEnvAdapter(
        gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode="same_step")
    )
    adapter.reset()
    assert set(adapter.reset_infos[1]["parameters"]) == {"m", "b", "k", "d", "u_max"}


# ---------------------------------------------------------------------- actions
BAD_ACTIONS = [np.array(["0.5"]), np.array([0.5], dtype=object), np.array([True])]


@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0"])
@pytest.mark.parametrize("action", BAD_ACTIONS, ids=lambda a: str(a.dtype))
def test_string_object_and_bool_actions_are_refused(env_id, action):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="float"):
        env.step(action)
    vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    vector.reset(seed=0)
    with pytest.raises(ValueError, match="float"):
        vector.step(np.stack([action, action]))


@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0"])
def test_float_and_integer_actions_are_accepted_alike(env_id):
    rewards = []
    for action in (np.array([1.0], dtype=np.float32), np.array([1.0]), np.array([1])):
        env = gym.make(env_id).unwrapped
        env.reset(seed=0)
        rewards.append(env.step(action)[1])
    assert rewards[0] == rewards[1] == rewards[2]


# ---------------------------------------------------------------------- the stated ranges, as a property
exponents = st.floats(min_value=-320.0, max_value=308.0)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(m=exponents, b=exponents, k=exponents, d=exponents, u_max=exponents)
def test_rest_to_rest_parameters_are_either_refused_by_name_or_give_finite_steps(m, b, k, d, u_max):
    kwargs = {name: 10.0**e for name, e in (("m", m), ("b", b), ("k", k), ("d", d), ("u_max", u_max))}
    kwargs = {name: value for name, value in kwargs.items() if value > 0.0}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # an overflow inside an accepted step fails the test
        try:
            env = gym.make("ViscoElasticRestToRest-v0", shaping="distance", **kwargs).unwrapped
        except ValueError as refusal:
            assert any(name in str(refusal) for name in (*kwargs, "dt", "tolerance", "time_limit"))
            return
        _steps_are_finite(env)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(exponent=exponents, above=st.booleans())
def test_rest_to_rest_values_outside_the_stated_range_are_refused_and_inside_accepted(exponent, above):
    arguments = {"m": 0.5, "b": 0.5, "k": 0.5, "d": 10.0**exponent, "shaping": "distance"}
    interval = rest_to_rest_task.argument_ranges(arguments, ["m"])["m"]
    if interval is None:  # no m makes this d finite
        with pytest.raises(ValueError, match="steps would not be finite"):
            gym.make("ViscoElasticRestToRest-v0", **arguments)
        return
    low, high = interval
    inside = math.sqrt(max(low, 1e-300) * high)
    _steps_are_finite(gym.make("ViscoElasticRestToRest-v0", **{**arguments, "m": inside}).unwrapped)
    outside = high * 4.0 if above else low / 4.0
    if outside > 0.0 and math.isfinite(outside):
        with pytest.raises(ValueError, match=r"\bm\b"):
            gym.make("ViscoElasticRestToRest-v0", **{**arguments, "m": outside})


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    spring=st.sampled_from(["linear", "cubic"]),
    k_soft=exponents,
    ratio=st.floats(min_value=0.01, max_value=300.0),
    inertia=exponents,
    deflection=exponents,
    rate=exponents,
)
def test_vsa_parameters_are_either_refused_by_name_or_give_finite_steps(spring, k_soft, ratio, inertia, deflection, rate):
    soft = 10.0**k_soft
    kwargs = {
        "spring": spring,
        "k_soft": soft,
        "k_stiff": soft * 10.0**ratio,
        "inertia": 10.0**inertia,
        "initial_deflection": 10.0**deflection,
        "initial_rate": 10.0**rate,
        "reward_measure": "energy",
    }
    if not (kwargs["k_soft"] > 0.0 and kwargs["inertia"] > 0.0 and kwargs["k_stiff"] > kwargs["k_soft"]):
        return
    try:
        env = gym.make("VSAEnergyPumping-v0", **kwargs).unwrapped
    except ValueError as refusal:
        assert any(name in str(refusal) for name in ("k_soft", "k_stiff", "inertia", "initial_deflection", "initial_rate"))
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        _steps_are_finite(env)


def test_vsa_values_outside_the_stated_range_of_k_stiff_are_refused_and_inside_accepted():
    arguments = {"spring": "linear"}
    low, high = vsa_task.argument_ranges(arguments, ("k_stiff",))["k_stiff"]
    for value in (low, high, math.sqrt(low * high)):
        _steps_are_finite(gym.make("VSAEnergyPumping-v0", k_stiff=value).unwrapped, steps=200)
    for value in (low / 1.01, high * 4.0):
        with pytest.raises(ValueError, match="stiff"):
            gym.make("VSAEnergyPumping-v0", k_stiff=value)
