"""``ejgym report DIR --reevaluate``: re-score every unit's shipped agents on the unit's own test episodes.

A unit of the measured protocol records where its selected and final models were shipped
(``record["shipped"]``: folders of ``policy.json`` + ``policy.npz``, read as data by
:func:`agents.evaluate.evaluate_shipped`) and the per-episode scores of both on its test episodes
(``record["test"]``: ``episodes`` from ``first_seed``, on the env id and keyword arguments of
``record["job"]``). Re-scoring runs each shipped agent on those episodes again and compares episode by
episode: a unit passes when every episode's score is its recorded one within :data:`TOLERANCE`.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluate import evaluate_shipped
from experiments.measured import episode_scores, is_measured, resolve_path, unit_name
from experiments.result_files import load_agent

TOLERANCE = 1e-9
"""Largest admitted difference between a recorded and a re-scored episode score."""


@dataclass(frozen=True)
class Rescored:
    """One shipped agent of one unit, re-scored on the unit's test episodes."""

    unit: str
    part: str
    recorded_median: float | None
    rescored_median: float | None
    largest_difference: float | None
    problem: str | None = None
    """Why it could not be compared (a missing folder, other episode seeds), else None."""

    @property
    def passed(self) -> bool:
        """Whether every episode re-scored to its recorded score within :data:`TOLERANCE`."""
        return self.problem is None and self.largest_difference is not None and self.largest_difference <= TOLERANCE

    def line(self) -> str:
        """One line of the command's output."""
        if self.problem is not None:
            return f"{self.unit} {self.part}: FAILED: {self.problem}"
        verdict = "ok" if self.passed else f"DIFFERS (more than {TOLERANCE:g})"
        return (
            f"{self.unit} {self.part}: recorded test median {self.recorded_median:.6f}, re-scored "
            f"{self.rescored_median:.6f}, largest per-episode difference {self.largest_difference:.3g}: {verdict}"
        )


def measured_units(folder: Path, units: str | None = None) -> list[tuple[str, dict[str, Any]]]:
    """The measured records of ``folder/agents`` whose unit matches the glob ``units`` (all without it)."""
    found = []
    for path in sorted((folder / "agents").glob("*.json")):
        record = load_agent(path)
        record.setdefault("unit", path.stem)
        if is_measured(record) and (units is None or fnmatch.fnmatchcase(path.stem, units)):
            found.append((path.stem, record))
    return found


