"""The report's part of the rest-to-rest problem (seed 000): the table and Figs. 2-4 with the best agent."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from experiments.report_tools import (
    Rows,
    agent_row,
    algorithm_title,
    algorithms_on,
    best_agent,
    decision_period,
    pyplot,
    reference_policy_row,
    replay_at_env_steps,
    runs_of,
)
from experiments.sections.base import ReportSection


class RestToRestSection(ReportSection):
    """Table of arrival times and scores; phase portraits and control against the switching function."""

    problem = "rest-to-rest"
    optimum_policy = "lp"
    optimum_label = "the optimum executed in the env (LP)"

    def table(self, results: dict[str, Any], rows: Rows, presets: list[str]) -> list[str]:
        """Markdown table of the rest-to-rest presets."""
        lines = [
            "| preset | policy | score t_lp/t: median | IQM | 95 % CI | success | time t (s) | t_f*/t | "
            "env steps (decisions) | wall-clock per agent (min) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for env_id in presets:
            reference = results["references"][env_id]
            title = reference["title"]
            optimum = reference["optimum"]
            lines.append(
                f"| {title} | certified continuous optimum t_f* (seed 000: {optimum['final_time']:.4f} s) | | | | | "
                f"{optimum['final_time']:.4f} | 1 | | |"
            )
            for name, evaluation in reference["policies"].items():
                episode = evaluation["episodes"][0]
                extra = (
                    f"{evaluation['summary']['success_rate']:.0%} | {episode['time']:.2f} | {episode['score_continuous']:.4f}"
                )
                lines.append(reference_policy_row(title, _POLICY_TITLES.get(name, name), evaluation, extra))
            for algo in algorithms_on(rows, env_id):
                row = rows[(env_id, algo)]
                times = ", ".join(f"{t:.2f}" for t in row["times"])
                continuous = np.median(
                    [run["evaluation"]["summary"]["median_score_continuous"] for run in runs_of(results, env_id, algo)]
                )
                lines.append(agent_row(title, algo, row, f"{row['success_rate']:.0%} | {times} | {continuous:.4f}"))
        return lines

    def figures(self, results: dict[str, Any], rows: Rows, presets: list[str], folder: Path) -> list[str]:
        """Figs. 2-4 of seed 000 for every preset, with the best agent overlaid."""
        lines = []
        for env_id in presets:
            name = f"rest_to_rest_{env_id}.png"
            _figure(results["references"][env_id], best_agent(rows, env_id), folder / name)
            lines += [f"![{env_id}](figures/{name})", ""]
        return lines


_POLICY_TITLES = {
    "lp": "discrete-time optimum (LP bound)",
    "optimal": "certified continuous optimum, executed at dt",
    "rigid": "rigid-body bang-bang (baseline)",
}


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
    if best is not None:
        episode = best["best_episode"]
        states = np.asarray(episode["states"])
        dt = reference["dt"] * decision_period(best["best"])  # one recorded action and state per decision
        replayed = replay_at_env_steps(best["best"], episode)
        if replayed is not None:
            states = replayed[0]  # the same trajectory at every env step, not only at the decisions
        label = f"{algorithm_title(best['best']['algo'])} (best seed, t = {episode['time']:.2f} s)"
        axes[0].plot(states[:, 0], states[:, 2], color="C1", ls="--", label=label)
        axes[1].plot(states[:, 1], states[:, 3], color="C1", ls="--", label=label)
        actions = np.asarray(episode["actions"])
        axes[2].step(np.arange(actions.size) * dt, actions, where="post", color="C1", alpha=0.8, label=f"{label}: u")
    axes[0].set(xlabel="r (m)", ylabel="r' (m/s)", title="centre of mass")
    axes[1].set(xlabel="phi (m)", ylabel="phi' (m/s)", title="deflection")
    axes[2].set(xlabel="t (s)", ylabel="u", title="control and switching function")
    for axis in axes:
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    fig.suptitle(f"Rest-to-rest, {reference['title']}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


SECTION = RestToRestSection()
