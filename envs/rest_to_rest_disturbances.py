r"""The disturbances of the rest-to-rest task: their settings, their validation and what one episode draws."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from envs.models import validation
from envs.models.visco_elastic import ViscoElasticJoint


@dataclass(frozen=True)
class Disturbances:
    r"""The disturbances of the rest-to-rest task (all off by default); see :func:`make_rest_to_rest_task`.

    Each episode draws its own from the environment's ``np_random``, after its target and joint:
    first the impulse's step, then the mismatch factors; the force noise is drawn at every step.
    """

    force_noise: float = 0.0
    """Standard deviation of the additive Gaussian force noise, as a fraction of ``u_max`` (0: off)."""
    impulse: tuple[float, tuple[float, float]] | None = None
    r"""``(velocity, (t_low, t_high))``: a kick of ``velocity`` m/s to the motor speed :math:`\dot\theta` at a
    time drawn uniformly from the step times :math:`j\,dt` in ``[t_low, t_high]`` s (``None``: off)."""
    model_mismatch: float = 0.0
    """Relative perturbation ``s`` of the plant's ``m, b, k, d``, each by a factor drawn in ``[1 - s, 1 + s]``."""
    impulse_steps: tuple[int, int] = (0, 0)
    """The first and last step index ``j`` the impulse may fire at (derived from ``impulse`` and ``dt``)."""

    @property
    def active(self) -> bool:
        """Whether any disturbance is on."""
        return self.force_noise > 0.0 or self.impulse is not None or self.model_mismatch > 0.0


@dataclass(frozen=True)
class EpisodeDisturbance:
    """What one episode's disturbances drew: the plant and the impulse (drawn by :meth:`RestToRestTask.sample_disturbance`)."""

    plant_joint: ViscoElasticJoint
    """The joint that is simulated (the episode's joint unless ``model_mismatch`` perturbs it)."""
    impulse_step: int
    """Step index ``j`` whose start (time ``j dt``) receives the kick; ``-1`` without impulse."""
    impulse_velocity: float
    """The kick to the motor speed in m/s (0 without impulse)."""


def make_disturbances(
    force_noise: float, impulse: tuple[float, tuple[float, float]] | None, model_mismatch: float, dt: float, max_steps: int
) -> Disturbances:
    """Validate the disturbance arguments (ranges in the messages) and find the impulse's admissible steps.

    The impulse fires at the start of step ``j`` (time ``j dt``), ``j`` drawn uniformly from the
    integers with ``t_low <= j dt <= t_high`` and ``j < max_steps`` (a step that exists); the window
    must contain at least one.
    """
    noise = validation.non_negative("force_noise", force_noise)
    mismatch = validation.non_negative("model_mismatch", model_mismatch)
    if mismatch >= 1.0:
        raise ValueError(f"model_mismatch must lie in [0, 1) (a relative perturbation), got {mismatch!r}")
    if impulse is None:
        return Disturbances(force_noise=noise, model_mismatch=mismatch)
    if isinstance(impulse, str | bytes) or not isinstance(impulse, Sequence) or len(impulse) != 2:
        raise ValueError(f"impulse must be None or (velocity in m/s, (t_low, t_high) in s), got {impulse!r}")
    velocity = validation.nonzero("impulse velocity (impulse[0], m/s)", impulse[0])
    window = impulse[1]
    if isinstance(window, str | bytes) or not isinstance(window, Sequence) or len(window) != 2:
        raise ValueError(f"impulse[1] must be a time window (t_low, t_high) in s, got {window!r}")
    low = validation.non_negative("impulse window start (impulse[1][0], s)", window[0])
    high = validation.non_negative("impulse window end (impulse[1][1], s)", window[1])
    horizon = (max_steps - 1) * dt
    if not low <= high:
        raise ValueError(f"impulse window (t_low, t_high) must have 0 <= t_low <= t_high, got {window!r}")
    first = max(0, math.ceil(low / dt - 1e-9))
    last = min(max_steps - 1, math.floor(high / dt + 1e-9))
    if first > last:
        raise ValueError(
            f"impulse window {window!r} contains no step time j * dt (dt = {dt:g} s) in [0, {horizon:.6g}] s, "
            "the last step's start before the time limit: widen it or move it into the episode"
        )
    return Disturbances(
        force_noise=noise, impulse=(velocity, (low, high)), model_mismatch=mismatch, impulse_steps=(first, last)
    )
