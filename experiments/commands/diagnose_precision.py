"""``ejgym diagnose precision``: how precise a policy must be to score like the optimal feedback, and how precise it is.

A distilled policy imitates the problem's optimal feedback (the expert of :mod:`agents.guided.experts`). Two
measurements on the same episodes tell whether its fit is precise enough (issue 28: where the policy loses):

- **The expert with errors.** The optimal feedback itself plays each episode, with an independent Gaussian error
  of standard deviation ``sigma`` (a share of the action range's half-width) added to each decision's force and
  the sum clipped to the action bounds. It re-solves from every state it reaches, so the score it keeps at a given
  ``sigma`` is what a policy whose actions are that far off the optimum's, at random, can reach.
- **The network's errors.** The shipped network plays the same episodes; at every decision the expert is asked
  for its action at the same state (it only reads the env's state), and the distance between the two, in the same
  unit, is summarised over all decisions, those where the expert's action is at a bound and those where it is
  inside (the switches and the final approach, where a bang-bang optimum needs an exact force).
- **How fast the optimal action changes with the state** (``--perturb``, a problem with a goal box): at every
  state the network visits, the feedback is solved again from that state moved by a Gaussian of ``perturbation``
  goal-box half-widths in each coordinate (:meth:`agents.problems.Problem.state_probe`), and the change of its
  action (same unit) and of its least number of steps is summarised. A policy that locates the state only to
  within that much cannot be closer to the optimum's action than that change, wherever the optimum is inside the
  bounds.

The episodes default to the validation seeds (:data:`agents.episode_sets.VALIDATION_SEED` onwards): a diagnosis
that shapes a method must not look at the test episodes. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
from gymnasium import spaces

from agents.episode_sets import VALIDATION_SEED, VALIDATION_SPAN
from agents.guided.experts import Expert
from agents.rollout import run_episodes
from agents.scoring import score_episodes
from experiments.commands.arguments import SEED_MAX, integer
from experiments.commands.bench_decisions import MAX_EPISODES, add_agent_arguments, check_episodes, shipped_agent
from experiments.commands.train import parse_kwargs

PARENT = "diagnose"
"""Below ``ejgym diagnose`` (:mod:`experiments.cli` finds it here)."""

DEFAULT_EPISODES = 20
DEFAULT_SIGMAS = (0.0, 0.01, 0.03, 0.1)
MAX_SIGMA = 2.0
"""Largest error asked for: twice the half-width spans the whole action range."""
MAX_PERTURBATION = 100.0
"""Largest move of the state asked for, in goal-box half-widths."""


class ExpertWithErrors:
    """The expert as a policy (SB3's ``predict``), its action moved by a Gaussian error and clipped to the bounds."""

    def __init__(self, expert: Expert, space: spaces.Box, sigma: float, seed: int) -> None:
        """``sigma``: the error's standard deviation as a share of the action range's half-width."""
        self.expert, self.sigma = expert, sigma
        self.low = np.asarray(space.low, dtype=np.float64).reshape(-1)
        self.high = np.asarray(space.high, dtype=np.float64).reshape(-1)
        self.rng = np.random.default_rng(seed)
        self.shape, self.dtype = space.shape, space.dtype
        self.unlabelled = 0
        """Decisions the expert had no action for (played at the range's centre)."""

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        """The expert's action at the env's state (a new episode starts the expert), plus the error."""
        if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]):
            self.expert.start()
        label = self.expert.label()
        centre = 0.5 * (self.low + self.high)
        if label is None:
            self.unlabelled += 1
        action = centre if label is None else np.full_like(centre, float(label))
        if self.sigma > 0.0:
            action = action + self.sigma * 0.5 * (self.high - self.low) * self.rng.standard_normal(action.shape)
        return np.clip(action, self.low, self.high).astype(self.dtype).reshape(self.shape), state


def _scores(records: list[Any]) -> dict[str, Any]:
    scored = score_episodes(records)
    values = np.array([float(episode["score"]) for episode in scored])
    return {
        "median": float(np.median(values)),
        "p05": float(np.percentile(values, 5)),
        "minimum": float(values.min()),
        "success_rate": float(np.mean([bool(record.success) for record in records])),
    }


