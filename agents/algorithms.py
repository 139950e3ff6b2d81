"""The algorithms, in one table: name -> class, on- or off-policy, quick budgets, evaluation intervals, tuning.

Everything else (``ejgym train --algo``, the hyperparameter files, the benchmark protocols, the
report) looks algorithms up here, as rl-baselines3-zoo keeps its ``ALGOS`` dict. A new algorithm is
one entry below plus its zoo-format file ``agents/hyperparams/<name>.yml``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class AlgorithmSpec:
    """One algorithm of stable-baselines3 or sb3-contrib and how the project runs it."""

    name: str
    """The name used on the command line and in file names (``'ppo'``)."""
    module: str
    """The package that holds its class (``'stable_baselines3'`` or ``'sb3_contrib'``)."""
    class_name: str
    """The class in that package (``'PPO'``)."""
    off_policy: bool
    """Whether it learns from a replay buffer (then its checkpoints include the buffer)."""
    eval_freq: int
    """Default interval between evaluations during training, in agent decisions (an env outside the problems);
    a problem's own: :func:`eval_freq`."""
    title: str
    """How the report names it."""
    tuning: str = ""
    """What tuning procedure its YAML blocks got, in one line (docs/tuning.md has the record)."""
    quick_budgets: dict[str, int] = field(default_factory=dict)
    """Budget of one agent of the quick job, in agent decisions, by problem name (:data:`agents.problems.PROBLEMS`):
    about ``QUICK_SECONDS`` of training on the reference run (``ejgym bench budgets``, :data:`CALIBRATION`)."""
    eval_freqs: dict[str, int] = field(default_factory=dict)
    """Agent decisions between two validation evaluations, by problem name: the problem's budget (the YAML block's
    ``n_timesteps``) / 11, for 10-12 evaluations per unit."""
    benchmarked: bool = True
    """Whether the benchmark protocols train it on the fixed presets (CrossQ is not: TQC won the tuning, docs/tuning.md)."""
    search_space: str | None = None
    """``"module:function"`` sampling its hyperparameters from an Optuna trial (``ejgym tune``); ``None``: not tuned."""
    on_tracks: bool = True
    """Whether the full protocol's hidden-parameter and disturbance tracks also train it.

    Every benchmarked algorithm trains on the families, whatever this flag says."""
    in_quick: bool = True
    """Whether the quick benchmark trains it too (its 10 minutes hold two algorithms on the quick presets)."""
    output_layer_search: bool = False
    """Whether :mod:`agents.search` knows its policy (an actor-critic policy with a linear output layer)."""

    def load_class(self) -> Any:
        """The algorithm's class, imported on first use (sb3-contrib only when asked for)."""
        try:
            module = importlib.import_module(self.module)
        except ImportError as error:
            package = self.module.replace("_", "-")
            raise ImportError(f"algorithm {self.name!r} needs {package}: pip install {package}") from error
        return getattr(module, self.class_name)


CALIBRATION = (
    "ejgym bench budgets, 40 s per algorithm and problem on its last preset, one torch thread, 2026-12-23 17:06-17:12 UTC, "
    "this project's machine (2 shared cores, load average 0.43 before, 2.76 after): budget = decisions of 150 s, "
    "quick = of 60 s, 2 significant figures"
)
"""The reference run the budgets were calibrated on (``ejgym bench budgets``; docs/tuning.md, "Budgets in decisions")."""

QUICK_CALIBRATION = (
    "ejgym benchmark --quick at d067b98 (the tuned blocks), 2026-12-23, this project's machine with nothing else "
    "running, two units at a time: quick budget = the budget then x 60 s / the unit's measured train_seconds, "
    "2 significant figures"
)
"""The reference run the quick budgets were calibrated on (again) after the equal tuning made the blocks slower per
decision: the main job's own quiet run, two units at a time as it trains them, not ``ejgym bench budgets``' one
40-second unit at a time, so each quick unit trains for about 60 s as the main job runs it (docs/tuning.md,
"Quick budgets after the equal tuning")."""

