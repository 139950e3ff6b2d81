"""Training that uses the optimum (issue 13): the guided methods, reported apart from pure RL.

A guided method may

- wrap each training environment, innermost, before the hyperparameter file's wrappers
  (:meth:`GuidedMethod.wrap_env`; e.g. episodes that start on the optimal trajectory),
- act during training through a stable-baselines3 callback (:meth:`GuidedMethod.callback`; e.g. move
  the start states back as training goes on),
- train the policy before reinforcement learning starts (:meth:`GuidedMethod.pretrain`; behaviour
  cloning, DAgger), on a fresh run only (a resumed run continues the RL part).

The time a method spends (expert rollouts, pretraining) counts in the run's wall-clock, so a guided
agent and a pure-RL agent with the same wall-clock budget are compared at equal cost. The methods
are registered in :data:`GUIDED`; ``TrainConfig.guided = {"method": NAME, ...}`` selects one, the
other keys being the method's settings.

The parts: :mod:`~agents.guided.method` (the base and the run's context),
:mod:`~agents.guided.curriculum` (the start-state curriculum), and imitation of the problem's
optimal-feedback expert: :mod:`~agents.guided.experts` (the expert), :mod:`~agents.guided.dataset`
(labelled rollouts, observation statistics, replay), :mod:`~agents.guided.fit` (fitting the policy),
:mod:`~agents.guided.imitation` (what the two methods share), :mod:`~agents.guided.bc` and
:mod:`~agents.guided.dagger` (the methods).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from agents.guided.bc import BehaviourCloning
from agents.guided.curriculum import StartCurriculum
from agents.guided.dagger import DAgger
from agents.guided.method import GuidedContext, GuidedMethod

__all__ = ["GUIDED", "GuidedContext", "GuidedMethod", "GuidedSpec", "guided_method"]


@dataclass(frozen=True)
class GuidedSpec:
    """A guided method: its class and how the report names it."""

    name: str
    """Its key in ``TrainConfig.guided["method"]`` and in run and result names (``'bc'``)."""
    method_class: type[GuidedMethod]
    title: str
    """The report's label."""
    help: str
    """One line for ``--help``."""

    def load_class(self) -> type[GuidedMethod]:
        """The method's class (as :meth:`agents.algorithms.AlgorithmSpec.load_class` gives an algorithm's)."""
        return self.method_class


GUIDED: dict[str, GuidedSpec] = {
    "curriculum": GuidedSpec(
        "curriculum",
        StartCurriculum,
        "start-state curriculum",
        "episodes start at states of the optimal trajectory near the goal and move back to the true start",
    ),
    "bc": GuidedSpec(
        "bc",
        BehaviourCloning,
        "behaviour cloning, then RL",
        "the policy is first fitted to the optimal feedback's actions on its own trajectories, then trained by RL",
    ),
    "dagger": GuidedSpec(
        "dagger",
        DAgger,
        "DAgger, then RL",
        "the policy is fitted to the optimal feedback's actions on the states its own rollouts visit, then trained by RL",
    ),
}
"""The guided methods, by name."""


def guided_method(config: Mapping[str, Any], context: GuidedContext) -> GuidedMethod:
    """The method that ``config`` (``{"method": NAME, setting: value, ...}``) names, with its settings checked."""
    if not isinstance(config, Mapping) or "method" not in config:
        raise ValueError(f"guided must be a mapping with a 'method' among {', '.join(GUIDED)}, got {config!r}")
    name = config["method"]
    if name not in GUIDED:
        raise ValueError(f"guided method must be one of {', '.join(GUIDED)}, got {name!r}")
    settings = {key: value for key, value in config.items() if key != "method"}
    return GUIDED[name].load_class()(context, settings)
