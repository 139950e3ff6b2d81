"""The rows of the measured protocol (issue 26): every unit's selected and final policy scored on test episodes.

A record of this protocol (``agents/<unit>.json``, written by :mod:`experiments.units`) carries its test
episodes' scores for the selected model (chosen on validation episodes only) and the final model (at
the end of the budget), each normalised by the episode's own optimum. The rows group the records of
one (env id, algorithm, guided method) over seeds and give their statistics after Agarwal et al. (2021)
with :mod:`agents.statistics`: the median of the per-seed medians with a bootstrap interval over
seeds, the IQM of the pooled seeds x episodes with its own interval over seeds, and the label every
interval carries (``"95 % CI, n = 5 runs"``, or ``"bootstrap range, n = 3 runs: not a CI"``).

A record of the old protocol (no ``selected``/``final``/``test``) is not scored here: it is counted and
named in one line (:data:`OLD_PROTOCOL`).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from agents.statistics import DEFAULT_LEVEL, DEFAULT_REPS, Interval, ScoreTable, minimum_runs, task_intervals
from experiments.report_tools import agent_label, algorithm_order, is_guided, row_name

OLD_PROTOCOL = "record of the old protocol (no test episodes): not scored"
"""What the report says of a record without test episodes."""

Groups = dict[tuple[str, str], list[dict[str, Any]]]
"""Measured records by ``(env id, row label)`` (:func:`experiments.report_tools.agent_label`), sorted by seed."""


def is_measured(run: dict[str, Any]) -> bool:
    """Whether a record is of the measured protocol: test episodes, the selected and the final model."""
    selected = run.get("selected")
    return (
        isinstance(run.get("test"), dict)
        and isinstance(selected, dict)
        and isinstance(selected.get("evaluation"), dict)
        and isinstance(run.get("final"), dict)
    )


def unit_name(run: dict[str, Any]) -> str:
    """The unit of a record: the stem of its file (set by :func:`experiments.report.load_results`)."""
    return str(run.get("unit") or f"{run['env_id']}__{agent_label(run)}__{run['seed']}")


def measured_groups(runs: list[dict[str, Any]]) -> Groups:
    """The measured records by ``(env id, row label)``, each group sorted by seed."""
    groups: Groups = defaultdict(list)
    for run in runs:
        if is_measured(run):
            groups[(run["env_id"], agent_label(run))].append(run)
    return {key: sorted(group, key=lambda run: run["seed"]) for key, group in sorted(groups.items())}


def old_records(runs: list[dict[str, Any]]) -> list[str]:
    """The units of the records that are not of the measured protocol."""
    return sorted(unit_name(run) for run in runs if not is_measured(run))


def old_protocol_line(runs: list[dict[str, Any]]) -> list[str]:
    """One line naming how many records are of the old protocol (none: no line)."""
    old = old_records(runs)
    if not old:
        return []
    shown = ", ".join(f"`{name}`" for name in old[:3]) + (f" and {len(old) - 3} more" if len(old) > 3 else "")
    return [f"{len(old)} agent record{'s' if len(old) != 1 else ''} ({shown}): {OLD_PROTOCOL}."]


# ---------------------------------------------------------------------- scores and statistics
def episode_scores(evaluation: dict[str, Any], where: str) -> np.ndarray:
    """The per-episode scores of an evaluation (its ``episodes[i].score``), checked finite."""
    try:
        scores = np.array([float(episode["score"]) for episode in evaluation["episodes"]], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{where}: every test episode needs a numeric score") from None
    if scores.size == 0 or not np.all(np.isfinite(scores)):
        raise ValueError(f"{where}: the test episodes' scores must be finite and at least one (a failed episode scores 0)")
    return scores


def score_matrix(runs: list[dict[str, Any]], part: str) -> np.ndarray | None:
    """Seeds x test episodes of ``part`` (``"selected"``, ``"final"``, ``"clone"``); None where a seed lacks it.

    Seeds with different episode counts are cut to the fewest (the rows state ``test_episodes``).
    """
    rows = []
    for run in runs:
        holder = (run.get("guided") or {}) if part == "clone" else run
        evaluation = (holder.get(part) or {}).get("evaluation")
        if not isinstance(evaluation, dict):
            return None
        rows.append(episode_scores(evaluation, f"{unit_name(run)}: {part}.evaluation"))
    count = min(len(row) for row in rows)
    return np.stack([row[:count] for row in rows])


def interval_json(interval: Interval) -> dict[str, Any]:
    """An interval's ends, its level (None: not a confidence interval), n and its label."""
    return {
        "estimate": interval.estimate,
        "low": interval.low,
        "high": interval.high,
        "level": interval.level,
        "n_runs": interval.n_runs,
        "label": interval.label,
        "method": interval.method,
    }


