"""The output-layer search (agents/search.py): its settings, its hill climb, and the trainer's use of it."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from agents.search import SEARCH_DEFAULTS, check_search, output_layer, search_output_layer, validation_scorer
from agents.train import TrainConfig, Trainer


def test_the_search_settings_take_defaults_and_refuse_bad_values_by_name():
    assert check_search({}) == SEARCH_DEFAULTS
    assert check_search({"share": 0.5, "candidates": 4})["share"] == 0.5
    for bad, message in [
        ({"shares": 0.2}, r"^search: unknown setting shares"),
        ({"share": 0.0}, r"^search share must lie in the open interval \(0, 1\)"),
        ({"share": 1.0}, r"^search share must lie in the open interval \(0, 1\)"),
        ({"share": float("nan")}, r"^search share must lie in the open interval \(0, 1\)"),
        ({"sigma": 0.0}, r"^search sigma must be a finite number > 0"),
        ({"sigma": float("inf")}, r"^search sigma must be a finite number > 0"),
        ({"candidates": 0}, r"^search candidates must be an integer >= 1"),
        ({"candidates": True}, r"^search candidates must be an integer >= 1"),
    ]:
        with pytest.raises(ValueError, match=message):
            check_search(bad)
    with pytest.raises(ValueError, match=r"^search must be a dict of settings"):
        check_search("share=0.2")


def test_the_trainer_refuses_a_search_without_ppo_or_without_a_wall_clock_budget():
    with pytest.raises(ValueError, match=r"^search \(the output-layer search\) needs algo 'ppo', got 'sac'"):
        TrainConfig("sac", "ViscoElasticRestToRestA-v0", wall_clock_budget=60.0, search={})
    with pytest.raises(ValueError, match=r"^search needs a wall_clock_budget"):
        TrainConfig("ppo", "ViscoElasticRestToRestA-v0", search={})
    with pytest.raises(ValueError, match=r"^search sigma must be"):
        TrainConfig("ppo", "ViscoElasticRestToRestA-v0", wall_clock_budget=60.0, search={"sigma": -1})


def _ppo(env: gym.Env):
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", env, n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")


def test_the_hill_climb_moves_only_to_better_layers_and_leaves_the_best_in_the_model():
    """A score with a known optimum: the deterministic force at the start state should be 0.7."""
    env = gym.make("ViscoElasticRestToRestA-v0")
    model = _ppo(env)
    start, _ = env.reset(seed=0)
    seen: list[float] = []

    def score(policy) -> float:
        force = float(np.asarray(policy.predict(start)[0]).reshape(-1)[0])
        seen.append(-abs(force - 0.7))
        return seen[-1]

    layer = output_layer(model)
    untouched = [p.detach().clone() for p in model.policy.mlp_extractor.parameters()]
    report = search_output_layer(model, score, 2.0, {"candidates": 8, "sigma": 1.0}, np.random.default_rng(0))
    assert report["candidates"] == len(seen) > 8 and report["score_before"] == seen[0]
    assert report["score"] == max(seen) > report["score_before"]  # it kept the best candidate it scored
    assert [s for _, s in report["improvements"]] == sorted(s for _, s in report["improvements"])
    # the model now holds that layer, and only the layer changed
    import torch

    with torch.no_grad():
        mean = float(model.policy.get_distribution(model.policy.obs_to_tensor(start)[0]).distribution.mean.flatten()[0])
    assert -abs(float(np.clip(mean, -1, 1)) - 0.7) == pytest.approx(report["score"], abs=1e-6)
    assert layer is model.policy.action_net
    assert all((a == b).all() for a, b in zip(untouched, model.policy.mlp_extractor.parameters(), strict=True))


def test_the_search_plays_the_argmax_of_a_discrete_policy_and_refuses_other_policies():
    from envs.wrappers import DiscreteActions

    env = DiscreteActions(gym.make("ViscoElasticRestToRestA-v0", time_limit=1.0), n=3)
    model = _ppo(env)
    choices: list[int] = []

    def score(policy) -> float:
        observation, _ = env.reset(seed=0)
        choice = policy.predict(observation)[0]
        choices.append(int(choice))
        assert np.asarray(choice).shape == ()
        return float(choice == 2)

    report = search_output_layer(model, score, 1.0, {"candidates": 4}, np.random.default_rng(1))
    assert set(choices) <= {0, 1, 2} and report["score"] in (0.0, 1.0)
    from stable_baselines3 import SAC

    sac = SAC("MlpPolicy", gym.make("ViscoElasticRestToRestA-v0"), device="cpu")
    with pytest.raises(ValueError, match=r"^the output-layer search needs PPO's actor-critic policy"):
        output_layer(sac)


def test_a_run_with_the_search_keeps_the_searched_model_as_its_best(tmp_path):
    """The trainer's search scores on the validation episodes and saves what it finds as best_model.zip."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.train import make_evaluation_env

    def by_return(records):  # a deterministic score the search can raise: the episode's return
        return [{"score": float(record.episode_return)} for record in records]

    config = TrainConfig(
        "ppo",
        "ViscoElasticRestToRestA-v0",
        timesteps=10**6,
        out=str(tmp_path),
        eval_freq=64,
        eval_episodes=1,
        checkpoint_freq=0,
        progress_bar=False,
        overrides={"n_steps": 16, "batch_size": 32, "n_envs": 2, "policy_kwargs": "dict(net_arch=[8])"},
        env_kwargs={"time_limit": 2.0},
        wall_clock_budget=8.0,
        search={"share": 0.5, "candidates": 4},
    )
    trainer = Trainer(config, scorer=by_return)
    run_dir = trainer.run()
    report = json.loads((run_dir / "search.json").read_text())
    assert report["candidates"] > 1 and report["score"] >= report["score_before"]
    curve = json.loads((run_dir / "evaluations.json").read_text())
    rl = [entry for entry in curve["evaluations"] if not entry.get("search")]
    assert report["score_before"] == max(entry["score"] for entry in rl)  # it started from the best model
    # best_model.zip is the searched model: scored again from the files, it gives the search's score
    model = PPO.load(run_dir / "best_model.zip", device="cpu")
    holder = DummyVecEnv([lambda: gym.make("ViscoElasticRestToRestA-v0", time_limit=2.0)])
    normalizer = VecNormalize.load(str(run_dir / "best_vecnormalize.pkl"), holder)
    normalizer.training = False
    env = make_evaluation_env(config.env_id, trainer.hyperparams, trainer.env_kwargs)
    from agents.episode_sets import VALIDATION_SEED

    again = validation_scorer(env, 1, VALIDATION_SEED, normalizer.normalize_obs, by_return)(model)
    assert again == pytest.approx(report["score"], abs=1e-9)
    if report["score"] > report["score_before"]:
        assert curve["evaluations"][-1]["search"] and curve["evaluations"][-1]["score"] == pytest.approx(report["score"])


