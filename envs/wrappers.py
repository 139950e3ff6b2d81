"""Wrappers for training: action repeat, discrete actions, a reward curriculum for the VSA tasks, a history.

:class:`ActionRepeat` gives a coarser decision period on the env's exact step; :class:`DiscreteActions`
lets the agent choose among a few evenly spaced values of a one-dimensional action; :class:`EnergyWarmup`
pays the final energy first and the task's objective after; :class:`ObservationHistory` gives an MLP
policy its recent observations and actions, to infer a joint it does not observe.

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


def _bounds_with_zero(low: Any, high: Any) -> tuple[np.ndarray, np.ndarray]:
    """Flat float32 bounds widened to contain 0 (the padding; the project's spaces all contain it already)."""
    low = np.minimum(np.asarray(low, dtype=np.float64).reshape(-1), 0.0)
    high = np.maximum(np.asarray(high, dtype=np.float64).reshape(-1), 0.0)
    return low.astype(np.float32), high.astype(np.float32)


class ObservationHistory(gym.Wrapper, gym.utils.RecordConstructorArgs):
    r"""The last ``length`` observations and (``actions``) the ``length - 1`` actions between them, as one flat Box.

    For a partially observed family (``observe_parameters=False``) an MLP policy cannot see the
    randomised joint, but it can infer it from how the joint responded to what it did: this wrapper
    gives it that history. The observation after the env's step :math:`k` is

    .. math:: (o_{k-L+1}, \dots, o_k,\; a_{k-L+1}, \dots, a_{k-1})

    with :math:`L` = ``length``: the wrapped env's observations flattened, oldest first and newest
    last, then (with ``actions``, the default) the actions applied between them, :math:`a_j` taking
    :math:`o_j` to :math:`o_{j+1}`, also newest last. An action is recorded as the wrapped env received
    it, in its action space's units: a ``Box`` action clipped to the space's bounds (as the project's
    envs clip what they apply), a ``Discrete`` choice as its number. Entries before the episode's start
    are zeros: at the reset the observation is ``L - 1`` zero observations, then :math:`o_0`, then
    ``L - 1`` zero actions; a reset clears the history. The bounds are the wrapped observation space's
    bounds repeated ``L`` times and the action space's ``L - 1`` times (widened to contain 0, the
    padding, for a space that does not: none of the project's); the dtype is float32. Nothing is drawn
    at random, so equal seeds and actions give equal observations. Rewards, ends and ``info`` pass
    through unchanged.

    Put it outside :class:`ActionRepeat` (after it in a YAML block's ``env_wrapper`` list, which goes
    innermost first): its history is then of decisions, one entry per action the policy chose:
    ``env_wrapper: [{envs.wrappers.ActionRepeat: {repeat: 4}}, {envs.wrappers.ObservationHistory: {length: 8}}]``.
    Inside it (listed before ``ActionRepeat``) the history is of env steps, each held action appearing
    ``repeat`` times. Either way the decision period is the ``repeat`` and ``agents.rollout.applied_action``
    passes through this wrapper (it is no ``ActionWrapper`` and has no ``repeat``).
    """

    @staticmethod
    def check_arguments(length: Any = None, actions: Any = True) -> None:
        """``ValueError`` unless ``length`` is an integer >= 2 and ``actions`` is true or false."""
        if isinstance(length, bool) or not isinstance(length, int | np.integer) or length < 2:
            raise ValueError(f"length must be an integer >= 2 (the observations in the history), got {length!r}")
        if not isinstance(actions, bool | np.bool_):
            raise ValueError(f"actions must be true or false (whether the history holds the actions), got {actions!r}")

    def __init__(self, env: gym.Env, length: int, actions: bool = True) -> None:
        """Wrap an env with a ``Box`` observation (and, with ``actions``, a ``Box`` or ``Discrete`` action)."""
        self.check_arguments(length, actions)
        seen, acted = env.observation_space, env.action_space
        if not isinstance(seen, gym.spaces.Box):
            raise ValueError(f"ObservationHistory needs a Box observation space, got {seen!r}")
        if actions and not isinstance(acted, gym.spaces.Box | gym.spaces.Discrete):
            raise ValueError(f"ObservationHistory with actions needs a Box or Discrete action space, got {acted!r}")
        gym.utils.RecordConstructorArgs.__init__(self, length=length, actions=actions)  # env.spec can remake it
        gym.Wrapper.__init__(self, env)
        self.length = int(length)
        self.actions = bool(actions)
        observation_low, observation_high = _bounds_with_zero(seen.low, seen.high)
        if not self.actions:
            action_low = action_high = np.zeros(0, dtype=np.float32)
        elif isinstance(acted, gym.spaces.Box):
            action_low, action_high = _bounds_with_zero(acted.low, acted.high)
        else:
            action_low, action_high = _bounds_with_zero([acted.start], [acted.start + acted.n - 1])
        self._observations = np.zeros((self.length, observation_low.size), dtype=np.float32)
        self._actions = np.zeros((self.length - 1, action_low.size), dtype=np.float32)
        low = np.concatenate([np.tile(observation_low, self.length), np.tile(action_low, self.length - 1)])
        high = np.concatenate([np.tile(observation_high, self.length), np.tile(action_high, self.length - 1)])
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)

    def _history(self) -> np.ndarray:
        return np.concatenate([self._observations.reshape(-1), self._actions.reshape(-1)])

    def _applied(self, action: Any) -> np.ndarray:
        """``action`` as the wrapped env applied it: a Box action clipped to its bounds, a Discrete choice's number."""
        space = self.env.action_space
        if isinstance(space, gym.spaces.Discrete):
            return np.array([int(np.asarray(action).reshape(-1)[0])], dtype=np.float32)
        flat = np.asarray(action, dtype=np.float64).reshape(-1)
        return np.clip(flat, space.low.reshape(-1), space.high.reshape(-1)).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env and the history: zeros, then the reset's observation."""
        observation, info = self.env.reset(seed=seed, options=options)
        self._observations[:] = 0.0
        self._actions[:] = 0.0
        self._observations[-1] = np.asarray(observation, dtype=np.float32).reshape(-1)
        return self._history(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step the env and push its observation and the applied action onto the history (an invalid action: no push)."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        if self.actions:
            self._actions = np.roll(self._actions, -1, axis=0)
            self._actions[-1] = self._applied(action)
        self._observations = np.roll(self._observations, -1, axis=0)
        self._observations[-1] = np.asarray(observation, dtype=np.float32).reshape(-1)
        return self._history(), reward, terminated, truncated, info


class GoalZoom(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    r"""The observation with its goal errors appended again, seen at the scale of the goal box.

    A goal-box task's observation starts with the errors to the goal divided by their scales (the
    rest-to-rest envs: distance, deflection, speed and rate), and its box is
    :math:`|e_i| \le \tau_i` with :math:`\tau_i` of order 0.01. Normalised over a whole episode,
    those errors are nearly equal at every state near the goal, where a time-optimal policy must act
    most precisely (a policy that cannot tell them apart settles on a cycle just outside the box).
    This wrapper appends :math:`\tanh(e_i / (\text{factor}\,\tau_i))` for each error: about
    :math:`e_i/(\text{factor}\,\tau_i)` within a few times ``factor`` boxes, saturating at
    :math:`\pm 1` beyond. :math:`\tau` is read from the env at every step (a curriculum may change
    it). The observation space is the wrapped one's with those entries, in :math:`[-1, 1]`, appended;
    it is float32, and nothing is drawn at random. Two of them (``factor`` 3, then 30) give two scales:
    the outer one zooms the same errors, still the observation's first entries.

    Needs an env with a goal box, exposing ``goal_tolerance`` (the rest-to-rest envs); put it inside
    :class:`ObservationHistory` (before it in a YAML block's ``env_wrapper`` list) so that the history
    holds the appended entries too.
    """

    @staticmethod
    def check_arguments(factor: Any = 3.0) -> None:
        """``ValueError`` unless ``factor`` is a number in [0.1, 1000]."""
        if isinstance(factor, bool) or not isinstance(factor, int | float | np.integer | np.floating):
            raise ValueError(f"factor must be a number in [0.1, 1000] (goal boxes per unit of the zoom), got {factor!r}")
        if not 0.1 <= float(factor) <= 1000.0:
            raise ValueError(f"factor must lie in [0.1, 1000] (goal boxes per unit of the zoom), got {factor!r}")

    def __init__(self, env: gym.Env, factor: float = 3.0) -> None:
        """Wrap a goal-box env with a flat ``Box`` observation whose first entries are its goal errors."""
        self.check_arguments(factor)
        tolerance = getattr(env.unwrapped, "goal_tolerance", None)
        seen = env.observation_space
        if tolerance is None:
            spec = getattr(env.unwrapped, "spec", None)
            name = spec.id if spec is not None else type(env.unwrapped).__name__
            raise ValueError(f"GoalZoom needs an env with a goal box (goal_tolerance: the rest-to-rest envs); {name} has none")
        if not isinstance(seen, gym.spaces.Box) or len(seen.shape) != 1 or seen.shape[0] < np.size(tolerance):
            raise ValueError(f"GoalZoom needs a flat Box observation holding the goal errors first, got {seen!r}")
        gym.utils.RecordConstructorArgs.__init__(self, factor=factor)
        gym.ObservationWrapper.__init__(self, env)
        self.factor = float(factor)
        self._errors = int(np.size(tolerance))
        zoom = np.ones(self._errors, dtype=np.float32)
        low = np.concatenate([seen.low.astype(np.float32), -zoom])
        high = np.concatenate([seen.high.astype(np.float32), zoom])
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        """The observation, then ``tanh(error / (factor * tolerance))`` of each goal error."""
        flat = np.asarray(observation, dtype=np.float64).reshape(-1)
        tolerance = np.asarray(self.env.unwrapped.goal_tolerance, dtype=np.float64).reshape(-1)
        zoom = np.tanh(flat[: self._errors] / (self.factor * tolerance))
        return np.concatenate([flat, zoom]).astype(np.float32)


WRAPPERS: dict[str, type[gym.Wrapper]] = {
    "ActionRepeat": ActionRepeat,
    "DiscreteActions": DiscreteActions,
    "EnergyWarmup": EnergyWarmup,
    "ClipAction": gym.wrappers.ClipAction,
    "ObservationHistory": ObservationHistory,
    "GoalZoom": GoalZoom,
}
"""The env wrappers a hyperparameter block, ``--set`` or a recorded run may name: the allow-list."""

WRAPPER_ALIASES: dict[str, str] = {
    **{
        f"envs.wrappers.{name}": name
        for name in ("ActionRepeat", "DiscreteActions", "EnergyWarmup", "ObservationHistory", "GoalZoom")
    },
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
    kwargs = {} if kwargs is None else kwargs  # no arguments: still checked (ObservationHistory's length has no default)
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
