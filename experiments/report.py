"""Build the benchmark report (``report.md`` and PNG figures) from the result files alone.

``ejgym report results/full --out reports/full`` rebuilds it without solving or training anything:
every number and curve comes from the JSON files written by :mod:`experiments.benchmark`. The report
knows no problem: each registered problem's part (:mod:`experiments.sections`) draws its tables and
figures, and the learning curves are drawn for every algorithm found in the results.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.problems import PROBLEMS
from agents.statistics import task_intervals
from experiments.measured import is_measured, old_protocol_line
from experiments.measured_report import (
    aggregate_lines,
    algorithm_lines,
    efficiency_lines,
    robustness_lines,
    selected_final_lines,
)
from experiments.report_tools import (
    Rows,
    agent_label,
    agent_rows,
    algorithm_order,
    algorithm_title,
    decision_period,
    is_guided,
    is_searched,
    pyplot,
    replay_at_env_steps,
    row_name,
    runs_of,
    save_figure,
    seeds_text,
)
from experiments.result_files import (
    ERRATA_PREFIX,
    check,
    load_agent,
    load_curve,
    load_errata,
    load_evaluation,
    load_meta,
    load_reference,
    names,
    read_json,
)
from experiments.sections import SECTIONS
from experiments.summary import results_summary
from experiments.tracks import track_lines

__all__ = ["agent_rows", "build_report", "decision_period", "load_results", "replay_at_env_steps"]


def load_results(folder: str | Path) -> dict[str, Any]:
    """Every result file of one protocol folder."""
    folder = Path(folder)
    if not (folder / "references").is_dir():
        raise ValueError(f"{folder} holds no benchmark results (expected {folder}/references/ and {folder}/agents/)")
    # Each file is checked against the schema of what the report reads (experiments.result_files): a
    # damaged one is refused by name (ejgym benchmark redoes its unit) rather than read half.
    curve_names = {problem.curve_name: name for name, problem in PROBLEMS.items() if problem.curve_name is not None}
    references = {
        path.stem: load_reference(path)
        for path in sorted((folder / "references").glob("*.json"))
        if path.stem not in curve_names and not path.stem.startswith(ERRATA_PREFIX)
    }
    errata = {
        data["problem"]: data
        for data in (load_errata(path) for path in sorted((folder / "references").glob(f"{ERRATA_PREFIX}*.json")))
    }
    curves = {
        problem: {"name": stem, "data": load_curve(folder / "references" / f"{stem}.json")}
        for stem, problem in curve_names.items()
        if (folder / "references" / f"{stem}.json").exists()
    }
    agents = [read_agent(path) for path in sorted((folder / "agents").glob("*.json"))]
    evaluations = [load_evaluation(path) for path in sorted((folder / "evaluations").glob("*.json"))]
    meta_file = folder / "meta.json"
    return {
        "folder": folder,
        "references": references,
        "curves": curves,
        "errata": errata,
        # agents trained under another setting than their env id's (a disturbance) belong to the tracks only
        "agents": [agent for agent in agents if not agent.get("job", {}).get("tag")],
        "track_agents": [agent for agent in agents if agent.get("job", {}).get("tag") or agent["env_id"] not in references],
        "evaluations": evaluations,
        "meta": load_meta(meta_file) if meta_file.exists() else {},
    }


OLD_AGENT = {
    "env_id": str,
    "algo": str,
    "seed": int,
    "timesteps": int,
    "train_seconds": (int, float),
    "learning_curve": list,
    "evaluation": {"summary": {"median": (int, float), "success_rate": (int, float)}, "episodes": list},
    "config": {"hyperparams": dict},
}
"""What the report reads of a record of the old protocol (no test episodes): enough to list it and draw the tracks."""


def read_agent(path: Path) -> dict[str, Any]:
    """One agent record with its unit's name (the file's stem, as the track evaluations' ``job.agent`` names it).

    A record of the measured protocol is checked against its schema (:func:`experiments.result_files.load_agent`);
    one of the old protocol (neither ``selected`` nor ``test``) against :data:`OLD_AGENT`, to be named and not scored.
    """
    value = read_json(path)
    if isinstance(value, dict) and "selected" not in value and "test" not in value:
        record = names(path, check(path, value, OLD_AGENT), "env_id", "algo")
    else:
        record = load_agent(path)
    record["unit"] = path.stem
    return record


def curve_points(run: dict[str, Any], axis: str) -> list[tuple[float, float]]:
    """A run's learning curve as ``(x, score)``: x in agent decisions (``axis='decisions'``) or wall-clock minutes.

    The wall-clock of an evaluation is the run's own clock at that evaluation (``train_seconds``); a run
    recorded before that field has it reconstructed from the evaluation's time stamp, counting back from
    the run's total (exact unless the run was interrupted after that evaluation).
    """
    entries = [
        {**e, "score": e["validation"]["median"]} if "score" not in e and isinstance(e.get("validation"), dict) else e
        for e in run["learning_curve"]
    ]
    entries = [e for e in entries if "score" in e]  # the validation median (measured protocol) or the old score
    if axis == "decisions":
        return [(float(e["timesteps"]), float(e["score"])) for e in entries]
    if not entries:
        return []
    last = entries[-1].get("wall_time", 0.0)
    total = float(run["train_seconds"])
    points = []
    for e in entries:
        seconds = e["train_seconds"] if "train_seconds" in e else max(0.0, total - (last - e.get("wall_time", last)))
        points.append((float(seconds) / 60.0, float(e["score"])))
    return points


def budget_lines(results: dict[str, Any]) -> list[str]:
    """Per algorithm over every agent of the protocol: its budget, what it reached in it, and what limits it."""
    groups: dict[str, list[dict[str, Any]]] = {}
    runs = {run["run_dir"]: run for run in [*results["agents"], *results["track_agents"]]}  # a family's are in both
    for run in runs.values():
        groups.setdefault(agent_label(run), []).append(run)
    if not groups:
        return []
    lines = [
        "## Budgets and throughput",
        "",
        "Per algorithm, over all its agents (presets and tracks): the budget each run had, the wall-clock and the",
        "agent decisions it used, decisions per second of wall-clock (simulation, learning and the validation",
        "evaluations that choose the best model), and the share of the wall-clock spent in gradient updates",
        "(`train()`; the rest is simulation, evaluation and bookkeeping; not recorded by runs before 2026-12-15).",
        "",
        "| algorithm | agents | budget | wall-clock per run (min, median) | decisions per run (median) | "
        "decisions / s (median) | in gradient updates |",
        "|---|---|---|---|---|---|---|",
    ]
    for label in algorithm_order(groups):
        runs = groups[label]
        budgets = sorted({run.get("wall_clock_budget") for run in runs}, key=lambda b: (b is None, b or 0))
        budget = ", ".join(f"{b / 60:.3g} min wall-clock" if b else "steps of the YAML" for b in budgets)
        minutes = float(np.median([run["train_seconds"] for run in runs])) / 60
        decisions = int(np.median([run["timesteps"] for run in runs]))
        rate = float(np.median([run["timesteps"] / max(run["train_seconds"], 1e-9) for run in runs]))
        shares = [run["gradient_seconds"] / run["train_seconds"] for run in runs if run.get("gradient_seconds")]
        share = f"{np.median(shares):.0%} ({len(shares)} runs)" if shares else "not recorded"
        lines.append(
            f"| {row_name(label, runs)} | {len(runs)} | {budget} | {minutes:.1f} | {decisions:,} | {rate:,.0f} | {share} |"
        )
    return [*lines, "", *machine_lines(results)]


def unit_machine(run: dict[str, Any], invocations: list[dict[str, Any]]) -> tuple[str, dict[str, float] | None]:
    """The platform a unit trained on and its speed probe: its own record, else the last invocation started before it."""
    own = run.get("machine")
    if own:
        return own.get("platform", "n/a"), own.get("speed")
    created = str(run.get("config", {}).get("created", ""))[:16].replace("T", " ")
    before = sorted((i for i in invocations if str(i.get("date", ""))[:16] <= created), key=lambda i: str(i["date"]))
    machine = str((before[-1] if before else {}).get("machine", "n/a"))
    parts = machine.split(", ")  # machine_line: processor, cores, platform, Python
    return (parts[2] if len(parts) > 2 else machine), None


def invocations_of(meta: dict[str, Any]) -> list[dict[str, Any]]:
    """The invocations ``meta.json`` records (an older file is one invocation itself)."""
    return meta.get("invocations", [meta] if "command" in meta else [])


def _agents(count: int) -> str:
    return f"{count} agent{'s' if count != 1 else ''}"


def machine_lines(results: dict[str, Any]) -> list[str]:
    """The machines the agents trained on: how many agents each, its speed probe, each algorithm's decisions per second."""
    invocations = invocations_of(results.get("meta", {}))
    runs = {run["run_dir"]: run for run in [*results["agents"], *results["track_agents"]]}.values()
    groups: dict[str, list[tuple[dict[str, Any], dict[str, float] | None]]] = {}
    for run in runs:
        platform, speed = unit_machine(run, invocations)
        groups.setdefault(platform, []).append((run, speed))
    if not groups:
        return []
    lines = [
        "Machines. A wall-clock budget buys as much training as the machine gives, and the machines of this",
        "project differ from session to session. Each agent records a speed probe taken as it starts",
        "(`experiments.machine.speed_probe`: one forward and backward pass of a 256x256 MLP on 1024 states,",
        "one thread, and 100 000 rounds of a Python loop; not recorded before 2026-12-21), and each",
        "algorithm's decisions per second on pure-RL agents with a wall-clock budget are a second measure.",
        "Rows of agents from machines whose probes or rates differ were not given equal computation by",
        "equal minutes.",
        "",
        "| machine (platform) | agents | speed probe: MLP step (ms), Python loop (ms), median | "
        "decisions / s of pure-RL agents on a wall-clock budget (median) |",
        "|---|---|---|---|",
    ]
    for platform, members in groups.items():
        probes = [speed for _, speed in members if speed]
        probe = (
            f"{np.median([p['torch_ms'] for p in probes]):.1f}, {np.median([p['python_ms'] for p in probes]):.1f} "
            f"({_agents(len(probes))})"
            if probes
            else "not recorded"
        )
        rates: dict[str, list[float]] = {}
        for run, _ in members:
            if run.get("kind", "agent") == "agent" and run.get("wall_clock_budget"):
                rates.setdefault(agent_label(run), []).append(run["timesteps"] / max(run["train_seconds"], 1e-9))
        rate = (
            "; ".join(
                f"{algorithm_title(algo)} {np.median(rates[algo]):,.0f} ({_agents(len(rates[algo]))})"
                for algo in algorithm_order(rates)
            )
            or "none"
        )
        lines.append(f"| {platform} | {len(members)} | {probe} | {rate} |")
    return [*lines, ""]


