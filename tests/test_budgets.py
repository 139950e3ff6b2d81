"""Wall-clock budgets and the guided-training hook of the trainer (issue 13)."""

from __future__ import annotations

import json
from typing import Any, ClassVar

import pytest

from agents.guided import GUIDED, GuidedMethod, guided_method
from agents.train import TrainConfig, Trainer

TINY = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"}


def tiny_config(tmp_path: Any, **kwargs: Any) -> TrainConfig:
    return TrainConfig(
        algo="ppo",
        env_id="VSAEnergyPumpingLinearT2-v0",
        out=str(tmp_path),
        run_name="run",
        overrides=dict(TINY),
        eval_freq=0,
        checkpoint_freq=0,
        progress_bar=False,
        **kwargs,
    )


def test_a_wall_clock_budget_stops_the_run_before_its_step_cap(tmp_path: Any) -> None:
    cap = 10_000_000  # far more than 6 s of training on any machine
    run_dir = Trainer(tiny_config(tmp_path, timesteps=cap, wall_clock_budget=6.0)).run()
    summary = json.loads((run_dir / "evaluations.json").read_text())
    assert summary["stopped_by"] == "wall_clock"
    assert summary["wall_clock_budget"] == 6.0
    assert 0 < summary["timesteps"] < cap
    assert summary["train_seconds"] >= 6.0
    assert summary["evaluations"][-1]["train_seconds"] >= 6.0


def test_without_a_wall_clock_budget_the_step_budget_ends_the_run(tmp_path: Any) -> None:
    run_dir = Trainer(tiny_config(tmp_path, timesteps=64)).run()
    summary = json.loads((run_dir / "evaluations.json").read_text())
    assert summary["stopped_by"] == "timesteps"
    assert summary["timesteps"] == 64


@pytest.mark.parametrize("budget", [0, -1.0, float("nan"), float("inf"), "5"])
def test_a_bad_wall_clock_budget_is_refused_by_name(tmp_path: Any, budget: Any) -> None:
    with pytest.raises(ValueError, match="wall_clock_budget"):
        tiny_config(tmp_path, wall_clock_budget=budget)


@pytest.mark.parametrize("guided", [{"method": "nope"}, {"steps": 3}, ["bc"]])
def test_a_bad_guided_method_is_refused_by_name(tmp_path: Any, guided: Any) -> None:
    with pytest.raises(ValueError, match="guided"):
        tiny_config(tmp_path, guided=guided)


class Recording(GuidedMethod):
    """A guided method that records what the trainer asks of it."""

    settings_defaults: ClassVar[dict[str, Any]] = {"mark": 1}
    wraps_env = True
    wrapped = 0
    pretrained = 0

    def wrap_env(self, env: Any) -> Any:
        Recording.wrapped += 1
        return env

    def pretrain(self, model: Any) -> dict[str, Any]:
        Recording.pretrained += 1
        return {"mark": self.settings["mark"]}


def test_the_trainer_wraps_the_training_envs_and_pretrains_once(tmp_path: Any, monkeypatch: Any) -> None:
    spec = GUIDED["bc"]
    monkeypatch.setitem(GUIDED, "bc", type(spec)(spec.name, Recording, spec.title, spec.help))
    Recording.wrapped = Recording.pretrained = 0
    run_dir = Trainer(tiny_config(tmp_path, timesteps=64, guided={"method": "bc", "mark": 7})).run()
    assert Recording.wrapped == 2  # n_envs training envs; the evaluation env is the task's own
    assert Recording.pretrained == 1
    assert json.loads((run_dir / "guided.json").read_text()) == {"mark": 7}
    assert json.loads((run_dir / "config.json").read_text())["config"]["guided"] == {"method": "bc", "mark": 7}


def test_a_guided_method_refuses_unknown_settings(tmp_path: Any) -> None:
    from agents.guided import GuidedContext

    context = GuidedContext("VSAEnergyPumpingLinearT2-v0", {}, 0, 64, lambda: None)  # type: ignore[arg-type,return-value]
    with pytest.raises(ValueError, match="unknown setting"):
        Recording(context, {"other": 1})
    with pytest.raises(ValueError, match="guided method must be one of"):
        guided_method({"method": "nope"}, context)


def test_under_a_wall_clock_budget_the_schedules_run_on_the_wall_clock(tmp_path: Any) -> None:
    from stable_baselines3 import PPO

    overrides = {**TINY, "learning_rate": "lin_1e-3"}
    config = tiny_config(tmp_path, timesteps=10_000_000, wall_clock_budget=6.0)
    config.overrides = overrides
    run_dir = Trainer(config).run()
    model = PPO.load(run_dir / "final_model.zip", device="cpu")
    # against the step cap the schedule would still be at 1 - (a few thousand) / 1e7 ~ 1
    assert model._current_progress_remaining < 0.2
    assert model.policy.optimizer.param_groups[0]["lr"] < 0.2e-3


def test_the_time_spent_in_gradient_updates_is_recorded(tmp_path: Any) -> None:
    run_dir = Trainer(tiny_config(tmp_path, timesteps=256)).run()
    summary = json.loads((run_dir / "evaluations.json").read_text())
    assert 0.0 < summary["gradient_seconds"] < summary["train_seconds"]


def test_the_trainer_tells_its_envs_the_progress_of_the_run(tmp_path: Any, monkeypatch: Any) -> None:
    """Envs with set_training_progress (EnergyWarmup) hear the schedules' progress at every rollout."""
    from envs.wrappers import EnergyWarmup

    heard: list[float] = []
    original = EnergyWarmup.set_training_progress

    def record(self: EnergyWarmup, progress: float) -> None:
        heard.append(progress)
        original(self, progress)

    monkeypatch.setattr(EnergyWarmup, "set_training_progress", record)
    config = tiny_config(tmp_path, timesteps=128)
    config.overrides = {**TINY, "env_wrapper": [{"envs.wrappers.EnergyWarmup": {"until": 0.5}}]}
    Trainer(config).run()
    # 2 envs x 16 steps per rollout: 4 rollouts over 128 steps, each told to both envs
    assert heard[:2] == [0.0, 0.0]
    assert len(heard) == 8 and sorted(heard) == heard and heard[-1] == pytest.approx(0.75)
