"""Wrappers for training: action repeat, discrete actions, and a reward curriculum for the VSA tasks.

:class:`ActionRepeat` gives a coarser decision period on the env's exact step; :class:`DiscreteActions`
lets the agent choose among a few evenly spaced values of a one-dimensional action; :class:`EnergyWarmup`
pays the final energy first and the task's objective after.
"""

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


class DiscreteActions(gym.ActionWrapper):
    r"""``Discrete(n)`` actions: choice ``k`` applies the ``k``-th of ``n`` evenly spaced values of the env's action.

    For an env with a one-dimensional ``Box`` action in ``[low, high]``, choice ``k`` in ``0..n-1`` is
    ``low + k (high - low) / (n - 1)``: with ``n = 3`` on the rest-to-rest envs, the forces -1, 0 and +1.
    The env's physics and clock are unchanged; only the agent's choices are fewer. Why: with a
    continuous force PPO lands in a local optimum on rest-to-rest (brake early, then settle with
    small alternating forces), and with the three values of a bang-bang control it finds the
    optimum's final pulse (``docs/tuning.md``, "Three forces"). Usable from a zoo YAML block:
    ``env_wrapper: [{envs.wrappers.DiscreteActions: {n: 3}}, {envs.wrappers.ActionRepeat: {repeat: 4}}]``.
    """

    def __init__(self, env: gym.Env, n: int = 3) -> None:
        """Wrap an env with a one-dimensional ``Box`` action; ``n >= 2`` choices."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ValueError(f"n must be an integer >= 2 (the number of action values), got {n!r}")
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (1,) or not np.all(np.isfinite([space.low, space.high])):
            raise ValueError(f"DiscreteActions needs a bounded one-dimensional Box action space, got {space!r}")
        super().__init__(env)
        low, high = float(space.low[0]), float(space.high[0])
        self.values = np.array([low + k * (high - low) / (n - 1) for k in range(n)], dtype=np.float64)
        self.values[-1] = high  # the bound itself, whatever the rounding
        self.action_space = gym.spaces.Discrete(int(n))
        self._dtype = space.dtype

    def action(self, action: Any) -> np.ndarray:
        """The env's action for choice ``action`` (an integer, or an array holding one)."""
        choice = np.asarray(action).reshape(-1)
        if choice.size != 1 or (not np.issubdtype(choice.dtype, np.integer) and not float(choice[0]).is_integer()):
            raise ValueError(f"action must be one integer in 0..{self.values.size - 1}, got {action!r}")
        k = int(choice[0])
        if not 0 <= k < self.values.size:
            raise ValueError(f"action must be one integer in 0..{self.values.size - 1}, got {action!r}")
        return np.array([self.values[k]], dtype=self._dtype)


class EnergyWarmup(gym.Wrapper):
    r"""A reward curriculum for the VSA tasks: the final energy first, the task's objective after.

    Until the training progress reaches ``until`` (a fraction of the run, told by the trainer through
    :meth:`set_training_progress`), the last step of an episode pays the *energy reach* of the final
    state (:meth:`envs.vsa_task.VSATask.energy_reach`: the objective its total energy would give at the
    best phase) in place of the objective, so the return is the energy gathered by the final time and
    the phase at that time does not count. From ``until`` on (and whenever no trainer tells it a
    progress: evaluation, other tools) the env's own reward passes through unchanged. The agent is
    scored on the objective either way; the optimum is not used.

    Why: the objective at a fixed time rewards a pump only if the oscillation is also in phase at the
    end, which makes a policy with fewer, well-phased pumps a trap for PPO (cubic springs at T = 4 s:
    two of the optimum's three pumps). Gathering energy first and learning the phase after avoids it
    (``docs/tuning.md``, "The final energy first"). Needs ``reward_measure`` ``"objective"`` or
    ``"total_energy"`` (the measures in the objective's units). Usable from a zoo YAML block:
    ``env_wrapper: [{envs.wrappers.EnergyWarmup: {until: 0.5}}]``; under ``rl_zoo3``, which tells no
    progress, it is the plain env.
    """

    def __init__(self, env: gym.Env, until: float = 0.5) -> None:
        """Wrap a VSA env; ``until`` in ``[0, 1]`` is the fraction of training with the energy reward."""
        if isinstance(until, bool) or not isinstance(until, int | float | np.integer | np.floating) or not 0.0 <= until <= 1.0:
            raise ValueError(f"until must be a fraction of training in [0, 1], got {until!r}")
        task = getattr(env.unwrapped, "task", None)
        if not hasattr(task, "energy_reach"):
            raise ValueError(f"EnergyWarmup needs a VSA env (VSAEnergyPumping-v0 and its presets), got {env.unwrapped!r}")
        if task.reward_measure not in ("objective", "total_energy"):
            raise ValueError(
                f"EnergyWarmup needs reward_measure 'objective' or 'total_energy' (the objective's units), "
                f"got {task.reward_measure!r}"
            )
        super().__init__(env)
        self.until = float(until)
        self.training_progress = 1.0

    def set_training_progress(self, progress: float) -> None:
        """The fraction of the training run spent, in ``[0, 1]`` (the trainer calls this)."""
        self.training_progress = float(progress)

    @property
    def warming_up(self) -> bool:
        """Whether the final step pays the energy reach (the progress is below ``until``)."""
        return self.training_progress < self.until

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The env's step; while warming up, the final step's objective replaced by the energy reach."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        if terminated and self.warming_up:
            task = self.env.unwrapped.task
            phi, rate = info["deflection"], info["deflection_rate"]
            gap = float(task.energy_reach(phi, rate)) - float(task.objective_value(phi, rate))
            reward = float(reward) + (task.reward_gamma * gap if task.reward == "dense" else gap)
        return observation, reward, terminated, truncated, info
