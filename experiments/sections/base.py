"""A problem's part of the report: its table, its figures and its sentences of the summary."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

from experiments.report_tools import (
    Rows,
    agent_row,
    algorithm_title,
    algorithms_on,
    decision_period,
    is_guided,
    reference_policy_row,
    seeds_text,
    sign_changes,
)


class ReportSection(ABC):
    """The report's part of one problem, built from the result files alone."""

    problem: ClassVar[str]
    """The name of the problem (:data:`agents.problems.PROBLEMS`) whose presets this section shows."""
    optimum_policy: ClassVar[str] = "optimal"
    """The reference policy whose control the summary compares the agents' with (the optimum executed in the env)."""

    policy_titles: ClassVar[dict[str, str]] = {}
    """How the table names the problem's reference and baseline policies."""
    trajectory_panels: ClassVar[tuple[tuple[str, int], ...]] = (("state[0]", 0),)
    """What the worst-episode figures plot against time: ``(axis label, index into info["state"])``."""

    @abstractmethod
    def optimum_text(self, reference: dict[str, Any]) -> str:
        """The optimum of a preset in a few words, for the README's table."""

    @abstractmethod
    def header(self) -> list[str]:
        """The table's header and rule lines."""

    @abstractmethod
    def optimum_row(self, title: str, reference: dict[str, Any]) -> str:
        """The table row of the optimum itself."""

    @abstractmethod
    def policy_cells(self, evaluation: dict[str, Any]) -> str:
        """The problem's own cells of a reference or baseline policy's row."""

    @abstractmethod
    def agent_cells(self, results: dict[str, Any], env_id: str, algo: str, row: dict[str, Any]) -> str:
        """The problem's own cells of an algorithm's row."""

    def table(self, results: dict[str, Any], rows: Rows, presets: list[str]) -> list[str]:
        """Markdown table of the presets: the optimum, the reference and baseline policies, the agents."""
        lines = self.header()
        for env_id in presets:
            reference = results["references"][env_id]
            title = reference["title"]
            lines.append(self.optimum_row(title, reference))
            tested = reference.get("test_policies") or {}
            for name, evaluation in reference["policies"].items():
                label = self.policy_titles.get(name, name)
                if name in tested:  # on the test episodes the agents are scored on, as the agents' rows are
                    evaluation, label = tested[name], f"{label} (test episodes)"
                lines.append(reference_policy_row(title, label, evaluation, self.policy_cells(evaluation)))
            for algo in algorithms_on(rows, env_id):
                row = rows[(env_id, algo)]
                lines.append(agent_row(title, algo, row, self.agent_cells(results, env_id, algo, row)))
        return lines

    def table_notes(self, results: dict[str, Any], presets: list[str]) -> list[str]:
        """Markdown lines under the table that say how to read its scores (none by default)."""
        return []

    @abstractmethod
    def figures(self, results: dict[str, Any], rows: Rows, presets: list[str], folder: Path) -> list[str]:
        """Draw the section's figures into ``folder``; the Markdown lines that show them."""

    def summary(self, results: dict[str, Any], rows: Rows, presets: list[str], title: str) -> list[str]:
        """A sentence per preset with agents: the closest algorithm, its gap to the optimum, its control."""
        lines = []
        trained = [env_id for env_id in presets if algorithms_on(rows, env_id)]
        if not trained:
            return [f"- {title}: no agent was trained in this protocol."]
        for env_id in trained:
            every = {algo: rows[(env_id, algo)] for algo in algorithms_on(rows, env_id)}
            # pure RL and the agents trained with the optimum are compared apart (issue 13)
            candidates = {algo: row for algo, row in every.items() if not is_guided(algo)} or every
            guided = {algo: row for algo, row in every.items() if algo not in candidates}
            best_algo = max(candidates, key=lambda algo: candidates[algo]["summary"].median)
            best = candidates[best_algo]
            gap = 1.0 - best["summary"].median
            others = ", ".join(
                f"{algorithm_title(algo)} {row['summary'].median:.3f}" for algo, row in candidates.items() if algo != best_algo
            )
            reference = results["references"][env_id]
            optimal_actions = reference["policies"][self.optimum_policy]["episodes"][0]["actions"]
            episode = best["best_episode"]
            actions = episode.get("actions") or []  # the measured protocol's test episodes may not record them
            saturated = float(sum(abs(a) > 0.95 for a in actions) / len(actions)) if actions else float("nan")

            lines.append(
                f"- {title}, {reference['title']}: {algorithm_title(best_algo)} is closest, median score "
                f"{best['summary'].median:.3f} over {seeds_text(len(best['seeds']))} ({gap:.1%} from the optimum"
                f"{'; ' + others if others else ''}), success {best['success_rate']:.0%}. Its best run saturates "
                f"the control (|u| > 0.95) on {saturated:.0%} of its decisions (one per {decision_period(best['best'])} "
                f"env steps) and changes sign {sign_changes(actions)} times, against "
                f"{sign_changes(optimal_actions)} for {self.optimum_label}."
                + (
                    " Trained with the optimum (not pure RL): "
                    + ", ".join(f"{row['name']} {row['summary'].median:.3f}" for row in guided.values())
                    + "."
                    if guided
                    else ""
                )
            )
        return lines

    def errata_text(self, errata: dict[str, Any]) -> list[str]:
        """The Markdown lines stating the errata of the problem's paper from its errata file (none: no lines)."""
        return []

    optimum_label: ClassVar[str] = "the optimum"
    """How the summary names the reference policy it compares with."""

    def episode_text(self, episode: dict[str, Any]) -> str:
        """What of one held-out episode (a result file's episode) the tracks' worst-episode lines state.

        Appended to the line after its score, starting with its own separator; by default the episode's
        ``parameters`` (``'; k = 0.5, d = 1'``), or nothing.
        """
        parameters = episode.get("parameters") or {}
        described = ", ".join(f"{k} = {v:.3g}" for k, v in parameters.items())
        return f"; {described}" if described else ""
