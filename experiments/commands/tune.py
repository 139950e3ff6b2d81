"""``ejgym tune``: an Optuna search of an algorithm's hyperparameters on one preset, at a budget in decisions (issue 26)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.checks import registered_env
from agents.problems import PROBLEMS
from experiments.commands.arguments import SEED_MAX, folder, integer, path
from experiments.processes import commit_file
from experiments.tuning import SEARCH_SPACES, StudySpec, best_block, open_study, run_study, trials_table

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""

MAX_DECISIONS = 1_000_000_000
"""The most decisions a trial may be given (far beyond any calibrated budget)."""


def run(args: argparse.Namespace) -> int:
    """Run (or resume) a study, or print the trials of a journal."""
    if args.show is not None:
        # --show reads a journal and runs nothing: a flag of a study would be ignored, so it is refused
        for flag in ("algo", "env", "trials", "decisions", "eval_freq", "seed", "out", "runs"):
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
    defaults = {"trials": 12, "seed": 0, "out": "results/tuning"}
    defaults["runs"] = "runs/tuning"
    for key, value in defaults.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    registered_env(args.env, "--env")
    spec = StudySpec(args.algo, args.env, args.trials, args.decisions, args.eval_freq, args.seed)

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
        help="search an algorithm's hyperparameters with Optuna, every trial at the problem's budget in decisions",
        description=(
            "Tune one algorithm on one env id with Optuna (TPE sampler, median pruner at equal shares of the "
            "decisions). Each trial trains an agent with sampled hyperparameters on top of the YAML block for "
            "--decisions agent decisions (default the block's budget, n_timesteps) at the block's number of envs and "
            "update ratio, with the env's discount following the sampled gamma, and scores its best evaluation on the "
            "validation episodes (never the test episodes) against the optimum. The study is "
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
        "--decisions",
        type=integer(1, MAX_DECISIONS),
        help="agent decisions per trial (default: the YAML block's budget, n_timesteps)",
    )
    parser.add_argument(
        "--eval-freq",
        type=integer(1, MAX_DECISIONS),
        help="decisions between validation evaluations (default: a tenth of the budget, one per pruning point)",
    )
    parser.add_argument("--seed", type=integer(0, SEED_MAX), help="seed of every trial's training and of the sampler")
    parser.add_argument("--out", type=folder, help="folder of the journals (default results/tuning)")
    parser.add_argument("--runs", type=folder, help="folder of the trials' runs (default runs/tuning)")
    parser.add_argument("--commit", action="store_true", help="git-commit the journal after each trial")
    parser.add_argument("--show", metavar="JOURNAL", type=path, help="print the trials of a journal and the best block")
    parser.add_argument("--json", action="store_true", help="with --show: the trials as JSON")
    parser.set_defaults(handler=run)
