"""The algorithms, in one table: name -> class, on- or off-policy, default budgets.

Everything else (``ejgym train --algo``, the hyperparameter files, the benchmark protocols, the
report) looks algorithms up here, as rl-baselines3-zoo keeps its ``ALGOS`` dict. A new algorithm is
one entry below plus its zoo-format file ``agents/hyperparams/<name>.yml``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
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
    """Default interval between evaluations during training, in agent decisions."""
    quick_timesteps: int
    """Budget of one agent in the quick benchmark, in agent decisions (about 3 minutes here)."""
    title: str
    """How the report names it."""
    benchmarked: bool = True
    """Whether the benchmark protocols train it on the fixed presets (CrossQ is not: TQC won the tuning, docs/tuning.md)."""
    search_space: str | None = None
    """``"module:function"`` sampling its hyperparameters from an Optuna trial (``ejgym tune``); ``None``: not tuned."""
    on_tracks: bool = True
    """Whether the full protocol's tracks (families, disturbances) also train it (a third, tuned algorithm: presets only)."""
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


ALGORITHMS: dict[str, AlgorithmSpec] = {
    spec.name: spec
    for spec in (
        AlgorithmSpec(
            "ppo",
            "stable_baselines3",
            "PPO",
            False,
            eval_freq=50_000,
            quick_timesteps=400_000,
            title="PPO",
            output_layer_search=True,
        ),
        AlgorithmSpec(
            "sac",
            "stable_baselines3",
            "SAC",
            True,
            eval_freq=2_000,
            quick_timesteps=16_000,
            title="SAC",
            search_space="agents.search_spaces:sample_sac",
        ),
        AlgorithmSpec(
            "tqc",
            "sb3_contrib",
            "TQC",
            off_policy=True,
            eval_freq=2_000,
            quick_timesteps=16_000,
            title="TQC",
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
            quick_timesteps=16_000,
            title="CrossQ",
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
