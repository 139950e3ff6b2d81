"""``ejgym bench decisions``: a shipped network's cost per decision beside the optimal feedback's, in one run (issue 28).

Issue 28 asks of a distilled policy a cost per decision at most 1/100 of the optimal feedback's, "measured side by
side in one run". The shipped network acts (its env, recorded wrappers and action rule, as ``ejgym evaluate --model``
builds them); at every decision the problem's optimal-feedback expert (:func:`agents.guided.experts.make_expert`,
the exact feedback re-solved from the env's measured state, the one behaviour cloning and DAgger imitate) is asked
for its action at the same state, and both are timed. The expert only reads the env's state: the episode is the
network's, the one :func:`agents.evaluate.evaluate_shipped` plays on the same seed. The two are timed alternately
first and second at successive decisions, so that the machine's noise (a campaign on the other core, caches) hits
both alike, each with ``time.perf_counter`` (wall) and ``time.process_time`` (this process's CPU time). The
feedback's per-episode set-up (the expert's ``start``: binding its LP or indirect method to the episode's joint and
target) is reported apart, not in the per-decision times.

Alternating, the feedback's solve between two calls of the network evicts the network's arrays from the caches,
which a controller that runs the network alone keeps warm: after each episode the network is timed again on that
episode's observations, one call after another (``network_alone``, checked to give the same actions), and both
ratios are reported, each beside the same feedback times.
"""

from __future__ import annotations

import argparse
import json
import shlex
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from agents.episode_sets import HELD_OUT_SEED
from agents.evaluate import _agent_env, load_shipped
from agents.guided.experts import Expert, make_expert
from agents.problems import PROBLEMS
from agents.shipping import POLICY_JSON, POLICY_NPZ, ShippedPolicy
from envs.wrappers import wrappers_from_spec
from experiments.commands.arguments import SEED_MAX, integer, path
from experiments.commands.train import parse_kwargs
from experiments.machine import machine_info

PARENT = "bench"
"""Below ``ejgym bench`` (:mod:`experiments.cli` finds it here)."""

MAX_EPISODES = 1_000
"""Most episodes of one measurement (the feedback costs up to about a tenth of a second per decision)."""
DEFAULT_EPISODES = 5
GOAL_RATIO = 0.01
"""Issue 28's goal: the network's cost per decision at most 1/100 of the optimal feedback's."""
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}
"""``wall``: elapsed time; ``cpu``: this process's CPU time (leaves out what the scheduler gives to others)."""
SIDES = ("network", "feedback")
ALONE = "network_alone"
"""The network timed again on each episode's observations in turn, with no feedback solve between two calls."""


def shipped_agent(folder: str, env_id: str | None, env_kwargs: dict[str, Any] | None) -> tuple[ShippedPolicy, Any, Expert]:
    """The shipped policy in ``folder``, its env (``env_id``/``env_kwargs`` override) and that env's optimal-feedback expert.

    The env is built as :func:`agents.evaluate.evaluate_shipped` builds it (checked id and arguments, the recorded
    wrappers by registry name, the spaces compared with the policy's); ``ValueError`` naming the flag otherwise.
    """
    where = Path(folder)
    if not where.exists():
        raise ValueError(f"--model: no such folder {where}; give a shipped agent's folder ({POLICY_JSON} and {POLICY_NPZ})")
    if not where.is_dir():
        raise ValueError(
            f"--model: {where} is a file, not a shipped agent's folder ({POLICY_JSON} and {POLICY_NPZ}, written by "
            "agents.shipping.export_run from a run folder)"
        )
    policy = load_shipped(where)
    if env_id is None and policy.env_id is None:
        raise ValueError(f"--env: {where / POLICY_JSON} records no env id; give --env")
    env_id = env_id or policy.env_id
    kwargs = dict(policy.env_kwargs) if env_kwargs is None else dict(env_kwargs)
    wrappers = wrappers_from_spec(
        [{w["name"]: w["kwargs"]} for w in policy.wrappers], f"--model: {where / POLICY_JSON}: wrappers"
    )
    env = _agent_env(policy, env_id, kwargs, wrappers, policy.env_id or env_id)
    try:
        expert = make_expert(env)
    except ValueError as error:  # not a registered problem's env, or a problem without an optimal feedback
        having = ", ".join(f"{name} ({', '.join(p.presets)})" for name, p in PROBLEMS.items() if p.expert is not None)
        raise ValueError(f"--env: {env_id}: {error}; an optimal feedback to compare with exists for {having}") from None
    return policy, env, expert


