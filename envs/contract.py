"""What the generic layers (rollout, scoring, references, training, the CLI) rely on of an environment.

Every id this package registers meets it (``tests/test_env_contract.py`` checks each one), and so must
the env of a new problem: the generic code reads nothing else of an env; everything else it needs
of one is asked of the env's problem (:class:`agents.problems.Problem`).

- ``reset(seed=..., options=...)`` and ``step(action)`` return an ``info`` with
  ``info["state"]``: the physical state as finite floats (the same length at every step; the
  recorded trajectories and the report's figures) and ``info["time"]``: the time in s into the
  episode (0 after a plain reset, ``dt`` after the first step; an episode's arrival time).
- ``reset(options=None)`` is a plain reset; the options a problem's ``start_options`` builds
  (the start-state curriculum) start an episode part-way. An unknown option is a ``ValueError``
  naming it.
- ``env.unwrapped`` has ``task.dt`` (the step in s), ``elapsed_time`` (the time in s into the
  episode, ``info["time"]``), and ``state`` (the current state the reference policies read).
- ``metadata["render_modes"]`` includes ``"rgb_array"``: ``render()`` returns an ``(H, W, 3)``
  ``uint8`` image (drawn by the env itself, e.g. with a subclass of :class:`envs.rendering.PygameRenderer`).
- Optional, asked by name (``has_attr``/``env_method``): ``set_training_progress(p)`` (training
  tells the progress in [0, 1]) and ``set_tolerance(t)`` (a goal-box tolerance curriculum).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

INFO_KEYS = ("state", "time")
"""The keys of ``info`` the generic layers read, after every reset and every step."""

RENDER_MODE = "rgb_array"
"""The render mode every env offers (``human`` needs a display)."""


@runtime_checkable
class TaskContract(Protocol):
    """What the generic layers read of an env's task."""

    dt: float
    """The step in s."""


@runtime_checkable
class EnvContract(Protocol):
    """What the generic layers read of an unwrapped env (``env.unwrapped``), besides Gymnasium's API."""

    task: TaskContract
    """The env's task (its step; the rest of it is its problem's business)."""
    elapsed_time: float
    """Time in s into the current episode (``info["time"]``; 0 after a plain reset)."""
    state: npt.NDArray[np.float64]
    """The current state, as the env's problem reads it (privileged reference policies)."""
    metadata: dict[str, Any]
    """Gymnasium's metadata; ``render_modes`` includes :data:`RENDER_MODE`."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """A new episode; ``info`` holds :data:`INFO_KEYS`."""
        ...

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """One step; ``info`` holds :data:`INFO_KEYS`."""
        ...

    def render(self) -> Any:
        """The current frame (an ``(H, W, 3)`` ``uint8`` array in ``rgb_array`` mode)."""
        ...
