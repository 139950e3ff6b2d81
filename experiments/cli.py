"""The ``ejgym`` command line.

Each subcommand lives in its own module under :mod:`experiments.commands` and adds itself with
``register(subparsers)``; ``solve`` and ``bench`` group one module per task. A ``ValueError`` raised
by the library (a bad parameter) is printed as one line and the command exits with status 2; Ctrl-C
prints one line saying what was saved and exits with status 130 (143 for ``SIGTERM`` of a benchmark).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

# (parent command or None for a top-level one, module under experiments.commands)
_COMMANDS: tuple[tuple[str | None, str], ...] = (
    ("solve", "solve_rest_to_rest"),
    ("solve", "solve_energy_pumping"),
    ("bench", "bench_envs"),
    ("bench", "bench_rest_to_rest"),
    ("bench", "bench_energy_pumping"),
    ("diagnose", "diagnose_rest_to_rest"),
    (None, "train"),
    (None, "evaluate"),
    (None, "benchmark"),
    (None, "report"),
    (None, "tune"),
)

_GROUPS = {
    "solve": "compute the optimal solution of a task (rest-to-rest: certified; VSA: checked), print it as text or JSON",
    "bench": "measure speed side by side (environments, solvers) and print JSON",
    "diagnose": "explain where a trained agent's scored episode falls short of the optimum, per task, and print JSON",
}


def _load(module: str):  # type: ignore[no-untyped-def]
    # Every listed command exists: a missing module is a packaging error, not a command to hide.
    return importlib.import_module(f"experiments.commands.{module}")


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: the command, the flag, what is wrong (no usage block)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """An argparse parser that also reads ``-1e3`` as a negative number, not as a flag."""
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d[\d_]*\.?\d*|\.\d+)([eE][+-]?\d+)?$")

    def error(self, message: str) -> NoReturn:
        """Print ``ejgym: error: MESSAGE (see ejgym CMD --help)``, as for every other refusal, and exit with status 2."""
        self.exit(2, f"ejgym: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``ejgym`` with every available subcommand."""
    parser = OneLineParser(
        prog="ejgym",
        description=(
            "elastic-joint-gym: Gymnasium environments of compliant robot joints (seed 000: time-optimal "
            "rest-to-rest of a visco-elastic joint; seed 001: energy pumping in a variable-stiffness "
            "actuator), their certified optimal solutions, and RL agents scored against them."
        ),
    )
    top = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for parent, name in _COMMANDS:
        module = _load(name)
        if parent is None:
            module.register(top)
            continue
        if parent not in groups:
            group = top.add_parser(parent, help=_GROUPS[parent], description=_GROUPS[parent])
            groups[parent] = group.add_subparsers(dest=f"{parent}_target", metavar="TARGET", required=True)
        module.register(groups[parent])
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ejgym``; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_info:  # --help exits 0 as argparse does; a refused argument is a status to return
        if not exit_info.code:
            raise
        return exit_info.code if isinstance(exit_info.code, int) else 2
    args.argv = list(sys.argv[1:] if argv is None else argv)  # the command line, for the records of a run
    try:
        return int(args.handler(args) or 0)
    except ValueError as error:
        print(f"ejgym: error: {error}", file=sys.stderr)
        return 2
    except ImportError as error:  # an optional extra is missing; the message says which to install
        print(f"ejgym: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as error:  # Ctrl-C (or SIGTERM of a benchmark): what was saved, in one line
        print(f"\nejgym: {str(error) or 'interrupted'}", file=sys.stderr)
        return 128 + int(getattr(error, "signum", 2))
    except BrokenPipeError:  # the reader went away (`ejgym ... --json | head`): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the interpreter's final flush does not fail again
        return 141


if __name__ == "__main__":
    sys.exit(main())
