"""The report's part of VSA energy pumping (seed 001): the table, Fig. 6 with the agents, optimal and learned u(t)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from experiments.report_tools import (
    Rows,
    algorithm_title,
    algorithms_on,
    best_agent,
    learned_episode,
    pyplot,
    runs_of,
    save_figure,
)
from experiments.sections.base import ReportSection

_SPRING_COLORS = {"linear": "C0", "cubic": "C2"}
_MARKERS = ("o", "s", "^", "D", "v")


class PumpingSection(ReportSection):
    """Table of the objective reached and the energy stored; Fig. 6; the control of the best agent."""

    problem = "energy-pumping"
    quantity: ClassVar[str] = "abs(phi(T))"
    """What the score is the ratio of, in the table's header."""
    achieved_header: ClassVar[str] = "abs(phi(T)) (rad)"
    """The column of the objective reached."""
    unit: ClassVar[str] = "rad"
    """The unit of the objective."""
    achieved_field: ClassVar[str] = "deflection"
    """The episode field of the objective reached (its absolute value)."""
    figure_prefix: ClassVar[str] = "vsa"
    """File name prefix of the control figures."""
    heading: ClassVar[str] = "VSA"
    """The task's name in figure titles."""
    plotted_state: ClassVar[tuple[int, str]] = (0, "phi (rad)")
    """Which state component the control figure draws beside u(t), and its label."""

    policy_titles: ClassVar[dict[str, str]] = {
        "optimal": "optimum (indirect method), executed at dt",
        "stiff": "never switch, u = +1 (baseline)",
        "outward": "stiff when moving outward (baseline)",
    }

    trajectory_panels = (("phi (rad): deflection", 0), ("phi' (rad/s)", 1))
    family_axis = ("final time T (s)", {"": "o"})
    """The randomised parameter the tracks' scatter plots use."""

    def family_value(self, episode: dict[str, Any]) -> float | None:
        """The episode's final time (where it ended)."""
        return float(episode["time"])

    def family_group(self, episode: dict[str, Any]) -> str:
        """One group."""
        return ""

    def optimum_text(self, reference: dict[str, Any]) -> str:
        """The optimal objective with its unit."""
        return f"{reference['optimum']['objective_value']:.4f} {self.unit}"

    def header(self) -> list[str]:
        """Score, the objective reached and the energy stored at T."""
        return [
            f"| preset | policy | score {self.quantity}/max: median | IQM | interval (what it is, n) | "
            f"{self.achieved_header} | "
            "stiff energy at T (J) | env steps (decisions) | wall-clock per agent (min) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]

    optimum_note: ClassVar[str] = (
        "The optimum is seed 001's indirect method, checked rather than certified: a consistency check of its costate "
        "walk (the switching schedule re-simulated with the shared model) plus the cross-check of the independent "
        "direct method (`ejgym solve energy-pumping --method direct`), unlike the rest-to-rest certificate, which "
        "is a proof in floating point."
    )
    """What the optimum's check is, stated above the table."""

    def table(self, results: dict[str, Any], rows: Rows, presets: list[str]) -> list[str]:
        """The note on how the optimum is checked, then the table of :class:`ReportSection`."""
        return [self.optimum_note, "", *super().table(results, rows, presets)]

    def optimum_row(self, title: str, reference: dict[str, Any]) -> str:
        """The optimum's objective and stored energy."""
        optimum = reference["optimum"]
        return (
            f"| {title} | optimum max {self.quantity} (indirect method, continuous) | 1 | | | "
            f"{optimum['objective_value']:.4f} | {optimum['potential_energy_stiff']:.3f} | | |"
        )

    def policy_cells(self, evaluation: dict[str, Any]) -> str:
        """The objective reached and the stiff energy of the policy's episode."""
        episode = evaluation["episodes"][0]
        return f"{abs(episode[self.achieved_field]):.4f} | {episode['potential_energy_stiff']:.3f}"

    def agent_cells(self, results: dict[str, Any], env_id: str, algo: str, row: dict[str, Any]) -> str:
        """Each seed's objective, the median stiff energy."""
        achieved = ", ".join(f"{a:.3f}" if a is not None else "n/a" for a in row["achieved"])
        energies = [
            run["evaluation"]["episodes"][0].get("potential_energy_stiff", float("nan"))
            for run in runs_of(results, env_id, algo)
        ]
        return f"{achieved} | {np.median(energies):.3f}"

    def errata_text(self, errata: dict[str, Any]) -> list[str]:
        """Seed 001's Table 1 cubic ``C(x)`` against eq. (28), and Sect. 4.4's energies against the optimum."""
        return _cubic_c_lines(errata["table_1_cubic_c"]) + _energy_lines(errata["energies"])

    def figures(self, results: dict[str, Any], rows: Rows, presets: list[str], folder: Path) -> list[str]:
        """The optimal curve with the agents' points (if the benchmark computed it), and each preset's control."""
        lines: list[str] = []
        curve = results["curves"].get(self.problem)
        if curve is not None:
            name = f"{curve['name']}.png"
            self.curve_figure(curve["data"], results, rows, presets, folder / name)
            lines += [f"![{curve['name']}](figures/{name})", ""]
        for env_id in presets:
            name = f"{self.figure_prefix}_{env_id}.png"
            self.control_figure(results["references"][env_id], best_agent(rows, env_id), folder / name)
            lines += [f"![{env_id}](figures/{name})", ""]
        return lines

    def curve_figure(self, curve: dict[str, Any], results: dict[str, Any], rows: Rows, presets: list[str], path: Path) -> None:
        """Fig. 6 of seed 001 with the agents' results as points."""
        plt = pyplot()
        fig, axis = plt.subplots(figsize=(7, 4.5))
        times = np.asarray(curve["final_times"])
        for spring, color in _SPRING_COLORS.items():
            if spring in curve:
                axis.plot(times, curve[spring]["max_deflection"], color=color, label=f"optimum, {spring} springs")
        algos: list[str] = []
        for env_id in presets:
            reference = results["references"][env_id]
            for algo in algorithms_on(rows, env_id):
                algos += [algo] if algo not in algos else []
                row = rows[(env_id, algo)]
                axis.scatter(
                    [reference["optimum"]["final_time"]] * len(row["achieved"]),
                    [np.nan if a is None else a for a in row["achieved"]],
                    marker=_MARKERS[algos.index(algo) % len(_MARKERS)],
                    color=_SPRING_COLORS.get(reference["spring"], "C7"),
                    edgecolor="k",
                    zorder=3,
                    label=f"{algorithm_title(algo)}, {reference['spring']}",
                )
        handles, labels = axis.get_legend_handles_labels()
        unique = dict(zip(labels, handles, strict=True))
        axis.legend(unique.values(), unique.keys(), fontsize=8)
        axis.set(xlabel="final time T (s)", ylabel="max |phi(T)| (rad)", title="Maximum deflection at T (seed 001, Fig. 6)")
        axis.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)

    def control_figure(self, reference: dict[str, Any], best: dict[str, Any] | None, path: Path) -> None:
        """Optimal and learned u(t) and deflection for one preset."""
        plt = pyplot()
        samples = reference["optimum"]["samples"]
        t = np.asarray(samples["t"])
        x = np.asarray(samples["state"])
        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        axes[0].step(t, samples["u"], where="post", color="C0", label="optimal u*(t)")
        index, ylabel = self.plotted_state
        axes[1].plot(t, x[:, index], color="C0", label=f"optimal {ylabel.split()[0]}(t)")
        learned = learned_episode(reference, best) if best is not None else None
        if learned is not None:
            label = f"{learned['algo']} (best seed)"
            axes[0].step(learned["action_times"], learned["actions"], where="post", color="C1", alpha=0.8, label=label)
            axes[1].plot(learned["state_times"], learned["states"][:, index], color="C1", ls="--", label=label)
        axes[0].set(ylabel="u (-1 soft, +1 stiff)")
        axes[1].set(xlabel="t (s)", ylabel=ylabel)
        save_figure(fig, axes, f"{self.heading}, {reference['title']}: optimal and learned control", path)


