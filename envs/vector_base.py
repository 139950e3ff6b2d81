"""What the NumPy-batched vector envs share: arguments, spaces, reset and Gymnasium's two autoreset modes.

A subclass holds the state of its copies and says how to start episodes (:meth:`TaskVectorEnv._start`),
advance one step (:meth:`TaskVectorEnv._advance`), observe (:meth:`TaskVectorEnv._observe`) and
report (:meth:`TaskVectorEnv._infos`); everything else -- the checks of ``num_envs``,
``autoreset_mode`` and ``render_mode``, the batched spaces, the action check, the next-step and
same-step autoreset with ``final_obs``/``final_info`` -- is written here once.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.actions import batch_actions

Advance = tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]
"""What a step of the physics returns: ``(rewards, terminated, truncated)``."""
StepResult = tuple[
    npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]
]


def autoreset_mode_of(value: str | AutoresetMode) -> AutoresetMode:
    """Parse ``'next_step'``/``'same_step'`` (or an :class:`AutoresetMode`)."""
    if isinstance(value, AutoresetMode):
        mode = value
    else:
        modes = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
        if value not in modes:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {value!r}")
        mode = modes[value]
    if mode == AutoresetMode.DISABLED:
        raise ValueError("autoreset_mode must be 'next_step' or 'same_step'; DISABLED is not supported")
    return mode


def copy_seeds(seed: object, num_envs: int) -> list[int | None] | None:
    """One seed per copy from ``reset(seed=...)``, as Gymnasium's ``SyncVectorEnv`` reads it; ``None`` for ``None``.

    An integer ``s`` seeds copy ``i`` with ``s + i``; a list (or tuple) of ``num_envs`` integers or ``None``
    gives each copy its own. Anything else raises ``ValueError`` naming ``seed``.
    """
    if seed is None:
        return None

    def whole(value: object) -> bool:
        return not isinstance(value, bool) and isinstance(value, int | np.integer) and int(value) >= 0

    if whole(seed):
        return [int(seed) + i for i in range(num_envs)]  # type: ignore[call-overload]
    if isinstance(seed, list | tuple):
        if len(seed) != num_envs or not all(value is None or whole(value) for value in seed):
            raise ValueError(
                f"seed must be None, an integer >= 0 or a list of num_envs = {num_envs} integers >= 0 (or None), got {seed!r}"
            )
        return [None if value is None else int(value) for value in seed]
    raise ValueError(f"seed must be None, an integer >= 0 or a list of num_envs = {num_envs} of them, got {seed!r}")


class TaskVectorEnv(VectorEnv):
    """``num_envs`` copies of one of our tasks stepped as a batch, with Gymnasium's autoreset.

    ``autoreset_mode`` is ``"next_step"`` (Gymnasium's default: a finished copy ignores its next
    action and restarts, reporting reward 0 and no termination) or ``"same_step"`` (a finished copy
    restarts at once; its last observation and info are in ``infos["final_obs"]`` and
    ``infos["final_info"]``, as the stable-baselines3 adapter :class:`envs.sb3.VectorEnvAdapter`
    expects). No rendering: use the single environment for that.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        autoreset_mode: str | AutoresetMode,
        render_mode: str | None,
        observation_low: npt.ArrayLike,
        observation_high: npt.ArrayLike,
    ) -> None:
        """Check the arguments and build the spaces (the action is one number in ``[-1, 1]``)."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the vector environment does not render; use the single environment for rendering")
        self.num_envs = int(num_envs)
        self.autoreset_mode = autoreset_mode_of(autoreset_mode)
        self._next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.single_observation_space = spaces.Box(
            np.asarray(observation_low, dtype=np.float32), np.asarray(observation_high, dtype=np.float32), dtype=np.float32
        )
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._restart_pending = False  # whether _autoreset has a True entry
        self._none_done = np.zeros(self.num_envs, dtype=bool)
        self._none_done.setflags(write=False)
        self._maybe_ended = True  # set by _advance: False if it knows that no copy ended this step
        self._all = np.ones(self.num_envs, dtype=bool)
        self._all.setflags(write=False)  # shared by every "_key" mask of the infos

    # ------------------------------------------------------------------ what a task provides
    @abstractmethod
    def _start(self, indices: npt.NDArray[np.intp], options: dict[str, Any] | None) -> None:
        """Start new episodes in the copies ``indices`` (``options`` only from :meth:`reset`)."""

    @abstractmethod
    def _advance(self, u: npt.NDArray[np.float64]) -> Advance:
        """Hold the clipped actions ``u`` for one step; return fresh ``(rewards, terminated, truncated)``."""

    @abstractmethod
    def _observe(self) -> npt.NDArray[np.float32]:
        """The observations of all copies, a fresh ``(num_envs, n_obs)`` array."""

    @abstractmethod
    def _infos(self) -> dict[str, Any]:
        """The infos of all copies, each key with its ``_key`` mask."""

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Reset every copy; ``seed`` as :func:`copy_seeds` reads it; ``options`` (as for the single env) apply to all."""
        seeds = copy_seeds(seed, self.num_envs)
        # The batch's own generator (used only to seed unseeded copies) takes the first copy's seed.
        super().reset(seed=None if seeds is None else seeds[0])
        self._start(np.arange(self.num_envs), options)
        self._autoreset = self._none_done
        self._restart_pending = False
        return self._observe(), self._infos()

    def step(self, actions: npt.NDArray[np.float32]) -> StepResult:
        """Step every copy; finished copies restart in the next step or in the same one (``autoreset_mode``)."""
        u = batch_actions(actions, self.num_envs)
        restarting = self._autoreset if self._next_step else None
        self._maybe_ended = True
        rewards, terminated, truncated = self._advance(u)
        if restarting is not None and self._restart_pending:
            # Next-step autoreset: the copies that finished last step ignore their action and restart.
            indices = np.flatnonzero(restarting)
            self._start(indices, None)
            rewards[indices] = 0.0
            terminated[indices] = False
            truncated[indices] = False
        # _advance may set _maybe_ended = False when it knows that no copy ended (saving an `or` and a count).
        done = terminated | truncated if self._maybe_ended or restarting is None else self._none_done
        observations = self._observe()
        infos = self._infos()
        # np.count_nonzero rather than done.any(): a few microseconds less (any goes through Python).
        if restarting is None and np.count_nonzero(done):  # same-step autoreset
            indices = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in indices:
                final_obs[i] = observations[i]
            final_info: dict[str, Any] = {}
            for key, value in infos.items():
                if not key.startswith("_"):
                    final_info[key], final_info[f"_{key}"] = value, done
            self._start(indices, None)
            observations = self._observe()
            infos = self._infos()
            infos.update(final_obs=final_obs, _final_obs=done, final_info=final_info, _final_info=done)
        self._autoreset = done
        self._restart_pending = done is not self._none_done and bool(np.count_nonzero(done))
        return observations, rewards, terminated, truncated, infos
