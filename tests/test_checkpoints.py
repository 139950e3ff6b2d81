"""Checkpoints: written as one consistent unit, present after a short run, damaged parts named on --resume."""

from __future__ import annotations

import json
import os
import shutil

import pytest

from agents.checkpoint import CheckpointError, checkpoint_ready, read_state, write_checkpoint
from agents.train import TrainConfig, Trainer
from experiments.cli import main

VSA = "VSAEnergyPumpingLinearT2-v0"


def constant_scorer(records):
    return [{"score": 0.5} for _ in records]


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    """A 64-step SAC run with the default checkpoint interval (50 000 steps, far beyond its budget)."""
    root = tmp_path_factory.mktemp("sac")
    config = TrainConfig(
        algo="sac",
        env_id=VSA,
        timesteps=64,
        out=str(root),
        run_name="run",
        eval_freq=32,
        eval_episodes=1,
        progress_bar=False,
        overrides={"policy_kwargs": "dict(net_arch=[8])", "learning_starts": 16, "batch_size": 16, "buffer_size": 1000},
    )
    assert config.checkpoint_freq > config.timesteps
    return Trainer(config, scorer=constant_scorer).run()


def test_a_run_shorter_than_the_checkpoint_interval_checkpoints_at_its_end(sac_run):
    directory = sac_run / "checkpoint"
    for part in ("model.zip", "replay_buffer.pkl", "vecnormalize.pkl", "state.json"):
        assert (directory / part).exists(), part
    assert read_state(directory)["num_timesteps"] == 64
    leftovers = [p.name for p in sac_run.rglob("*") if "partial" in p.name or p.name.endswith(".old")]
    assert leftovers == []  # no temporary file or folder stays behind


