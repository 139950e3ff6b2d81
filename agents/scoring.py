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

import numpy as np

from agents.metrics import interquartile_mean, summarize
from agents.problems import problem
from agents.rollout import EpisodeRecord


def score_episodes(records: Sequence[EpisodeRecord]) -> list[dict[str, Any]]:
    """The score of each record against its own optimum (``{"score": ..., ...}``, problem-specific fields).

    A disturbed episode also gets its problem's clairvoyant fields (``score_clairvoyant``, ...): its score
    against the best any policy could have done knowing the realised disturbance.
    """
    scores = []
    for record in records:
        owner = problem(record.task)
        score = owner.score(record)
        if record.disturbance is not None:
            score.update(owner.clairvoyant(record) or {})
        scores.append(score)
    return scores


def summarize_episodes(records: Sequence[EpisodeRecord], scores: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Median, IQM, bootstrap interval and success rate of the scores, with the problem's own medians."""
    if not records:
        raise ValueError("no episodes to summarise")
    summary = summarize([s["score"] for s in scores], [r.success for r in records]).as_dict()
    summary.update(problem(records[0].task).summary(records, scores))
    clairvoyant = [s["score_clairvoyant"] for s in scores if "score_clairvoyant" in s]
    if clairvoyant:
        if len(clairvoyant) != len(scores):
            raise ValueError(f"{len(clairvoyant)} of {len(scores)} episodes have a clairvoyant score: all or none")
        summary["median_score_clairvoyant"] = float(np.median(clairvoyant))
        summary["iqm_score_clairvoyant"] = interquartile_mean(clairvoyant)
    return summary