def learning_curve_figure(results: dict[str, Any], env_id: str, path: Path) -> bool:
    """Score against the optimum vs agent decisions (log axis) and vs wall-clock: median over seeds, 95 % band."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4))
    drawn = False
    algos = algorithm_order(agent_label(run) for run in results["agents"] if run["env_id"] == env_id)
    for panel, axis_name in zip(axes, ("decisions", "minutes"), strict=True):
        for index, algo in enumerate(algos):
            color = f"C{index}"
            curves = [curve_points(run, axis_name) for run in runs_of(results, env_id, algo)]
            curves = [c for c in curves if c]
            if not curves:
                continue
            grid = sorted({x for curve in curves for x, _ in curve})
            values = np.array([np.interp(grid, [x for x, _ in c], [v for _, v in c]) for c in curves])
            title = algorithm_title(algo)
            panel.plot(grid, np.median(values, axis=0), color=color, label=f"{title}: median of {seeds_text(len(curves))}")
            if len(curves) > 1:
                intervals = task_intervals({str(i): column for i, column in enumerate(values.T)}, "median", seed=0)
                band = np.array([[interval.low, interval.high] for interval in intervals.values()])
                what = next(iter(intervals.values())).label
                panel.fill_between(grid, band[:, 0], band[:, 1], color=color, alpha=0.2, label=f"{title}: {what}")
            drawn = True
        panel.axhline(1.0, color="k", lw=0.8, ls=":", label="optimum")
    if not drawn:
        plt.close(fig)
        return False
    reference = results["references"].get(env_id)
    axes[0].set(xlabel="agent decisions (env steps / action repeat), log", ylabel="score (1.0 = optimal)", ylim=(0, 1.05))
    axes[0].set_xscale("log")
    axes[1].set(xlabel="wall-clock of the run (min; training and validation evaluations)", ylabel="score", ylim=(0, 1.05))
    save_figure(fig, axes, f"{env_id}: {reference['title']}" if reference else env_id, path)
    return True


def invocation_lines(invocations: list[dict[str, Any]]) -> list[str]:
    """One line per distinct command and machine: how often it ran, from when to when, at which commits."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for invocation in invocations:
        groups.setdefault((invocation.get("command", "n/a"), invocation.get("machine", "n/a")), []).append(invocation)
    lines = []
    for (command, machine), runs in groups.items():
        dates = [run.get("date", "n/a") for run in runs]
        when = dates[0] if len(runs) == 1 else f"{len(runs)} invocations (the sweep resumed), {dates[0]} to {dates[-1]}"
        commits = list(dict.fromkeys(str(run.get("git_commit", "n/a"))[:12] for run in runs))
        versions = sorted({str(run.get("package_version", "n/a")) for run in runs})
        lines.append(
            f"- `{command}`: {when}; {machine}; package version {', '.join(versions)}, "
            f"git commit{'s' if len(commits) > 1 else ''} {', '.join(f'`{c}`' for c in commits)}"
        )
    return lines


