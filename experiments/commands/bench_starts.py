"""``ejgym bench starts``: the sizing of the fixed presets' start regions, measured by their stated rule.

Each fixed preset draws its start at ``reset(seed=...)`` from a small region around the paper's start
(:data:`envs.START_REGIONS`). The rule that sizes it (issue 26, item 1; docs/environments.md): the region is the
smallest on a grid such that

* replaying the nominal optimal open-loop sequence (rest-to-rest: the problem's ``lp-open-loop`` policy, VSA:
  its ``open-loop`` policy, recorded on the episode of ``reset(options={"start": "nominal"})``) on the sizing
  episodes (reset seeds :data:`SIZING_SEED` ... ``+ N - 1``, a range used for nothing else) scores a median
  of at most :data:`REPLAY_MEDIAN`, so that a memorised trajectory does not pass for a policy;
* and the optimal control keeps the paper's switching structure over the region: rest-to-rest, the certified
  solution's structure and number of switchings at ``r_f - delta`` and ``r_f + delta`` (a start at rest at
  ``r0`` is the target ``r_f - r0`` from the origin) are the nominal ones; VSA, the number of switchings of the
  optimum at the four corners of the box and at its edge midpoints is the nominal one.

If the structure changes before the replay median reaches the threshold, the region is the largest that keeps
it, and the preset is reported as a miss of the rule.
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
from agents.problems import PROBLEMS, problem_of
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
REST_TO_REST_STEP = 0.05
"""The rest-to-rest grid: ``start_range = (-delta, delta)``, delta = 0.05, 0.10, ... m."""
VSA_ANGLE_STEP = 0.1
"""The VSA grid: ``initial_angle_range = (-a, a)``, a = 0.1, 0.2, ... rad, with ``initial_rate_range = (1 - b, 1 + b)``."""
VSA_RATE_SPREAD = envs.VSA_RATE_SPREAD
"""``b``, fixed (0.3 rad/s around the paper's 1 rad/s)."""
GRID_POINTS = 30
"""The most grid values tried per preset (delta up to 1.5 m, a up to 3 rad)."""


def is_rest_to_rest(env_id: str) -> bool:
    """Whether ``env_id`` is a rest-to-rest preset (else a VSA one)."""
    return env_id.startswith("ViscoElasticRestToRest")


def fixed_presets() -> list[str]:
    """Every problem's fixed presets, in the registry's order."""
    return [env_id for problem in PROBLEMS.values() for env_id in problem.presets]


def region_kwargs(env_id: str, size: float) -> dict[str, Any]:
    """The env keywords of the region of half-width ``size`` (delta in m, or a in rad) around the nominal start."""
    if is_rest_to_rest(env_id):
        return {"start_range": (-size, size)}
    return {"initial_angle_range": (-size, size), "initial_rate_range": (1.0 - VSA_RATE_SPREAD, 1.0 + VSA_RATE_SPREAD)}


def nominal_actions(env_id: str) -> np.ndarray:
    """The preset's optimal open-loop policy recorded on its nominal episode (``start="nominal"``)."""
    env = gym.make(env_id)
    problem = problem_of(env)
    policy = problem.policies["lp-open-loop" if is_rest_to_rest(env_id) else "open-loop"].make(env)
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


def structure_at(env_id: str, start: tuple[float, ...]) -> tuple[str, int] | int | None:
    """The optimum's switching structure from ``start``: rest-to-rest ``(structure, switchings)``, VSA ``switchings``.

    ``start``: rest-to-rest ``(r0,)`` at rest (the certified optimum of ``r_f - r0``), VSA ``(phi, phi')``.
    ``None`` where there is no optimum (not certified; a hardening spring's energy unbounded before ``T``).
    """
    env = gym.make(env_id)
    problem = problem_of(env)
    if is_rest_to_rest(env_id):
        env.reset(options={"initial_decoupled_state": [start[0], 0.0, 0.0, 0.0]})
        optimum = problem.optimum(problem.episode(env))
        if not optimum.certified:
            return None
        diagnostics = optimum.continuous.diagnostics
        return (str(diagnostics.structure), len(diagnostics.switching_times))
    env.reset(options={"initial_state": list(start)})
    try:
        return len(problem.optimum(problem.episode(env)).switching_times)
    except RuntimeError:  # no optimum from there
        return None


def probes(env_id: str, size: float) -> list[tuple[float, ...]]:
    """Where the structure is checked: rest-to-rest ``r0 = -+delta``; VSA the box's corners and edge midpoints."""
    if is_rest_to_rest(env_id):
        return [(size,), (-size,)]  # the targets r_f - delta and r_f + delta
    b = VSA_RATE_SPREAD
    return [(a, 1.0 + r) for a in (-size, 0.0, size) for r in (-b, 0.0, b) if (a, r) != (0.0, 0.0)]


def size_preset(env_id: str, episodes: int = SIZING_EPISODES, log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Scan the grid of ``env_id`` (module docstring): the replay's region, the structure over it, the rule's region.

    The scan goes up the grid until the replay median reaches :data:`REPLAY_MEDIAN` (``replay_size``), checking the
    structure at each value, and stops early where some probe has no optimum at all (a region there would draw
    episodes without a yardstick). ``structure_size`` is the largest grid value up to which the structure is kept
    (0: not even at the first); ``rule_size`` is what the rule gives: ``replay_size`` if the structure is kept up
    to it, else ``structure_size`` (a miss).
    """
    started = time.perf_counter()
    step = REST_TO_REST_STEP if is_rest_to_rest(env_id) else VSA_ANGLE_STEP
    nominal = structure_at(env_id, (0.0,) if is_rest_to_rest(env_id) else (0.0, 1.0))
    actions = nominal_actions(env_id)
    tried: list[dict[str, Any]] = []
    replay_size, structure_size, changed = None, 0.0, False
    for k in range(1, GRID_POINTS + 1):
        size = round(k * step, 10)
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
            "rest_to_rest_grid_m": REST_TO_REST_STEP,
            "vsa_angle_grid_rad": VSA_ANGLE_STEP,
            "vsa_rate_spread": VSA_RATE_SPREAD,
        },
        "presets": {env_id: size_preset(env_id, episodes, log) for env_id in (presets or fixed_presets())},
    }
    result["machine"] = machine_info(episodes=episodes)
    return result


def _line(entry: dict[str, Any]) -> str:
    """One preset's result as a line."""
    unit = "m" if is_rest_to_rest(entry["env_id"]) else "rad"
    name = "delta" if is_rest_to_rest(entry["env_id"]) else "a"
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
    parser = subparsers.add_parser(
        "starts",
        help="size the fixed presets' start regions by their rule (replay median and switching structure)",
        description=(
            "For each fixed preset, scan its grid of start regions (rest-to-rest delta = 0.05, 0.10, ... m; VSA "
            f"a = 0.1, 0.2, ... rad with b = {VSA_RATE_SPREAD:g}) and print the smallest whose replay of the nominal "
            f"optimal open-loop sequence on the sizing episodes (seeds {SIZING_SEED:,} on) scores a median <= "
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
