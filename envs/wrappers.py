"""Wrappers for training: action repeat (a coarser decision period on the env's exact step)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class ActionRepeat(gym.Wrapper):
    """Hold each action for ``repeat`` env steps and return the sum of their rewards.

    The env still steps at its own ``dt`` with its exact physics, ends its episodes where it would
    (the repeat stops early at termination or truncation) and reports its own ``info["time"]``, so
    an agent trained with this wrapper is scored on the env's own clock. Usable from a zoo YAML
    block: ``env_wrapper: [{envs.wrappers.ActionRepeat: {repeat: 4}}]``.
    """

    def __init__(self, env: gym.Env, repeat: int = 2) -> None:
        """Wrap ``env``; ``repeat >= 1`` env steps per action."""
        if isinstance(repeat, bool) or not isinstance(repeat, int | np.integer) or repeat < 1:
            raise ValueError(f"repeat must be an integer >= 1, got {repeat!r}")
        super().__init__(env)
        self.repeat = int(repeat)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env up to ``repeat`` times with the same action."""
        total = 0.0
        for _ in range(self.repeat):
            observation, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        return observation, total, terminated, truncated, info
