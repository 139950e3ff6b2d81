"""What behaviour cloning and DAgger share: their settings and checks, their share of the budget, their report.

Both imitate the problem's optimal-feedback expert (:mod:`agents.guided.experts`) on labelled
rollouts (:mod:`agents.guided.dataset`) by fitting the policy (:mod:`agents.guided.fit`). Under the
run's wall-clock budget (:class:`agents.guided.GuidedContext`) the rollouts stop and the fit ends
its epoch once the run's clock reaches ``budget_share`` of the budget, so that pretraining never
eats the RL phase. After the fit, a Gaussian policy's state-independent log standard deviation is
set (``log_std``), the observation statistics are frozen (``freeze_statistics``) and the expert's
own transitions go to an off-policy replay buffer (``replay``). What was spent is reported in
``guided.json``. The measurements behind the defaults: ``docs/results.md``, "Imitation".
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from agents.guided.dataset import Dataset, FrozenRunningMeanStd, fill_replay_buffer, freeze_observation_statistics
from agents.guided.experts import TIMINGS, Expert, make_expert
from agents.guided.fit import set_log_std
from agents.guided.method import GuidedMethod

__all__ = ["FrozenRunningMeanStd", "Imitation", "check_bool", "check_float", "check_int"]
# FrozenRunningMeanStd is named here too because the VecNormalize pickles of runs saved before 2026-12-23
# name it as agents.guided.imitation.FrozenRunningMeanStd: without it they no longer load.


def check_int(name: str, value: Any, low: int, high: int) -> int:
    """``value`` if it is an integer in ``[low, high]``, else a ``ValueError`` naming the setting."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ValueError(f"setting {name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def check_float(name: str, value: Any, low: float, high: float, low_open: bool = False, high_open: bool = False) -> float:
    """``value`` if it is a finite number in the interval, else a ``ValueError`` naming the setting."""
    ok = not isinstance(value, bool) and isinstance(value, int | float | np.floating) and math.isfinite(value)
    ok = ok and (low < value if low_open else low <= value) and (value < high if high_open else value <= high)
    if not ok:
        left, right = "(" if low_open else "[", ")" if high_open else "]"
        raise ValueError(f"setting {name} must be a number in {left}{low:g}, {high:g}{right}, got {value!r}")
    return float(value)


def check_bool(name: str, value: Any) -> bool:
    """``value`` if it is a bool, else a ``ValueError`` naming the setting."""
    if not isinstance(value, bool):
        raise ValueError(f"setting {name} must be true or false, got {value!r}")
    return value


class Imitation(GuidedMethod):
    """What behaviour cloning and DAgger share: the expert, the settings' checks, the end of pretraining."""

    pretrains = True

    settings_defaults: ClassVar[dict[str, Any]] = {
        "expert": "decision",
        "episodes": 10,
        "action_noise": 0.0,
        "epochs": 200,
        "fit_tolerance": None,
        "batch_size": 64,
        "learning_rate": 1e-3,
        "learning_rate_final": None,
        "interior_weight": 1.0,
        "max_queries": 20_000,
        "value": True,
        "log_std": None,
        "replay": False,
        "budget_share": 0.25,
        "freeze_statistics": True,
    }
    settings_introduced: ClassVar[dict[str, Any]] = {"interior_weight": 1.0}
    """``interior_weight`` (issue 28, 2026-12-24): 1, every label weighs alike, is the fit before it existed."""

    def __init__(self, context: Any, settings: Any) -> None:
        """Check every setting by name and range."""
        super().__init__(context, settings)
        self.dataset = Dataset()
        """The labelled decisions of the last :meth:`pretrain`."""
        s = self.settings
        if s["expert"] not in TIMINGS:
            raise ValueError(f"setting expert must be 'decision' or 'step', got {s['expert']!r}")
        check_int("episodes", s["episodes"], 1, 10_000)
        check_float("action_noise", s["action_noise"], 0.0, 2.0)
        check_int("epochs", s["epochs"], 1, 100_000)
        check_int("batch_size", s["batch_size"], 2, 1_000_000)
        check_float("learning_rate", s["learning_rate"], 0.0, 1.0, low_open=True)
        if s["learning_rate_final"] is not None:
            check_float("learning_rate_final", s["learning_rate_final"], 0.0, float(s["learning_rate"]), low_open=True)
        check_float("interior_weight", s["interior_weight"], 0.0, 1e6, low_open=True)
        check_int("max_queries", s["max_queries"], 1, 10_000_000)
        check_bool("value", s["value"])
        check_bool("replay", s["replay"])
        check_bool("freeze_statistics", s["freeze_statistics"])
        if s["log_std"] is not None:
            check_float("log_std", s["log_std"], -10.0, 2.0)
        if s["fit_tolerance"] is not None:
            check_float("fit_tolerance", s["fit_tolerance"], 0.0, 1.0, low_open=True)
        check_float("budget_share", s["budget_share"], 0.0, 1.0, low_open=True)

    def _begin(self) -> tuple[float, gym.Env, Expert, np.random.Generator]:
        """What pretraining starts with: its start time, an env, the expert bound to it, a generator; an empty dataset."""
        started = time.perf_counter()
        env = self.context.make_env()
        expert = make_expert(env, self.settings["expert"])
        self.dataset = Dataset()
        return started, env, expert, np.random.default_rng(self.context.seed)

    def out_of_time(self) -> bool:
        """Whether the run's clock has reached ``budget_share`` of its wall-clock budget (never without one)."""
        return self._past(float(self.settings["budget_share"]))

    def _past(self, share: float) -> bool:
        """Whether the run's clock has reached ``share`` of its wall-clock budget (never without one)."""
        budget, clock = self.context.wall_clock_budget, self.context.train_seconds
        return budget is not None and clock is not None and clock() >= share * budget

    def _nothing_fitted(self, method: str, expert: Expert, started: float, late: bool | None = None) -> dict[str, Any]:
        """The report when no decision was labelled: out of time (the model is left as it was), else an error.

        ``late``: whether the time is out (default :meth:`out_of_time`).
        """
        if not (self.out_of_time() if late is None else late):
            raise RuntimeError(f"{method}: the expert labelled no decision ({expert.failures} failures)")
        return {
            "method": method,
            "expert": expert.name,
            "expert_queries": expert.queries,
            "expert_seconds": expert.seconds,
            "dataset_size": 0,
            "out_of_time": True,
            "seconds": time.perf_counter() - started,
        }

    @staticmethod
    def _expert_report(method: str, expert: Expert) -> dict[str, Any]:
        """The head of the report: the method and what its expert cost."""
        return {
            "method": method,
            "expert": expert.name,
            "expert_period": expert.period,
            "expert_queries": expert.queries,
            "expert_solves": expert.solves,
            "expert_failures": expert.failures,
            "expert_seconds": expert.seconds,
        }

    def _finish(self, model: Any, dataset: Dataset, report: dict[str, Any], started: float) -> dict[str, Any]:
        """Set the log std, freeze the statistics, fill the replay buffer as the settings say; the report, timed."""
        set_log_std(model, self.settings["log_std"])
        if self.settings["freeze_statistics"]:
            report["observation_statistics_frozen"] = freeze_observation_statistics(model)
        if self.settings["replay"]:
            report["replay_transitions"] = fill_replay_buffer(model, dataset)
        report["seconds"] = time.perf_counter() - started
        return report
