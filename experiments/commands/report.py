"""``ejgym report``: rebuild a benchmark report from its result files, without solving or training."""

from __future__ import annotations

import argparse
from pathlib import Path


def run(args: argparse.Namespace) -> int:
    """Build the report."""
    from agents.checks import check_out_folder
    from experiments.report import build_report

    if not Path(args.results).is_dir():
        raise ValueError(f"results: no such folder {args.results}")
    report = build_report(Path(args.results), check_out_folder(args.out, "--out"))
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
    parser.add_argument("results", help="the protocol's result folder, e.g. results/quick or results/full")
    parser.add_argument("--out", required=True, help="folder of the report, e.g. reports/full")
    parser.set_defaults(handler=run)
