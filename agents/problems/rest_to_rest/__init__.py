"""The time-optimal rest-to-rest problem of seed 000, everything it means to the agents layer.

:mod:`.problem` (:class:`RestToRest`, its :class:`~agents.problems.base.Problem`: optimum, score, presets,
guided settings), :mod:`.episode` (an episode and its optimum), :mod:`.policies` (reference and baseline
policies), :mod:`.expert` (the expert of behaviour cloning and DAgger), :mod:`.errata` (seed 000's errata).
"""

from __future__ import annotations

from agents.problems.rest_to_rest.problem import PROBLEM, RestToRest, episode_feedback

__all__ = ["PROBLEM", "RestToRest", "episode_feedback"]