def presets_by_problem(results: dict[str, Any]) -> dict[str, list[str]]:
    """The presets with a reference file, grouped by problem in the registry's order."""
    grouped: dict[str, list[str]] = {name: [] for name in PROBLEMS}
    for env_id, reference in sorted(results["references"].items()):
        grouped.setdefault(reference["kind"], []).append(env_id)
    return {name: presets for name, presets in grouped.items() if presets}


def errata_lines(results: dict[str, Any]) -> list[str]:
    """The report's "Errata of the papers": each problem's section states its errata file (none: no lines)."""
    errata = {name: data for name, data in results["errata"].items() if name in SECTIONS}
    if not errata:
        return []
    lines = [
        "## Errata of the papers",
        "",
        "Where the papers' claims or formulas disagree with what the project computes. Every number below is "
        "computed by the benchmark from the project's solvers (`references/errata__<problem>.json` of the results "
        "folder); none is typed into the report.",
        "",
    ]
    order = [name for name in PROBLEMS if name in errata] + sorted(set(errata) - set(PROBLEMS))
    for name in order:
        lines += SECTIONS[name].errata_text(errata[name])
    return lines


# ---------------------------------------------------------------------- the report
def row_kind_lines(labels: set[str]) -> list[str]:
    """What the rows other than plain RL are: the searched rows (pure RL) and the guided ones (with the optimum)."""
    lines = []
    if any(is_searched(label) for label in labels):
        lines += [
            "Rows '... + output-layer search' are pure RL: after RL, in the last share of the same wall-clock budget,",
            "a hill climb on the output layer of the run's best model, scored on its deterministic validation",
            "episodes (`agents/search.py`); they are not pooled with the algorithm's own row.",
        ]
    if any(is_guided(label) for label in labels):
        lines += [
            "Rows marked (guided) used the optimum in training (`agents/guided/`) and are never pooled with pure RL.",
        ]
    return ["", *lines] if lines else []


