"""Adding a problem is its own code plus registration: a toy problem, defined here, through every generic layer.

The toy: a unit mass on a line, ``x'' = u`` with ``|u| <= 1``, from rest at 0 to rest at ``target``,
stepped exactly (zero-order hold) at ``dt = 0.1`` s. Its optimum is known by hand: full force for half
the time, full force back for the other half, ``t* = 2 sqrt(target)``; for ``target = 1`` that is 2 s,
20 steps, and the bang-bang sequence lands exactly at rest on the target. Nothing of the project is
edited: the env is registered with Gymnasium, the problem with :func:`agents.problems.register_problem`.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Hashable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest

from agents.policies import EpisodeOptimumPolicy, constant_policy, episode_step
from agents.problems import PROBLEMS, Outcome, PolicySpec, Problem, problem_of, register_problem, unregister_problem
from agents.problems.records import EpisodeRecord
from agents.reference import make_policy
from agents.rollout import run_episodes
from agents.scoring import score_episodes
from envs.contract import INFO_KEYS, EnvContract
from envs.reset_options import checked_options
from experiments.cli import main

TOY_ID = "Toy-v0"
DT, TARGET, MAX_STEPS = 0.1, 1.0, 60
OPTIMAL_STEPS = 20  # 2 sqrt(TARGET) / DT, by hand


@dataclass(frozen=True)
class ToyTask:
    dt: float = DT
    target: float = TARGET
    max_steps: int = MAX_STEPS


class ToyEnv(gym.Env):
    """The double integrator from rest to rest; ``state = (x, v)``; ``info`` as the env contract asks."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None) -> None:
        self.task = ToyTask()
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.state = np.zeros(2)
        self.steps = 0

    @property
    def elapsed_time(self) -> float:
        return self.steps * self.task.dt

    def _info(self) -> dict[str, Any]:
        x, v = self.state
        arrived = abs(x - self.task.target) < 1e-9 and abs(v) < 1e-9
        return {"state": [float(x), float(v)], "time": self.elapsed_time, "is_success": bool(arrived)}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        checked = checked_options(options, ("initial_state",))
        self.state = np.asarray(checked.get("initial_state", (0.0, 0.0)), dtype=np.float64)
        self.steps = 0
        return self.state.copy(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        u, dt = float(np.clip(np.asarray(action).reshape(-1)[0], -1.0, 1.0)), self.task.dt
        x, v = self.state
        self.state = np.array([x + v * dt + 0.5 * u * dt * dt, v + u * dt])
        self.steps += 1
        info = self._info()
        return self.state.copy(), -dt, info["is_success"], self.steps >= self.task.max_steps, info

    def render(self) -> np.ndarray:
        frame = np.full((40, 120, 3), 255, dtype=np.uint8)
        column = int(np.clip(10 + 100 * self.state[0] / self.task.target, 0, 115))
        frame[15:25, column : column + 5] = (40, 90, 200)
        return frame


@dataclass(frozen=True)
class ToyEpisode:
    initial_state: tuple[float, float]
    elapsed_steps: int


class ToyProblem(Problem):
    name = "toy"
    title = "Toy double integrator"
    presets = (TOY_ID,)
    quick_presets = (TOY_ID,)
    score_definition = "toy: `t* / t` against the bang-bang optimum."

    def __init__(self) -> None:
        self.policies = {
            "optimal": PolicySpec("optimal", "reference", "bang-bang, switch at half time", self._optimal),
            "idle": PolicySpec("idle", "baseline", "u = 0", lambda env: constant_policy(0.0, 2)),
        }

    def _optimal(self, env: gym.Env) -> Any:
        return EpisodeOptimumPolicy(env, self, lambda _, episode: self.optimum(episode)["actions"])

    def handles(self, env: gym.Env) -> bool:
        return isinstance(env.unwrapped, ToyEnv)

    def episode(self, env: gym.Env) -> Hashable:
        base = env.unwrapped
        return ToyEpisode((float(base.state[0]), float(base.state[1])), episode_step(env))

    def outcome(self, episode: Hashable, terminated: bool, truncated: bool, info: dict[str, Any]) -> Outcome:
        return Outcome(bool(info["is_success"]), {})

    def start_options(self, state: Sequence[float], step: int) -> dict[str, Any]:
        return {"initial_state": [float(v) for v in state]}

    def solve(self, episode: Hashable) -> Any:
        half = OPTIMAL_STEPS // 2
        return {"time": OPTIMAL_STEPS * DT, "actions": np.array([1.0] * half + [-1.0] * half)}

    def score(self, record: EpisodeRecord) -> dict[str, Any]:
        optimum = self.optimum(record.episode_spec)
        return {"score": optimum["time"] / record.time if record.success else 0.0, "optimal_time": optimum["time"]}

    def summary(self, records: Sequence[EpisodeRecord], scores: Sequence[dict[str, Any]]) -> dict[str, float]:
        return {"optimal_time": float(np.median([s["optimal_time"] for s in scores]))}

    def summary_line(self, summary: dict[str, float]) -> str:
        return f"  toy optimum {summary['optimal_time']:.3f} s"

    def reference(self, env: gym.Env) -> dict[str, Any]:
        optimum = self.optimum(self.episode(env))
        return {"title": "toy", "dt": DT, "optimum": {"final_time": optimum["time"]}}


PROBLEM = ToyProblem()


@contextlib.contextmanager
def toy_registered() -> Iterator[None]:
    gym.register(id=TOY_ID, entry_point=ToyEnv)
    register_problem(PROBLEM)
    try:
        yield
    finally:
        unregister_problem(PROBLEM.name)
        del gym.registry[TOY_ID]


@pytest.fixture
def toy() -> Iterator[None]:
    with toy_registered():
        yield


def test_the_toy_is_unknown_until_registered() -> None:
    assert "toy" not in PROBLEMS and TOY_ID not in gym.registry
    with pytest.raises(ValueError, match="not an environment of any registered problem"):
        problem_of(ToyEnv())


def test_the_toy_meets_the_env_contract(toy: None) -> None:
    env = gym.make(TOY_ID)
    assert isinstance(env.unwrapped, EnvContract)
    _, info = env.reset(seed=0)
    assert all(key in info for key in INFO_KEYS) and info["time"] == 0.0


def test_rollout_scoring_and_references_of_the_toy(toy: None) -> None:
    env = gym.make(TOY_ID)
    assert problem_of(env) is PROBLEM
    optimal = run_episodes(make_policy("optimal", env), env, episodes=2, record_actions=True)
    assert [r.steps for r in optimal] == [OPTIMAL_STEPS, OPTIMAL_STEPS] and all(r.success for r in optimal)
    assert math.isclose(optimal[0].time, 2.0 * math.sqrt(TARGET), rel_tol=1e-12)
    assert optimal[0].actions == [1.0] * 10 + [-1.0] * 10
    idle = run_episodes(make_policy("idle", env), env, episodes=1)
    scores = score_episodes([*optimal, *idle])
    assert [s["score"] for s in scores] == [pytest.approx(1.0), pytest.approx(1.0), 0.0]
    assert PROBLEM.reference(env)["optimum"]["final_time"] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="not defined for the Toy double integrator"):
        make_policy("lp", env)


def test_the_toy_renders_through_its_env(toy: None) -> None:
    env = gym.make(TOY_ID, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(10):
        env.step(np.ones(1, dtype=np.float32))
    moved = env.render()
    assert first.shape == (40, 120, 3) and first.dtype == np.uint8 and not np.array_equal(first, moved)


def test_ejgym_evaluate_scores_the_toy_optimum(toy: None, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--policy", "optimal", "--env", TOY_ID, "--episodes", "2"]) == 0
    assert "toy optimum 2.000 s" in capsys.readouterr().out
    assert main(["evaluate", "--policy", "optimal", "--env", TOY_ID, "--episodes", "2", "--json"]) == 0
    evaluation = json.loads(capsys.readouterr().out)
    assert [e["steps"] for e in evaluation["episodes"]] == [OPTIMAL_STEPS, OPTIMAL_STEPS]


def test_ejgym_evaluate_offers_the_toy_baseline(toy: None, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--policy", "idle", "--env", TOY_ID, "--episodes", "1"]) == 0
    assert "toy optimum" in capsys.readouterr().out