def _network_errors(policy: Any, env: Any, expert: Expert, episodes: int, seed: int) -> tuple[list[Any], dict[str, Any]]:
    """The network's episodes (as records) and its distance to the expert's action at every decision, summarised."""
    space = env.action_space
    half = 0.5 * (np.asarray(space.high, dtype=np.float64) - np.asarray(space.low, dtype=np.float64)).reshape(-1)
    low, high = np.asarray(space.low, dtype=np.float64).reshape(-1), np.asarray(space.high, dtype=np.float64).reshape(-1)
    errors: list[float] = []
    inside: list[bool] = []

    class Watched:
        """The network, with the expert asked at the same state before each of its actions."""

        def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
            if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]):
                expert.start()
            action, state = policy.predict(observation, deterministic=True)
            label = expert.label()
            if label is not None:
                played = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), low, high)
                errors.append(float(np.max(np.abs(played - float(label)) / half)))
                inside.append(bool(np.all((low < float(label)) & (float(label) < high))))
            return action, state

    records = run_episodes(Watched(), env, episodes, seed=seed)
    distance, interior = np.array(errors), np.array(inside, dtype=bool)

    def summary(mask: np.ndarray) -> dict[str, Any]:
        values = distance[mask]
        if values.size == 0:
            return {"decisions": 0}
        return {
            "decisions": int(values.size),
            "rms": float(np.sqrt(np.mean(values**2))),
            "median": float(np.median(values)),
            "p90": float(np.percentile(values, 90)),
            "share_above": {f"{s:g}": float(np.mean(values > s)) for s in (0.003, 0.01, 0.03, 0.1)},
        }

    return records, {
        "all": summary(np.ones(distance.shape, dtype=bool)),
        "expert_at_a_bound": summary(~interior),
        "expert_inside": summary(interior),
    }


def _label_sensitivity(
    policy: Any, env: Any, period: int, episodes: int, seed: int, perturbations: tuple[float, ...], noise_seed: int
) -> tuple[str, list[dict[str, Any]]]:
    """The feedback's action and steps at each state the network visits, against those from the state moved a little.

    The problem's :meth:`agents.problems.Problem.state_probe` solves the feedback afresh from any state and says how
    far one unit moves each coordinate; each state is moved by a Gaussian of ``perturbation`` units. Returns the
    unit, in words, and one summary per perturbation.
    """
    from agents.problems import problem_of

    problem = problem_of(env)
    rng = np.random.default_rng(noise_seed)
    changes: dict[float, list[tuple[float, bool, bool]]] = {e: [] for e in perturbations}
    unit = ""
    for index in range(episodes):
        observation, _ = env.reset(seed=seed + index)
        probe = problem.state_probe(env, period)
        if probe is None:
            raise ValueError(f"--perturb: the {problem.title} problem has no goal box to measure a move of its states by")
        unit = probe.unit
        while True:
            state = np.array(env.unwrapped.state, dtype=np.float64)
            here = probe.solve(state)
            if here is not None:
                inside = abs(here[0]) < 1.0
                for perturbation in perturbations:
                    moved = probe.solve(state + perturbation * probe.scale * rng.standard_normal(state.size))
                    if moved is not None:
                        change = abs(moved[0] - here[0])  # the range [-1, 1]: half-width 1
                        changes[perturbation].append((change, inside, moved[1] != here[1]))
            action, _ = policy.predict(observation, deterministic=True)
            observation, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break

    def summary(values: list[float]) -> dict[str, Any]:
        if not values:
            return {"decisions": 0}
        array = np.asarray(values)
        return {"decisions": int(array.size), "median": float(np.median(array)),
                "share_above": {f"{s:g}": float(np.mean(array > s)) for s in (0.01, 0.1)}}  # fmt: skip

    return unit, [
        {
            "perturbation": float(perturbation),
            "expert_inside": summary([c for c, inside, _ in rows if inside]),
            "expert_at_a_bound": summary([c for c, inside, _ in rows if not inside]),
            "steps_changed": float(np.mean([steps for _, _, steps in rows])) if rows else None,
        }
        for perturbation, rows in changes.items()
    ]


