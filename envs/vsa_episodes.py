r"""The episodes of an energy-pumping task: what each draws (horizon, inertia, start, plant, noise) and observes.

The functions behind :meth:`envs.vsa_task.VSATask.sample_episode` and ``episode_extras``; every draw comes from the
generator passed in, in a fixed order.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from envs.models.vsa import VariableStiffnessJoint

FloatArray = npt.NDArray[np.float64]


class EpisodeTask(Protocol):
    """What these functions read of a task: :class:`envs.vsa_task.VSATask` offers it (and is a dataclass).

    A protocol rather than the task class, so that the task module imports this one and not the other way round.
    """

    joint: VariableStiffnessJoint
    """The nominal joint."""
    final_time: float
    """Horizon :math:`T` in s."""
    dt: float
    """Control period in s."""
    steps: int
    """Number of steps of an episode of the nominal horizon."""
    step_range: tuple[int, int]
    """Least and greatest number of steps of an episode."""
    initial_state: FloatArray
    """``(phi(0), phi_dot(0))`` in rad and rad/s."""
    final_time_range: tuple[float, float] | None
    """The range episodes draw their final time from, or ``None``."""
    inertia_spread: float
    """The relative spread of the inertia episodes draw."""
    initial_rate_range: tuple[float, float] | None
    """The range episodes draw :math:`\\dot\\phi(0)` from, or ``None``."""
    initial_angle_range: tuple[float, float] | None
    """The range episodes draw :math:`\\phi(0)` from (after every other draw), or ``None``."""
    torque_noise: float
    """Standard deviation in N m of the torque noise."""
    model_mismatch: float
    """The relative spread of the plant's inertia and spring constants."""
    randomized: bool
    """Whether episodes draw their own final time, inertia or initial rate."""
    extra_names: tuple[str, ...]
    """Names of the randomised quantities appended to the observation."""


TaskT = TypeVar("TaskT", bound=EpisodeTask)
"""The task's own type, which :func:`sample_episode` hands back (a dataclass: it copies the task with ``replace``)."""

_NO_NOISE = np.zeros(0)
_NO_NOISE.setflags(write=False)


def sample_episode(
    task: TaskT, rng: np.random.Generator, initial_state: npt.ArrayLike | None = None
) -> tuple[TaskT, VariableStiffnessJoint, FloatArray]:
    r"""Draw an episode: ``(episode task, plant joint, noise torques)``, in this order from ``rng``.

    1. with ``final_time_range``, the number of steps ``N`` (``rng.integers``); 2. with
    ``inertia_spread``, the inertia factor (``rng.uniform``); 3. with ``initial_rate_range``,
    :math:`\dot\phi(0)` (``rng.uniform``); 4. with ``model_mismatch``, three factors for the plant's
    inertia, soft and stiff constants (``rng.uniform(size=3)``); 5. with ``torque_noise``, one
    torque per step of the episode (``rng.normal(size=N)``, N m); 6. with ``initial_angle_range``,
    :math:`\phi(0)` (``rng.uniform``, last, so that the draws before it are those of a task without it). Nothing is
    drawn for what is off,
    so without randomisation and disturbances the episode task is ``task`` and the plant its joint.
    ``initial_state`` (from the reset options) replaces the drawn start, after the draws.

    The episode task has the episode's joint, final time and start and nothing randomised (the
    disturbance settings are kept; its joint is the nominal one, never the plant's): its optimum
    is the episode's optimum (the nominal one under disturbances).
    """
    joint = task.joint
    steps = task.steps
    if task.final_time_range is not None:
        steps = int(rng.integers(task.step_range[0], task.step_range[1] + 1))
    if task.inertia_spread > 0.0:
        factor = float(rng.uniform(1.0 - task.inertia_spread, 1.0 + task.inertia_spread))
        joint = replace(joint, inertia=joint.inertia * factor)
    state = task.initial_state
    if task.initial_rate_range is not None:
        state = np.array([state[0], float(rng.uniform(*task.initial_rate_range))])
    plant = joint
    if task.model_mismatch > 0.0:
        factors = rng.uniform(1.0 - task.model_mismatch, 1.0 + task.model_mismatch, size=3)
        plant = joint.perturbed(float(factors[0]), float(factors[1]), float(factors[2]))  # power springs: checked
    noise = rng.normal(0.0, task.torque_noise, size=steps) if task.torque_noise > 0.0 else _NO_NOISE
    if task.initial_angle_range is not None:
        state = np.array([float(rng.uniform(*task.initial_angle_range)), state[1]])
    if initial_state is not None:
        state = np.asarray(initial_state, dtype=np.float64)
    if not task.randomized and initial_state is None:
        return task, plant, noise
    episode = replace(
        task,
        joint=joint,
        final_time=task.final_time if task.final_time_range is None else steps * task.dt,
        initial_state=state,
        final_time_range=None,
        inertia_spread=0.0,
        initial_rate_range=None,
        initial_angle_range=None,
        observe_parameters=True,  # nothing randomised: no effect, and the same episode task either way
    )
    return episode, plant, noise


def episode_extras(task: EpisodeTask, episode: EpisodeTask) -> tuple[float, ...]:
    """The observed randomised quantities of ``episode``, as listed in :attr:`extra_names`.

    ``T / T_max`` (``N / N_max``, in ``(0, 1]``) and ``M / M_nom`` (in ``[1 - s, 1 + s]``).
    """
    extras: list[float] = []
    for name in task.extra_names:
        if name == "final_time":
            extras.append(episode.steps / task.step_range[1])
        else:
            extras.append(episode.joint.inertia / task.joint.inertia)
    return tuple(extras)