def pooled_iqm_interval(matrix: np.ndarray, level: float = DEFAULT_LEVEL, reps: int = DEFAULT_REPS, seed: int = 0) -> Interval:
    """The IQM of the pooled seeds x episodes, with a percentile bootstrap over seeds (episodes stay with their seed)."""
    runs = matrix.shape[0]
    rng = np.random.default_rng(seed)
    estimate = float(scipy.stats.trim_mean(matrix.ravel(), 0.25))
    picks = rng.integers(0, runs, size=(reps, runs))
    replicates = scipy.stats.trim_mean(matrix[picks].reshape(reps, -1), 0.25, axis=1)
    half = (1.0 - level) / 2.0
    low, high = np.quantile(replicates, [half, 1.0 - half])
    claimed = level if runs >= minimum_runs(level) else None
    method = "percentile bootstrap over seeds of the IQM of pooled seeds x episodes"
    if claimed is None:
        method += " (too few runs: a range of resamples, not a confidence interval)"
    return Interval(estimate, float(min(low, estimate)), float(max(high, estimate)), claimed, runs, method, reps=reps)


def policy_statistics(matrix: np.ndarray) -> dict[str, Any]:
    """Median of the per-seed medians with its interval over seeds; the IQM of pooled seeds x episodes with its own."""
    median = task_intervals(ScoreTable({"task": matrix}), "median", episode_statistic="median", seed=0)["task"]
    iqm = pooled_iqm_interval(matrix)
    return {
        "median": median.estimate,
        "iqm": iqm.estimate,
        "ci95": interval_json(median),
        "iqm_ci95": interval_json(iqm),
        "mean": float(matrix.mean()),
    }


# ---------------------------------------------------------------------- rows
def _common(values: list[Any]) -> Any:
    """The one value every seed shares, else the median (numbers) or the list."""
    distinct = list(dict.fromkeys(values))
    if len(distinct) == 1:
        return distinct[0]
    numbers = [v for v in values if isinstance(v, int | float) and not isinstance(v, bool)]
    return int(np.median(numbers)) if len(numbers) == len(values) else distinct


def resolve_path(path: str, folder: Path) -> Path | None:
    """A recorded path as it exists: absolute, or from the protocol folder, the working directory or its ancestors.

    The benchmark records its shipped models relative to the protocol folder ``folder``.
    """
    candidate = Path(path)
    places = [candidate]
    if not candidate.is_absolute():
        places = [folder / candidate, Path.cwd() / candidate, *(ancestor / candidate for ancestor in folder.resolve().parents)]
    return next((place for place in places if place.exists()), None)


def _median_of(runs: list[dict[str, Any]], key: str) -> float | None:
    values = [run.get(key) for run in runs]
    return float(np.median(values)) if all(isinstance(v, int | float) for v in values) else None


def _shipped(runs: list[dict[str, Any]], folder: Path) -> tuple[list[dict[str, Any]], list[str]]:
    shipped, missing = [], []
    for run in runs:
        entry: dict[str, Any] = {"seed": run["seed"], "unit": unit_name(run)}
        for part in ("selected", "final"):
            path = (run.get("shipped") or {}).get(part)
            found = resolve_path(str(path), folder) if path is not None else None
            entry[part] = str(found) if found is not None else path  # a path that exists from here, or the recorded one
            if found is None:
                missing.append(f"{unit_name(run)}: {part} ({path or 'not recorded'})")
        shipped.append(entry)
    return shipped, missing


def _part_median(run: dict[str, Any], part: str, key: str = "evaluation", unit: str | None = None) -> float | None:
    evaluation = (run.get(part) or {}).get(key)
    if not isinstance(evaluation, dict):
        return None
    return float(np.median(episode_scores(evaluation, f"{unit or unit_name(run)}: {part}.{key}")))


