r"""DAgger (Ross, Gordon and Bagnell 2011): label the states the learner's own rollouts visit, aggregate, refit.

Each iteration rolls out episodes mixing the expert's and the learner's actions, labels every
visited state with the expert's action, adds them to the dataset and refits the policy on the whole
of it; the clone that validates best over all fits is kept (:class:`_BestClone`).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from agents.guided.dataset import (
    FloatArray,
    collect,
    observation_statistics,
    restore_observation_statistics,
    update_normalizer,
)
from agents.guided.experts import Expert
from agents.guided.fit import deterministic_actions, fit
from agents.guided.imitation import Imitation, check_bool, check_float, check_int


class _BestClone:
    """The policy (and observation statistics) that validated best over DAgger's fits."""

    def __init__(self, validate: Callable[[Any], tuple[float, float]] | None) -> None:
        """``validate(model)``: ``(score, return)`` of the model's policy; ``None``: no selection."""
        self.validate = validate
        self.best: tuple[tuple[float, float], int, int, Any, Any] | None = None
        """``((score, return), iteration, epoch, policy weights, observation statistics)`` of the best clone."""
        self.validations: list[tuple[int, float, float]] = []
        """``(epoch, score, return)`` of the current iteration's fit."""

    def consider(self, model: Any, iteration: int, epoch: int) -> None:
        """Validate the model's policy (once an epoch) and keep it if it is the best so far."""
        if self.validate is None or (self.validations and self.validations[-1][0] == epoch):
            return
        score, episode_return = (float(value) for value in self.validate(model))
        self.validations.append((epoch, score, episode_return))
        # by score, then return; a tie: the later clone, fitted on more states or longer
        if self.best is None or (score, episode_return) >= self.best[0]:
            weights = copy.deepcopy(model.policy.state_dict())
            self.best = ((score, episode_return), iteration, epoch, weights, observation_statistics(model))

    def restore(self, model: Any) -> list[int] | None:
        """Load the best clone into ``model``; its ``[iteration, epoch]`` (``None``: nothing was validated)."""
        if self.best is None:
            return None
        model.policy.load_state_dict(self.best[3])
        restore_observation_statistics(model, self.best[4])
        return [self.best[1], self.best[2]]


class DAgger(Imitation):
    r"""DAgger (Ross, Gordon and Bagnell 2011): label the states the learner's own rollouts visit, aggregate, refit.

    Iteration :math:`i = 0, 1, \dots` rolls out ``episodes`` episodes in which each decision executes the
    expert's action with probability :math:`\beta_i = \beta\,\delta^i` (``beta``, ``beta_decay``) and the
    learner's deterministic action otherwise (plus ``action_noise``); every visited state is labelled by
    the expert, added to the dataset, and the policy is refitted on the whole dataset (``epochs``). With
    the default :math:`\beta = 1` the first iteration is behaviour cloning. ``max_queries`` is the
    expert's budget over all iterations, each iteration getting an equal share (states off the optimal
    trajectory are the expensive ones for the LP). With ``select``, the policy is validated every
    ``validate_every`` epochs and after each fit, and the best clone is kept. DAgger refits after every
    iteration, so it keeps no share of the time for a last fit. The other settings are those of
    :class:`agents.guided.bc.BehaviourCloning`.
    """

    settings_defaults: ClassVar[dict[str, Any]] = {
        **Imitation.settings_defaults,
        "iterations": 5,
        "episodes": 4,
        "beta": 1.0,
        "beta_decay": 0.5,
        "select": True,
        "validate_every": 25,
    }

    def __init__(self, context: Any, settings: Any) -> None:
        """Check the settings (those of :class:`agents.guided.bc.BehaviourCloning` and the schedule's)."""
        super().__init__(context, settings)
        check_int("iterations", self.settings["iterations"], 1, 1000)
        check_float("beta", self.settings["beta"], 0.0, 1.0)
        check_float("beta_decay", self.settings["beta_decay"], 0.0, 1.0)
        check_bool("select", self.settings["select"])
        check_int("validate_every", self.settings["validate_every"], 0, 100_000)

    def pretrain(self, model: Any) -> dict[str, Any]:
        """The DAgger iterations; the report for ``guided.json`` (one entry per iteration)."""
        started, env, expert, rng = self._begin()
        s, dataset = self.settings, self.dataset
        share = max(1, int(s["max_queries"]) // int(s["iterations"]))
        clones = _BestClone(self.context.validate if s["select"] else None)
        iterations: list[dict[str, Any]] = []
        normalised = False
        for iteration in range(int(s["iterations"])):
            done = self._iteration(model, env, expert, rng, iteration, share, clones)
            if done is None:  # the expert's budget or the time is spent: nothing new to fit
                break
            iterations.append(done[0])
            normalised = done[1] or normalised
            if self.out_of_time():
                break
        env.close()
        kept = clones.restore(model)
        if not len(dataset):
            return self._nothing_fitted("dagger", expert, started)
        report = {
            **self._expert_report("dagger", expert),
            "dataset_size": len(dataset),
            "observation_statistics_updated": normalised,
            "out_of_time": self.out_of_time(),
            "iterations": iterations,
            "fit_loss": iterations[-1]["fit_loss"],
            "kept": kept,
            "validation_score": clones.best[0][0] if clones.best is not None else None,
        }
        return self._finish(model, dataset, report, started)

    def _iteration(
        self,
        model: Any,
        env: gym.Env,
        expert: Expert,
        rng: np.random.Generator,
        iteration: int,
        share: int,
        clones: _BestClone,
    ) -> tuple[dict[str, Any], bool] | None:
        """Roll out, label, aggregate, refit: the iteration's report and whether the statistics moved.

        ``None`` when the rollouts labelled no new state (the expert's budget or the time is spent).
        """
        s, dataset = self.settings, self.dataset
        beta = float(s["beta"]) * float(s["beta_decay"]) ** iteration
        sigma = float(s["action_noise"])
        executed = 0  # decisions that executed the expert's action

        def act(observation: FloatArray, label: float | None) -> float:
            nonlocal executed
            if label is not None and rng.random() < beta:
                executed += 1
                action = label
            else:
                action = float(deterministic_actions(model, observation)[0])
            return action + sigma * float(rng.normal()) if sigma > 0.0 else action

        size_before = len(dataset)
        tic = time.perf_counter()
        episodes = int(s["episodes"])
        seed = self.context.seed + iteration * episodes
        rollout = collect(env, expert, act, episodes, seed, model.gamma, share, dataset, self.out_of_time)
        if len(dataset) == size_before:
            return None
        normalised = update_normalizer(model, dataset.observations[size_before:])
        clones.validations.clear()
        every = int(s["validate_every"])

        def after_epoch(epoch: int) -> None:
            if every and epoch % every == 0:
                clones.consider(model, iteration, epoch)

        fitted = fit(model, dataset, s, rng, self.out_of_time, after_epoch)
        clones.consider(model, iteration, int(fitted["epochs"]))
        report = {
            "iteration": iteration,
            "beta": beta,
            "expert_actions_executed": executed,
            **rollout,
            "new_states": len(dataset) - size_before,
            "dataset_size": len(dataset),
            **fitted,
            "seconds": time.perf_counter() - tic,
        }
        if clones.validate is not None:
            report["validation_score"] = clones.validations[-1][1]  # of the iteration's fitted clone
            report["validations"] = [list(v) for v in clones.validations]
        return report, normalised
