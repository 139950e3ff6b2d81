"""``ejgym report``: rebuild a benchmark report from its result files, without solving or training."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.checks import check_out_folder
from experiments.commands.arguments import folder, path
from experiments.report import build_report, load_results
from experiments.summary import results_summary, rewrite_readme

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""


def run(args: argparse.Namespace) -> int:
    """Build the report, print the results as JSON, or rewrite the README's results table."""
    if not Path(args.results).is_dir():
        raise ValueError(f"results: no such folder {args.results}")
    if args.out is None and not args.json and args.readme is None:
        raise ValueError("give --out FOLDER (the report), --json (the results as JSON) or --readme README.md")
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
        help='print {"presets": {ENV_ID: {POLICY: {"kind", "median", "iqm", "ci95", "success_rate", "seeds", '
        '"decisions", "wall_clock_min"}}}} (kind: agent, reference or baseline)',
    )
    parser.add_argument(
        "--readme", metavar="README.md", type=path, help="rewrite the results table between its markers in this file"
    )
    parser.set_defaults(handler=run)
