"""``ejgym benchmark``: the project's main job (grows with the solver, agent and report issues).

At this stage it rolls out the non-learned baseline policies on every preset of both environments
and writes a short report; the optimum, the agents and the figures join as they are built.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.policies import constant_policy, rigid_body_policy, stiff_when_moving_outward_policy


def _rollout(env: gym.Env, policy: Any) -> dict[str, Any]:
    observation, _ = env.reset(seed=0)
    state, start, total = None, np.ones(1, dtype=bool), 0.0
    while True:
        action, state = policy.predict(observation, state=state, episode_start=start)
        start = np.zeros(1, dtype=bool)
        observation, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if terminated or truncated:
            return {"return": total, "terminated": bool(terminated), **info}


def quick_baselines() -> list[dict[str, Any]]:
    """One episode of each baseline on each preset."""
    rows: list[dict[str, Any]] = []
    for case in ("A", "B", "C"):
        env = gym.make("ViscoElasticRestToRest-v0", case=case)
        task = env.unwrapped.task
        outcome = _rollout(env, rigid_body_policy(task.joint, task.target, task.dt))
        rows.append(
            {
                "task": f"rest-to-rest {case}",
                "policy": "rigid-body bang-bang",
                "result": f"{'reached' if outcome['is_success'] else 'missed'} the goal at t = {outcome['time']:.2f} s",
            }
        )
    for spring in ("linear", "cubic"):
        for final_time in (2.0, 4.0):
            env = gym.make("VSAEnergyPumping-v0", spring=spring, final_time=final_time)
            for name, policy in (
                ("u = +1", constant_policy(1.0, 3)),
                ("stiff when moving outward", stiff_when_moving_outward_policy()),
            ):
                outcome = _rollout(env, policy)
                rows.append(
                    {
                        "task": f"VSA {spring}, T = {final_time:g} s",
                        "policy": name,
                        "result": f"|phi(T)| = {abs(outcome['deflection']):.4f} rad",
                    }
                )
    return rows


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and write its report."""
    if not args.quick:
        raise ValueError("only --quick is available at this stage")
    start = time.perf_counter()
    rows = quick_baselines()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Quick benchmark", "", "| task | policy | result |", "|---|---|---|"]
    lines += [f"| {row['task']} | {row['policy']} | {row['result']} |" for row in rows]
    lines += ["", f"Wall-clock time: {time.perf_counter() - start:.1f} s."]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"\nreport written to {out / 'report.md'}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym benchmark``."""
    parser = subparsers.add_parser(
        "benchmark",
        help="the main job: solve, train, evaluate and write the report (--quick: a few minutes)",
        description="Run the benchmark protocol and write its report (report.md) under --out.",
    )
    parser.add_argument("--quick", action="store_true", help="the short protocol (the README's main job)")
    parser.add_argument("--out", default="reports/quick", help="folder of the report (default reports/quick)")
    parser.set_defaults(handler=run)
