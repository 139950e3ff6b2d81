"""The registry of problems: the generic layers iterate over it and look environments up in it.

A problem is a package under ``agents/problems/`` (its :class:`Problem`, episode, policies, expert,
errata: everything it means to the agents layer) whose instance is registered here, by
:func:`register_problem` (below, for this project's own; a test or a plug-in calls it the same way).
Its environments are registered with Gymnasium and meet the env contract
(:mod:`envs.contract`); its report part is a section in ``experiments/sections/``, its
hyperparameter blocks are in ``agents/hyperparams/``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from agents.problems import energy_pumping, rest_to_rest, throwing
from agents.problems.base import Outcome, PolicySpec, Problem
from agents.problems.records import EpisodeRecord

__all__ = [
    "PROBLEMS",
    "EpisodeRecord",
    "Outcome",
    "PolicySpec",
    "Problem",
    "policy_names",
    "problem",
    "problem_of",
    "problem_of_id",
    "register_problem",
    "unregister_problem",
]

PROBLEMS: dict[str, Problem] = {}
"""Every registered problem by name, in the order of the benchmark and the report."""


def register_problem(instance: Problem) -> Problem:
    """Add a problem to the registry (its name must be new)."""
    if instance.name in PROBLEMS and PROBLEMS[instance.name] is not instance:
        raise ValueError(f"a problem named {instance.name!r} is already registered")
    PROBLEMS[instance.name] = instance
    return instance


def unregister_problem(name: str) -> None:
    """Remove a problem from the registry (a test's own problem, once the test is done)."""
    PROBLEMS.pop(name, None)


for _problem in (rest_to_rest.PROBLEM, energy_pumping.PROBLEM, throwing.PROBLEM):
    register_problem(_problem)


def problem(name: str) -> Problem:
    """The problem called ``name``."""
    if name not in PROBLEMS:
        raise ValueError(f"problem must be one of {', '.join(PROBLEMS)}, got {name!r}")
    return PROBLEMS[name]


def problem_of(env: gym.Env) -> Problem:
    """The problem whose environment ``env`` is (wrapped or not)."""
    for candidate in PROBLEMS.values():
        if candidate.handles(env):
            return candidate
    spec = getattr(env, "spec", None)
    raise ValueError(f"not an environment of any registered problem: {spec.id if spec else type(env.unwrapped).__name__}")


def problem_of_id(env_id: str, env_kwargs: dict[str, Any] | None = None) -> Problem:
    """The problem of ``gym.make(env_id, **env_kwargs)`` (builds the env once to ask it)."""
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        return problem_of(env)
    finally:
        env.close()


def policy_names() -> dict[str, list[str]]:
    """Every policy name with the problems that offer it (``'optimal'``: all of them)."""
    names: dict[str, list[str]] = {}
    for candidate in PROBLEMS.values():
        for name in candidate.policies:
            names.setdefault(name, []).append(candidate.name)
    return names
