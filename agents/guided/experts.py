r"""The optimal-feedback expert that behaviour cloning and DAgger imitate, and what its labels cost.

A problem hands out its expert as :attr:`agents.problems.Problem.expert`: a factory
``expert(env, problem, period)`` of a :class:`ProblemExpert`, the problem's optimal *feedback*
re-solved from the env's measured physical state at every decision (never the observation, so it
is blind to the observation scaling, to ``VecNormalize`` and to the training wrappers' reward
shaping). ``period`` is the number of env steps a decision holds its action for: the learner's
decision period under an action repeat (``timing="decision"``), or 1 (``timing="step"``: the
optimum at the env's own ``dt``, its first action held for the whole decision). :func:`make_expert`
binds the problem's expert to an env; :class:`Expert` counts its queries, solves, failures and time.
What the experts are and how they score: ``docs/results.md``, "Imitation".
"""

from __future__ import annotations

import time
from typing import Protocol

import gymnasium as gym

from agents.problems import PROBLEMS, problem_of
from agents.rollout import decision_period

TIMINGS = ("decision", "step")
"""The values of the setting ``expert``: which decision period the expert's optimum assumes."""


class ProblemExpert(Protocol):
    """What a problem's expert offers: bound to an env at construction, asked once per decision."""

    solves: int
    """Optimisation problems solved so far (LPs, or indirect solves)."""

    def start(self) -> None:
        """A new episode of the env has just been reset."""

    def action(self) -> float | None:
        """The optimal action for the decision starting at the env's current state (``None``: no label)."""


class Expert:
    """A problem's expert bound to an env, queried once per decision, with what its labels cost."""

    def __init__(self, problem_expert: ProblemExpert, period: int) -> None:
        """Count the queries of ``problem_expert``, whose decisions hold for ``period`` env steps."""
        self.problem_expert = problem_expert
        self.period = period
        """Env steps a decision's action is held for."""
        self.name = type(problem_expert).__name__
        """The problem expert's class name (the report's ``expert``)."""
        self.queries = 0
        """Decisions labelled."""
        self.failures = 0
        """Decisions the expert could not label (no label is recorded for them)."""
        self.seconds = 0.0
        """Wall time spent in the expert."""

    @property
    def solves(self) -> int:
        """Optimisation problems solved (LPs, or indirect solves)."""
        return self.problem_expert.solves

    def start(self) -> None:
        """A new episode has just been reset."""
        self.problem_expert.start()

    def label(self) -> float | None:
        """The expert's action for the decision starting at the env's current state (``None``: no label)."""
        started = time.perf_counter()
        try:
            action = self.problem_expert.action()
        finally:
            self.seconds += time.perf_counter() - started
        self.queries += 1
        if action is None:
            self.failures += 1
        return action


def make_expert(env: gym.Env, timing: str = "decision") -> Expert:
    """The expert of ``env``'s problem (its :attr:`Problem.expert`; a ``ValueError`` for a problem without one).

    ``env`` is wrapped as for training: its action repeat is read; ``timing`` is the setting ``expert``.
    """
    problem = problem_of(env)
    if problem.expert is None:
        having = ", ".join(name for name, other in PROBLEMS.items() if other.expert is not None)
        raise ValueError(f"no optimal feedback expert for the {problem.name} problem; experts exist for {having}")
    if timing not in TIMINGS:
        raise ValueError(f"expert timing must be 'decision' or 'step', got {timing!r}")
    period = decision_period(env) if timing == "decision" else 1
    return Expert(problem.expert(env, problem, period), period)
