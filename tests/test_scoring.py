"""Scoring against the optimum: reference policies, baselines, failed episodes, the evaluate command."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from agents.evaluate import evaluate_model, evaluate_named_policy
from agents.policies import FeedbackPolicy
from agents.rollout import run_episodes
from agents.scoring import score_episodes
from agents.train import TrainConfig, Trainer
from experiments.cli import main


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_lp_policy_scores_exactly_one_against_itself(case):
    evaluation = evaluate_named_policy("lp", f"ViscoElasticRestToRest{case}-v0")
    (episode,) = evaluation.episodes
    assert episode["success"] and episode["steps"] == episode["lp_steps"]
    assert episode["score"] == pytest.approx(1.0, abs=1e-12)


def test_reference_policies_track_randomised_episodes():
    kwargs = {"case": "C", "target_range": (3.0, 12.0), "parameter_spread": 0.3}
    evaluation = evaluate_named_policy("lp", "ViscoElasticRestToRest-v0", kwargs, episodes=4, seed=7)
    targets = {round(e["target"], 6) for e in evaluation.episodes}
    assert len(targets) == 4  # four different episodes, each scored against its own bound
    assert all(e["score"] == pytest.approx(1.0, abs=1e-12) for e in evaluation.episodes)
    continuous = evaluate_named_policy("optimal", "ViscoElasticRestToRest-v0", kwargs, episodes=4, seed=7)
    # The continuous optimum executed at dt arrives within a few steps of the LP bound.
    assert all(0.95 < e["score"] <= 1.0 for e in continuous.episodes)


@pytest.mark.parametrize("env_id", ["VSAEnergyPumpingLinearT2-v0", "VSAEnergyPumpingCubicT4-v0"])
def test_vsa_optimum_policy_reaches_its_own_optimum(env_id):
    (episode,) = evaluate_named_policy("optimal", env_id).episodes
    assert 0.999 <= episode["score"] <= 1.0 + 1e-9


def test_rigid_baseline_is_optimal_when_the_motion_matches_the_natural_period():
    """Hand computation (see test_agents): t_r = 6 s is then the certified continuous optimum."""
    k = 0.25 * (2 * np.pi / 3) ** 2
    kwargs = {"m": 0.5, "b": 0.5, "k": k, "d": 0.0, "target": 9.0}
    (episode,) = evaluate_named_policy("rigid", "ViscoElasticRestToRest-v0", kwargs).episodes
    assert episode["time"] == pytest.approx(6.0)
    assert episode["continuous_time"] == pytest.approx(6.0, rel=1e-9)
    assert episode["score_continuous"] == pytest.approx(1.0, rel=1e-9)
    # The LP may arrive earlier in a 1 % box: the score against it is at most 1.
    assert episode["score"] == pytest.approx(episode["lp_time"] / 6.0) and episode["score"] <= 1.0


def test_a_failed_episode_scores_zero():
    env = gym.make("ViscoElasticRestToRestA-v0", time_limit=2.0)
    idle = FeedbackPolicy(lambda obs: np.zeros(obs.shape[0]), 4)
    records = run_episodes(idle, env, episodes=2)
    scores = score_episodes(records)
    assert [r.success for r in records] == [False, False]
    assert [s["score"] for s in scores] == [0.0, 0.0] and [s["score_continuous"] for s in scores] == [0.0, 0.0]


def test_evaluate_command_prints_json_for_policies_and_models(capsys, tmp_path):
    assert main(["evaluate", "--policy", "rigid", "--env", "ViscoElasticRestToRestB-v0", "--episodes", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["summary"]["count"] == 2 and result["summary"]["success_rate"] == 1.0
    assert 0.5 < result["summary"]["median"] < 1.0
    overrides = {"n_steps": 16, "batch_size": 16, "n_envs": 1, "policy_kwargs": "dict(net_arch=[8])"}
    config = TrainConfig(
        "ppo",
        "VSAEnergyPumpingLinearT2-v0",
        timesteps=32,
        out=str(tmp_path),
        eval_freq=0,
        progress_bar=False,
        overrides=overrides,
    )
    run_dir = Trainer(config).run()
    assert main(["evaluate", "--model", str(run_dir / "best_model.zip"), "--episodes", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["algo"] == "ppo" and 0.0 < result["summary"]["median"] <= 1.0
    direct = evaluate_model(run_dir / "final_model.zip", episodes=1)
    assert direct.summary["median"] == pytest.approx(result["summary"]["median"])


def test_evaluate_command_errors_are_one_line(capsys):
    assert main(["evaluate", "--policy", "rigid"]) == 2
    assert "needs --env" in capsys.readouterr().err
    assert main(["evaluate", "--policy", "stiff", "--env", "ViscoElasticRestToRestA-v0"]) == 2
    assert "VSA" in capsys.readouterr().err
    assert main(["evaluate", "--model", "nowhere/best_model.zip"]) == 2


def test_evaluate_command_says_its_interval_is_the_iqms_and_gives_its_n(capsys):
    args = ["evaluate", "--policy", "rigid", "--env", "ViscoElasticRestToRestB-v0", "--episodes", "3"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert main([*args, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["summary"]
    interval = f"[{summary['ci95_low']:.4f}, {summary['ci95_high']:.4f}]"
    # summarize's default interval is the IQM's: the line names it so, beside its n, not beside the median
    assert f"IQM {summary['iqm']:.4f} (its 95 % CI {interval}, n = 3 episodes)" in text, text
