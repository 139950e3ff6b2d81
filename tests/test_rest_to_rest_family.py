"""The randomised rest-to-rest family ``ViscoElasticRestToRestRandom-v0`` and per-parameter spreads (issue 11, item 3)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_task import PRESETS, make_rest_to_rest_task
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv

FAMILY = "ViscoElasticRestToRestRandom-v0"
# The ranges of issue 11, written out independently of the registered relative spreads.
RANGES = {"m": (0.4, 0.6), "b": (0.4, 0.6), "k": (0.5, 2.0), "d": (0.5, 1.5), "target": (5.0, 15.0)}


def family_kwargs(**overrides):
    return {**envs.ENV_IDS[FAMILY][2], **overrides}


def draws(env, count, seed=0):
    """``count`` episodes' parameters and targets, from one seeded reset and then unseeded ones."""
    rows = []
    for episode in range(count):
        _, info = env.reset(seed=seed if episode == 0 else None)
        rows.append({**info["parameters"], "target": info["target"]})
    return rows


def test_the_family_is_registered_with_its_kwargs_and_hyperparameters():
    import yaml

    env = gym.make(FAMILY)
    task = env.unwrapped.task
    assert task.parameter_spread == (0.2, 0.2, 0.6, 0.5)
    assert task.target_range == (5.0, 15.0)
    assert task.extra_names == ("target", "m", "b", "k", "d")
    assert env.observation_space.shape == (9,)
    for algo in ("ppo", "sac", "tqc", "crossq"):
        with open(f"agents/hyperparams/{algo}.yml") as file:
            blocks = yaml.load(file.read(), Loader=yaml.UnsafeLoader)
        family, preset = dict(blocks[FAMILY]), dict(blocks["ViscoElasticRestToRest-v0"])
        # the preset's settings, and its wrappers with the goal errors at 3 and 30 goal boxes appended (issue 28)
        zooms = [{"envs.wrappers.GoalZoom": {"factor": 3.0}}, {"envs.wrappers.GoalZoom": {"factor": 30.0}}]
        assert family.pop("env_wrapper") == [*preset.pop("env_wrapper"), *zooms]
        assert family == preset


def test_the_ranges_are_respected_and_spanned_over_many_resets():
    env = gym.make(FAMILY).unwrapped
    rows = draws(env, 2000)
    for name, (low, high) in RANGES.items():
        values = np.array([row[name] for row in rows])
        assert values.min() >= low * (1 - 1e-12) and values.max() <= high * (1 + 1e-12), name
        # spanned: within 2 % of the width of both ends (the chance to miss one end is 0.98^2000 ~ 3e-18)
        width = high - low
        assert values.min() < low + 0.02 * width and values.max() > high - 0.02 * width, name
        # uniform: the mean of 2000 draws lies within 5 standard errors of the centre
        assert abs(values.mean() - (low + high) / 2) < 5 * width / np.sqrt(12 * len(values)), name
    assert all(row["u_max"] == 1.0 for row in rows)


def test_every_eigenvalue_regime_occurs():
    """Real distinct and complex eigenvalues both occur, and episodes straddle the coincident surface.

    The coincident case B (zeta = omega) is a surface in (m, b, k, d): a uniform draw lands on it
    with probability 0, so it is shown to lie inside the family (the three presets of Sect. V are
    members) and to be approached arbitrarily closely by drawn episodes.
    """
    env = gym.make(FAMILY).unwrapped
    rows = draws(env, 1000, seed=1)
    joints = [envs.ViscoElasticJoint(**{key: row[key] for key in ("m", "b", "k", "d")}) for row in rows]
    cases = [joint.eigenvalue_case for joint in joints]
    assert cases.count("real-distinct") > 50 and cases.count("complex") > 50
    closeness = [abs(joint.damping_rate / joint.natural_frequency - 1.0) for joint in joints]
    assert min(closeness) < 1e-3
    for case in ("A", "B", "C"):
        preset = PRESETS[case]
        for name in ("m", "b", "k", "d", "target"):
            low, high = RANGES[name]
            assert low <= preset[name] <= high, (case, name)
    expected = {"A": "real-distinct", "B": "coincident", "C": "complex"}
    for case, regime in expected.items():
        params = {name: PRESETS[case][name] for name in ("m", "b", "k", "d")}
        env.reset(options={"parameters": params})
        assert env.episode_joint.eigenvalue_case == regime


