"""The randomised VSA families of issue 11: each episode draws its final time, inertia and initial rate."""

from __future__ import annotations

import math
from collections import Counter

import gymnasium as gym
import numpy as np
import pytest

import envs
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_task import VSATask
from envs.vsa_vector import VSAEnergyPumpingVectorEnv

FAMILIES = ["VSAEnergyPumpingLinearRandom-v0", "VSAEnergyPumpingCubicRandom-v0"]
SHORT = {"final_time_range": (0.05, 0.3), "inertia_spread": 0.2, "initial_rate_range": (0.5, 1.5)}
"""The families' randomisation with short horizons (5 to 30 steps), for tests that run many episodes."""


@pytest.mark.parametrize("env_id", FAMILIES)
def test_the_registered_families_draw_within_their_ranges(env_id):
    env = gym.make(env_id).unwrapped
    assert env.task.final_time_range == (1.0, 4.0) and env.task.step_range == (100, 400)
    seen_steps = set()
    for seed in range(300):
        env.reset(seed=seed)
        episode = env.episode_task
        assert isinstance(episode, VSATask) and not episode.randomized
        assert 1.0 - 1e-12 <= episode.final_time <= 4.0 + 1e-12
        assert episode.final_time == episode.steps * episode.dt  # a whole number of steps
        assert 0.8 <= episode.joint.inertia <= 1.2
        assert episode.initial_state[0] == 0.0 and 0.5 <= episode.initial_state[1] <= 1.5
        assert episode.joint.soft == env.task.joint.soft and episode.joint.stiff == env.task.joint.stiff
        assert episode.objective == env.task.objective and episode.dt == env.task.dt == 0.01
        assert env.plant_joint is episode.joint  # no model mismatch
        seen_steps.add(episode.steps)
    assert len(seen_steps) > 150  # many of the 301 admissible step counts


def test_the_number_of_steps_is_uniform_over_the_admissible_counts():
    """(0.015, 0.043) s at dt = 0.01 s admits 2, 3 and 4 steps (not 1 or 5), each with probability 1/3."""
    env = VSAEnergyPumpingEnv(final_time_range=(0.015, 0.043))
    assert env.task.step_range == (2, 4)
    draws = 3000
    counts = Counter()
    for seed in range(draws):
        env.reset(seed=seed)
        counts[env.episode_task.steps] += 1
    assert set(counts) == {2, 3, 4}
    sigma = math.sqrt(draws * (1 / 3) * (2 / 3))
    for count in counts.values():
        assert abs(count - draws / 3) < 4 * sigma
    # A range of exactly one step count, at its ends.
    env = VSAEnergyPumpingEnv(final_time_range=(0.03, 0.03))
    env.reset(seed=0)
    assert env.episode_task.steps == 3 and env.episode_task.final_time == 3 * 0.01


def test_each_episode_ends_at_its_own_final_time():
    env = VSAEnergyPumpingEnv(spring="cubic", **SHORT)
    lengths = set()
    for seed in range(8):
        env.reset(seed=seed)
        steps = 0
        terminated = False
        while not terminated:
            _, _, terminated, truncated, info = env.step(np.array([1.0], dtype=np.float32))
            steps += 1
            assert not truncated
        assert steps == env.episode_task.steps
        assert info["time"] == pytest.approx(env.episode_task.final_time, rel=1e-12)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.array([1.0], dtype=np.float32))
        lengths.add(steps)
    assert len(lengths) > 1


def test_same_seed_same_episodes_and_another_seed_another():
    first, second = VSAEnergyPumpingEnv(spring="cubic", **SHORT), VSAEnergyPumpingEnv(spring="cubic", **SHORT)
    obs_a, _ = first.reset(seed=11)
    obs_b, _ = second.reset(seed=11)
    assert np.array_equal(obs_a, obs_b) and first.episode_task == second.episode_task
    for _ in range(3):  # later episodes continue the generator alike
        first.reset()
        second.reset()
        assert first.episode_task == second.episode_task
    second.reset(seed=12)
    first.reset(seed=11)
    assert first.episode_task != second.episode_task


