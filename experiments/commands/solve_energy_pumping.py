"""``ejgym solve energy-pumping``: the optimal stiffness switching of seed 001 (indirect method, re-simulated)."""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from envs.models.vsa import DEFAULT_INITIAL_STATE, SPRING_PRESETS, VariableStiffnessJoint, preset_joint
from experiments.commands.arguments import integer, path, real
from optimal.vsa import MAX_GRID_POINTS, METHODS, IndirectDiagnostics, IndirectSolver, PumpingProblem, solve_pumping
from optimal.vsa.costate import kernel_for
from optimal.vsa.result import PumpingCurve, PumpingSolution

PARENT = "solve"
"""Below ``ejgym solve`` (:mod:`experiments.cli` finds it here)."""

DESCRIPTION = (
    "Maximise the deflection |phi(T)| (the stored energy, seed 001 Sect. 4.4) or, with --task link-velocity, the link "
    "velocity |q'(T)| (throwing) of the variable-stiffness joint at a fixed final time, by the indirect method of "
    "seed 001 (costate along the deflection, eq. (23)-(40)); the answer is re-simulated with the shared model, "
    "a consistency check of the costate walk, not a proof of optimality (unlike the rest-to-rest certificate): "
    "--method direct is the independent cross-check. "
    "Presets: --spring linear (k = 2, 8 Nm/rad) or cubic (c = 4, 16 Nm/rad^3), M = 1 kg m^2, phi(0) = 0, "
    "phi'(0) = 1 rad/s. --curve FIRST:LAST:COUNT prints the optimum over a grid of final times (Fig. 6); "
    "--figure PATH draws that curve (with --curve) or, for one final time, the costate ratio r* along the optimal "
    "trajectory against the normalised deflection (Fig. 7). --method direct solves one final time by the "
    "independent direct method instead (switching times, multi-start)."
)

MAX_CURVE_POINTS = 100_000
"""Upper bound of COUNT in ``--curve`` (each final time adds its brackets to one batch of root finding)."""

_TASKS = {"deflection": "deflection", "link-velocity": "link_velocity"}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``energy-pumping`` under ``ejgym solve``."""
    parser = subparsers.add_parser(
        "energy-pumping", help="optimal stiffness switching of the VSA joint (seed 001)", description=DESCRIPTION
    )
    positive = real(0.0, low_open=True)
    parser.add_argument("--spring", choices=sorted(SPRING_PRESETS), default="linear", help="spring preset (default linear)")
    parser.add_argument("--k-soft", dest="k_soft", type=positive, help="soft constant: k (Nm/rad) or c (Nm/rad^3) for cubic")
    parser.add_argument(
        "--k-stiff", dest="k_stiff", type=positive, help="stiff constant: k (Nm/rad) or c (Nm/rad^3) for cubic"
    )
    parser.add_argument("--inertia", type=positive, default=1.0, help="link inertia M in kg m^2 (> 0, default 1)")
    phi0, dphi0 = DEFAULT_INITIAL_STATE
    parser.add_argument("--phi0", type=real(), default=phi0, help=f"initial deflection phi(0) in rad (default {phi0:g})")
    parser.add_argument(
        "--dphi0", type=real(), default=dphi0, help=f"initial deflection rate phi'(0) in rad/s (default {dphi0:g})"
    )
    parser.add_argument(
        "--final-time", dest="final_time", type=positive, default=2.0, help="final time T in s (> 0, default 2)"
    )
    parser.add_argument(
        "--task",
        choices=sorted(_TASKS),
        default="deflection",
        help="deflection: max |phi(T)| (stored energy); link-velocity: max |q'(T)| (throwing)",
    )
    parser.add_argument("--curve", metavar="FIRST:LAST:COUNT", help="solve on COUNT final times from FIRST to LAST s instead")
    parser.add_argument(
        "--grid-points",
        dest="grid_points",
        type=integer(16, MAX_GRID_POINTS),
        default=256,
        help=f"samples of the costate angle, in [16, {MAX_GRID_POINTS}] (default 256)",
    )
    parser.add_argument(
        "--method", choices=sorted(METHODS), default="indirect", help="solution method for one final time (default indirect)"
    )
    parser.add_argument(
        "--figure",
        metavar="PATH",
        type=path,
        help="draw Fig. 6 (with --curve) or Fig. 7 (one final time) to PATH (needs matplotlib)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def parse_curve(text: str) -> np.ndarray:
    """``FIRST:LAST:COUNT`` -> the final times (``0 < FIRST <= LAST``, ``COUNT >= 1``)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"--curve must be FIRST:LAST:COUNT (e.g. 0.02:4:200), got {text!r}")
    try:
        first, last, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError as error:
        raise ValueError(f"--curve must be FIRST:LAST:COUNT with numbers (e.g. 0.02:4:200), got {text!r}") from error
    if not (math.isfinite(first) and math.isfinite(last)) or not 0.0 < first <= last or not 1 <= count <= MAX_CURVE_POINTS:
        raise ValueError(f"--curve needs 0 < FIRST <= LAST and COUNT in [1, {MAX_CURVE_POINTS}], got {text!r}")
    if count == 1 and first != last:
        raise ValueError(f"--curve with COUNT = 1 needs FIRST = LAST, got {text!r}")
    return np.linspace(first, last, count)