def test_the_same_seed_gives_the_same_episodes_and_another_seed_others():
    first, second = gym.make(FAMILY).unwrapped, gym.make(FAMILY).unwrapped
    assert draws(first, 20, seed=7) == draws(second, 20, seed=7)
    assert draws(first, 20, seed=7) != draws(second, 20, seed=8)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(300, 1)).astype(np.float32)
    traces = []
    for env in (first, second):
        obs, _ = env.reset(seed=3)
        trace = [obs]
        for action in actions:
            obs, *_ = env.step(action)
            trace.append(obs)
        traces.append(np.array(trace))
    assert np.array_equal(traces[0], traces[1])


def test_observation_bounds_hold_for_random_and_bang_bang_actions_over_whole_episodes():
    """Whole episodes to the time limit (no goal is reached by chance) stay strictly inside the bounds."""
    env = gym.make(FAMILY).unwrapped
    high = env.observation_space.high
    rng = np.random.default_rng(5)
    episodes = 0
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        joint = env.episode_joint
        period = max(1, round(np.pi / (joint.natural_frequency * env.task.dt)))
        resonant = np.where((np.arange(env.task.max_steps) // period) % 2 == 0, 1.0, -1.0)  # bang-bang at resonance
        random = rng.uniform(-1, 1, size=env.task.max_steps)
        actions = [random, np.ones(env.task.max_steps), resonant][seed % 3]
        assert env.observation_space.contains(obs)
        for i in range(env.task.max_steps):
            obs, _, terminated, truncated, _ = env.step(np.array([actions[i]], dtype=np.float32))
            assert np.all(np.abs(obs) < high), (seed, i)
            if terminated or truncated:
                break
        episodes += truncated
    assert episodes >= 8  # most episodes ran to the time limit: the bounds were tested over the whole horizon


def test_hiding_the_parameters_shortens_the_observation_and_keeps_the_rest():
    shown = gym.make(FAMILY).unwrapped
    hidden = gym.make(FAMILY, observe_parameters=False).unwrapped
    assert hidden.observation_space.shape == (4,) and shown.observation_space.shape == (9,)
    assert np.array_equal(hidden.observation_space.high, shown.observation_space.high[:4])
    obs_shown, info_shown = shown.reset(seed=11)
    obs_hidden, info_hidden = hidden.reset(seed=11)
    assert obs_hidden.shape == (4,) and np.array_equal(obs_hidden, obs_shown[:4])
    assert info_hidden["parameters"] == info_shown["parameters"]  # the info still reports them
    np.testing.assert_allclose(
        obs_shown[4:],
        [
            info_shown["target"] / 10.0,
            info_shown["parameters"]["m"] / 0.5,
            info_shown["parameters"]["b"] / 0.5,
            info_shown["parameters"]["k"] / 1.25,
            info_shown["parameters"]["d"] / 1.0,
        ],
        rtol=1e-6,
    )
    for _ in range(50):
        action = np.array([0.8], dtype=np.float32)
        obs_shown, *_ = shown.step(action)
        obs_hidden, *_ = hidden.step(action)
        assert np.array_equal(obs_hidden, obs_shown[:4])
    vector = ViscoElasticRestToRestVectorEnv(num_envs=2, **family_kwargs(observe_parameters=False))
    assert vector.reset(seed=0)[0].shape == (2, 4)


@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
def test_the_vector_env_equals_single_envs_bit_for_bit_on_the_family(autoreset_mode):
    """Copy i of a vector env reset with seed s equals a single env reset with seed s + i, through autoresets."""
    kwargs = family_kwargs(time_limit=1.5, tolerance=0.5, target_range=(0.2, 0.6))
    count = 3
    vector = ViscoElasticRestToRestVectorEnv(num_envs=count, autoreset_mode=autoreset_mode, **kwargs)
    singles = [ViscoElasticRestToRestEnv(**kwargs) for _ in range(count)]
    vec_obs, vec_info = vector.reset(seed=20)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=20 + i)
        assert np.array_equal(obs, vec_obs[i]) and info["target"] == vec_info["target"][i]
        assert env.episode_joint == vector.joints[i]
    rng = np.random.default_rng(1)
    restart = np.zeros(count, dtype=bool)
    ended = reached = 0
    for _ in range(200):
        actions = rng.uniform(-1.2, 1.2, size=(count, 1)).astype(np.float32)
        vec_obs, vec_rew, vec_term, vec_trunc, vec_info = vector.step(actions)
        for i, env in enumerate(singles):
            if restart[i]:
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
            if autoreset_mode == "same_step" and (terminated or truncated):
                assert np.array_equal(obs, vec_info["final_obs"][i])
                assert np.array_equal(info["state"], vec_info["final_info"]["state"][i])
                obs, info = env.reset()
            else:
                assert np.array_equal(info["state"], vec_info["state"][i])
                assert info["time"] == vec_info["time"][i]
            assert np.array_equal(obs, vec_obs[i])
            assert reward == vec_rew[i] and (terminated, truncated) == (vec_term[i], vec_trunc[i])
            assert env.episode_joint == vector.joints[i] and env.episode_target == vec_info["target"][i]
            restart[i] = autoreset_mode == "next_step" and (terminated or truncated)
            ended += terminated or truncated
            reached += terminated
    assert ended >= 3 * count and reached >= 1


def test_a_mapping_of_spreads_randomises_only_the_named_parameters():
    env = ViscoElasticRestToRestEnv(case="C", parameter_spread={"k": 0.5})
    assert env.task.extra_names == ("k",) and env.observation_space.shape == (5,)
    rows = draws(env, 200)
    assert all(row["m"] == 0.5 and row["b"] == 0.5 and row["d"] == 1.0 for row in rows)
    stiffness = np.array([row["k"] for row in rows])
    assert stiffness.min() >= 1.0 and stiffness.max() <= 3.0 and stiffness.std() > 0.3
    assert env.observation_space.high[4] == pytest.approx(1.5)


def test_the_float_form_is_the_mapping_with_four_equal_spreads():
    as_float = ViscoElasticRestToRestEnv(case="B", parameter_spread=0.3, target_range=(3.0, 12.0))
    as_mapping = ViscoElasticRestToRestEnv(
        case="B", parameter_spread={"m": 0.3, "b": 0.3, "k": 0.3, "d": 0.3}, target_range=(3.0, 12.0)
    )
    assert as_float.task.parameter_spread == as_mapping.task.parameter_spread == (0.3, 0.3, 0.3, 0.3)
    assert np.array_equal(as_float.observation_space.high, as_mapping.observation_space.high)
    assert draws(as_float, 10, seed=4) == draws(as_mapping, 10, seed=4)


def test_the_time_limit_and_bounds_follow_the_per_parameter_spreads():
    """The default time limit is five rigid-body times of the heaviest joint to the farthest target."""
    task = make_rest_to_rest_task(**family_kwargs())
    heaviest = 0.6 + 0.6
    assert task.time_limit == pytest.approx(5 * 2 * np.sqrt(heaviest * 15.0 / 1.0))
    light = make_rest_to_rest_task(k=1.25, parameter_spread={"k": 0.6, "d": 0.5})
    assert light.time_limit == pytest.approx(5 * 2 * np.sqrt(1.0 * 10.0))
    # the extras' bounds: r_f up to 15 m of the nominal 10, each factor up to 1 + spread
    np.testing.assert_allclose(task.observation_bound()[4:], [1.5, 1.2, 1.2, 1.6, 1.5])


@pytest.mark.parametrize(
    ("spread", "name"),
    [
        ({"q": 0.1}, "'q'"),
        ({"k": 1.0}, r"parameter_spread\['k'\]"),
        ({"m": -0.1}, r"parameter_spread\['m'\]"),
        ({"d": float("nan")}, r"parameter_spread\['d'\]"),
        ({"b": "x"}, r"parameter_spread\['b'\]"),
        (1.5, "parameter_spread"),
    ],
)
def test_bad_spreads_are_named(spread, name):
    with pytest.raises(ValueError, match=name):
        ViscoElasticRestToRestEnv(parameter_spread=spread)


def test_bad_observe_parameters_is_named():
    with pytest.raises(ValueError, match="observe_parameters"):
        ViscoElasticRestToRestEnv(observe_parameters="no")
