"""The reference and baseline policies of every problem, by name, with stable-baselines3's ``predict``.

Each problem (:mod:`agents.problems`) offers its own; ``optimal`` is the optimum of every problem,
the other names are each problem's own (its package under :mod:`agents.problems`). Reference
policies are *privileged*: bound to an environment, they read the episode the environment reports
at every episode start (randomised episodes included) and play that episode's optimum. They read the episode's start
and clock from the environment, not from the ``state`` a caller passes: a plain
``action, _ = policy.predict(obs)`` loop gets the actions ``ejgym evaluate`` gets.

The building blocks of every problem's policies (open-loop sequences, policies bound to an env,
the replay of an episode's optimum: :class:`EpisodeOptimumPolicy`) live in :mod:`agents.policies`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from agents.policies import EpisodeOptimumPolicy
from agents.problems import PROBLEMS, policy_names, problem_of

__all__ = ["EpisodeOptimumPolicy", "all_policy_names", "make_policy", "policy_help"]


def all_policy_names() -> tuple[str, ...]:
    """Every policy name of every registered problem (``optimal`` first)."""
    return tuple(policy_names())


def policy_help() -> dict[str, str]:
    """One line per policy name: which problems offer it and what it is."""
    lines = {}
    for name, owners in policy_names().items():
        helps = {PROBLEMS[owner].policies[name].help for owner in owners}
        where = "every problem" if len(owners) == len(PROBLEMS) else ", ".join(owners)
        lines[name] = f"{where}: {' / '.join(sorted(helps))}"
    return lines


def make_policy(name: str, env: gym.Env) -> Any:
    """Policy ``name`` of the problem of ``env`` (``optimal`` works on every problem's env)."""
    problem = problem_of(env)
    if name not in problem.policies:
        owners = policy_names().get(name)
        elsewhere = f"; {name!r} belongs to {', '.join(PROBLEMS[o].title for o in owners)}" if owners else ""
        raise ValueError(
            f"policy {name!r} is not defined for the {problem.title} problem of this env; "
            f"its policies: {', '.join(problem.policies)}{elsewhere}"
        )
    return problem.policies[name].make(env)