def _preamble(results: dict[str, Any], grouped: dict[str, list[str]], name: str, out: Path) -> list[str]:
    """The title, the invocations that made the results, and the score of each problem."""
    meta = results["meta"]
    lines = [f"# elastic-joint-gym benchmark: `{meta.get('protocol', name)}` protocol", ""]
    invocations = invocations_of(meta)
    lines += invocation_lines(invocations)
    if invocations:
        lines += [f"- rebuild this report from the result files: `ejgym report {results['folder']} --out {out}`", ""]
    lines += ["Scores (1.0 = optimal):", ""]
    return lines + [f"- {PROBLEMS[problem].score_definition}" for problem in grouped if problem in PROBLEMS]


def build_report(results_folder: str | Path, out: str | Path) -> Path:
    """Write ``report.md`` and ``figures/*.png`` under ``out`` from the result files; returns the report path."""
    everything = load_results(results_folder)
    # the tables score the measured protocol's records only; the old protocol's are named in one line
    results = {**everything, "agents": [run for run in everything["agents"] if is_measured(run)]}
    summary = results_summary(everything)
    out = Path(out)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    rows: Rows = agent_rows(results)
    grouped = presets_by_problem(results)
    unknown = sorted(set(grouped) - set(SECTIONS))
    if unknown:
        raise ValueError(f"{results['folder']}: result files of problems without a report section: {', '.join(unknown)}")
    lines = _preamble(results, grouped, Path(results_folder).name, out)
    lines += [
        "",
        "Agents are scored on their unit's test episodes (seeds disjoint from the validation episodes that chose the",
        "selected model), every episode against its own optimum. The tables' headline is the selected model; the",
        "final model (at the end of the budget) is given beside it. Every interval states what it is and its n: with",
        "fewer than 5 seeds a bootstrap interval is a range of resamples, not a confidence interval.",
        *old_protocol_line(everything["agents"]),
        *row_kind_lines({agent_label(run) for run in results["agents"]}),
        "",
        "## Summary",
        "",
    ]
    for name, presets in grouped.items():
        lines += SECTIONS[name].summary(results, rows, presets, PROBLEMS[name].title if name in PROBLEMS else name)
    lines.append("")
    for name, presets in grouped.items():
        section = SECTIONS[name]
        lines += [f"## {PROBLEMS[name].title if name in PROBLEMS else name}", ""]
        lines += [*section.table(results, rows, presets), ""]
        lines += section.table_notes(results, presets)
        lines += section.figures(results, rows, presets, figures)
    lines += algorithm_lines(summary, results)
    lines += selected_final_lines(summary, results)
    lines += aggregate_lines(summary, figures)
    lines += efficiency_lines(results)
    lines += robustness_lines(results)
    lines += errata_lines(results)
    lines += track_lines(everything, figures)
    lines += budget_lines(everything)
    curve_lines = []
    for env_id in sorted({env_id for env_id, _ in rows}):
        name = f"learning_{env_id}.png"
        if learning_curve_figure(results, env_id, figures / name):
            curve_lines += [f"![learning curve {env_id}](figures/{name})", ""]
    if curve_lines:
        lines += [
            "## Learning curves",
            "",
            "Score of the deterministic policy on the validation episodes during training (the median of its",
            "episodes; the old protocol's records: its one scored episode), median over seeds with the band it states.",
            "",
            *curve_lines,
        ]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return report
