r"""A start-state curriculum along the optimal trajectory (issue 13, item 3a): a guided method.

The optimum of the training env's episode is played once, in the env itself, and its states
:math:`x_0, x_1, \dots, x_N` at the env's ``dt`` are kept (:func:`optimal_trajectory`; ``N`` is the
step at which the optimal episode ends: its arrival, or its final time over ``dt``). During the first ``fraction`` of the
training budget, a training episode starts with probability ``1 - mix`` on that trajectory, at the
state :math:`x_{N-s}` ``s`` steps before its end, and otherwise at the true start. ``s`` grows
linearly with the training progress :math:`p` (the share of the step budget spent, or of the
wall-clock budget when the run has one, whichever is further):

.. math::

    s(p) = \max\bigl(1, \operatorname{round}(N\,[\mathrm{start} + (1 - \mathrm{start})\min(1, p/\mathrm{fraction})])\bigr),

from about ``start * N`` steps before the goal to the whole trajectory (``s = N``: the true start).
From ``p = fraction`` on, every episode starts at the true start. The episodes start part-way
through ``reset(options=...)`` (:meth:`agents.problems.Problem.start_options`: the state, and for
an env with a clock the step to start at, so that its time-remaining observation and final time are
those of the whole episode), so the
observation, the rewards and their potential-based shaping are those the agent sees at that state
of a whole episode (the shaping's potential is a function of the state alone; the action repeat of
the training wrappers holds above this wrapper, whatever step an episode starts at).

The trajectory is that of the episode the env resets to, so the curriculum needs one episode: a
randomised family (an env that draws a new episode at each reset) is refused with a
``ValueError``. The validation evaluations of the run are the task's own episodes (the trainer's
evaluation env is not wrapped), so the learning curve is that of true starts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from stable_baselines3.common.callbacks import BaseCallback

from agents.guided.method import GuidedContext, GuidedMethod
from agents.problems import problem_of, problem_of_id
from agents.rollout import run_episodes

EPISODE_CHECKS = 3
"""Resets with different seeds whose episodes must agree for the env to count as having one episode."""

PROGRESS_UPDATE_EVERY = 64
"""Callback calls (vectorised steps) between two updates of the training envs' progress."""


@dataclass(frozen=True)
class OptimalTrajectory:
    """The states of the optimum along one episode of the training env, at its ``dt``."""

    policy: str
    """The reference policy that was played (:attr:`agents.problems.Problem.policies`)."""
    states: npt.NDArray[np.float64] = field(repr=False)
    """``(N + 1, n)``: ``info["state"]`` at the reset and after each step, to the episode's end."""
    actions: npt.NDArray[np.float64] = field(repr=False)
    """``(N,)``: the actions played."""
    score: float
    """Its score against the episode's optimum (1.0 = optimal; a discretised optimum may score a little below)."""
    scores: dict[str, float]
    """The score of every reference policy that was tried, by name."""

    @property
    def steps(self) -> int:
        """``N``, the trajectory's number of steps (to arrival, or to the final time)."""
        return len(self.actions)


def optimal_trajectory(env_id: str, env_kwargs: Mapping[str, Any], seed: int, policy: str = "best") -> OptimalTrajectory:
    """Play the optimum of ``gym.make(env_id, **env_kwargs)``'s episode and keep its states.

    ``policy`` is a reference policy of the env's problem, or ``"best"``: each of them is played and
    the best-scoring is kept (the first on a tie), e.g. an env's exact discrete-time optimum (score 1)
    rather than the continuous one sampled at ``dt``. The episode
    is the one ``reset(seed=seed)`` gives; an env whose episodes differ from reset to reset is refused.
    """
    env = gym.make(env_id, **dict(env_kwargs))
    try:
        problem = problem_of(env)
        episodes = set()
        for offset in range(EPISODE_CHECKS):
            env.reset(seed=seed + offset)
            episodes.add(problem.episode(env))
        if len(episodes) > 1:
            raise ValueError(
                f"the curriculum guided method needs an env with one episode, but {env_id} draws a new episode at each "
                "reset (a randomised family, or a preset's start region); use it on an env with one start: its "
                "problem's generic id at the paper's start, or a preset with its start region set to None "
                "(docs/environments.md, 'Seeded starts of the fixed presets')"
            )
        references = [name for name, spec in problem.policies.items() if spec.kind == "reference"]
        names = references if policy == "best" else [policy]
        best: tuple[float, str, Any] | None = None
        scores: dict[str, float] = {}
        for name in names:
            record = run_episodes(problem.policy(name, env), env, 1, seed=seed, record_actions=True, record_states=True)[0]
            scores[name] = float(problem.score(record)["score"]) if record.success else 0.0
            if record.success and (best is None or scores[name] > best[0]):
                best = (scores[name], name, record)
        if best is None:
            raise RuntimeError(
                f"no reference policy of the {problem.title} problem completed the episode of {env_id} ({', '.join(names)}): "
                "no optimal trajectory to start from"
            )
        score, name, record = best
        return OptimalTrajectory(
            policy=name,
            states=np.array(record.states, dtype=np.float64),
            actions=np.array(record.actions, dtype=np.float64),
            score=score,
            scores=scores,
        )
    finally:
        env.close()


