"""Score episodes against their own optimum, whatever their problem.

Each record knows its problem (``record.task``) and carries its episode as the problem sees it, so
scoring needs no environment: every episode, randomised or not, is scored against the optimum of
its own parameters, solved once per distinct episode and cached by value
(:meth:`agents.problems.Problem.optimum`). The scores themselves are defined by each problem
(each a package under :mod:`agents.problems`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from agents.metrics import summarize
from agents.problems import problem
from agents.rollout import EpisodeRecord


def score_episodes(records: Sequence[EpisodeRecord]) -> list[dict[str, Any]]:
    """The score of each record against its own optimum (``{"score": ..., ...}``, problem-specific fields)."""
    return [problem(record.task).score(record) for record in records]


def summarize_episodes(records: Sequence[EpisodeRecord], scores: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Median, IQM, bootstrap interval and success rate of the scores, with the problem's own medians."""
    if not records:
        raise ValueError("no episodes to summarise")
    summary = summarize([s["score"] for s in scores], [r.success for r in records]).as_dict()
    summary.update(problem(records[0].task).summary(records, scores))
    return summary