def test_the_observation_carries_the_final_time_and_inertia_unless_hidden():
    visible = VSAEnergyPumpingEnv(**SHORT)
    hidden = VSAEnergyPumpingEnv(observe_parameters=False, **SHORT)
    assert visible.observation_space.shape == (5,) and hidden.observation_space.shape == (3,)
    assert visible.task.extra_names == ("final_time", "inertia") and hidden.task.extra_names == ()
    for seed in range(5):
        obs, _ = visible.reset(seed=seed)
        short, _ = hidden.reset(seed=seed)
        episode = visible.episode_task
        assert hidden.episode_task == episode  # hiding changes the observation only
        assert np.array_equal(obs[:3], short)
        assert obs[3] == np.float32(episode.steps / 30)  # T / T_max
        assert obs[4] == np.float32(episode.joint.inertia / 1.0)  # M / M_nom
        for _ in range(3):
            obs, *_ = visible.step(np.array([0.3], dtype=np.float32))
            short, *_ = hidden.step(np.array([0.3], dtype=np.float32))
            assert np.array_equal(obs[:3], short) and obs[3] == np.float32(episode.steps / 30)
    # Only the randomised quantities are carried.
    assert VSAEnergyPumpingEnv(initial_rate_range=(0.5, 1.5)).observation_space.shape == (3,)
    assert VSAEnergyPumpingEnv(inertia_spread=0.1).task.extra_names == ("inertia",)


def test_the_time_remaining_and_the_scales_are_as_documented():
    """Entry 2 is (T - t)/T of the episode's own T; entries 0 and 1 use the nominal task's scales."""
    env = VSAEnergyPumpingEnv(spring="cubic", **SHORT)
    obs, info = env.reset(seed=3)
    steps = env.episode_task.steps
    assert obs[2] == 1.0
    obs, _, _, _, info = env.step(np.array([-1.0], dtype=np.float32))
    assert obs[2] == np.float32(1.0 - 1 / steps)
    assert obs[0] == np.float32(info["deflection"] / env.task.deflection_scale)
    assert obs[1] == np.float32(info["deflection_rate"] / env.task.rate_scale)
    assert env.task.deflection_scale == VSAEnergyPumpingEnv(spring="cubic").task.deflection_scale


@pytest.mark.parametrize("spring", ["linear", "cubic"])
def test_observations_stay_inside_the_bounds_for_random_actions(spring):
    env = VSAEnergyPumpingEnv(spring=spring, final_time_range=(1.0, 4.0), inertia_spread=0.2, initial_rate_range=(0.5, 1.5))
    rng = np.random.default_rng(0)
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        assert env.observation_space.contains(obs)
        terminated = False
        while not terminated:
            obs, _, terminated, _, _ = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
            assert env.observation_space.contains(obs)


def test_the_most_energetic_cubic_episode_pumped_stays_unclipped():
    """The lightest link, the fastest start and the longest horizon, pumped at every half swing.

    Soft while |phi| grows, stiff while it shrinks: the stiffness rises at every turning point, which
    is where a switch stores the most energy, and falls at phi = 0, where it costs none. Its
    deflection and rate observations stay strictly inside the randomised bound, so no clipping hides
    the state.
    """
    env = VSAEnergyPumpingEnv(
        spring="cubic", inertia=0.8, final_time_range=(4.0, 4.0), inertia_spread=1e-6, initial_rate_range=(1.4999, 1.5)
    )
    obs, info = env.reset(seed=0)
    bound = env.task.observation_bound
    peak = 0.0
    terminated = False
    while not terminated:
        outward = info["deflection"] * info["deflection_rate"] >= 0.0
        obs, _, terminated, _, info = env.step(np.array([-1.0 if outward else 1.0], dtype=np.float32))
        assert env.observation_space.contains(obs)
        peak = max(peak, float(np.max(np.abs(obs[:2]))))
    assert 100.0 < peak < bound  # beyond the fixed tasks' bound of 100, inside the families' one


