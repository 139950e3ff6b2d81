"""The task interface: problems, algorithms and report sections in registries, and the generic layers that use them."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import envs
from agents import problems as registry
from agents.algorithms import ALGORITHMS, algorithm
from agents.evaluate import evaluate_named_policy
from agents.hyperparams import load_hyperparams
from agents.problems import PROBLEMS, Outcome, PolicySpec, Problem, problem_of
from agents.problems.base import clear_optima
from agents.reference import make_policy
from agents.rollout import decision_period, run_episodes
from agents.scoring import score_episodes, summarize_episodes
from envs.wrappers import ActionRepeat
from experiments.cli import main
from experiments.sections import SECTIONS

# The presets' region switched off: the paper's start at every seed (the presets draw theirs from a region, issue 26).
NOMINAL_REST_TO_REST = {"start_range": None}
NOMINAL_VSA = {"initial_angle_range": None, "initial_rate_range": None}
THROWING = ["VSAThrowingLinearT2-v0", "VSAThrowingLinearT4-v0", "VSAThrowingCubicT2-v0", "VSAThrowingCubicT4-v0"]


def test_every_registered_id_belongs_to_exactly_one_problem():
    for env_id in envs.ENV_IDS:
        env = gym.make(env_id)
        owners = [name for name, problem in PROBLEMS.items() if problem.handles(env)]
        assert len(owners) == 1, (env_id, owners)
        env.close()
    presets = [env_id for problem in PROBLEMS.values() for env_id in problem.presets]
    assert len(presets) == len(set(presets)) and set(presets) <= set(envs.ENV_IDS)
    assert set(THROWING) <= set(PROBLEMS["throwing"].presets)
    # every problem has its part of the report, and every preset hyperparameters for every algorithm
    assert set(SECTIONS) == set(PROBLEMS)
    for name in ALGORITHMS:
        for env_id in presets:
            assert load_hyperparams(name, env_id)["n_timesteps"] > 0


def test_optimal_is_a_policy_of_every_problem_and_names_are_checked():
    assert all("optimal" in problem.policies for problem in PROBLEMS.values())
    env = gym.make("VSAEnergyPumpingLinearT2-v0")
    policies = "its policies: optimal, open-loop, stiff, outward"
    with pytest.raises(ValueError, match=rf"not defined for the VSA energy pumping .* {policies}"):
        make_policy("lp", env)
    with pytest.raises(ValueError, match="no-such-policy"):
        make_policy("no-such-policy", env)


@pytest.mark.parametrize("env_id", THROWING)
def test_the_throwing_optimum_executed_at_dt_scores_at_least_0995(env_id):
    """The issue's check: the continuous optimum executed at the env's dt, scored by |q'(T)| / max |q'(T)|."""
    (episode,) = evaluate_named_policy("optimal", env_id).episodes
    assert episode["task"] == "throwing"
    assert 0.995 <= episode["score"] <= 1.0 + 1e-9
    # the score is the link speed at T over the optimum's, both in physical units
    assert episode["score"] == pytest.approx(abs(episode["link_velocity"]) / episode["optimum"], rel=1e-12)


def test_the_throwing_score_of_a_hand_rollout():
    """u = +1 all along, stepped by hand: its |q'(T)| over the optimum of the indirect method, solved separately."""
    from optimal.vsa import PumpingProblem, preset_joint, solve_indirect

    env = gym.make("VSAThrowingCubicT2-v0")
    env.reset(seed=0, options={"start": "nominal"})  # the paper's start, whose optimum is solved below
    terminated = False
    while not terminated:
        _, _, terminated, _, info = env.step(np.ones(1, dtype=np.float32))
    optimum = solve_indirect(PumpingProblem(preset_joint("cubic"), 2.0, objective="link_velocity"))
    (episode,) = evaluate_named_policy("stiff", "VSAThrowingCubicT2-v0", NOMINAL_VSA).episodes
    assert episode["score"] == pytest.approx(abs(info["link_velocity"]) / optimum.max_link_velocity, rel=1e-12)
    assert episode["score"] < 0.9  # never switching does not throw


def test_each_optimum_is_solved_once_per_distinct_episode(monkeypatch):
    clear_optima()
    calls: list[Any] = []
    problem = PROBLEMS["rest-to-rest"]
    solve = type(problem).solve
    monkeypatch.setattr(type(problem), "solve", lambda self, episode: calls.append(episode) or solve(self, episode))
    for name in ("optimal", "lp"):
        evaluate_named_policy(name, "ViscoElasticRestToRestB-v0")  # a new env each time: the key is the episode's value
    assert len(calls) == 1
    evaluate_named_policy("lp", "ViscoElasticRestToRest-v0", {"case": "B", "target": 7.0})
    assert len(calls) == 2  # another target: another episode


