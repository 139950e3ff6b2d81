"""The rest-to-rest problem's reference and baseline policies, bound to the env they act in.

``optimal`` (the certified continuous optimum, open loop), ``lp`` (the exact discrete-time optimum
re-solved from the measured state at every decision), ``lp-open-loop`` and the ``rigid`` bang-bang
baseline; :func:`episode_feedback` is the LP feedback that ``lp``, the guided expert and
``ejgym diagnose rest-to-rest`` share.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np

from agents.policies import BoundPolicy, EpisodeOptimumPolicy, OpenLoopPolicy, per_step_mean
from agents.problems.rest_to_rest.episode import RestToRestEpisode
from envs.models.visco_elastic import ViscoElasticJoint
from optimal.rest_to_rest import RestToRestFeedback, RestToRestProblem


def open_loop(env: gym.Env, problem: Any, actions_of: Callable[[Any, gym.Env, RestToRestEpisode], np.ndarray]) -> Any:
    """``actions_of(problem, env, episode)`` replayed open loop in ``env`` (:class:`agents.policies.EpisodeOptimumPolicy`)."""
    return EpisodeOptimumPolicy(env, problem, partial(actions_of, problem))


def _from_the_start(policy: str, episode: RestToRestEpisode) -> None:
    """Refuse an episode taken mid-way for a sequence that exists only from the episode's start, at rest."""
    if episode.elapsed_steps:
        raise ValueError(
            f"the {policy!r} policy plays a sequence from the episode's start at rest, but it was first asked at step "
            f"{episode.elapsed_steps} (t = {episode.elapsed_steps * episode.task.dt:g} s) of an episode it did not see "
            "begin; ask it from the reset on (or use 'lp' or 'lp-open-loop', which start from any state)"
        )


def continuous_actions(problem: Any, env: gym.Env, episode: RestToRestEpisode) -> np.ndarray:
    """The certified continuous optimum's mean over each step, from the episode's start at rest (at any position)."""
    _from_the_start("optimal", episode)
    optimum = problem.optimum(episode)
    if not optimum.certified:
        reason = "it starts neither at rest nor undeformed" if optimum.continuous is None else optimum.continuous.message
        raise RuntimeError(f"no certified optimum for this episode: {reason}")
    return optimum.continuous.env_actions(episode.task.dt).reshape(-1).astype(np.float64)


class LPFeedbackPolicy(BoundPolicy):
    r"""The exact discrete-time optimum of the env as a feedback: :math:`N^*(x)` re-solved at every decision.

    Privileged, like every reference policy: it reads the measured decoupled state of the env it is
    bound to (not the observation) and the episode's joint and target as the env reports them, and
    plays the first action of an optimal sequence from there (:class:`optimal.rest_to_rest.feedback.
    RestToRestFeedback`, warm-started from its previous decision). On an undisturbed episode it
    arrives in exactly :math:`N^*` steps, as the open-loop LP sequence does; after a disturbance it
    re-plans from where the joint is. Where the goal box cannot be reached within the search
    horizon it pushes towards the target at full force. The episode is the env's
    (:class:`agents.policies.BoundPolicy`), not the caller's ``state``.
    """

    def __init__(self, env: gym.Env, problem: Any) -> None:
        """Bind to ``env``, whose episodes ``problem`` reads."""
        super().__init__(env)
        self.problem = problem
        self._feedback: Any = None
        self.decisions: list[Any] = []
        """The decisions of the current episode (:class:`FeedbackDecision`, with their cost)."""

    def begin(self, step: int) -> None:
        """The LP feedback of the episode the env is in."""
        self._feedback = episode_feedback(self.problem.episode(self.env))
        self.decisions = []

    def act(self, step: int) -> float:
        """The optimal action from the env's current state."""
        state = self.env.unwrapped.state
        decision = self._feedback.decide(state)
        self.decisions.append(decision)
        return float(decision.action) if decision.success else math.copysign(1.0, self._feedback.target - state[0])


def episode_feedback(episode: RestToRestEpisode, hold: int = 1) -> Any:
    """The LP feedback of one episode (its joint, target and goal box), searching :func:`search_horizon` steps.

    ``hold``: env steps each decision's action is held for. The ``lp`` reference policy, the guided
    expert and ``ejgym diagnose rest-to-rest`` all use it.
    """
    problem = RestToRestProblem(episode.joint, episode.target, episode.task.discretisation(episode.target))
    return RestToRestFeedback(problem, max_steps=search_horizon(episode), hold=hold)


def search_horizon(episode: RestToRestEpisode) -> int:
    """How far the LP searches: the env's time limit, or 20 rigid-body times if longer (the bound may lie past it)."""
    task = episode.task
    return max(task.max_steps, math.ceil(20.0 * episode.joint.rigid_body_time(episode.target) / task.dt))


def lp_actions(problem: Any, env: gym.Env, episode: RestToRestEpisode) -> np.ndarray:
    """The LP's optimal sequence from the episode's start (or from where it was taken)."""
    return np.asarray(problem.optimum(episode).lp_controls, dtype=np.float64)


def rigid_actions(problem: Any, env: gym.Env, episode: RestToRestEpisode) -> np.ndarray:
    """The rigid-body baseline's per-step actions for the episode's joint and distance to go.

    From a start at rest and undeformed at :math:`r_0` (a preset's drawn start) the distance is
    :math:`r_f - r_0`, as for the optimum; a start that is not at rest has no rigid-body plan.
    """
    _from_the_start("rigid", episode)
    r0, *rest = episode.initial_state
    if any(rest):
        raise ValueError(
            f"the 'rigid' baseline plans a motion from rest, but the episode starts at (r - r_f, phi, r', phi') = "
            f"{(r0 - episode.target, *rest)}; use 'lp' or 'lp-open-loop', which start from any state"
        )
    return rigid_body_policy(episode.joint, episode.target - r0, episode.task.dt).actions


def rigid_body_policy(joint: ViscoElasticJoint, target: float, dt: float) -> OpenLoopPolicy:
    r"""The rigid-body time-optimal bang-bang, blind to the spring: one switch at :math:`t_r/2`.

    :math:`t_r = 2\sqrt{M|r_f|/u_{max}}` (Sect. III of seed 000); full force towards the target,
    then full force back, then zero force. Executed at the env's ``dt`` with the per-step mean of
    the bang-bang. A baseline for scale: it leaves the joint oscillating unless the motion matches
    its natural period.
    """
    final_time = joint.rigid_body_time(target)
    sign = 1.0 if target > 0 else -1.0
    return OpenLoopPolicy(per_step_mean([final_time / 2.0], [sign, -sign], final_time, dt), after=0.0, observation_size=None)
