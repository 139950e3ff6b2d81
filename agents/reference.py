"""The reference and baseline policies of every problem, by name, with stable-baselines3's ``predict``.

Each problem (:mod:`agents.problems`) offers its own; ``optimal`` is the optimum of every problem,
the other names are a problem's own (``lp`` and ``rigid`` for rest-to-rest, ``stiff`` and
``outward`` for the VSA). Reference policies are *privileged*: bound to an environment, they read
the episode the environment reports at every episode start (randomised episodes included) and
replay that episode's optimum open loop, at the environment's ``dt``.

The baselines that are neither learned nor optimal live in :mod:`agents.policies`.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from agents.policies import OpenLoopPolicy
from agents.problems import PROBLEMS, Problem, policy_names, problem_of


class EpisodeOptimumPolicy:
    """Replay, open loop, a per-step action sequence computed for the episode the bound env is in."""

    def __init__(self, env: gym.Env, problem: Problem, actions: Callable[[gym.Env, Hashable], npt.ArrayLike]) -> None:
        """Bind to ``env`` (the very environment the policy will act in); ``actions(env, episode)`` gives the sequence."""
        self.env = env
        self.problem = problem
        self.actions = actions
        self._open_loop: OpenLoopPolicy | None = None

    def episode_actions(self) -> npt.NDArray[np.float64]:
        """The per-step actions of the current episode."""
        episode = self.problem.episode(self.env)
        return np.asarray(self.actions(self.env, episode), dtype=np.float64).reshape(-1)

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """The sequence's action for the current step (``state`` counts the steps, as in OpenLoopPolicy)."""
        obs = np.asarray(observation)
        if obs.ndim == 2 and obs.shape[0] != 1:
            raise ValueError("a reference policy is bound to one environment; give it one observation at a time")
        if episode_start is None:
            starting = state is None  # a hand-written loop that passes no state starts each call anew
        else:
            starting = bool(np.any(episode_start))
        if starting or self._open_loop is None:
            self._open_loop = OpenLoopPolicy(np.clip(self.episode_actions(), -1.0, 1.0), after=0.0)
            state = None
        return self._open_loop.predict(observation, state=state, episode_start=episode_start, deterministic=deterministic)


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
