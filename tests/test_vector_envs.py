"""The NumPy-batched vector envs equal the single envs step for step, and adapt to stable-baselines3."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import envs  # noqa: F401
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv
from envs.sb3 import VectorEnvAdapter, make_sb3_vec_env
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_vector import VSAEnergyPumpingVectorEnv

CASES = [
    (ViscoElasticRestToRestEnv, ViscoElasticRestToRestVectorEnv, {"case": "C", "time_limit": 2.0, "shaping": "distance"}),
    (
        ViscoElasticRestToRestEnv,
        ViscoElasticRestToRestVectorEnv,
        {"m": 2.0, "k": 0.1, "d": 0.0, "target": -1.0, "time_limit": 1.0},
    ),
    (  # a wide goal box close by: random actions reach it, so the goal test's full path is compared too
        ViscoElasticRestToRestEnv,
        ViscoElasticRestToRestVectorEnv,
        {"case": "B", "target": 0.1, "tolerance": 0.6, "time_limit": 1.5, "shaping": "time"},
    ),
    (VSAEnergyPumpingEnv, VSAEnergyPumpingVectorEnv, {"spring": "linear", "final_time": 0.5}),
    (VSAEnergyPumpingEnv, VSAEnergyPumpingVectorEnv, {"spring": "cubic", "final_time": 0.5, "reward": "terminal"}),
    (VSAEnergyPumpingEnv, VSAEnergyPumpingVectorEnv, {"spring": "cubic", "final_time": 0.5, "reward_measure": "energy"}),
    (VSAEnergyPumpingEnv, VSAEnergyPumpingVectorEnv, {"spring": "cubic", "final_time": 0.5, "reward_measure": "total_energy"}),
    (
        VSAEnergyPumpingEnv,
        VSAEnergyPumpingVectorEnv,
        {"spring": "linear", "final_time": 0.3, "objective": "link_velocity", "reward_measure": "total_energy"},
    ),
]


@pytest.mark.parametrize(("single_cls", "vector_cls", "kwargs"), CASES)
def test_vector_env_equals_single_envs_bit_for_bit(single_cls, vector_cls, kwargs):
    """Same actions, same trajectories: observations, rewards, flags and infos, across resets."""
    count = 3
    vector = vector_cls(num_envs=count, **kwargs)
    singles = [single_cls(**kwargs) for _ in range(count)]
    vec_obs, vec_info = vector.reset(seed=0)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=i)
        assert np.array_equal(obs, vec_obs[i])
    rng = np.random.default_rng(0)
    restart = np.zeros(count, dtype=bool)
    episodes_ended = goals_reached = 0
    for _ in range(160):
        actions = rng.uniform(-1.2, 1.2, size=(count, 1)).astype(np.float32)
        vec_obs, vec_rew, vec_term, vec_trunc, vec_info = vector.step(actions)
        for i, env in enumerate(singles):
            if restart[i]:  # next-step autoreset: the vector copy restarted and ignored its action
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
            assert np.array_equal(obs, vec_obs[i])
            assert reward == vec_rew[i]
            assert (terminated, truncated) == (vec_term[i], vec_trunc[i])
            assert np.array_equal(info["state"], vec_info["state"][i])
            assert info["time"] == vec_info["time"][i]
            restart[i] = terminated or truncated
            episodes_ended += restart[i]
            goals_reached += terminated
    assert episodes_ended >= 2 * count
    if kwargs.get("target") == 0.1:
        assert goals_reached >= 3


def test_randomised_vector_env_keeps_one_joint_per_copy():
    vector = ViscoElasticRestToRestVectorEnv(num_envs=4, case="B", parameter_spread=0.3, target_range=(3.0, 12.0))
    obs, info = vector.reset(seed=1)
    assert len({float(k) for k in obs[:, 7]}) == 4
    actions = np.ones((4, 1), dtype=np.float32)
    _, _, _, _, info = vector.step(actions)
    for i in range(4):
        single = ViscoElasticRestToRestEnv(case="B")
        joint = vector._joints[i]
        params = {"m": joint.m, "b": joint.b, "k": joint.k, "d": joint.d}
        single.reset(options={"target": float(vector._targets[i]), "parameters": params})
        _, _, _, _, single_info = single.step(actions[i])
        assert np.array_equal(single_info["state"], info["state"][i])
        np.testing.assert_allclose(single_info["physical_state"], info["physical_state"][i], rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0"])
def test_same_step_mode_reports_final_observation_and_info(env_id):
    kwargs = {"time_limit": 0.2} if env_id.startswith("Visco") else {"final_time": 0.2}
    vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode="same_step", **kwargs)
    first, _ = vector.reset(seed=0)
    for _ in range(round(0.2 / vector.task.dt)):
        obs, _, terminated, truncated, infos = vector.step(np.ones((2, 1), dtype=np.float32))
    assert np.all(terminated | truncated)
    assert np.array_equal(obs, first)  # already restarted
    assert infos["_final_obs"].all() and infos["final_info"]["time"][0] == pytest.approx(0.2)
    assert not np.array_equal(infos["final_obs"][0], first[0])


def test_bad_vector_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        ViscoElasticRestToRestVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        VSAEnergyPumpingVectorEnv(num_envs=2, autoreset_mode="disabled")
    vector = ViscoElasticRestToRestVectorEnv(num_envs=2)
    vector.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        vector.step(np.ones((3, 1), dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        vector.step(np.array([[np.nan], [0.0]], dtype=np.float32))
    with pytest.raises(ValueError, match="same_step"):
        VectorEnvAdapter(ViscoElasticRestToRestVectorEnv(num_envs=2))


def test_sb3_adapter_translates_episode_ends():
    vec_env = VecMonitor(make_sb3_vec_env("ViscoElasticRestToRest-v0", num_envs=2, time_limit=0.5))
    vec_env.seed(3)
    obs = vec_env.reset()
    assert obs.shape == (2, 4)
    for _step in range(10):
        obs, rewards, dones, infos = vec_env.step(np.zeros((2, 1), dtype=np.float32))
        assert rewards.dtype == np.float32
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] and not info["is_success"]
        assert info["terminal_observation"].shape == (4,)
        assert info["episode"]["l"] == 10 and info["episode"]["r"] == pytest.approx(-0.5)
        assert info["time"] == pytest.approx(0.5)


@pytest.mark.parametrize("algo", [PPO, SAC])
@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0"])
def test_stable_baselines3_trains_and_evaluates_on_the_batched_env(algo, env_id):
    """A 64-step smoke training through the adapter with a tiny network, then evaluate_policy."""
    vec_env = VecNormalize(VecMonitor(make_sb3_vec_env(env_id, num_envs=2)), gamma=0.99)
    kwargs = {"n_steps": 32, "batch_size": 32} if algo is PPO else {"learning_starts": 16, "batch_size": 16}
    model = algo("MlpPolicy", vec_env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu", **kwargs)
    model.learn(total_timesteps=64)
    mean, std = evaluate_policy(model, model.get_env(), n_eval_episodes=2, warn=False)
    assert np.isfinite(mean) and np.isfinite(std)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"case": "A"},
        {"case": "C", "dt": 0.2},
        {"m": 0.05, "b": 2.0, "k": 50.0, "d": 0.0},
        {"case": "B", "parameter_spread": 0.5, "target_range": (-12.0, -2.0)},
    ],
)
def test_observations_from_rest_stay_inside_the_bounds_so_the_vector_env_need_not_clip(kwargs):
    """The vector env skips the clip unless reset options moved the start: from rest it is a no-op.

    The harshest open-loop inputs (full force one way, and bang-bang at the deflection's natural
    period) over the whole time limit stay strictly inside the bounds of ``observation_bound``.
    """
    env = ViscoElasticRestToRestEnv(**kwargs)
    bound = env.observation_space.high[:4]
    joint = env.task.joint
    period_steps = max(1, round(np.pi / (joint.natural_frequency * env.task.dt)))
    for policy in (lambda i: 1.0, lambda i: -1.0, lambda i: 1.0 if (i // period_steps) % 2 == 0 else -1.0):
        env.reset(seed=3)
        for i in range(env.task.max_steps):
            obs, _, terminated, truncated, _ = env.step(np.array([policy(i)], dtype=np.float32))
            assert np.all(np.abs(obs[:4]) < bound)
            if terminated or truncated:
                break


def test_vector_env_clips_a_start_set_by_reset_options_like_the_single_env():
    options = {"initial_decoupled_state": [1e7, 1e3, -1e4, 1e5]}
    vector = ViscoElasticRestToRestVectorEnv(num_envs=2, time_limit=0.2)
    single = ViscoElasticRestToRestEnv(time_limit=0.2)
    vec_obs, _ = vector.reset(seed=0, options=options)
    obs, _ = single.reset(seed=0, options=options)
    assert np.array_equal(vec_obs[0], obs) and np.array_equal(np.abs(obs[:4]), single.observation_space.high[:4])
    for _ in range(6):  # through the autoreset: the restarted copies start from rest again
        action = np.full((2, 1), 0.5, dtype=np.float32)
        vec_obs, _, vec_term, vec_trunc, _ = vector.step(action)
        if vec_term[0] or vec_trunc[0]:
            break
        obs, *_ = single.step(action[0])
        assert np.array_equal(vec_obs[0], obs)


def test_vector_env_returns_to_the_nominal_joint_after_a_reset_with_parameters():
    vector = ViscoElasticRestToRestVectorEnv(num_envs=2)
    single = ViscoElasticRestToRestEnv()
    action = np.full((2, 1), 0.7, dtype=np.float32)
    for options in ({"parameters": {"k": 3.0, "m": 0.2}}, None):
        vector.reset(seed=0, options=options)
        single.reset(seed=0, options=options)
        for _ in range(5):
            _, _, _, _, vec_info = vector.step(action)
            _, _, _, _, info = single.step(action[0])
            assert np.array_equal(vec_info["state"][1], info["state"])
