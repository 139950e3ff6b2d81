"""``ejgym diagnose weights``: how far the shipped agents' scores move with their weights at float16 or int8.

See :mod:`experiments.weight_precision`. Plays each distinct shipped network of a protocol's measured units on its
unit's validation episodes (never the test episodes), as stored and with its weight matrices rounded, and prints
one JSON object: per env and over all, the networks, the bytes each precision would take and how far the scores
moved (``--networks``: each network's scores as well).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from experiments.commands.arguments import folder, integer
from experiments.weight_precision import CHANGED, study

PARENT = "diagnose"
"""Below ``ejgym diagnose`` (:mod:`experiments.cli` finds it here)."""

MAX_EPISODES = 1_000


def run(args: argparse.Namespace) -> int:
    """Run the study and print its JSON."""
    if not Path(args.results).is_dir():
        raise ValueError(f"results: no such folder {args.results}")
    result = study(
        args.results,
        args.units,
        args.episodes,
        1 if args.jobs is None else args.jobs,
        log=lambda line: print(line, file=sys.stderr, flush=True),
    )
    if not args.networks:
        result.pop("networks")
    print(json.dumps(result, indent=1))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``weights`` under ``ejgym diagnose``."""
    parser = subparsers.add_parser(
        "weights",
        help="how far the shipped agents' validation scores move with their weights stored as float16 or int8",
        description=(
            "Play every distinct shipped network of the measured units in RESULTS on its unit's validation episodes "
            "(not the test episodes) with its weight matrices as stored (float32), rounded to float16, and as int8 "
            "with a float32 scale per output row; print per env the bytes each would take and how far the scores "
            f"move (the change of each network's median; the share of episodes that move by more than {CHANGED:g})."
        ),
    )
    parser.add_argument("results", type=folder, help="a measured protocol's result folder, e.g. results/full")
    parser.add_argument("--units", metavar="GLOB", help="only the units whose name matches GLOB")
    parser.add_argument(
        "--episodes",
        type=integer(1, MAX_EPISODES),
        help=f"only the first N validation episodes of each unit, 1 to {MAX_EPISODES} (default all of them)",
    )
    parser.add_argument(
        "--jobs", type=integer(1, 64), help="processes at once, 1 to 64 (default 1); the units of one env are one task"
    )
    parser.add_argument("--networks", action="store_true", help="print each network's per-episode scores as well")
    parser.set_defaults(handler=run)