def test_episode_task_is_the_task_when_nothing_is_randomised_and_describes_the_episode_otherwise():
    env = VSAEnergyPumpingEnv(spring="cubic")
    env.reset(seed=0)
    assert env.episode_task is env.task and env.plant_joint is env.task.joint
    env.reset(options={"initial_state": (0.2, -0.5)})
    assert np.array_equal(env.episode_task.initial_state, [0.2, -0.5]) and env.episode_task.final_time == env.task.final_time
    env.reset()
    assert env.episode_task is env.task
    # A fixed env built from an episode's task runs that episode bit for bit.
    family = VSAEnergyPumpingEnv(spring="cubic", **SHORT)
    family.reset(seed=4)
    episode = family.episode_task
    fixed = VSAEnergyPumpingEnv(
        spring="cubic",
        inertia=episode.joint.inertia,
        final_time=episode.final_time,
        initial_deflection=float(episode.initial_state[0]),
        initial_rate=float(episode.initial_state[1]),
    )
    fixed.reset(seed=0)
    rng = np.random.default_rng(1)
    terminated = False
    while not terminated:
        action = rng.uniform(-1, 1, size=1).astype(np.float32)
        _, _, terminated, _, info = family.step(action)
        _, _, fixed_terminated, _, fixed_info = fixed.step(action)
        assert np.array_equal(info["state"], fixed_info["state"]) and terminated == fixed_terminated


def _compare_vector_with_singles(kwargs, autoreset_mode, count=3, steps=120, seed=7):
    """Copy i of a vector env reset with ``seed`` against a single env reset with ``seed + i``, step by step."""
    vector = VSAEnergyPumpingVectorEnv(num_envs=count, autoreset_mode=autoreset_mode, **kwargs)
    singles = [VSAEnergyPumpingEnv(**kwargs) for _ in range(count)]
    vec_obs, _ = vector.reset(seed=seed)
    for i, env in enumerate(singles):
        obs, _ = env.reset(seed=seed + i)
        assert np.array_equal(obs, vec_obs[i]) and env.episode_task == vector.episode_tasks[i]
    rng = np.random.default_rng(0)
    restart = np.zeros(count, dtype=bool)
    lengths: set[int] = set()
    ended = 0
    for _ in range(steps):
        actions = rng.uniform(-1.2, 1.2, size=(count, 1)).astype(np.float32)
        vec_obs, vec_rew, vec_term, vec_trunc, vec_info = vector.step(actions)
        for i, env in enumerate(singles):
            if restart[i]:  # next-step autoreset: the copy restarted and ignored its action
                obs, info = env.reset()
                reward, terminated = 0.0, False
            else:
                obs, reward, terminated, _, info = env.step(actions[i])
            if terminated:
                lengths.add(env.episode_task.steps)
                ended += 1
                if autoreset_mode == "same_step":
                    assert np.array_equal(obs, vec_info["final_obs"][i])
                    assert np.array_equal(info["state"], vec_info["final_info"]["state"][i])
                    obs, info = env.reset()
            assert np.array_equal(obs, vec_obs[i])
            assert reward == vec_rew[i] and terminated == vec_term[i] and not vec_trunc[i]
            assert np.array_equal(info["state"], vec_info["state"][i]) and info["time"] == vec_info["time"][i]
            if "disturbance" in info:
                assert info["disturbance"]["torque"] == vec_info["disturbance"]["torque"][i]
            assert env.episode_task == vector.episode_tasks[i] and env.plant_joint == vector.plant_joints[i]
            restart[i] = terminated and autoreset_mode == "next_step"
    return lengths, ended


@pytest.mark.parametrize("autoreset_mode", ["next_step", "same_step"])
@pytest.mark.parametrize(
    "kwargs",
    [
        {"spring": "linear", **SHORT},
        {"spring": "cubic", **SHORT},
        {"spring": "cubic", "observe_parameters": False, "reward": "terminal", **SHORT},
        {"spring": "linear", "objective": "link_velocity", "reward_measure": "energy", **SHORT},
        {"spring": "cubic", "reward_measure": "total_energy", "inertia_spread": 0.3, **SHORT},
        {"soft": np.sinh, "stiff": lambda p: 4.0 * np.sinh(p), "final_time_range": (0.05, 0.2)},
    ],
)
def test_vector_env_equals_single_envs_bit_for_bit_on_the_family(kwargs, autoreset_mode):
    lengths, ended = _compare_vector_with_singles(kwargs, autoreset_mode)
    assert len(lengths) >= 3 and ended >= 9  # episodes of different lengths, through the autoreset


