"""Validation of the actions of both environments: clip what is out of range, reject what is not a number."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

# 0-d arrays: faster ufunc operands than Python floats.
_ONE = np.asarray(1.0)
_MINUS_ONE = np.asarray(-1.0)


def _refuse_complex(array: npt.NDArray[Any], name: str) -> None:
    """Refuse every dtype but floats and integers: complex (its imaginary part would be dropped), bool, strings, objects.

    Gymnasium's ``Box(-1, 1, (1,), float32)`` holds numbers; a string or an object array would be converted by
    parsing or by calling ``__float__``, and a bool array is a flag, not a force: each is a bug in the caller.
    """
    if array.dtype.kind == "c":
        raise ValueError(
            f"{name} must be real numbers in [-1, 1], got a complex {array.dtype} (its imaginary part would be dropped)"
        )
    if array.dtype.kind not in "fiu":
        raise ValueError(
            f"{name} must be a float (or integer) array with entries in [-1, 1], got dtype {array.dtype} "
            f"({'bool' if array.dtype.kind == 'b' else 'not numbers'})"
        )


def scalar_action(action: object) -> float:
    """Return the action of a single environment (shape ``(1,)``) as a float clipped to ``[-1, 1]``.

    Raises ``ValueError`` for a NaN, infinite, complex, bool, string or object action or one of another
    shape: those are bugs in the caller, and clipping them (or dropping an imaginary part) would hide it.
    """
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        value = float(action[0])  # the usual case, checked in a few hundred nanoseconds
        if not math.isfinite(value):
            raise ValueError(f"action must be finite, got {value!r}")
        return -1.0 if value < -1.0 else 1.0 if value > 1.0 else value
    try:
        array = np.asarray(action)
    except (TypeError, ValueError) as error:
        raise ValueError(f"action must be a float array of shape (1,), got {action!r}") from error
    _refuse_complex(array, "action")
    array = array.astype(np.float64, copy=False)
    if array.shape != (1,):
        raise ValueError(f"action must have shape (1,), got shape {array.shape}")
    value = float(array[0])
    if not math.isfinite(value):
        raise ValueError(f"action must be finite, got {value!r}")
    return -1.0 if value < -1.0 else 1.0 if value > 1.0 else value


def batch_actions(actions: object, num_envs: int) -> npt.NDArray[np.float64]:
    """Return the actions of a vector environment (shape ``(num_envs, 1)``) clipped to ``[-1, 1]``.

    Raises ``ValueError`` for NaN, infinite, complex, bool, string or object actions, or another shape.
    """
    array = np.asarray(actions)
    if array.shape != (num_envs, 1):
        raise ValueError(f"actions must have shape ({num_envs}, 1), got shape {array.shape}")
    _refuse_complex(array, "actions")
    values = array.reshape(-1).astype(np.float64)
    # One reduction detects NaN and infinity (a huge finite sum falls through to the exact check).
    if not math.isfinite(float(np.add.reduce(values))) and not np.all(np.isfinite(values)):
        raise ValueError("actions must be finite (got NaN or infinity)")
    np.minimum(values, _ONE, out=values)
    np.maximum(values, _MINUS_ONE, out=values)
    return values
