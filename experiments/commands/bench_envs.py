"""``ejgym bench envs``: steps per second of our environments beside Gymnasium's, measured in one run.

Which of ours, and which of Gymnasium's each is compared with: :attr:`agents.problems.Problem.speed_envs`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.problems import PROBLEMS
from experiments.commands.arguments import integer
from experiments.machine import machine_info

PARENT = "bench"
"""Below ``ejgym bench`` (:mod:`experiments.cli` finds it here)."""

VECTOR_COPIES = 1024
MAX_SINGLE_STEPS = 1_000_000
"""Most steps per round through ``gym.make`` (their actions are drawn beforehand, about 100 bytes each)."""
MAX_VECTOR_STEPS = 100_000
"""Most batched steps per round of a vector env (each is 1024 env steps)."""
MAX_ROUNDS = 1_000

CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}
"""``wall``: elapsed time (the default); ``cpu``: this process's CPU time, which leaves out the time
the scheduler gives to other processes, so that ratios measured on a shared machine are steadier."""

GYMNASIUM: dict[str, tuple[str, bool]] = {"CartPole-v1": ("discrete", True), "Pendulum-v1": ("box", False)}
"""Gymnasium's own envs timed for comparison: their action kind and whether their vector env is timed too."""


def _check_comparison(where: str, mode: str, other: str) -> None:
    """``other`` is one of :data:`GYMNASIUM`, timed in ``mode`` (a table's mistake, named by ``where``)."""
    if other not in GYMNASIUM or mode not in ("single", "vector") or (mode == "vector" and not GYMNASIUM[other][1]):
        timed = ", ".join(f"{gym_id} (single{', vector' if both else ''})" for gym_id, (_, both) in GYMNASIUM.items())
        raise ValueError(f"{where} compares its {mode} steps with {other}; timed are {timed}")


def _timed() -> tuple[dict[str, tuple[str, dict[str, Any], str]], set[str], dict[str, tuple[str, str, str, float | None]]]:
    """What :func:`measure` times and divides, from the registered problems' :attr:`~agents.problems.Problem.speed_envs`.

    The envs by the name of their results (the env id, with its keyword arguments' values): gym id, keyword arguments,
    action kind (``"box"``: ``Box(-1, 1, (1,))``, every env of ours; ``"discrete"``: ``Discrete(2)``); the names also
    timed as a vector env; the ratios by their name: the name divided, the name it is divided by, the mode, the goal.
    The ratios with a goal come first, of a single env before those of a vector env.
    """
    single: dict[str, tuple[str, dict[str, Any], str]] = {}
    vector: set[str] = set()
    ratios: list[tuple[bool, bool, str, tuple[str, str, str, float | None]]] = []
    for problem in PROBLEMS.values():
        for prefix, entry in problem.speed_envs.items():
            kwargs = dict(entry["env_kwargs"])
            name = entry["env_id"] + (f" ({', '.join(str(value) for value in kwargs.values())})" if kwargs else "")
            single[name] = (entry["env_id"], kwargs, "box")
            vector.add(name)
            for mode, (other, goal) in entry["against"].items():
                _check_comparison(f"{problem.name}: speed_envs[{prefix!r}]", mode, other)
                label = f"{prefix}_{mode} / {other} {mode}" + (f" (goal >= {goal})" if goal is not None else "")
                ratios.append((goal is None, mode == "vector", label, (name, other, mode, goal)))
    single.update({gym_id: (gym_id, {}, kind) for gym_id, (kind, _) in GYMNASIUM.items()})
    vector.update(gym_id for gym_id, (_, both) in GYMNASIUM.items() if both)
    ordered = sorted(ratios, key=lambda ratio: ratio[:2])  # stable: in the problems' order within each kind
    return single, vector, {label: division for _, _, label, division in ordered}


def _single_rate(env_id: str, kwargs: dict[str, Any], kind: str, steps: int, clock: Callable[[], float]) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = (
        [np.array([a], dtype=np.float32) for a in rng.uniform(-1, 1, size=steps)]
        if kind == "box"
        else [int(a) for a in rng.integers(0, 2, size=steps)]
    )
    start = clock()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    elapsed = clock() - start
    env.close()
    return steps / elapsed


