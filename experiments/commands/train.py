"""``ejgym train``: train one agent (PPO, SAC, TQC, CrossQ: :data:`agents.algorithms.ALGORITHMS`) on one environment."""

from __future__ import annotations

import argparse
import ast
from typing import Any


def parse_kwargs(text: str | None, name: str = "--env-kwargs") -> dict[str, Any]:
    """``"case=A,dt=0.02,tolerance=[0.01, 0.05, 0.05, 0.05]"`` -> a dict (values as Python literals, else strings)."""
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
        key, value = part.split("=", 1)
        try:
            result[key.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            result[key.strip()] = value.strip()
    return result


def run(args: argparse.Namespace) -> int:
    """Train (or resume) and print where the run is."""
    from agents.train import TrainConfig, train

    config = TrainConfig(
        algo=args.algo,
        env_id=args.env,
        seed=args.seed,
        timesteps=args.timesteps,
        env_kwargs=parse_kwargs(args.env_kwargs),
        hyperparams_file=args.hyperparams,
        overrides=parse_kwargs(args.set, "--set"),
        out=args.out,
        run_name=args.run_name,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        torch_threads=args.threads,
        progress_bar=not args.no_progress_bar,
        verbose=args.verbose,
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
            "statistics, and evaluations.json. Ctrl-C saves a checkpoint; --resume continues it."
        ),
    )
    from agents.algorithms import ALGORITHMS

    parser.add_argument("--algo", required=True, choices=tuple(ALGORITHMS), help="the algorithm (agents/algorithms.py)")
    parser.add_argument("--env", required=True, help="env id, e.g. ViscoElasticRestToRest-v0 or ViscoElasticRestToRestA-v0")
    parser.add_argument("--env-kwargs", help="keyword arguments of the env: key=value,key=value (e.g. case=A,dt=0.02)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--timesteps", type=int, help="training budget in env steps (default: n_timesteps of the YAML)")
    parser.add_argument("--out", default="runs", help="folder receiving the run folder (default runs/)")
    parser.add_argument("--run-name", help="name of the run folder (default env__algo__seed__time)")
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR from its last checkpoint")
    parser.add_argument("--hyperparams", metavar="YAML", help="another zoo-format hyperparameter file")
    parser.add_argument("--set", metavar="KEY=VALUE,...", help="override hyperparameters of the YAML block")
    parser.add_argument("--eval-freq", type=int, default=20_000, help="evaluate every N env steps (default 20000)")
    parser.add_argument("--eval-episodes", type=int, default=3, help="episodes per evaluation (default 3)")
    parser.add_argument("--checkpoint-freq", type=int, default=50_000, help="checkpoint every N env steps (default 50000)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    parser.add_argument("--verbose", type=int, default=0, help="stable-baselines3 verbosity")
    parser.set_defaults(handler=run)
