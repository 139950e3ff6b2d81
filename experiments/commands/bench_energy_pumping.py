"""``ejgym bench energy-pumping``: speed of the indirect VSA solver beside the direct method, in one run."""

from __future__ import annotations

import argparse
import json
import time
from datetime import UTC, datetime
from typing import Any

import numpy as np

from envs.models.numerics import whole_steps
from experiments.commands.arguments import integer
from experiments.commands.solve_energy_pumping import MAX_CURVE_POINTS
from experiments.machine import machine_info
from optimal.vsa import IndirectSolver, PumpingProblem, preset_joint, solve_indirect, solve_pumping
from optimal.vsa.feedback import FeedbackPolicy

PARENT = "bench"
"""Below ``ejgym bench`` (:mod:`experiments.cli` finds it here)."""

DESCRIPTION = (
    "Time the indirect solver of seed 001 (optimal.vsa) for the presets of Sect. 4.4 beside the direct method "
    "(optimal.vsa.direct) in one run: the median time of one solve over final times spread on (0, 4] s (target "
    "<= 50 ms), a whole Fig. 6 curve of 200 final times per spring (target <= 10 s), and the direct method's median "
    "on a few of the same final times with the largest relative difference of the optima; with --feedback, the "
    "cost per decision of the re-solving feedback over one episode (and the same episode with reuse along the last "
    "optimum: its solves and time). Prints JSON."
)

SOLVE_TARGET_S = 0.050
CURVE_TARGET_S = 10.0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``energy-pumping`` under ``ejgym bench``."""
    parser = subparsers.add_parser("energy-pumping", help="speed of the VSA solvers (seed 001)", description=DESCRIPTION)
    parser.add_argument("--springs", nargs="+", choices=["linear", "cubic"], default=["linear", "cubic"])
    parser.add_argument("--task", choices=["deflection", "link-velocity"], default="deflection", help="objective")
    parser.add_argument(
        "--solves", type=integer(1, MAX_CURVE_POINTS), default=20, help="final times for the single-solve median (default 20)"
    )
    parser.add_argument(
        "--curve-points",
        dest="curve_points",
        type=integer(1, MAX_CURVE_POINTS),
        default=200,
        help=f"final times of the curve (1 to {MAX_CURVE_POINTS})",
    )
    parser.add_argument(
        "--direct-solves", dest="direct_solves", type=integer(0, 1000), default=3, help="direct solves per spring (0 to 1000)"
    )
    parser.add_argument(
        "--feedback",
        action="store_true",
        help="also run one episode (T = 2 s, dt = 0.01 s) of the re-solving feedback of optimal.vsa.feedback per spring: "
        "its cost per decision (median, max) and |phi(T)| against the open-loop optimum",
    )
    parser.add_argument("--json", action="store_true", help="print JSON (the default output is JSON too, indented)")
    parser.set_defaults(handler=run)


def bench_spring(spring: str, objective: str, solves: int, curve_points: int, direct_solves: int) -> dict[str, Any]:
    """Measurements for one preset (see :data:`DESCRIPTION`)."""
    joint = preset_joint(spring)
    solve_times = np.linspace(4.0 / solves, 4.0, solves)
    solve_indirect(PumpingProblem(joint, 1.0, objective=objective))  # warm-up (imports, tables)
    durations, values = [], []
    for final_time in solve_times:
        start = time.perf_counter()
        solution = solve_indirect(PumpingProblem(joint, float(final_time), objective=objective))
        durations.append(time.perf_counter() - start)
        values.append(solution.objective_value if solution.success else float("nan"))
    grid = np.linspace(0.02, 4.0, curve_points)
    start = time.perf_counter()
    curve = IndirectSolver(joint, objective=objective).curve(grid)
    curve_time = time.perf_counter() - start
    picks = np.linspace(0, solves - 1, direct_solves).round().astype(int) if direct_solves > 0 else np.array([], int)
    direct_durations, differences = [], []
    for index in picks:
        start = time.perf_counter()
        direct = solve_pumping(PumpingProblem(joint, float(solve_times[index]), objective=objective), method="direct")
        direct_durations.append(time.perf_counter() - start)
        differences.append((direct.objective_value - values[index]) / values[index])
    median = float(np.median(durations))
    direct_median = float(np.median(direct_durations)) if direct_durations else None
    return {
        "indirect_solve_median_s": median,
        "indirect_solve_max_s": float(np.max(durations)),
        "indirect_solves": len(durations),
        "indirect_solve_success": bool(np.all(np.isfinite(values))),
        "curve_points": curve_points,
        "curve_s": curve_time,
        "curve_success": bool(np.all(curve.success)),
        "direct_solve_median_s": direct_median,
        "direct_final_times": [float(solve_times[i]) for i in picks],
        "direct_minus_indirect_relative": [float(d) for d in differences],
        "speedup_indirect_over_direct": (direct_median / median) if direct_median else None,
        "meets_solve_target": median <= SOLVE_TARGET_S,
        "meets_curve_target": curve_time <= CURVE_TARGET_S,
    }


def bench_feedback(spring: str, objective: str, final_time: float = 2.0, dt: float = 0.01) -> dict[str, Any]:
    """One episode of :class:`optimal.vsa.feedback.FeedbackPolicy` on the shared model, from the nominal start."""
    joint = preset_joint(spring)
    optimum = solve_indirect(PumpingProblem(joint, final_time, objective=objective))
    steps = whole_steps(final_time, dt)

    def episode(reuse: bool) -> tuple[FeedbackPolicy, float]:
        policy = FeedbackPolicy(joint, final_time, objective, reuse=reuse)  # type: ignore[arg-type]
        state = np.asarray(optimum.initial_state, dtype=np.float64)
        for step in range(steps):
            state = joint.propagate(state, float(policy(state, step * dt, dt)[0]), dt)
        achieved = abs(float(state[0])) if objective == "deflection" else abs(float(state[1]))
        return policy, achieved / optimum.objective_value

    policy, score = episode(reuse=False)  # a solve at every decision: the cost of one solve
    reusing, reused_score = episode(reuse=True)
    median, largest = policy.cost_per_decision()
    return {
        "final_time": final_time,
        "dt": dt,
        "decisions": policy.solves,
        "decision_median_s": median,
        "decision_max_s": largest,
        "episode_s": float(np.sum(policy.decision_seconds)),
        "score_against_open_loop_optimum": score,
        "reuse": {
            "solves": reusing.solves,
            "reused": reusing.reused,
            "episode_s": float(np.sum(reusing.decision_seconds)),
            "score_against_open_loop_optimum": reused_score,
        },
    }


def run(args: argparse.Namespace) -> int:
    """Measure and print JSON; exit status 0 (a benchmark reports, it does not judge)."""
    if args.solves < 1 or args.curve_points < 1 or args.direct_solves < 0:
        raise ValueError("--solves and --curve-points must be >= 1 and --direct-solves >= 0")
    objective = "deflection" if args.task == "deflection" else "link_velocity"
    out: dict[str, Any] = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "task": args.task,
        "targets": {"solve_median_s": SOLVE_TARGET_S, "curve_s": CURVE_TARGET_S},
    }
    for spring in args.springs:
        out[spring] = bench_spring(spring, objective, args.solves, args.curve_points, args.direct_solves)
        if args.feedback:
            out[spring]["feedback"] = bench_feedback(spring, objective)
    print(json.dumps(out) if args.json else json.dumps(out, indent=2))
    return 0