def add_agent_arguments(parser: argparse.ArgumentParser) -> None:
    """``--model`` (a shipped agent's folder), ``--env`` and ``--env-kwargs``: what :func:`shipped_agent` reads."""
    parser.add_argument(
        "--model", type=path, required=True, help=f"a shipped agent's folder ({POLICY_JSON} and {POLICY_NPZ}: data, no pickle)"
    )
    parser.add_argument("--env", help="env id (default: the one the agent was trained on)")
    parser.add_argument("--env-kwargs", help="env keyword arguments key=value,... (default: the agent's training ones)")


def check_episodes(episodes: Any, seed: Any) -> None:
    """``ValueError`` naming the flag unless ``episodes`` lies in [1, MAX_EPISODES] and all their seeds from ``seed`` are."""
    if not isinstance(episodes, int) or not 1 <= episodes <= MAX_EPISODES:
        raise ValueError(f"--episodes must be an integer in [1, {MAX_EPISODES}], got {episodes!r}")
    if not isinstance(seed, int) or not 0 <= seed <= SEED_MAX - MAX_EPISODES:
        raise ValueError(f"--seed must be an integer in [0, {SEED_MAX - MAX_EPISODES}], got {seed!r}")


def _timed(call: Callable[[], Any]) -> tuple[Any, float, float]:
    """``call()``, its wall-clock and its CPU seconds."""
    wall, cpu = time.perf_counter(), time.process_time()
    value = call()
    cpu_end = time.process_time()
    return value, time.perf_counter() - wall, cpu_end - cpu


def _episode(
    policy: ShippedPolicy, env: Any, expert: Expert, seed: int, times: dict[str, dict[str, list[float]]]
) -> dict[str, Any]:
    """One episode the network plays from ``env.reset(seed=seed)``, both sides timed at every decision (into ``times``)."""
    observation, _ = env.reset(seed=seed)
    _, setup_wall, setup_cpu = _timed(expert.start)
    failures_before = expert.failures
    decisions, total = 0, 0.0
    played: list[tuple[Any, np.ndarray]] = []
    while True:
        state_before = np.array(env.unwrapped.state, dtype=np.float64, copy=True)
        calls = {
            "network": lambda obs=observation: policy.predict(obs, deterministic=True)[0],
            "feedback": expert.label,
        }
        order = SIDES if decisions % 2 == 0 else SIDES[::-1]  # each side first at every other decision
        action = None
        for side in order:
            value, wall, cpu = _timed(calls[side])
            times[side]["wall"].append(wall)
            times[side]["cpu"].append(cpu)
            if side == "network":
                action = value
        if not np.array_equal(np.asarray(env.unwrapped.state, dtype=np.float64), state_before):
            raise RuntimeError(f"the {expert.name} moved the env's state when asked for its action")  # a bug of ours
        action = np.asarray(action).reshape(env.action_space.shape).astype(env.action_space.dtype)
        played.append((observation, action))
        observation, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        decisions += 1
        if terminated or truncated:
            break
    for seen, acted in played:  # the network alone, as a controller runs it: no solve between two calls
        value, wall, cpu = _timed(lambda obs=seen: policy.predict(obs, deterministic=True)[0])
        if not np.array_equal(np.asarray(value).reshape(env.action_space.shape).astype(env.action_space.dtype), acted):
            raise RuntimeError("the shipped network gave another action for the same observation")  # a bug of ours
        times[ALONE]["wall"].append(wall)
        times[ALONE]["cpu"].append(cpu)
    return {
        "seed": seed,
        "decisions": decisions,
        "return": total,
        "terminated": bool(terminated),
        "time": float(info["time"]),
        "feedback_failures": expert.failures - failures_before,
        "feedback_setup_s": {"wall": setup_wall, "cpu": setup_cpu},
    }


def _statistics(samples: list[float]) -> dict[str, float]:
    """Median, mean and 95th percentile (linear interpolation) of per-decision seconds."""
    values = np.asarray(samples, dtype=np.float64)
    return {"median_s": float(np.median(values)), "mean_s": float(np.mean(values)), "p95_s": float(np.percentile(values, 95))}


def _ratio(numerator: float, denominator: float) -> float | None:
    return numerator / denominator if denominator > 0 else None


