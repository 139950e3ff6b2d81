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
