r"""Figures 6 and 7 of seed 001 from the indirect solver, with the Fig. 6 table.

``python -m experiments.figures_vsa [--out docs/figures]`` writes

* ``vsa_fig6_max_deflection.png``: max :math:`|\phi(T)|` against :math:`T \in (0, 4]` s for the linear
  (k = 2, 8 Nm/rad) and cubic (c = 4, 16 Nm/rad^3) springs, :math:`M = 1`, :math:`\phi(0) = 0`,
  :math:`\dot\phi(0) = 1` (200 final times each), with the throwing task's max :math:`|\dot q(T)|` beside;
* ``vsa_fig6_table.md``: the curve every 0.2 s with the energy stored at :math:`\phi(T)` under each profile;
* ``vsa_fig7_ratio.png``: the ratio :math:`r^* = \lambda_{20}/\lambda'_{20}` along the optimal trajectory at
  :math:`T = 2` s against the normalised deflection of each arc, with :math:`-I(\bar x)` (the switchings
  are where they meet, eq. (30)).

matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from optimal.vsa import IndirectSolver, PumpingProblem, preset_joint, solve_indirect
from optimal.vsa_costate import kernel_for

SPRINGS = ("linear", "cubic")
LABELS = {"linear": "linear, k = 2, 8 Nm/rad", "cubic": "cubic, c = 4, 16 Nm/rad$^3$"}


def fig6_curves(count: int = 200) -> dict[str, Any]:
    """The optimum at ``count`` final times on (0, 4] s for both springs and both tasks."""
    times = np.linspace(4.0 / count, 4.0, count)
    out: dict[str, Any] = {"final_times": times}
    for spring in SPRINGS:
        joint = preset_joint(spring)
        out[spring] = IndirectSolver(joint).curve(times)
        out[spring + "_throw"] = IndirectSolver(joint, objective="link_velocity").curve(times)
    return out


def fig6_table(curves: dict[str, Any], every: float = 0.2) -> str:
    """A markdown table of the Fig. 6 curves (final times that are multiples of ``every``)."""
    times = curves["final_times"]
    rows = [
        "| T [s] | linear: max abs(phi(T)) [rad] | V_soft [J] | V_stiff [J] | cubic: max abs(phi(T)) [rad] | V_soft [J] "
        "| V_stiff [J] |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for index, final_time in enumerate(times):
        if abs(final_time / every - round(final_time / every)) > 1e-9:
            continue
        cells = [f"{final_time:.1f}"]
        for spring in SPRINGS:
            curve = curves[spring]
            cells += [
                f"{curve.objective_values[index]:.9f}",
                f"{curve.potential_energy_soft[index]:.6f}",
                f"{curve.potential_energy_stiff[index]:.6f}",
            ]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def draw_fig6(curves: dict[str, Any], path: Path) -> None:
    """Fig. 6 (left: max |phi(T)|; right: the throwing task's max |q'(T)|)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    times = curves["final_times"]
    figure, (left, right) = plt.subplots(1, 2, figsize=(9.0, 3.4), constrained_layout=True)
    for spring, style in zip(SPRINGS, ("-", "--"), strict=True):
        left.plot(times, curves[spring].objective_values, style, label=LABELS[spring])
        right.plot(times, curves[spring + "_throw"].objective_values, style, label=LABELS[spring])
    left.axhline(1.0, color="0.7", lw=0.8)
    left.set(xlabel="final time T [s]", ylabel=r"max $|\phi(T)|$ [rad]", title="Fig. 6: maximum deflection", xlim=(0, 4))
    right.set(xlabel="final time T [s]", ylabel=r"max $|\dot q(T)|$ [rad/s]", title="throwing task", xlim=(0, 4))
    for axis in (left, right):
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def draw_fig7(path: Path, final_time: float = 2.0) -> None:
    r"""Fig. 7: :math:`r^*` along the optimal trajectory against :math:`\bar x` of each arc, with :math:`-I(\bar x)`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(9.0, 3.6), constrained_layout=True)
    for axis, spring in zip(axes, SPRINGS, strict=True):
        joint = preset_joint(spring)
        solution = solve_indirect(PumpingProblem(joint, final_time))
        grid = np.linspace(-0.995, 0.995, 801)
        axis.plot(grid, -kernel_for(joint.soft).integral(grid), color="0.6", lw=1.0, label=r"$-I(\bar x)$")
        previous = None
        for arc in solution.arcs:
            end = arc.end_normalised if math.isfinite(arc.end_normalised) else arc.start_normalised
            colour = "tab:blue" if arc.control < 0 else "tab:red"
            axis.plot([arc.start_normalised, end], [arc.ratio, arc.ratio], color=colour, lw=2.0)
            if previous is not None:
                axis.plot([arc.start_normalised] * 2, [previous, arc.ratio], ":", color="k", lw=0.8)
            previous = arc.ratio
        axis.plot([], [], color="tab:blue", lw=2, label="soft arc ($u=-1$)")
        axis.plot([], [], color="tab:red", lw=2, label="stiff arc ($u=+1$)")
        finite = [abs(a.ratio) for a in solution.arcs if math.isfinite(a.ratio)]
        bound = 1.3 * max(finite) if finite else 5.0
        axis.set(
            xlim=(-1.05, 1.05), ylim=(-bound, bound), xlabel=r"normalised deflection $\bar x$ of the arc",
            ylabel=r"$r^* = \lambda_{20}/\lambda'_{20}$", title=f"Fig. 7 ({spring}, T = {final_time:g} s)",
        )  # fmt: skip
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="upper right")
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    """Write the figures and the table to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m experiments.figures_vsa", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"), help="output directory (default docs/figures)")
    parser.add_argument("--count", type=int, default=200, help="final times per curve (default 200)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    curves = fig6_curves(args.count)
    draw_fig6(curves, args.out / "vsa_fig6_max_deflection.png")
    (args.out / "vsa_fig6_table.md").write_text(fig6_table(curves))
    draw_fig7(args.out / "vsa_fig7_ratio.png")
    print(f"wrote {args.out}/vsa_fig6_max_deflection.png, vsa_fig6_table.md, vsa_fig7_ratio.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
