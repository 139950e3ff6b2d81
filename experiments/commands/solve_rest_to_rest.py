"""``ejgym solve rest-to-rest``: the certified time-optimal motion of seed 000 (and the env's discrete optimum)."""

from __future__ import annotations

import argparse
import json
import math
import warnings
from typing import Any

import numpy as np

from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import (
    DEFAULT_TIME_LIMIT_FACTOR,
    DEFAULT_TOLERANCE,
    PRESETS,
    RestToRestTask,
    make_rest_to_rest_task,
)
from experiments.commands.arguments import positive_interval, real
from optimal.rest_to_rest import RestToRestProblem, RestToRestSolution, solve_discrete_rest_to_rest, solve_rest_to_rest
from optimal.rest_to_rest.discrete import MAX_LP_STEPS
from optimal.rest_to_rest.limits import check_solvable

PARENT = "solve"
"""Below ``ejgym solve`` (:mod:`experiments.cli` finds it here)."""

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
    positive = real(0.0, low_open=True)
    parser.add_argument("--m", type=positive, help="link mass m in kg (> 0)")
    parser.add_argument("--b", type=positive, help="motor mass b in kg (> 0)")
    parser.add_argument("--k", type=positive, help="joint stiffness k in N/m (> 0)")
    parser.add_argument("--d", type=real(0.0), help="joint damping d in N s/m (>= 0)")
    parser.add_argument("--u-max", dest="u_max", type=positive, default=1.0, help="force bound u_max in N (> 0, default 1)")
    parser.add_argument("--rf", type=real(nonzero=True), help="displacement r_f in m (nonzero; default 10)")
    parser.add_argument(
        "--dt",
        type=positive,
        help="also compute the discrete-time optimum N* of the env at this step (s; at most the env's time limit, "
        f"{DEFAULT_TIME_LIMIT_FACTOR:g} rigid-body times, and at least 1/{MAX_LP_STEPS} of it)",
    )
    parser.add_argument(
        "--tolerance",
        type=real(0.0, 1.0, low_open=True, high_open=True),
        help=f"goal-box tolerance for --dt, in (0, 1) (default {DEFAULT_TOLERANCE})",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


_JOINT_FLAGS = {"m": "--m", "b": "--b", "k": "--k", "d": "--d", "u_max": "--u-max", "target": "--rf"}


def _solvable(values: dict[str, float]) -> bool:
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            check_solvable(ViscoElasticJoint(**{n: v for n, v in values.items() if n != "target"}), values["target"])
    except (ValueError, OverflowError, ZeroDivisionError):
        return False
    return True


def joint_and_target(args: argparse.Namespace) -> tuple[ViscoElasticJoint, float]:
    """The joint and r_f of the command line (explicit flags override the case), refused by flag if unsolvable."""
    preset = PRESETS[args.case or "A"]
    given = {"m": args.m, "b": args.b, "k": args.k, "d": args.d, "u_max": args.u_max, "target": args.rf}
    values = {name: preset.get(name, 1.0) if value is None else float(value) for name, value in given.items()}
    if _solvable(values):
        return ViscoElasticJoint(**{n: v for n, v in values.items() if n != "target"}), values["target"]
    # Double precision bounds what can be solved (optimal.rest_to_rest.limits); name the flags whose change helps.
    remedies = []
    for name, flag in _JOINT_FLAGS.items():
        if given[name] is None and name != "u_max":
            continue
        sign = -1.0 if values[name] < 0 else 1.0
        interval = positive_interval(lambda x, name=name, sign=sign: _solvable({**values, name: sign * x}), abs(values[name]))
        if interval is not None:
            what = "|--rf|" if name == "target" else flag
            left = "[" if name == "d" else "("  # only d may be 0
            right = ")" if math.isinf(interval[1]) else "]"
            remedies.append(f"{what} in {left}{interval[0]:.3g}, {interval[1]:.3g}{right}")
    shown = ", ".join(f"{_JOINT_FLAGS[n]} {v:g}" for n, v in values.items())
    advice = " or ".join(remedies) if remedies else "no single flag can be changed to fix it"
    raise ValueError(
        f"{shown}: beyond what double precision can solve (the switching times are not resolved); "
        f"with the others as given: {advice}"
    )


def run(args: argparse.Namespace) -> int:
    """Solve, print the answer; exit status 0 if certified, 1 if not."""
    if args.tolerance is not None and args.dt is None:
        raise ValueError("--tolerance sets the goal box of the discrete optimum: it needs --dt")
    joint, target = joint_and_target(args)
    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    task = None if args.dt is None else discrete_task(args, joint, target, tolerance)
    solution = solve_rest_to_rest(RestToRestProblem(joint, target))
    out = solution_json(joint, target, solution)
    if task is not None:
        discrete = solve_discrete_rest_to_rest(RestToRestProblem(joint, target, task.discretisation()))
        out.update(
            {
                "dt": task.dt,
                "tolerance": tolerance,
                "discrete_steps": discrete.diagnostics.steps if discrete.success else None,
                "discrete_final_time": _finite(discrete.final_time) if discrete.success else None,
                "discrete_success": discrete.success,
                "discrete_message": discrete.message,
            }
        )
    if args.json:
        print(json.dumps(out))
    else:
        _print_solution(joint, target, solution, out)
    return 0 if solution.success and (args.dt is None or out["discrete_success"]) else 1


def discrete_task(args: argparse.Namespace, joint: ViscoElasticJoint, target: float, tolerance: float) -> RestToRestTask:
    """The env's task at ``--dt`` for the discrete optimum, refused by flag if ``--dt`` is outside what the LP covers."""
    time_limit = DEFAULT_TIME_LIMIT_FACTOR * joint.rigid_body_time(target)
    low, high = time_limit / MAX_LP_STEPS, time_limit
    if not low <= args.dt <= high:
        raise ValueError(
            f"--dt must lie in [{low:.3g}, {high:.3g}] s here (at most the time limit, {DEFAULT_TIME_LIMIT_FACTOR:g} "
            f"rigid-body times, and at most {MAX_LP_STEPS} steps of the LP), got {args.dt:g}"
        )
    try:
        return make_rest_to_rest_task(
            args.case, m=joint.m, b=joint.b, k=joint.k, d=joint.d, u_max=joint.u_max, target=target,
            dt=args.dt, tolerance=tolerance,
        )  # fmt: skip
    except ValueError as error:
        raise ValueError(f"--dt {args.dt:g} with --tolerance {tolerance:g}: {error}") from None


def solution_json(joint: ViscoElasticJoint, target: float, solution: RestToRestSolution) -> dict[str, Any]:
    """The continuous-time part of the JSON object: the parameters and the certified solution."""
    certificate = solution.diagnostics
    return {
        "parameters": {**joint.parameters(), "rf": target},
        "eigenvalue_case": joint.eigenvalue_case,
        "final_time": solution.final_time,
        "switching_times": certificate.switching_times.tolist(),
        "control_signs": certificate.control_signs.tolist(),
        "alpha": certificate.alpha,
        "beta": certificate.beta,
        "structure": certificate.structure,
        "certified": certificate.certified,
        "certificate_margin": _finite(certificate.certificate_margin),
        "hamiltonian": _finite(certificate.hamiltonian),
        "costate": certificate.costate.tolist(),
        "residual": certificate.residual,
        "rigid_body_time": joint.rigid_body_time(target),
        "success": solution.success,
        "message": solution.message,
        "nit": solution.nit,
        "solve_time_s": solution.solve_time,
    }


def _print_solution(joint: ViscoElasticJoint, target: float, solution: RestToRestSolution, out: dict[str, Any]) -> None:
    certificate = solution.diagnostics
    parameters = f"m={joint.m:g} b={joint.b:g} k={joint.k:g} d={joint.d:g} u_max={joint.u_max:g}"
    print(f"visco-elastic joint {parameters} ({joint.eigenvalue_case})")
    print(f"  r_f = {target:g} m: t_f* = {solution.final_time:.9f} s (rigid body {out['rigid_body_time']:.6g} s)")
    print(f"  structure: {certificate.structure}, controls {' '.join(f'{u:+.0f}' for u in certificate.control_signs)}")
    print(f"  switching times [s]: {', '.join(f'{t:.9f}' for t in certificate.switching_times)}")
    if certificate.alpha is not None:
        print(f"  alpha* = {certificate.alpha:.9f}, beta* = {certificate.beta:.9f}")
    margin, residual = certificate.certificate_margin, certificate.residual
    print(f"  certified: {certificate.certified} (margin {margin:.3g}, residual {residual:.2e})")
    print(f"  {solution.message}")
    if "dt" in out:
        print(f"  env optimum at dt={out['dt']:g} s, tolerance {out['tolerance']:g}: {out['discrete_message']}")
