"""Checks of physical parameters that raise a ``ValueError`` naming the parameter and its range.

Every public constructor of the package validates its input with these helpers, so that a bad
value fails at construction with a message a user can act on, instead of surfacing later as a NaN
or as a traceback from deep inside NumPy.
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np


def real_number(name: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Real | np.floating | np.integer):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def positive(name: str, value: object) -> float:
    """Return ``value`` if it is a finite number ``> 0``."""
    number = real_number(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0 (admissible range (0, inf)), got {number!r}")
    return number


def non_negative(name: str, value: object) -> float:
    """Return ``value`` if it is a finite number ``>= 0``."""
    number = real_number(name, value)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0 (admissible range [0, inf)), got {number!r}")
    return number


def nonzero(name: str, value: object) -> float:
    """Return ``value`` if it is a finite number different from zero."""
    number = real_number(name, value)
    if number == 0.0:
        raise ValueError(f"{name} must be nonzero (admissible range (-inf, 0) or (0, inf)), got 0")
    return number


def finite_vector(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a float64 vector of ``size`` finite entries."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a sequence of {size} real numbers, got {value!r}") from error
    if array.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array.tolist()}")
    return array
