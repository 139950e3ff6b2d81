"""``ejgym solve rest-to-rest``: the certified time-optimal motion of seed 000 (and the env's discrete optimum)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from envs.rest_to_rest_task import DEFAULT_TOLERANCE, PRESETS, make_rest_to_rest_task
from optimal.rest_to_rest import RestToRestProblem, solve_discrete_rest_to_rest, solve_rest_to_rest

DESCRIPTION = (
    "Solve the time-optimal rest-to-rest motion of the two-mass visco-elastic joint (seed 000) and prove it with "
    "the Pontryagin certificate. Parameters default to case A of Sect. V; --case selects a preset and explicit "
    "parameters override it. With --dt, also the least number of environment steps to the env's goal box (LP)."
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``rest-to-rest`` under ``ejgym solve``."""
    parser = subparsers.add_parser(
        "rest-to-rest", help="certified time-optimal rest-to-rest motion (seed 000)", description=DESCRIPTION
    )
    parser.add_argument("--case", choices=sorted(PRESETS), type=str.upper, help="preset of Sect. V of seed 000 (default A)")
    parser.add_argument("--m", type=float, help="link mass m in kg (> 0)")
    parser.add_argument("--b", type=float, help="motor mass b in kg (> 0)")
    parser.add_argument("--k", type=float, help="joint stiffness k in N/m (> 0)")
    parser.add_argument("--d", type=float, help="joint damping d in N s/m (>= 0)")
    parser.add_argument("--u-max", dest="u_max", type=float, default=1.0, help="force bound u_max in N (> 0, default 1)")
    parser.add_argument("--rf", type=float, help="displacement r_f in m (nonzero; default 10)")
    parser.add_argument("--dt", type=float, help="also compute the discrete-time optimum N* of the env at this step (s)")
    parser.add_argument(
        "--tolerance", type=float, default=DEFAULT_TOLERANCE, help=f"goal-box tolerance for --dt (default {DEFAULT_TOLERANCE})"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def run(args: argparse.Namespace) -> int:
    """Solve, print the answer; exit status 0 if certified, 1 if not."""
    task = make_rest_to_rest_task(
        args.case, m=args.m, b=args.b, k=args.k, d=args.d, u_max=args.u_max, target=args.rf,
        dt=args.dt if args.dt is not None else 0.05, tolerance=args.tolerance,
    )  # fmt: skip
    joint = task.joint
    solution = solve_rest_to_rest(RestToRestProblem(joint, task.target))
    out: dict[str, Any] = {
        "parameters": {"m": joint.m, "b": joint.b, "k": joint.k, "d": joint.d, "u_max": joint.u_max, "rf": task.target},
        "eigenvalue_case": joint.eigenvalue_case,
        "final_time": solution.final_time,
        "switching_times": solution.switching_times.tolist(),
        "control_signs": solution.control_signs.tolist(),
        "alpha": solution.alpha,
        "beta": solution.beta,
        "structure": solution.structure,
        "certified": solution.certified,
        "certificate_margin": _finite(solution.certificate_margin),
        "hamiltonian": _finite(solution.hamiltonian),
        "costate": solution.costate.tolist(),
        "residual": solution.residual,
        "rigid_body_time": joint.rigid_body_time(task.target),
        "success": solution.success,
        "message": solution.message,
        "nit": solution.nit,
        "solve_time_s": solution.solve_time,
    }
    if args.dt is not None:
        discrete = solve_discrete_rest_to_rest(RestToRestProblem(joint, task.target, task.discretisation()))
        out.update(
            {
                "dt": task.dt,
                "tolerance": args.tolerance,
                "discrete_steps": discrete.steps if discrete.success else None,
                "discrete_final_time": _finite(discrete.final_time) if discrete.success else None,
                "discrete_success": discrete.success,
                "discrete_message": discrete.message,
            }
        )
    if args.json:
        print(json.dumps(out))
    else:
        parameters = f"m={joint.m:g} b={joint.b:g} k={joint.k:g} d={joint.d:g} u_max={joint.u_max:g}"
        print(f"visco-elastic joint {parameters} ({joint.eigenvalue_case})")
        print(f"  r_f = {task.target:g} m: t_f* = {solution.final_time:.9f} s (rigid body {out['rigid_body_time']:.6g} s)")
        print(f"  structure: {solution.structure}, controls {' '.join(f'{u:+.0f}' for u in solution.control_signs)}")
        print(f"  switching times [s]: {', '.join(f'{t:.9f}' for t in solution.switching_times)}")
        if solution.alpha is not None:
            print(f"  alpha* = {solution.alpha:.9f}, beta* = {solution.beta:.9f}")
        print(
            f"  certified: {solution.certified} (margin {solution.certificate_margin:.3g}, residual {solution.residual:.2e})"
        )
        print(f"  {solution.message}")
        if args.dt is not None:
            print(f"  env optimum at dt={task.dt:g} s, tolerance {args.tolerance:g}: {out['discrete_message']}")
    return 0 if solution.success and (args.dt is None or out["discrete_success"]) else 1