def test_the_vsa_optimum_is_solved_once_across_env_rebuilds(monkeypatch):
    """The VSA joint compares by value, so the cache hits whenever the env is built anew."""
    clear_optima()
    calls: list[Any] = []
    problem = PROBLEMS["throwing"]
    solve = type(problem).solve
    monkeypatch.setattr(type(problem), "solve", lambda self, episode: calls.append(episode) or solve(self, episode))
    for name in ("optimal", "stiff", "optimal"):
        evaluate_named_policy(name, "VSAThrowingLinearT2-v0")
    assert len(calls) == 1


def test_randomised_episodes_are_scored_from_what_the_env_reports():
    kwargs = {"case": "C", "target_range": (3.0, 12.0), "parameter_spread": 0.3}
    env = gym.make("ViscoElasticRestToRest-v0", **kwargs)
    problem = problem_of(env)
    _, info = env.reset(seed=3)
    episode = problem.episode(env)
    assert episode.target == info["target"] and episode.parameters == pytest.approx(info["parameters"])
    records = run_episodes(make_policy("lp", env), env, episodes=3, seed=3)
    assert records[0].outcome["target"] == info["target"]
    scores = score_episodes(records)
    assert all(s["score"] == pytest.approx(1.0, abs=1e-12) for s in scores)
    summary = summarize_episodes(records, scores)
    assert summary["lp_time"] > 0 and summary["success_rate"] == 1.0


def test_decision_period_comes_from_the_wrappers():
    env = gym.make("VSAEnergyPumpingLinearT2-v0")
    assert decision_period(env) == 1
    assert decision_period(ActionRepeat(env, repeat=4)) == 4
    assert decision_period(ActionRepeat(ActionRepeat(env, repeat=2), repeat=3)) == 6


def test_a_recorded_run_without_its_decision_period_is_asked_through_its_wrappers():
    from experiments.report_tools import decision_period as recorded_period

    run = {
        "env_id": "VSAEnergyPumpingLinearT2-v0",
        "config": {"hyperparams": {"env_wrapper": [{"envs.wrappers.ActionRepeat": {"repeat": 5}}]}},
        "evaluation": {"env_kwargs": {}},
    }
    assert recorded_period(run) == 5
    run["config"]["hyperparams"] = {}
    assert recorded_period(run) == 1
    run["config"]["decision_period"] = 3
    assert recorded_period(run) == 3


def test_the_algorithm_table():
    assert list(ALGORITHMS)[:2] == ["ppo", "sac"] and {"tqc", "crossq"} <= set(ALGORITHMS)
    assert not algorithm("ppo").off_policy and all(algorithm(n).off_policy for n in ("sac", "tqc", "crossq"))
    from sb3_contrib import TQC, CrossQ
    from stable_baselines3 import PPO

    assert algorithm("ppo").load_class() is PPO
    assert algorithm("tqc").load_class() is TQC and algorithm("crossq").load_class() is CrossQ
    with pytest.raises(ValueError, match="algo must be one of ppo, sac, tqc, crossq"):
        algorithm("a2c")


