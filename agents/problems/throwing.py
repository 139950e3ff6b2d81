r"""The throwing task of seed 001: maximise the link velocity :math:`|\dot q(T)|` at the final time.

The same VSA environment with ``objective="link_velocity"``; the optimum is the indirect method of
:mod:`optimal.vsa` for that objective, and the score of an episode is
:math:`|\dot q(T)| / \max|\dot q(T)|` for its own joint, horizon and start.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from agents.problems.energy_pumping import VSAProblem

if TYPE_CHECKING:
    from agents.rollout import EpisodeRecord


class ThrowingProblem(VSAProblem):
    """Seed 001's throwing task: the VSA pumps kinetic energy into the link for a throw at ``T``."""

    name = "throwing"
    title = "VSA throwing (seed 001)"
    objective = "link_velocity"
    achieved_label = "abs(q'(T)) (rad/s)"
    presets = (
        "VSAThrowingLinearT2-v0",
        "VSAThrowingLinearT4-v0",
        "VSAThrowingCubicT2-v0",
        "VSAThrowingCubicT4-v0",
    )
    quick_presets = ("VSAThrowingLinearT2-v0",)
    curve_name = None
    families = ()
    score_definition = "VSA throwing: `|q'(T)| / max |q'(T)|` against the optimum of seed 001's indirect method."

    def errata(self) -> None:
        """None: seed 001's errata (Table 1, Sect. 4.4) are stated once, with the energy-pumping problem."""
        return None

    def achieved(self, record: EpisodeRecord) -> float:
        r""":math:`|\dot q(T)|`, the link's speed at the final time."""
        return abs(float(record.outcome["link_velocity"]))


PROBLEM = ThrowingProblem()
