"""``ejgym evaluate``: score a trained agent, a reference or a baseline policy against the optimum."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.evaluate import evaluate_model, evaluate_named_policy
from agents.problems import PROBLEMS, problem
from agents.reference import all_policy_names, policy_help
from agents.shipping import POLICY_JSON, POLICY_NPZ
from experiments.commands.arguments import SEED_MAX, integer, path
from experiments.commands.train import parse_kwargs

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""

MAX_EPISODES = 10_000
"""Most episodes of one evaluation (each is recorded, with its trajectory, in the answer)."""


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the summary (and, with --json, every episode)."""
    if (args.model is None) == (args.policy is None):
        raise ValueError("give exactly one of --model (RUN/best_model.zip or a shipped folder) or --policy NAME")
    if args.model is not None:
        check_model_file(args.model)
    env_kwargs = parse_kwargs(args.env_kwargs) if args.env_kwargs is not None else None
    if args.model is not None:
        evaluation = evaluate_model(args.model, episodes=args.episodes, seed=args.seed, env_id=args.env, env_kwargs=env_kwargs)
    else:
        if args.env is None:
            raise ValueError("--policy needs --env")
        evaluation = evaluate_named_policy(args.policy, args.env, env_kwargs, episodes=args.episodes, seed=args.seed)
    result = evaluation.as_dict()
    if args.json:
        print(json.dumps(result, indent=2, default=float))
        return 0
    summary = result["summary"]
    print(f"{evaluation.policy} on {evaluation.env_id} {evaluation.env_kwargs or ''}: {summary['count']} episodes")
    print(
        f"  score median {summary['median']:.4f}, IQM {summary['iqm']:.4f} (its 95 % CI [{summary['ci95_low']:.4f}, "
        f"{summary['ci95_high']:.4f}], n = {summary['count']} episodes), success {summary['success_rate']:.0%}"
    )
    print(problem(evaluation.episodes[0]["task"]).summary_line(summary))
    return 0


def check_model_file(name: str) -> None:
    """A ``--model`` is a shipped agent's folder (with ``policy.json``) or an existing ``.zip`` model file."""
    model = Path(name)
    if not model.exists():
        raise ValueError(f"--model: no such file or folder {model}")
    if model.is_dir():
        if not (model / POLICY_JSON).is_file():
            raise ValueError(
                f"--model: the folder {model} holds no {POLICY_JSON}: give a shipped agent's folder ({POLICY_JSON} and "
                f"{POLICY_NPZ}) or a .zip model file in a run folder (RUN/best_model.zip)"
            )
        return
    if not model.is_file() or model.suffix != ".zip":
        raise ValueError(
            f"--model must be a shipped agent's folder or a .zip model file in a run folder (RUN/best_model.zip, "
            f"RUN/final_model.zip or RUN/checkpoint/model.zip), got {model}"
        )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym evaluate``."""
    names = "; ".join(f"{name} ({text})" for name, text in policy_help().items())
    parser = subparsers.add_parser(
        "evaluate",
        help="score an agent or a reference/baseline policy against the optimum",
        description=(
            "Run deterministic episodes and score each against the optimum of its own episode (1.0 = optimal): "
            + " ".join(p.score_definition.replace("`", "") for p in PROBLEMS.values())
            + " Prints median, IQM, a 95% bootstrap interval and the success rate. "
            f"Policies: {names}. "
            "Security: a model file (.zip) and the .pkl files beside it are pickles, and loading them runs the code "
            "they hold: evaluate a .zip only from runs you made or trust. A shipped agent's folder (policy.json and "
            "policy.npz: weights, normaliser statistics and config as data) loads no pickle and is the safe way to "
            "share an agent; ship a run folder you trust with Python: from agents.shipping import export_run; "
            "export_run('runs/RUN', 'shipped/RUN') writes shipped/RUN/selected (best model) and shipped/RUN/final."
        ),
    )
    parser.add_argument(
        "--model",
        type=path,
        help="a shipped agent's folder (policy.json + policy.npz: data, no pickle; env, kwargs and wrappers as "
        "recorded) or a model file in a run folder (best_model.zip, final_model.zip, checkpoint/model.zip; a pickle: "
        "load only runs you made or trust)",
    )
    names_help = "a reference or baseline policy (optimal: any env's optimum)"
    parser.add_argument("--policy", choices=all_policy_names(), help=names_help)
    parser.add_argument("--env", help="env id (default for --model: the one it was trained on)")
    parser.add_argument("--env-kwargs", help="env keyword arguments key=value,... (default for --model: its training ones)")
    parser.add_argument(
        "--episodes", type=integer(1, MAX_EPISODES), default=10, help=f"number of episodes, 1 to {MAX_EPISODES} (default 10)"
    )
    parser.add_argument(
        "--seed", type=integer(0, SEED_MAX - MAX_EPISODES), default=0, help="seed of the first episode's reset (default 0)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object with every episode")
    parser.set_defaults(handler=run)