def diagnose(
    folder: str,
    env_id: str | None,
    env_kwargs: dict[str, Any] | None,
    episodes: int,
    seed: int,
    sigmas: tuple[float, ...],
    noise_seed: int = 0,
    perturbations: tuple[float, ...] = (),
) -> dict[str, Any]:
    """The measurements on episodes ``seed, seed + 1, ...`` of the shipped agent's env (see the module's doc)."""
    check_episodes(episodes, seed)
    if not sigmas or any(not (0.0 <= s <= MAX_SIGMA) for s in sigmas):  # also refuses NaN
        raise ValueError(f"--sigma must be one or more numbers in [0, {MAX_SIGMA:g}], got {list(sigmas)!r}")
    if any(not (0.0 <= e <= MAX_PERTURBATION) for e in perturbations):
        raise ValueError(
            f"--perturb must be numbers in [0, {MAX_PERTURBATION:g}] goal-box half-widths, got {list(perturbations)!r}"
        )
    policy, env, expert = shipped_agent(folder, env_id, env_kwargs)
    sensitivity, unit = None, ""
    try:
        if perturbations:  # first: a refusal (a problem without a goal box) before the longer measurements
            unit, sensitivity = _label_sensitivity(policy, env, expert.period, episodes, seed, perturbations, noise_seed)
        if not isinstance(env.action_space, spaces.Box):
            raise ValueError(
                f"--model: {folder} acts on a {type(env.action_space).__name__} action space; an error of a force "
                "is measured on a continuous (Box) action space only"
            )
        rows = []
        for index, sigma in enumerate(sigmas):
            player = ExpertWithErrors(expert, env.action_space, float(sigma), noise_seed + index)
            rows.append({"sigma": float(sigma), **_scores(run_episodes(player, env, episodes, seed=seed)),
                         "unlabelled": player.unlabelled})  # fmt: skip
        records, errors = _network_errors(policy, env, expert, episodes, seed)
        network = _scores(records)
    finally:
        env.close()
    return {
        "model": str(folder),
        "algorithm": policy.algorithm,
        "env_id": env.spec.id if env.spec is not None else (env_id or policy.env_id),
        "expert": expert.name,
        "decision_period": expert.period,
        "seed": seed,
        "episodes": episodes,
        "validation_episodes": VALIDATION_SEED <= seed and seed + episodes <= VALIDATION_SEED + VALIDATION_SPAN,
        "error_unit": "share of the action range's half-width",
        "expert_with_errors": rows,
        "network": network,
        "network_errors": errors,
        **({"perturbation_unit": unit, "label_sensitivity": sensitivity} if sensitivity is not None else {}),
    }


def _numbers(text: str, largest: float) -> tuple[float, ...]:
    """A comma-separated list of numbers in [0, largest]."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers in [0, {largest:g}], got {text!r}") from None
    if not values or any(not (0.0 <= v <= largest) for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers in [0, {largest:g}], got {text!r}")
    return values


def _sigmas(text: str) -> tuple[float, ...]:
    """A comma-separated list of errors in [0, MAX_SIGMA]."""
    return _numbers(text, MAX_SIGMA)


def _perturbations(text: str) -> tuple[float, ...]:
    """A comma-separated list of perturbations in [0, MAX_PERTURBATION] goal-box half-widths."""
    return _numbers(text, MAX_PERTURBATION)


def run(args: argparse.Namespace) -> int:
    """Print the diagnosis as one JSON object."""
    env_kwargs = parse_kwargs(args.env_kwargs) if args.env_kwargs is not None else None
    result = diagnose(
        args.model, args.env, env_kwargs, args.episodes, args.seed, args.sigma, args.noise_seed, args.perturb or ()
    )
    print(json.dumps(result, indent=1))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``precision`` under ``ejgym diagnose``."""
    parser = subparsers.add_parser(
        "precision",
        help="the score the optimal feedback keeps with errors on its actions, beside a network's own errors",
        description=(
            "On the same episodes (by default validation episodes): the optimal feedback with a Gaussian error of "
            "each --sigma (a share of the action range's half-width) on every decision, and a shipped network with "
            "its distance to the feedback's action at every state it visits (all decisions; where the feedback is "
            "at a bound; where it is inside). Tells how precise a distilled policy must be, and how precise it is."
        ),
    )
    add_agent_arguments(parser)
    parser.add_argument(
        "--episodes",
        type=integer(1, MAX_EPISODES),
        default=DEFAULT_EPISODES,
        help=f"episodes, 1 to {MAX_EPISODES} (default {DEFAULT_EPISODES})",
    )
    parser.add_argument(
        "--seed",
        type=integer(0, SEED_MAX - MAX_EPISODES),
        default=VALIDATION_SEED,
        help=f"seed of the first episode's reset (default {VALIDATION_SEED}, the validation episodes' first)",
    )
    parser.add_argument(
        "--sigma",
        type=_sigmas,
        default=DEFAULT_SIGMAS,
        help=f"errors of the feedback, comma-separated, each in [0, {MAX_SIGMA:g}] "
        f"(default {','.join(f'{s:g}' for s in DEFAULT_SIGMAS)})",
    )
    parser.add_argument(
        "--noise-seed", type=integer(0, SEED_MAX - 100), default=0, help="seed of the errors' generator (default 0)"
    )
    parser.add_argument(
        "--perturb",
        type=_perturbations,
        help=f"a problem with a goal box: also re-solve the feedback from each visited state moved by these many goal-box "
        f"half-widths (comma-separated, each in [0, {MAX_PERTURBATION:g}]) and report how much its action changes",
    )
    parser.set_defaults(handler=run)
