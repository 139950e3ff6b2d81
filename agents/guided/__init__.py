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
are registered in :data:`GUIDED` and loaded lazily; ``TrainConfig.guided = {"method": NAME, ...}``
selects one, the other keys being the method's settings.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym


@dataclass(frozen=True)
class GuidedSpec:
    """A guided method: where its class lives and how the report names it."""

    name: str
    """Its key in ``TrainConfig.guided["method"]`` and in run and result names (``'bc'``)."""
    module: str
    class_name: str
    title: str
    """The report's label."""
    help: str
    """One line for ``--help``."""

    def load_class(self) -> type[GuidedMethod]:
        """The method's class."""
        return getattr(importlib.import_module(self.module), self.class_name)


GUIDED: dict[str, GuidedSpec] = {
    "curriculum": GuidedSpec(
        "curriculum",
        "agents.guided.curriculum",
        "StartCurriculum",
        "start-state curriculum",
        "episodes start at states of the optimal trajectory near the goal and move back to the true start",
    ),
    "bc": GuidedSpec(
        "bc",
        "agents.guided.imitation",
        "BehaviourCloning",
        "behaviour cloning, then RL",
        "the policy is first fitted to the optimal feedback's actions on its own trajectories, then trained by RL",
    ),
    "dagger": GuidedSpec(
        "dagger",
        "agents.guided.imitation",
        "DAgger",
        "DAgger, then RL",
        "the policy is fitted to the optimal feedback's actions on the states its own rollouts visit, then trained by RL",
    ),
}
"""The guided methods, by name."""


@dataclass(frozen=True)
class GuidedContext:
    """What a guided method knows of the run it guides."""

    env_id: str
    env_kwargs: dict[str, Any]
    """The env keyword arguments of the run (the YAML block's and the run's own)."""
    seed: int
    timesteps: int
    """The run's budget in env steps (the cap when a wall-clock budget ends the run first)."""
    make_env: Callable[[], gym.Env]
    """One environment with the training wrappers (and this method's own), unvectorised: for expert rollouts."""
    wall_clock_budget: float | None = None
    """The run's wall-clock budget in s (``None``: the step budget alone ends the run)."""
    train_seconds: Callable[[], float] | None = None
    """The run's clock: its wall-clock so far in s, over its resumed parts (what the budget is spent against)."""
    validate: Callable[[Any], tuple[float, float]] | None = None
    """``(score, return)`` of a model's current policy on the run's validation episodes (the trainer's evaluation).

    The median score against the optimum, then the mean episode return, which orders policies that score
    alike (none of them arriving, say). Never the episodes the agent is scored on where episodes differ:
    the validation seeds are the trainer's own.
    """


class GuidedMethod:
    """A guided method that does nothing (the base of the real ones)."""

    settings_defaults: ClassVar[dict[str, Any]] = {}
    """The method's settings and their defaults; any other key is refused."""
    pretrains: ClassVar[bool] = False
    """Whether :meth:`pretrain` changes the policy (then its score is evaluated before RL starts)."""
    wraps_env: ClassVar[bool] = False
    """Whether :meth:`wrap_env` changes the training env (then the training env is built from single envs)."""

    def __init__(self, context: GuidedContext, settings: Mapping[str, Any]) -> None:
        """Check the settings against :attr:`settings_defaults`."""
        unknown = sorted(set(settings) - set(self.settings_defaults))
        if unknown:
            raise ValueError(
                f"unknown setting(s) {', '.join(map(repr, unknown))} of the guided method {type(self).__name__}; "
                f"expected any of {', '.join(self.settings_defaults) or '(none)'}"
            )
        self.context = context
        self.settings = {**self.settings_defaults, **settings}

    def wrap_env(self, env: gym.Env) -> gym.Env:
        """Each training environment, wrapped innermost (the default: unchanged)."""
        return env

    def callback(self) -> Any:
        """A stable-baselines3 callback acting during RL, or ``None``."""
        return None

    def pretrain(self, model: Any) -> dict[str, Any]:
        """Train ``model``'s policy before RL (fresh runs only); returns what was done, JSON-ready."""
        return {}


def guided_method(config: Mapping[str, Any], context: GuidedContext) -> GuidedMethod:
    """The method that ``config`` (``{"method": NAME, setting: value, ...}``) names, with its settings checked."""
    if not isinstance(config, Mapping) or "method" not in config:
        raise ValueError(f"guided must be a mapping with a 'method' among {', '.join(GUIDED)}, got {config!r}")
    name = config["method"]
    if name not in GUIDED:
        raise ValueError(f"guided method must be one of {', '.join(GUIDED)}, got {name!r}")
    settings = {key: value for key, value in config.items() if key != "method"}
    return GUIDED[name].load_class()(context, settings)
