"""The registry of problems: the generic layers iterate over it and look environments up in it.

A new problem is a module under ``agents/problems/`` defining a :class:`Problem` instance
``PROBLEM``, plus its name in :data:`PROBLEM_MODULES` (and its env ids in ``envs/__init__.py``,
its report part in ``experiments/sections/``, its hyperparameter blocks in ``agents/hyperparams/``).
"""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym

from agents.problems.base import Outcome, PolicySpec, Problem

__all__ = ["PROBLEMS", "Outcome", "PolicySpec", "Problem", "policy_names", "problem", "problem_of", "problem_of_id"]

PROBLEM_MODULES = ("rest_to_rest", "energy_pumping", "throwing")
"""The problem modules, in the order of the benchmark and the report."""

PROBLEMS: dict[str, Problem] = {}
"""Every registered problem by name."""


def register_problem(instance: Problem) -> Problem:
    """Add a problem to the registry (its name must be new)."""
    if instance.name in PROBLEMS and PROBLEMS[instance.name] is not instance:
        raise ValueError(f"a problem named {instance.name!r} is already registered")
    PROBLEMS[instance.name] = instance
    return instance


for _module in PROBLEM_MODULES:
    register_problem(importlib.import_module(f"agents.problems.{_module}").PROBLEM)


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
