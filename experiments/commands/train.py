"""``ejgym train``: train one agent (an algorithm of :data:`agents.algorithms.ALGORITHMS`) on one environment."""

from __future__ import annotations

import argparse
import ast
import json
import math
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS
from agents.guided import GUIDED
from agents.problems import PROBLEMS
from agents.train import TrainConfig, recorded_config, train
from experiments.commands.arguments import SEED_MAX, THREADS_MAX, folder, integer, path, real, run_name

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""

MAX_TIMESTEPS = 2**53
"""Largest budget in env steps (float64 counts steps exactly up to it)."""
MAX_WALL_CLOCK = 1e6
"""Largest --wall-clock in minutes (about two years)."""


def parse_kwargs(text: str | None, name: str = "--env-kwargs") -> dict[str, Any]:
    """``"case=A,dt=0.02,tolerance=[0.01, 0.05, 0.05, 0.05]"`` -> a dict (values as Python literals, else strings).

    Each key once; numbers are finite decimals (``0x10``, ``1e400`` and ``1j`` are refused, as the flags refuse them).
    """
    if not text:
        return {}
    result: dict[str, Any] = {}
    depth, start, parts = 0, 0, []
    for i, char in enumerate(text):  # split on commas outside brackets
        depth += char in "([{"
        depth -= char in ")]}"
        if char == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    for part in parts:
        if not part.strip():
            continue
        if "=" not in part:
            raise ValueError(f"{name} must be key=value pairs separated by commas, got {part!r}")
        key, value = (piece.strip() for piece in part.split("=", 1))
        if not key.isidentifier():
            raise ValueError(f"{name}: a key must be a name (letters, digits, _), got {key!r} in {part.strip()!r}")
        if key in result:
            raise ValueError(f"{name}: {key} is given twice; give each key once")
        if value.lower() in _WORDS:  # true / false as YAML and JSON write them (a string "none" stays one: shaping=none)
            result[key] = _WORDS[value.lower()]
            continue
        try:
            result[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            result[key] = value
            continue
        _check_numbers(value, f"{name} {key}")
    return result


def _check_numbers(value: str, where: str) -> None:
    """Refuse numbers that are not finite decimals in a literal that parsed (hex, octal, binary, imaginary, overflow)."""
    for node in ast.walk(ast.parse(value, mode="eval")):
        if (
            isinstance(node, ast.Constant)
            and isinstance(node.value, int | float | complex)
            and not isinstance(node.value, bool)
        ):
            written = ast.get_source_segment(value, node) or repr(node.value)
            decimal = not written.lower().startswith(("0x", "0o", "0b")) and not isinstance(node.value, complex)
            if not decimal or (isinstance(node.value, float) and not math.isfinite(node.value)):
                raise ValueError(f"{where}: numbers must be finite decimals (e.g. 16 or 0.05), got {written!r}")


_WORDS = {"true": True, "false": False}


def trained_steps(run_dir: str) -> int:
    """Env steps a run has trained: the most its checkpoint and its finished record say (0 if neither does)."""
    done = 0
    for name, key in (("checkpoint/state.json", "num_timesteps"), ("evaluations.json", "timesteps")):
        try:
            value = json.loads((Path(run_dir) / name).read_text()).get(key)
        except (OSError, ValueError, AttributeError):
            continue
        if isinstance(value, int) and not isinstance(value, bool):
            done = max(done, value)
    return done


def _algo_and_env(args: argparse.Namespace) -> tuple[str, str]:
    """The run's algorithm and env id: the flags', or a resumed run's own (other flags refused)."""
    algo, env_id = args.algo, args.env
    if args.resume is not None:
        # The run continues with its own settings: take them from its config.json, refuse others.
        recorded = recorded_config(args.resume)
        for flag, given, own in (("--algo", algo, recorded["algo"]), ("--env", env_id, recorded["env_id"])):
            if given is not None and given != own:
                raise ValueError(f"{flag} {given} conflicts with the run in {args.resume}, which is {own}; omit {flag}")
        refused = ("env_kwargs", "set", "hyperparams", "run_name", "guided", "guided_set", "wall_clock", "search")
        for flag in (*refused, "seed", "out", "eval_freq", "eval_episodes", "checkpoint_freq"):
            if getattr(args, flag) is not None:
                raise ValueError(f"--{flag.replace('_', '-')} cannot change a resumed run; --resume takes its own settings")
        algo, env_id = recorded["algo"], recorded["env_id"]
        if args.timesteps is not None:
            done = trained_steps(args.resume)
            if args.timesteps <= done:
                raise ValueError(
                    f"--timesteps with --resume is the run's new budget, but {args.resume} has trained {done} steps "
                    f"already: give more than {done} to extend it, or omit --timesteps"
                )
    elif algo is None or env_id is None:
        raise ValueError("train needs --algo and --env (or --resume RUN_DIR)")
    return algo, env_id


def run(args: argparse.Namespace) -> int:
    """Train (or resume) and print where the run is."""
    algo, env_id = _algo_and_env(args)
    for flag, value, low in (
        ("--timesteps", args.timesteps, 1),
        ("--eval-freq", args.eval_freq, 0),
        ("--eval-episodes", args.eval_episodes, 1),
        ("--checkpoint-freq", args.checkpoint_freq, 0),
        ("--threads", args.threads, 1),
    ):
        if value is not None and value < low:
            raise ValueError(f"{flag} must be an integer >= {low}, got {value}")
    if args.wall_clock is not None and not 0.0 < args.wall_clock < float("inf"):
        raise ValueError(f"--wall-clock must be a number of minutes > 0, got {args.wall_clock}")
    if args.guided_set is not None and args.guided is None:
        raise ValueError("--guided-set needs --guided METHOD")
    # (a resumed run takes its own guided method and budget from its config.json: agents.train.train)
    guided = {"method": args.guided, **parse_kwargs(args.guided_set, "--guided-set")} if args.guided else None
    wall_clock = args.wall_clock * 60.0 if args.wall_clock is not None else None
    # Flags not given take TrainConfig's defaults (the help's); given to --resume, they were refused above.
    given = {"seed": args.seed, "out": args.out, "eval_freq": args.eval_freq, "eval_episodes": args.eval_episodes}
    given["checkpoint_freq"] = args.checkpoint_freq
    config = TrainConfig(
        algo=algo,
        env_id=env_id,
        **{key: value for key, value in given.items() if value is not None},
        timesteps=args.timesteps,
        env_kwargs=parse_kwargs(args.env_kwargs),
        hyperparams_file=args.hyperparams,
        overrides=parse_kwargs(args.set, "--set"),
        run_name=args.run_name,
        torch_threads=args.threads,
        progress_bar=not args.no_progress_bar,
        verbose=args.verbose,
        wall_clock_budget=wall_clock,
        guided=guided,
        search=parse_kwargs(args.search, "--search") if args.search is not None else None,
    )
    run_dir = train(config, resume_dir=args.resume)
    print(f"run folder: {run_dir}")
    print(f"best model: {run_dir / 'best_model.zip'} (normalisation: {run_dir / 'best_vecnormalize.pkl'})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym train``."""
    parser = subparsers.add_parser(
        "train",
        help="train one agent (hyperparameters from agents/hyperparams/<algo>.yml)",
        description=(
            "Train one stable-baselines3 agent on one environment. Hyperparameters come from the zoo-format "
            "block of the env id in agents/hyperparams/<algo>.yml; the run folder holds config.json, TensorBoard "
            "logs (with eval/score, 1.0 = optimal), the latest checkpoint, best_model.zip with its normalisation "
            "statistics, and evaluations.json. Ctrl-C saves a checkpoint; --resume continues it. "
            "Security: model files (.zip) and the .pkl files beside them are pickles, and loading one runs the code "
            "it holds; --resume only runs you made or trust. A --hyperparams YAML, --set and config.json are data: "
            "read with a safe loader and a grammar of literals, wrappers and policy_kwargs names taken from allow-lists; "
            "nothing in them is imported or evaluated."
        ),
    )
    example = next(iter(PROBLEMS.values()))  # a registered problem, for the examples of --env
    parser.add_argument(
        "--algo", choices=tuple(ALGORITHMS), help="the algorithm (agents/algorithms.py; with --resume: the run's own)"
    )
    parser.add_argument(
        "--env",
        help=f"env id, e.g. {' or '.join((*example.presets[:1], *example.families[:1]))} (with --resume: the run's own)",
    )
    parser.add_argument("--env-kwargs", help="keyword arguments of the env: key=value,key=value (e.g. dt=0.02)")
    parser.add_argument("--seed", type=integer(0, SEED_MAX), help=f"random seed in [0, {SEED_MAX}] (default 0)")
    parser.add_argument(
        "--timesteps",
        type=integer(1, MAX_TIMESTEPS),
        help="training budget in env steps (default: n_timesteps of the YAML; with --resume: a larger budget)",
    )
    parser.add_argument("--out", type=folder, help="folder receiving the run folder (default runs/)")
    parser.add_argument(
        "--run-name",
        type=run_name,
        help="one folder name inside --out: ASCII letters, digits and ._+=@,-, at most 128 characters "
        "(default env__algo__seed__time)",
    )
    parser.add_argument(
        "--resume",
        metavar="RUN_DIR",
        type=folder,
        help="continue the run in RUN_DIR from its last checkpoint, with the run's own settings (its checkpoint is a "
        "pickle: resume only runs you made or trust)",
    )
    _add_training_arguments(parser)
    parser.set_defaults(handler=run)


def _add_training_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``ejgym train`` about the training itself: hyperparameters, evaluations, budget, methods."""
    parser.add_argument("--hyperparams", metavar="YAML", type=path, help="another zoo-format hyperparameter file")
    parser.add_argument("--set", metavar="KEY=VALUE,...", help="override hyperparameters of the YAML block")
    parser.add_argument("--eval-freq", type=integer(0), help="evaluate every N env steps (default 20000)")
    parser.add_argument("--eval-episodes", type=integer(1, 10_000), help="episodes per evaluation (default 3)")
    parser.add_argument("--checkpoint-freq", type=integer(0), help="checkpoint every N env steps (default 50000)")
    parser.add_argument(
        "--threads", type=integer(1, THREADS_MAX), default=1, help=f"torch threads in [1, {THREADS_MAX}] (default 1)"
    )
    parser.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    parser.add_argument("--verbose", type=integer(0, 2), default=0, help="stable-baselines3 verbosity: 0, 1 or 2")
    parser.add_argument(
        "--wall-clock",
        type=real(0.0, MAX_WALL_CLOCK, low_open=True),
        metavar="MINUTES",
        help="stop when the run's wall-clock (training, validation evaluations, guided pretraining) reaches MINUTES; "
        "--timesteps stays the cap",
    )
    parser.add_argument(
        "--guided",
        choices=tuple(GUIDED),
        help="train with the optimum (reported apart from pure RL): "
        + "; ".join(f"{spec.name}: {spec.help}" for spec in GUIDED.values()),
    )
    parser.add_argument("--guided-set", metavar="KEY=VALUE,...", help="settings of the --guided method")
    searchable = " or ".join(spec.title for spec in ALGORITHMS.values() if spec.output_layer_search)
    parser.add_argument(
        "--search",
        metavar="KEY=VALUE,...",
        help=f"{searchable} with --wall-clock: after RL, a local search on the output layer of the best model on its "
        "validation episodes (pure RL; agents/search.py), e.g. share=0.2,sigma=0.3; an empty string takes the defaults",
    )