def _number(value: float) -> float | None:
    return value if math.isfinite(value) else None


def run(args: argparse.Namespace) -> int:
    """Solve, print the answer; exit status 0 on success, 1 if the solver says it failed."""
    if args.figure is not None:
        check_figure_path(args.figure)
    joint = preset_joint(args.spring, args.k_soft, args.k_stiff, args.inertia)
    if args.curve is not None:
        return _run_curve(args, joint)
    return _run_one(args, joint)


def _parameters(args: argparse.Namespace, joint: VariableStiffnessJoint) -> dict[str, Any]:
    """The ``parameters`` entry of the JSON object: the joint as solved and the task."""
    return {
        "spring": args.spring,
        "k_soft": joint.soft.coefficient,  # type: ignore[attr-defined]
        "k_stiff": joint.stiff.coefficient,  # type: ignore[attr-defined]
        "inertia": joint.inertia,
        "phi0": args.phi0,
        "dphi0": args.dphi0,
        "task": args.task,
    }


def _run_curve(args: argparse.Namespace, joint: VariableStiffnessJoint) -> int:
    """``--curve``: the optimum over a grid of final times (Fig. 6); 0 if every final time was solved."""
    if args.method != "indirect":
        raise ValueError("--curve is solved by --method indirect only (one table of candidates for all final times)")
    objective = _TASKS[args.task]
    final_times = parse_curve(args.curve)
    start = time.perf_counter()
    curve = IndirectSolver(joint, (args.phi0, args.dphi0), objective, grid_points=args.grid_points).curve(final_times)
    elapsed = time.perf_counter() - start
    if args.figure is not None:
        draw_curve_figure(curve, args.figure, f"{args.spring} springs, {args.task}")
    key = "max_deflection" if objective == "deflection" else "max_link_velocity"
    if args.json:
        out: dict[str, Any] = {
            "parameters": _parameters(args, joint),
            "final_times": curve.final_times.tolist(),
            key: [_number(v) for v in curve.objective_values],
            "final_deflection": [_number(v) for v in curve.final_deflections],
            "final_rate": [_number(v) for v in curve.final_rates],
            "potential_energy_soft": [_number(v) for v in curve.potential_energy_soft],
            "potential_energy_stiff": [_number(v) for v in curve.potential_energy_stiff],
            "success": curve.success.tolist(),
            "solve_time_s": elapsed,
        }
        print(json.dumps(out))
    else:
        _print_curve(args, final_times, curve, key, elapsed)
    return 0 if bool(np.all(curve.success)) else 1


def _print_curve(args: argparse.Namespace, final_times: np.ndarray, curve: PumpingCurve, key: str, elapsed: float) -> None:
    unit = "rad" if _TASKS[args.task] == "deflection" else "rad/s"
    print(f"VSA {args.spring} joint, {args.task}: optimum over {final_times.size} final times ({elapsed:.2f} s)")
    print(f"  {'T [s]':>8}  {key + ' [' + unit + ']':>24}  {'V_soft [J]':>11}  {'V_stiff [J]':>11}")
    rows = zip(
        final_times, curve.success, curve.objective_values, curve.potential_energy_soft,
        curve.potential_energy_stiff, strict=True,
    )  # fmt: skip
    for final_time, solved, value, soft, stiff in rows:
        label = f"{final_time:8.4f}" if 1e-3 <= final_time < 1e4 else f"{final_time:8.3g}"
        if solved:
            print(f"  {label}  {value:24.12f}  {soft:11.6f}  {stiff:11.6f}")
        else:
            print(f"  {label}  {'no answer':>24}")
    if not np.all(curve.success):
        print(f"  {curve.message}")


def _run_one(args: argparse.Namespace, joint: VariableStiffnessJoint) -> int:
    """One final time by ``--method`` (with ``--figure``, Fig. 7 of the indirect answer); 0 on success."""
    try:
        problem = PumpingProblem(joint, args.final_time, (args.phi0, args.dphi0), _TASKS[args.task])  # validates T, state
    except ValueError as error:
        raise ValueError(f"--final-time {args.final_time:g}, --phi0 {args.phi0:g}, --dphi0 {args.dphi0:g}: {error}") from None
    if args.figure is not None and args.method != "indirect":
        raise ValueError("--figure for one final time draws the costate ratio of Fig. 7: it needs --method indirect")
    options = {"grid_points": args.grid_points} if args.method == "indirect" else {}
    start = time.perf_counter()
    solution = solve_pumping(problem, args.method, **options)
    elapsed = time.perf_counter() - start
    if args.figure is not None and solution.success:
        draw_ratio_figure(solution, joint, args.figure, f"{args.spring}, T = {problem.final_time:g} s")
    if args.json:
        print(json.dumps({"parameters": _parameters(args, joint), **solution.to_dict(), "solve_time_s": elapsed}))
    else:
        _print_solution(args, joint, solution, elapsed)
    return 0 if solution.success else 1