def steps_left(progress: float, steps: int, start: float, fraction: float) -> int:
    """``s(p)``: how many steps before the trajectory's end an episode starts at training progress ``progress``."""
    share = start + (1.0 - start) * min(1.0, max(0.0, progress) / fraction)
    return min(steps, max(1, round(share * steps)))


class StartOnTrajectory(gym.Wrapper):
    """Start the episodes of ``env`` on an optimal trajectory, as the curriculum's progress says.

    ``set_curriculum_progress(p)`` (called by the curriculum's callback through ``env_method``) sets the
    training progress. A ``reset`` with the caller's own ``options`` is passed through unchanged. The
    wrapper's own random generator decides between a true start and a start on the trajectory
    (seeded from the reset's seed, so the env's own draws are untouched).
    """

    def __init__(
        self,
        env: gym.Env,
        trajectory: OptimalTrajectory,
        settings: Mapping[str, Any],
        seed: int,
        index: int,
    ) -> None:
        """Wrap ``env``; ``seed`` and ``index`` (the wrapper's number) seed its generator until a reset gives a seed."""
        super().__init__(env)
        self.trajectory = trajectory
        self.problem = problem_of(env)
        self.start = float(settings["start"])
        self.fraction = float(settings["fraction"])
        self.mix = float(settings["mix"])
        self.progress = 0.0
        self.index = index
        self._rng = np.random.default_rng([seed, index, _STREAM])
        self.start_step = 0
        """The trajectory step the last episode started at (0: the true start)."""

    def set_curriculum_progress(self, progress: float) -> None:
        """The training progress ``p`` in [0, 1] (the share of the budget spent)."""
        self.progress = float(progress)

    def next_start_step(self) -> int:
        """The trajectory step the next episode starts at (0: the true start), drawn with the wrapper's generator."""
        if self.progress >= self.fraction:
            return 0
        true_start = self._rng.random() < self.mix
        steps = self.trajectory.steps
        return 0 if true_start else steps - steps_left(self.progress, steps, self.start, self.fraction)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """A true start or a start on the trajectory (see the class docstring)."""
        if seed is not None:
            self._rng = np.random.default_rng([seed, _STREAM])
        if options is not None:
            self.start_step = 0
            return self.env.reset(seed=seed, options=options)
        self.start_step = self.next_start_step()
        if self.start_step == 0:
            return self.env.reset(seed=seed)
        state = self.trajectory.states[self.start_step]
        return self.env.reset(seed=seed, options=self.problem.start_options(state, self.start_step))


_STREAM = 0xC0FFEE
"""Mixed into the wrapper's seeds so that its draws never repeat the env's own stream of the same seed."""