def test_vector_env_reseeds_its_copies_and_keeps_them_apart():
    vector = VSAEnergyPumpingVectorEnv(num_envs=4, **SHORT)
    vector.reset(seed=0)
    first = list(vector.episode_tasks)
    assert len({task.joint.inertia for task in first}) == 4
    vector.reset(seed=0)
    assert vector.episode_tasks == first
    vector.reset()  # continues each copy's generator
    assert vector.episode_tasks != first
    with pytest.raises(ValueError, match="seed"):
        vector.reset(seed=-1)


def test_gym_make_of_the_family_ids_and_their_vector_entry_point():
    for env_id in FAMILIES:
        assert env_id in envs.ENV_IDS
        vector = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        obs, _ = vector.reset(seed=0)
        assert obs.shape == (2, 5)
        assert gym.make(env_id, observe_parameters=False).observation_space.shape == (3,)


TIMES = r"final_time_range must be None or a pair \(low, high\) of times in s with 0 < low <= high"
RATES = r"initial_rate_range must be None or a pair \(low, high\) of rates in rad/s with low < high"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"final_time_range": 2.0},
            TIMES + r", got 2.0",
        ),
        (
            {"final_time_range": (1.0, 2.0, 3.0)},
            TIMES,
        ),
        (
            {"final_time_range": (2.0, 1.0)},
            TIMES + r", got \(2.0, 1.0\)",
        ),
        (
            {"final_time_range": (0.0, 1.0)},
            TIMES,
        ),
        (
            {"final_time_range": (np.nan, 1.0)},
            TIMES,
        ),
        (
            {"final_time_range": ("1", 2.0)},
            TIMES,
        ),
        (
            {"final_time_range": (0.011, 0.019)},
            TIMES + r" containing a whole number of steps dt = 0.01 s",
        ),
        ({"inertia_spread": -0.1}, r"inertia_spread must lie in \[0, 1\), got -0.1"),
        ({"inertia_spread": 1.0}, r"inertia_spread must lie in \[0, 1\)"),
        ({"inertia_spread": "0.2"}, r"inertia_spread must be a finite real number in \[0, 1\)"),
        ({"inertia_spread": np.nan}, r"inertia_spread must be a finite real number in \[0, 1\)"),
        (
            {"initial_rate_range": (1.5, 0.5)},
            RATES,
        ),
        (
            {"initial_rate_range": (1.0, 1.0)},
            RATES,
        ),
        (
            {"initial_rate_range": (-1.0, 1.0)},
            RATES + r", on one side of 0 when initial_deflection is 0",
        ),
        (
            {"initial_rate_range": (0.0, 1.0)},
            RATES + r", on one side of 0",
        ),
        (
            {"initial_rate_range": (0.5, np.inf)},
            RATES,
        ),
        ({"observe_parameters": "no"}, r"observe_parameters must be True or False"),
    ],
)
def test_bad_family_arguments_raise_naming_the_keyword_and_its_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VSAEnergyPumpingEnv(**kwargs)
    with pytest.raises(ValueError, match=match):
        VSAEnergyPumpingVectorEnv(num_envs=2, **kwargs)


def test_a_rate_range_through_zero_is_fine_away_from_zero_deflection():
    env = VSAEnergyPumpingEnv(initial_deflection=0.3, initial_rate_range=(-1.0, 1.0))
    env.reset(seed=0)
    assert env.episode_task.initial_state[0] == 0.3 and -1.0 <= env.episode_task.initial_state[1] <= 1.0


@pytest.mark.parametrize("env_id", FAMILIES)
def test_the_optimum_of_each_episode_task_executed_in_its_episode_scores_at_least_0999(env_id):
    """``episode_task`` holds all an episode's optimum needs: seed 001's indirect method on it, run at dt."""
    from optimal.vsa import PumpingProblem, solve_indirect

    env = gym.make(env_id).unwrapped
    for seed in (2, 3):
        env.reset(seed=seed)
        episode = env.episode_task
        problem = PumpingProblem(episode.joint, episode.final_time, tuple(episode.initial_state), episode.objective)
        solution = solve_indirect(problem)
        assert solution.success
        for action in solution.env_actions(episode.dt, episode.steps).reshape(-1):
            _, _, terminated, _, info = env.step(np.array([action], dtype=np.float32))
        assert terminated
        assert 0.999 <= abs(info["deflection"]) / solution.objective_value <= 1.0 + 1e-9
