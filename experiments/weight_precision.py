"""``ejgym diagnose weights``: what storing the shipped agents' weights at a lower precision would change.

Issue 26 asked for the shipped agents within about 60 MB; the measured campaign's 710 agents (616 distinct
networks of 256 x 256 hidden units, float32) take about 180 MB. Storing the weight matrices as float16 or int8
(:mod:`agents.shipping.precision`) would take a half or a quarter, but the rounded networks are other policies.
This study plays every distinct shipped network of a protocol's measured units on its unit's **validation**
episodes (never the test episodes: this is a measurement that may shape a decision) as stored and at each lower
precision, and reports, per env, how far the scores move: per agent the change of its median and each episode's
change, and the bytes each precision would take.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluate import evaluate_shipped, load_shipped
from agents.shipping.precision import PRECISIONS, stored_bytes
from experiments.measured import episode_scores, resolve_path, unit_name
from experiments.reevaluate import env_groups, measured_units, unit_env

CHANGED = 1e-3
"""An episode whose score moves by more than this counts as changed (a thousandth of the optimum)."""


def _networks(folder: Path, record: dict[str, Any]) -> list[tuple[str, Path]]:
    """The distinct shipped folders of a unit, each with the parts it is (``"selected"``, ``"final"`` or both)."""
    found: dict[Path, list[str]] = {}
    for part in ("selected", "final"):
        recorded = (record.get("shipped") or {}).get(part)
        where = resolve_path(str(recorded), folder) if recorded else None
        if where is None:
            raise ValueError(f"{unit_name(record)}: shipped {part} folder {recorded or '(not recorded)'} missing")
        found.setdefault(Path(where).resolve(), []).append(part)
    return [("+".join(parts), where) for where, parts in found.items()]


def _validation(record: dict[str, Any], episodes: int | None) -> tuple[int, int]:
    """The first seed and the count of the unit's validation episodes (the first ``episodes`` of them)."""
    validation = record.get("validation") or {}
    try:
        first, count = int(validation["first_seed"]), int(validation["episodes"])
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{unit_name(record)}: the record names no validation episodes (validation.first_seed)") from None
    return first, count if episodes is None else min(count, episodes)


def study_units(folder: Path, records: list[dict[str, Any]], episodes: int | None) -> list[dict[str, Any]]:
    """Each distinct shipped network of ``records`` on its validation episodes at every precision (a worker's task)."""
    rows = []
    for record in records:
        env_id, kwargs = unit_env(record)
        first, count = _validation(record, episodes)
        for parts, where in _networks(folder, record):
            scores = {
                precision: episode_scores(
                    evaluate_shipped(where, count, first, env_id, kwargs, weights=precision).as_dict(),
                    f"{unit_name(record)} {parts} at {precision}",
                ).tolist()
                for precision in PRECISIONS
            }
            policy = load_shipped(where)
            rows.append(
                {
                    "unit": unit_name(record),
                    "env_id": env_id,
                    "parts": parts,
                    "folder": str(where),
                    "first_seed": first,
                    "episodes": count,
                    "scores": scores,
                    "bytes": {precision: stored_bytes(policy, precision) for precision in PRECISIONS},
                }
            )
    return rows


def _study_task(folder: Path, records: list[dict[str, Any]], episodes: int | None) -> list[dict[str, Any]] | str:
    """:func:`study_units` in a worker: its rows, or the message of the ``ValueError`` a bad file raised."""
    try:
        return study_units(folder, records, episodes)
    except ValueError as error:
        return str(error)


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per env and over all: the networks, and for each lower precision how far their scores moved.

    For one network, ``change_of_median`` is its median score at the precision minus its median as stored; over
    the networks of an env: the median of those changes, the lowest and the highest; ``largest_episode_drop``: the
    most any one episode lost; ``episodes_changed``: the share of episodes that moved by more than :data:`CHANGED`;
    ``networks_changed``: the share of networks whose median moved by more than it.
    """

    def block(members: list[dict[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {
            "networks": len(members),
            "episodes": int(sum(row["episodes"] for row in members)),
            "bytes": {p: int(sum(row["bytes"][p] for row in members)) for p in PRECISIONS},
        }
        for precision in PRECISIONS[1:]:
            medians, episode_changes = [], []
            for row in members:
                stored = np.asarray(row["scores"]["float32"])
                rounded = np.asarray(row["scores"][precision])
                medians.append(float(np.median(rounded) - np.median(stored)))
                episode_changes.append(rounded - stored)
            changes = np.concatenate(episode_changes)
            medians_array = np.asarray(medians)
            out[precision] = {
                "median_change_of_median": float(np.median(medians_array)),
                "lowest_change_of_median": float(medians_array.min()),
                "highest_change_of_median": float(medians_array.max()),
                "largest_episode_drop": float(max(0.0, -changes.min())),
                "episodes_changed": float(np.mean(np.abs(changes) > CHANGED)),
                "networks_changed": float(np.mean(np.abs(medians_array) > CHANGED)),
            }
        return out

    envs: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        envs.setdefault(row["env_id"], []).append(row)
    return {"all": block(rows), "by_env": {env_id: block(members) for env_id, members in sorted(envs.items())}}


def study(
    folder: str | Path,
    units: str | None = None,
    episodes: int | None = None,
    jobs: int = 1,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Play every distinct shipped network of ``folder``'s measured units on its validation episodes at each precision.

    ``units``: a glob of unit names (all without it); ``episodes``: the first so many validation episodes of each
    unit (all without it); ``jobs`` > 1: the units of one env are one spawned process's task. Returns the per-network
    rows and their :func:`summary`.
    """
    folder = Path(folder)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"--jobs must be an integer >= 1, got {jobs!r}")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ValueError(f"--episodes must be an integer >= 1, got {episodes!r}")
    found = measured_units(folder, units)
    if not found:
        what = f" matching --units {units!r}" if units is not None else ""
        raise ValueError(f"results: {folder / 'agents'} holds no unit of the measured protocol{what} (with shipped agents)")
    records = [record for _, record in found]
    if jobs == 1:
        rows = []
        for record in records:
            rows.extend(study_units(folder, [record], episodes))
            if log is not None:
                log(f"{unit_name(record)}: done")
    else:
        from experiments.processes import Task, run_in_workers

        groups = env_groups(records, lambda record: record)
        done: dict[str, list[dict[str, Any]] | str] = {}

        def finished(key: str, result: list[dict[str, Any]] | str) -> None:
            done[key] = result
            if log is not None and not isinstance(result, str):
                log(f"{key}: {len(result)} networks done")

        tasks = [Task(key, _study_task, (folder, members, episodes)) for key, members in groups.items()]
        run_in_workers(tasks, jobs, finished)
        refused = [result for result in done.values() if isinstance(result, str)]
        if refused:
            raise ValueError(refused[0])  # a bad file, as in one process: one line, not a worker's traceback
        order = {unit_name(record): i for i, record in enumerate(records)}
        played = [row for result in done.values() if not isinstance(result, str) for row in result]
        rows = sorted(played, key=lambda row: order[row["unit"]])
    head = {"results": str(folder), "episodes": "validation", "precisions": list(PRECISIONS)}
    return {**head, **summary(rows), "networks": rows}
