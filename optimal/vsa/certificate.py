r"""The answer of the indirect method, checked: the chosen extremal walked once more, its arcs, and its re-simulation.

The switching schedule read off the extremal is re-simulated with the shared model
(``VariableStiffnessJoint.propagate``): the walked end state must be reproduced to 1e-7 and the
end point must lie at the final time to 1e-9 max(1, T), or the answer says ``FAILED``. This is a
consistency check of the costate walk (its events, jumps and end point agree with the model), not a
proof of optimality: unlike the rest-to-rest certificate (:mod:`optimal.rest_to_rest.certificate`,
which proves Pontryagin's conditions in floating point), it does not show that no other extremal is
better. That is cross-checked by the independent direct method (:mod:`optimal.vsa.direct`). The
module keeps its name (``certified_solution``) for the code that imports it.
"""

from __future__ import annotations

import math

import numpy as np

from envs.models.vsa import VariableStiffnessJoint
from optimal.vsa.result import ArcRecord, IndirectDiagnostics, PumpingSolution
from optimal.vsa.walk import ENERGY_LIMIT, Event, ExtremalWalk

__all__ = ["certified_solution", "energy_limit_message", "failed_solution"]

RESIMULATION_TOLERANCE = 1e-7
"""Largest relative difference between the walked and the re-simulated end state of a successful answer."""


def energy_limit_message(joint: VariableStiffnessJoint, blow_up: float) -> str:
    """Why no answer exists after ``blow_up`` (s): a finite-time blow-up, or a geometric growth past the limit."""
    passed = f"an extremal's energy passes {ENERGY_LIMIT:.0e} times the initial energy at t = {blow_up:.6g} s < T"
    exponents = {getattr(joint.soft, "exponent", None), getattr(joint.stiff, "exponent", None)}
    if None not in exponents and min(exponents) > 1:  # type: ignore[type-var]
        return (
            f"unbounded: {passed} (pumping a hardening spring blows up in finite time), "
            "so the stored energy has no maximum at T"
        )
    if exponents == {1}:
        return (
            f"out of range: {passed}. With linear springs the optimum exists at every T, but its energy grows "
            "geometrically (no finite-time blow-up); the solver does not follow extremals past that energy, "
            f"so it answers only for T <= {blow_up:.6g} s"
        )
    return f"out of range: {passed}; the solver does not follow extremals past that energy"


def failed_solution(walk: ExtremalWalk, final_time: float, message: str, nit: int = 0) -> PumpingSolution:
    """``success=False`` with ``message``, no schedule and no diagnostics."""
    return PumpingSolution.failure(
        joint=walk.profiles.joint,
        message=message,
        nit=nit,
        method="indirect",
        objective=walk.objective,
        final_time=final_time,
        initial_state=walk.initial_state,
    )


def _ratio(offset: float, slope: float) -> float:
    return offset / slope if slope != 0.0 else math.copysign(math.inf, offset)


def _arcs(walk: ExtremalWalk, psi: float, events: list[Event], time: float):  # type: ignore[no-untyped-def]
    """The arcs, switching times and control signs of the recorded extremal up to its end point at ``time``."""
    start = walk.start(np.array([psi]))
    switching_times: list[float] = []
    signs = [int(start.u[0])]
    arcs: list[ArcRecord] = []
    previous_time, previous_x = 0.0, float(start.x[0])
    energy, amplitude = float(start.energy[0]), float(start.amplitude[0])
    ratio = _ratio(float(start.offset[0]), float(start.slope[0]))
    control = signs[0]
    is_throw = walk.objective == "link_velocity"
    for event in events:
        end = min(event.time, time)
        if event.time >= time - 1e-15 * max(1.0, time):
            # the candidate end point lies on this segment (pumping: it is this event)
            end_x = event.normalised_before if not is_throw else math.nan
            arcs.append(ArcRecord(previous_time, time, control, energy, amplitude, previous_x, end_x, ratio))
            break
        arcs.append(ArcRecord(previous_time, end, control, energy, amplitude, previous_x, event.normalised_before, ratio))
        if event.control_after != event.control_before:
            switching_times.append(event.time)
            signs.append(int(event.control_after))
            control = signs[-1]
        previous_time, previous_x = event.time, event.normalised_after
        energy, amplitude, ratio = event.energy_after, event.amplitude_after, event.ratio_after
    else:
        arcs.append(ArcRecord(previous_time, time, control, energy, amplitude, previous_x, math.nan, ratio))
    return start, arcs, switching_times, signs


def certified_solution(  # type: ignore[no-untyped-def]
    walk: ExtremalWalk, final_time: float, psi: float, label: int, time: float, count: int, nit: int
) -> PumpingSolution:
    """The extremal ``psi`` ending at candidate ``label`` (at ``time``), with its arcs and its consistency check."""
    candidates, events = walk.run(np.array([psi]), final_time * 2.0 + 1.0, stop_label=np.array([float(label)]), record=True)
    start, arcs, switching_times, signs = _arcs(walk, psi, events, time)
    hit = np.nonzero(candidates.label[:, 0] == label)[0]
    walk_state = np.array([candidates.deflection[hit[0], 0], candidates.rate[hit[0], 0]]) if hit.size else np.full(2, np.nan)
    solution_signs = tuple(signs)
    switches = tuple(t for t in switching_times if 0.0 < t < final_time)
    if len(switches) != len(switching_times):
        solution_signs = solution_signs[: len(switches) + 1]
    # the consistency check: re-simulate the schedule with the shared model
    joint = walk.profiles.joint
    state = np.asarray(walk.initial_state, dtype=np.float64)
    edges = (0.0, *switches, final_time)
    for sign, low, high in zip(solution_signs, edges[:-1], edges[1:], strict=True):
        state = joint.propagate(state, float(sign), high - low)
    residual = float(np.max(np.abs(state - walk_state)) / max(float(np.max(np.abs(walk_state))), 1e-300))
    time_residual = abs(time - final_time)
    success = bool(
        np.all(np.isfinite(walk_state)) and residual < RESIMULATION_TOLERANCE and time_residual < 1e-9 * max(1.0, final_time)
    )
    message = (
        f"optimum among {count} candidate(s): zero number {label} of "
        + ("lambda_2" if walk.objective == "deflection" else "dlambda_2/dt")
        + f" at T; re-simulated with the shared model to {residual:.1e}"
    )
    if not success:
        message = "FAILED: " + message + f" (time residual {time_residual:.1e} s)"
    diagnostics = IndirectDiagnostics(
        costate_angle=psi,
        initial_ratio=_ratio(float(start.offset[0]), float(start.slope[0])),
        slope_sign=int(np.sign(float(start.slope[0]))),
        candidate_label=label,
        candidates=count,
        resimulation_residual=residual,
        time_residual=time_residual,
        arcs=tuple(arcs),
    )
    return PumpingSolution.from_final_state(
        joint=joint,
        final_state=state,
        control_signs=solution_signs,
        success=success,
        message=message,
        nit=nit,
        method="indirect",
        objective=walk.objective,
        final_time=final_time,
        initial_state=walk.initial_state,
        switching_times=switches,
        diagnostics=diagnostics,
    )
