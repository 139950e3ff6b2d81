"""What one evaluation episode leaves behind: the record that rollout writes and every problem scores.

Below both :mod:`agents.rollout` (which fills it) and the problems (which score it), so that neither
imports the other for it.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar


@dataclass
class EpisodeRecord:
    """One evaluation episode: its outcome in physical units, enough to score it against its own optimum."""

    episode: int
    seed: int
    task: str
    """The name of the episode's problem (:mod:`agents.problems`), e.g. ``'rest-to-rest'``."""
    steps: int
    time: float
    """Time at the end of the episode in s (arrival time when ``success``)."""
    episode_return: float
    success: bool
    """Whether the episode did what its task asks (reached the goal box, ran to its final time)."""
    final_state: list[float]
    outcome: dict[str, Any] = field(default_factory=dict)
    """The problem's own fields (e.g. ``target`` and ``parameters``, or ``deflection``), JSON-ready."""
    actions: list[float] = field(default_factory=list)
    """The actions taken, when recorded."""
    states: list[list[float]] = field(default_factory=list)
    """The states (``info["state"]``) from the reset to the end, when recorded."""
    disturbance: dict[str, Any] | None = field(default=None, repr=False)
    """A disturbed episode's realised disturbance (``None`` without): ``"drawn"``, what the problem's
    :meth:`Problem.realised_disturbance` read from the env once the episode was over (e.g. the plant, the
    impulse's step, the noise of every env step), ``"actions"``, each decision's action as the env
    received it, and ``"decision_period"``, the env steps each was held for. What the clairvoyant bound
    is computed from; not written to the result files."""
    episode_spec: Hashable = field(default=None, repr=False)
    """The episode as its problem sees it (:meth:`Problem.episode`): what its optimum is computed from.
    Not written to the result files."""

    GENERIC: ClassVar[tuple[str, ...]] = (
        "episode", "seed", "task", "steps", "time", "episode_return", "success", "final_state", "actions", "states",
    )  # fmt: skip
    """The keys of :meth:`as_dict` that are fields; every other key is one of ``outcome``'s."""

    @classmethod
    def from_dict(cls, entry: Mapping[str, Any]) -> EpisodeRecord:
        """The record whose :meth:`as_dict` is ``entry`` (without ``disturbance`` and ``episode_spec``, never written)."""
        missing = [key for key in cls.GENERIC if key not in entry]
        if missing:
            raise ValueError(f"an episode record needs {', '.join(missing)}")
        outcome = {key: value for key, value in entry.items() if key not in cls.GENERIC}
        return cls(**{key: entry[key] for key in cls.GENERIC}, outcome=outcome)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict for JSON: the generic fields with the problem's own fields beside them."""
        return {
            "episode": self.episode,
            "seed": self.seed,
            "task": self.task,
            "steps": self.steps,
            "time": self.time,
            "episode_return": self.episode_return,
            "success": self.success,
            "final_state": self.final_state,
            **self.outcome,
            "actions": self.actions,
            "states": self.states,
        }
