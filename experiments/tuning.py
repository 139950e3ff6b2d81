"""Hyperparameter search with Optuna on the project's presets, at a wall-clock budget per trial (issue 13).

A study tunes one algorithm on one env id. Each trial trains one agent with sampled hyperparameters
(on top of the env's YAML block) for the same wall-clock budget, evaluates it during training on
the validation episodes, and returns the best validation score (what the benchmark's model
selection keeps). Trials are compared at equal wall-clock: the intermediate values that the median
pruner compares are indexed by the share of the budget spent, not by steps, so that a fast,
data-hungry setting and a slow, sample-efficient one are judged at the same cost.

The study is stored in an Optuna journal file (text, appended trial by trial): an interrupted study
resumes where it stopped (a trial cut off mid-run is marked failed and sampled again), and the
journal can be committed as it grows. ``ejgym tune --show`` prints its trials.

The search spaces are the algorithms' own (:mod:`agents.search_spaces`, named by each entry of
:data:`agents.algorithms.ALGORITHMS`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS
from agents.train import TrainConfig, Trainer
from experiments.benchmark import STEP_CAP  # the protocol's step cap: the wall-clock ends a trial

PRUNING_POINTS = 10
"""The budget is cut into this many equal shares; a trial reports its best score so far at each."""


def search_spaces() -> dict[str, Callable[[Any], dict[str, Any]]]:
    """The algorithms with a search space (their ``search_space`` in :mod:`agents.algorithms`), by name."""
    import importlib

    spaces = {}
    for name, spec in ALGORITHMS.items():
        if spec.search_space is not None:
            module, function = spec.search_space.split(":")
            spaces[name] = getattr(importlib.import_module(module), function)
    return spaces


SEARCH_SPACES = search_spaces()
"""The algorithms with a search space, by name."""


@dataclass(frozen=True)
class StudySpec:
    """One study: an algorithm on an env id, its number of trials and the budget of each."""

    algo: str
    env_id: str
    trials: int
    wall_clock: float
    """Seconds of wall-clock per trial (training and validation evaluations)."""
    eval_freq: int = 5_000
    """Env steps between two validation evaluations."""
    seed: int = 0
    """The seed of every trial's training (common random numbers across trials) and of the sampler."""

    def __post_init__(self) -> None:
        """Refuse what cannot be tuned."""
        if self.algo not in SEARCH_SPACES:
            raise ValueError(f"--algo must be one of {', '.join(SEARCH_SPACES)} (a search space exists), got {self.algo!r}")
        if self.trials < 1:
            raise ValueError(f"--trials must be >= 1, got {self.trials}")
        if not 0.0 < self.wall_clock < float("inf"):
            raise ValueError(f"--wall-clock must be a number of minutes > 0, got {self.wall_clock / 60}")
        if self.eval_freq < 1:
            raise ValueError(f"--eval-freq must be >= 1, got {self.eval_freq}")

    @property
    def name(self) -> str:
        """``algo__env id``: the study's name and its journal's."""
        return f"{self.algo}__{self.env_id}"


def journal_path(folder: str | Path, spec: StudySpec) -> Path:
    """Where the study's journal lives."""
    return Path(folder) / f"{spec.name}.log"


