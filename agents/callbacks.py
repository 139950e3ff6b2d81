"""The parts of a training run as stable-baselines3 callbacks around ``model.learn``.

As SB3 composes its training from ``BaseCallback``s (``EvalCallback``, ``CheckpointCallback``,
``CallbackList``), :class:`agents.train.Trainer` gives ``learn()`` one small callback per concern, in
this order (a ``CallbackList`` calls them in turn at every step):

- :class:`TrainingProgress`: tells envs that follow it the fraction of the run spent;
- :class:`ToleranceCurriculum`: tightens the training envs' goal-box tolerance (:func:`tolerance_schedule`);
- :class:`EvaluationCallback`: the validation episodes every ``eval_freq`` steps (the learning curve,
  the best model);
- :class:`CheckpointCallback`: the atomic checkpoint every ``checkpoint_freq`` steps
  (:func:`save_model_checkpoint`; :func:`load_model_checkpoint` resumes from it);
- :class:`BudgetCallback`: stops ``learn()`` when the wall-clock budget is spent (the step cap is
  ``learn()``'s own ``total_timesteps``).

The algorithm itself is :func:`instrumented`: its gradient updates timed, its schedules on the wall
clock under a wall-clock budget (a callback cannot move a schedule: SB3 sets its progress after the
callbacks run). Ctrl-C anywhere in the run is :func:`interrupted_as`.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
from stable_baselines3.common.vec_env import VecNormalize

from agents.checkpoint import CheckpointError, TrainingInterrupted, checkpoint_ready, load_part, read_state, write_checkpoint

TOLERANCE_UPDATE_EVERY = 64
"""Steps (``learn()``'s calls of the callbacks) between two updates of the training envs' tolerance."""


# ---------------------------------------------------------------------- the algorithm
def instrumented(algorithm: type, run: Any) -> type:
    """``algorithm`` timing its gradient updates, with its schedules on the wall clock under a wall-clock budget.

    ``run`` offers ``gradient_seconds`` (to which ``train()``, the gradient updates of every SB3
    algorithm, adds its time: with the run's wall-clock that says whether simulation or learning limits
    an algorithm), ``rl_budget`` (seconds, or ``None``) and ``train_seconds()``. Under a budget the
    progress that drives the learning-rate and clip-range schedules is the fraction of the budget spent,
    so that a schedule annealed over the step budget ends where the run ends. The saved model is the
    algorithm's own (SB3 stores no class).

    A run interrupted and resumed takes the same decisions and updates as one that was not
    (:meth:`checkpoint_timesteps`): an on-policy algorithm's checkpoint counts the steps up to its last
    whole rollout (the rollout in progress is not in the checkpoint: the resumed run collects it again),
    and an off-policy algorithm resumed between two updates collects only the steps left to the next
    one, so its updates stay at the step counts where an uninterrupted run makes them.
    """

    class Instrumented(algorithm):  # type: ignore[misc,valid-type]
        _rollout_start: int | None = None  # an on-policy rollout's first step count while it is collected

        def collect_rollouts(self, *args: Any, **kwargs: Any) -> Any:
            if isinstance(self, OnPolicyAlgorithm):
                self._rollout_start = int(self.num_timesteps)
                collected = super().collect_rollouts(*args, **kwargs)
                self._rollout_start = None  # not on an exception: an interrupted rollout's checkpoint needs it
                return collected
            frequency = kwargs.get("train_freq")
            if isinstance(frequency, TrainFreq) and frequency.unit == TrainFrequencyUnit.STEP:
                done = (int(self.num_timesteps) // self.n_envs) % frequency.frequency  # steps since the last update
                if done:
                    kwargs["train_freq"] = TrainFreq(frequency.frequency - done, frequency.unit)
            return super().collect_rollouts(*args, **kwargs)

        def checkpoint_timesteps(self) -> int:
            """The step count a checkpoint saved now resumes from (an on-policy rollout in progress: its start)."""
            return int(self.num_timesteps if self._rollout_start is None else self._rollout_start)

        def _excluded_save_params(self) -> list[str]:
            return [*super()._excluded_save_params(), "_rollout_start"]

        def train(self, *args: Any, **kwargs: Any) -> Any:
            started = time.perf_counter()
            try:
                return super().train(*args, **kwargs)
            finally:
                run.gradient_seconds += time.perf_counter() - started

        def _update_current_progress_remaining(self, num_timesteps: int, total_timesteps: int) -> None:
            budget = run.rl_budget
            if budget is None:
                super()._update_current_progress_remaining(num_timesteps, total_timesteps)
            else:
                self._current_progress_remaining = max(0.0, 1.0 - run.train_seconds() / budget)

    Instrumented.__name__ = Instrumented.__qualname__ = algorithm.__name__
    return Instrumented


def quiet_logger() -> Logger:
    """A logger that writes nothing (SB3's ``configure(None, [])`` would create a folder in the temp dir)."""
    return Logger(folder=None, output_formats=[])


@contextlib.contextmanager
def interrupted_as(message: str, *cleanups: Callable[[], Any]) -> Iterator[None]:
    """Ctrl-C inside the block: ``cleanups`` in order, then :class:`TrainingInterrupted` with ``message``.

    The cleanups save the checkpoint and close the envs; the message says where the run stands and how to go on.
    """
    try:
        yield
    except KeyboardInterrupt:
        for cleanup in cleanups:
            cleanup()
        raise TrainingInterrupted(message) from None


# ---------------------------------------------------------------------- the callbacks
class StepInterval(BaseCallback):
    """Calls :meth:`_on_interval` each time the step count reaches a multiple of ``every`` (0: never).

    ``start`` is the step count the run starts (or resumes) at: the first call is at the next multiple.
    """

    def __init__(self, every: int, start: int) -> None:
        """Every ``every`` steps after ``start``."""
        super().__init__()
        self.every = every
        self.next_step = (start // every + 1) * every if every else None

    def _on_step(self) -> bool:
        self._tick()
        return True

    def _tick(self) -> None:
        """:meth:`_on_interval` if the step count has reached the next multiple of ``every``."""
        if self.next_step is not None and self.num_timesteps >= self.next_step:
            self.next_step += self.every
            self._on_interval()

    def _on_interval(self) -> None:
        raise NotImplementedError


class EvaluationCallback(StepInterval):
    """``record(model, logger)`` every ``every`` steps: the validation episodes, the learning curve, the best model."""

    def __init__(self, every: int, start: int, record: Callable[[Any, Any], None]) -> None:
        """``record``: :meth:`agents.train.Trainer.record_evaluation`."""
        super().__init__(every, start)
        self.record = record

    def _on_interval(self) -> None:
        self.record(self.model, self.logger)


class CheckpointCallback(StepInterval):
    """``save(model)`` at the first rollout's start after every ``every`` steps: the latest checkpoint, rewritten atomically.

    At a rollout's start the last update is done and no step of the next one is taken, so the checkpoint
    holds every step it counts (a checkpoint inside an on-policy rollout would count the rollout's steps
    that it does not hold).
    """

    def __init__(self, every: int, start: int, save: Callable[[Any], None]) -> None:
        """``save``: :meth:`agents.train.Trainer.save_checkpoint`."""
        super().__init__(every, start)
        self.save = save

    def _on_step(self) -> bool:
        return True  # not inside a rollout: at its start

    def _on_rollout_start(self) -> None:
        self._tick()

    def _on_interval(self) -> None:
        self.save(self.model)


class BudgetCallback(BaseCallback):
    """Stops ``learn()`` once ``clock()`` (the run's wall-clock seconds) reaches ``budget``; ``on_stop()`` first."""

    def __init__(self, clock: Callable[[], float], budget: float, on_stop: Callable[[], None]) -> None:
        """``on_stop`` records why the run stopped."""
        super().__init__()
        self.clock, self.budget, self.on_stop = clock, budget, on_stop

    def _on_step(self) -> bool:
        if self.clock() >= self.budget:
            self.on_stop()
            return False
        return True


class TrainingProgress(BaseCallback):
    """At each rollout's start, ``set_training_progress(fraction of the run spent)`` on the training envs.

    The fraction is the schedules' own progress (on the wall clock under a budget, :func:`instrumented`).
    """

    def _on_rollout_start(self) -> None:
        self.training_env.env_method("set_training_progress", 1.0 - float(self.model._current_progress_remaining))

    def _on_step(self) -> bool:
        return True


class ToleranceCurriculum(BaseCallback):
    """``set_tolerance(schedule(step))`` on the training envs every :data:`TOLERANCE_UPDATE_EVERY` steps."""

    def __init__(self, schedule: Callable[[int], float]) -> None:
        """``schedule``: the tolerance as a function of the step count (:func:`tolerance_schedule`)."""
        super().__init__()
        self.schedule = schedule

    def _on_step(self) -> bool:
        if self.n_calls % TOLERANCE_UPDATE_EVERY == 1:
            self.training_env.env_method("set_tolerance", self.schedule(self.num_timesteps))
        return True


def tolerance_schedule(env: gym.Env, curriculum: dict[str, float], timesteps: int) -> Callable[[int], float]:
    """The training tolerance of a curriculum as a function of the step count.

    It goes geometrically from ``tolerance_start`` to ``tolerance_end`` (default the largest of the
    task's own tolerances) over the first ``fraction`` of ``timesteps``. ``env`` must offer
    ``set_tolerance`` (a goal-box tolerance); a ``ValueError`` says so otherwise.
    """
    task = env.unwrapped
    if not hasattr(task, "set_tolerance"):
        name = env.spec.id if env.spec is not None else type(task).__name__
        raise ValueError(f"a tolerance curriculum needs an env with set_tolerance (a goal-box tolerance), not {name}")
    start = float(curriculum["tolerance_start"])
    end = float(curriculum.get("tolerance_end", float(np.max(task.task.tolerance))))
    span = float(curriculum.get("fraction", 0.5)) * timesteps

    def tolerance(step: int) -> float:
        progress = min(1.0, step / span)
        return start * (end / start) ** progress

    return tolerance


# ---------------------------------------------------------------------- the checkpoint's parts
def save_model_checkpoint(directory: Path, model: Any, state: Callable[[], dict[str, Any]]) -> None:
    """Model (with optimiser), replay buffer, normalisation statistics, then ``state()``, swapped in at once."""

    def write_parts(folder: Path) -> None:
        model.save(folder / "model.zip")
        if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
            model.save_replay_buffer(folder / "replay_buffer.pkl")
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(folder / "vecnormalize.pkl"))

    write_checkpoint(directory, write_parts, state)  # all parts from one step


def load_model_checkpoint(
    directory: Path, algorithm: type, vec_env: Any, device: str, normalizes: bool
) -> tuple[Any, Any, dict[str, Any]]:
    """``(model, vec_env, state)`` of the checkpoint at ``directory``, on the training ``vec_env``.

    ``normalizes``: the run normalises its observations, so the checkpoint must hold its statistics.
    A missing part is refused by name; loading a .pkl or .zip runs the code it holds: resume only runs
    you made or trust.
    """
    checkpoint = directory / "model.zip"
    if not checkpoint_ready(directory) or not checkpoint.exists():
        raise ValueError(f"nothing to resume: no checkpoint at {checkpoint}")
    state = read_state(directory)
    statistics = directory / "vecnormalize.pkl"
    if normalizes and not statistics.exists():
        # resumed without its statistics, the model would see raw observations
        raise CheckpointError(
            f"{statistics} (the observation normaliser) is missing from the checkpoint; "
            f"delete {directory} to train the run again from the start"
        )
    if statistics.exists():
        training_env = vec_env
        vec_env = load_part(statistics, lambda: VecNormalize.load(str(statistics), training_env))
    loaded_env = vec_env
    model = load_part(checkpoint, lambda: algorithm.load(checkpoint, env=loaded_env, device=device))
    buffer = directory / "replay_buffer.pkl"
    if buffer.exists():
        load_part(buffer, lambda: model.load_replay_buffer(buffer))
    elif getattr(model, "replay_buffer", None) is not None and state["num_timesteps"] > 0:
        raise CheckpointError(
            f"{buffer} is missing from the checkpoint of an off-policy run; delete "
            f"{directory} to train the run again from the start"
        )
    return model, vec_env, state
