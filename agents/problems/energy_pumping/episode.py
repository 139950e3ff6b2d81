"""One VSA episode as its problems see it: all its optimum depends on (the optimum's cache key)."""

from __future__ import annotations

from dataclasses import dataclass

from envs.models.vsa import VariableStiffnessJoint


@dataclass(frozen=True)
class PumpingEpisode:
    """All the optimum of one VSA episode depends on (hashable: the cache key)."""

    joint: VariableStiffnessJoint
    """Inertia and the soft and stiff profiles."""
    final_time: float
    """:math:`T` in s (the time left when the episode was taken mid-way)."""
    initial_state: tuple[float, float]
    r""":math:`(\phi, \dot\phi)` at the reset (the current state when taken mid-way)."""
    objective: str
    """``'deflection'`` or ``'link_velocity'``."""
    dt: float
    """The env's step in s."""
    steps: int
    """Steps of the episode (those left when taken mid-way)."""


@dataclass(frozen=True)
class VSADisturbance:
    """What a disturbed VSA episode drew and hides from the policy (hashable: part of the clairvoyant bound's key)."""

    plant: VariableStiffnessJoint
    """The joint the env steps: the episode's, or the perturbed one of a ``model_mismatch``."""
    noise: tuple[float, ...]
    """The torque on the link in N m held over each env step of the episode, from its start on (``()``: no noise)."""
