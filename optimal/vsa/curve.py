r"""Fig. 6 of seed 001: the optimum of the indirect method as a function of the final time, from one candidate table.

:meth:`optimal.vsa.indirect.IndirectSolver.curve` walks the table of candidates once up to the largest final time;
every final time brackets its own roots of :math:`t_L(\psi_0) = T` in that table, and all roots are pinned down in
one batch of regula falsi.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy.typing as npt

from envs.models.vsa import DEFAULT_INITIAL_STATE, VariableStiffnessJoint
from optimal.vsa.indirect import DEFAULT_GRID_POINTS, IndirectSolver
from optimal.vsa.problem import Objective
from optimal.vsa.result import PumpingCurve

__all__ = ["optimal_curve"]


def optimal_curve(
    joint: VariableStiffnessJoint,
    final_times: npt.ArrayLike,
    initial_state: Sequence[float] = DEFAULT_INITIAL_STATE,
    objective: Objective = "deflection",
    *,
    grid_points: int | None = None,
) -> PumpingCurve:
    r"""Max :math:`|\phi(T)|` (or :math:`|\dot\phi(T)|`) over ``final_times``: Fig. 6 of seed 001."""
    points = DEFAULT_GRID_POINTS if grid_points is None else grid_points
    return IndirectSolver(joint, initial_state, objective, grid_points=points).curve(final_times)
