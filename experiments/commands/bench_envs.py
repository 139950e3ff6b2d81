"""``ejgym bench envs``: steps per second of our environments beside Gymnasium's, measured in one run."""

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

# name -> (gym id, kwargs, action kind); action kind "box" = Box(-1, 1, (1,)), "discrete" = Discrete(2)
SINGLE: dict[str, tuple[str, dict[str, Any], str]] = {
    "ViscoElasticRestToRest-v0": ("ViscoElasticRestToRest-v0", {}, "box"),
    "VSAEnergyPumping-v0 (linear)": ("VSAEnergyPumping-v0", {"spring": "linear"}, "box"),
    "VSAEnergyPumping-v0 (cubic)": ("VSAEnergyPumping-v0", {"spring": "cubic"}, "box"),
    "CartPole-v1": ("CartPole-v1", {}, "discrete"),
    "Pendulum-v1": ("Pendulum-v1", {}, "box"),
}
VECTOR = ("ViscoElasticRestToRest-v0", "VSAEnergyPumping-v0 (linear)", "VSAEnergyPumping-v0 (cubic)", "CartPole-v1")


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
    samples: dict[str, dict[str, list[float]]] = {name: {"single": [], "vector": []} for name in SINGLE}
    jobs: list[tuple[str, str, Callable[[], float]]] = []
    for name, (env_id, kwargs, kind) in SINGLE.items():
        jobs.append((name, "single", lambda e=env_id, k=kwargs, a=kind: _single_rate(e, k, a, single_steps, timer)))
        if name in VECTOR:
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

    def ratio(a: str, mode_a: str, b: str, mode_b: str) -> float:
        return round(result[a][f"{mode_a}_steps_per_s"] / result[b][f"{mode_b}_steps_per_s"], 3)

    result["ratios"] = {
        "rest_to_rest_single / CartPole-v1 single (goal >= 1.0)": ratio(
            "ViscoElasticRestToRest-v0", "single", "CartPole-v1", "single"
        ),
        "vsa_cubic_single / Pendulum-v1 single (goal >= 0.8)": ratio(
            "VSAEnergyPumping-v0 (cubic)", "single", "Pendulum-v1", "single"
        ),
        "rest_to_rest_vector / CartPole-v1 vector (goal >= 2.0)": ratio(
            "ViscoElasticRestToRest-v0", "vector", "CartPole-v1", "vector"
        ),
        "vsa_cubic_vector / CartPole-v1 vector (goal >= 0.5)": ratio(
            "VSAEnergyPumping-v0 (cubic)", "vector", "CartPole-v1", "vector"
        ),
        "vsa_linear_single / Pendulum-v1 single": ratio("VSAEnergyPumping-v0 (linear)", "single", "Pendulum-v1", "single"),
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
    parser = subparsers.add_parser(
        "envs",
        help="steps per second of both environments (gym.make and the 1024-copy vector env) beside CartPole and Pendulum",
        description=(
            "Measure steps per second of ViscoElasticRestToRest-v0 and VSAEnergyPumping-v0 (linear and cubic) "
            f"through gym.make and through their native vector env with {VECTOR_COPIES} copies, side by side "
            "with Gymnasium's CartPole-v1 and Pendulum-v1 (and CartPole's vector env), in interleaved rounds, "
            "and print the medians and their ratios."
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
