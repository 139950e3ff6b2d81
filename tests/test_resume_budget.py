"""A run interrupted anywhere and resumed spends the budget of one that was not: the same decisions, the same updates.

Before, a PPO checkpoint taken inside a rollout counted that rollout's steps, which the checkpoint does not
hold: the resumed run ended past (or short of) the frozen budget (64 decisions became 70 in the Ray test;
a campaign unit ended at 501 584 of 501 760). An off-policy run with ``train_freq`` 4 resumed between two
updates made its updates 4 steps after the resume, off the uninterrupted run's step counts, and ended past
its budget.
"""

from __future__ import annotations

import json

import pytest
from stable_baselines3.common.callbacks import BaseCallback

from agents.algorithms import algorithm as algorithm_spec
from agents.checkpoint import TrainingInterrupted, read_state
from agents.train import TrainConfig, Trainer

VSA = "VSAEnergyPumpingLinearT2-v0"


def constant_scorer(records):
    return [{"score": 0.5} for _ in records]


class CtrlCAt(BaseCallback):
    """Ctrl-C as the step count reaches ``step``."""

    def __init__(self, step: int) -> None:
        super().__init__()
        self.step = step

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.step:
            raise KeyboardInterrupt
        return True


def config(tmp_path, name, algo, overrides, timesteps, checkpoint_freq=32):
    return TrainConfig(
        algo=algo,
        env_id=VSA,
        timesteps=timesteps,
        out=str(tmp_path),
        run_name=name,
        eval_freq=32,
        eval_episodes=1,
        checkpoint_freq=checkpoint_freq,
        progress_bar=False,
        overrides={"policy_kwargs": "dict(net_arch=[8])", **overrides},
    )


def updates(run, algo):
    """The gradient updates the run's final model made (SB3 counts them in ``_n_updates``)."""
    model = algorithm_spec(algo).load_class().load(run / "final_model.zip", device="cpu")
    return int(model._n_updates)


def interrupted_then_resumed(tmp_path, monkeypatch, algo, overrides, timesteps, at):
    setup = Trainer._learning_setup

    def with_ctrl_c(self, model, vec_env):
        callbacks, remaining = setup(self, model, vec_env)
        return [*callbacks, CtrlCAt(at)], remaining

    monkeypatch.setattr(Trainer, "_learning_setup", with_ctrl_c)
    with pytest.raises(TrainingInterrupted):
        Trainer(config(tmp_path, "cut", algo, overrides, timesteps), scorer=constant_scorer).run()
    monkeypatch.setattr(Trainer, "_learning_setup", setup)
    run = tmp_path / "cut"
    saved = read_state(run / "checkpoint")["num_timesteps"]
    Trainer(config(tmp_path, "cut", algo, overrides, timesteps), run_dir=run, scorer=constant_scorer).run(resume=True)
    whole = Trainer(config(tmp_path, "whole", algo, overrides, timesteps), scorer=constant_scorer).run()
    return run, whole, saved


def test_ppo_interrupted_inside_a_rollout_resumes_from_its_start_and_ends_on_the_budget(tmp_path, monkeypatch):
    overrides = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "n_epochs": 2}  # rollouts of 32 decisions
    run, whole, saved = interrupted_then_resumed(tmp_path, monkeypatch, "ppo", overrides, 96, at=38)
    assert saved == 32  # the rollout in progress (steps 32-38) is not in the checkpoint, so it is not counted
    for folder in (run, whole):
        assert json.loads((folder / "evaluations.json").read_text())["timesteps"] == 96
    assert updates(run, "ppo") == updates(whole, "ppo") == 3 * 2  # three rollouts, two epochs each
    steps = [e["timesteps"] for e in json.loads((run / "evaluations.json").read_text())["evaluations"]]
    assert steps == sorted(set(steps))  # no step evaluated twice by the resume


def test_off_policy_interrupted_between_updates_keeps_the_updates_where_an_uninterrupted_run_makes_them(tmp_path, monkeypatch):
    overrides = {"train_freq": 4, "gradient_steps": 1, "learning_starts": 8, "batch_size": 8, "buffer_size": 1000}
    run, whole, saved = interrupted_then_resumed(tmp_path, monkeypatch, "sac", overrides, 64, at=18)
    assert saved % 4 != 0  # interrupted between two updates (the replay buffer holds every counted step)
    for folder in (run, whole):
        assert json.loads((folder / "evaluations.json").read_text())["timesteps"] == 64
    assert updates(run, "sac") == updates(whole, "sac") == (64 - 8) // 4  # at 12, 16, ..., 64


def test_a_periodic_ppo_checkpoint_is_taken_between_rollouts(tmp_path):
    overrides = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "n_epochs": 1}
    settings = config(tmp_path, "run", "ppo", overrides, 96, checkpoint_freq=40)  # 40: inside the second rollout
    saved = []
    original = Trainer.save_checkpoint

    class Recording(Trainer):
        def save_checkpoint(self, model):
            original(self, model)
            saved.append(read_state(self.checkpoint_dir)["num_timesteps"])

    Recording(settings, scorer=constant_scorer).run()
    assert saved and all(count % 32 == 0 for count in saved)  # whole rollouts only
    assert 64 in saved  # the periodic one, at the first rollout's start after step 40
