"""The report's parts of the measured protocol: algorithms and budgets, selected vs final, aggregates, efficiency, robustness.

Every number comes from :func:`experiments.summary.results_summary` (the object ``ejgym report --json``
prints) and the records it reads; every interval is printed with its label and n
(:attr:`agents.statistics.Interval.label`), so a range of 3 seeds is never called a 95 % CI.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.algorithms import ALGORITHMS
from agents.problems import PROBLEMS
from experiments.measured import measured_groups, robustness, row_name
from experiments.report_tools import algorithm_order, decisions_text, pyplot, save_figure


def _interval_text(stats: dict[str, Any], key: str = "ci95", value: str = "median") -> str:
    interval = stats[key]
    return f"{stats[value]:.4f} [{interval['low']:.4f}, {interval['high']:.4f}] ({interval['label']})"


def _rows(summary: dict[str, Any]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per env id, its agent and guided rows of the summary."""
    found = {
        env_id: {label: e for label, e in entries.items() if e.get("kind") in ("agent", "guided")}
        for env_id, entries in summary["presets"].items()
    }
    return {env_id: rows for env_id, rows in found.items() if rows}


def _calibration(algo: str, sources: set[str]) -> str:
    """The calibration of an algorithm's budget: its registry's ``tuning`` field where it has one, else the source."""
    tuning = getattr(ALGORITHMS.get(algo), "tuning", None)
    if tuning:
        return str(tuning)
    return "; ".join(sorted(sources)) if sources else "not recorded"


def algorithm_lines(summary: dict[str, Any], results: dict[str, Any]) -> list[str]:
    """The algorithm table: name, budget in decisions per problem, update ratio, the calibration of the budget."""
    rows = _rows(summary)
    if not rows:
        return []
    kinds = {env_id: results["references"][env_id]["kind"] for env_id in rows}
    by_algo: dict[str, dict[str, Any]] = {}
    for env_id, entries in rows.items():
        for entry in entries.values():
            info = by_algo.setdefault(entry["algo"], {"budgets": {}, "ratios": set(), "sources": set()})
            info["budgets"].setdefault(kinds[env_id], set()).add(str(entry["budget_decisions"]))
            info["ratios"].add(str(entry["update_ratio"]))
            if isinstance(entry.get("budget_source"), str):
                info["sources"].add(entry["budget_source"])
    lines = [
        "## Algorithms and budgets",
        "",
        "Each algorithm's budget is a number of agent decisions (off-policy: with its update ratio, gradient steps",
        "per decision), frozen before training and the same on any machine; wall-clock and CPU time are measured,",
        "never used to stop a unit.",
        "",
        "| algorithm | budget in decisions, per problem | update ratio | calibration |",
        "|---|---|---|---|",
    ]
    for algo in algorithm_order(by_algo):
        info = by_algo[algo]
        budgets = "; ".join(
            f"{PROBLEMS[kind].title if kind in PROBLEMS else kind}: {', '.join(_decisions(b) for b in sorted(values))}"
            for kind, values in info["budgets"].items()
        )
        ratio = ", ".join(sorted(r for r in info["ratios"] if r != "None")) or "on-policy"
        title = ALGORITHMS[algo].title if algo in ALGORITHMS else algo
        lines.append(f"| {title} | {budgets} | {ratio} | {_calibration(algo, info['sources'])} |")
    return [*lines, ""]


def _decisions(value: str) -> str:
    return decisions_text(int(value)) if value.isdigit() else value


