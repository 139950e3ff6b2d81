"""The rest-to-rest problem's expert for behaviour cloning and DAgger (:mod:`agents.guided.experts`).

The exact discrete-time optimum :math:`N^*(x)` of the env re-solved from its measured state at every
decision: the LP feedback of :mod:`optimal.rest_to_rest.feedback`, as the ``lp`` reference policy
plays it, with each control held for the expert's period (the LP on block sums of the env's own
columns, the goal box checked at every env step). Where the goal box is out of reach of the search
it pushes towards the target at full force, as that policy does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym


class RestToRestExpert:
    """The LP feedback of :mod:`optimal.rest_to_rest.feedback` with each action held for ``period`` env steps."""

    def __init__(self, env: gym.Env, problem: Any, period: int, feedback: Callable[..., Any]) -> None:
        """Bind to ``env``; ``feedback(episode, hold=period)`` is the LP feedback of one of ``problem``'s episodes."""
        self.env, self.problem, self.period = env, problem, period
        self.feedback_of = feedback
        self.solves = 0
        """LPs solved."""

    def start(self) -> None:
        """Bind the LP to the episode's joint and target; controls held for ``period`` env steps."""
        self.feedback = self.feedback_of(self.problem.episode(self.env), hold=self.period)

    def action(self) -> float | None:
        """The LP's first action from the env's state, or full force towards the target where it finds none."""
        state = self.env.unwrapped.state
        decision = self.feedback.decide(state)
        self.solves += decision.nit
        if decision.success:
            return float(decision.action)
        return math.copysign(1.0, self.feedback.target - float(state[0]))  # as the lp reference policy does
