r"""Fig. 6 of seed 001: the optimum of the indirect method as a function of the final time, from one candidate table.

The table of candidates is walked once up to the largest final time; every final time brackets its own roots of
:math:`t_L(\psi_0) = T` in that table, and all roots are pinned down in one batch of regula falsi.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from envs.models.vsa import DEFAULT_INITIAL_STATE, VariableStiffnessJoint
from optimal.vsa.certificate import energy_limit_message
from optimal.vsa.problem import Objective
from optimal.vsa.result import PumpingCurve

if TYPE_CHECKING:
    from optimal.vsa.indirect import IndirectSolver

__all__ = ["indirect_curve", "optimal_curve"]


def indirect_curve(solver: IndirectSolver, final_times: npt.ArrayLike) -> PumpingCurve:
    """The optimal objective at every final time, by ``solver`` (see the module docstring)."""
    final_times = np.asarray(final_times, dtype=np.float64).reshape(-1)
    if final_times.size == 0 or np.any(~np.isfinite(final_times)) or np.any(final_times <= 0.0):
        raise ValueError("final_times must be a non-empty sequence of positive final times (s)")
    horizon = float(final_times.max())
    table = solver.candidate_table(horizon)
    all_brackets, owners = [], []
    for index, final_time in enumerate(final_times):
        chosen = solver.promising(solver.brackets(table, float(final_time)))
        all_brackets.extend(chosen)
        owners.extend([index] * len(chosen))
    n = final_times.size
    values = np.full(n, np.nan)
    deflections, rates, labels_out, angles = (np.full(n, np.nan) for _ in range(4))
    success = np.zeros(n, dtype=bool)
    iterations = 0
    if all_brackets:
        owners_array = np.array(owners)
        roots = solver.roots(all_brackets, final_times[owners_array], horizon)
        iterations = roots.nit
        objective = np.where(roots.valid & roots.converged, solver.objective_of(roots.deflection, roots.rate), -np.inf)
        for index in range(n):
            mine = np.nonzero(owners_array == index)[0]
            if mine.size == 0:
                continue
            best = mine[int(np.argmax(objective[mine]))]
            if np.isfinite(objective[best]) and final_times[index] <= table["blow_up"]:
                values[index], deflections[index], rates[index] = objective[best], roots.deflection[best], roots.rate[best]
                labels_out[index], angles[index], success[index] = roots.labels[best], roots.psi[best], True
    message = f"{int(success.sum())} of {n} final times solved"
    unsolved = final_times[~success & (final_times <= table["blow_up"])]
    if unsolved.size:
        shown = ", ".join(f"{t:.3g}" for t in unsolved[:5]) + (", ..." if unsolved.size > 5 else "")
        message += f"; no candidate trajectory ends at T = {shown} s"
        if np.any(unsolved / solver.walk.time_scale < 1e-9):
            message += f" (final times below about 1e-10 t_s, t_s = {solver.walk.time_scale:.3g} s, are not resolved)"
    if np.any(final_times > table["blow_up"]):
        message += "; after the limit: " + energy_limit_message(solver.joint, table["blow_up"])
    joint = solver.joint
    return PumpingCurve(
        final_times=final_times,
        objective_values=values,
        final_deflections=deflections,
        final_rates=rates,
        potential_energy_soft=np.asarray(joint.soft.potential(np.nan_to_num(deflections)), dtype=np.float64),
        potential_energy_stiff=np.asarray(joint.stiff.potential(np.nan_to_num(deflections)), dtype=np.float64),
        labels=labels_out,
        costate_angles=angles,
        success=success,
        objective=solver.objective,
        message=message,
        nit=iterations,
    )


def optimal_curve(
    joint: VariableStiffnessJoint,
    final_times: npt.ArrayLike,
    initial_state: Sequence[float] = DEFAULT_INITIAL_STATE,
    objective: Objective = "deflection",
    *,
    grid_points: int | None = None,
) -> PumpingCurve:
    r"""Max :math:`|\phi(T)|` (or :math:`|\dot\phi(T)|`) over ``final_times``: Fig. 6 of seed 001."""
    from optimal.vsa.indirect import DEFAULT_GRID_POINTS, IndirectSolver

    points = DEFAULT_GRID_POINTS if grid_points is None else grid_points
    return IndirectSolver(joint, initial_state, objective, grid_points=points).curve(final_times)