def measure(folder: str, env_id: str | None, env_kwargs: dict[str, Any] | None, episodes: int, seed: int) -> dict[str, Any]:
    """Play ``episodes`` episodes of the shipped network (seeds ``seed, seed+1, ...``) and time both sides per decision."""
    check_episodes(episodes, seed)
    policy, env, expert = shipped_agent(folder, env_id, env_kwargs)
    times: dict[str, dict[str, list[float]]] = {side: {clock: [] for clock in CLOCKS} for side in (*SIDES, ALONE)}
    try:
        played = [_episode(policy, env, expert, seed + index, times) for index in range(episodes)]
    finally:
        env.close()
    sides = {side: {clock: _statistics(times[side][clock]) for clock in CLOCKS} for side in (*SIDES, ALONE)}

    def ratios_of(network: str) -> dict[str, dict[str, float | None]]:
        return {
            clock: {
                kind: _ratio(sides[network][clock][f"{kind}_s"], sides["feedback"][clock][f"{kind}_s"])
                for kind in ("median", "mean")
            }
            for clock in CLOCKS
        }

    ratios, alone = ratios_of("network"), ratios_of(ALONE)
    median, median_alone = ratios["wall"]["median"], alone["wall"]["median"]
    return {
        "model": str(folder),
        "algorithm": policy.algorithm,
        "env_id": env.spec.id if env.spec is not None else (env_id or policy.env_id),
        "env_kwargs": dict(policy.env_kwargs) if env_kwargs is None else dict(env_kwargs),
        "wrappers": policy.wrappers,
        "decision_period": expert.period,
        "seed": seed,
        "episodes": episodes,
        "decisions": sum(episode["decisions"] for episode in played),
        "network": sides["network"],
        ALONE: sides[ALONE],
        "feedback": {
            "expert": expert.name,
            **sides["feedback"],
            "solves": expert.solves,
            "failures": expert.failures,
            "setup_s": {clock: sum(e["feedback_setup_s"][clock] for e in played) for clock in CLOCKS},
        },
        "ratio": ratios,
        "ratio_alone": alone,
        "goal_ratio": GOAL_RATIO,
        "meets_goal": median is not None and median <= GOAL_RATIO,
        "meets_goal_alone": median_alone is not None and median_alone <= GOAL_RATIO,
        "per_episode": played,
    }


def _text(result: dict[str, Any]) -> str:
    """The one-line summary."""

    def micro(seconds: float) -> str:
        return f"{seconds * 1e6:,.1f} us" if seconds < 1e-3 else f"{seconds * 1e3:,.2f} ms"

    net, feedback, ratio = result["network"]["wall"], result["feedback"]["wall"], result["ratio"]
    cpu = ratio["cpu"]["median"]
    cpu_text = "n/a" if cpu is None else f"{cpu:.3g}"
    alone = result[ALONE]["wall"]
    return (
        f"{result['algorithm']} ({Path(result['model']).name}) on {result['env_id']}: {result['episodes']} episodes, "
        f"{result['decisions']} decisions; per decision median network {micro(net['median_s'])}, "
        f"{result['feedback']['expert']} {micro(feedback['median_s'])}; ratio {ratio['wall']['median']:.3g} wall, "
        f"{cpu_text} cpu (goal <= {GOAL_RATIO:g}: {'met' if result['meets_goal'] else 'not met'}); the network alone "
        f"{micro(alone['median_s'])}, ratio {result['ratio_alone']['wall']['median']:.3g} wall "
        f"({'met' if result['meets_goal_alone'] else 'not met'}); {result['machine']['date']}"
    )


def run(args: argparse.Namespace) -> int:
    """Measure and print (one line, or with --json one JSON object)."""
    env_kwargs = parse_kwargs(args.env_kwargs) if args.env_kwargs is not None else None
    before = machine_info()
    result = measure(args.model, args.env, env_kwargs, args.episodes, args.seed)
    result["machine"] = machine_info(load_average_before=before["load_average"], clocks=sorted(CLOCKS))
    result["date"] = result["machine"]["date"]
    result["command"] = shlex.join(["ejgym", *getattr(args, "argv", [])])
    print(json.dumps(result, indent=2) if args.json else _text(result))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym bench decisions``."""
    parser = subparsers.add_parser(
        "decisions",
        help="a shipped network's seconds per decision beside the optimal feedback's, timed at the same states",
        description=(
            "Play episodes of a shipped agent (its env and wrappers as recorded, or --env/--env-kwargs) and at every "
            "decision time, alternately first, the network's predict on the observation and the problem's optimal "
            "feedback (the expert that behaviour cloning and DAgger imitate) on the env's state, with the wall clock "
            "and the process's CPU clock. Prints the median, mean and 95th percentile per decision of each, and the "
            f"ratio network / feedback of the medians and of the means (issue 28's goal: <= {GOAL_RATIO:g})."
        ),
    )
    add_agent_arguments(parser)
    parser.add_argument(
        "--episodes",
        type=integer(1, MAX_EPISODES),
        default=DEFAULT_EPISODES,
        help=f"episodes the network plays, 1 to {MAX_EPISODES} (default {DEFAULT_EPISODES})",
    )
    parser.add_argument(
        "--seed",
        type=integer(0, SEED_MAX - MAX_EPISODES),
        default=HELD_OUT_SEED,
        help=f"seed of the first episode's reset (default {HELD_OUT_SEED}, the held-out episodes' first)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)
