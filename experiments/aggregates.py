"""Per problem, over its presets: each row's IQM with interval, its performance profile, probabilities of improvement.

The scores are the selected models' per-episode test scores (normalised by each episode's optimum), one
:class:`agents.statistics.ScoreTable` per row: ``preset -> seeds x episodes``. As in rliable, each run
(seed) is reduced to the mean of its episodes and the aggregate IQM pools runs x presets, with a
stratified bootstrap over runs. Pure-RL rows are compared with each other; guided rows (trained with
the optimum) are compared with the pure-RL ones apart, never pooled with them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.statistics import ScoreTable, aggregate_interval, performance_profile, probability_of_improvement
from experiments.measured import interval_json, measured_groups, score_matrix
from experiments.report_tools import algorithm_order, is_guided, row_name

TAUS = np.round(np.linspace(0.0, 1.0, 21), 10)
"""Score thresholds of the performance profiles."""


def _tables(results: dict[str, Any], presets: list[str]) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, str]]:
    """Per row label, its selected models' scores on the problem's presets it was trained on; each label's name."""
    groups = measured_groups(results["agents"])
    tables: dict[str, dict[str, np.ndarray]] = {}
    runs_of: dict[str, list[dict[str, Any]]] = {}
    for (env_id, label), runs in groups.items():
        if env_id in presets:
            matrix = score_matrix(runs, "selected")
            if matrix is not None:
                tables.setdefault(label, {})[env_id] = matrix
                runs_of.setdefault(label, []).extend(runs)
    ordered = algorithm_order(tables)
    return {label: tables[label] for label in ordered}, {label: row_name(label, runs_of[label]) for label in ordered}


def _row_aggregate(table: dict[str, np.ndarray]) -> dict[str, Any]:
    scores = ScoreTable(table)
    entry: dict[str, Any] = {"presets": list(table), "seeds": {task: int(m.shape[0]) for task, m in table.items()}}
    try:
        entry["iqm"] = interval_json(aggregate_interval(scores, "iqm", seed=0))
    except ValueError as error:  # unequal seed counts over the presets: the pooled IQM is not defined
        entry["iqm"] = {"error": str(error)}
    profile = performance_profile(scores, TAUS, seed=0)
    entry["profile"] = {
        "taus": [float(t) for t in profile.taus],
        "fraction": [float(v) for v in profile.fraction],
        "low": [float(v) for v in profile.low],
        "high": [float(v) for v in profile.high],
        "label": ("95 % band" if profile.level is not None else "bootstrap range: not a confidence band")
        + f", n = {profile.n_runs} runs x {profile.n_tasks} tasks",
    }
    return entry


def _improvement(x: dict[str, np.ndarray], y: dict[str, np.ndarray]) -> dict[str, Any] | None:
    common = [task for task in x if task in y]
    if not common:
        return None
    interval = probability_of_improvement({t: x[t] for t in common}, {t: y[t] for t in common}, seed=0)
    return {**interval_json(interval), "presets": common}


def problem_aggregates(results: dict[str, Any], presets: list[str]) -> dict[str, Any]:
    """The aggregates of one problem's presets (see the module docstring)."""
    tables, names = _tables(results, presets)
    pure = [label for label in tables if not is_guided(label)]
    guided = [label for label in tables if is_guided(label)]
    improvement = {}
    for i, x in enumerate(pure):
        for y in pure[i + 1 :]:
            found = _improvement(tables[x], tables[y])
            if found is not None:
                improvement[f"{x} > {y}"] = {"rows": [names[x], names[y]], **found}
    versus = {}
    for g in guided:
        for p in pure:
            found = _improvement(tables[g], tables[p])
            if found is not None:
                versus[f"{g} > {p}"] = {"rows": [names[g], names[p]], **found}
    return {
        "presets": presets,
        "rows": {label: {"row": names[label], **_row_aggregate(table)} for label, table in tables.items()},
        "probability_of_improvement": improvement,
        "guided_vs_pure": versus,
    }
