"""Policies that are not learned, with stable-baselines3's ``predict`` interface.

They can be passed wherever an SB3 model is expected (``evaluate_policy``, our ``evaluate``):
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``.

A free-standing :class:`OpenLoopPolicy` needs the time since the episode began, which an
observation need not contain: like a recurrent SB3 policy, it keeps it in ``state``
(one step counter per copy), reset where ``episode_start`` is true. ``evaluate_policy`` passes both
back in; a hand-written loop must do the same::

    state, start = None, np.ones(1, dtype=bool)
    action, state = policy.predict(obs, state=state, episode_start=start)

A policy bound to an environment (:class:`BoundPolicy`: every reference policy of the problems,
:mod:`agents.problems`) needs neither: it reads the episode and its clock from the environment
itself, so the usual ``action, _ = policy.predict(obs)`` loop gets the same actions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def _batch(observation: npt.ArrayLike, single_size: int) -> tuple[np.ndarray, bool]:
    obs = np.asarray(observation)
    batched = obs.ndim == 2
    if not batched and obs.shape != (single_size,):
        raise ValueError(f"observation must have shape ({single_size},) or (n, {single_size}), got {obs.shape}")
    return (obs if batched else obs[None, :]), batched


class OpenLoopPolicy:
    """Play a fixed sequence of per-step actions, then ``after`` for the rest of the episode."""

    def __init__(self, actions: npt.ArrayLike, after: float = 0.0, observation_size: int | None = None) -> None:
        """``actions``: one action in ``[-1, 1]`` per step."""
        sequence = np.asarray(actions, dtype=np.float64).reshape(-1)
        if sequence.size == 0 or not np.all(np.isfinite(sequence)) or np.any(np.abs(sequence) > 1.0 + 1e-12):
            raise ValueError("actions must be a non-empty sequence of finite values in [-1, 1]")
        if not math.isfinite(after) or abs(after) > 1.0:
            raise ValueError(f"after must lie in [-1, 1], got {after!r}")
        self.actions = np.clip(sequence, -1.0, 1.0)
        self.after = float(after)
        self.observation_size = observation_size

    def __len__(self) -> int:
        return int(self.actions.size)

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]:
        """The action of the current step of each copy; ``state`` is the per-copy step counter."""
        obs = np.asarray(observation)
        count = obs.shape[0] if obs.ndim == 2 else 1
        steps = np.zeros(count, dtype=np.int64) if state is None else np.array(state, dtype=np.int64).reshape(count)
        if episode_start is not None:
            steps[np.asarray(episode_start, dtype=bool).reshape(count)] = 0
        index = np.minimum(steps, self.actions.size - 1)
        actions = np.where(steps < self.actions.size, self.actions[index], self.after).astype(np.float32)
        actions = actions.reshape(count, 1) if obs.ndim == 2 else actions.reshape(1)
        return actions, steps + 1


def episode_step(env: Any) -> int:
    """Steps the (project) env ``env`` has run in its current episode: 0 right after every reset.

    Read from the unwrapped env's ``elapsed_time`` (the time into the episode it was reset to, a
    ``start_step`` reset included) over its task's ``dt``.
    """
    base = env.unwrapped
    return round(float(base.elapsed_time) / float(base.task.dt))


class BoundPolicy:
    """A policy bound to one environment, which reads its episode and the episode's clock from the env itself.

    Its actions do not depend on the ``state`` and ``episode_start`` the caller passes (or not):
    a new episode is one the env has just been reset to (:func:`episode_step` is 0), or one whose
    clock went back since the last call (the env was reset and stepped without the policy being
    asked). Then :meth:`begin` reads the episode from the env -- mid-episode, the rest of it, from
    the current state over the time left -- and :meth:`act` gives the action of each step of it.
    A reset followed by more steps than the last call had seen, none of them asked of the policy,
    is not told from the old episode going on.

    ``predict`` takes one observation, of shape ``(n,)`` (action of shape ``(1,)``) or ``(1, n)``
    (action ``(1, 1)``), and returns as ``state`` the env's step count after the action (shape
    ``(1,)``), for loops that pass it back in.
    """

    def __init__(self, env: Any) -> None:
        """Bind to ``env`` (the very environment the policy will act in, wrapped or not)."""
        self.env = env
        self._step: int | None = None
        """The env's step at the last call (``None``: no episode begun yet)."""

    def begin(self, step: int) -> None:
        """Read the episode the env is in, at its step ``step`` (0 unless the policy was not asked from the reset)."""
        raise NotImplementedError

    def act(self, step: int) -> float:
        """The action at step ``step`` of the current episode."""
        raise NotImplementedError

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]:
        """The action of the env's current step (``state`` and ``episode_start`` are not needed, and not read)."""
        obs = np.asarray(observation)
        if obs.ndim not in (1, 2) or (obs.ndim == 2 and obs.shape[0] != 1):
            raise ValueError(
                "observation: a reference policy is bound to one environment; give it one observation, "
                f"of shape (n,) or (1, n), got {obs.shape}"
            )
        step = episode_step(self.env)
        if self._step is None or step == 0 or step < self._step:
            self.begin(step)
        self._step = step
        action = np.array([self.act(step)], dtype=np.float32)
        return (action.reshape(1, 1) if obs.ndim == 2 else action), np.array([step + 1], dtype=np.int64)


