"""One rest-to-rest episode as the problem sees it (the optimum's cache key), its two yardsticks and its drawn disturbance."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import RestToRestTask


@dataclass(frozen=True)
class RestToRestEpisode:
    """All the optimum of one rest-to-rest episode depends on (hashable: the cache key)."""

    joint: ViscoElasticJoint
    """The episode's own joint (randomised or nominal)."""
    target: float
    """The episode's own displacement :math:`r_f` in m."""
    initial_state: tuple[float, float, float, float]
    """Decoupled state ``(r, phi, r', phi')`` at the reset (the current state when taken mid-way)."""
    settings: tuple[Any, ...]
    """What of the task defines the goal box and the clock: nominal joint and target (the box's
    scales), ``dt``, the time limit in steps and the tolerance."""
    task: RestToRestTask = field(compare=False, repr=False)
    """The environment's task, for the solvers (compared through ``settings``)."""
    elapsed_steps: int = 0
    """Steps of the env's clock already run when the episode was taken (0 at the reset): taken mid-way,
    :attr:`initial_state` is the current state and the time limit leaves :attr:`steps_left` steps."""

    @property
    def steps_left(self) -> int:
        """Steps before the env's time limit truncates the episode."""
        return int(self.task.max_steps) - self.elapsed_steps

    @property
    def parameters(self) -> dict[str, float]:
        """The joint as plain numbers, for the result files."""
        return self.joint.parameters()


@dataclass(frozen=True)
class RestToRestOptimum:
    """The two yardsticks of one episode."""

    lp_steps: int
    """:math:`N^*`, least env steps to the goal box."""
    lp_time: float
    """:math:`N^* dt` in s."""
    lp_controls: np.ndarray = field(compare=False, repr=False)
    """The LP's optimal control sequence (one action per step)."""
    continuous_time: float = math.nan
    """Certified :math:`t_f^*` of seed 000 in s (NaN when the solver could not certify)."""
    certified: bool = False
    """Whether the continuous optimum carries its certificate."""
    continuous: Any = field(default=None, compare=False, repr=False)
    """The :class:`optimal.rest_to_rest.RestToRestSolution` of method ``"certified"`` itself."""
    discrete: Any = field(default=None, compare=False, repr=False)
    """The :class:`optimal.rest_to_rest.RestToRestSolution` of method ``"discrete"`` itself."""


@dataclass(frozen=True)
class RestToRestDisturbance:
    """What a disturbed episode drew and hides from the policy (:meth:`RestToRest.realised_disturbance`); hashable."""

    plant_joint: ViscoElasticJoint
    """The simulated joint (the episode's own unless ``model_mismatch`` perturbs it)."""
    impulse_step: int
    """The step whose start receives the impulse's kick (-1: no impulse)."""
    impulse_velocity: float
    """The kick to the motor speed in m/s (0 without impulse)."""
    force_noise: tuple[float, ...]
    """The force noise of every env step so far, in N (empty without ``force_noise``)."""
