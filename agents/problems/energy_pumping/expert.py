r"""The VSA problems' expert for behaviour cloning and DAgger (:mod:`agents.guided.experts`).

Eq. (31) of seed 001 on the extremal through the measured :math:`(\phi, \dot\phi, t)`: one solve of
the indirect method over the time left (:class:`optimal.vsa.feedback.FeedbackPolicy`), its action
taken for a step of ``period * dt`` (the sign that holds for most of it). While the state stays on
the last re-solved optimum the feedback reads that optimum's tail instead of solving again (Bellman:
the same action). Energy pumping and throwing share it: the episode says the objective.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from optimal.vsa.feedback import FeedbackPolicy


class VSAExpert:
    """Eq. (31) of seed 001 with the optimum re-solved from the measured state (:mod:`optimal.vsa.feedback`)."""

    def __init__(self, env: gym.Env, problem: Any, period: int) -> None:
        """Bind to ``env``, an env of ``problem``, deciding every ``period`` env steps."""
        self.env, self.problem, self.period = env, problem, period
        self.solves = 0
        """Indirect solves."""

    def start(self) -> None:
        """Bind the feedback to the episode's joint, horizon and objective."""
        episode = self.problem.episode(self.env)
        self.feedback = FeedbackPolicy(episode.joint, episode.final_time, episode.objective)
        self.dt = episode.dt * self.period

    def action(self) -> float | None:
        """The optimum's action for the decision from the env's state and clock (``None``: the solve failed)."""
        base = self.env.unwrapped
        solves = self.feedback.solves
        try:
            # on the last re-solved optimum the feedback reads its tail (Bellman) instead of solving again
            return float(self.feedback(base.state, base.elapsed_time, self.dt)[0])
        except RuntimeError:  # the indirect method failed from this state
            return None
        finally:
            self.solves += self.feedback.solves - solves
