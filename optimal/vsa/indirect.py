r"""The indirect method of seed 001 for one joint, start and objective: candidates, brackets, roots, the best.

Each candidate ``label`` traces a continuous curve :math:`(t_L(\psi_0), \phi_L(\psi_0))` over the initial
costate direction; for a final time :math:`T` the solver tabulates the candidates on a grid of :math:`\psi_0`
(refined at the folds of :math:`t_L`, where two roots could hide between nodes), brackets every root of
:math:`t_L(\psi_0) = T`, pins the promising ones down by regula falsi and returns the candidate with the
largest objective that passes its consistency check (:mod:`optimal.vsa.certificate`: the schedule re-simulated
with the shared model; not a proof of optimality, which the direct method cross-checks).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.vsa import DEFAULT_INITIAL_STATE, VariableStiffnessJoint
from optimal.vsa.certificate import certified_solution, energy_limit_message, failed_solution
from optimal.vsa.problem import Objective, PumpingProblem
from optimal.vsa.profiles import ProfilePair
from optimal.vsa.result import PumpingCurve, PumpingSolution
from optimal.vsa.walk import Candidates, ExtremalWalk

FloatArray = npt.NDArray[np.float64]

__all__ = ["DEFAULT_GRID_POINTS", "MAX_GRID_POINTS", "IndirectSolver"]

DEFAULT_GRID_POINTS = 256
"""Nodes of the costate angle on (0, 2 pi) before the refinements."""

MAX_GRID_POINTS = 65536
"""Upper bound of ``grid_points``: the candidate table holds (labels x nodes) entries, and 2^16 nodes are already
256 times the default (the answers agree with the default to 1e-13 long before)."""

Bracket = tuple[float, float, int, float, float]
"""``(psi_low, psi_high, label, objective at psi_low, objective at psi_high)``."""


@dataclass(frozen=True)
class _Roots:
    r"""Roots of :math:`t_L(\psi_0) = T`, one per bracket, with the end point there."""

    psi: FloatArray
    labels: FloatArray
    time: FloatArray
    deflection: FloatArray
    rate: FloatArray
    valid: npt.NDArray[np.bool_]
    converged: npt.NDArray[np.bool_]
    nit: int
    """Regula falsi iterations (the batch's)."""


class IndirectSolver:
    r"""The indirect method for one joint, initial state and objective; reusable over final times.

    ``grid_points`` samples of :math:`\psi_0` over :math:`(0, 2\pi)` (default 256, refined at the
    folds of every candidate curve); the walk is done once up to the largest final time asked for.
    """

    def __init__(
        self,
        joint: VariableStiffnessJoint,
        initial_state: Sequence[float] = DEFAULT_INITIAL_STATE,
        objective: Objective = "deflection",
        *,
        grid_points: int = DEFAULT_GRID_POINTS,
        fold_refinements: int = 3,
    ) -> None:
        """Prepare the walk (validation as in :class:`PumpingProblem`)."""
        problem = PumpingProblem(joint, 1.0, tuple(initial_state), objective)  # type: ignore[arg-type]
        self.joint = joint
        self.initial_state = problem.initial_state
        self.objective: Objective = problem.objective
        if isinstance(grid_points, bool) or not isinstance(grid_points, int) or not 16 <= grid_points <= MAX_GRID_POINTS:
            raise ValueError(f"grid_points must be an integer in [16, {MAX_GRID_POINTS}], got {grid_points!r}")
        self.grid_points = grid_points
        self.fold_refinements = int(fold_refinements)
        self.profiles = ProfilePair(joint)
        self.walk = ExtremalWalk(self.profiles, self.initial_state, self.objective)
        self._table: dict[str, Any] | None = None
        self._horizon = 0.0
        self.evaluations = 0

    # ---- the candidate table on the grid of psi0
    def _tabulate(self, psi: FloatArray, horizon: float) -> dict[str, Any]:
        # the nodes next to psi_0 = 2 pi pair with those next to 0 two labels lower (the wrap in brackets)
        extra = np.where(psi > 2.0 * math.pi * (1.0 - 2.0 / self.grid_points), 2.0, 0.0)
        candidates, _ = self.walk.run(psi, horizon * (1.0 + 1e-9) + 1e-12, extra_labels=extra)
        self.evaluations += psi.size
        return self._to_table(psi, candidates)

    def _to_table(self, psi: FloatArray, candidates: Candidates) -> dict[str, Any]:
        labels = candidates.label[np.isfinite(candidates.label)]
        if labels.size == 0:
            low = high = 1
        else:
            low, high = int(labels.min()), int(labels.max())
        count = high - low + 1
        shape = (count, psi.size)
        time = np.full(shape, np.nan)
        deflection = np.full(shape, np.nan)
        rate = np.full(shape, np.nan)
        valid = np.zeros(shape, dtype=bool)
        present = np.isfinite(candidates.label)
        rows, columns = np.nonzero(present)
        index = candidates.label[rows, columns].astype(int) - low
        time[index, columns] = candidates.time[rows, columns]
        deflection[index, columns] = candidates.deflection[rows, columns]
        rate[index, columns] = candidates.rate[rows, columns]
        valid[index, columns] = candidates.valid[rows, columns]
        blow_up = float(np.min(candidates.blow_up)) if candidates.blow_up.size else math.inf
        return {
            "psi": psi, "low": low, "time": time, "deflection": deflection, "rate": rate, "valid": valid, "blow_up": blow_up,
        }  # fmt: skip

    @staticmethod
    def _merge(first: dict[str, Any], second: dict[str, Any]) -> dict[str, Any]:
        low = min(first["low"], second["low"])
        high = max(first["low"] + first["time"].shape[0], second["low"] + second["time"].shape[0])
        psi = np.concatenate([first["psi"], second["psi"]])
        order = np.argsort(psi, kind="stable")
        merged: dict[str, Any] = {"psi": psi[order], "low": low, "blow_up": min(first["blow_up"], second["blow_up"])}
        for key, fill in (("time", np.nan), ("deflection", np.nan), ("rate", np.nan), ("valid", False)):
            parts = []
            for table in (first, second):
                block = np.full((high - low, table["psi"].size), fill, dtype=table[key].dtype)
                offset = table["low"] - low
                block[offset : offset + table[key].shape[0]] = table[key]
                parts.append(block)
            merged[key] = np.concatenate(parts, axis=1)[:, order]
        return merged

    def _refine_folds(self, table: dict[str, Any], horizon: float) -> dict[str, Any]:
        r"""Add nodes at the extrema of every candidate curve :math:`t_L(\psi_0)` (parabolic vertices, iterated)."""
        for _ in range(self.fold_refinements):
            psi, time, valid = table["psi"], table["time"], table["valid"]
            left, middle, right = time[:, :-2], time[:, 1:-1], time[:, 2:]
            ok = valid[:, :-2] & valid[:, 1:-1] & valid[:, 2:]
            with np.errstate(invalid="ignore"):
                extremum = ok & (((middle < left) & (middle < right)) | ((middle > left) & (middle > right)))
                extremum &= middle <= horizon * 1.05
            rows, columns = np.nonzero(extremum)
            if rows.size == 0:
                break
            p0, p1, p2 = psi[columns], psi[columns + 1], psi[columns + 2]
            f0, f1, f2 = left[rows, columns], middle[rows, columns], right[rows, columns]
            numerator = (p1 - p0) ** 2 * (f1 - f2) - (p1 - p2) ** 2 * (f1 - f0)
            denominator = (p1 - p0) * (f1 - f2) - (p1 - p2) * (f1 - f0)
            with np.errstate(divide="ignore", invalid="ignore"):
                vertex = p1 - 0.5 * numerator / denominator
            vertex = np.where(np.isfinite(vertex), vertex, p1)
            vertex = np.clip(vertex, p0 + 0.05 * (p1 - p0), p2 - 0.05 * (p2 - p1))
            gap = np.minimum(np.abs(vertex - p1), np.minimum(vertex - p0, p2 - vertex))
            vertex = np.unique(vertex[gap > 1e-13])
            vertex = vertex[~np.isin(vertex, psi)]
            if vertex.size == 0:
                break
            table = self._merge(table, self._tabulate(vertex, horizon))
        return table

    def candidate_table(self, horizon: float) -> dict[str, Any]:
        """The candidate table on the grid of psi_0, walked to at least ``horizon`` (s); reused while it reaches."""
        horizon = max(horizon, self._horizon)
        if self._table is None or horizon > self._horizon:
            psi = (np.arange(self.grid_points) + 0.5) * (2.0 * math.pi / self.grid_points)
            # Candidate curves follow power laws near special directions of psi_0, which a uniform grid does
            # not resolve: at the label boundaries (m pi / 2) a zero enters at t = 0, and where lambda'_20 = 0 on the
            # first arc the candidates of the throwing task approach the zero crossing like b^(1/n). Nodes
            # approach each special direction geometrically from both sides.
            # (no closer than 1e-11 pi: nearer, the zero entering at t = 0 lies within rounding of the start, and the
            # walk and the Pruefer label could disagree on which side of t = 0 it is)
            gaps = np.array([1e-11, 1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 4e-3]) * math.pi
            special_directions = np.concatenate([0.5 * math.pi * np.arange(5.0), self.walk.free_slope_directions()])
            clustered = (special_directions[:, None] + np.concatenate([-gaps, gaps])[None, :]).ravel()
            clustered = clustered[(clustered > 0.0) & (clustered < 2.0 * math.pi)]
            psi = np.unique(np.concatenate([psi, clustered]))
            table = self._tabulate(psi, horizon)
            self._table = table if table["blow_up"] < horizon else self._refine_folds(table, horizon)
            self._horizon = horizon
        return self._table

    # ---- brackets and roots
    def objective_of(self, deflection: FloatArray, rate: FloatArray) -> FloatArray:
        r""":math:`|\phi|` or :math:`|\dot\phi|`, whichever the task maximises."""
        return np.abs(deflection) if self.objective == "deflection" else np.abs(rate)

    def brackets(self, table: dict[str, Any], final_time: float) -> list[Bracket]:
        r"""Every sign change of :math:`t_L(\psi_0) - T` between neighbouring nodes, with bounds of the objective there.

        One valid end suffices: a candidate turns invalid (a stiff arc before the zero, or the wrong sign of
        :math:`\lambda_2`) only where its objective passes through 0, so between a valid and an invalid node the
        valid roots have objectives between 0 and the valid node's; validity is checked again at the root.
        """
        psi, time, valid, low = table["psi"], table["time"], table["valid"], table["low"]
        value = np.where(valid, self.objective_of(table["deflection"], table["rate"]), 0.0)
        out = []
        g = time - final_time
        with np.errstate(invalid="ignore", over="ignore"):
            change = (valid[:, :-1] | valid[:, 1:]) & (g[:, :-1] * g[:, 1:] <= 0.0)
        rows, columns = np.nonzero(change)
        for row, column in zip(rows, columns, strict=True):
            out.append((psi[column], psi[column + 1], row + low, value[row, column], value[row, column + 1]))
        # across psi0 = 2 pi: the node psi_0 + 2 pi carries the labels of psi_0 plus 2
        last, first = psi.size - 1, 0
        for row in range(time.shape[0]):
            partner = row - 2
            if 0 <= partner < time.shape[0] and (valid[row, last] or valid[partner, first]):
                with np.errstate(over="ignore"):  # a product of two huge gaps of one sign is +inf: no root
                    crosses = g[row, last] * g[partner, first] <= 0.0
                if crosses:
                    out.append((psi[last], psi[first] + 2.0 * math.pi, row + low, value[row, last], value[partner, first]))
        return out

    def _label_time(
        self, psi: FloatArray, labels: FloatArray, horizon: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        r""":math:`t_L(\psi_0)`, :math:`\phi_L`, :math:`\dot\phi_L` and validity for each pair (``psi``, ``label``)."""
        candidates, _ = self.walk.run(psi, horizon * 2.0 + 1.0, stop_label=labels)
        self.evaluations += psi.size
        if candidates.label.shape[0] == 0:
            return np.full(psi.size, np.inf), np.full(psi.size, np.nan), np.full(psi.size, np.nan), np.zeros(psi.size, bool)
        hit = candidates.label == labels[None, :]
        found = np.any(hit, axis=0)
        row = np.argmax(hit, axis=0)
        columns = np.arange(psi.size)
        time = np.where(found, candidates.time[row, columns], np.inf)
        deflection = np.where(found, candidates.deflection[row, columns], np.nan)
        rate = np.where(found, candidates.rate[row, columns], np.nan)
        valid = np.where(found, candidates.valid[row, columns], False)
        return time, deflection, rate, valid

    def roots(self, brackets: list[Bracket], final_times: FloatArray, horizon: float):  # type: ignore[no-untyped-def]
        r"""Regula falsi (Illinois), vectorised over brackets: :math:`t_L(\psi_0) = T`."""
        low = np.array([b[0] for b in brackets])
        high = np.array([b[1] for b in brackets])
        labels = np.array([float(b[2]) for b in brackets])
        target = np.asarray(final_times, dtype=np.float64)
        g_low = self._label_time(low, labels, horizon)[0] - target
        g_high = self._label_time(high, labels, horizon)[0] - target
        side = np.zeros(low.size)
        converged = np.zeros(low.size, dtype=bool)
        psi = 0.5 * (low + high)
        iterations = 0
        for _ in range(80):
            iterations += 1
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = (low * g_high - high * g_low) / (g_high - g_low)
            bad = ~np.isfinite(secant) | (secant <= np.minimum(low, high)) | (secant >= np.maximum(low, high))
            psi = np.where(converged, psi, np.where(bad, 0.5 * (low + high), secant))
            todo = ~converged
            g = np.zeros(low.size)
            g[todo] = self._label_time(psi[todo], labels[todo], horizon)[0] - target[todo]
            g = np.where(np.isfinite(g), g, np.inf)  # the label lies beyond the horizon walked: t_L > T
            same_as_low = np.sign(g) == np.sign(g_low)
            # Illinois: halve the retained end's value when the same end is kept twice
            new_low = np.where(same_as_low, psi, low)
            new_high = np.where(same_as_low, high, psi)
            new_g_low = np.where(same_as_low, g, np.where(side == -1, 0.5 * g_low, g_low))
            new_g_high = np.where(same_as_low, np.where(side == 1, 0.5 * g_high, g_high), g)
            side = np.where(same_as_low, 1.0, -1.0)
            low = np.where(todo, new_low, low)
            high = np.where(todo, new_high, high)
            g_low = np.where(todo, new_g_low, g_low)
            g_high = np.where(todo, new_g_high, g_high)
            converged |= todo & ((np.abs(g) <= 4e-15 * np.maximum(target, 1.0)) | (np.abs(high - low) <= 4e-16 * np.abs(psi)))
            if np.all(converged):
                break
        time, deflection, rate, valid = self._label_time(psi, labels, horizon)
        return _Roots(psi, labels, time, deflection, rate, valid, converged, iterations)

    # ---- public API
    def solve(self, final_time: float) -> PumpingSolution:
        """The optimum for one final time."""
        final_time = validation.positive("final_time", final_time)
        table = self.candidate_table(final_time)
        if table["blow_up"] < final_time:
            return failed_solution(self.walk, final_time, energy_limit_message(self.joint, table["blow_up"]))
        found = self.brackets(table, final_time)
        brackets = self.promising(found)
        if not brackets:
            return failed_solution(self.walk, final_time, self._no_bracket_message(final_time))
        roots = self.roots(brackets, np.full(len(brackets), final_time), final_time)
        return self._best(final_time, roots, len(found))

    def _no_bracket_message(self, final_time: float) -> str:
        message = "no candidate trajectory ends at the final time (no bracket found)"
        ratio = final_time / self.walk.time_scale
        if ratio < 1e-9:
            message += (
                f": T = {final_time:.3g} s is {ratio:.1e} times the time scale t_s = {self.walk.time_scale:.3g} s of the "
                "soft arc at the initial energy, and the grid of the costate angle resolves final times down to about "
                "1e-10 t_s"
            )
        return message

    def promising(self, brackets: list[Bracket]) -> list[Bracket]:
        """Keep the brackets whose objective can reach the best lower bound (monotone within a fine bracket)."""
        if not brackets:
            return []
        lower = max(min(b[3], b[4]) for b in brackets)
        spread = max(abs(b[3] - b[4]) for b in brackets)
        return [b for b in brackets if max(b[3], b[4]) >= lower - 0.05 * spread - 1e-12]

    def _best(self, final_time: float, roots: _Roots, count: int) -> PumpingSolution:
        """The best converged, valid candidate that passes its re-simulation check (else the first failure, which says why)."""
        value = np.where(roots.valid & roots.converged, self.objective_of(roots.deflection, roots.rate), -np.inf)
        if not np.any(np.isfinite(value)):
            return failed_solution(self.walk, final_time, "no bracketed candidate converged to a valid end point", roots.nit)
        # a root found at a discontinuity of t_L would not re-simulate: try the next best
        first_failure, skipped = None, 0
        for best in np.argsort(-value):
            if not np.isfinite(value[best]):
                break
            psi, label, time = float(roots.psi[best]), int(roots.labels[best]), float(roots.time[best])
            solution = certified_solution(self.walk, final_time, psi, label, time, count, roots.nit)
            if solution.success:
                if skipped:
                    note = f"; {skipped} better-looking candidate(s) failed their re-simulation check and were skipped"
                    solution = dataclasses.replace(solution, message=solution.message + note)
                return solution
            first_failure = first_failure or solution
            skipped += 1
        assert first_failure is not None
        return first_failure

    def curve(self, final_times: npt.ArrayLike) -> PumpingCurve:
        """The optimal objective at every final time (Fig. 6), from one table of candidates (:func:`indirect_curve`)."""
        return indirect_curve(self, final_times)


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
