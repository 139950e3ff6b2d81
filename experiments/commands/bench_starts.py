"""``ejgym bench starts``: the sizing of the fixed presets' start regions, measured by their stated rule.

Each fixed preset draws its start at ``reset(seed=...)`` from a small region around the paper's start
(:data:`envs.START_REGIONS`). The rule that sizes it (issue 26, item 1; docs/environments.md): the region is the
smallest on its problem's grid such that

* replaying the nominal optimal open-loop sequence (the problem's replay policy, recorded on the episode of
  ``reset(options={"start": "nominal"})``) on the sizing episodes (reset seeds :data:`SIZING_SEED` ...
  ``+ N - 1``, a range used for nothing else) scores a median of at most :data:`REPLAY_MEDIAN`, so that a
  memorised trajectory does not pass for a policy;
* and the optimal control keeps the paper's switching structure over the region, checked at the region's probes.

If the structure changes before the replay median reaches the threshold, the region is the largest that keeps
it, and the preset is reported as a miss of the rule. What the grid, the region, the replay policy, the
structure and its probes are is each problem's (:meth:`agents.problems.base.Problem.start_sizing`); the command
sizes the presets of every problem that has one.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import envs
from agents.policies import OpenLoopPolicy
from agents.problems import PROBLEMS
from agents.problems.base import Problem, StartSizing
from agents.rollout import run_episodes
from agents.scoring import score_episodes
from envs.reset_options import NOMINAL_START
from experiments.commands.arguments import integer
from experiments.machine import machine_info

PARENT = "bench"
"""Below ``ejgym bench`` (:mod:`experiments.cli` finds it here)."""

SIZING_SEED = 3_000_000
"""The first reset seed of the sizing episodes (``SIZING_SEED ... SIZING_SEED + N - 1``; used for nothing else)."""
SIZING_EPISODES = 100
REPLAY_MEDIAN = 0.9
"""The replay median a region must reach (at most)."""
GRID_POINTS = 30
"""The most grid values tried per preset (``step, 2 step, ..., 30 step``)."""


def sized_problems() -> list[tuple[Problem, StartSizing]]:
    """Every problem with seeded starts and its sizing, in the registry's order."""
    return [(problem, sizing) for problem in PROBLEMS.values() if (sizing := problem.start_sizing()) is not None]


def fixed_presets() -> list[str]:
    """Every fixed preset of those problems, in the registry's order."""
    return [env_id for problem, _ in sized_problems() for env_id in problem.presets]


def preset_sizing(env_id: str) -> tuple[Problem, StartSizing]:
    """The problem of the fixed preset ``env_id`` and its sizing."""
    for problem, sizing in sized_problems():
        if env_id in problem.presets:
            return problem, sizing
    raise ValueError(f"not a fixed preset with seeded starts: {env_id!r}; those: {', '.join(fixed_presets())}")


def region_kwargs(env_id: str, size: float) -> dict[str, Any]:
    """The env keywords of the region of half-width ``size`` (in its problem's unit) around the nominal start."""
    return preset_sizing(env_id)[1].region(size)


