"""``ejgym bench budgets``: decisions per second of each benchmarked algorithm, and the budgets they give (issue 26, item 3).

A unit's budget is a number of agent decisions (the ``n_timesteps`` of its YAML block), frozen once so that
every algorithm takes about the same wall-clock on one stated reference run: this command is that run. It
trains each benchmarked algorithm with its block on each problem's last (hardest) preset, on one torch thread,
for a short measured stretch, and proposes ``budget = rate x REFERENCE_SECONDS`` and ``quick = rate x
QUICK_SECONDS``, rounded to two significant figures. It writes no file (its runs live in a temporary folder):
the numbers are copied into the YAML blocks, :mod:`agents.algorithms` and ``docs/tuning.md`` by hand, with the
machine and the date of the run.

The rate is measured from two runs of the same unit, a short one and a long one, as the difference of their
decisions over the difference of their wall-clock (a first short run, not counted, sizes the long one): the
set-up (model, envs), the warm-up before learning starts and the final saving cancel, and what remains is the
steady rate of a unit.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from typing import Any

from agents.algorithms import ALGORITHMS, benchmarked
from agents.hyperparams import load_hyperparams
from agents.problems import PROBLEMS
from agents.train import TrainConfig, Trainer
from experiments.commands.arguments import real
from experiments.machine import machine_info

PARENT = "bench"
"""Below ``ejgym bench`` (:mod:`experiments.cli` finds it here)."""

REFERENCE_SECONDS = 150.0
"""The protocol's reference unit length: a unit's budget is what its algorithm decides in this many seconds here."""
QUICK_SECONDS = 60.0
"""The quick job's unit length on the same reference run."""
EVALUATIONS = 11
"""Validation evaluations per unit's budget (``eval_freq = budget / EVALUATIONS``, 10-12 with the rounding)."""
DEFAULT_SECONDS = 40.0
MAX_SECONDS = 3_600.0


def significant(value: float, digits: int = 2) -> int:
    """``value`` rounded to ``digits`` significant figures, as a whole number (at least 1)."""
    if not value > 0:
        return 1
    exponent = math.floor(math.log10(value)) - digits + 1
    return max(1, int(round(value / 10**exponent) * 10**exponent))


def _pilot(algo: str, env_id: str) -> tuple[int, int, int]:
    """``(decisions of the short run, decisions before learning starts, decisions per collection)`` of the block."""
    block = load_hyperparams(algo, env_id)
    n_envs = int(block.get("n_envs", 1))
    if ALGORITHMS[algo].off_policy:
        warm_up = int(block.get("learning_starts", 100))
        return warm_up + 256 * n_envs, warm_up, n_envs
    rollout = int(block.get("n_steps", 2048)) * n_envs
    return 2 * rollout, 0, rollout


def _timed_run(algo: str, env_id: str, decisions: int, folder: str, name: str) -> float:
    """Seconds of wall-clock of one run of ``decisions`` decisions (one torch thread, no evaluation during training)."""
    config = TrainConfig(
        algo=algo,
        env_id=env_id,
        seed=0,
        timesteps=decisions,
        out=folder,
        run_name=name,
        eval_freq=0,
        eval_episodes=1,
        torch_threads=1,
        progress_bar=False,
    )
    trainer = Trainer(config)
    started = time.perf_counter()
    trainer.run()
    return time.perf_counter() - started


def measure(algo: str, problem: str, seconds: float, folder: str) -> dict[str, Any]:
    """The steady decisions per second of ``algo`` with its block on the problem's last preset, in about ``seconds``."""
    env_id = PROBLEMS[problem].presets[-1]
    short, warm_up, step = _pilot(algo, env_id)
    # the first run of a process also pays for its imports and first allocations: it only sizes the long run,
    # and the short run is timed again after the long one
    first_seconds = _timed_run(algo, env_id, short, folder, f"{algo}__{problem}__first")
    first_rate = (short - warm_up) / first_seconds  # low: the set-up counts, the fast warm-up does not
    extra = max(step, first_rate * max(seconds - 2 * first_seconds, seconds / 2))
    long = short + step * math.ceil(extra / step)  # whole collections, as the algorithm counts them
    long_seconds = _timed_run(algo, env_id, long, folder, f"{algo}__{problem}__long")
    short_seconds = _timed_run(algo, env_id, short, folder, f"{algo}__{problem}__short")
    rate = (long - short) / max(long_seconds - short_seconds, 1e-9)
    budget = significant(rate * REFERENCE_SECONDS)
    return {
        "algo": algo,
        "problem": problem,
        "env_id": env_id,
        "decisions": [short, long],
        "seconds": [round(short_seconds, 2), round(long_seconds, 2)],
        "decisions_per_second": rate,
        "budget": budget,
        "quick_budget": significant(rate * QUICK_SECONDS),
        "eval_freq": significant(budget / EVALUATIONS),
    }


def run(args: argparse.Namespace) -> int:
    """Measure every (algorithm, problem) asked for and print the rates and the proposed budgets."""
    os.environ["OMP_NUM_THREADS"] = "1"  # for any library that starts its thread pool from here on
    algos = [args.algo] if args.algo else [spec.name for spec in benchmarked()]
    problems = [args.problem] if args.problem else list(PROBLEMS)
    before = machine_info()
    rows = []
    with tempfile.TemporaryDirectory(prefix="ejgym-bench-budgets-") as folder:
        for algo in algos:
            for problem in problems:
                rows.append(measure(algo, problem, args.seconds, folder))
                if not args.json:
                    row = rows[-1]
                    print(
                        f"{algo:6s} {problem:15s} {row['env_id']:28s} {row['decisions_per_second']:9.1f} decisions/s  "
                        f"budget {row['budget']:>9,}  quick {row['quick_budget']:>8,}  eval_freq {row['eval_freq']:>7,}"
                    )
    after = machine_info()
    record = {
        "reference_seconds": REFERENCE_SECONDS,
        "quick_seconds": QUICK_SECONDS,
        "seconds": args.seconds,
        "torch_threads": 1,
        "machine": before,
        "load_average_after": after["load_average"],
        "rows": rows,
    }
    if args.json:
        print(json.dumps(record, indent=1))
    else:
        print(f"load average before {before['load_average']}, after {after['load_average']}; {before['date']}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym bench budgets``."""
    parser = subparsers.add_parser(
        "budgets",
        help="decisions per second of each benchmarked algorithm and the budgets in decisions they give",
        description=(
            "Train each benchmarked algorithm with its YAML block on each problem's last preset for a short measured "
            f"stretch (one torch thread), report its steady decisions per second, and propose the unit's budget "
            f"(rate x {REFERENCE_SECONDS:.0f} s), the quick budget (rate x {QUICK_SECONDS:.0f} s) and eval_freq "
            f"(budget / {EVALUATIONS}), each rounded to 2 significant figures. Writes no file."
        ),
    )
    parser.add_argument(
        "--seconds",
        type=real(1.0, MAX_SECONDS),
        default=DEFAULT_SECONDS,
        help=f"measured stretch per algorithm and problem (default {DEFAULT_SECONDS:.0f})",
    )
    parser.add_argument("--algo", choices=[spec.name for spec in benchmarked()], help="only this algorithm")
    parser.add_argument("--problem", choices=list(PROBLEMS), help="only this problem")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)
