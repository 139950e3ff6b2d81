"""Score episodes against their own optimum: the yardsticks of :mod:`optimal`, cached.

Rest-to-rest: ``score = t_lp / t`` with ``t_lp = N* dt`` the discrete-time optimum of the very
environment (LP, :mod:`optimal.discrete`; 1.0 is the best any policy can do there), and
``score_continuous = t_f* / t`` with the certified continuous optimum of seed 000
(:mod:`optimal.rest_to_rest`; a goal box lets a policy beat it, so it can exceed 1). An episode that
never reaches the goal scores 0 on both. VSA: ``score = f(T) / max f(T)`` with ``f = |phi|``
(or ``|phi'|`` for the throwing task) and the optimum of the indirect method (:mod:`optimal.vsa`).

Each episode is scored against the optimum of its own target and parameters (randomised episodes
included), computed once per distinct episode and cached.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

import envs  # noqa: F401  (registers the ids)
from agents.rollout import EpisodeRecord
from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import RestToRestTask
from envs.vsa_task import VSATask


@dataclass(frozen=True)
class RestToRestReference:
    """The two yardsticks of one rest-to-rest episode."""

    lp_steps: int
    """:math:`N^*`, least env steps to the goal box."""
    lp_time: float
    """:math:`N^* dt` in s."""
    continuous_time: float
    """Certified :math:`t_f^*` of seed 000 in s (NaN if the solver could not certify)."""
    certified: bool
    """Whether the continuous optimum carries its certificate."""


def rest_to_rest_reference(task: RestToRestTask, target: float, joint: ViscoElasticJoint) -> RestToRestReference:
    """LP bound and continuous optimum for an episode of ``task`` with ``target`` and ``joint``."""
    # The goal box depends on the task's nominal scales and tolerance, the dynamics on the episode's joint.
    key = (task.joint, task.target, task.dt, task.max_steps, tuple(task.tolerance), float(target), joint)
    if key not in _REST_TO_REST_CACHE:
        _REST_TO_REST_CACHE[key] = _solve_rest_to_rest_reference(task, float(target), joint)
    return _REST_TO_REST_CACHE[key]


_REST_TO_REST_CACHE: dict[tuple[Any, ...], RestToRestReference] = {}
_VSA_CACHE: dict[tuple[Any, ...], Any] = {}


def _solve_rest_to_rest_reference(task: RestToRestTask, target: float, joint: ViscoElasticJoint) -> RestToRestReference:
    from optimal.discrete import solve_discrete_rest_to_rest
    from optimal.rest_to_rest import solve_rest_to_rest

    # The bound may lie beyond the env's time limit (then no policy arrives and every score is 0,
    # but the bound is still reported): search up to 20 rigid-body times too.
    horizon = max(task.max_steps, math.ceil(20.0 * joint.rigid_body_time(target) / task.dt))
    discrete = solve_discrete_rest_to_rest(task, target=target, joint=joint, max_steps=horizon)
    if not discrete.success:
        raise RuntimeError(f"no discrete-time optimum for this episode: {discrete.message}")
    continuous = solve_rest_to_rest(joint, target)
    return RestToRestReference(
        lp_steps=discrete.steps,
        lp_time=discrete.final_time,
        continuous_time=continuous.final_time if continuous.certified else float("nan"),
        certified=bool(continuous.certified),
    )


def vsa_reference(task: VSATask) -> Any:
    """The optimum of the VSA task (a :class:`optimal.vsa.PumpingSolution`)."""
    key = (task.joint, task.final_time, tuple(task.initial_state), task.objective)
    if key not in _VSA_CACHE:
        _VSA_CACHE[key] = _solve_vsa_reference(task)
    return _VSA_CACHE[key]


def _solve_vsa_reference(task: VSATask) -> Any:
    from optimal.vsa import PumpingProblem, solve_indirect

    problem = PumpingProblem(task.joint, task.final_time, tuple(task.initial_state), task.objective)
    solution = solve_indirect(problem)
    if not solution.success:
        raise RuntimeError(f"no optimum for this VSA task: {solution.message}")
    return solution


def score_rest_to_rest(task: RestToRestTask, record: EpisodeRecord) -> dict[str, Any]:
    """``score``, ``score_continuous`` and the references of one episode."""
    joint = ViscoElasticJoint(**(record.parameters or {}))
    reference = rest_to_rest_reference(task, float(record.target), joint)
    return {
        "score": reference.lp_time / record.time if record.success else 0.0,
        "score_continuous": reference.continuous_time / record.time if record.success else 0.0,
        "lp_time": reference.lp_time,
        "lp_steps": reference.lp_steps,
        "continuous_time": reference.continuous_time,
    }


def score_vsa(task: VSATask, record: EpisodeRecord) -> dict[str, Any]:
    """``score`` and the optimum of one episode."""
    optimum = vsa_reference(task)
    achieved = abs(record.deflection) if task.objective == "deflection" else abs(record.link_velocity)
    return {
        "score": achieved / optimum.objective_value,
        "optimum": optimum.objective_value,
        "achieved": achieved,
        "optimal_potential_energy_soft": optimum.potential_energy_soft,
        "optimal_potential_energy_stiff": optimum.potential_energy_stiff,
    }


def make_scorer(env_id: str, env_kwargs: dict[str, Any]) -> Callable[[list[EpisodeRecord]], list[dict[str, Any]]]:
    """A function scoring the episode records of ``gym.make(env_id, **env_kwargs)``."""
    env = gym.make(env_id, **env_kwargs)
    task = env.unwrapped.task
    env.close()
    if isinstance(task, RestToRestTask):
        return lambda records: [score_rest_to_rest(task, record) for record in records]
    if isinstance(task, VSATask):
        return lambda records: [score_vsa(task, record) for record in records]
    raise ValueError(f"{env_id} is not an elastic-joint-gym environment")
