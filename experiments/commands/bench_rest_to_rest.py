"""``ejgym bench rest-to-rest``: the certified semi-analytic solver beside the direct method (LP), in one run."""

from __future__ import annotations

import argparse
import json
import statistics
import time
from datetime import UTC, datetime
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401 (registers the ids)
from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import PRESETS, make_rest_to_rest_task
from experiments.commands.arguments import SEED_MAX, integer, real
from experiments.machine import machine_info
from optimal.rest_to_rest import RestToRestFeedback, RestToRestProblem, solve_discrete_rest_to_rest, solve_rest_to_rest

PARENT = "bench"
"""Below ``ejgym bench`` (:mod:`experiments.cli` finds it here)."""

DESCRIPTION = (
    "Median wall-clock time of a certified solve of the paper's cases A, B, C (seed 000, Sect. V) measured side by "
    "side with the direct method (the LP of optimal.rest_to_rest.discrete on a fine grid with a tight goal box), their ratio "
    "and the accuracy of each. With --convergence, also the table of N* dt against t_f* for "
    "the env's goal box as dt and the tolerance shrink."
)
CONVERGENCE_DTS = (0.05, 0.02, 0.01, 0.005)
CONVERGENCE_TOLERANCES = (0.01, 0.001)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``rest-to-rest`` under ``ejgym bench``."""
    parser = subparsers.add_parser(
        "rest-to-rest", help="speed and accuracy of the rest-to-rest solvers", description=DESCRIPTION
    )
    parser.add_argument(
        "--repeats",
        type=integer(1, 100_000),
        default=50,
        help="timed solves per case for the semi-analytic solver (default 50)",
    )
    parser.add_argument("--lp-repeats", type=integer(1, 1000), default=3, help="timed solves per case for the LP (default 3)")
    parser.add_argument(
        "--lp-dt", type=real(0.0, low_open=True), default=0.01, help="step of the LP direct method in s (default 0.01)"
    )
    parser.add_argument(
        "--lp-tolerance",
        type=real(0.0, 1.0, low_open=True, high_open=True),
        default=1e-4,
        help="goal-box tolerance of the LP (default 1e-4)",
    )
    parser.add_argument("--convergence", action="store_true", help="also print the N* dt -> t_f* table")
    parser.add_argument(
        "--sweep",
        type=integer(0, 1_000_000),
        default=0,
        help="also solve this many random joints (m, b, k over three decades, d from 0 to 1e3, |r_f| from 1e-3 to 1e3) "
        "and count failures and structures",
    )
    parser.add_argument("--seed", type=integer(0, SEED_MAX), default=0, help="seed of the random sweep (default 0)")
    parser.add_argument(
        "--feedback",
        action="store_true",
        help=(
            "also time the optimal feedback (N*(x) re-solved at every decision) over an episode of case A at dt 0.05, "
            "nominal and under force noise 0.1"
        ),
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def _timed(function, repeats: int) -> tuple[Any, list[float]]:  # type: ignore[no-untyped-def]
    times = []
    result = None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return result, times


def _sweep(count: int, seed: int) -> dict[str, Any]:
    """Solve ``count`` random joints; every answer must be certified with residual <= 1e-9."""
    rng = np.random.default_rng(seed)
    times, structures, failures = [], {}, []
    for _ in range(count):
        m, b, k = 10 ** rng.uniform(-1.5, 1.5, 3)
        d = 0.0 if rng.random() < 0.2 else float(10 ** rng.uniform(-3, 3))
        u_max = float(10 ** rng.uniform(-1, 1))
        target = float(10 ** rng.uniform(-3, 3) * (1 if rng.random() < 0.7 else -1))
        joint = ViscoElasticJoint(m=float(m), b=float(b), k=float(k), d=d, u_max=u_max)
        solution = solve_rest_to_rest(RestToRestProblem(joint, target))
        times.append(solution.solve_time)
        certificate = solution.diagnostics
        if solution.success and certificate.certified and certificate.residual <= 1e-9:
            key = f"{certificate.switching_times.size} ({certificate.structure})"
            structures[key] = structures.get(key, 0) + 1
        else:
            failures.append({"joint": repr(joint), "target": target, "message": solution.message})
    return {
        "examples": count,
        "failures": len(failures),
        "failed": failures,
        "structures": structures,
        "median_s": statistics.median(times),
        "max_s": max(times),
    }


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print it."""
    if args.repeats < 1 or args.lp_repeats < 1 or args.sweep < 0:
        raise ValueError("repeats and lp-repeats must be >= 1, sweep >= 0")
    out = measure(args)
    if args.json:
        print(json.dumps(out))
    else:
        _print_text(out, args)
    return 0


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """The JSON object of the run: date, machine, the cases and whichever of sweep, feedback, convergence asked for."""
    cases = {case: _case(case, args) for case in sorted(PRESETS)}
    out: dict[str, Any] = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "cases": cases,
    }
    if args.sweep > 0:
        out["sweep"] = _sweep(args.sweep, args.seed)
    if args.feedback:
        out["feedback"] = benchmark_nominal_episode("A", 0.05)
        # after a disturbance the previous decision's bound is lost: the search that the dual bounds speed up
        out["feedback_force_noise_0.1"] = benchmark_episode("A", 0.05, seed=0, force_noise=0.1)
    if args.convergence:
        out["convergence"] = _convergence()
    return out


