"""Arithmetic that gives identical results on Python floats and on NumPy arrays.

The single environments run their step on Python floats (scalar speed), the vector environments on
arrays; both call the same functions, and these helpers keep the results bit-for-bit equal.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def sqrt(x: Any) -> Any:
    """Square root, correctly rounded (IEEE 754) for floats and arrays alike.

    ``x ** 0.5`` would not do: NumPy's vectorised power and C's ``pow`` differ in the last bit.
    """
    return math.sqrt(x) if isinstance(x, float) else np.sqrt(x)


def maximum(a: Any, b: Any) -> Any:
    """Elementwise maximum of floats or arrays (the same value either way)."""
    if isinstance(a, float) and isinstance(b, float):
        return a if a >= b else b
    return np.maximum(a, b)


def integer_power(x: Any, exponent: int) -> Any:
    """``x ** exponent`` for a positive integer exponent, by repeated multiplication.

    The same operations in the same order on floats and on arrays, so the results are bit-for-bit
    equal (NumPy's vectorised ``**`` and C's ``pow`` differ in the last bit for about one value in
    fifteen).
    """
    result = x
    for _ in range(exponent - 1):
        result = result * x
    return result


def steps_covering(duration: float, dt: float) -> int:
    """The least number of steps of ``dt`` whose total is at least ``duration`` (at least 1).

    ``ceil(duration / dt)`` with a relative allowance of 1e-9 for the rounding of the quotient, so
    that a duration of exactly ``N dt`` gives ``N`` and not ``N + 1``.
    """
    return max(1, math.ceil(duration / dt - 1e-9))


def whole_steps(duration: float, dt: float, name: str = "final_time") -> int:
    """``duration / dt`` when it is a whole number (>= 1) of steps; a ``ValueError`` naming ``name`` otherwise."""
    steps = round(duration / dt)
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * duration:
        raise ValueError(f"{name} must be a whole number (>= 1) of steps dt = {dt:g} s, got {name} = {duration!r}")
    return steps
