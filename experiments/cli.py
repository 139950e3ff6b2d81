"""The ``ejgym`` command line.

Each subcommand lives in its own module under :mod:`experiments.commands`, found there (not listed
here): a module with ``register(subparsers)`` adds itself, at the top level or, when its ``PARENT``
names a group (``solve``, ``bench``, ``diagnose``), below that group, where a task's command is named
after its problem. A ``ValueError`` raised by the library (a bad parameter) is printed as one line and
the command exits with status 2; Ctrl-C prints one line saying what was saved and exits with status 130
(143 for ``SIGTERM`` of a benchmark).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any, NoReturn

import experiments.commands
from agents.problems import PROBLEMS

_COMMANDS: tuple[str, ...] = tuple(sorted(info.name for info in pkgutil.iter_modules(experiments.commands.__path__)))
"""The modules of :mod:`experiments.commands` (this package's own code); those without ``register`` are helpers."""

_GROUPS = {
    "solve": "compute the optimal solution of a task (certified or checked, as its command says), print it as text or JSON",
    "bench": "measure speed side by side (environments, solvers) and print JSON",
    "diagnose": "explain where a trained agent's scored episode falls short of the optimum, per task, and print JSON",
}
"""The groups of subcommands with their help texts, in the order of ``ejgym --help``."""

_TOP_LEVEL = ("train", "evaluate", "benchmark", "report", "tune")
"""The order of the top-level commands in ``ejgym --help`` after the groups (one not named here comes last)."""


def _load(module: str) -> ModuleType:
    # Every found command exists: a module that does not import is a packaging error, not a command to hide.
    return importlib.import_module(f"experiments.commands.{module}")


def _order(name: str, module: ModuleType) -> tuple[int, int, str]:
    """Where the command of module ``name`` goes in ``ejgym --help``.

    The groups first, then the top-level commands; in a group, the commands that are no problem's, then
    those of the problems in the registry's order.
    """
    parent = module.PARENT
    if parent is None:
        return len(_GROUPS), _TOP_LEVEL.index(name) if name in _TOP_LEVEL else len(_TOP_LEVEL), name
    if parent not in _GROUPS:
        raise ValueError(f"experiments.commands.{name}: PARENT must be None or one of {', '.join(_GROUPS)}, got {parent!r}")
    target = name.removeprefix(f"{parent}_").replace("_", "-")  # the module <parent>_<name> adds `ejgym <parent> <name>`
    problems = list(PROBLEMS)
    return list(_GROUPS).index(parent), 1 + problems.index(target) if target in problems else 0, name


def _commands() -> list[ModuleType]:
    """The command modules (those with ``register``), in the order of ``ejgym --help``."""
    modules = {name: _load(name) for name in _COMMANDS}
    found = [(name, module) for name, module in modules.items() if hasattr(module, "register")]
    return [module for name, module in sorted(found, key=lambda item: _order(*item))]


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
    tasks = "; ".join(problem.title for problem in PROBLEMS.values())
    parser = OneLineParser(
        prog="ejgym",
        description=(
            f"elastic-joint-gym: Gymnasium environments of compliant robot joints ({tasks}), their optimal "
            "solutions, and RL agents scored against them."
        ),
    )
    top = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for module in _commands():
        parent = module.PARENT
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