SECTION = PumpingSection()


def _cubic_c_lines(table: dict[str, Any]) -> list[str]:
    """Seed 001's Table 1 cubic ``C(x)`` against its definition, eq. (28), point by point."""
    inside = [row for row in table["points"] if row["x"] < 1.0]
    at_one = [row for row in table["points"] if row["x"] == 1.0]
    lines = [
        "### Seed 001, Table 1: the cubic spring's C(x)",
        "",
        f"Table 1 prints `{table['table_1_formula']}`; its definition after eq. (28), `{table['eq_28']}`, "
        f"integrated for the cubic profile {table['profile']} ({table['quadrature']}), gives other values "
        f"inside (0, 1); the project's closed form `{table['closed_form_formula']}` follows from (28):",
        "",
        "| x | Table 1 | eq. (28) by quadrature | closed form | Table 1 - eq. (28) |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {row['x']:g} | {row['table_1']:.6f} | {row['eq_28_quadrature']:.6f} | {row['closed_form']:.6f} | "
        f"{row['difference']:.4g} |"
        for row in table["points"]
    ]
    worst = max(inside, key=lambda row: abs(row["difference"] / row["eq_28_quadrature"])) if inside else None
    lines += [""]
    if worst is not None:
        lines.append(
            f"Inside (0, 1) Table 1's C is wrong (by up to {abs(worst['difference'] / worst['eq_28_quadrature']):.0%} "
            f"of eq. (28)'s value, at x = {worst['x']:g})"
            + (
                f"; at x = 1 both give Delta/2 (Delta by quadrature {table['turning_jump_quadrature']:.7f}, Table 1's "
                f"F(1; j) = {table['turning_jump_table_1']:.7f}), so Table 1's Delta stands"
                if at_one
                else ""
            )
            + ". The solver uses eq. (28)."
        )
    return lines