def unit_env(record: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The env id and keyword arguments a unit's test (and validation) episodes run on: its job's."""
    job = record.get("job") or {}
    kwargs = job.get("env_kwargs") or {}
    return str(job.get("env_id", record["env_id"])), dict(kwargs)


def env_groups(items: list[Any], record_of: Callable[[Any], dict[str, Any]]) -> dict[str, list[Any]]:
    """``items`` by the env (id and keyword arguments) of their unit's record, in order: one worker's task each.

    The units of one env share its episodes' optima, solved once in the worker that plays them all.
    """
    groups: dict[str, list[Any]] = {}
    for item in items:
        env_id, kwargs = unit_env(record_of(item))
        groups.setdefault(f"{env_id} {sorted(kwargs.items())!r}", []).append(item)
    return groups


def rescore(
    record: dict[str, Any], part: str, folder: Path, episodes: int | None = None, played: dict[Any, Any] | None = None
) -> Rescored:
    """Re-score the shipped ``part`` (``"selected"`` or ``"final"``) of one record on its test episodes.

    ``episodes``: only the first so many test episodes (all without it), compared with their recorded scores; the
    medians are then those of these episodes. ``played``: evaluations already run in this pass, by shipped folder,
    env and episodes (a unit whose final model is its selected one ships one folder, played once and compared with
    both records).
    """
    unit = unit_name(record)
    recorded_evaluation = (record.get(part) or {}).get("evaluation")
    if not isinstance(recorded_evaluation, dict):
        return Rescored(unit, part, None, None, None, f"the record has no {part}.evaluation")
    if episodes is not None:
        if episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes!r}")
        recorded_evaluation = {**recorded_evaluation, "episodes": recorded_evaluation["episodes"][:episodes]}
    recorded = episode_scores(recorded_evaluation, f"{unit}: {part}.evaluation")
    path = (record.get("shipped") or {}).get(part)
    shipped = resolve_path(str(path), folder) if path else None
    if shipped is None:
        return Rescored(
            unit, part, float(np.median(recorded)), None, None, f"shipped folder {path or '(not recorded)'} missing"
        )
    test = record["test"]
    env_id, kwargs = unit_env(record)
    try:
        count = int(test["episodes"]) if episodes is None else min(int(test["episodes"]), episodes)
        key = (str(Path(shipped).resolve()), env_id, repr(sorted(kwargs.items())), count, int(test["first_seed"]))
        evaluation = None if played is None else played.get(key)
        if evaluation is None:
            evaluation = evaluate_shipped(shipped, episodes=count, seed=key[4], env_id=env_id, env_kwargs=kwargs)
            if played is not None:
                played[key] = evaluation
    except ValueError as error:
        return Rescored(unit, part, float(np.median(recorded)), None, None, str(error))
    rescored = episode_scores(evaluation.as_dict(), f"{unit}: re-scored {part}")
    recorded_seeds = [episode.get("seed") for episode in recorded_evaluation["episodes"]]
    rescored_seeds = [episode["seed"] for episode in evaluation.episodes]
    if len(rescored) != len(recorded) or (None not in recorded_seeds and recorded_seeds != rescored_seeds):
        return Rescored(
            unit, part, float(np.median(recorded)), float(np.median(rescored)), None,
            f"the recorded episodes (seeds {recorded_seeds[:3]}..., {len(recorded)}) are not the test set "
            f"(seeds {rescored_seeds[:3]}..., {len(rescored)})",
        )  # fmt: skip
    difference = float(np.max(np.abs(rescored - recorded)))
    return Rescored(unit, part, float(np.median(recorded)), float(np.median(rescored)), difference)


def _rescore_units(folder: Path, records: list[dict[str, Any]]) -> list[Rescored]:
    """Both shipped agents of each record, in order (a worker's task: the units of one env share its optima)."""
    outcomes: list[Rescored] = []
    for record in records:
        played: dict[Any, Any] = {}  # one unit's: its selected and final folder may be one
        outcomes.extend(rescore(record, part, folder, played=played) for part in ("selected", "final"))
    return outcomes


def reevaluate(
    folder: str | Path, units: str | None = None, log: Callable[[str], None] = print, jobs: int = 1
) -> list[Rescored]:
    """Re-score every shipped agent (selected and final) of the measured units of ``folder``; one line each.

    ``jobs`` > 1: the units of each env (and keyword arguments) are one task, run ``jobs`` at a time in spawned
    processes (:func:`experiments.processes.run_in_workers`), so that each episode's optimum is solved once per
    task; the lines are logged as each task ends, and the outcomes returned in the units' order.
    """
    folder = Path(folder)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"--jobs must be an integer >= 1, got {jobs!r}")
    found = measured_units(folder, units)
    if not found:
        what = f" matching --units {units!r}" if units is not None else ""
        raise ValueError(
            f"--reevaluate: {folder / 'agents'} holds no unit of the measured protocol{what} "
            "(records with test episodes and shipped agents)"
        )
    if jobs == 1:
        outcomes: list[Rescored] = []
        for _, record in found:
            for outcome in _rescore_units(folder, [record]):
                log(outcome.line())
                outcomes.append(outcome)
        return outcomes
    from experiments.processes import Task, run_in_workers

    groups = env_groups(found, lambda item: item[1])
    done: dict[str, Rescored] = {}

    def finished(_key: str, outcomes: list[Rescored]) -> None:
        for outcome in outcomes:
            log(outcome.line())
            done[f"{outcome.unit} {outcome.part}"] = outcome

    tasks = [Task(key, _rescore_units, (folder, [record for _, record in members])) for key, members in groups.items()]
    run_in_workers(tasks, jobs, on_result=finished)
    return [done[f"{unit_name(record)} {part}"] for _, record in found for part in ("selected", "final")]
