"""What a guided method is (:class:`GuidedMethod`) and what it knows of the run it guides (:class:`GuidedContext`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym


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
    settings_introduced: ClassVar[dict[str, Any]] = {}
    """Settings added after units were recorded without them, each with the value that does what the method did
    before it (the benchmark leaves such a setting out of a unit's recorded settings while it has that value)."""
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
