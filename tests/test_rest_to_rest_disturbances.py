"""Disturbances of the rest-to-rest env: force noise, an impulse, model mismatch (issue 11, item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from envs.models import ViscoElasticJoint
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv

FAMILY = {"k": 1.25, "target_range": (5.0, 15.0), "parameter_spread": {"m": 0.2, "b": 0.2, "k": 0.6, "d": 0.5}}


def rollout(env, seed, actions):
    """Observations, rewards and infos of one episode under ``actions`` (stopping at its end)."""
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), infos


@pytest.mark.parametrize("kwargs", [{"case": "A"}, {"case": "C", "shaping": "time"}, {**FAMILY}])
def test_the_defaults_leave_every_trajectory_unchanged(kwargs):
    """Explicit zero disturbances are the env without them: same draws, same bits, no disturbance info."""
    actions = np.random.default_rng(0).uniform(-1, 1, size=400)
    plain = ViscoElasticRestToRestEnv(**kwargs)
    explicit = ViscoElasticRestToRestEnv(**kwargs, force_noise=0.0, impulse=None, model_mismatch=0.0)
    assert not explicit.task.disturbances.active
    for seed in (0, 1):
        first, second = rollout(plain, seed, actions), rollout(explicit, seed, actions)
        assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])
        assert all("disturbance" not in info for info in second[2])
        assert explicit.plant_joint is explicit.episode_joint and explicit.impulse_time is None


def test_disturbances_do_not_change_the_episode_draws():
    """The disturbances are drawn after the target and joint, so a family episode is the same with or without them."""
    plain = ViscoElasticRestToRestEnv(**FAMILY)
    disturbed = ViscoElasticRestToRestEnv(**FAMILY, force_noise=0.1, impulse=(0.3, (1.0, 2.0)), model_mismatch=0.1)
    for seed in range(5):
        obs, info = plain.reset(seed=seed)
        obs_d, info_d = disturbed.reset(seed=seed)
        assert info["parameters"] == info_d["parameters"] and info["target"] == info_d["target"]
        assert np.array_equal(obs, obs_d)  # at rest, observed in nominal terms
        assert info_d["disturbance"] == {"force_noise": 0.0, "impulse": False}
        assert disturbed.episode_joint == plain.episode_joint and disturbed.episode_target == plain.episode_target
        assert np.array_equal(disturbed.state, np.zeros(4))


def test_force_noise_has_mean_zero_and_the_stated_deviation_and_is_what_moves_the_plant():
    u_max, noise = 2.0, 0.15
    env = ViscoElasticRestToRestEnv(case="B", u_max=u_max, force_noise=noise)
    joint, dt = env.episode_joint, env.task.dt
    draws = []
    action = 0.4
    for seed in range(12):
        env.reset(seed=seed)
        for _ in range(env.task.max_steps):
            before = env.state
            _, _, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
            force = info["disturbance"]["force_noise"]
            draws.append(force)
            # the plant moved under the normalised force action + noise / u_max, held over the step
            expected = joint.step(before, float(np.float32(action)) + force / u_max, dt)
            np.testing.assert_allclose(env.state, expected, rtol=1e-11, atol=1e-12)
            assert info["disturbance"]["impulse"] is False
            if terminated or truncated:
                break
    draws = np.array(draws)
    count = len(draws)
    assert count > 5000
    sigma = noise * u_max  # 0.3 N
    assert abs(draws.mean()) < 5 * sigma / np.sqrt(count)
    # the sample deviation of a Gaussian has a relative standard error 1/sqrt(2 n) (< 1 % here)
    assert abs(draws.std() / sigma - 1.0) < 5 / np.sqrt(2 * count)
    assert len(np.unique(draws)) == count  # drawn at every step


def test_the_same_seed_gives_the_same_noise_and_another_seed_other_noise():
    env = ViscoElasticRestToRestEnv(force_noise=0.1)
    actions = np.zeros(50)
    first = [info["disturbance"]["force_noise"] for info in rollout(env, 3, actions)[2]]
    again = [info["disturbance"]["force_noise"] for info in rollout(env, 3, actions)[2]]
    other = [info["disturbance"]["force_noise"] for info in rollout(env, 4, actions)[2]]
    assert first == again and first != other


def test_the_impulse_fires_exactly_once_per_episode_inside_its_window():
    window, velocity = (1.0, 3.0), 0.5
    env = ViscoElasticRestToRestEnv(case="C", impulse=(velocity, window))
    joint, dt = env.task.joint, env.task.dt
    times = []
    for seed in range(60):
        _, _, infos = rollout(env, seed, np.zeros(env.task.max_steps))
        fired = [i for i, info in enumerate(infos) if info["disturbance"]["impulse"]]
        assert len(fired) == 1
        step = fired[0]
        kick_time = infos[step]["time"] - dt  # given at the start of that step
        assert window[0] - 1e-9 <= kick_time <= window[1] + 1e-9
        assert env.impulse_time == pytest.approx(kick_time)
        # from rest without force the joint stays at rest until the kick; then it moves as the joint
        # from (q, theta, q', theta') = (0, 0, 0, velocity) does
        assert np.all(infos[step - 1]["physical_state"] == 0.0)
        expected = joint.step(joint.to_decoupled([0.0, 0.0, 0.0, velocity]), 0.0, dt)
        np.testing.assert_allclose(infos[step]["state"], expected, rtol=1e-12, atol=1e-15)
        times.append(kick_time)
    times = np.array(times)
    # drawn uniformly over the 41 step times 1.00, 1.05, ..., 3.00 s
    assert times.min() < 1.2 and times.max() > 2.8 and len(np.unique(np.round(times / dt))) > 25


def test_an_impulse_on_the_first_step_and_an_episode_that_ends_before_it():
    env = ViscoElasticRestToRestEnv(impulse=(-1.0, (0.0, 0.0)))
    _, _, infos = rollout(env, 0, np.zeros(3))
    assert [info["disturbance"]["impulse"] for info in infos] == [False, True, False, False]
    assert infos[1]["physical_state"][3] < 0.0
    late = ViscoElasticRestToRestEnv(time_limit=1.0, impulse=(1.0, (0.9, 0.95)))
    assert late.task.disturbances.impulse_steps == (18, 19)
    _, _, infos = rollout(late, 0, np.zeros(10))  # the episode is stopped after 10 steps, before the kick
    assert not any(info["disturbance"]["impulse"] for info in infos)


def test_model_mismatch_reports_the_nominal_joint_while_the_plant_differs():
    mismatch = 0.2
    env = ViscoElasticRestToRestEnv(case="A", model_mismatch=mismatch)
    nominal = ViscoElasticRestToRestEnv(case="A")
    actions = np.where(np.arange(120) < 60, 1.0, -1.0)
    plants = []
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        nominal_obs, nominal_info = nominal.reset(seed=seed)
        assert info["parameters"] == nominal_info["parameters"]
        assert env.episode_joint == nominal.episode_joint
        assert np.array_equal(obs, nominal_obs)
        plant = env.plant_joint
        assert plant != env.episode_joint and plant.u_max == env.episode_joint.u_max
        for name in ("m", "b", "k", "d"):
            ratio = getattr(plant, name) / getattr(env.episode_joint, name)
            assert 1 - mismatch <= ratio <= 1 + mismatch
        plants.append(plant)
        observations, _, infos = rollout(env, seed, actions)
        nominal_observations, _, _ = rollout(nominal, seed, actions)
        assert not np.allclose(observations[1:, :4], nominal_observations[1:, :4], rtol=1e-3)
        # the plant's motion is that of an undisturbed env with the plant's parameters, in physical terms
        exact = ViscoElasticRestToRestEnv(case="A")
        parameters = {name: getattr(plant, name) for name in ("m", "b", "k", "d")}
        exact.reset(options={"parameters": parameters})
        for step, action in enumerate(actions):
            _, _, _, _, exact_info = exact.step(np.array([action], dtype=np.float32))
            np.testing.assert_allclose(infos[step + 1]["physical_state"], exact_info["physical_state"], rtol=1e-12, atol=1e-12)
            # and it is reported in the nominal joint's coordinates of eq. (2)
            np.testing.assert_allclose(
                infos[step + 1]["state"], env.episode_joint.to_decoupled(exact_info["physical_state"]), rtol=1e-12, atol=1e-12
            )
    assert len({plant.k for plant in plants}) == 4  # drawn per episode


def test_model_mismatch_with_the_family_perturbs_each_episodes_joint():
    env = ViscoElasticRestToRestEnv(**FAMILY, model_mismatch=0.1)
    plain = ViscoElasticRestToRestEnv(**FAMILY)
    for seed in range(5):
        _, info = env.reset(seed=seed)
        plain.reset(seed=seed)
        assert env.episode_joint == plain.episode_joint != env.plant_joint
        assert info["parameters"]["k"] == env.episode_joint.k
        assert 0.9 <= env.plant_joint.k / env.episode_joint.k <= 1.1


def test_a_start_set_by_options_is_the_nominal_state_under_mismatch():
    env = ViscoElasticRestToRestEnv(model_mismatch=0.3)
    start = [1.0, 0.2, -0.5, 0.3]
    env.reset(seed=0, options={"initial_decoupled_state": start})
    np.testing.assert_allclose(env.state, start, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
@pytest.mark.parametrize(
    "kwargs",
    [
        {"force_noise": 0.2},
        {"impulse": (0.4, (0.2, 0.8))},
        {"model_mismatch": 0.3},
        {**FAMILY, "target_range": (0.2, 0.6), "force_noise": 0.1, "impulse": (-0.3, (0.0, 1.0)), "model_mismatch": 0.2},
        {"force_noise": 40.0},  # far beyond the bounds: both envs clip the same
    ],
)
def test_the_vector_env_equals_single_envs_bit_for_bit_under_disturbances(kwargs, autoreset_mode):
    """Copy i of the vector env (seed s) is the single env seeded s + i, through autoresets and restarts."""
    kwargs = {"case": "B", "time_limit": 1.2, "tolerance": 0.5, "target": 0.3, **kwargs}
    count = 3
    vector = ViscoElasticRestToRestVectorEnv(num_envs=count, autoreset_mode=autoreset_mode, **kwargs)
    singles = [ViscoElasticRestToRestEnv(**kwargs) for _ in range(count)]
    vec_obs, vec_info = vector.reset(seed=5)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=5 + i)
        assert np.array_equal(obs, vec_obs[i]) and np.array_equal(info["state"], vec_info["state"][i])
        assert env.plant_joint == vector.plant_joints[i] and env.episode_joint == vector.joints[i]
    rng = np.random.default_rng(2)
    restart = np.zeros(count, dtype=bool)
    ended = kicks = clipped = 0
    for _ in range(150):
        actions = rng.uniform(-1.2, 1.2, size=(count, 1)).astype(np.float32)
        vec_obs, vec_rew, vec_term, vec_trunc, vec_info = vector.step(actions)
        for i, env in enumerate(singles):
            if restart[i]:
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
            if autoreset_mode == "same_step" and (terminated or truncated):
                final = vec_info["final_info"]
                assert np.array_equal(obs, vec_info["final_obs"][i])
                assert np.array_equal(info["state"], final["state"][i])
                assert info["disturbance"]["force_noise"] == final["disturbance_force_noise"][i]
                assert info["disturbance"]["impulse"] == final["disturbance_impulse"][i]
                kicks += info["disturbance"]["impulse"]
                obs, info = env.reset()
            else:
                assert np.array_equal(info["state"], vec_info["state"][i])
                assert info["disturbance"]["force_noise"] == vec_info["disturbance_force_noise"][i]
                assert info["disturbance"]["impulse"] == vec_info["disturbance_impulse"][i]
                kicks += info["disturbance"]["impulse"]
            np.testing.assert_allclose(info["physical_state"], vec_info["physical_state"][i], rtol=1e-14, atol=1e-14)
            assert np.array_equal(obs, vec_obs[i])
            clipped += bool(np.any(np.abs(obs[:4]) == env.observation_space.high[:4]))
            assert reward == vec_rew[i] and (terminated, truncated) == (vec_term[i], vec_trunc[i])
            assert env.plant_joint == vector.plant_joints[i]
            restart[i] = autoreset_mode == "next_step" and (terminated or truncated)
            ended += terminated or truncated
    assert ended >= 3 * count
    if "impulse" in kwargs:
        assert kicks >= ended - count
    if kwargs.get("force_noise") == 40.0:
        assert clipped >= 10


@pytest.mark.parametrize(
    "kwargs",
    [
        {"case": "A", "impulse": (2.0, (0.0, 30.0)), "model_mismatch": 0.3},
        {**FAMILY, "impulse": (-1.0, (0.0, 5.0)), "model_mismatch": 0.2},
        {"m": 0.05, "b": 2.0, "k": 50.0, "d": 0.0, "impulse": (3.0, (1.0, 2.0)), "model_mismatch": 0.5},
    ],
)
def test_observation_bounds_hold_under_impulse_and_mismatch(kwargs):
    """The widened bounds hold for the harshest open-loop inputs over whole episodes, kick and plant included."""
    env = ViscoElasticRestToRestEnv(**kwargs)
    plain = ViscoElasticRestToRestEnv(
        **{key: value for key, value in kwargs.items() if key not in ("impulse", "model_mismatch")}
    )
    high = env.observation_space.high
    assert np.all(high[:4] >= plain.observation_space.high[:4])
    horizon = env.task.max_steps
    for seed in range(6):
        env.reset(seed=seed)
        period = max(1, round(np.pi / (env.plant_joint.natural_frequency * env.task.dt)))
        sign = 1.0 if kwargs["impulse"][0] > 0 else -1.0  # the kick along the force: the worst case
        actions = [sign * np.ones(horizon), sign * np.where((np.arange(horizon) // period) % 2 == 0, 1.0, -1.0)][seed % 2]
        for i in range(horizon):
            obs, _, terminated, truncated, _ = env.step(np.array([actions[i]], dtype=np.float32))
            assert np.all(np.abs(obs) < high), (seed, i, obs, high)
            if terminated or truncated:
                break


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"force_noise": -0.1}, r"force_noise must be >= 0 \(admissible range \[0, inf\)\)"),
        ({"force_noise": float("nan")}, "force_noise must be finite"),
        ({"force_noise": "0.1"}, "force_noise must be a real number"),
        ({"model_mismatch": 1.0}, r"model_mismatch must lie in \[0, 1\)"),
        ({"model_mismatch": -0.2}, "model_mismatch must be >= 0"),
        ({"impulse": 0.5}, r"impulse must be None or \(velocity in m/s, \(t_low, t_high\) in s\)"),
        ({"impulse": "ab"}, "impulse must be None or"),
        ({"impulse": (0.5,)}, "impulse must be None or"),
        ({"impulse": (0.0, (1.0, 2.0))}, r"impulse velocity \(impulse\[0\], m/s\) must be nonzero"),
        ({"impulse": (float("inf"), (1.0, 2.0))}, r"impulse velocity \(impulse\[0\], m/s\) must be finite"),
        ({"impulse": (0.5, 1.0)}, r"impulse\[1\] must be a time window \(t_low, t_high\) in s"),
        ({"impulse": (0.5, (-1.0, 2.0))}, r"impulse window start \(impulse\[1\]\[0\], s\) must be >= 0"),
        ({"impulse": (0.5, (3.0, 2.0))}, r"impulse window \(t_low, t_high\) must have 0 <= t_low <= t_high"),
        ({"impulse": (0.5, (1.01, 1.04))}, r"impulse window .* contains no step time j \* dt"),
        ({"impulse": (0.5, (40.0, 50.0))}, r"impulse window .* contains no step time j \* dt .* in \[0, 31.6"),
    ],
)
def test_bad_disturbances_raise_a_value_error_naming_the_keyword_and_its_range(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ViscoElasticRestToRestEnv(**kwargs)
    with pytest.raises(ValueError, match=message):
        ViscoElasticRestToRestVectorEnv(num_envs=2, **kwargs)


def test_the_disturbed_env_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(
        ViscoElasticRestToRestEnv(**FAMILY, force_noise=0.1, impulse=(0.5, (1.0, 2.0)), model_mismatch=0.1),
        skip_render_check=True,
    )


def test_joint_step_is_the_exact_zoh_of_the_independent_matrix_exponential():
    """The reference of the noise test, joint.step, agrees with scipy's expm of the augmented system."""
    from scipy.linalg import expm

    joint, dt = ViscoElasticJoint(k=2.0), 0.05
    augmented = np.zeros((5, 5))
    augmented[:4, :4], augmented[:4, 4] = joint.state_matrix, joint.input_matrix
    transition = expm(augmented * dt)
    state, u = np.array([0.1, -0.2, 0.3, 0.4]), 0.7
    np.testing.assert_allclose(joint.step(state, u, dt), transition[:4, :4] @ state + transition[:4, 4] * u, rtol=1e-12)


def test_the_disturbed_vector_env_trains_through_the_stable_baselines3_adapter():
    """A 64-step PPO smoke on the family with every disturbance, through envs.sb3 (its infos split per copy)."""
    from stable_baselines3 import PPO

    from envs.sb3 import make_sb3_vec_env

    kwargs = {"force_noise": 0.1, "impulse": (0.5, (0.0, 0.2)), "model_mismatch": 0.1, "time_limit": 0.5}
    vec_env = make_sb3_vec_env("ViscoElasticRestToRestRandom-v0", num_envs=2, **kwargs)
    vec_env.seed(0)
    assert vec_env.reset().shape == (2, 9)
    for _ in range(10):
        _, _, dones, infos = vec_env.step(np.zeros((2, 1), dtype=np.float32))
    assert dones.all() and infos[0]["terminal_observation"].shape == (9,)
    assert {"disturbance_force_noise", "disturbance_impulse"} <= set(infos[0])
    model = PPO("MlpPolicy", vec_env, n_steps=32, batch_size=32, policy_kwargs={"net_arch": [8]}, device="cpu", seed=0)
    model.learn(total_timesteps=64)
