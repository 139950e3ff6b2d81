"""Wrappers for training: action repeat, discrete actions, and a reward curriculum for the VSA tasks.

:class:`ActionRepeat` gives a coarser decision period on the env's exact step; :class:`DiscreteActions`
lets the agent choose among a few evenly spaced values of a one-dimensional action; :class:`EnergyWarmup`
pays the final energy first and the task's objective after.

A hyperparameter block, ``--set env_wrapper=...`` and a recorded run name their wrappers by a key of
:data:`WRAPPERS` (or its zoo name in :data:`WRAPPER_ALIASES`, ``envs.wrappers.ActionRepeat``), with
literal keyword arguments: :func:`wrappers_from_spec` looks them up there and checks the arguments. A
wrapper name is data, never a module path to import (issue 27).
"""

from __future__ import annotations

import inspect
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

    @staticmethod
    def check_arguments(repeat: Any = 2) -> None:
        """``ValueError`` unless ``repeat`` is an integer >= 1."""
        if isinstance(repeat, bool) or not isinstance(repeat, int | np.integer) or repeat < 1:
            raise ValueError(f"repeat must be an integer >= 1, got {repeat!r}")

    def __init__(self, env: gym.Env, repeat: int = 2) -> None:
        """Wrap ``env``; ``repeat >= 1`` env steps per action."""
        self.check_arguments(repeat)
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
    The env's physics and clock are unchanged; only the agent's choices are fewer. Tried on
    rest-to-rest, where PPO with a continuous force brakes early and settles with small forces: with
    the three values of a bang-bang control one run on case B found the optimum's final pulse, others
    coasted at 0 instead, and the protocol keeps the continuous force (``docs/tuning.md``, "The final
    energy first, and three forces"). Usable from a zoo YAML block:
    ``env_wrapper: [{envs.wrappers.DiscreteActions: {n: 3}}, {envs.wrappers.ActionRepeat: {repeat: 4}}]``.
    """

    @staticmethod
    def check_arguments(n: Any = 3) -> None:
        """``ValueError`` unless ``n`` is an integer >= 2."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ValueError(f"n must be an integer >= 2 (the number of action values), got {n!r}")

    def __init__(self, env: gym.Env, n: int = 3) -> None:
        """Wrap an env with a one-dimensional ``Box`` action; ``n >= 2`` choices."""
        self.check_arguments(n)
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

    @staticmethod
    def check_arguments(until: Any = 0.5) -> None:
        """``ValueError`` unless ``until`` is a number in ``[0, 1]``."""
        if isinstance(until, bool) or not isinstance(until, int | float | np.integer | np.floating) or not 0.0 <= until <= 1.0:
            raise ValueError(f"until must be a fraction of training in [0, 1], got {until!r}")

    def __init__(self, env: gym.Env, until: float = 0.5) -> None:
        """Wrap a VSA env; ``until`` in ``[0, 1]`` is the fraction of training with the energy reward."""
        self.check_arguments(until)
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


WRAPPERS: dict[str, type[gym.Wrapper]] = {
    "ActionRepeat": ActionRepeat,
    "DiscreteActions": DiscreteActions,
    "EnergyWarmup": EnergyWarmup,
    "ClipAction": gym.wrappers.ClipAction,
}
"""The env wrappers a hyperparameter block, ``--set`` or a recorded run may name: the allow-list."""

WRAPPER_ALIASES: dict[str, str] = {
    **{f"envs.wrappers.{name}": name for name in ("ActionRepeat", "DiscreteActions", "EnergyWarmup")},
    "gymnasium.wrappers.ClipAction": "ClipAction",
}
"""The zoo's names of the wrappers (what ``rl_zoo3`` imports), read as the registry keys they stand for.

The committed YAML files and result files use them: ``envs.wrappers.ActionRepeat`` is ``ActionRepeat``.
"""

_LITERALS = (bool, int, float, str, type(None))


def _admissible() -> str:
    return f"{', '.join(WRAPPERS)} (or their zoo names {', '.join(WRAPPER_ALIASES)})"


def wrapper_class(name: Any, where: str = "env_wrapper") -> type[gym.Wrapper]:
    """The wrapper registered as ``name`` (a key of :data:`WRAPPERS` or a zoo alias); ``ValueError`` naming it otherwise."""
    key = WRAPPER_ALIASES.get(name, name) if isinstance(name, str) else None
    if key not in WRAPPERS:
        raise ValueError(f"{where}: {name!r} is not an env wrapper of this project; admissible: {_admissible()}")
    return WRAPPERS[key]


def wrapper_parameters(wrapper: type[gym.Wrapper]) -> list[str]:
    """The keyword arguments of ``wrapper`` besides the env."""
    parameters = inspect.signature(wrapper.__init__).parameters
    plain = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return [name for name, p in parameters.items() if name not in ("self", "env") and p.kind in plain]


def _check_kwargs(name: str, wrapper: type[gym.Wrapper], kwargs: Any, where: str) -> dict[str, Any]:
    if kwargs is None:
        return {}
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where}: the arguments of {name} must be a mapping of name: value, got {kwargs!r}")
    accepted = wrapper_parameters(wrapper)
    unknown = [key for key in kwargs if key not in accepted]
    if unknown:
        takes = f"it takes {', '.join(accepted)}" if accepted else "it takes none"
        raise ValueError(f"{where}: {name} takes no argument {', '.join(map(repr, unknown))}; {takes}")
    for key, value in kwargs.items():
        if not isinstance(value, _LITERALS):  # a number out of range is the wrapper's own check, below
            raise ValueError(f"{where}: {name} {key} must be a literal value (a number, a string, true/false), got {value!r}")
    check = getattr(wrapper, "check_arguments", None)
    if check is not None:
        try:
            check(**kwargs)
        except ValueError as error:
            raise ValueError(f"{where}: {name}: {error}") from None
    return dict(kwargs)


def wrappers_from_spec(spec: Any, where: str = "env_wrapper") -> list[tuple[type[gym.Wrapper], dict[str, Any]]]:
    """The wrappers of a zoo ``env_wrapper`` value, outermost last, each with its checked keyword arguments.

    ``spec`` is what the zoo accepts: a name, a one-entry mapping ``{name: {arg: value}}``, or a list
    of these; ``None`` or an empty list is no wrapper. Names are keys of :data:`WRAPPERS` or their zoo
    aliases; arguments are the wrapper's own, with literal values. Anything else is a ``ValueError``
    naming it and what is admissible (nothing is imported or called but the wrapper's own check).
    """
    if spec is None or spec == "" or spec == []:
        return []
    items = spec if isinstance(spec, list) else [spec]
    wrappers: list[tuple[type[gym.Wrapper], dict[str, Any]]] = []
    for item in items:
        if isinstance(item, dict):
            if len(item) != 1:
                raise ValueError(f"{where}: each entry names one wrapper ({{name: {{argument: value}}}}), got {item!r}")
            ((name, kwargs),) = item.items()
        elif isinstance(item, str):
            name, kwargs = item, None
        else:
            raise ValueError(
                f"{where} must be a wrapper name, {{name: {{argument: value}}}} or a list of these; got {item!r}; "
                f"admissible names: {_admissible()}"
            )
        wrapper = wrapper_class(name, where)
        wrappers.append((wrapper, _check_kwargs(str(name), wrapper, kwargs, where)))
    return wrappers
