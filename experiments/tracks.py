"""The report's part of the benchmark's two tracks: held-out randomised families and disturbed presets (issue 11).

Every policy of a track is scored episode by episode against the optimum of that episode's own
parameters (with a disturbance: against the nominal optimum, which is what a controller that knows
the nominal model can aim for). The tables give the distribution over episodes (pooled over seeds
for agents), the figures the per-episode scores as box plots and against the family's parameter
that the problem's section names.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.algorithms import ALGORITHMS
from agents.metrics import summarize
from experiments.measured import is_measured, measured_row, policy_statistics, unit_name
from experiments.report_tools import agent_label, algorithm_title, is_guided, pyplot, row_name, save_figure, seeds_text
from experiments.sections import SECTIONS, ReportSection

TRACKS = {
    "generalisation": "Generalisation: randomised families, held-out episodes",
    "robustness": "Robustness: the presets and the families under their default disturbance",
}


TAG_LABELS = {"disturbed": ", trained disturbed", "hidden": ", parameters hidden (a history of its observations)"}
"""How a track row names the units of a tag (:data:`experiments.benchmark.HIDDEN_TAG`, the disturbed ones)."""


def track_entries(results: dict[str, Any], track: str) -> dict[str, list[dict[str, Any]]]:
    """Per env id, the policies of a track: label, kind, and every scored episode (pooled over an agent's seeds).

    ``kind`` is ``"reference"`` (a policy of the problem), ``"agent"`` (pure RL) or ``"guided"`` (trained with the
    optimum); a guided agent is never pooled with the pure-RL agents of its algorithm.
    """
    entries: dict[str, list[dict[str, Any]]] = {}
    trained = {unit_name(run): run for run in results["agents"]}
    for item in results["evaluations"]:
        if item["track"] != track or item["kind"] == "worst":
            continue
        agent = None
        if item["kind"] == "policy":
            label, kind = item["policy"], "reference"
        else:  # an agent of the fixed presets, scored under the disturbance
            agent = trained.get(str(item["job"].get("agent")))
            row = agent_label(agent) if agent is not None else str(item["evaluation"]["algo"])
            label, kind = f"{algorithm_title(row)}, trained undisturbed", "guided" if is_guided(row) else "agent"
        _add(entries, item["env_id"], label, kind, item["evaluation"]["episodes"], item["job"].get("agent"), named_by=agent)
    for run in results["track_agents"]:
        tag = run["job"].get("tag", "")
        if (track == "robustness") != (tag == "disturbed"):
            continue
        kind = "guided" if is_guided(agent_label(run)) else "agent"
        _add(entries, run["env_id"], _track_label(run), kind, run["evaluation"]["episodes"], run["seed"], run)
    return entries


def _track_label(run: dict[str, Any]) -> str:
    """The track row of an agent trained for a track: its algorithm (and guided method), and its tag."""
    tag = run["job"].get("tag", "")
    return f"{algorithm_title(agent_label(run))}" + TAG_LABELS.get(tag, f", {tag}" if tag else "")


UNIT_FIELDS = (
    "test_episodes",
    "test_first_seed",
    "selected",
    "final",
    "budget_decisions",
    "update_ratio",
    "budget_source",
    "decisions",
    "checkpoints_compared",
    "train_seconds",
    "cpu_seconds",
    "shipped",
    "shipped_missing",
    "pure_rl",
    "clone",
    "selected_is_clone",
)
"""What a row of agents trained for the track adds from its units' records, as a preset's agent row has them
(:func:`experiments.measured.measured_row`); its ``per_seed`` stays the per-seed medians, the units' own entries are
under ``units``."""


def track_summary(results: dict[str, Any]) -> dict[str, dict[str, dict[str, dict[str, Any]]]]:
    """The tracks for the JSON summary: per track, env id and row, its statistics over seeds and episodes.

    Each row: ``kind``, ``seeds`` (runs; 1 for a reference policy), ``episodes`` per run, ``median`` (of the
    per-seed medians, with ``ci95`` over seeds, labelled with its n), ``iqm`` (pooled), ``p05`` (5th percentile
    of the pooled episodes), ``success_rate``, ``per_seed`` medians, and where every episode has one (a
    disturbed episode of a problem with a bound) ``clairvoyant``: the same statistics of ``score_clairvoyant``,
    the score against the best any policy could have done knowing the episode's disturbance. A row of agents trained
    for the track (a family's, or trained disturbed) also has the :data:`UNIT_FIELDS` of its units (the selected and
    the final model on the test episodes, the budget, the shipped models) and their per-seed entries as ``units``.
    """
    folder = Path(results.get("folder", "."))
    summary: dict[str, dict[str, dict[str, dict[str, Any]]]] = {}
    for track in TRACKS:
        entries = track_entries(results, track)
        if entries:
            summary[track] = {
                env_id: {row["label"]: _track_row(row, folder) for row in _order(rows)}
                for env_id, rows in sorted(entries.items())
            }
    return summary


def _track_row(row: dict[str, Any], folder: Path) -> dict[str, Any]:
    by_run: dict[Any, list[dict[str, Any]]] = {}
    for episode in row["episodes"]:
        by_run.setdefault(episode["run"], []).append(episode)
    runs = list(by_run.values())
    count = min(len(episodes) for episodes in runs)

    def statistics(key: str) -> dict[str, Any]:
        matrix = np.array([[float(e[key]) for e in episodes[:count]] for episodes in runs])
        stats = policy_statistics(matrix)
        return {
            "median": stats["median"],
            "iqm": stats["iqm"],
            "p05": float(np.percentile(matrix, 5)),
            "ci95": stats["ci95"],
            "per_seed": [float(np.median(values)) for values in matrix],
        }

    entry: dict[str, Any] = {
        "kind": row["kind"],
        "row": display_name(row),
        "seeds": len(runs),
        "episodes": count,
        **statistics("score"),
        "success_rate": float(np.mean([bool(e["success"]) for episodes in runs for e in episodes[:count]])),
    }
    if all("score_clairvoyant" in e for e in row["episodes"]):
        entry["clairvoyant"] = statistics("score_clairvoyant")
    records = sorted(row["records"], key=lambda run: run["seed"])
    if records and all(is_measured(run) for run in records):
        measured = measured_row(agent_label(records[0]), records, folder)
        entry.update({key: measured[key] for key in UNIT_FIELDS if key in measured})
        entry["units"] = measured["per_seed"]
    return entry


def _add(
    entries: dict[str, list[dict[str, Any]]],
    env_id: str,
    label: str,
    kind: str,
    episodes: list[Any],
    run: Any,
    record: dict[str, Any] | None = None,
    named_by: dict[str, Any] | None = None,
) -> None:
    """Pool ``episodes`` (played by ``run``) into the row ``label``; ``record``: the unit's result, for a track's own agent.

    ``named_by``: the result of the unit that played them (``record`` if given), from which :func:`display_name`
    names the row by what happened.
    """
    rows = entries.setdefault(env_id, [])
    named = [unit] if (unit := record if record is not None else named_by) is not None else []
    seed = unit.get("seed") if unit is not None else None  # the training seed of the agent that played them
    episodes = [{**episode, "run": run, "agent_seed": seed} for episode in episodes]  # which agent played it, once pooled
    records = [record] if record is not None else []
    for row in rows:
        if row["label"] == label:
            row["episodes"] += episodes
            row["runs"].add(run)
            row["records"] += records
            row["named_by"] += named
            return
    rows.append(
        {"label": label, "kind": kind, "episodes": list(episodes), "runs": {run}, "records": records, "named_by": named}
    )


def display_name(row: dict[str, Any]) -> str:
    """How the report names a track row: a guided one by what happened over its units, with its tag's words.

    As every other table does (:func:`experiments.report_tools.row_name`: "DAgger clone; RL did not improve it"),
    where each unit records its clone; otherwise, and for the other rows, the row's label.
    """
    units = row.get("named_by") or []
    if row["kind"] != "guided" or not units:
        return str(row["label"])
    label = agent_label(units[0])
    title = algorithm_title(label)
    if not row["label"].startswith(title) or any(agent_label(unit) != label for unit in units):
        return str(row["label"])
    return row_name(label, units) + row["label"][len(title) :]


def _order(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """References first, then the pure-RL agents in the algorithm table's order, then the guided agents."""
    references = [row for row in rows if row["kind"] == "reference"]
    titles = {spec.title: index for index, spec in enumerate(ALGORITHMS.values())}
    order = {"agent": 0, "guided": 1}
    agents = sorted(
        (row for row in rows if row["kind"] in order),
        key=lambda row: (order[row["kind"]], titles.get(row["label"].split(",")[0].split(" + ")[0], 99), row["label"]),
    )
    return references + agents


def _table_line(env_id: str, row: dict[str, Any], bounded: bool) -> str:
    """One row of a track's table: its statistics over seeds when it has several, over its episodes otherwise."""
    scores = [episode["score"] for episode in row["episodes"]]
    # the column is the interval of the median: a policy's over its episodes (summarize's default is the IQM's)
    s = summarize(scores, [episode["success"] for episode in row["episodes"]], statistic="median")
    runs = f" ({seeds_text(len(row['runs']))})" if row["kind"] != "reference" else ""
    clairvoyant = [e["score_clairvoyant"] for e in row["episodes"] if "score_clairvoyant" in e]
    bound = len(clairvoyant) == len(scores)
    if len(row["runs"]) > 1:
        entry = _track_row({**row, "records": []}, Path("."))
        c = entry["ci95"]
        median, interval, iqm = entry["median"], f"[{c['low']:.4f}, {c['high']:.4f}] ({c['label']})", entry["iqm"]
        clairvoyant_median = entry["clairvoyant"]["median"] if bound else None
    else:
        median, interval, iqm = s.median, f"[{s.ci95_low:.4f}, {s.ci95_high:.4f}] (95 % CI, n = {len(scores)} episodes)", s.iqm
        clairvoyant_median = float(np.median(clairvoyant)) if bound else None
    line = (
        f"| `{env_id}` | {display_name(row)} | {len(scores)}{runs} | {median:.4f} | {interval} | {iqm:.4f} | "
        f"{s.minimum:.4f} | {s.success_rate:.0%} |"
    )
    if bounded:
        line += f" {clairvoyant_median:.4f} | {min(clairvoyant):.4f} |" if clairvoyant_median is not None else " - | - |"
    return line


def track_lines(results: dict[str, Any], folder: Path) -> list[str]:
    """The tracks' tables, box plots and parameter scatter plots (nothing when the protocol has no track)."""
    lines: list[str] = []
    for track, title in TRACKS.items():
        entries = track_entries(results, track)
        if not entries:
            continue
        lines += [f"## {title}", ""]
        bounded = any("score_clairvoyant" in e for rows in entries.values() for row in rows for e in row["episodes"])
        lines += [
            "| env | policy | episodes (seeds) | score: median | interval of the median | IQM | min | success |"
            + (" clairvoyant: median | min |" if bounded else ""),
            "|---|---|---|---|---|---|---|---|" + ("---|---|" if bounded else ""),
        ]
        for env_id, rows in sorted(entries.items()):
            for row in _order(rows):
                lines.append(_table_line(env_id, row, bounded))
        lines += [
            "",
            "A row of several seeds gives the median of its seeds' medians, with a percentile bootstrap over the seeds "
            "(a 95 % CI from 5 runs on, a range of resamples below), and the IQM of its pooled episodes, as `ejgym "
            "report --json` does; a policy or a single run, the median of its episodes with a bootstrap over them.",
            "",
        ]
        for env_id, rows in sorted(entries.items()):
            name = f"{track}_{env_id}.png"
            kind = _kind_of(results, env_id)
            _figure(env_id, _order(rows), SECTIONS.get(kind) if kind else None, folder / name, title)
            lines += [f"![{track} {env_id}](figures/{name})", ""]
            section = SECTIONS.get(kind) if kind else None
            lines += _regimes(rows, section)
            for row_kind in ("agent", "guided"):  # the best pure-RL row, then the best row trained with the optimum
                lines += _worst(rows, section, row_kind)
                if track == "generalisation":
                    lines += _worst_figure(results, env_id, rows, section, folder, row_kind)
    return lines


def _regimes(rows: list[dict[str, Any]], section: Any) -> list[str]:
    """Each row's median score and arrivals per group of the family's parameter (the section's regimes)."""
    axis_of = getattr(section, "family_axis", None)
    if not axis_of or len(axis_of[1]) < 2:  # a single group: nothing to split
        return []
    if not all(section.family_value(e) is not None for row in rows for e in row["episodes"]):
        return []
    groups = list(axis_of[1])
    lines = [
        "Per regime (median score, the share of episodes that arrive, and how many episodes of the pooled runs):",
        "",
        "| policy | " + " | ".join(groups) + " |",
        "|---|" + "---|" * len(groups),
    ]
    for row in rows:
        cells = []
        for group in groups:
            chosen = [e for e in row["episodes"] if section.family_group(e) == group]
            if not chosen:
                cells.append("-")
                continue
            median = float(np.median([e["score"] for e in chosen]))
            arrived = float(np.mean([bool(e["success"]) for e in chosen]))
            cells.append(f"{median:.3f}, {arrived:.0%} arrive ({len(chosen)})")
        lines.append(f"| {display_name(row)} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _best(rows: list[dict[str, Any]], kind: str) -> dict[str, Any] | None:
    """The row of ``kind`` (``"agent"``: pure RL; ``"guided"``) with the highest median score, if any."""
    chosen = [row for row in rows if row["kind"] == kind]
    return max(chosen, key=lambda row: float(np.median([e["score"] for e in row["episodes"]]))) if chosen else None


def _worst_figure(
    results: dict[str, Any], env_id: str, rows: list[dict[str, Any]], section: Any, folder: Path, kind: str = "agent"
) -> list[str]:
    """The best ``kind`` row's three worst held-out episodes, each beside the optimum of the same episode (state and u)."""
    best = _best(rows, kind)
    replays = [item for item in results["evaluations"] if item["kind"] == "worst" and item["env_id"] == env_id]
    if best is None or not replays or section is None:
        return []
    labels = {unit_name(run): _track_label(run) for run in results["track_agents"]}
    pairs = [
        (episode, optimum)
        for item in replays
        if labels.get(str(item["job"].get("agent")), algorithm_title(item["algo"])) == best["label"]
        for episode, optimum in zip(item["evaluation"]["episodes"], item["optimum"], strict=True)
    ]
    if not pairs:
        return []
    pairs = sorted(pairs, key=lambda pair: pair[0]["score"])[:3]
    panels = section.trajectory_panels
    plt = pyplot()
    fig, axes = plt.subplots(len(pairs), len(panels) + 1, figsize=(5 * (len(panels) + 1), 3.2 * len(pairs)), squeeze=False)
    for row_axes, (episode, optimum) in zip(axes, pairs, strict=True):
        for source, style, name in ((optimum, "-", "optimum"), (episode, "--", display_name(best))):
            states = np.asarray(source["states"])
            step = source["time"] / max(source["steps"], 1)  # a decision of this policy, in s
            times = np.arange(states.shape[0]) * step
            text = f"{name} (score {source['score']:.3f})"
            for axis, (label, index) in zip(row_axes, panels, strict=False):
                axis.plot(times, states[:, index], ls=style, label=text)
                axis.set(xlabel="t (s)", ylabel=label)
            actions = np.asarray(source["actions"])
            row_axes[-1].step(np.arange(actions.size) * step, actions, where="post", ls=style, label=text)
            row_axes[-1].set(xlabel="t (s)", ylabel="u")
        row_axes[0].set_title(f"seed {episode['seed']}")
    name = f"worst_{env_id}.png" if kind == "agent" else f"worst_{kind}_{env_id}.png"
    title = f"{display_name(best)}: the worst held-out episodes of {env_id}, beside their optimum"
    save_figure(fig, axes.ravel(), title, folder / name)
    return [
        f"The three worst of them, beside the optimum ({replays[0]['reference_policy']}) of the same episode:",
        "",
        f"![worst episodes of {display_name(best)} on {env_id}](figures/{name})",
        "",
    ]


def _kind_of(results: dict[str, Any], env_id: str) -> str | None:
    for episode_source in (*results["evaluations"], *results["track_agents"]):
        if episode_source["env_id"] == env_id and episode_source["evaluation"]["episodes"]:
            return str(episode_source["evaluation"]["episodes"][0]["task"])
    return None


def _worst(rows: list[dict[str, Any]], section: ReportSection | None, kind: str = "agent") -> list[str]:
    """The three worst episodes of the best ``kind`` row, with what made them hard (as the problem's section states it)."""
    best = _best(rows, kind)
    if best is None:
        return []
    worst = sorted(best["episodes"], key=lambda e: e["score"])[:3]
    lines = [f"Worst episodes of {display_name(best)}:", ""]
    for episode in worst:
        described = section.episode_text(episode) if section is not None else ""
        seed, run = episode.get("agent_seed"), episode.get("run")
        agent = f" (agent seed {seed})" if seed is not None else f" (agent {run})" if run is not None else ""
        lines.append(f"- episode seed {episode['seed']}{agent}: score {episode['score']:.3f}{described}")
    return [*lines, ""]


def _figure(env_id: str, rows: list[dict[str, Any]], section: Any, path: Path, title: str) -> None:
    """Per-episode scores as box plots per policy, and against the family's parameter where the section names one."""
    plt = pyplot()
    axis_of = getattr(section, "family_axis", None)
    fig, axes = plt.subplots(1, 2 if axis_of else 1, figsize=(13 if axis_of else 7, 4.5), squeeze=False)
    box = axes[0][0]
    box.boxplot([[e["score"] for e in row["episodes"]] for row in rows])
    box.set_xticks(range(1, len(rows) + 1), [row["label"] for row in rows])
    box.set(ylabel="score (1.0 = the episode's optimum)", title="per-episode scores")
    box.tick_params(axis="x", labelrotation=20, labelsize=7)
    box.plot([], [], " ", label=env_id)
    if axis_of:
        scatter = axes[0][1]
        label, groups = axis_of[0], axis_of[1]
        for index, row in enumerate(rows):
            values = [(section.family_value(e), section.family_group(e), e["score"]) for e in row["episodes"]]
            values = [v for v in values if v[0] is not None]
            for group in groups:
                chosen = [(x, y) for x, g, y in values if g == group]
                if chosen:
                    xs, ys = zip(*chosen, strict=True)
                    scatter.scatter(
                        xs, ys, s=12, color=f"C{index}", marker=groups[group], alpha=0.7, label=f"{row['label']}, {group}"
                    )
        scatter.set(xlabel=label, ylabel="score", title="score against the randomised parameter (marker: regime)")
    save_figure(fig, [a for a in axes[0]], f"{title}: {env_id}", path, legend_size=6)