@pytest.mark.parametrize("algo", ["tqc", "crossq"])
def test_train_and_evaluate_tqc_and_crossq_from_the_command_line(algo, tmp_path, capsys):
    settings = "learning_starts=16,batch_size=16,policy_kwargs='dict(net_arch=[8])'"
    arguments = ["train", "--algo", algo, "--env", "VSAThrowingLinearT2-v0", "--timesteps", "64", "--eval-freq", "32"]
    assert main([*arguments, "--set", settings, "--out", str(tmp_path), "--run-name", "run", "--no-progress-bar"]) == 0
    capsys.readouterr()
    assert main(["evaluate", "--model", str(tmp_path / "run" / "best_model.zip"), "--episodes", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["algo"] == algo and 0.0 <= result["summary"]["median"] <= 1.0
    assert result["episodes"][0]["task"] == "throwing"
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["decision_period"] == 4  # the YAML's ActionRepeat


# ---------------------------------------------------------------------- a problem added from outside
@dataclass(frozen=True)
class _BalanceEpisode:
    steps: int


class _BalanceProblem(Problem):
    """CartPole as a 'problem': the optimum balances to the time limit; the score is the fraction reached."""

    name = "balance"
    title = "CartPole balance (test)"
    presets = ("CartPole-v1",)
    quick_presets = ()
    score_definition = "steps balanced / the time limit."

    def __init__(self) -> None:
        self.policies = {"optimal": PolicySpec("optimal", "reference", "push towards the pole", lambda env: _Push())}

    def handles(self, env: gym.Env) -> bool:
        return env.spec is not None and env.spec.id == "CartPole-v1"

    def episode(self, env: gym.Env) -> _BalanceEpisode:
        return _BalanceEpisode(int(env.spec.max_episode_steps))

    def outcome(self, episode: Any, terminated: bool, truncated: bool, info: dict[str, Any]) -> Outcome:
        return Outcome(bool(truncated), {})

    def solve(self, episode: Any) -> int:
        return episode.steps

    def score(self, record: Any) -> dict[str, Any]:
        return {"score": record.steps / self.optimum(record.episode_spec)}

    def summary(self, records: Any, scores: Any) -> dict[str, float]:
        return {"median_steps": float(np.median([r.steps for r in records]))}

    def summary_line(self, summary: dict[str, float]) -> str:
        return f"  median steps {summary['median_steps']:.0f}"

    def reference(self, env: gym.Env) -> dict[str, Any]:
        return {"title": "CartPole", "dt": 0.02, "optimum": {"steps": self.optimum(self.episode(env))}}


class _Push:
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return int(observation[2] + observation[3] > 0), state


class _CartPoleEnv(gym.Wrapper):
    """CartPole whose info carries the state, as the project's envs' info does."""

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        return observation, {**info, "state": observation, "time": 0.0}

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, {**info, "state": observation, "time": 0.0}


def test_a_problem_registered_from_outside_runs_through_the_generic_layers(monkeypatch):
    """No edit to rollout, scoring or the references: a new problem is one object in the registry."""
    from experiments.units import reference_result

    problem = _BalanceProblem()
    monkeypatch.setitem(registry.PROBLEMS, problem.name, problem)
    env = _CartPoleEnv(gym.make("CartPole-v1"))
    assert problem_of(env) is problem
    records = run_episodes(make_policy("optimal", env), env, episodes=2)
    scores = score_episodes(records)
    assert all(0.0 < s["score"] <= 1.0 for s in scores) and records[0].task == "balance"
    assert math.isfinite(summarize_episodes(records, scores)["median_steps"])
    monkeypatch.setattr(gym, "make", lambda env_id, **kwargs: _CartPoleEnv(gym.envs.registration.make(env_id, **kwargs)))
    result = reference_result("CartPole-v1")
    assert result["kind"] == "balance" and result["optimum"]["steps"] == 500
    assert set(result["policies"]) == {"optimal"}


class _PushedActions(gym.Wrapper):
    """A disturbance for the test: a random force added to every action before the env clips it."""

    def __init__(self, env: gym.Env, scale: float, seed: int) -> None:
        super().__init__(env)
        self.rng = np.random.default_rng(seed)
        self.scale = scale

    def step(self, action):
        pushed = np.asarray(action, dtype=np.float32) + np.float32(self.scale * self.rng.standard_normal())
        return self.env.step(np.clip(pushed, -1.0, 1.0).astype(np.float32))


def test_the_lp_feedback_replans_where_the_open_loop_sequence_misses():
    """Nominal: both arrive in exactly N* steps. Pushed at every step: the feedback still arrives, re-planning."""
    for name in ("lp", "lp-open-loop"):
        (episode,) = evaluate_named_policy(name, "ViscoElasticRestToRestC-v0", NOMINAL_REST_TO_REST).episodes
        assert episode["success"] and episode["steps"] == episode["lp_steps"] == 142
    arrived = {}
    for name in ("lp", "lp-open-loop"):
        env = _PushedActions(gym.make("ViscoElasticRestToRestC-v0", dt=0.1), scale=0.3, seed=1)
        policy = make_policy(name, env)
        (record,) = run_episodes(policy, env, episodes=1)
        arrived[name] = record.success
        if name == "lp":  # a decision per step; where a push moved the state, it re-planned cold from there
            assert len(policy.decisions) == record.steps and all(d.success for d in policy.decisions)
            assert sum(not d.warm for d in policy.decisions[1:]) > record.steps // 4
    assert arrived == {"lp": True, "lp-open-loop": False}
