"""``ejgym diagnose rest-to-rest``: at which decisions a rest-to-rest agent's scored episode lost its env steps."""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.problems import problem_of
from agents.problems.rest_to_rest import episode_feedback
from experiments.commands.arguments import integer, path
from experiments.report_tools import decision_period
from optimal.rest_to_rest.feedback import earliest_arrivals

PARENT = "diagnose"
"""Below ``ejgym diagnose`` (:mod:`experiments.cli` finds it here)."""

DESCRIPTION = (
    "For each agent result file of the rest-to-rest task (results/<protocol>/agents/*.json), replay its scored "
    "episode's recorded decision states through the exact discrete-time optimum: at decision k, k * hold + N*(x_k) "
    "is the earliest env step at which the goal box can still be reached by a policy that decides when the agent "
    "does (every hold env steps, the agent's action repeat). An optimal agent keeps it at its first value (the held "
    "optimum); each rise is the env steps lost by the decision before it. Prints JSON: per file the arrival, the "
    "held optimum, the earliest arrival at every decision and the decisions that lost steps."
)


def diagnose(path: Path, episode_index: int = 0) -> dict[str, Any]:
    """The earliest arrivals along one scored episode of the agent result file at ``path``."""
    try:
        run = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not a readable JSON result file ({error})") from error
    episodes = run.get("evaluation", {}).get("episodes") if isinstance(run, dict) else None
    if not episodes or "config" not in run:
        raise ValueError(f"{path}: not an agent's result file (no scored episodes, or no training config)")
    if not 0 <= episode_index < len(episodes):
        raise ValueError(f"--episode must lie in [0, {len(episodes) - 1}] for {path}, got {episode_index}")
    episode = episodes[episode_index]
    if episode.get("task") != "rest-to-rest":
        raise ValueError(f"{path}: a {episode.get('task')!r} episode; this diagnosis is for the rest-to-rest task")
    if not episode.get("states") or not episode.get("actions"):
        raise ValueError(f"{path}: episode {episode_index} has no recorded trajectory (states and actions)")
    hold = decision_period(run)
    env = gym.make(run["evaluation"]["env_id"], **(run["evaluation"].get("env_kwargs") or {}))
    try:
        env.reset(seed=int(episode["seed"]))
        rebuilt = problem_of(env).episode(env)
    finally:
        env.close()
    states = np.asarray(episode["states"], dtype=np.float64)
    if not np.allclose(states[0], rebuilt.initial_state, rtol=1e-12, atol=1e-12) or rebuilt.target != episode["target"]:
        raise ValueError(f"{path}: the env reset with seed {episode['seed']} is not the recorded episode's start")
    arrivals = earliest_arrivals(episode_feedback(rebuilt, hold), states[: len(episode["actions"])])
    dt = rebuilt.task.dt
    lost = [
        [k, after - before]
        for k, (before, after) in enumerate(itertools.pairwise(arrivals))
        if before is not None and after is not None and after > before
    ]
    return {
        "file": str(path),
        "env_id": run["evaluation"]["env_id"],
        "episode": episode_index,
        "hold": hold,
        "arrived": bool(episode["success"]),
        "arrival_steps": round(float(episode["time"]) / dt) if episode["success"] else None,
        "env_optimum_steps": episode.get("lp_steps"),
        "held_optimum_steps": arrivals[0],
        "earliest_arrivals": arrivals,
        "lost": [{"decision": k, "steps": steps} for k, steps in lost],
    }


def run(args: argparse.Namespace) -> int:
    """Print the diagnosis of each file as one JSON list."""
    if not args.files:
        raise ValueError("give at least one agent result file")
    print(json.dumps([diagnose(Path(name), args.episode) for name in args.files], indent=1))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``rest-to-rest`` under ``ejgym diagnose``."""
    parser = subparsers.add_parser(
        "rest-to-rest", help="the decisions at which an agent's episode lost env steps", description=DESCRIPTION
    )
    parser.add_argument("files", nargs="+", metavar="FILE", type=path, help="agent result files (results/full/agents/*.json)")
    parser.add_argument("--episode", type=integer(0), default=0, help="which scored episode of each file (default 0)")
    parser.set_defaults(handler=run)
