"""``ejgym tune``: an Optuna search of an off-policy algorithm's hyperparameters on one preset (issue 13)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.checks import registered_env
from agents.problems import PROBLEMS
from experiments.commands.arguments import SEED_MAX, folder, integer, path, real
from experiments.commands.train import MAX_WALL_CLOCK
from experiments.processes import commit_file
from experiments.tuning import SEARCH_SPACES, StudySpec, best_block, open_study, run_study, trials_table

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""


def run(args: argparse.Namespace) -> int:
    """Run (or resume) a study, or print the trials of a journal."""
    if args.show is not None:
        # --show reads a journal and runs nothing: a flag of a study would be ignored, so it is refused
        for flag in ("algo", "env", "trials", "wall_clock", "eval_freq", "seed", "out", "runs"):
            if getattr(args, flag) is not None:
                raise ValueError(f"--show prints a journal and runs no study: it takes no --{flag.replace('_', '-')}")
        if args.commit:
            raise ValueError("--show prints a journal and runs no study: it takes no --commit")
        path = Path(args.show)
        if not path.is_file():
            raise ValueError(f"--show: no journal file at {path}")
        study = open_study(path)
        rows = trials_table(study)
        if args.json:
            print(json.dumps(rows, indent=1))
        else:
            for row in rows:
                value = f"{row['value']:.4f}" if row["value"] is not None else "-"
                print(f"{row['number']:3d} {row['state']:8s} {value:>7s} {row['decisions'] or 0:>9,} {row['params']}")
            if any(row["state"] == "complete" for row in rows):
                print(best_block(study))
        return 0
    if args.algo is None or args.env is None:
        raise ValueError("tune needs --algo and --env (or --show JOURNAL)")
    if args.json:
        raise ValueError("--json prints the trials of --show JOURNAL; a study prints its best block")
    defaults = {"trials": 12, "wall_clock": 3.0, "eval_freq": 5_000, "seed": 0, "out": "results/tuning"}
    defaults["runs"] = "runs/tuning"
    for key, value in defaults.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    registered_env(args.env, "--env")
    spec = StudySpec(args.algo, args.env, args.trials, args.wall_clock * 60.0, args.eval_freq, args.seed)

    def commit(journal: Path, line: str) -> None:
        # two studies may run in one checkout: a busy index is retried, a failed commit only reported
        if not commit_file(journal, f"tuning {spec.name}: {line}"):
            print(f"warning: could not commit {journal}; it stays in the work tree")

    study = run_study(spec, args.out, args.runs, after_trial=commit if args.commit else None)
    print(best_block(study))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym tune``."""
    parser = subparsers.add_parser(
        "tune",
        help="search an off-policy algorithm's hyperparameters with Optuna, at a wall-clock budget per trial",
        description=(
            "Tune one algorithm on one env id with Optuna (TPE sampler, median pruner at equal shares of the "
            "wall-clock budget). Each trial trains an agent with sampled hyperparameters on top of the YAML block "
            "for --wall-clock minutes and scores its best validation episode against the optimum. The study is "
            "kept in an Optuna journal (--out/<algo>__<env>.log): rerun the same command to resume it. The record "
            "of the searches so far is docs/tuning.md."
        ),
    )
    parser.add_argument("--algo", choices=tuple(SEARCH_SPACES), help="the algorithm")
    parser.add_argument("--env", help=f"the env id, e.g. {next(iter(PROBLEMS.values())).presets[-1]}")
    parser.add_argument(
        "--trials", type=integer(1, 100_000), help="finished trials (complete or pruned) to reach (default 12)"
    )
    parser.add_argument(
        "--wall-clock",
        type=real(0.0, MAX_WALL_CLOCK, low_open=True),
        metavar="MINUTES",
        help="budget per trial (default 3)",
    )
    parser.add_argument("--eval-freq", type=integer(1), help="env steps between validation evaluations (default 5000)")
    parser.add_argument("--seed", type=integer(0, SEED_MAX), help="seed of every trial's training and of the sampler")
    parser.add_argument("--out", type=folder, help="folder of the journals (default results/tuning)")
    parser.add_argument("--runs", type=folder, help="folder of the trials' runs (default runs/tuning)")
    parser.add_argument("--commit", action="store_true", help="git-commit the journal after each trial")
    parser.add_argument("--show", metavar="JOURNAL", type=path, help="print the trials of a journal and the best block")
    parser.add_argument("--json", action="store_true", help="with --show: the trials as JSON")
    parser.set_defaults(handler=run)
