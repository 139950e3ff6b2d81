"""The sizing of the VSA presets' start regions (``ejgym bench starts``, issue 26, item 1).

A region is ``initial_angle_range = (-a, a)`` with ``initial_rate_range = (1 - b, 1 + b)``
(:data:`envs.VSA_RATE_SPREAD`, fixed), on the grid a = 0.1, 0.2, ... rad. The replayed sequence is the
optimum of the nominal episode (``open-loop``). The structure is the optimum's number of switchings, checked at
the four corners of the box and at its edge midpoints. The throwing problem (a :class:`VSAProblem`) shares it.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym

import envs
from agents.problems.base import Problem, StartSizing

STEP = 0.1
"""The grid's step: ``initial_angle_range = (-a, a)``, a = 0.1, 0.2, ... rad."""
RATE_SPREAD = envs.VSA_RATE_SPREAD
"""``b``, fixed (0.3 rad/s around the paper's 1 rad/s)."""


def region(size: float) -> dict[str, Any]:
    """The env keywords of the region of half-width ``size`` (a, in rad) around the nominal start."""
    return {"initial_angle_range": (-size, size), "initial_rate_range": (1.0 - RATE_SPREAD, 1.0 + RATE_SPREAD)}


def probes(size: float) -> list[tuple[float, ...]]:
    """Where the structure is checked: the box's corners and edge midpoints ``(phi, phi')``."""
    b = RATE_SPREAD
    return [(a, 1.0 + r) for a in (-size, 0.0, size) for r in (-b, 0.0, b) if (a, r) != (0.0, 0.0)]


def structure_at(problem: Problem, env_id: str, start: tuple[float, ...]) -> int | None:
    """The optimum's number of switchings from ``start = (phi, phi')``.

    ``None`` where there is no optimum (e.g. a hardening spring's energy unbounded before ``T``).
    """
    env = gym.make(env_id)
    env.reset(options={"initial_state": list(start)})
    try:
        return len(problem.optimum(problem.episode(env)).switching_times)
    except RuntimeError:  # no optimum from there
        return None
    finally:
        env.close()


def start_sizing(problem: Problem) -> StartSizing:
    """The VSA sizing, its structure computed by ``problem``."""
    return StartSizing(
        step=STEP,
        unit="rad",
        symbol="a",
        replay_policy="open-loop",
        nominal_start=(0.0, 1.0),
        region=region,
        probes=probes,
        structure_at=partial(structure_at, problem),
        grid=f"VSA a = {STEP:g}, {2 * STEP:g}, ... rad with b = {RATE_SPREAD:g}",
        rule={"vsa_angle_grid_rad": STEP, "vsa_rate_spread": RATE_SPREAD},
    )