ALGORITHMS: dict[str, AlgorithmSpec] = {
    spec.name: spec
    for spec in (
        AlgorithmSpec(
            "ppo",
            "stable_baselines3",
            "PPO",
            False,
            eval_freq=43_000,
            title="PPO",
            tuning=(
                "equal tuning (issue 26): 4 Optuna trials (sample_ppo) + the hand-tuned block, at the budget in decisions, "
                "on the validation episodes of rest-to-rest C and energy pumping cubic T4; the VSA block is trial 1, "
                "rest-to-rest kept its block (docs/tuning.md)"
            ),
            quick_budgets={"rest-to-rest": 110_000, "energy-pumping": 70_000, "throwing": 69_000},  # QUICK_CALIBRATION
            eval_freqs={"rest-to-rest": 44_000, "energy-pumping": 45_000, "throwing": 43_000},
            search_space="agents.search_spaces:sample_ppo",
            output_layer_search=True,
        ),
        AlgorithmSpec(
            "sac",
            "stable_baselines3",
            "SAC",
            True,
            eval_freq=1_300,
            title="SAC",
            tuning=(
                "equal tuning (issue 26): 4 Optuna trials (sample_sac) + the hand-tuned block, at the budget in decisions, "
                "on the validation episodes of rest-to-rest C and energy pumping cubic T4; rest-to-rest is trial 0, "
                "the VSA trial 4 (docs/tuning.md)"
            ),
            quick_budgets={"rest-to-rest": 5_600, "energy-pumping": 1_800, "throwing": 1_900},  # QUICK_CALIBRATION
            eval_freqs={"rest-to-rest": 1_600, "energy-pumping": 1_300, "throwing": 1_500},
            search_space="agents.search_spaces:sample_sac",
        ),
        AlgorithmSpec(
            "tqc",
            "sb3_contrib",
            "TQC",
            off_policy=True,
            eval_freq=1_300,
            title="TQC",
            tuning=(
                "equal tuning (issue 26): 4 Optuna trials (sample_tqc) + its block (issue 13's Optuna winner), at the budget "
                "in decisions, on the validation episodes of rest-to-rest C and energy pumping cubic T4; both blocks kept "
                "(docs/tuning.md)"
            ),
            quick_budgets={"rest-to-rest": 8_000, "energy-pumping": 6_800, "throwing": 5_500},
            eval_freqs={"rest-to-rest": 1_800, "energy-pumping": 1_500, "throwing": 1_300},
            search_space="agents.search_spaces:sample_tqc",
            on_tracks=False,
            in_quick=False,
        ),
        AlgorithmSpec(
            "crossq",
            "sb3_contrib",
            "CrossQ",
            off_policy=True,
            eval_freq=2_000,
            title="CrossQ",
            tuning=(
                "Optuna, 12 trials x 3 min of wall-clock each on rest-to-rest C and energy pumping cubic T4 (issue 13), "
                "scored on the preset's then fixed episode; not benchmarked, budgets not calibrated"
            ),
            search_space="agents.search_spaces:sample_crossq",
            benchmarked=False,
            on_tracks=False,
            in_quick=False,
        ),
    )
}
"""Every algorithm the project trains, by name, in the order the report lists them."""


def benchmarked() -> tuple[AlgorithmSpec, ...]:
    """The algorithms the benchmark protocols train, in table order."""
    return tuple(spec for spec in ALGORITHMS.values() if spec.benchmarked)


def algorithm(name: str) -> AlgorithmSpec:
    """The spec of algorithm ``name``; a ``ValueError`` listing the known names otherwise."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo must be one of {', '.join(ALGORITHMS)}, got {name!r}")
    return ALGORITHMS[name]


def _by_problem(spec: AlgorithmSpec, table: dict[str, int], what: str, problem_name: str) -> int:
    if not table:
        raise ValueError(f"algo {spec.name!r} has no calibrated {what} (it is not benchmarked)")
    if problem_name not in table:
        raise ValueError(f"problem_name must be one of {', '.join(table)}, got {problem_name!r}")
    return table[problem_name]


def quick_budget(algo: str, problem_name: str) -> int:
    """Decisions of one quick-job agent of ``algo`` on the presets of ``problem_name`` (a key of ``PROBLEMS``)."""
    spec = algorithm(algo)
    return _by_problem(spec, spec.quick_budgets, "quick budget", problem_name)


def eval_freq(algo: str, problem_name: str) -> int:
    """Decisions between two validation evaluations of ``algo`` on ``problem_name``: 10-12 per unit's budget."""
    spec = algorithm(algo)
    return _by_problem(spec, spec.eval_freqs, "evaluation interval", problem_name)