def _case(case: str, args: argparse.Namespace) -> dict[str, Any]:
    """One preset: the certified solve and the LP timed side by side, their accuracy and the ratio of their medians."""
    task = make_rest_to_rest_task(case)
    problem = RestToRestProblem(task.joint, task.target)
    solve_rest_to_rest(problem)  # warm-up (imports, caches)
    solution, times = _timed(lambda problem=problem: solve_rest_to_rest(problem), args.repeats)
    try:
        lp_task = make_rest_to_rest_task(case, dt=args.lp_dt, tolerance=args.lp_tolerance)
        lp_problem = RestToRestProblem(lp_task.joint, lp_task.target, lp_task.discretisation())
        discrete, lp_times = _timed(lambda lp_problem=lp_problem: solve_discrete_rest_to_rest(lp_problem), args.lp_repeats)
    except ValueError as error:
        raise ValueError(f"--lp-dt {args.lp_dt:g} with --lp-tolerance {args.lp_tolerance:g} (case {case}): {error}") from None
    solver_median, lp_median = statistics.median(times), statistics.median(lp_times)
    return {
        "semi_analytic": {
            "median_s": solver_median,
            "min_s": min(times),
            "final_time": solution.final_time,
            "alpha": solution.diagnostics.alpha,
            "beta": solution.diagnostics.beta,
            "certified": solution.diagnostics.certified,
            "residual": solution.diagnostics.residual,
            "certificate_margin": solution.diagnostics.certificate_margin,
        },
        "lp": {
            "median_s": lp_median,
            "dt": args.lp_dt,
            "tolerance": args.lp_tolerance,
            "steps": discrete.diagnostics.steps,
            "final_time": discrete.final_time,
            "error_vs_certified_s": discrete.final_time - solution.final_time,
            "error_in_steps": (discrete.final_time - solution.final_time) / args.lp_dt,
            "linear_programs": discrete.nit,
        },
        "lp_over_semi_analytic": lp_median / solver_median,
    }


def _convergence() -> list[dict[str, Any]]:
    """N* dt of the LP against the certified t_f* of each case, over CONVERGENCE_TOLERANCES x CONVERGENCE_DTS."""
    table = []
    for case in sorted(PRESETS):
        task = make_rest_to_rest_task(case)
        continuous = solve_rest_to_rest(RestToRestProblem(task.joint, task.target)).final_time
        for tolerance in CONVERGENCE_TOLERANCES:
            for dt in CONVERGENCE_DTS:
                grid_task = make_rest_to_rest_task(case, dt=dt, tolerance=tolerance)
                discrete = solve_discrete_rest_to_rest(
                    RestToRestProblem(grid_task.joint, grid_task.target, grid_task.discretisation())
                )
                table.append(
                    {
                        "case": case,
                        "tolerance": tolerance,
                        "dt": dt,
                        "steps": discrete.diagnostics.steps,
                        "discrete_final_time": discrete.final_time,
                        "continuous_final_time": continuous,
                        "difference_s": discrete.final_time - continuous,
                        "difference_in_steps": (discrete.final_time - continuous) / dt,
                        "success": discrete.success,
                    }
                )
    return table