def open_study(path: Path, spec: StudySpec | None = None, name: str | None = None) -> Any:
    """The study in the journal at ``path`` (created for ``spec`` if new)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if spec is None:  # an existing journal, read: nothing is created
        return _existing_study(path, name)
    path.parent.mkdir(parents=True, exist_ok=True)
    storage = JournalStorage(JournalFileBackend(str(path)))
    return optuna.create_study(
        study_name=spec.name,
        storage=storage,
        load_if_exists=True,
        direction="maximize",
        sampler=optuna.samplers.TPESampler(seed=spec.seed, n_startup_trials=5, multivariate=True),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=3),
    )


def _existing_study(path: Path, name: str | None) -> Any:
    """The study of the journal at ``path`` (``name``, else its file name's, else its only one); ``ValueError`` if none."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if not path.is_file():
        raise ValueError(f"--show: no journal file at {path}")
    try:
        storage = JournalStorage(JournalFileBackend(str(path)))
        names = [study.study_name for study in storage.get_all_studies()]
    except (ValueError, KeyError, TypeError, AttributeError, OSError) as error:  # JSONDecodeError is a ValueError
        raise ValueError(
            f"--show: {path} is not an Optuna journal of ejgym tune (it does not read as one: {type(error).__name__})"
        ) from None
    wanted = name or (path.stem if path.stem in names or len(names) != 1 else names[0])
    if wanted not in names:
        held = f"it holds {', '.join(names)}" if names else "it holds no study"
        raise ValueError(f"--show: {path} holds no study {wanted!r} ({held})")
    return optuna.load_study(study_name=wanted, storage=storage)


def objective(spec: StudySpec, runs: Path) -> Callable[[Any], float]:
    """Train one agent with the trial's hyperparameters for the budget; its best validation score."""
    import optuna  # the optional extra "tune": imported when a study runs

    def run_trial(trial: Any) -> float:
        overrides = SEARCH_SPACES[spec.algo](trial)
        trial.set_user_attr("overrides", overrides)
        config = TrainConfig(
            algo=spec.algo,
            env_id=spec.env_id,
            seed=spec.seed,
            timesteps=STEP_CAP,
            overrides=overrides,
            out=str(runs),
            run_name=f"{spec.name}__trial{trial.number}",
            eval_freq=spec.eval_freq,
            eval_episodes=1,
            checkpoint_freq=0,
            progress_bar=False,
            wall_clock_budget=spec.wall_clock,
        )
        trainer = PrunedTrainer(config, trial, spec.wall_clock)
        try:
            trainer.run()
        except optuna.TrialPruned:
            trial.set_user_attr("decisions", trainer.decisions)
            raise
        trial.set_user_attr("decisions", trainer.decisions)
        trial.set_user_attr("train_seconds", trainer.train_seconds())
        trial.set_user_attr("gradient_seconds", trainer.gradient_seconds)
        return float(trainer.best_score)

    class PrunedTrainer(Trainer):
        """A trainer that reports its best score at equal shares of the budget and stops when the pruner says so."""

        def __init__(self, config: TrainConfig, trial: Any, budget: float) -> None:
            super().__init__(config)
            self.trial, self.budget, self.reported, self.decisions = trial, budget, -1, 0

        def record_evaluation(self, model: Any, logger: Any, final: bool = False) -> None:
            super().record_evaluation(model, logger, final)
            self.decisions = int(model.num_timesteps)
            share = min(PRUNING_POINTS - 1, int(self.train_seconds() / self.budget * PRUNING_POINTS))
            if final or share <= self.reported:
                return
            self.reported = share
            self.trial.report(float(self.best_score), share)
            if self.trial.should_prune():
                raise optuna.TrialPruned(f"pruned at {share + 1}/{PRUNING_POINTS} of the budget")

    return run_trial


def run_study(
    spec: StudySpec,
    folder: str | Path,
    runs: str | Path,
    log: Callable[[str], None] = print,
    after_trial: Callable[[Path, str], None] | None = None,
) -> Any:
    """Run the study to ``spec.trials`` finished trials (complete or pruned), resuming its journal.

    ``after_trial(journal, line)`` is called after each trial (e.g. to commit the journal).
    """
    from optuna.trial import TrialState

    path = journal_path(folder, spec)
    study = open_study(path, spec)
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        study.tell(trial.number, state=TrialState.FAIL)  # cut off by an interruption: sampled again
        log(f"trial {trial.number} was interrupted; marked failed")
    run = objective(spec, Path(runs))
    while True:
        done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))
        if len(done) >= spec.trials:
            break
        started = time.time()
        study.optimize(run, n_trials=1, catch=(ValueError,))
        trial = study.trials[-1]
        value = f"{trial.value:.4f}" if trial.value is not None else "-"
        seconds = time.time() - started
        line = f"trial {trial.number}: {trial.state.name.lower()}, score {value}, {seconds:.0f} s, {trial.params}"
        log(line)
        if after_trial is not None:
            after_trial(path, line)
    return study


def trials_table(study: Any) -> list[dict[str, Any]]:
    """Every trial of a study: number, state, value, decisions, its hyperparameters (JSON-ready)."""
    rows = []
    for trial in study.trials:
        rows.append(
            {
                "number": trial.number,
                "state": trial.state.name.lower(),
                "value": trial.value,
                "best_so_far": max(trial.intermediate_values.values()) if trial.intermediate_values else None,
                "decisions": trial.user_attrs.get("decisions"),
                "params": trial.params,
                "overrides": trial.user_attrs.get("overrides"),
            }
        )
    return rows


def best_block(study: Any) -> str:
    """The best trial's hyperparameters as lines of a zoo YAML block (to merge into agents/hyperparams/<algo>.yml)."""
    best = study.best_trial
    overrides = best.user_attrs["overrides"]
    lines = [f"# {study.study_name}: trial {best.number}, best validation score {best.value:.4f}"]
    for key, value in overrides.items():
        lines.append(f"  {key}: {json.dumps(value) if isinstance(value, str) else value}")
    return "\n".join(lines)