def selected_final_lines(summary: dict[str, Any], results: dict[str, Any]) -> list[str]:
    """Per preset and row: the selected and the final model on the test episodes, the nominal start, the clone."""
    rows = _rows(summary)
    if not rows:
        return []
    lines = [
        "## Selected and final models",
        "",
        "The **selected** model of a seed is chosen on validation episodes only, among the checkpoints compared;",
        "the **final** model is the one at the end of the budget. Both are scored on the test episodes (seeds",
        "disjoint from validation). Median: over seeds of each seed's median; IQM: of the pooled seeds x episodes.",
        "Nominal: the selected model on the paper's exact start (median over seeds). Guided rows give the clone",
        "(before any RL) on the same test episodes and on how many seeds the clone was the selected model.",
        "",
        "| preset | row | pure RL | test episodes x seeds | checkpoints compared | selected: median | selected: IQM | "
        "final: median | nominal | clone: median | selected is the clone |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id, entries in rows.items():
        title = results["references"][env_id]["title"]
        for entry in entries.values():
            final = _interval_text(entry["final"]) if entry["final"] else "no final model"
            nominal = entry["nominal"]["median"]
            clone = entry.get("clone")
            chosen = entry.get("selected_is_clone")
            chosen_text = f"{chosen['seeds']} of {chosen['of']}" if chosen else ""
            lines.append(
                f"| {title} | {entry['row']} | {'yes' if entry['pure_rl'] else 'no'} | "
                f"{entry['test_episodes']} x {entry['seeds']} | {entry['checkpoints_compared']} | "
                f"{_interval_text(entry['selected'])} | {_interval_text(entry['selected'], 'iqm_ci95', 'iqm')} | {final} | "
                f"{'' if nominal is None else f'{nominal:.4f}'} | {_interval_text(clone) if clone else ''} | "
                f"{chosen_text} |"
            )
    missing = [m for entries in rows.values() for e in entries.values() for m in e["shipped_missing"]]
    if missing:
        lines += [
            "",
            f"Shipped agents missing ({len(missing)}): " + "; ".join(missing[:5]) + (" ..." if len(missing) > 5 else ""),
        ]
    return [*lines, ""]


def aggregate_lines(summary: dict[str, Any], folder: Path) -> list[str]:
    """Per problem: each row's IQM over its presets, the probabilities of improvement, a performance profile figure."""
    if not summary["problems"]:
        return []
    lines = [
        "## Aggregates over each problem's presets",
        "",
        "After Agarwal et al. (2021): each seed's score is the mean of its test episodes (selected model); the IQM",
        "pools seeds x presets, with a stratified bootstrap over seeds. P(X > Y) is the chance that a seed of X beats",
        "a seed of Y, averaged over the presets both have. Guided rows are compared with pure RL apart.",
        "",
    ]
    for problem, aggregate in summary["problems"].items():
        lines += [f"### {PROBLEMS[problem].title if problem in PROBLEMS else problem}", ""]
        for entry in aggregate["rows"].values():
            iqm = entry["iqm"]
            text = (
                iqm["error"]
                if "error" in iqm
                else f"{iqm['estimate']:.4f} [{iqm['low']:.4f}, {iqm['high']:.4f}] ({iqm['label']})"
            )
            lines.append(f"- {entry['row']}: IQM over {len(entry['presets'])} presets {text}")
        for heading, key in (("pure RL", "probability_of_improvement"), ("guided vs pure RL", "guided_vs_pure")):
            for found in aggregate[key].values():
                lines.append(
                    f"- P({found['rows'][0]} > {found['rows'][1]}) ({heading}): {found['estimate']:.3f} "
                    f"[{found['low']:.3f}, {found['high']:.3f}] ({found['label']})"
                )
        name = f"profile_{problem}.png"
        _profile_figure(aggregate, problem, folder / name)
        lines += ["", f"![performance profile {problem}](figures/{name})", ""]
    return lines


def _profile_figure(aggregate: dict[str, Any], problem: str, path: Path) -> None:
    plt = pyplot()
    fig, axis = plt.subplots(figsize=(6.5, 4))
    for index, entry in enumerate(aggregate["rows"].values()):
        profile = entry["profile"]
        axis.plot(profile["taus"], profile["fraction"], color=f"C{index}", label=f"{entry['row']} ({profile['label']})")
        axis.fill_between(profile["taus"], profile["low"], profile["high"], color=f"C{index}", alpha=0.2)
    axis.set(xlabel="score threshold tau (1.0 = optimal)", ylabel="fraction of seeds scoring above tau", ylim=(0, 1.05))
    save_figure(fig, axis, f"Performance profile: {problem}", path, legend_size=7)


def decision_grid(low: int, high: int) -> list[int]:
    """The counts 1, 2, 5 x 10^k from ``low`` to ``high`` (both included where they are on the grid)."""
    counts = [m * 10**k for k in range(0, 10) for m in (1, 2, 5)]
    return [c for c in counts if low <= c <= high]


def efficiency_lines(results: dict[str, Any]) -> list[str]:
    """Sample efficiency: per preset, each row's test-subset score at common decision counts, from its learning curve.

    The counts are the 1-2-5 grid (:func:`decision_grid`) from the first decision count at which any row of the
    preset evaluated a trained checkpoint to its largest budget. A row's cell at ``n`` decisions is the median over
    its seeds of the test-subset median of each seed's last checkpoint evaluated at or before ``n`` (the model that
    seed had at ``n``); ``-`` where a seed had evaluated no checkpoint by then or its budget ended before ``n``. The
    budgets differ between algorithms (each is the decisions that took about the same wall-clock), so a row's
    cells stop at its budget; its score there is the main table's final model.
    """
    groups = measured_groups(results["agents"])
    lines: list[str] = []
    for env_id in sorted({env_id for env_id, _ in groups}):
        curves: dict[str, list[tuple[list[tuple[int, float]], int]]] = {}
        for (eid, label), runs in groups.items():
            if eid == env_id:
                curves[label] = [
                    (
                        sorted(
                            (int(p["timesteps"]), float(p["test"]["median"])) for p in run["learning_curve"] if "test" in p
                        ),
                        int(run["timesteps"]),
                    )
                    for run in runs
                ]
        trained = [t for seeds in curves.values() for points, _ in seeds for t, _ in points if t > 0]
        if not trained:
            continue
        shown = decision_grid(min(trained), max(budget for seeds in curves.values() for _, budget in seeds))
        if not shown:
            continue
        lines += [
            f"| `{env_id}` | " + " | ".join(decisions_text(c) for c in shown) + " |",
            "|---|" + "---|" * len(shown),
        ]
        for label in algorithm_order(curves):
            cells = []
            for count in shown:
                reached = [[v for t, v in points if t <= count] for points, budget in curves[label] if budget >= count]
                whole = len(reached) == len(curves[label]) and all(reached)
                cells.append(f"{float(np.median([values[-1] for values in reached])):.3f}" if whole else "-")
            budgets = sorted({budget for _, budget in curves[label]})
            budget = (
                decisions_text(budgets[0])
                if len(budgets) == 1
                else f"{decisions_text(budgets[0])}-{decisions_text(budgets[-1])}"
            )
            name = row_name(label, groups[(env_id, label)])
            lines.append(f"| {name} ({len(curves[label])} seeds; budget {budget}) | " + " | ".join(cells) + " |")
        lines.append("")
    if not lines:
        return []
    return [
        "## Sample efficiency",
        "",
        "Each row's median over seeds of the test-subset median (the first test episodes, scored at every checkpoint",
        "evaluation; they chose nothing) of each seed's last checkpoint at or before each decision count; `-` where a",
        "seed had no checkpoint by then or its budget had ended. The algorithms' budgets differ (each is the decisions",
        "that took about the same wall-clock on the reference run), so their rows cover different ranges.",
        "",
        *lines,
    ]


def robustness_lines(results: dict[str, Any]) -> list[str]:
    """Every row's robustness-track evaluations that exist (none: one line saying so)."""
    groups = measured_groups(results["agents"])
    if not groups:
        return []
    lines = [
        "## Every row on the tracks",
        "",
        "| preset | row | track | units | episodes | median | success |",
        "|---|---|---|---|---|---|---|",
    ]
    missing, replays = [], False
    for (env_id, label), runs in groups.items():
        tracks, name = robustness(results, runs), row_name(label, runs)
        if not tracks:
            missing.append(f"{name} on `{env_id}`")
        for track, entry in tracks.items():
            replays = replays or entry["kind"] == "worst"
            lines.append(
                f"| `{env_id}` | {name} | {track_label(track, entry)} | {entry['units']} | {entry['episodes']} | "
                f"{entry['median']:.4f} | {entry['success_rate']:.0%} |"
            )
    if replays:
        lines += [
            "",
            "A row marked *worst episodes, replayed* holds only each unit's worst held-out episodes, played again to",
            "record their trajectories: its median is the median of those worst episodes, not the row's score on the",
            "track (that is in the track's own section, Generalisation or Robustness).",
        ]
    if missing:
        lines += ["", f"No track evaluation in these results for: {', '.join(missing)}."]
    return [*lines, ""]


def track_label(track: str, entry: dict[str, Any]) -> str:
    """A track of :func:`experiments.measured.robustness` as the table shows it: the replays say what they hold."""
    return f"{entry['track']}: worst episodes, replayed" if entry["kind"] == "worst" else track