def _per_seed(run: dict[str, Any]) -> dict[str, Any]:
    guided = run.get("guided") or {}
    entry = {
        "seed": run["seed"],
        "unit": unit_name(run),
        "selected": _part_median(run, "selected"),
        "final": _part_median(run, "final"),
        "selected_timesteps": (run.get("selected") or {}).get("timesteps"),
        "final_timesteps": (run.get("final") or {}).get("timesteps"),
        "nominal": _part_median(run, "selected", "nominal"),
        "checkpoints_compared": run.get("checkpoints_compared"),
        "decisions": run.get("timesteps"),
    }
    if guided.get("clone"):
        entry["clone"] = _part_median(guided, "clone", unit=f"{unit_name(run)}: guided")
        entry["selected_is_clone"] = bool(guided.get("selected_is_clone"))
    return entry


def measured_row(label: str, runs: list[dict[str, Any]], folder: Path) -> dict[str, Any]:
    """One row over its seeds: the JSON summary's entry (see :func:`experiments.summary.results_summary`)."""
    selected, final = score_matrix(runs, "selected"), score_matrix(runs, "final")
    assert selected is not None  # is_measured
    per_seed = [_per_seed(run) for run in runs]
    shipped, missing = _shipped(runs, folder)
    budgets = [run.get("budget") or {} for run in runs]
    nominal = [entry["nominal"] for entry in per_seed if entry["nominal"] is not None]
    row: dict[str, Any] = {
        "kind": "guided" if is_guided(label) else "agent",
        "row": row_name(label, runs),
        "algo": runs[0]["algo"],
        "pure_rl": bool(runs[0].get("pure_rl", not is_guided(label))),
        "seeds": len(runs),
        "test_episodes": int(selected.shape[1]),
        "test_first_seed": _common([(run.get("test") or {}).get("first_seed") for run in runs]),
        "per_seed": per_seed,
        "selected": policy_statistics(selected),
        "final": policy_statistics(final) if final is not None else None,
        "budget_decisions": _common([b.get("decisions", run.get("timesteps")) for b, run in zip(budgets, runs, strict=True)]),
        "update_ratio": _common([b.get("update_ratio") for b in budgets]),
        "budget_source": _common([b.get("source") for b in budgets]),
        "decisions": _common([run.get("timesteps") for run in runs]),
        "checkpoints_compared": _common([run.get("checkpoints_compared") for run in runs]),
        "train_seconds": _median_of(runs, "train_seconds"),
        "cpu_seconds": _median_of(runs, "cpu_seconds"),
        "shipped": shipped,
        "shipped_missing": missing,
        "nominal": {"median": float(np.median(nominal)) if nominal else None, "seeds": len(nominal)},
    }
    if is_guided(label):
        clone = score_matrix(runs, "clone")
        row["clone"] = policy_statistics(clone) if clone is not None else None
        chosen = sum(bool((run.get("guided") or {}).get("selected_is_clone")) for run in runs)
        row["selected_is_clone"] = {"seeds": chosen, "of": len(runs)}
    return row


def measured_rows(results: dict[str, Any]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per env id, its measured rows by row label, in table order."""
    folder = Path(results.get("folder", "."))
    groups = measured_groups(results["agents"])
    rows: dict[str, dict[str, dict[str, Any]]] = {}
    for env_id in sorted({env_id for env_id, _ in groups}):
        labels = algorithm_order(label for eid, label in groups if eid == env_id)
        rows[env_id] = {label: measured_row(label, groups[(env_id, label)], folder) for label in labels}
    return rows


def robustness(results: dict[str, Any], runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The track evaluations of a row's units (``evaluations/*.json`` whose ``job.agent`` is one of them), by track."""
    units = {unit_name(run) for run in runs}
    tracks: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for item in results.get("evaluations", []):
        if item.get("job", {}).get("agent") in units:
            tracks[f"{item['track']} ({item['kind']})"].append(item)
    return {
        track: {
            "track": items[0]["track"],
            "kind": items[0]["kind"],
            "units": len(items),
            "episodes": int(sum(len(item["evaluation"]["episodes"]) for item in items)),
            "median": float(np.median([item["evaluation"]["summary"]["median"] for item in items])),
            "success_rate": float(np.mean([item["evaluation"]["summary"]["success_rate"] for item in items])),
        }
        for track, items in sorted(tracks.items())
    }
