"""What every part of the report shares: agent rows over seeds, the decision period, replays, plotting.

Nothing here knows a problem: the problem-specific parts live in :mod:`experiments.sections`.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import gymnasium as gym
import numpy as np

import envs
from agents.algorithms import ALGORITHMS
from agents.checks import check_env
from agents.guided import GUIDED
from agents.metrics import summarize
from agents.rollout import decision_period as wrapped_period
from agents.statistics import task_intervals
from envs.reset_options import NOMINAL_START
from envs.wrappers import wrappers_from_spec

Rows = dict[tuple[str, str], dict[str, Any]]
"""Agent rows by ``(env id, algorithm)``."""


def seeds_text(count: int) -> str:
    """``'1 seed'``, ``'3 seeds'``."""
    return f"{count} seed" if count == 1 else f"{count} seeds"


def decisions_text(count: int) -> str:
    """A decision count in two significant figures: ``'64'``, ``'18 k'``, ``'250 k'``, ``'1.4 M'``."""
    thousands = float(f"{count / 1e3:.2g}")
    if thousands >= 1_000:
        return f"{float(f'{count / 1e6:.2g}'):g} M"
    if count >= 1_000:
        return f"{thousands:g} k"
    return str(count)


def agent_label(run: dict[str, Any]) -> str:
    """The row an agent belongs to: its algorithm (a key of ``ALGORITHMS``), or ``'<algorithm>+<method>'`` if guided.

    Guided agents used the optimum in training (:mod:`agents.guided`): they get rows of their own and are
    never aggregated with pure RL.
    """
    job = run.get("job", {})
    method = dict(job.get("guided") or ()).get("method")
    if method:
        return f"{run['algo']}+{method}"
    return f"{run['algo']}{SEARCH_SUFFIX}" if job.get("search") else str(run["algo"])


SEARCH_SUFFIX = "-search"
"""Appended to the row label of agents whose RL was followed by the output-layer search (pure RL)."""


def is_guided(label: str) -> bool:
    """Whether a row label (:func:`agent_label`) is a guided method's."""
    return "+" in label


def is_searched(label: str) -> bool:
    """Whether a row label is of pure RL followed by the output-layer search (:mod:`agents.search`)."""
    return not is_guided(label) and label.endswith(SEARCH_SUFFIX)


def algorithm_order(names: Any) -> list[str]:
    """Row labels in the order of :data:`agents.algorithms.ALGORITHMS`: pure RL, with the search, guided, unknown."""
    names = set(names)
    order = [name for name in ALGORITHMS if name in names]
    algos = list(ALGORITHMS)

    def position(label: str) -> tuple[int, str]:
        algo = label.split("+")[0].removesuffix(SEARCH_SUFFIX)
        return (algos.index(algo) if algo in algos else len(algos), label)

    searched = sorted((name for name in names if is_searched(name)), key=position)
    guided = sorted((name for name in names if is_guided(name)), key=position)
    return order + searched + guided + sorted(names - set(ALGORITHMS) - set(searched) - set(guided))


def algorithm_title(name: str) -> str:
    """How the report names an algorithm (its ``title`` in ``ALGORITHMS``), a searched row or a guided one.

    ``'<title> + output-layer search'`` (pure RL), ``'<title> + <the guided method's title> (guided)'``.
    """
    if is_searched(name):
        return f"{algorithm_title(name.removesuffix(SEARCH_SUFFIX))} + output-layer search"
    if is_guided(name):
        algo, method = name.split("+", 1)
        title = GUIDED[method].title if method in GUIDED else method
        # what the method is, not what happened: whether RL improved the clone is the row's name (row_name)
        return f"{algorithm_title(algo)} + {title.removesuffix(', then RL')} (guided)"
    return ALGORITHMS[name].title if name in ALGORITHMS else name.upper()


CLONE_NAMES = {"bc": "BC clone", "dagger": "DAgger clone"}
"""How a row names the clone a guided method starts RL from."""


def _clone_and_title(label: str) -> tuple[str, str] | None:
    """A guided label's clone name and its RL algorithm's title; ``None`` for a row without a named clone."""
    if not is_guided(label):
        return None
    algo, method = label.split("+", 1)
    clone = CLONE_NAMES.get(method)
    return None if clone is None else (clone, algorithm_title(algo))


def row_name(label: str, runs: list[dict[str, Any]]) -> str:
    """The row's name by what happened: a guided row whose clone was always selected says RL did not improve it."""
    named = _clone_and_title(label)
    if named is None or not all((run.get("guided") or {}).get("clone") for run in runs):
        return algorithm_title(label)
    clone, title = named
    chosen = sum(bool(run["guided"].get("selected_is_clone")) for run in runs)
    if chosen == len(runs):
        return f"{clone}; RL did not improve it"
    if chosen == 0:
        return f"{clone}, then {title}"
    return f"{clone}, then {title} (the clone selected on {chosen} of {len(runs)} seeds)"


