"""VSA energy pumping of seed 001 (Sect. 4.4), everything it means to the agents layer.

:mod:`.problem` (the :class:`~agents.problems.base.Problem`), :mod:`.expert` (the expert of behaviour
cloning and DAgger), :mod:`.errata` (seed 001's errata). The throwing problem
(:mod:`agents.problems.throwing`) is this problem with another objective.
"""

from __future__ import annotations

from agents.problems.energy_pumping.problem import PROBLEM, VSAProblem

__all__ = ["PROBLEM", "VSAProblem"]