class StartCurriculum(GuidedMethod):
    """Episodes start at states of the optimal trajectory near the goal, and move back to the true start.

    Settings (``TrainConfig.guided = {"method": "curriculum", ...}``, ``--guided-set KEY=VALUE``):

    ``fraction`` (default 0.5, in (0, 1]): the share of the budget over which the start moves back;
    ``start`` (default 0.1, in (0, 1]): the share of the trajectory left at the first episodes
    (1: every episode at the true start); ``mix`` (default 0.1, in [0, 1]): the probability of a
    true-start episode while the schedule runs; ``policy`` (default ``"best"``): the reference
    policy whose trajectory is followed (``"best"``: the best-scoring of the problem's references).
    See :mod:`agents.guided.curriculum` for the schedule.
    """

    settings_defaults: ClassVar[dict[str, Any]] = {"fraction": 0.5, "start": 0.1, "mix": 0.1, "policy": "best"}
    wraps_env = True

    def __init__(self, context: GuidedContext, settings: Mapping[str, Any]) -> None:
        """Check the settings (the trajectory is computed when the first env is wrapped, on the run's clock)."""
        super().__init__(context, settings)
        self.settings["fraction"] = _share("fraction", self.settings["fraction"], "(0, 1]", lambda x: 0.0 < x <= 1.0)
        self.settings["start"] = _share("start", self.settings["start"], "(0, 1]", lambda x: 0.0 < x <= 1.0)
        self.settings["mix"] = _share("mix", self.settings["mix"], "[0, 1]", lambda x: 0.0 <= x <= 1.0)
        policy = self.settings["policy"]
        problem = problem_of_id(context.env_id, context.env_kwargs)
        references = [name for name, spec in problem.policies.items() if spec.kind == "reference"]
        if policy != "best" and policy not in references:
            raise ValueError(
                f"guided setting 'policy' of the curriculum must be 'best' or a reference policy of the {problem.title} "
                f"problem ({', '.join(references)}), got {policy!r}"
            )
        self._trajectory: OptimalTrajectory | None = None
        self._trajectory_seconds = 0.0
        self._wrapped = 0

    @property
    def trajectory(self) -> OptimalTrajectory:
        """The optimal trajectory of the training env's episode (computed once)."""
        if self._trajectory is None:
            started = time.perf_counter()
            context = self.context
            self._trajectory = optimal_trajectory(context.env_id, context.env_kwargs, context.seed, self.settings["policy"])
            self._trajectory_seconds = time.perf_counter() - started
        return self._trajectory

    def wrap_env(self, env: gym.Env) -> gym.Env:
        """``env`` in a :class:`StartOnTrajectory` on the optimal trajectory."""
        wrapped = StartOnTrajectory(env, self.trajectory, self.settings, self.context.seed, self._wrapped)
        self._wrapped += 1
        return wrapped

    def progress(self, num_timesteps: int) -> float:
        """The training progress: the share of the step budget spent, or of the wall-clock budget if further."""
        context = self.context
        progress = num_timesteps / context.timesteps
        if context.wall_clock_budget is not None and context.train_seconds is not None:
            progress = max(progress, context.train_seconds() / context.wall_clock_budget)
        return min(1.0, progress)

    def callback(self) -> Any:
        """Sets the training envs' progress every :data:`PROGRESS_UPDATE_EVERY` steps and logs the schedule."""
        method = self
        steps = self.trajectory.steps
        start, fraction = self.settings["start"], self.settings["fraction"]

        class CurriculumProgress(BaseCallback):
            def _update(self) -> None:
                progress = method.progress(self.num_timesteps)
                self.training_env.env_method("set_curriculum_progress", progress)
                left = steps if progress >= fraction else steps_left(progress, steps, start, fraction)
                self.logger.record("curriculum/progress", progress)
                self.logger.record("curriculum/steps_left", left)

            def _on_training_start(self) -> None:
                self._update()

            def _on_step(self) -> bool:
                if self.n_calls % PROGRESS_UPDATE_EVERY == 0:
                    self._update()
                return True

        return CurriculumProgress()

    def pretrain(self, model: Any) -> dict[str, Any]:
        """No pretraining: the summary of the curriculum (its trajectory and settings), for ``guided.json``."""
        trajectory = self.trajectory
        return {
            "method": "curriculum",
            "settings": dict(self.settings),
            "trajectory": {
                "policy": trajectory.policy,
                "steps": trajectory.steps,
                "score": trajectory.score,
                "scores": trajectory.scores,
                "seconds": self._trajectory_seconds,
            },
            "first_steps_left": steps_left(0.0, trajectory.steps, self.settings["start"], self.settings["fraction"]),
        }


def _share(name: str, value: Any, admissible: str, valid: Any) -> float:
    """``value`` as a float in ``admissible``; otherwise a ``ValueError`` naming the setting."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating) or not math.isfinite(value):
        raise ValueError(f"guided setting {name!r} of the curriculum must be a number in {admissible}, got {value!r}")
    if not valid(float(value)):
        raise ValueError(f"guided setting {name!r} of the curriculum must lie in {admissible}, got {value!r}")
    return float(value)