def _vector_rate(env_id: str, kwargs: dict[str, Any], kind: str, steps: int, clock: Callable[[], float]) -> float:
    env = gym.make_vec(env_id, num_envs=VECTOR_COPIES, vectorization_mode="vector_entry_point", **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    if kind == "box":
        batches = [rng.uniform(-1, 1, size=(VECTOR_COPIES, 1)).astype(np.float32) for _ in range(8)]
    else:
        batches = [rng.integers(0, 2, size=VECTOR_COPIES) for _ in range(8)]
    start = clock()
    for i in range(steps):
        env.step(batches[i % 8])
    elapsed = clock() - start
    env.close()
    return steps * VECTOR_COPIES / elapsed


def measure(single_steps: int = 20000, vector_steps: int = 300, rounds: int = 5, clock: str = "wall") -> dict[str, Any]:
    """Median steps per second over ``rounds`` interleaved rounds (so machine noise hits all alike).

    ``clock`` is a key of :data:`CLOCKS`.
    """
    if clock not in CLOCKS:
        raise ValueError(f"clock must be one of {sorted(CLOCKS)}, got {clock!r}")
    for flag, value, high in (
        ("--single-steps", single_steps, MAX_SINGLE_STEPS),
        ("--vector-steps", vector_steps, MAX_VECTOR_STEPS),
        ("--rounds", rounds, MAX_ROUNDS),
    ):
        if not isinstance(value, int) or not 1 <= value <= high:  # a rate needs steps, a median a round
            raise ValueError(f"{flag} must be an integer in [1, {high}], got {value!r}")
    timer = CLOCKS[clock]
    single, vector, ratios = _timed()
    samples: dict[str, dict[str, list[float]]] = {name: {"single": [], "vector": []} for name in single}
    jobs: list[tuple[str, str, Callable[[], float]]] = []
    for name, (env_id, kwargs, kind) in single.items():
        jobs.append((name, "single", lambda e=env_id, k=kwargs, a=kind: _single_rate(e, k, a, single_steps, timer)))
        if name in vector:
            jobs.append((name, "vector", lambda e=env_id, k=kwargs, a=kind: _vector_rate(e, k, a, vector_steps, timer)))
    for job in jobs:  # warm-up: imports, caches
        job[2]()
    for _ in range(rounds):
        for name, mode, run in jobs:
            samples[name][mode].append(run())
    result: dict[str, Any] = {}
    for name, modes in samples.items():
        entry = {"single_steps_per_s": round(statistics.median(modes["single"]))}
        if modes["vector"]:
            entry["vector_steps_per_s"] = round(statistics.median(modes["vector"]))
            entry["vector_copies"] = VECTOR_COPIES
        result[name] = entry

    result["ratios"] = {
        label: round(result[name][f"{mode}_steps_per_s"] / result[other][f"{mode}_steps_per_s"], 3)
        for label, (name, other, mode, _) in ratios.items()
    }
    result["machine"] = machine_info(
        rounds=rounds, single_steps_per_round=single_steps, vector_steps_per_round=vector_steps, clock=clock
    )
    return result


def run(args: argparse.Namespace) -> int:
    """Measure and print."""
    result = measure(single_steps=args.single_steps, vector_steps=args.vector_steps, rounds=args.rounds, clock=args.clock)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for name, entry in result.items():
            if name in ("ratios", "machine"):
                continue
            vector = (
                f", vector ({VECTOR_COPIES} copies) {entry['vector_steps_per_s']:,} steps/s"
                if "vector_steps_per_s" in entry
                else ""
            )
            print(f"{name:32s} single {entry['single_steps_per_s']:,} steps/s{vector}")
        for name, value in result["ratios"].items():
            print(f"{value:6.2f}  {name}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym bench envs``."""
    single, vector, _ = _timed()
    ours = [name for name in single if name not in GYMNASIUM]
    theirs = " and ".join(GYMNASIUM)
    parser = subparsers.add_parser(
        "envs",
        help=f"steps per second of the problems' envs (gym.make and the {VECTOR_COPIES}-copy vector env) beside {theirs}",
        description=(
            f"Measure steps per second of {', '.join(ours)} through gym.make and through their native vector env with "
            f"{VECTOR_COPIES} copies, side by side with Gymnasium's {theirs} (and the vector env of "
            f"{', '.join(name for name in GYMNASIUM if name in vector)}), in interleaved rounds, and print the medians "
            "and their ratios."
        ),
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        default="wall",
        help="wall: elapsed time (default); cpu: this process's CPU time, steadier on a shared machine",
    )
    parser.add_argument(
        "--rounds",
        type=integer(1, MAX_ROUNDS),
        default=5,
        help=f"interleaved measurement rounds, median reported (1 to {MAX_ROUNDS})",
    )
    parser.add_argument(
        "--single-steps",
        type=integer(1, MAX_SINGLE_STEPS),
        default=20000,
        help=f"steps per round through gym.make (1 to {MAX_SINGLE_STEPS:,})",
    )
    parser.add_argument(
        "--vector-steps",
        type=integer(1, MAX_VECTOR_STEPS),
        default=300,
        help=f"batched steps per round of the vector envs (1 to {MAX_VECTOR_STEPS:,})",
    )
    parser.set_defaults(handler=run)
