"""The optimal solutions as policies with stable-baselines3's ``predict`` interface.

They are *privileged*: bound to an environment, they read the episode's own target and parameters
from it at every episode start (randomised episodes included) and replay that episode's optimum
open loop, at the environment's ``dt``:

- ``optimal``: the certified continuous optimum of seed 000, the mean of ``u*(t)`` over each step;
- ``lp``: the discrete-time LP optimum, the exact lower bound of the environment;
- ``vsa-optimal``: the optimum of seed 001's indirect method, the mean of ``u*(t)`` over each step.

The baselines that are neither learned nor optimal live in :mod:`agents.policies`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from agents.policies import OpenLoopPolicy, constant_policy, rigid_body_policy, stiff_when_moving_outward_policy
from agents.rollout import task_kind

REFERENCE_POLICIES = ("optimal", "lp", "vsa-optimal")
BASELINE_POLICIES = ("rigid", "stiff", "outward")
_EPISODE_POLICIES = (*REFERENCE_POLICIES, "rigid")
POLICY_HELP = {
    "optimal": "rest-to-rest: the certified continuous optimum of seed 000 (mean of u* over each step)",
    "lp": "rest-to-rest: the discrete-time LP optimum, the exact best in the env",
    "rigid": "rest-to-rest baseline: rigid-body bang-bang, one switch at half time, blind to the spring",
    "vsa-optimal": "VSA: the optimum of seed 001's indirect method (mean of u* over each step)",
    "stiff": "VSA baseline: never switch, u = +1",
    "outward": "VSA baseline: stiff while |phi| grows, soft while it shrinks",
}


class EpisodeOptimumPolicy:
    """Replay, open loop, the optimum (or the rigid-body baseline) of the episode the bound env is in."""

    def __init__(self, env: gym.Env, kind: str) -> None:
        """Bind to ``env`` (the very environment the policy will act in)."""
        expected = "vsa" if kind == "vsa-optimal" else "rest-to-rest"
        if kind not in _EPISODE_POLICIES:
            raise ValueError(f"kind must be one of {_EPISODE_POLICIES}, got {kind!r}")
        if task_kind(env) != expected:
            raise ValueError(f"policy {kind!r} is for the {expected} task, not for {env.spec.id if env.spec else env}")
        self.env = env
        self.kind = kind
        self._open_loop: OpenLoopPolicy | None = None

    def episode_actions(self) -> npt.NDArray[np.float64]:
        """The per-step actions of the current episode's optimum."""
        base = self.env.unwrapped
        task = base.task
        if self.kind == "vsa-optimal":
            from agents.scoring import vsa_reference

            return vsa_reference(task).env_actions(task.dt, task.steps).reshape(-1).astype(np.float64)
        if self.kind == "lp":
            from optimal.discrete import solve_discrete_rest_to_rest

            solution = solve_discrete_rest_to_rest(task, target=base.episode_target, joint=base.episode_joint)
            if not solution.success:
                raise RuntimeError(f"no LP optimum for this episode: {solution.message}")
            return solution.controls
        if self.kind == "rigid":
            return rigid_body_policy(base.episode_joint, base.episode_target, task.dt).actions
        from optimal.rest_to_rest import solve_rest_to_rest

        solution = solve_rest_to_rest(base.episode_joint, base.episode_target)
        if not solution.success:
            raise RuntimeError(f"no certified optimum for this episode: {solution.message}")
        return solution.env_actions(task.dt).reshape(-1).astype(np.float64)

    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: npt.ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """The optimum's action for the current step (``state`` counts the steps, as in OpenLoopPolicy)."""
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


def make_policy(name: str, env: gym.Env) -> Any:
    """A reference (``optimal``, ``lp``, ``vsa-optimal``) or baseline (``rigid``, ``stiff``, ``outward``) policy."""
    kind = task_kind(env)
    if name in _EPISODE_POLICIES:
        return EpisodeOptimumPolicy(env, name)
    if name in ("stiff", "outward"):
        if kind != "vsa":
            raise ValueError(f"policy {name!r} is for the VSA task")
        return constant_policy(1.0, 3) if name == "stiff" else stiff_when_moving_outward_policy()
    raise ValueError(f"policy must be one of {REFERENCE_POLICIES + BASELINE_POLICIES}, got {name!r}")
