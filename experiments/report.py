"""Build the benchmark report (``report.md`` and PNG figures) from the result files alone.

``ejgym report results/full --out reports/full`` rebuilds it without solving or training anything:
every number and curve comes from the JSON files written by :mod:`experiments.benchmark`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from agents.metrics import summarize

TASK_TITLES = {
    "ViscoElasticRestToRestA-v0": "case A (k = 0.5 N/m, real eigenvalues)",
    "ViscoElasticRestToRestB-v0": "case B (k = 1 N/m, coincident eigenvalues)",
    "ViscoElasticRestToRestC-v0": "case C (k = 2 N/m, complex eigenvalues)",
    "VSAEnergyPumpingLinearT2-v0": "linear springs, T = 2 s",
    "VSAEnergyPumpingLinearT4-v0": "linear springs, T = 4 s",
    "VSAEnergyPumpingCubicT2-v0": "cubic springs, T = 2 s",
    "VSAEnergyPumpingCubicT4-v0": "cubic springs, T = 4 s",
}
POLICY_TITLES = {
    "lp": "discrete-time optimum (LP bound)",
    "optimal": "certified continuous optimum, executed at dt",
    "rigid": "rigid-body bang-bang (baseline)",
    "vsa-optimal": "optimum (indirect method), executed at dt",
    "stiff": "never switch, u = +1 (baseline)",
    "outward": "stiff when moving outward (baseline)",
}


def _seeds(count: int) -> str:
    """``'1 seed'``, ``'3 seeds'``."""
    return f"{count} seed" if count == 1 else f"{count} seeds"


def load_results(folder: str | Path) -> dict[str, Any]:
    """Every result file of one protocol folder."""
    folder = Path(folder)
    if not (folder / "references").is_dir():
        raise ValueError(f"{folder} holds no benchmark results (expected {folder}/references/ and {folder}/agents/)")
    # Each file is checked against the schema of what the report reads (experiments.result_files): a
    # damaged one is refused by name (ejgym benchmark redoes its unit) rather than read half.
    from experiments.result_files import load_agent, load_fig6, load_meta, load_reference

    references = {
        path.stem: load_reference(path) for path in sorted((folder / "references").glob("*.json")) if path.stem != "fig6"
    }
    fig6 = folder / "references" / "fig6.json"
    agents = [load_agent(path) for path in sorted((folder / "agents").glob("*.json"))] if (folder / "agents").is_dir() else []
    meta_file = folder / "meta.json"
    return {
        "folder": folder,
        "references": references,
        "fig6": load_fig6(fig6) if fig6.exists() else None,
        "agents": agents,
        "meta": load_meta(meta_file) if meta_file.exists() else {},
    }


def _format(value: float, digits: int = 3) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def action_repeat(run: dict[str, Any]) -> int:
    """The action repeat of a trained agent (1 without the ActionRepeat wrapper), from its config record."""
    wrappers = run["config"]["hyperparams"].get("env_wrapper") or []
    for item in wrappers if isinstance(wrappers, list) else [wrappers]:
        if isinstance(item, dict) and "envs.wrappers.ActionRepeat" in item:
            return int(item["envs.wrappers.ActionRepeat"].get("repeat", 2))
    return 1


def replay_at_env_steps(run: dict[str, Any], episode: dict[str, Any]) -> tuple[np.ndarray, float] | None:
    """The learned episode's states at every env step: its recorded actions, each held for the action repeat.

    The result file records one state per agent decision; the figures draw the trajectory between them by
    replaying the recorded actions in the same (deterministic) env, built from the run's env id and keyword
    arguments. The replay must pass through every recorded state; if it does not (a randomised env, a
    changed model), None, and the figures fall back to the recorded decision points.
    """
    import gymnasium as gym

    import envs

    gym.register_envs(envs)
    repeat = action_repeat(run)
    actions = episode.get("actions") or []
    recorded = np.asarray(episode.get("states") or [], dtype=float)
    if not actions or recorded.shape[0] != len(actions) + 1:
        return None
    env = gym.make(run["env_id"], **(run["evaluation"].get("env_kwargs") or {})).unwrapped
    try:
        _, info = env.reset(seed=0)
        dt = float(env.task.dt) if hasattr(env, "task") else float(env.dt)
        states = [np.asarray(info["state"], dtype=float)]
        done = False
        for action in actions:
            for _ in range(repeat):
                _, _, terminated, truncated, info = env.step(np.asarray([action], dtype=np.float32))
                states.append(np.asarray(info["state"], dtype=float))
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
    return states, dt


def agent_rows(results: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    """Aggregate the agents over seeds: one row per (env id, algo)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for agent in results["agents"]:
        groups[(agent["env_id"], agent["algo"])].append(agent)
    rows = {}
    for key, runs in groups.items():
        runs = sorted(runs, key=lambda run: run["seed"])
        scores = [run["evaluation"]["summary"]["median"] for run in runs]
        successes = [run["evaluation"]["summary"]["success_rate"] == 1.0 for run in runs]
        summary = summarize(scores, successes, statistic="median")
        best = max(runs, key=lambda run: run["evaluation"]["summary"]["median"])
        episode = best["evaluation"]["episodes"][0]
        rows[key] = {
            "summary": summary,
            "scores": scores,
            "seeds": [run["seed"] for run in runs],
            "timesteps": int(np.median([run["timesteps"] for run in runs])),
            "env_steps": int(np.median([run["timesteps"] * action_repeat(run) for run in runs])),
            "minutes": float(np.median([run["train_seconds"] for run in runs])) / 60.0,
            "success_rate": float(np.mean([run["evaluation"]["summary"]["success_rate"] for run in runs])),
            "best": best,
            "best_episode": episode,
            "times": [run["evaluation"]["episodes"][0]["time"] for run in runs],
            "achieved": [run["evaluation"]["episodes"][0].get("achieved") for run in runs],
        }
    return rows