def _print_solution(
    args: argparse.Namespace, joint: VariableStiffnessJoint, solution: PumpingSolution, elapsed: float
) -> None:
    print(f"VSA {args.spring} joint (soft {joint.soft.name}, stiff {joint.stiff.name}, M = {joint.inertia:g}), {args.task}")
    if not solution.success:
        print(f"  T = {solution.final_time:g} s: no answer: {solution.message} ({elapsed * 1e3:.0f} ms)")
        return
    print(
        f"  T = {solution.final_time:g} s: |phi(T)| = {solution.max_deflection:.12f} rad, "
        f"phi'(T) = {solution.final_rate:.9f} rad/s"
    )
    print(
        f"  stored at phi(T): {solution.potential_energy_soft:.6f} J (soft profile), "
        f"{solution.potential_energy_stiff:.6f} J (stiff profile)"
    )
    print(f"  controls {' '.join(f'{u:+d}' for u in solution.control_signs)}")
    print(f"  switching times [s]: {', '.join(f'{t:.9f}' for t in solution.switching_times) or '(none)'}")
    print(f"  {solution.method}: {solution.message} ({elapsed * 1e3:.0f} ms)")
    if solution.method == "indirect":
        print(
            "  check: a consistency check of the costate walk (its schedule re-simulated with the model), not a proof "
            "of optimality; cross-check: --method direct"
        )


# ---------------------------------------------------------------------- figures (matplotlib imported when drawn)
def check_figure_path(name: str) -> None:
    """Refuse, before solving, a ``--figure`` that cannot be written: no such folder, a folder, an unknown format."""
    target = Path(name)
    if target.is_dir():
        raise ValueError(f"--figure must be a file name (e.g. fig.png), but {target} is a folder")
    if not target.parent.is_dir():
        raise ValueError(f"--figure: no folder {target.parent} to write {target.name} into (create it first)")
    _pyplot()
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if target.suffix and target.suffix[1:].lower() not in formats:
        raise ValueError(f"--figure must end in one of .{', .'.join(formats)}, got {target.name}")


def _save(figure: Any, name: str) -> None:
    try:
        figure.savefig(name, dpi=110)
    except OSError as error:
        raise ValueError(f"--figure: cannot write {name} ({error.strerror or error})") from None


def _pyplot():  # type: ignore[no-untyped-def]
    try:
        import matplotlib
    except ImportError as error:
        raise ValueError("--figure needs matplotlib (pip install elastic-joint-gym[experiments])") from error
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_curve_figure(curve: PumpingCurve, path: str, title: str) -> None:
    """Fig. 6 of seed 001: the optimal objective against the final time."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(5.0, 3.4), constrained_layout=True)
    axis.plot(curve.final_times, curve.objective_values, "-", lw=1.5)
    label = r"max $|\phi(T)|$ [rad]" if curve.objective == "deflection" else r"max $|\dot q(T)|$ [rad/s]"
    axis.set(xlabel="final time T [s]", ylabel=label, title=f"Fig. 6: {title}", xlim=(0.0, float(curve.final_times.max())))
    axis.grid(alpha=0.3)
    try:
        _save(figure, path)
    finally:
        plt.close(figure)


def draw_ratio_figure(solution: PumpingSolution, joint: VariableStiffnessJoint, path: str, title: str) -> None:
    r"""Fig. 7 of seed 001: :math:`r^* = \lambda_{20}/\lambda'_{20}` on each arc against :math:`\bar x`, and :math:`-I`."""
    diagnostics = solution.diagnostics
    assert isinstance(diagnostics, IndirectDiagnostics)
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(5.0, 3.6), constrained_layout=True)
    grid = np.linspace(-0.995, 0.995, 801)
    axis.plot(grid, -kernel_for(joint.soft).integral(grid), color="0.6", lw=1.0, label=r"$-I(\bar x)$")
    previous = None
    for arc in diagnostics.arcs:
        end = arc.end_normalised if math.isfinite(arc.end_normalised) else arc.start_normalised
        colour = "tab:blue" if arc.control < 0 else "tab:red"
        axis.plot([arc.start_normalised, end], [arc.ratio, arc.ratio], color=colour, lw=2.0)
        if previous is not None:
            axis.plot([arc.start_normalised] * 2, [previous, arc.ratio], ":", color="k", lw=0.8)
        previous = arc.ratio
    axis.plot([], [], color="tab:blue", lw=2, label="soft arc ($u=-1$)")
    axis.plot([], [], color="tab:red", lw=2, label="stiff arc ($u=+1$)")
    finite = [abs(a.ratio) for a in diagnostics.arcs if math.isfinite(a.ratio)]
    bound = 1.3 * max(finite) if finite else 5.0
    axis.set(
        xlim=(-1.05, 1.05), ylim=(-bound, bound), xlabel=r"normalised deflection $\bar x$ of the arc",
        ylabel=r"$r^* = \lambda_{20}/\lambda'_{20}$", title=f"Fig. 7 ({title})",
    )  # fmt: skip
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7, loc="upper right")
    try:
        _save(figure, path)
    finally:
        plt.close(figure)
