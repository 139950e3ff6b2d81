"""The VSA problems' reference and baseline policies, bound to the env they act in.

``optimal`` (the optimum of seed 001's indirect method: open loop, or re-solved at every decision in a
disturbed env), ``open-loop``, and the ``stiff`` and ``outward`` baselines. Energy pumping and throwing
share them (each problem passes itself).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agents.policies import BoundPolicy, EpisodeOptimumPolicy, FeedbackPolicy, constant_policy
from agents.problems.energy_pumping.episode import PumpingEpisode
from optimal.vsa.feedback import FeedbackPolicy as OptimalFeedback


def open_loop(env: gym.Env, problem: Any) -> Any:
    """The optimum of the episode's start (or of the rest of it) played open loop in ``env``."""

    def actions(_: gym.Env, episode: PumpingEpisode) -> np.ndarray:
        return problem.optimum(episode).env_actions(episode.dt, episode.steps).reshape(-1).astype(np.float64)

    return EpisodeOptimumPolicy(env, problem, actions)


class VSAFeedbackPolicy(BoundPolicy):
    r"""The optimum of seed 001 re-solved from the measured :math:`(\phi, \dot\phi, t)` at every decision.

    Privileged: it reads the env's state, time and episode (joint, horizon, objective) as the env reports
    them; each decision is one solve of the indirect method over the time left
    (:class:`optimal.vsa.feedback.FeedbackPolicy`). Without disturbances it plays the open-loop optimum; after
    one it follows the optimum from the disturbed state. Its cost per decision is kept in ``decision_seconds``.
    The episode and its clock are the env's (:class:`agents.policies.BoundPolicy`), not the caller's ``state``.
    """

    def __init__(self, env: gym.Env, problem: Any) -> None:
        """Bind to ``env``."""
        super().__init__(env)
        self.problem = problem
        self._feedback: Any = None
        self._origin, self._dt = 0, 0.0
        self.decision_seconds: list[float] = []

    def begin(self, step: int) -> None:
        """A feedback for the episode the env is in (for the rest of it, from ``step`` on)."""
        episode = self.problem.episode(self.env)
        self._feedback = OptimalFeedback(episode.joint, episode.final_time, episode.objective)
        self._origin, self._dt = step, episode.dt

    def act(self, step: int) -> float:
        """The action of the optimum from the env's current state over the time left."""
        action = self._feedback(self.env.unwrapped.state, (step - self._origin) * self._dt, self._dt)
        self.decision_seconds = self._feedback.decision_seconds
        return float(np.asarray(action).reshape(-1)[0])


def stiff(env: gym.Env) -> Any:
    """The ``stiff`` baseline: never switch, ``u = +1``."""
    return constant_policy(1.0, int(env.observation_space.shape[0]))  # 3, or more with a family's parameters


def outward(env: gym.Env) -> Any:
    """The ``outward`` baseline: stiff while the deflection grows, soft while it shrinks."""
    return stiff_when_moving_outward_policy(int(env.observation_space.shape[0]))


def stiff_when_moving_outward_policy(observation_size: int = 3) -> FeedbackPolicy:
    r"""A naive VSA rule: stiff (``u = +1``) while :math:`|\phi|` grows, soft while it shrinks.

    The observation of ``VSAEnergyPumping-v0`` starts with :math:`\phi` and :math:`\dot\phi`
    (normalised, same signs); :math:`d|\phi|/dt = \operatorname{sign}(\phi)\dot\phi`, so the rule is
    ``u = +1`` where :math:`\phi\dot\phi \ge 0` (including the start at :math:`\phi = 0`), else ``-1``.
    ``observation_size``: 3, or more where a randomised family observes its episode's parameters after them.
    """
    return FeedbackPolicy(
        lambda obs: np.where(obs[:, 0] * obs[:, 1] >= 0.0, 1.0, -1.0), observation_size, name="stiff when moving outward"
    )