def shared_row_name(label: str) -> str:
    """A row's name over presets whose names (:func:`row_name`) differ: what the row is, each cell saying what happened.

    A guided row's seeds may select the clone on one preset and RL's checkpoint on another, so no name
    by what happened holds for the whole row; the README's table then names the method and each cell
    says on how many seeds the clone was selected.
    """
    named = _clone_and_title(label)
    if named is None:
        return algorithm_title(label)
    clone, title = named
    return f"{clone}, then {title} (each cell: on how many seeds the clone was selected)"


def decision_period(run: dict[str, Any]) -> int:
    """Env steps per agent decision of a trained agent, from its training config.

    Recorded by the trainer as ``decision_period``; for a run recorded before that, the training
    wrappers of its recorded hyperparameters are built around its env and asked (nothing is parsed
    or assumed). The file is data: its wrappers are names of :data:`envs.wrappers.WRAPPERS` (or their
    zoo aliases) with literal arguments, and any other name is a ``ValueError`` naming it.
    """
    config = run["config"]
    if "decision_period" in config:
        period = config["decision_period"]
        if isinstance(period, bool) or not isinstance(period, int) or period < 1:
            raise ValueError(
                f"the agent result of {run.get('env_id')!r} ({run.get('algo')}, seed {run.get('seed')}): "
                f"config.decision_period must be an integer >= 1, got {period!r}"
            )
        return period
    gym.register_envs(envs)
    where = f"the agent result of {run.get('env_id')!r} ({run.get('algo')}, seed {run.get('seed')}): env_wrapper"
    wrappers = wrappers_from_spec(config["hyperparams"].get("env_wrapper"), where)
    env = check_env(run["env_id"], run["evaluation"].get("env_kwargs") or {}, flag="env_id")
    for wrapper, kwargs in wrappers:
        env = wrapper(env, **kwargs)
    try:
        return wrapped_period(env)
    finally:
        env.close()


def learned_source(run: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The episode of an agent record that the figures draw, and the reset options that replay it.

    The selected model's episode from the paper's exact start (``selected.nominal``: the start the optimum
    of the figures is drawn from, recorded with its trajectory), with :data:`NOMINAL_START`; for a record
    without it (a family's, or the old protocol's), its first test episode, from its seed alone.
    """
    nominal = ((run.get("selected") or {}).get("nominal") or {}).get("episodes") or []
    if nominal:
        return nominal[0], dict(NOMINAL_START)
    return run["evaluation"]["episodes"][0], None


def replay_at_env_steps(
    run: dict[str, Any], episode: dict[str, Any], reset_options: dict[str, Any] | None = None
) -> tuple[np.ndarray, float] | None:
    """The learned episode's states at every env step: its recorded actions, each held for the decision period.

    The result file records one state per agent decision; the figures draw the trajectory between them by
    replaying the recorded actions in the same (deterministic) env, built from the run's env id and keyword
    arguments and reset with the episode's seed and ``reset_options`` (:func:`learned_source`'s). The
    replay must pass through every recorded state; if it does not (another start, a changed model), None,
    and the figures fall back to the recorded decision points.
    """
    gym.register_envs(envs)
    repeat = decision_period(run)
    actions = episode.get("actions") or []
    recorded = np.asarray(episode.get("states") or [], dtype=float)
    if not actions or recorded.shape[0] != len(actions) + 1:
        return None
    env = gym.make(run["env_id"], **(run["evaluation"].get("env_kwargs") or {})).unwrapped
    try:
        _, info = env.reset(seed=int(episode.get("seed", 0)), options=reset_options)
        states = [np.asarray(info["state"], dtype=float)]
        dt = None
        done = False
        for action in actions:
            for _ in range(repeat):
                _, _, terminated, truncated, info = env.step(np.asarray([action], dtype=np.float32))
                states.append(np.asarray(info["state"], dtype=float))
                dt = dt if dt is not None else float(info["time"])  # the time after one step is dt
                done = terminated or truncated
                if done:
                    break
            if done:
                break
    finally:
        env.close()
    states = np.asarray(states)
    indices = list(range(0, states.shape[0], repeat))  # the reset and the end of every whole decision
    if indices[-1] != states.shape[0] - 1:
        indices.append(states.shape[0] - 1)  # the episode ended inside the last decision's repeat
    at_decisions = states[indices]
    if at_decisions.shape != recorded.shape or not np.allclose(at_decisions, recorded, rtol=1e-6, atol=1e-9):
        return None
    return states, float(dt if dt is not None else 0.0)


def runs_of(results: dict[str, Any], env_id: str, algo: str) -> list[dict[str, Any]]:
    """The agents of one (env id, algorithm), every seed."""
    return [run for run in results["agents"] if run["env_id"] == env_id and agent_label(run) == algo]


def agent_rows(results: dict[str, Any]) -> Rows:
    """Aggregate the agents over seeds: one row per (env id, algo)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for agent in results["agents"]:
        groups[(agent["env_id"], agent_label(agent))].append(agent)
    rows = {}
    for key, runs in groups.items():
        runs = sorted(runs, key=lambda run: run["seed"])
        scores = [run["evaluation"]["summary"]["median"] for run in runs]
        successes = [run["evaluation"]["summary"]["success_rate"] == 1.0 for run in runs]
        summary = summarize(scores, successes, statistic="median")
        # the interval of the median over seeds, with what it is and its n (a range below 5 seeds, not a CI)
        interval = task_intervals({"seeds": np.asarray(scores)}, "median", seed=0)["seeds"]
        best = max(runs, key=lambda run: run["evaluation"]["summary"]["median"])
        episode, options = learned_source(best)
        rows[key] = {
            "summary": summary,
            "name": row_name(key[1], runs),
            "interval": interval,
            "scores": scores,
            "seeds": [run["seed"] for run in runs],
            "timesteps": int(np.median([run["timesteps"] for run in runs])),
            "env_steps": int(np.median([run["timesteps"] * decision_period(run) for run in runs])),
            "minutes": float(np.median([run["train_seconds"] for run in runs])) / 60.0,
            "success_rate": float(np.mean([run["evaluation"]["summary"]["success_rate"] for run in runs])),
            "best": best,
            "best_episode": episode,
            "best_episode_options": options,
            "times": [run["evaluation"]["episodes"][0].get("time", float("nan")) for run in runs],
            "achieved": [run["evaluation"]["episodes"][0].get("achieved") for run in runs],
        }
    return rows


