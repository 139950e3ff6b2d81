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
    cap = 10_000_000  # far more than 2 s of training on any machine
    run_dir = Trainer(tiny_config(tmp_path, timesteps=cap, wall_clock_budget=2.0)).run()
    summary = json.loads((run_dir / "evaluations.json").read_text())
    assert summary["stopped_by"] == "wall_clock"
    assert summary["wall_clock_budget"] == 2.0
    assert 0 < summary["timesteps"] < cap
    assert summary["train_seconds"] >= 2.0
    assert summary["evaluations"][-1]["train_seconds"] >= 2.0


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
    monkeypatch.setitem(GUIDED, "bc", type(spec)(spec.name, __name__, "Recording", spec.title, spec.help))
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
