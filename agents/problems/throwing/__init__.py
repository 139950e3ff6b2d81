"""The throwing task of seed 001, everything it means to the agents layer.

The energy-pumping problem (:mod:`agents.problems.energy_pumping`) maximising the link velocity at the
final time, with its own presets and guided settings (:mod:`.problem`).
"""

from __future__ import annotations

from agents.problems.throwing.problem import PROBLEM, ThrowingProblem

__all__ = ["PROBLEM", "ThrowingProblem"]