def best_agent(rows: Rows, env_id: str) -> dict[str, Any] | None:
    """The row whose best seed scores highest on ``env_id`` (None without agents)."""
    candidates = [row for (eid, _), row in rows.items() if eid == env_id]
    if not candidates:
        return None
    return max(candidates, key=lambda row: row["best"]["evaluation"]["summary"]["median"])


def algorithms_on(rows: Rows, env_id: str) -> list[str]:
    """The algorithms trained on ``env_id``, in table order."""
    return algorithm_order(algo for (eid, algo) in rows if eid == env_id)


def pyplot() -> Any:
    """Matplotlib's pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def sign_changes(actions: list[float]) -> int:
    """How often a control sequence changes sign (zeros skipped)."""
    signs = np.sign([a for a in actions if abs(a) > 1e-9])
    return int(np.count_nonzero(np.diff(signs))) if signs.size else 0


def reference_policy_row(title: str, label: str, evaluation: dict[str, Any], extra: str) -> str:
    """A table row of a reference or baseline policy: score statistics then ``extra`` cells."""
    s = evaluation["summary"]
    # a reference's recorded interval is its IQM's over the episodes (``summarize``'s default), so it says so; one
    # episode (the paper's start, on a preset without test episodes) has no interval
    n = int(s.get("count", 1))
    interval = "- (1 episode)"
    if n > 1:
        interval = f"[{s['ci95_low']:.4f}, {s['ci95_high']:.4f}] (95 % CI of the IQM, n = {n} episodes)"
    return f"| {title} | {label} | {s['median']:.4f} | {s['iqm']:.4f} | {interval} | {extra} | | |"


def agent_row(title: str, algo: str, row: dict[str, Any], extra: str) -> str:
    """A table row of an algorithm over seeds: score statistics, ``extra`` cells, budget and wall-clock."""
    s, interval = row["summary"], row["interval"]
    return (
        f"| {title} | {row.get('name', algorithm_title(algo))} ({seeds_text(len(row['seeds']))}) | "
        f"{s.median:.4f} | {s.iqm:.4f} | "
        f"[{interval.low:.4f}, {interval.high:.4f}] ({interval.label}) | {extra} | "
        f"{row['env_steps']:,} ({row['timesteps']:,}) | {row['minutes']:.1f} |"
    )


def learned_episode(reference: dict[str, Any], best: dict[str, Any]) -> dict[str, Any] | None:
    """The best agent's episode for a figure: actions per decision, states at every env step where the replay allows.

    The episode is :func:`learned_source`'s (the selected model's from the paper's start); None when it was
    recorded without its actions and states.
    """
    episode = best["best_episode"]
    if not episode.get("actions") or not episode.get("states"):
        return None
    decision_dt = reference["dt"] * decision_period(best["best"])  # one recorded action and state per decision
    states, state_dt = np.asarray(episode["states"]), decision_dt
    replayed = replay_at_env_steps(best["best"], episode, best.get("best_episode_options"))
    if replayed is not None:
        states, state_dt = replayed  # the same trajectory at every env step, not only at the decisions
    actions = np.asarray(episode["actions"])
    return {
        "episode": episode,
        "algo": algorithm_title(agent_label(best["best"])),
        "actions": actions,
        "action_times": np.arange(actions.size) * decision_dt,
        "states": states,
        "state_times": np.arange(states.shape[0]) * state_dt,
    }


def save_figure(fig: Any, axes: Any, title: str, path: Any, legend_size: int = 8) -> None:
    """Grid and legend on every axis, the title, and the PNG written at the report's resolution."""
    for axis in np.atleast_1d(axes):
        axis.grid(alpha=0.3)
        axis.legend(fontsize=legend_size)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)