def _energy_lines(energies: dict[str, Any]) -> list[str]:
    """Seed 001's Sect. 4.4 energies against the optimum's, and what the paper's numbers mean."""
    springs = energies["springs"]
    final_time = energies["final_time"]
    lines = [
        "",
        f"### Seed 001, Sect. 4.4: the energies at T = {final_time:g} s",
        "",
        f"> {energies['claim']}.",
        "",
        "| spring | paper (J) | optimum V_stiff(phi(T)) (J) | optimum above the paper | V_soft(phi(T)) (J) | "
        "max abs(phi(T)) (rad) | direct method: relative difference | the paper's energy as a deflection (rad) | "
        "the optimum reaches it at T (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {spring} | {row['paper_energy']:g} | {row['potential_energy_stiff']:.3f} | "
        f"{row['relative_difference']:.1%} | {row['potential_energy_soft']:.3f} | {row['max_deflection']:.6f} | "
        f"{row['direct_relative_difference']:.1e} | {row['paper_deflection']:.4f} "
        f"({row['paper_deflection_relative']:+.1%}) | "
        f"{row['paper_deflection_reached_at']:.3f} |"
        for spring, row in springs.items()
    ]
    differences = " and ".join(f"{row['relative_difference']:.1%}" for row in springs.values())
    lower = " and ".join(f"{-row['paper_deflection_relative']:.1%}" for row in springs.values())
    reached = " and ".join(f"{row['paper_deflection_reached_at']:.3f}" for row in springs.values())
    residuals = " and ".join(f"{row['resimulation_residual']:.1e}" for row in springs.values())
    lines += [
        "",
        "The energy the paper means is V_stiff(phi(T)), the most the springs can store at phi(T) (switching to the "
        "stiff profile at T), not V_soft(phi(T)) of the soft profile the optimum ends on, which is far from its "
        f"numbers. The optimum stores {differences} more ({' and '.join(springs)} springs; cubic over linear "
        f"{energies['energy_ratio_optimum']:.2f} against the paper's {energies['energy_ratio_paper']:.2f}): the "
        f"paper's energies correspond to deflections {lower} below the optimum's, which the optimal curve reaches "
        f"at T = {reached} s. The indirect method's answer passes its check, a consistency check of the costate "
        f"walk (the schedule re-simulated with the shared model to {residuals}) plus the cross-check of the "
        "independent direct method (the same deflection, to the relative difference above); neither is a proof "
        "of optimality like seed 000's certificate, but the two methods agree. So we take the paper's numbers as "
        "read off its figure or computed on a coarser grid; the text does not say which.",
        "",
    ]
    return lines
