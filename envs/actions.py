"""Validation of the actions of both environments: clip what is out of range, reject what is not a number."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def scalar_action(action: object) -> float:
    """Return the action of a single environment (shape ``(1,)``) as a float clipped to ``[-1, 1]``.

    Raises ``ValueError`` for a NaN or infinite action or one of another shape: those are bugs in
    the caller, and clipping them would hide it.
    """
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"action must be a float array of shape (1,), got {action!r}") from error
    if array.shape != (1,):
        raise ValueError(f"action must have shape (1,), got shape {array.shape}")
    value = float(array[0])
    if not math.isfinite(value):
        raise ValueError(f"action must be finite, got {value!r}")
    return -1.0 if value < -1.0 else 1.0 if value > 1.0 else value


def batch_actions(actions: object, num_envs: int) -> npt.NDArray[np.float64]:
    """Return the actions of a vector environment (shape ``(num_envs, 1)``) clipped to ``[-1, 1]``."""
    try:
        array = np.asarray(actions)
        values = array.reshape(-1).astype(np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"actions must be a float array of shape ({num_envs}, 1), got {actions!r}") from error
    if array.shape != (num_envs, 1):
        raise ValueError(f"actions must have shape ({num_envs}, 1), got shape {array.shape}")
    # One reduction detects NaN and infinity (a huge finite sum falls through to the exact check).
    if not math.isfinite(float(values.sum())) and not np.all(np.isfinite(values)):
        raise ValueError("actions must be finite (got NaN or infinity)")
    np.minimum(values, 1.0, out=values)
    np.maximum(values, -1.0, out=values)
    return values
