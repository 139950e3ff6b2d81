r"""The throwing task of seed 001: maximise the link velocity :math:`|\dot q(T)|` at the final time.

The same VSA environment with ``objective="link_velocity"``; the optimum is the indirect method of
:mod:`optimal.vsa` for that objective, and the score of an episode is
:math:`|\dot q(T)| / \max|\dot q(T)|` for its own joint, horizon and start.
"""

from __future__ import annotations

from typing import Any, ClassVar

from agents.problems.base import MEASURED_CLONE
from agents.problems.energy_pumping.problem import VSAProblem
from agents.problems.records import EpisodeRecord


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
    speed_envs: ClassVar[dict[str, dict[str, Any]]] = {}  # energy pumping's env class, another objective: timed there
    # The throwing expert costs 0.6-1.1 s a solve at T = 4 s on cubic springs (one indirect solve, 7 stiffness
    # changes; 0.2-0.3 s for energy pumping): with a quarter of the 5 min its rollouts labelled 56 of an episode's
    # 100 decisions and the clone scored 0.02; with half, one whole episode and 30 noisy decisions, the clone 0.80
    # (seed 0, 2026-12-21, docs/tuning.md "The fit's share of the pretraining"). The clone of the expert's own
    # noise-free episode fitted until its loss is at most 1e-10 replays that episode on every preset (seed 0,
    # 2026-12-22): linear T2 630 epochs, 5 s, 0.99857; cubic T2 700 epochs, 6 s, 0.99878 (the clones of 10 episodes
    # under action noise 0.1 before: 0.9986 and 0.9966-0.9988); linear T4 1500 epochs, 17 s, 0.9981 (0.9915-0.9945);
    # cubic T4 2980-3220 epochs, 31-34 s, the teacher's 0.9967 at 0.02 s (docs/tuning.md "Throwing cubic T = 4 s
    # decides every 0.02 s").
    guided_settings: ClassVar[dict[str, Any]] = dict(MEASURED_CLONE)  # 20 drawn starts (issue 26), not the paper's one
    # The guided units of cubic T = 4 s decided every 0.02 s before issue 26 (a per-preset env choice, made on the
    # scored episode); the measured protocol gives every row of a problem the same env side (ActionRepeat 4).
    score_definition = "VSA throwing: `|q'(T)| / max |q'(T)|` against the optimum of seed 001's indirect method."

    def errata(self) -> None:
        """None: seed 001's errata (Table 1, Sect. 4.4) are stated once, with the energy-pumping problem."""
        return None

    def achieved(self, record: EpisodeRecord) -> float:
        r""":math:`|\dot q(T)|`, the link's speed at the final time."""
        return abs(float(record.outcome["link_velocity"]))


PROBLEM = ThrowingProblem()
