"""The Optuna search (issues 13, 26): a study at a budget in decisions per trial, scored on validation, resumable."""

from __future__ import annotations

from dataclasses import replace

import pytest

import agents.train
from agents.episode_sets import TEST_SEED, VALIDATION_SEED, VALIDATION_SPAN
from agents.hyperparams import load_hyperparams
from experiments.cli import main
from experiments.tuning import PRUNING_POINTS, SEARCH_SPACES, StudySpec, journal_path, open_study, run_study

ENV = "VSAEnergyPumpingLinearT2-v0"
REST = "ViscoElasticRestToRestA-v0"


@pytest.fixture
def episode_seeds(monkeypatch):
    """The seeds of every evaluation the trainer runs, recorded on the way through."""
    seeds: list[int] = []
    original = agents.train.run_episodes

    def recorded(model, env, episodes, seed, **kwargs):
        seeds.extend(range(seed, seed + episodes))
        return original(model, env, episodes, seed=seed, **kwargs)

    monkeypatch.setattr(agents.train, "run_episodes", recorded)
    return seeds


def test_a_study_runs_its_trials_at_the_budget_in_decisions_and_resumes_from_its_journal(tmp_path, episode_seeds):
    spec = StudySpec("sac", ENV, trials=1, decisions=300, eval_freq=100)
    lines: list[str] = []
    study = run_study(spec, tmp_path / "journals", tmp_path / "runs", log=lines.append)
    assert len(study.trials) == 1 and study.trials[0].state.name == "COMPLETE"
    trial = study.trials[0]
    assert 0.0 <= trial.value <= 1.0 + 1e-9
    assert trial.user_attrs["decisions"] == 300  # the budget in decisions ended it, not a clock
    # scored on validation episodes only: no seed of the test set (1 000 000 on) was ever evaluated
    assert episode_seeds and all(VALIDATION_SEED <= seed < VALIDATION_SEED + VALIDATION_SPAN for seed in episode_seeds)
    assert max(episode_seeds) < TEST_SEED
    # a trial left running by an interruption is failed and sampled again; the study resumes to 2 trials
    reopened = open_study(journal_path(tmp_path / "journals", spec), spec)
    SEARCH_SPACES[spec.algo](reopened.ask())  # settings sampled, then the process was cut off
    more = run_study(replace(spec, trials=2), tmp_path / "journals", tmp_path / "runs", log=lines.append)
    states = [t.state.name for t in more.trials]
    assert states.count("COMPLETE") == 2 and states.count("FAIL") == 1
    assert any("interrupted" in line for line in lines)
    # the interrupted settings are the ones run again; a resumed study does not repeat its first trial
    failed = next(t for t in more.trials if t.state.name == "FAIL")
    assert more.trials[-1].params == failed.params
    assert more.trials[-1].params != trial.params and failed.params != trial.params
    third = run_study(replace(spec, trials=3), tmp_path / "journals", tmp_path / "runs", log=lines.append)
    complete = [t.params for t in third.trials if t.state.name == "COMPLETE"]
    assert len(complete) == 3 and all(complete[i] != complete[j] for i in range(3) for j in range(i))


def test_pruning_points_are_equal_shares_of_the_decisions_and_the_env_discount_follows_gamma(tmp_path):
    spec = StudySpec("sac", ENV, trials=1, decisions=400, eval_freq=40)
    study = run_study(spec, tmp_path / "journals", tmp_path / "runs", log=lambda line: None)
    trial = study.trials[0]
    assert trial.state.name == "COMPLETE"
    # evaluations at 40, 80, ..., 400 decisions: the shares 1, 2, ..., 9 of 10 (the last, at the end, is not a pruning point)
    assert sorted(trial.intermediate_values) == list(range(1, PRUNING_POINTS))
    # the VSA's dense reward is discounted per env step by the sampled gamma per decision ** (1 / 4)
    env_kwargs = trial.user_attrs["overrides"]["env_kwargs"]
    assert env_kwargs["reward_gamma"] == pytest.approx(trial.params["gamma"] ** 0.25, abs=1e-12)


@pytest.mark.parametrize(
    "algo, env_id, key",
    [
        ("tqc", REST, "shaping_gamma"),
        ("ppo", REST, "shaping_gamma"),
        ("sac", ENV, "reward_gamma"),
        ("ppo", ENV, "reward_gamma"),
    ],
)
def test_a_trial_keeps_the_blocks_env_side_and_moves_only_its_discount(algo, env_id, key):
    import optuna

    from experiments.tuning import trial_overrides

    spec = StudySpec(algo, env_id, trials=1)
    block = load_hyperparams(algo, env_id)
    assert spec.decisions == int(block["n_timesteps"])  # by default a trial gets the problem's budget
    assert spec.eval_freq == spec.decisions // PRUNING_POINTS
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    for _ in range(6):
        trial = study.ask()
        overrides = trial_overrides(spec, SEARCH_SPACES[algo](trial))
        expected = {**(block.get("env_kwargs") or {}), key: trial.params["gamma"] ** 0.25}
        assert set(overrides["env_kwargs"]) == set(expected)
        for name, value in expected.items():
            assert overrides["env_kwargs"][name] == (pytest.approx(value, abs=1e-12) if name == key else value)
        # the budget (envs, update ratio) and the env side (wrappers, normalisation) are the block's
        assert not {"n_envs", "train_freq", "gradient_steps", "env_wrapper", "normalize", "n_timesteps"} & set(overrides)


@pytest.mark.parametrize("algo", sorted(SEARCH_SPACES))
def test_every_search_space_gives_settings_the_algorithm_accepts(algo):
    import optuna

    from agents.train import TrainConfig, Trainer

    assert "ppo" in SEARCH_SPACES  # every benchmarked algorithm has a space, PPO too
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    for _ in range(4):
        overrides = SEARCH_SPACES[algo](study.ask())
        # the trainer's own checks (hyperparameters resolved, the algorithm's keyword arguments) accept them
        Trainer(TrainConfig(algo=algo, env_id=ENV, overrides=overrides, out="/nonexistent-not-created", run_name="x"))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["tune", "--algo", "sac", "--env", ENV, "--trials", "0"], "--trials"),
        (["tune", "--algo", "sac", "--env", ENV, "--decisions", "0"], "--decisions"),
        (["tune", "--algo", "ppo", "--env", ENV, "--eval-freq", "-5"], "--eval-freq"),
        (["tune", "--algo", "sac", "--env", ENV, "--wall-clock", "3"], "--wall-clock"),
        (["tune", "--algo", "sac", "--env", "Nope-v0"], "--env"),
        (["tune", "--show", "/nonexistent/journal.log"], "--show"),
        (["tune"], "--algo and --env"),
    ],
)
def test_bad_tune_commands_say_what_is_wrong(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "j"), "--runs", str(tmp_path / "r")]) == 2
    assert message in capsys.readouterr().err