def nominal_actions(env_id: str) -> np.ndarray:
    """The preset's optimal open-loop policy recorded on its nominal episode (``start="nominal"``)."""
    problem, sizing = preset_sizing(env_id)
    env = gym.make(env_id)
    policy = problem.policies[sizing.replay_policy].make(env)
    observation, _ = env.reset(options=NOMINAL_START)
    actions, state, start = [], None, np.ones(1, dtype=bool)
    while True:
        action, state = policy.predict(observation, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        action = np.asarray(action, dtype=np.float32).reshape(env.action_space.shape)
        actions.append(float(action[0]))
        observation, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return np.asarray(actions)


def replay_scores(env_id: str, kwargs: dict[str, Any], actions: np.ndarray, episodes: int) -> list[float]:
    """The scores of ``actions`` replayed open loop on the sizing episodes of ``env_id`` with the region ``kwargs``."""
    env = gym.make(env_id, **kwargs)
    records = run_episodes(OpenLoopPolicy(actions), env, episodes, seed=SIZING_SEED)
    env.close()
    return [float(entry["score"]) for entry in score_episodes(records)]


def structure_at(env_id: str, start: tuple[float, ...]) -> Any:
    """The optimum's switching structure from ``start`` (as the problem's sizing states both); ``None``: no optimum."""
    return preset_sizing(env_id)[1].structure_at(env_id, start)


def probes(env_id: str, size: float) -> list[tuple[float, ...]]:
    """Where the structure is checked over the region of half-width ``size``: the problem's probes."""
    return preset_sizing(env_id)[1].probes(size)


def size_preset(env_id: str, episodes: int = SIZING_EPISODES, log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Scan the grid of ``env_id`` (module docstring): the replay's region, the structure over it, the rule's region.

    The scan goes up the grid until the replay median reaches :data:`REPLAY_MEDIAN` (``replay_size``), checking the
    structure at each value, and stops early where some probe has no optimum at all (a region there would draw
    episodes without a yardstick). ``structure_size`` is the largest grid value up to which the structure is kept
    (0: not even at the first); ``rule_size`` is what the rule gives: ``replay_size`` if the structure is kept up
    to it, else ``structure_size`` (a miss).
    """
    started = time.perf_counter()
    sizing = preset_sizing(env_id)[1]
    nominal = structure_at(env_id, sizing.nominal_start)
    actions = nominal_actions(env_id)
    tried: list[dict[str, Any]] = []
    replay_size, structure_size, changed = None, 0.0, False
    for k in range(1, GRID_POINTS + 1):
        size = round(k * sizing.step, 10)
        found = {str(p): structure_at(env_id, p) for p in probes(env_id, size)}
        entry: dict[str, Any] = {"size": size, "structure_kept": all(value == nominal for value in found.values())}
        if not entry["structure_kept"]:
            entry["structures"] = found
        changed = changed or not entry["structure_kept"]
        structure_size = structure_size if changed else size
        if any(value is None for value in found.values()):
            entry["no_optimum"] = True
            tried.append(entry)
            break
        entry["replay_median"] = float(np.median(replay_scores(env_id, region_kwargs(env_id, size), actions, episodes)))
        tried.append(entry)
        if log is not None:
            kept = "kept" if entry["structure_kept"] else f"changed {found}"
            log(f"  {env_id} size {size:g}: replay median {entry['replay_median']:.3f}, structure {kept}")
        if entry["replay_median"] <= REPLAY_MEDIAN:
            replay_size = size
            break
    met = replay_size is not None and not changed
    rule_size = replay_size if met else structure_size
    registered = envs.START_REGIONS[env_id]
    return {
        "env_id": env_id,
        "nominal_structure": nominal,
        "replay_size": replay_size,
        "replay_median": tried[-1].get("replay_median") if replay_size is not None else None,
        "structure_size": structure_size,
        "rule_met": met,
        "rule_size": rule_size,
        "registered_size": registered,
        "registered_region": region_kwargs(env_id, registered),
        "tried": tried,
        "seconds": round(time.perf_counter() - started, 1),
    }


def measure(episodes: int = SIZING_EPISODES, presets: list[str] | None = None, verbose: bool = False) -> dict[str, Any]:
    """The sizing of every fixed preset (or of ``presets``) on ``episodes`` sizing episodes."""
    log = (lambda text: print(text, flush=True)) if verbose else None
    result: dict[str, Any] = {
        "rule": {
            "replay_median_at_most": REPLAY_MEDIAN,
            "sizing_seeds": [SIZING_SEED, SIZING_SEED + episodes - 1],
            **{name: value for _, sizing in sized_problems() for name, value in sizing.rule.items()},
        },
        "presets": {env_id: size_preset(env_id, episodes, log) for env_id in (presets or fixed_presets())},
    }
    result["machine"] = machine_info(episodes=episodes)
    return result


def _line(entry: dict[str, Any]) -> str:
    """One preset's result as a line."""
    sizing = preset_sizing(entry["env_id"])[1]
    unit, name = sizing.unit, sizing.symbol
    replay = (
        f"replay median {entry['replay_median']:.3f} at {name} = {entry['replay_size']:g} {unit}"
        if entry["replay_size"] is not None
        else "replay median never <= the threshold on the grid"
    )
    if entry["rule_met"]:
        verdict = f"structure {entry['nominal_structure']} kept: rule met"
    else:
        verdict = f"MISS: structure {entry['nominal_structure']} kept only up to {name} = {entry['structure_size']:g} {unit}"
    return f"{entry['env_id']:30s} {replay}; {verdict}; registered {name} = {entry['registered_size']:g} {unit}"


def run(args: argparse.Namespace) -> int:
    """Size and print."""
    result = measure(args.episodes, args.preset, verbose=not args.json)
    if args.json:
        print(json.dumps(result, indent=2, default=str))
    else:
        for entry in result["presets"].values():
            print(_line(entry))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym bench starts``."""
    grids = "; ".join(dict.fromkeys(sizing.grid for _, sizing in sized_problems()))
    parser = subparsers.add_parser(
        "starts",
        help="size the fixed presets' start regions by their rule (replay median and switching structure)",
        description=(
            f"For each fixed preset, scan its grid of start regions ({grids}) and print the smallest whose replay of "
            f"the nominal optimal open-loop sequence on the sizing episodes (seeds {SIZING_SEED:,} on) scores a median <= "
            f"{REPLAY_MEDIAN:g} while the optimum keeps the paper's switching structure, beside the registered one."
        ),
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--episodes",
        type=integer(1, 10_000),
        default=SIZING_EPISODES,
        help=f"sizing episodes per grid value (1 to 10,000; default {SIZING_EPISODES})",
    )
    parser.add_argument(
        "--preset", action="append", choices=fixed_presets(), help="size only this preset (repeatable; default all)"
    )
    parser.set_defaults(handler=run)
