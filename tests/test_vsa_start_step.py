"""The ``start_step`` reset option of the VSA envs: an episode started part-way is the tail of a whole one."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_allclose

import envs  # noqa: F401
from agents.problems import problem_of
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_vector import VSAEnergyPumpingVectorEnv

SETTINGS = [
    {"spring": "linear", "final_time": 0.5},
    {"spring": "cubic", "final_time": 0.5, "reward_measure": "energy"},
    {"spring": "cubic", "final_time": 0.5, "torque_noise": 0.3},  # integrated steps, a noise torque per step
    {"spring": "linear", "final_time": 0.5, "objective": "link_velocity", "reward_gamma": 0.99},
]


def run(env: gym.Env, actions: np.ndarray, **reset: Any) -> dict[str, list[Any]]:
    """The reset and every step of ``actions`` (to the episode's end), recorded."""
    observation, info = env.reset(**reset)
    record: dict[str, list[Any]] = {"observation": [observation], "state": [info["state"]], "time": [info["time"]]}
    record.update(reward=[], terminated=[])
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
        assert not truncated
        for key, value in zip(
            ("observation", "state", "time", "reward", "terminated"),
            (observation, info["state"], info["time"], reward, terminated),
            strict=True,
        ):
            record[key].append(value)
        if terminated:
            break
    return record


@pytest.mark.parametrize("kwargs", SETTINGS)
@pytest.mark.parametrize("start", [1, 17, 49])
def test_an_episode_started_at_a_step_is_the_tail_of_a_whole_one(kwargs: dict[str, Any], start: int) -> None:
    """Replay the same actions from step 0 and from step ``s`` in the state at ``s``: the same trajectory."""
    env = VSAEnergyPumpingEnv(**kwargs)
    steps = env.task.steps
    actions = np.random.default_rng(start).uniform(-1.0, 1.0, steps)
    whole = run(env, actions, seed=3)
    assert len(whole["reward"]) == steps and whole["terminated"][-1]
    tail = run(env, actions[start:], seed=3, options={"initial_state": whole["state"][start], "start_step": start})
    assert_allclose(env.unwrapped.state, whole["state"][-1], rtol=0, atol=1e-12)
    assert len(tail["reward"]) == steps - start  # the episode still ends at its final time T
    assert tail["terminated"] == whole["terminated"][start:]
    assert_allclose(tail["time"], whole["time"][start:], rtol=0, atol=1e-12)
    assert_allclose(tail["time"][-1], env.task.final_time, rtol=0, atol=1e-12)
    assert_allclose(np.array(tail["state"]), np.array(whole["state"][start:]), rtol=0, atol=1e-12)
    assert_allclose(np.array(tail["observation"]), np.array(whole["observation"][start:]), rtol=0, atol=1e-6)  # float32
    assert_allclose(tail["observation"][0][2], 1.0 - start / steps, rtol=0, atol=1e-7)  # the time remaining of step s
    assert_allclose(tail["reward"], whole["reward"][start:], rtol=0, atol=1e-12)


def test_the_start_state_is_the_one_given_and_the_episode_task_is_the_rest_of_the_episode() -> None:
    env = VSAEnergyPumpingEnv(spring="linear", final_time=2.0)
    _, info = env.reset(options={"initial_state": (0.3, -0.4), "start_step": 150})
    assert_allclose(env.state, [0.3, -0.4], rtol=0, atol=0)
    assert info["time"] == pytest.approx(1.5, abs=1e-12)
    assert env.elapsed_time == 0.0
    assert env.episode_task.steps == 50
    assert env.episode_task.final_time == pytest.approx(0.5, abs=1e-12)
    assert_allclose(env.episode_task.initial_state, [0.3, -0.4], rtol=0, atol=0)
    env.step(np.array([1.0], dtype=np.float32))
    assert env.elapsed_time == pytest.approx(0.01, abs=1e-12)
    # Back to a whole episode: the task's own start at t = 0.
    _, info = env.reset()
    assert info["time"] == 0.0 and env.episode_task is env.task


def test_the_optimum_of_the_rest_of_an_optimal_episode_is_its_tail() -> None:
    """Bellman: from the optimum's own state at step s over the time left, the optimum reaches the same objective.

    The env's optimal trajectory is the optimum's sign per step (not the continuous optimum), which reaches
    its objective to 2e-6 (score 0.999998 on this preset): the tolerance.
    """
    # The paper's start at every seed (the preset draws its start from a region otherwise, issue 26).
    env = gym.make("VSAEnergyPumpingLinearT2-v0", initial_angle_range=None, initial_rate_range=None)
    problem = problem_of(env)
    env.reset()
    whole = problem.optimum(problem.episode(env))
    from agents.rollout import run_episodes

    record = run_episodes(problem.policy("optimal", env), env, 1, record_states=True)[0]
    start = 120
    env.reset(options={"initial_state": record.states[start], "start_step": start})
    rest = problem.optimum(problem.episode(env))
    assert rest.final_time == pytest.approx(0.8, abs=1e-12)
    assert_allclose(rest.objective_value, whole.objective_value, rtol=1e-5)


@pytest.mark.parametrize(
    "kwargs", [SETTINGS[0], SETTINGS[2], {"spring": "linear", "final_time_range": (0.3, 0.6), "inertia_spread": 0.2}]
)
def test_the_vector_env_starts_every_copy_at_the_step_as_the_single_env(kwargs: dict[str, Any]) -> None:
    count, start = 3, 20
    vector = VSAEnergyPumpingVectorEnv(count, autoreset_mode="same_step", **kwargs)
    options = {"initial_state": (0.2, 0.9), "start_step": start}
    observations, infos = vector.reset(seed=5, options=options)
    singles = [VSAEnergyPumpingEnv(**kwargs) for _ in range(count)]
    for i, single in enumerate(singles):
        observation, info = single.reset(seed=5 + i, options=options)
        assert_allclose(observations[i], observation, rtol=0, atol=0)
        assert infos["time"][i] == info["time"]
        assert vector.episode_tasks[i] == single.episode_task
    rng = np.random.default_rng(0)
    for _ in range(30):  # past the shortest episode's end: the copies restart at t = 0 (autoreset)
        actions = rng.uniform(-1.0, 1.0, (count, 1)).astype(np.float32)
        observations, rewards, terminated, _, infos = vector.step(actions)
        for i, single in enumerate(singles):
            observation, reward, done, _, info = single.step(actions[i])
            if done:
                assert terminated[i]
                assert_allclose(infos["final_obs"][i], observation, rtol=0, atol=0)
                observation, _ = single.reset()
            else:
                assert_allclose(observations[i], observation, rtol=0, atol=0)
            assert rewards[i] == reward
            assert vector.episode_tasks[i] == single.episode_task


@pytest.mark.parametrize(
    "make", [lambda: VSAEnergyPumpingEnv(final_time=0.5), lambda: VSAEnergyPumpingVectorEnv(2, final_time=0.5)]
)
@pytest.mark.parametrize("step", [-1, 50, 51, 1.5, 2.0, True, "3", None])
def test_a_bad_start_step_is_refused_by_name(make: Any, step: Any) -> None:
    with pytest.raises(ValueError, match=r"start_step.*\[0, 50\)"):
        make().reset(options={"initial_state": (0.1, 1.0), "start_step": step})


def test_a_family_s_start_step_must_come_before_its_shortest_episode_s_end() -> None:
    env = VSAEnergyPumpingEnv(final_time_range=(0.3, 0.6))
    env.reset(options={"start_step": 29})
    assert env.episode_task.steps == env.unwrapped._episode_steps - 29
    with pytest.raises(ValueError, match=r"start_step.*\[0, 30\)"):
        env.reset(options={"start_step": 30})