class FeedbackPolicy:
    """A state-feedback law ``observation -> action`` applied to each copy."""

    def __init__(self, law: Callable[[np.ndarray], np.ndarray], observation_size: int, name: str = "feedback") -> None:
        """``law`` maps observations ``(n, observation_size)`` to actions ``(n,)`` in ``[-1, 1]``."""
        self.law = law
        self.observation_size = observation_size
        self.name = name

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """Apply the law."""
        obs, batched = _batch(observation, self.observation_size)
        actions = np.clip(np.asarray(self.law(obs), dtype=np.float64).reshape(-1, 1), -1.0, 1.0).astype(np.float32)
        return (actions if batched else actions[0]), state


def per_step_mean(switching_times: npt.ArrayLike, signs: npt.ArrayLike, final_time: float, dt: float) -> FloatArray:
    r"""Per-step averages of a bang-bang signal: the env action that holds its mean over each step.

    ``signs[i]`` holds on ``[t_i, t_{i+1})`` with ``t_0 = 0`` and the switching times in between; the
    signal is 0 after ``final_time``. Averaging is exact for the rigid body's velocity and the
    closest constant to the signal in :math:`L^2` over each step.
    """
    edges = np.concatenate([[0.0], np.asarray(switching_times, dtype=np.float64), [float(final_time)]])
    values = np.asarray(signs, dtype=np.float64)
    if values.size != edges.size - 1:
        raise ValueError("need one sign per arc (len(switching_times) + 1)")
    steps = math.ceil(final_time / dt - 1e-9)
    grid = np.arange(steps + 1) * dt
    # The integral of the signal from 0 to each grid time, from its piecewise-linear primitive.
    primitive_at_edges = np.concatenate([[0.0], np.cumsum(values * np.diff(edges))])
    primitive = np.interp(np.minimum(grid, edges[-1]), edges, primitive_at_edges)
    return np.diff(primitive) / dt


def constant_policy(value: float, observation_size: int) -> FeedbackPolicy:
    """Always the same action."""
    if not -1.0 <= value <= 1.0:
        raise ValueError(f"value must lie in [-1, 1], got {value!r}")
    return FeedbackPolicy(lambda obs: np.full(obs.shape[0], value), observation_size, name=f"constant {value:+g}")


class EpisodeOptimumPolicy(BoundPolicy):
    """Replay, open loop, a per-step action sequence computed for the episode the bound env is in.

    The sequence is computed when the env starts an episode (:class:`agents.policies.BoundPolicy`
    tells it from the env, whatever the caller passes as ``state``) and indexed by the env's own step
    count: the same actions in ``evaluate``'s loop and in a plain ``action, _ = policy.predict(obs)``
    loop. First asked mid-episode, it computes the sequence of the rest of the episode (from the
    current state over the time left, :meth:`agents.problems.Problem.episode`); a sequence that exists
    only from the episode's start refuses that.
    """

    def __init__(self, env: gym.Env, problem: Any, actions: Callable[[gym.Env, Hashable], npt.ArrayLike]) -> None:
        """Bind to ``env`` (the very environment the policy will act in); ``actions(env, episode)`` gives the sequence."""
        super().__init__(env)
        self.problem = problem
        self.actions = actions
        self._open_loop: OpenLoopPolicy | None = None
        self._origin = 0
        """The env's step the sequence starts at (0 unless the policy was first asked mid-episode)."""

    def episode_actions(self) -> npt.NDArray[np.float64]:
        """The per-step actions of the episode the env is in, from its current step on."""
        episode = self.problem.episode(self.env)
        return np.asarray(self.actions(self.env, episode), dtype=np.float64).reshape(-1)

    def begin(self, step: int) -> None:
        """Compute the sequence of the episode the env is in (of the rest of it, from ``step`` on)."""
        self._open_loop = OpenLoopPolicy(np.clip(self.episode_actions(), -1.0, 1.0), after=0.0)
        self._origin = step

    def act(self, step: int) -> float:
        """The sequence's action at ``step`` (0 after its end)."""
        assert self._open_loop is not None
        index = step - self._origin
        return float(self._open_loop.actions[index]) if index < len(self._open_loop) else self._open_loop.after
