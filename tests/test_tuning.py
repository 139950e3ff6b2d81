"""The Optuna search (issue 13): a study at a wall-clock budget per trial, resumable from its journal."""

from __future__ import annotations

from dataclasses import replace

import pytest

from experiments.cli import main
from experiments.tuning import SEARCH_SPACES, StudySpec, journal_path, open_study, run_study

ENV = "VSAEnergyPumpingLinearT2-v0"


def test_a_study_runs_its_trials_at_the_budget_and_resumes_from_its_journal(tmp_path):
    spec = StudySpec("sac", ENV, trials=1, wall_clock=8.0, eval_freq=400)
    lines: list[str] = []
    study = run_study(spec, tmp_path / "journals", tmp_path / "runs", log=lines.append)
    assert len(study.trials) == 1 and study.trials[0].state.name == "COMPLETE"
    for trial in study.trials:
        assert 0.0 <= trial.value <= 1.0 + 1e-9
        assert trial.user_attrs["train_seconds"] >= 8.0  # the wall-clock ended it, not the step cap
        assert trial.user_attrs["decisions"] > 0
    # a trial left running by an interruption is failed and sampled again; the study resumes to 2 trials
    reopened = open_study(journal_path(tmp_path / "journals", spec), spec)
    reopened.ask()
    more = run_study(replace(spec, trials=2), tmp_path / "journals", tmp_path / "runs", log=lines.append)
    states = [t.state.name for t in more.trials]
    assert states.count("COMPLETE") == 2 and states.count("FAIL") == 1
    assert any("interrupted" in line for line in lines)


@pytest.mark.parametrize("algo", sorted(SEARCH_SPACES))
def test_every_search_space_gives_settings_the_algorithm_accepts(algo):
    import optuna

    from agents.train import TrainConfig, Trainer

    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    for _ in range(4):
        overrides = SEARCH_SPACES[algo](study.ask())
        # the trainer's own checks (hyperparameters resolved, the algorithm's keyword arguments) accept them
        Trainer(TrainConfig(algo=algo, env_id=ENV, overrides=overrides, out="/nonexistent-not-created", run_name="x"))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["tune", "--algo", "sac", "--env", ENV, "--trials", "0"], "--trials"),
        (["tune", "--algo", "sac", "--env", ENV, "--wall-clock", "0"], "--wall-clock"),
        (["tune", "--algo", "sac", "--env", "Nope-v0"], "--env"),
        (["tune", "--show", "/nonexistent/journal.log"], "--show"),
        (["tune"], "--algo and --env"),
    ],
)
def test_bad_tune_commands_say_what_is_wrong(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "j"), "--runs", str(tmp_path / "r")]) == 2
    assert message in capsys.readouterr().err
