"""The time-optimal rest-to-rest problem of seed 000, everything it means to the agents layer.

:mod:`.problem` (the :class:`~agents.problems.base.Problem`: episode, optimum, score, presets, guided
settings), :mod:`.expert` (the expert of behaviour cloning and DAgger), :mod:`.errata` (seed 000's errata).
"""

from __future__ import annotations

from agents.problems.rest_to_rest.problem import PROBLEM, RestToRestProblem, episode_feedback

__all__ = ["PROBLEM", "RestToRestProblem", "episode_feedback"]