@pytest.mark.parametrize(
    "env_id, eval_episodes",
    [
        ("VSAThrowingCubicT2-v0", 1),  # a VSA preset, with its YAML's wrappers and normalisation
        ("ViscoElasticRestToRestRandom-v0", 3),  # a randomised family: several validation episodes
    ],
)
def test_the_search_runs_on_other_problems_and_on_a_family(tmp_path, env_id, eval_episodes):
    """The search is generic: on VSA and on a randomised family it climbs on the validation episodes, and the
    best model it leaves scores what the search reports (the median of those episodes)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.episode_sets import VALIDATION_SEED
    from agents.scoring import score_episodes
    from agents.train import make_evaluation_env

    config = TrainConfig(
        "ppo",
        env_id,
        timesteps=10**6,
        out=str(tmp_path),
        eval_freq=64,
        eval_episodes=eval_episodes,
        checkpoint_freq=0,
        progress_bar=False,
        overrides={"n_steps": 16, "batch_size": 32, "n_envs": 2, "policy_kwargs": "dict(net_arch=[8])"},
        wall_clock_budget=10.0,
        search={"share": 0.4, "candidates": 2},
    )
    trainer = Trainer(config)
    run_dir = trainer.run()
    report = json.loads((run_dir / "search.json").read_text())
    assert report["candidates"] >= 1 and report["score"] >= report["score_before"]
    assert np.isfinite(report["score"])
    model = PPO.load(run_dir / "best_model.zip", device="cpu")
    normalize = None
    if (run_dir / "best_vecnormalize.pkl").exists():
        holder = DummyVecEnv([lambda: make_evaluation_env(env_id, trainer.hyperparams, trainer.env_kwargs)])
        normalizer = VecNormalize.load(str(run_dir / "best_vecnormalize.pkl"), holder)
        normalizer.training = False
        normalize = normalizer.normalize_obs
    env = make_evaluation_env(env_id, trainer.hyperparams, trainer.env_kwargs)
    again = validation_scorer(env, eval_episodes, VALIDATION_SEED, normalize, score_episodes)(model)
    assert again == pytest.approx(report["score"], abs=1e-9)