def _print_text(out: dict[str, Any], args: argparse.Namespace) -> None:
    """The text form of :func:`measure`'s object: the cases table, then sweep, feedback and convergence if present."""
    print(f"ejgym bench rest-to-rest  {out['date']}  {out['machine']['platform']}  load {out['machine']['load_average']}")
    print(f"{'case':<5}{'t_f* [s]':>14}{'solve [ms]':>12}{'LP [ms]':>10}{'ratio':>8}{'LP N* dt - t_f*':>18}")
    for case, row in out["cases"].items():
        semi, lp = row["semi_analytic"], row["lp"]
        print(
            f"{case:<5}{semi['final_time']:>14.9f}{semi['median_s'] * 1e3:>12.2f}{lp['median_s'] * 1e3:>10.1f}"
            f"{row['lp_over_semi_analytic']:>8.0f}{lp['error_vs_certified_s']:>+13.4f} s ({lp['error_in_steps']:+.2f} dt)"
        )
    if "sweep" in out:
        sweep = out["sweep"]
        print(
            f"random sweep (seed {args.seed}): {sweep['examples']} joints, {sweep['failures']} failures, median "
            f"{sweep['median_s'] * 1e3:.1f} ms, max {sweep['max_s']:.2f} s; structures {sweep['structures']}"
        )
    if "feedback" in out:
        _print_feedback(out["feedback"], out["feedback_force_noise_0.1"])
    if args.convergence:
        print(f"{'case':<5}{'tol':>7}{'dt':>7}{'N*':>6}{'N* dt':>9}{'N* dt - t_f*':>14}{'in dt':>8}")
        for row in out["convergence"]:
            print(
                f"{row['case']:<5}{row['tolerance']:>7g}{row['dt']:>7g}{row['steps']:>6}{row['discrete_final_time']:>9.3f}"
                f"{row['difference_s']:>+14.4f}{row['difference_in_steps']:>+8.2f}"
            )


def _print_feedback(fb: dict[str, float], noisy: dict[str, float]) -> None:
    print(
        f"optimal feedback, case A, dt 0.05: {fb['decisions']} decisions, arrived at step {fb['terminated_at_step']} "
        f"(N* {fb['steps_from_rest']:.0f}); per decision median {fb['median_s'] * 1e3:.1f} ms, max "
        f"{fb['max_s'] * 1e3:.1f} ms; episode {fb['total_s']:.2f} s"
    )
    print(
        f"  under force noise 0.1: {noisy['decisions']} decisions, arrived at step {noisy['terminated_at_step']}; per "
        f"decision median {noisy['median_s'] * 1e3:.1f} ms, max {noisy['max_s'] * 1e3:.1f} ms; episode "
        f"{noisy['total_s']:.2f} s; {noisy['linear_programs']} LPs, {noisy['skipped_by_dual_bounds']} horizons "
        "passed by dual bounds"
    )


def benchmark_nominal_episode(case: str = "A", dt: float = 0.05) -> dict[str, float]:
    """:func:`benchmark_episode` on the nominal episode of ``case`` (no disturbance)."""
    return benchmark_episode(case, dt)


def benchmark_episode(case: str = "A", dt: float = 0.05, seed: int = 0, **env_kwargs: object) -> dict[str, float]:
    """Run the LP feedback (:class:`optimal.rest_to_rest.RestToRestFeedback`) on one episode of ``case`` at ``dt``.

    ``env_kwargs`` go to the env (e.g. ``force_noise=0.1``).

    Returns the number of decisions, the step at which the env terminated (-1 if it did not), :math:`N^*`
    of the first decision, the median, maximum and total decision times in s, the LPs solved and the
    horizons the dual bounds passed without one.
    """
    env = gym.make(f"ViscoElasticRestToRest{case.upper()}-v0", dt=dt, **env_kwargs)
    env.reset(seed=seed)
    base = env.unwrapped
    problem = RestToRestProblem(base.episode_joint, base.episode_target, base.task.discretisation(base.episode_target))
    feedback = RestToRestFeedback(problem)
    state = base.state
    times, first_steps, terminated, count, lps, skipped = [], None, False, 0, 0, 0
    while not terminated:
        decision = feedback.decide(state)
        times.append(decision.solve_time)
        lps, skipped = lps + decision.nit, skipped + decision.skipped
        first_steps = decision.steps if first_steps is None else first_steps
        _, _, terminated, truncated, info = env.step(np.array([decision.action], dtype=np.float32))
        count += 1
        if truncated:
            break
        state = info["state"]
    env.close()
    return {
        "decisions": len(times),
        "terminated_at_step": count if terminated else -1,
        "steps_from_rest": float(first_steps or 0),
        "median_s": statistics.median(times),
        "max_s": max(times),
        "total_s": sum(times),
        "linear_programs": lps,
        "skipped_by_dual_bounds": skipped,
    }