# ---------------------------------------------------------------------- tables
def rest_to_rest_table(results: dict[str, Any], rows: dict[tuple[str, str], dict[str, Any]]) -> list[str]:
    """Markdown table of the rest-to-rest presets."""
    lines = [
        "| preset | policy | score t_lp/t: median | IQM | 95 % CI | success | time t (s) | t_f*/t | "
        "env steps (decisions) | wall-clock per agent (min) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id, reference in sorted(results["references"].items()):
        if reference["kind"] != "rest-to-rest":
            continue
        title = TASK_TITLES.get(env_id, env_id)
        optimum = reference["optimum"]
        lines.append(
            f"| {title} | certified continuous optimum t_f* (seed 000: {optimum['final_time']:.4f} s) | | | | | "
            f"{optimum['final_time']:.4f} | 1 | | |"
        )
        for name in ("lp", "optimal", "rigid"):
            evaluation = reference["policies"][name]
            s = evaluation["summary"]
            episode = evaluation["episodes"][0]
            lines.append(
                f"| {title} | {POLICY_TITLES[name]} | {s['median']:.4f} | {s['iqm']:.4f} | "
                f"[{s['ci95_low']:.4f}, {s['ci95_high']:.4f}] | {s['success_rate']:.0%} | {episode['time']:.2f} | "
                f"{episode['score_continuous']:.4f} | | |"
            )
        for algo in ("ppo", "sac"):
            row = rows.get((env_id, algo))
            if row is None:
                continue
            s = row["summary"]
            times = ", ".join(f"{t:.2f}" for t in row["times"])
            continuous = np.median(
                [run["evaluation"]["summary"]["median_score_continuous"] for run in _runs(results, env_id, algo)]
            )
            lines.append(
                f"| {title} | {algo.upper()} ({_seeds(len(row['seeds']))}) | {s.median:.4f} | {s.iqm:.4f} | "
                f"[{s.ci95_low:.4f}, {s.ci95_high:.4f}] | {row['success_rate']:.0%} | {times} | {continuous:.4f} | "
                f"{row['env_steps']:,} ({row['timesteps']:,}) | {row['minutes']:.1f} |"
            )
    return lines


def _runs(results: dict[str, Any], env_id: str, algo: str) -> list[dict[str, Any]]:
    return [run for run in results["agents"] if run["env_id"] == env_id and run["algo"] == algo]


def vsa_table(results: dict[str, Any], rows: dict[tuple[str, str], dict[str, Any]]) -> list[str]:
    """Markdown table of the VSA presets."""
    lines = [
        "| preset | policy | score abs(phi(T))/max: median | IQM | 95 % CI | abs(phi(T)) (rad) | stiff energy at T (J) | "
        "env steps (decisions) | wall-clock per agent (min) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id, reference in sorted(results["references"].items()):
        if reference["kind"] != "vsa":
            continue
        title = TASK_TITLES.get(env_id, env_id)
        optimum = reference["optimum"]
        lines.append(
            f"| {title} | optimum max abs(phi(T)) (indirect method, continuous) | 1 | | | {optimum['max_deflection']:.4f} | "
            f"{optimum['potential_energy_stiff']:.3f} | | |"
        )
        for name in ("vsa-optimal", "stiff", "outward"):
            evaluation = reference["policies"][name]
            s = evaluation["summary"]
            episode = evaluation["episodes"][0]
            lines.append(
                f"| {title} | {POLICY_TITLES[name]} | {s['median']:.4f} | {s['iqm']:.4f} | "
                f"[{s['ci95_low']:.4f}, {s['ci95_high']:.4f}] | {abs(episode['deflection']):.4f} | "
                f"{episode['potential_energy_stiff']:.3f} | | |"
            )
        for algo in ("ppo", "sac"):
            row = rows.get((env_id, algo))
            if row is None:
                continue
            s = row["summary"]
            achieved = ", ".join(f"{a:.3f}" for a in row["achieved"])
            energies = [run["evaluation"]["episodes"][0]["potential_energy_stiff"] for run in _runs(results, env_id, algo)]
            lines.append(
                f"| {title} | {algo.upper()} ({_seeds(len(row['seeds']))}) | {s.median:.4f} | {s.iqm:.4f} | "
                f"[{s.ci95_low:.4f}, {s.ci95_high:.4f}] | {achieved} | {np.median(energies):.3f} | "
                f"{row['env_steps']:,} ({row['timesteps']:,}) | {row['minutes']:.1f} |"
            )
    return lines


# ---------------------------------------------------------------------- figures
def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _best_agent(rows: dict[tuple[str, str], dict[str, Any]], env_id: str) -> dict[str, Any] | None:
    candidates = [row for (eid, _), row in rows.items() if eid == env_id]
    if not candidates:
        return None
    return max(candidates, key=lambda row: row["best"]["evaluation"]["summary"]["median"])


def rest_to_rest_figure(env_id: str, reference: dict[str, Any], best: dict[str, Any] | None, path: Path) -> None:
    """Figs. 2-4 of seed 000: CoM phase plane, deflection phase plane, u(t) and the switching function."""
    plt = _pyplot()
    samples = reference["optimum"]["samples"]
    t = np.asarray(samples["t"])
    x = np.asarray(samples["state"])
    u = np.asarray(samples["u"])
    sigma = np.asarray(samples["switching_function"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    axes[0].plot(x[:, 0], x[:, 2], color="C0", label="optimum")
    axes[1].plot(x[:, 1], x[:, 3], color="C0", label="optimum")
    axes[2].step(t, u, where="post", color="C0", label="optimal u*(t)")
    axes[2].plot(t, sigma / max(np.max(np.abs(sigma)), 1e-12), color="C3", label="switching function (scaled)")
    if best is not None:
        episode = best["best_episode"]
        states = np.asarray(episode["states"])
        dt = reference["dt"] * action_repeat(best["best"])  # one recorded action and state per decision
        replayed = replay_at_env_steps(best["best"], episode)
        if replayed is not None:
            states = replayed[0]  # the same trajectory at every env step, not only at the decisions
        label = f"{best['best']['algo'].upper()} (best seed, t = {episode['time']:.2f} s)"
        axes[0].plot(states[:, 0], states[:, 2], color="C1", ls="--", label=label)
        axes[1].plot(states[:, 1], states[:, 3], color="C1", ls="--", label=label)
        actions = np.asarray(episode["actions"])
        axes[2].step(np.arange(actions.size) * dt, actions, where="post", color="C1", alpha=0.8, label=f"{label}: u")
    axes[0].set(xlabel="r (m)", ylabel="r' (m/s)", title="centre of mass")
    axes[1].set(xlabel="phi (m)", ylabel="phi' (m/s)", title="deflection")
    axes[2].set(xlabel="t (s)", ylabel="u", title="control and switching function")
    for axis in axes:
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    fig.suptitle(f"Rest-to-rest, {TASK_TITLES.get(env_id, env_id)}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig6_figure(
    fig6: dict[str, Any], results: dict[str, Any], rows: dict[tuple[str, str], dict[str, Any]], path: Path
) -> None:
    """Fig. 6 of seed 001 with the agents' results as points."""
    plt = _pyplot()
    fig, axis = plt.subplots(figsize=(7, 4.5))
    times = np.asarray(fig6["final_times"])
    for spring, color in (("linear", "C0"), ("cubic", "C2")):
        if spring in fig6:
            axis.plot(times, fig6[spring]["max_deflection"], color=color, label=f"optimum, {spring} springs")
    markers = {"ppo": "o", "sac": "s"}
    for (env_id, algo), row in rows.items():
        reference = results["references"].get(env_id)
        if reference is None or reference["kind"] != "vsa":
            continue
        color = "C0" if "Linear" in env_id else "C2"
        final_time = reference["optimum"]["final_time"]
        axis.scatter(
            [final_time] * len(row["achieved"]),
            row["achieved"],
            marker=markers[algo],
            color=color,
            edgecolor="k",
            zorder=3,
            label=f"{algo.upper()}, {'linear' if 'Linear' in env_id else 'cubic'}",
        )
    handles, labels = axis.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    axis.legend(unique.values(), unique.keys(), fontsize=8)
    axis.set(xlabel="final time T (s)", ylabel="max |phi(T)| (rad)", title="Maximum deflection at T (seed 001, Fig. 6)")
    axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def vsa_control_figure(env_id: str, reference: dict[str, Any], best: dict[str, Any] | None, path: Path) -> None:
    """Optimal and learned u(t) and deflection for one preset."""
    plt = _pyplot()
    samples = reference["optimum"]["samples"]
    t = np.asarray(samples["t"])
    x = np.asarray(samples["state"])
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    axes[0].step(t, samples["u"], where="post", color="C0", label="optimal u*(t)")
    axes[1].plot(t, x[:, 0], color="C0", label="optimal phi(t)")
    if best is not None:
        episode = best["best_episode"]
        dt = reference["dt"] * action_repeat(best["best"])  # one recorded action and state per decision
        actions = np.asarray(episode["actions"])
        states = np.asarray(episode["states"])
        state_dt = dt
        replayed = replay_at_env_steps(best["best"], episode)
        if replayed is not None:
            states, state_dt = replayed  # the same trajectory at every env step, not only at the decisions
        label = f"{best['best']['algo'].upper()} (best seed)"
        axes[0].step(np.arange(actions.size) * dt, actions, where="post", color="C1", alpha=0.8, label=label)
        axes[1].plot(np.arange(states.shape[0]) * state_dt, states[:, 0], color="C1", ls="--", label=label)
    axes[0].set(ylabel="u (-1 soft, +1 stiff)")
    axes[1].set(xlabel="t (s)", ylabel="phi (rad)")
    for axis in axes:
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    fig.suptitle(f"VSA, {TASK_TITLES.get(env_id, env_id)}: optimal and learned control")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def learning_curve_figure(results: dict[str, Any], env_id: str, path: Path) -> bool:
    """Score against the optimum vs training steps: median over seeds and its 95 % bootstrap band."""
    from agents.metrics import bootstrap_interval

    plt = _pyplot()
    fig, axis = plt.subplots(figsize=(7, 4))
    drawn = False
    for algo, color in (("ppo", "C0"), ("sac", "C3")):
        runs = _runs(results, env_id, algo)
        curves = [[(e["timesteps"], e["score"]) for e in run["learning_curve"] if "score" in e] for run in runs]
        curves = [c for c in curves if c]
        if not curves:
            continue
        grid = sorted({step for curve in curves for step, _ in curve})
        values = np.array([np.interp(grid, [s for s, _ in c], [v for _, v in c]) for c in curves])
        median = np.median(values, axis=0)
        axis.plot(grid, median, color=color, label=f"{algo.upper()}: median of {_seeds(len(curves))}")
        if len(curves) > 1:
            band = np.array([bootstrap_interval(column, statistic="median") for column in values.T])
            axis.fill_between(grid, band[:, 0], band[:, 1], color=color, alpha=0.2, label=f"{algo.upper()}: 95 % bootstrap CI")
        drawn = True
    if not drawn:
        plt.close(fig)
        return False
    axis.axhline(1.0, color="k", lw=0.8, ls=":", label="optimum")
    axis.set(
        xlabel="agent decisions (env steps / action repeat)",
        ylabel="score (1.0 = optimal)",
        title=TASK_TITLES.get(env_id, env_id),
        ylim=(0, 1.05),
    )
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


# ---------------------------------------------------------------------- text
def _switches(actions: list[float]) -> int:
    signs = np.sign([a for a in actions if abs(a) > 1e-9])
    return int(np.count_nonzero(np.diff(signs))) if signs.size else 0


def summary_text(results: dict[str, Any], rows: dict[tuple[str, str], dict[str, Any]]) -> list[str]:
    """A few sentences generated from the numbers, per task."""
    lines = []
    for kind, title in (("rest-to-rest", "Rest-to-rest"), ("vsa", "VSA energy pumping")):
        presets = [env_id for env_id, reference in sorted(results["references"].items()) if reference["kind"] == kind]
        trained = [(env_id, algo) for (env_id, algo) in rows if env_id in presets]
        if not trained:
            lines.append(f"- {title}: no agent was trained in this protocol.")
            continue
        for env_id in presets:
            candidates = {algo: rows[(env_id, algo)] for algo in ("ppo", "sac") if (env_id, algo) in rows}
            if not candidates:
                continue
            best_algo = max(candidates, key=lambda algo: candidates[algo]["summary"].median)
            best = candidates[best_algo]
            gap = 1.0 - best["summary"].median
            others = ", ".join(
                f"{algo.upper()} {row['summary'].median:.3f}" for algo, row in candidates.items() if algo != best_algo
            )
            reference = results["references"][env_id]
            optimal_actions = reference["policies"]["lp" if kind == "rest-to-rest" else "vsa-optimal"]["episodes"][0][
                "actions"
            ]
            episode = best["best_episode"]
            saturated = float(np.mean(np.abs(episode["actions"]) > 0.95)) if episode["actions"] else float("nan")
            repeat = action_repeat(best["best"])
            sentence = (
                f"- {title}, {TASK_TITLES.get(env_id, env_id)}: {best_algo.upper()} is closest, median score "
                f"{best['summary'].median:.3f} over {_seeds(len(best['seeds']))} ({gap:.1%} from the optimum"
                f"{'; ' + others if others else ''}), success {best['success_rate']:.0%}. Its best run saturates "
                f"the control (|u| > 0.95) on {saturated:.0%} of its decisions (one per {repeat} env steps) and changes "
                f"sign {_switches(episode['actions'])} times, against {_switches(optimal_actions)} for the optimum"
                + (" executed in the env (LP)." if kind == "rest-to-rest" else ".")
            )
            lines.append(sentence)
    return lines


# ---------------------------------------------------------------------- the report
def build_report(results_folder: str | Path, out: str | Path) -> Path:
    """Write ``report.md`` and ``figures/*.png`` under ``out`` from the result files; returns the report path."""
    results = load_results(results_folder)
    out = Path(out)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    rows = agent_rows(results)
    meta = results["meta"]
    lines = [f"# elastic-joint-gym benchmark: `{meta.get('protocol', Path(results_folder).name)}` protocol", ""]
    invocations = meta.get("invocations", [meta] if "command" in meta else [])
    for invocation in invocations:
        lines += [
            f"- command: `{invocation.get('command', 'n/a')}`",
            f"  - machine: {invocation.get('machine', 'n/a')}",
            f"  - date: {invocation.get('date', 'n/a')}; package version {invocation.get('package_version', 'n/a')}, "
            f"git commit `{invocation.get('git_commit', 'n/a')}`",
        ]
    if invocations:
        lines += [f"- rebuild this report from the result files: `ejgym report {results['folder']} --out {out}`", ""]
    lines += [
        "Scores: rest-to-rest `t_lp / t`, the discrete-time optimum of the very environment (LP) over the policy's",
        "arrival time (1.0 is the best any policy can do in the env, 0 for an episode that never arrives);",
        "`t_f* / t` against the certified continuous optimum of seed 000, which a goal box lets a policy beat.",
        "VSA: `|phi(T)| / max |phi(T)|` against the optimum of seed 001's indirect method. Agents are scored by",
        "their best model on one deterministic episode per seed; median, IQM and a bootstrap 95 % interval over seeds.",
        "",
        "## Summary",
        "",
        *summary_text(results, rows),
        "",
        "## Rest-to-rest (seed 000)",
        "",
        *rest_to_rest_table(results, rows),
        "",
    ]
    for env_id, reference in sorted(results["references"].items()):
        if reference["kind"] != "rest-to-rest":
            continue
        name = f"rest_to_rest_{env_id}.png"
        rest_to_rest_figure(env_id, reference, _best_agent(rows, env_id), figures / name)
        lines += [f"![{env_id}](figures/{name})", ""]
    lines += ["## VSA energy pumping (seed 001)", "", *vsa_table(results, rows), ""]
    if results["fig6"] is not None:
        fig6_figure(results["fig6"], results, rows, figures / "fig6.png")
        lines += ["![Fig. 6](figures/fig6.png)", ""]
    for env_id, reference in sorted(results["references"].items()):
        if reference["kind"] != "vsa":
            continue
        if _best_agent(rows, env_id) is None and "T2" not in env_id:
            continue
        name = f"vsa_{env_id}.png"
        vsa_control_figure(env_id, reference, _best_agent(rows, env_id), figures / name)
        lines += [f"![{env_id}](figures/{name})", ""]
    curve_lines = []
    for env_id in sorted({env_id for env_id, _ in rows}):
        name = f"learning_{env_id}.png"
        if learning_curve_figure(results, env_id, figures / name):
            curve_lines += [f"![learning curve {env_id}](figures/{name})", ""]
    if curve_lines:
        lines += [
            "## Learning curves",
            "",
            "Score of the deterministic policy against the optimum during training.",
            "",
            *curve_lines,
        ]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return report
