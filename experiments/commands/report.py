"""``ejgym report``: rebuild a benchmark report from its result files, without solving or training."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.checks import check_out_folder
from experiments.commands.arguments import folder, integer, path
from experiments.reevaluate import TOLERANCE, reevaluate
from experiments.report import build_report, load_results
from experiments.summary import results_summary, rewrite_readme

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""


def run(args: argparse.Namespace) -> int:
    """Build the report, print the results as JSON, or rewrite the README's results table."""
    if not Path(args.results).is_dir():
        raise ValueError(f"results: no such folder {args.results}")
    if args.units is not None and not args.reevaluate:
        raise ValueError("--units limits --reevaluate: give --reevaluate as well")
    if args.jobs is not None and not args.reevaluate:
        raise ValueError("--jobs runs --reevaluate in processes: give --reevaluate as well")
    if args.reevaluate:
        if args.out is not None or args.json or args.readme is not None:
            raise ValueError("--reevaluate re-scores the shipped agents and takes no --out, --json or --readme")
        return _reevaluate(Path(args.results), args.units, args.jobs)
    if args.out is None and not args.json and args.readme is None:
        raise ValueError("give --out FOLDER (the report), --json (the results as JSON), --readme README.md or --reevaluate")
    if args.readme is not None and not Path(args.readme).is_file():
        what = "is a folder" if Path(args.readme).is_dir() else "does not exist"
        raise ValueError(f"--readme must be an existing file holding the results markers, but {args.readme} {what}")
    if args.out is not None and Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out must be a folder, but {args.out} is an existing file")
    results = load_results(Path(args.results))
    if not results["references"]:
        raise ValueError(
            f"results: {args.results} holds no reference file in {Path(args.results) / 'references'}: nothing to report "
            "(ejgym benchmark writes them)"
        )
    if args.json or args.readme is not None:
        if args.readme is not None:
            changed = rewrite_readme(args.readme, results)
            if not args.json:
                print(f"{args.readme}: results table {'rewritten' if changed else 'already up to date'}")
        if args.json:
            print(json.dumps(results_summary(results), indent=1))
    if args.out is not None:
        report = build_report(Path(args.results), check_out_folder(args.out, "--out"))
        if not args.json:
            print(f"report written to {report}")
    return 0


def _reevaluate(folder: Path, units: str | None, jobs: int | None) -> int:
    """Re-score every shipped agent; 0 when all re-score to their recorded scores, else 1 naming the units."""
    outcomes = reevaluate(folder, units, jobs=1 if jobs is None else jobs)
    failed = sorted({outcome.unit for outcome in outcomes if not outcome.passed})
    if failed:
        print(
            f"{len(failed)} of {len({o.unit for o in outcomes})} units do not re-score to their recorded test scores "
            f"within {TOLERANCE:g}: {', '.join(failed)}"
        )
        return 1
    print(f"all {len(outcomes)} shipped agents of {len({o.unit for o in outcomes})} units re-score to their recorded "
          f"test scores within {TOLERANCE:g}")  # fmt: skip
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym report``."""
    parser = subparsers.add_parser(
        "report",
        help="rebuild a benchmark report (report.md + figures) from its result files",
        description=(
            "Build report.md and its PNG figures from the JSON result files of one benchmark protocol "
            "(e.g. results/full), without solving or training anything."
        ),
    )
    parser.add_argument("results", type=folder, help="the protocol's result folder, e.g. results/quick or results/full")
    parser.add_argument("--out", type=folder, help="folder of the report, e.g. reports/full")
    parser.add_argument(
        "--json",
        action="store_true",
        help='print {"presets": {ENV_ID: {NAME: ...}}, "problems": {...}, "not_scored": {...}}: each agent and guided '
        'row with "test_episodes", "seeds", "per_seed", "selected" and "final" ("median", "iqm", "ci95" with its label '
        'and n), "budget_decisions", "update_ratio", "checkpoints_compared", "shipped", "nominal", "pure_rl" (guided: '
        '"clone", "selected_is_clone"); reference and baseline policies with their recorded summary',
    )
    parser.add_argument(
        "--reevaluate",
        action="store_true",
        help="re-score every unit's shipped agents (selected and final) on the unit's own test episodes; exit 0 when "
        f"every episode re-scores to its recorded score within {TOLERANCE:g}, else 1 naming the units",
    )
    parser.add_argument("--units", metavar="GLOB", help="with --reevaluate: only the units whose name matches GLOB")
    parser.add_argument(
        "--jobs",
        type=integer(1, 64),
        help="with --reevaluate: processes at once, 1 to 64 (default 1); the units of one env are one process's task",
    )
    parser.add_argument(
        "--readme", metavar="README.md", type=path, help="rewrite the results table between its markers in this file"
    )
    parser.set_defaults(handler=run)
