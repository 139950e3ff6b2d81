"""Argument types of ``ejgym``: each refuses a value outside its range with the range, in one line.

argparse prefixes the message with the flag (``argument --episodes: ...``), so a bad number on the
command line is refused by name before anything is built, solved or written.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable

SEED_MAX = 2**32 - 1
"""Largest seed: NumPy's legacy ``np.random.seed``, which stable-baselines3 calls, takes seeds below 2^32."""

THREADS_MAX = 4 * (os.cpu_count() or 1)
"""Most torch threads (four per core): far more than helps, and torch crashes (SIGSEGV) at 100 000."""

RUN_NAME_MAX = 128
"""Longest run name: a folder name, with room in a path for the files below it (a name is at most 255 bytes)."""

_RUN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=@,-]*")
_NUMBER = re.compile(r"[+-]?(\d[\d_]*\.?\d*|\.\d+)([eE][+-]?\d+)?")


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    def text(value: float) -> str:
        return str(value) if isinstance(value, int) else f"{value:g}"

    left = "(" if low_open or low is None else "["
    right = ")" if high_open or high is None else "]"
    return f"{left}{'-inf' if low is None else text(low)}, {'inf' if high is None else text(high)}{right}"


def integer(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: a decimal integer in ``[low, high]`` (``None``: unbounded)."""

    def parse(text: str) -> int:
        range_text = _interval(low, high, False, False)
        try:
            if not re.fullmatch(r"\s*[+-]?\d[\d_]*\s*", text):
                raise ValueError
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a decimal integer in {range_text}, got {text!r}") from None
        if (low is not None and value < low) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be an integer in {range_text}, got {text!r}")
        return value

    return parse


def real(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    nonzero: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """An argparse type: a finite decimal number in the interval (``None``: unbounded), optionally nonzero."""

    def parse(text: str) -> float:
        bounded = low is not None or high is not None
        range_text = (f"in {_interval(low, high, low_open, high_open)}" if bounded else "") + (f" {unit}" if unit else "")
        if nonzero:
            range_text = f"{range_text}, nonzero" if bounded else "other than 0"
        value = float(text) if _NUMBER.fullmatch(text.strip()) else math.nan
        if not math.isfinite(value):  # hex, words, nan, inf, and decimals beyond double precision
            raise argparse.ArgumentTypeError(f"must be a finite decimal number {range_text}, got {text!r}")
        too_low = low is not None and (value <= low if low_open else value < low)
        too_high = high is not None and (value >= high if high_open else value > high)
        if too_low or too_high or (nonzero and value == 0.0):
            raise argparse.ArgumentTypeError(f"must be a number {range_text}, got {text!r}")
        return value

    return parse


def folder(text: str) -> str:
    """An argparse type: a folder name, not empty (``""`` would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a folder, got {text!r} (for the current folder write .)")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"must be a path without NUL characters, got {text!r}")
    return text


def path(text: str) -> str:
    """An argparse type: a file path, not empty."""
    if not text.strip() or "\0" in text:
        raise argparse.ArgumentTypeError(f"must name a file, got {text!r}")
    return text


def run_name(text: str) -> str:
    """An argparse type: one folder name of letters, digits and ``._+=@,-``, at most :data:`RUN_NAME_MAX` long."""
    if len(text) > RUN_NAME_MAX or not _RUN_NAME.fullmatch(text) or text in (".", ".."):
        shown = text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"
        raise argparse.ArgumentTypeError(
            f"must be one folder name of 1 to {RUN_NAME_MAX} characters, ASCII letters, digits and ._+=@,- "
            f"(starting with a letter or digit), got {shown!r}"
        )
    return text


def positive_interval(accepted: Callable[[float], bool], value: float) -> tuple[float, float] | None:
    """The interval of positive numbers nearest to ``value`` that ``accepted`` takes, or ``None`` if it takes none.

    For checks monotone in one argument (the others fixed), found on the powers of two of double
    precision and refined by bisection of the exponent; the ends are rounded inwards to three digits,
    so that a number printed between them is accepted.
    """
    exponents = list(range(-1074, 1024, 4))
    runs: list[list[int]] = []
    for index, exponent in enumerate(exponents):
        if accepted(math.ldexp(1.0, exponent)):
            if runs and runs[-1][1] == index - 1:
                runs[-1][1] = index
            else:
                runs.append([index, index])
    if not runs:
        return None
    position = math.log2(value) if 0.0 < value < math.inf else 0.0
    first, last = min(runs, key=lambda run: min(abs(exponents[run[0]] - position), abs(exponents[run[1]] - position)))

    def edge(inside: float, outside: float) -> float:
        for _ in range(50):
            middle = 0.5 * (inside + outside)
            inside, outside = (middle, outside) if accepted(2.0**middle) else (inside, middle)
        return 2.0**inside

    low = edge(exponents[first], exponents[first] - 4) if first > 0 else 0.0
    high = edge(exponents[last], exponents[last] + 4) if last < len(exponents) - 1 else math.inf
    return _inwards(low, up=True), _inwards(high, up=False)


def _inwards(value: float, up: bool) -> float:
    if not 1e-300 < value < 1e300:
        return value
    scale = 10.0 ** (math.floor(math.log10(value)) - 2)
    rounded = (math.ceil(value / scale) if up else math.floor(value / scale)) * scale
    return rounded if (rounded >= value if up else rounded <= value) else value