@pytest.mark.parametrize("part", ["replay_buffer.pkl", "state.json", "model.zip", "vecnormalize.pkl"])
def test_a_damaged_part_on_resume_is_named_in_one_line(sac_run, tmp_path, capsys, part):
    run = tmp_path / "run"
    shutil.copytree(sac_run, run)
    path = run / "checkpoint" / part
    os.truncate(path, path.stat().st_size // 3)
    assert main(["train", "--resume", str(run), "--timesteps", "96", "--no-progress-bar"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and str(path) in lines[0] and "delete" in lines[0], err


def test_a_missing_replay_buffer_is_refused_rather_than_resumed_empty(sac_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(sac_run, run)
    (run / "checkpoint" / "replay_buffer.pkl").unlink()
    assert main(["train", "--resume", str(run), "--timesteps", "96", "--no-progress-bar"]) == 2
    assert "replay_buffer.pkl" in capsys.readouterr().err


def write_parts(value):
    def write(directory):
        (directory / "model.zip").write_text(value)
        (directory / "replay_buffer.pkl").write_text(value)

    return write


def test_a_checkpoint_interrupted_while_written_leaves_the_previous_one_whole(tmp_path):
    directory = tmp_path / "checkpoint"
    write_checkpoint(directory, write_parts("first"), lambda: {"num_timesteps": 1})

    def half(folder):
        (folder / "model.zip").write_text("second")
        raise KeyboardInterrupt  # Ctrl-C (or a kill) between two parts

    with pytest.raises(KeyboardInterrupt):
        write_checkpoint(directory, half, lambda: {"num_timesteps": 2})
    assert (directory / "model.zip").read_text() == "first"
    assert (directory / "replay_buffer.pkl").read_text() == "first"
    assert read_state(directory)["num_timesteps"] == 1
    write_checkpoint(directory, write_parts("third"), lambda: {"num_timesteps": 3})  # the leftover is cleared
    assert (directory / "model.zip").read_text() == "third" and read_state(directory)["num_timesteps"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint"]


def test_a_crash_between_the_two_renames_is_recovered(tmp_path):
    directory = tmp_path / "checkpoint"
    write_checkpoint(directory, write_parts("first"), lambda: {"num_timesteps": 1})
    os.replace(directory, tmp_path / "checkpoint.old")  # the state a kill after the first rename leaves
    assert checkpoint_ready(directory)
    assert read_state(directory)["num_timesteps"] == 1 and (directory / "model.zip").read_text() == "first"


def test_a_state_file_of_the_wrong_shape_is_named(tmp_path):
    directory = tmp_path / "checkpoint"
    directory.mkdir()
    (directory / "state.json").write_text(json.dumps([1, 2]))
    with pytest.raises(CheckpointError, match=r"state\.json"):
        read_state(directory)


def test_ctrl_c_while_the_best_model_is_saved_does_not_lose_it_on_resume(tmp_path, monkeypatch):
    from agents import train as train_module
    from agents.checkpoint import TrainingInterrupted

    config = TrainConfig(
        algo="ppo",
        env_id=VSA,
        timesteps=64,
        out=str(tmp_path),
        run_name="run",
        eval_freq=32,
        eval_episodes=1,
        progress_bar=False,
        overrides={"policy_kwargs": "dict(net_arch=[8])", "n_steps": 16, "batch_size": 32, "n_envs": 2},
    )
    saving = train_module.atomic_save

    def interrupted(path, save):
        if path.name == "best_model.zip":
            raise KeyboardInterrupt  # Ctrl-C while the first best model is written
        saving(path, save)

    monkeypatch.setattr(train_module, "atomic_save", interrupted)
    with pytest.raises(TrainingInterrupted):
        Trainer(config, scorer=constant_scorer).run()
    monkeypatch.setattr(train_module, "atomic_save", saving)
    run = tmp_path / "run"
    assert not (run / "best_model.zip").exists()
    Trainer(config, run_dir=run, scorer=constant_scorer).run(resume=True)
    assert (run / "best_model.zip").exists()


@pytest.mark.parametrize("moment", ["setup", "final evaluation"])
def test_ctrl_c_before_or_after_learn_leaves_a_checkpoint_to_resume(tmp_path, monkeypatch, moment):
    """Ctrl-C can land after config.json is written but before learn() starts, or in the final
    evaluation after it (a short unit spends most of its time there): both must leave a checkpoint,
    and the resumed run must finish. Before, neither was inside the handler that saves it."""
    from agents.checkpoint import TrainingInterrupted

    config = TrainConfig(
        algo="ppo",
        env_id=VSA,
        timesteps=64,
        out=str(tmp_path),
        run_name="run",
        eval_freq=32,
        eval_episodes=1,
        checkpoint_freq=0,
        progress_bar=False,
        overrides={"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"},
    )
    original_setup, original_record = Trainer._learning_setup, Trainer.record_evaluation

    def interrupted_setup(self, *args, **kwargs):
        raise KeyboardInterrupt

    def interrupted_final(self, model, logger, final=False):
        if final:
            raise KeyboardInterrupt
        return original_record(self, model, logger, final)

    if moment == "setup":
        monkeypatch.setattr(Trainer, "_learning_setup", interrupted_setup)
    else:
        monkeypatch.setattr(Trainer, "record_evaluation", interrupted_final)
    with pytest.raises(TrainingInterrupted, match="checkpoint saved"):
        Trainer(config, scorer=constant_scorer).run()
    run = tmp_path / "run"
    assert checkpoint_ready(run / "checkpoint") and (run / "config.json").exists()
    monkeypatch.setattr(Trainer, "_learning_setup", original_setup)
    monkeypatch.setattr(Trainer, "record_evaluation", original_record)
    resumed = Trainer(config, run_dir=run, scorer=constant_scorer).run(resume=True)
    summary = json.loads((resumed / "evaluations.json").read_text())
    steps = [entry["timesteps"] for entry in summary["evaluations"]]
    assert summary["timesteps"] == 64 and steps[-1] == 64  # it trained to the end and evaluated there
    assert steps == sorted(set(steps))  # each step evaluated once, none lost or repeated by the resume
