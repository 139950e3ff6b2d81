"""The start-state curriculum along the optimal trajectory (issue 13, item 3a)."""

from __future__ import annotations

import itertools
import json
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_allclose

import envs  # noqa: F401
from agents.guided import GuidedContext, guided_method
from agents.guided import curriculum as module
from agents.guided.curriculum import StartCurriculum, StartOnTrajectory, steps_left
from agents.problems import problem_of
from agents.train import TrainConfig, Trainer
from envs.wrappers import ActionRepeat

REST_TO_REST = "ViscoElasticRestToRest-v0"  # case A at the paper's start: the curriculum needs one episode
VSA = "VSAEnergyPumping-v0"  # linear springs, T = 2 s, at the paper's start
TINY = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"}


def context(env_id: str, env_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> GuidedContext:
    return GuidedContext(env_id, dict(env_kwargs or {}), 0, 10_000, lambda: None, **kwargs)  # type: ignore[arg-type,return-value]


@pytest.fixture(scope="module", params=[REST_TO_REST, VSA])
def method(request: Any) -> StartCurriculum:
    return StartCurriculum(context(request.param), {"mix": 0.0})


def test_the_trajectory_is_the_optimum_of_the_episode(method: StartCurriculum) -> None:
    """Against the solvers: the LP's least number of steps N* (rest-to-rest), the indirect method's objective (VSA)."""
    trajectory = method.trajectory
    env = gym.make(method.context.env_id)
    env.reset(seed=0)
    problem = problem_of(env)
    optimum = problem.optimum(problem.episode(env))
    assert trajectory.states.shape == (trajectory.steps + 1, len(env.unwrapped.state))
    assert_allclose(trajectory.states[0], env.unwrapped.state, rtol=0, atol=0)
    if method.context.env_id == REST_TO_REST:
        assert trajectory.steps == optimum.lp_steps == 182  # 9.10 s at dt = 0.05 s (the env's docstring)
        assert trajectory.score == 1.0
        assert env.unwrapped.goal_box().contains(trajectory.states[-1])
        assert not env.unwrapped.goal_box().contains(trajectory.states[:-1]).any()  # arrival: the first state in the box
    else:
        assert trajectory.steps == 200  # T / dt
        assert_allclose(abs(trajectory.states[-1][0]), optimum.objective_value, rtol=1e-5)


def test_the_wrapper_starts_at_the_trajectory_s_states(method: StartCurriculum) -> None:
    trajectory = method.trajectory
    env = method.wrap_env(gym.make(method.context.env_id))
    steps = trajectory.steps
    for progress in np.linspace(0.0, 0.6, 13):
        env.set_curriculum_progress(progress)
        _, info = env.reset()
        expected = 0 if progress >= 0.5 else steps - steps_left(progress, steps, 0.1, 0.5)
        assert env.start_step == expected
        assert_allclose(env.unwrapped.state, trajectory.states[expected], rtol=0, atol=1e-12)
        assert_allclose(info["state"], trajectory.states[expected], rtol=0, atol=1e-12)


def test_an_episode_started_on_the_trajectory_follows_its_tail_to_the_end(method: StartCurriculum) -> None:
    """The trajectory's own actions from a start part-way: the same states, the same observations, the same end."""
    trajectory = method.trajectory
    whole = gym.make(method.context.env_id)
    observations = [whole.reset(seed=0)[0]]
    for action in trajectory.actions:
        observations.append(whole.step(np.array([action], dtype=np.float32))[0])
    env = method.wrap_env(gym.make(method.context.env_id))
    env.set_curriculum_progress(0.2)
    observation, _ = env.reset()
    start = env.start_step
    assert 0 < start < trajectory.steps
    assert_allclose(observation, observations[start], rtol=0, atol=1e-6)  # float32
    for step, action in enumerate(trajectory.actions[start:], start + 1):
        observation, _, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
        assert_allclose(info["state"], trajectory.states[step], rtol=0, atol=1e-12)
        assert_allclose(observation, observations[step], rtol=0, atol=1e-6)
        assert terminated == (step == trajectory.steps) and not truncated


SHAPED = [(REST_TO_REST, {"shaping": "time", "shaping_gamma": 0.99875}), (REST_TO_REST, {"shaping": "distance"}), (VSA, {})]


def play(env: gym.Env, actions: np.ndarray) -> tuple[list[float], int]:
    """Step ``actions`` until the episode ends: the rewards and the number of steps taken."""
    rewards = []
    for action in actions:
        _, reward, terminated, truncated, _ = env.step(np.array([action], dtype=np.float32))
        rewards.append(float(reward))
        if terminated or truncated:
            break
    return rewards, len(rewards)


@pytest.mark.parametrize(("env_id", "env_kwargs"), SHAPED)
def test_shaped_rewards_of_a_start_part_way_are_those_of_the_whole_episode(env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Potential-based shaping and the dense VSA reward depend on the state alone: a start part-way changes neither."""
    method = StartCurriculum(context(env_id, env_kwargs), {"mix": 0.0})
    trajectory = method.trajectory
    whole = gym.make(env_id, **env_kwargs)
    whole.reset(seed=0)
    rewards, _ = play(whole, trajectory.actions)
    env = method.wrap_env(gym.make(env_id, **env_kwargs))
    env.set_curriculum_progress(0.3)
    env.reset()
    start = env.start_step
    tail, steps = play(env, trajectory.actions[start:])
    assert steps == trajectory.steps - start
    assert_allclose(tail, rewards[start:], rtol=0, atol=1e-12)


@pytest.mark.parametrize(("env_id", "env_kwargs"), SHAPED)
def test_the_action_repeat_above_the_curriculum_holds_its_actions_from_any_start(
    env_id: str, env_kwargs: dict[str, Any]
) -> None:
    """ActionRepeat(curriculum(env)) from step k: the whole episode playing the trajectory to k, then the held actions."""
    method = StartCurriculum(context(env_id, env_kwargs), {"mix": 0.0})
    trajectory = method.trajectory
    env = ActionRepeat(method.wrap_env(gym.make(env_id, **env_kwargs)), repeat=4)
    env.env.set_curriculum_progress(0.32)  # type: ignore[attr-defined]
    env.reset()
    start = env.env.start_step  # type: ignore[attr-defined]
    assert start % 4 != 0  # between two decisions of a whole episode
    decisions = trajectory.actions[start::4]  # the trajectory's action at each decision, held for 4 steps
    returns, ended = [], False
    for action in decisions:
        _, reward, terminated, truncated, _ = env.step(np.array([action], dtype=np.float32))
        returns.append(float(reward))
        if terminated or truncated:
            ended = True
            break
    whole = gym.make(env_id, **env_kwargs)
    whole.reset(seed=0)
    rewards, steps = play(whole, np.concatenate([trajectory.actions[:start], np.repeat(decisions, 4)]))
    tail = rewards[start:]
    assert len(returns) == -(-len(tail) // 4)  # the repeat stops where the whole episode ends
    assert ended == (steps < start + 4 * len(decisions) or (env_id == VSA and steps == trajectory.steps))
    assert_allclose(returns, [sum(tail[i : i + 4]) for i in range(0, len(tail), 4)], rtol=0, atol=1e-12)


def test_the_schedule_moves_the_start_from_near_the_goal_to_the_true_start() -> None:
    steps = 200
    lefts = [steps_left(p, steps, 0.1, 0.5) for p in np.linspace(0.0, 1.0, 101)]
    assert lefts[0] == 20  # 10 % of the trajectory left at the start
    assert all(a <= b for a, b in itertools.pairwise(lefts))  # monotone
    assert lefts[25] == round(steps * (0.1 + 0.9 * 0.5))  # half-way through the schedule (p = 0.25)
    assert lefts[50] == steps and set(lefts[50:]) == {steps}  # the whole trajectory from p = fraction on
    assert steps_left(0.0, 7, 0.01, 0.5) == 1  # never the goal itself


def test_at_the_end_of_the_schedule_every_episode_starts_at_the_true_start() -> None:
    method = StartCurriculum(context(VSA), {"mix": 0.0, "fraction": 0.3})
    env = method.wrap_env(gym.make(VSA))
    true_start = gym.make(VSA)
    expected, _ = true_start.reset(seed=0)
    for progress in (0.3, 0.7, 1.0):
        env.set_curriculum_progress(progress)
        for _ in range(20):
            observation, info = env.reset()
            assert env.start_step == 0 and info["time"] == 0.0
            assert env.unwrapped.episode_task is env.unwrapped.task  # the task's own episode, no reset option
            assert_allclose(observation, expected, rtol=0, atol=0)


def test_mix_is_the_probability_of_a_true_start_while_the_schedule_runs() -> None:
    method = StartCurriculum(context(VSA), {"mix": 0.3})
    env = method.wrap_env(gym.make(VSA))
    env.set_curriculum_progress(0.1)
    starts = np.array([env.next_start_step() for _ in range(4000)])
    assert set(starts) == {0, 200 - steps_left(0.1, 200, 0.1, 0.5)}
    assert abs(np.mean(starts == 0) - 0.3) < 0.03  # 4 standard deviations of the binomial share


def test_a_reset_with_the_caller_s_own_options_is_passed_through(method: StartCurriculum) -> None:
    env = method.wrap_env(gym.make(method.context.env_id))
    env.set_curriculum_progress(0.0)
    state = method.trajectory.states[5]
    options = problem_of(env).start_options(state, 5)
    env.reset(options=options)
    assert env.start_step == 0
    assert_allclose(env.unwrapped.state, state, rtol=0, atol=1e-12)


def test_the_wrappers_draw_their_own_streams_and_leave_the_env_s_alone() -> None:
    method = StartCurriculum(context(VSA, {"torque_noise": 0.2}), {"mix": 0.5})
    first, second = (method.wrap_env(gym.make(VSA, torque_noise=0.2)) for _ in range(2))
    draws = [[w.next_start_step() for _ in range(50)] for w in (first, second)]
    assert draws[0] != draws[1]  # wrappers numbered apart
    # Seeded resets: the same seed, the same curriculum draws and the same noise as an unwrapped env.
    plain = gym.make(VSA, torque_noise=0.2)
    first.set_curriculum_progress(1.0)  # true starts: compare the env's own draws
    first.reset(seed=4)
    plain.reset(seed=4)
    assert_allclose(first.unwrapped._noise, plain.unwrapped._noise, rtol=0, atol=0)


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"fraction": 0.0}, r"'fraction'.*\(0, 1\]"),
        ({"fraction": 1.5}, r"'fraction'.*\(0, 1\]"),
        ({"fraction": float("nan")}, r"'fraction'.*\(0, 1\]"),
        ({"fraction": "0.5"}, r"'fraction'.*\(0, 1\]"),
        ({"start": 0.0}, r"'start'.*\(0, 1\]"),
        ({"start": True}, r"'start'.*\(0, 1\]"),
        ({"start": 1.01}, r"'start'.*\(0, 1\]"),
        ({"mix": -0.1}, r"'mix'.*\[0, 1\]"),
        ({"mix": 2}, r"'mix'.*\[0, 1\]"),
        ({"policy": "rigid"}, r"'policy'.*'best' or a reference policy.*lp"),
        ({"policy": None}, r"'policy'"),
        ({"steps": 3}, r"unknown setting.*'steps'.*fraction, start, mix, policy"),
    ],
)
def test_bad_settings_are_refused_by_name(settings: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        guided_method({"method": "curriculum", **settings}, context(REST_TO_REST))


@pytest.mark.parametrize(
    "env_id",
    [
        "ViscoElasticRestToRestRandom-v0",
        "VSAEnergyPumpingLinearRandom-v0",
        "ViscoElasticRestToRestA-v0",
        "VSAThrowingCubicT4-v0",
    ],
)
def test_a_randomised_family_or_a_preset_s_start_region_is_refused(env_id: str) -> None:
    method = StartCurriculum(context(env_id), {})
    with pytest.raises(ValueError, match=r"one episode.*randomised family"):
        method.wrap_env(gym.make(env_id))


def test_the_progress_is_the_step_budget_s_or_the_wall_clock_s_whichever_is_further() -> None:
    clock = [0.0]
    method = StartCurriculum(context(VSA, wall_clock_budget=100.0, train_seconds=lambda: clock[0]), {})
    assert method.progress(2_500) == 0.25
    clock[0] = 60.0
    assert method.progress(2_500) == 0.6
    assert method.progress(20_000) == 1.0
    assert StartCurriculum(context(VSA), {}).progress(5_000) == 0.5


@pytest.mark.parametrize("env_id", [REST_TO_REST, VSA])
def test_a_ppo_smoke_run_with_the_curriculum_writes_its_summary(tmp_path: Any, monkeypatch: Any, env_id: str) -> None:
    progresses: list[float] = []
    monkeypatch.setattr(module, "PROGRESS_UPDATE_EVERY", 8)
    original = StartOnTrajectory.set_curriculum_progress

    def recording(self: StartOnTrajectory, progress: float) -> None:
        progresses.append(progress)
        original(self, progress)

    monkeypatch.setattr(StartOnTrajectory, "set_curriculum_progress", recording)
    config = TrainConfig(
        algo="ppo",
        env_id=env_id,
        out=str(tmp_path),
        run_name="run",
        overrides=dict(TINY),
        timesteps=64,
        eval_freq=0,
        checkpoint_freq=0,
        progress_bar=False,
        guided={"method": "curriculum", "fraction": 0.8},
    )
    run_dir = Trainer(config).run()
    summary = json.loads((run_dir / "guided.json").read_text())
    assert summary["method"] == "curriculum"
    assert summary["settings"] == {"fraction": 0.8, "start": 0.1, "mix": 0.1, "policy": "best"}
    assert summary["trajectory"]["steps"] == (182 if env_id == REST_TO_REST else 200)
    assert summary["trajectory"]["score"] > 0.9999
    assert json.loads((run_dir / "evaluations.json").read_text())["timesteps"] == 64
    # Both training envs were told the progress, from 0 at the start up to what the 64 steps spent.
    # (at the start, then every 8 calls of 2 envs: 16 steps)
    assert progresses == [p for p in (0.0, 0.25, 0.5, 0.75, 1.0) for _ in range(2)]
