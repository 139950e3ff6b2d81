"""The sizing of the rest-to-rest presets' start regions (``ejgym bench starts``, issue 26, item 1).

A region is ``start_range = (-delta, delta)``: r(0) uniform in it, at rest and undeformed, on the grid
delta = 0.05, 0.10, ... m. The replayed sequence is the LP's optimum of the nominal episode (``lp-open-loop``).
The structure is the certified continuous optimum's (its structure and number of switchings); a start at rest
at ``r0`` is the target ``r_f - r0`` from the origin, so the region keeps it if the targets ``r_f - delta`` and
``r_f + delta`` do.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym

from agents.problems.base import Problem, StartSizing

STEP = 0.05
"""The grid's step: ``start_range = (-delta, delta)``, delta = 0.05, 0.10, ... m."""


def region(size: float) -> dict[str, Any]:
    """The env keywords of the region of half-width ``size`` (delta, in m) around the nominal start."""
    return {"start_range": (-size, size)}


def probes(size: float) -> list[tuple[float, ...]]:
    """Where the structure is checked: ``r0 = +delta`` and ``-delta`` (the targets ``r_f - delta``, ``r_f + delta``)."""
    return [(size,), (-size,)]


def structure_at(problem: Problem, env_id: str, start: tuple[float, ...]) -> tuple[str, int] | None:
    """``(structure, switchings)`` of the certified optimum from rest at ``r0 = start[0]``; ``None``: not certified."""
    env = gym.make(env_id)
    env.reset(options={"initial_decoupled_state": [start[0], 0.0, 0.0, 0.0]})
    optimum = problem.optimum(problem.episode(env))
    env.close()
    if not optimum.certified:
        return None
    diagnostics = optimum.continuous.diagnostics
    return (str(diagnostics.structure), len(diagnostics.switching_times))


def start_sizing(problem: Problem) -> StartSizing:
    """The rest-to-rest sizing, its structure computed by ``problem``."""
    return StartSizing(
        step=STEP,
        unit="m",
        symbol="delta",
        replay_policy="lp-open-loop",
        nominal_start=(0.0,),
        region=region,
        probes=probes,
        structure_at=partial(structure_at, problem),
        grid=f"rest-to-rest delta = {STEP:.2f}, {2 * STEP:.2f}, ... m",
        rule={"rest_to_rest_grid_m": STEP},
    )
