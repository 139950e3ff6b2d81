"""The report's part of the rest-to-rest problem (seed 000): the table and Figs. 2-4 with the best agent."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from envs.models.visco_elastic import ViscoElasticJoint
from experiments.report_tools import (
    Rows,
    best_agent,
    learned_episode,
    pyplot,
    runs_of,
    save_figure,
)
from experiments.sections.base import ReportSection


class RestToRestSection(ReportSection):
    """Table of arrival times and scores; phase portraits and control against the switching function."""

    problem = "rest-to-rest"
    optimum_policy = "lp"
    optimum_label = "the optimum executed in the env (LP)"

    policy_titles: ClassVar[dict[str, str]] = {
        "lp": "discrete-time optimum (LP bound)",
        "optimal": "certified continuous optimum, executed at dt",
        "rigid": "rigid-body bang-bang (baseline)",
    }

    trajectory_panels = (("r (m): centre of mass", 0), ("phi (m): deflection", 1))
    family_axis = ("k (N/m)", {"real eigenvalues": "o", "coincident eigenvalues": "s", "complex eigenvalues": "^"})
    """The randomised parameter the tracks' scatter plots use, and the marker of each eigenvalue regime."""

    def episode_text(self, episode: dict[str, Any]) -> str:
        """The episode's target in m and its joint's parameters but the force bound (``', target 10 m; k = 0.5, ...'``)."""
        parameters = episode.get("parameters") or {}
        described = ", ".join(f"{k} = {v:.3g}" for k, v in parameters.items() if k != "u_max")
        target = f", target {episode['target']:.3g} m" if "target" in episode else ""
        return f"{target}{'; ' + described if described else ''}"

    def family_value(self, episode: dict[str, Any]) -> float | None:
        """The episode's stiffness."""
        parameters = episode.get("parameters")
        return float(parameters["k"]) if parameters else None

    def family_group(self, episode: dict[str, Any]) -> str:
        """The eigenvalue regime (9) of the episode's own joint."""
        case = ViscoElasticJoint(**episode["parameters"]).eigenvalue_case
        return {"real-distinct": "real eigenvalues", "coincident": "coincident eigenvalues"}.get(case, "complex eigenvalues")

    def optimum_text(self, reference: dict[str, Any]) -> str:
        """The certified continuous time and the env's LP time."""
        return f"t_f* {reference['optimum']['final_time']:.3f} s, LP {reference['discrete']['final_time']:.2f} s"

    def header(self) -> list[str]:
        """Score, success, arrival time and score against the continuous optimum."""
        return [
            "| preset | policy | score t_lp/t: median | IQM | interval (what it is, n) | success | time t (s) | t_f*/t | "
            "env steps (decisions) | wall-clock per agent (min) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]

    def optimum_row(self, title: str, reference: dict[str, Any]) -> str:
        """The certified continuous optimum's time."""
        final_time = reference["optimum"]["final_time"]
        label = f"certified continuous optimum t_f* (seed 000: {final_time:.4f} s)"
        return f"| {title} | {label} | | | | | {final_time:.4f} | 1 | | |"

    def policy_cells(self, evaluation: dict[str, Any]) -> str:
        """Success, arrival time and t_f*/t of the policy's episode."""
        episode = evaluation["episodes"][0]
        return f"{evaluation['summary']['success_rate']:.0%} | {episode['time']:.2f} | {episode['score_continuous']:.4f}"

    def agent_cells(self, results: dict[str, Any], env_id: str, algo: str, row: dict[str, Any]) -> str:
        """Success over seeds, each seed's arrival time, the median t_f*/t."""
        times = ", ".join(f"{t:.2f}" for t in row["times"])
        continuous = np.median(
            [
                run["evaluation"]["summary"].get("median_score_continuous", float("nan"))
                for run in runs_of(results, env_id, algo)
            ]
        )
        return f"{row['success_rate']:.0%} | {times} | {continuous:.4f}"

    def table_notes(self, results: dict[str, Any], presets: list[str]) -> list[str]:
        """How coarse the score is: ``N*/N`` for an arrival after ``N`` env steps, and the lateness 0.99 allows."""
        parts = []
        for env_id in presets:
            discrete = results["references"][env_id]["discrete"]
            if not discrete.get("success"):
                continue
            steps = int(discrete["steps"])
            allowed = math.floor(steps / 0.99 + 1e-9) - steps
            parts.append(
                f"- {results['references'][env_id]['title']}: N* = {steps} steps of {discrete['dt']:g} s; one step "
                f"late scores {steps / (steps + 1):.4f}, two {steps / (steps + 2):.4f}: a score of 0.99 allows "
                f"{allowed} step{'s' if allowed != 1 else ''} late."
            )
        if not parts:
            return []
        return [
            "A score t_lp/t is N*/N for an arrival after N env steps, so it moves in steps. An agent that decides "
            "every few env steps can do no better than the optimum of its own decision period "
            "(`optimal.rest_to_rest.discrete.solve_held_rest_to_rest`).",
            "",
            *parts,
            "",
        ]

    def errata_text(self, errata: dict[str, Any]) -> list[str]:
        """Seed 000's "always three switchings" against the joint of the errata file, its optimum, its extremals, the LP."""
        erratum = errata["three_switchings"]
        joint, optimum, three, lp = erratum["joint"], erratum["optimum"], erratum["three_switching"], erratum["lp"]
        lines = [
            '### Seed 000: "always three switchings"',
            "",
            f"> {erratum['claim']}.",
            "",
            "Not for complex eigenvalues, where Theorem 1 bounds nothing. The joint "
            f"m = {joint['m']:g} kg, b = {joint['b']:g} kg, k = {joint['k']:g} N/m, d = {joint['d']:g} N s/m, "
            f"u_max = {joint['u_max']:g} N, r_f = {erratum['target']:g} m ({erratum['eigenvalue_case']} eigenvalues, "
            f"omega = {erratum['natural_frequency']:.4f} rad/s, damping ratio zeta/omega = {erratum['damping_ratio']:.4f}):",
            "",
            f"- **Certified optimum: {optimum['switchings']} switchings**, at t = {_times(optimum['switching_times'])} s "
            f"(u = {_signs(optimum['control_signs'])}), t_f* = {optimum['final_time']:.6f} s; certificate margin (the "
            f"least -u sigma off the switchings, with |sigma(t_f)| = 1) {optimum['certificate_margin']:.4f}, boundary "
            f"residual {optimum['residual']:.1e}; sigma changes sign {_changes(optimum)} on a grid of "
            f"{optimum['switching_function']['grid_points']} points"
            + (", at the switchings only." if not optimum["switching_function"]["violations"] else ".")
            + f' The certificate is a proof in floating point ("{optimum["message"]}").',
        ]
        best = three["best"]
        if best is None:
            lines.append("- **The paper's construction** (eq. (17)-(19) with (22)) has no root that reaches the target.")
        else:
            delay = best["final_time"] - optimum["final_time"]
            violations = best["switching_function"]["violations"]
            where = "; ".join(
                f"[{v['start']:.4f}, {v['end']:.4f}] s (arc {v['arc']}, -u sigma down to {v['worst_value']:.4f} at "
                f"t = {v['worst_time']:.4f} s)"
                for v in violations
            )
            lines.append(
                f"- **The paper's construction** (the law + - + - of eq. (17)-(19), (alpha, beta) solving (22)) has "
                f"{three['extremals']} roots that reach the target, {three['certified'] or 'none'} of them certified. "
                "The fastest, "
                f"alpha = {best['alpha']:.4f}, beta = {best['beta']:.4f}, switches at t = {_times(best['switching_times'])} s "
                f"and arrives at t_f = {best['final_time']:.6f} s ({delay:+.6f} s, {delay / optimum['final_time']:+.2%}). "
                f"The certificate rejects it ({best['message'].removeprefix('rejected by the certificate: ')}): sigma "
                f"changes sign {_changes(best)} but u only "
                f"{best['switchings']} times"
                + (f", and u = -sign(sigma) fails on {where}" if violations else "")
                + f"; its margin is {best['certificate_margin']:.4f}."
            )
        lines += [
            f"- **The discrete-time LP** (no switching structure assumed: the joint under a zero-order hold at "
            f"dt = {lp['dt']:g} s, goal box {lp['tolerance']:g} of the natural scales): N* = {lp['steps']} steps, "
            f"t_lp = {lp['final_time']:.2f} s, {lp['lp_minus_optimum_steps']:+.2f} steps after t_f* "
            f"({lp['steps'] - 1} steps need the box inflated {lp['inflation_below']:.4g}-fold)"
            + (
                f"; the fastest three-switching extremal arrives {lp['three_switching_minus_lp_steps']:.2f} steps after "
                "the LP's control, so it is not time-optimal, whatever the certificate says."
                if best is not None
                else "."
            ),
            "",
        ]
        return lines

    def figures(self, results: dict[str, Any], rows: Rows, presets: list[str], folder: Path) -> list[str]:
        """Figs. 2-4 of seed 000 for every preset, with the best agent overlaid."""
        lines = []
        for env_id in presets:
            name = f"rest_to_rest_{env_id}.png"
            _figure(results["references"][env_id], best_agent(rows, env_id), folder / name)
            lines += [f"![{env_id}](figures/{name})", ""]
        return lines


def _times(times: list[float]) -> str:
    return ", ".join(f"{t:.6f}" for t in times)


def _signs(signs: list[int]) -> str:
    return " ".join("+" if u > 0 else "-" for u in signs)


def _changes(record: dict[str, Any]) -> str:
    count = record["switching_function"]["sign_changes"]
    return f"{count} time{'s' if count != 1 else ''}"


def _figure(reference: dict[str, Any], best: dict[str, Any] | None, path: Path) -> None:
    """Figs. 2-4 of seed 000: CoM phase plane, deflection phase plane, u(t) and the switching function."""
    plt = pyplot()
    samples = reference["optimum"]["samples"]
    t = np.asarray(samples["t"])
    x = np.asarray(samples["state"])
    u = np.asarray(samples["u"])
    sigma = np.asarray(samples["switching_function"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    axes[0].plot(x[:, 0], x[:, 2], color="C0", label="optimum")
    axes[1].plot(x[:, 1], x[:, 3], color="C0", label="optimum")
    axes[2].step(t, u, where="post", color="C0", label="optimal u*(t)")
    axes[2].plot(t, sigma / max(np.max(np.abs(sigma)), 1e-12), color="C3", label="switching function (scaled)")
    learned = learned_episode(reference, best) if best is not None else None
    if learned is not None:
        states = learned["states"]
        label = f"{learned['algo']} (best seed, t = {learned['episode']['time']:.2f} s)"
        axes[0].plot(states[:, 0], states[:, 2], color="C1", ls="--", label=label)
        axes[1].plot(states[:, 1], states[:, 3], color="C1", ls="--", label=label)
        axes[2].step(learned["action_times"], learned["actions"], where="post", color="C1", alpha=0.8, label=f"{label}: u")
    axes[0].set(xlabel="r (m)", ylabel="r' (m/s)", title="centre of mass")
    axes[1].set(xlabel="phi (m)", ylabel="phi' (m/s)", title="deflection")
    axes[2].set(xlabel="t (s)", ylabel="u", title="control and switching function")
    save_figure(fig, axes, f"Rest-to-rest, {reference['title']}", path, legend_size=7)


SECTION = RestToRestSection()
