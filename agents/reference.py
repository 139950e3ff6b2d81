"""The reference and baseline policies of every problem, by name, with stable-baselines3's ``predict``.

Each problem (:mod:`agents.problems`) offers its own; ``optimal`` is the optimum of every problem,
the other names are a problem's own (``lp`` and ``rigid`` for rest-to-rest, ``stiff`` and
``outward`` for the VSA). Reference policies are *privileged*: bound to an environment, they read
the episode the environment reports at every episode start (randomised episodes included) and
replay that episode's optimum open loop, at the environment's ``dt``. They read the episode's start
and clock from the environment, not from the ``state`` a caller passes: a plain
``action, _ = policy.predict(obs)`` loop gets the actions ``ejgym evaluate`` gets.

The baselines that are neither learned nor optimal live in :mod:`agents.policies`.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from agents.policies import BoundPolicy, OpenLoopPolicy
from agents.problems import PROBLEMS, Problem, policy_names, problem_of


class EpisodeOptimumPolicy(BoundPolicy):
    """Replay, open loop, a per-step action sequence computed for the episode the bound env is in.

    The sequence is computed when the env starts an episode (:class:`agents.policies.BoundPolicy`
    tells it from the env, whatever the caller passes as ``state``) and indexed by the env's own step
    count: the same actions in ``evaluate``'s loop and in a plain ``action, _ = policy.predict(obs)``
    loop. First asked mid-episode, it computes the sequence of the rest of the episode (from the
    current state over the time left, :meth:`agents.problems.Problem.episode`); a sequence that exists
    only from the episode's start refuses that.
    """

    def __init__(self, env: gym.Env, problem: Problem, actions: Callable[[gym.Env, Hashable], npt.ArrayLike]) -> None:
        """Bind to ``env`` (the very environment the policy will act in); ``actions(env, episode)`` gives the sequence."""
        super().__init__(env)
        self.problem = problem
        self.actions = actions
        self._open_loop: OpenLoopPolicy | None = None
        self._origin = 0
        """The env's step the sequence starts at (0 unless the policy was first asked mid-episode)."""

    def episode_actions(self) -> npt.NDArray[np.float64]:
        """The per-step actions of the episode the env is in, from its current step on."""
        episode = self.problem.episode(self.env)
        return np.asarray(self.actions(self.env, episode), dtype=np.float64).reshape(-1)

    def begin(self, step: int) -> None:
        """Compute the sequence of the episode the env is in (of the rest of it, from ``step`` on)."""
        self._open_loop = OpenLoopPolicy(np.clip(self.episode_actions(), -1.0, 1.0), after=0.0)
        self._origin = step

    def act(self, step: int) -> float:
        """The sequence's action at ``step`` (0 after its end)."""
        assert self._open_loop is not None
        index = step - self._origin
        return float(self._open_loop.actions[index]) if index < len(self._open_loop) else self._open_loop.after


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
