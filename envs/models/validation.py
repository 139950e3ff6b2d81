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


# ---------------------------------------------------------------------- the limits of double precision
FLOAT_MAX = float(np.finfo(np.float64).max)
"""The largest finite double, about 1.8e308."""
FLOAT_TINY = float(np.finfo(np.float64).tiny)
"""The smallest normal double, about 2.2e-308: below it a quotient or product loses its digits and becomes 0."""
FLOAT32_MAX = float(np.finfo(np.float32).max)
"""The largest finite single, about 3.4e38: the bound of a float32 observation space must lie below it."""
SQUARE_LIMIT = math.sqrt(FLOAT_MAX) / 2.0
r"""About 6.7e153: a number whose square, and the sum of four such squares, stays finite in double precision.

The exact steps square rates (:math:`\omega^2`, :math:`\kappa^2 = (\zeta - \omega)(\zeta + \omega)`) and the
shaped rewards square the normalised errors; every such quantity is kept at or below this limit."""
MAX_STEPS = 2**53
"""Most steps an episode may have: the vector environments count steps in float64, exact up to 2^53."""
GAUSSIAN_MAX = 40.0
"""A bound on a standard normal draw in double precision (NumPy's ziggurat returns less than 14 in magnitude:
its tail draws take the logarithm of a uniform double >= 2^-53); used to bound the effect of Gaussian noise."""


def positive_admissible(predicate: object, value: float) -> tuple[float, float] | None:
    """The interval of positive numbers around ``value`` that ``predicate`` accepts, or ``None`` if it accepts none.

    ``predicate(x)`` says whether ``x`` is admissible (the other parameters fixed); the checks it stands
    for are monotone in ``x`` one by one, so the admissible set is an interval. It is located on a grid
    of powers of two from the smallest subnormal to the largest double and its ends refined by bisection
    of the exponent; the ends returned lie inside (rounded inwards to three digits), so that a value
    between them is admissible. When the admissible values form several runs on the grid, the run
    nearest to ``value`` is returned.
    """
    check = predicate  # a callable float -> bool
    step = 16
    exponents = list(range(-1074, 1024, step))
    accepted = [bool(check(math.ldexp(1.0, e))) for e in exponents]  # type: ignore[operator]
    runs: list[tuple[int, int]] = []
    start = None
    for index, ok in enumerate(accepted):
        if ok and start is None:
            start = index
        if not ok and start is not None:
            runs.append((start, index - 1))
            start = None
    if start is not None:
        runs.append((start, len(accepted) - 1))
    if not runs:
        return None
    position = math.log2(value) if value > 0.0 and math.isfinite(value) else 0.0
    first, last = min(runs, key=lambda run: min(abs(exponents[run[0]] - position), abs(exponents[run[1]] - position)))

    def edge(inside: float, outside: float) -> float:
        for _ in range(40):
            middle = 0.5 * (inside + outside)
            if check(2.0**middle):  # type: ignore[operator]
                inside = middle
            else:
                outside = middle
        return 2.0**inside

    low = edge(exponents[first], exponents[first] - step) if first > 0 else 0.0
    high = edge(exponents[last], exponents[last] + step) if last < len(exponents) - 1 else FLOAT_MAX
    return _round_inwards(low, up=True), _round_inwards(high, up=False)


def _round_inwards(value: float, up: bool) -> float:
    """``value`` to three significant digits, rounded up (a lower end) or down (an upper end)."""
    if value == 0.0 or value >= FLOAT_MAX or value < 1e-300:
        return value
    exponent = math.floor(math.log10(value)) - 2
    scale = 10.0**exponent
    mantissa = value / scale
    rounded = (math.ceil(mantissa) if up else math.floor(mantissa)) * scale
    return rounded if math.isfinite(rounded) and rounded > 0.0 else value


def interval_text(interval: tuple[float, float] | None, unit: str = "") -> str:
    """``[low, high] unit`` for a message (``"no value"`` for ``None``)."""
    if interval is None:
        return "no value"
    low, high = interval
    suffix = f" {unit}" if unit else ""
    return f"[{low:.3g}, {high:.3g}]{suffix}"
