"""Hyperparameter search with Optuna on the project's presets, at a budget in decisions per trial (issue 13, 26).

A study tunes one algorithm on one env id (a tuning preset). Every benchmarked algorithm gets the same
procedure (issue 26, item 4): the same number of trials, each trained for the problem's budget in agent
decisions (the YAML block's ``n_timesteps``, calibrated once: ``ejgym bench budgets``) at the block's update
ratio, evaluated during training on the VALIDATION episodes (:data:`agents.episode_sets.VALIDATION_SEED`, never
the test seeds), and scored by its best validation score (what the benchmark's model selection keeps). The
intermediate values that the median pruner compares are indexed by the share of the decisions spent, so a
trial is judged against the others at the same number of decisions, on any machine and under any load.

The sampled hyperparameters are the algorithm's own (:mod:`agents.search_spaces`); the env side is not
searched, except that its discount follows the sampled ``gamma`` (``gamma ** (1 / decision period)`` per env
step, :func:`trial_overrides`), so that the shaping keeps leaving the optimal policy unchanged.

The study is stored in an Optuna journal file (text, appended trial by trial): an interrupted study
resumes where it stopped (a trial cut off mid-run is marked failed and sampled again), and the
journal can be committed as it grows. ``ejgym tune --show`` prints its trials.
"""

from __future__ import annotations

import importlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS
from agents.checks import env_parameters
from agents.episode_sets import VALIDATION_EPISODES
from agents.hyperparams import Hyperparams, load_hyperparams
from agents.rollout import decision_period
from agents.train import TrainConfig, Trainer
from agents.training_envs import make_evaluation_env

PRUNING_POINTS = 10
"""The budget is cut into this many equal shares of its decisions; a trial reports its best score so far at each."""
ENV_DISCOUNTS = ("shaping_gamma", "reward_gamma")
"""The env arguments that discount per env step with the agent (a potential shaping's, a dense reward's)."""


def search_spaces() -> dict[str, Callable[[Any], dict[str, Any]]]:
    """The algorithms with a search space (their ``search_space`` in :mod:`agents.algorithms`), by name."""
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
    """One study: an algorithm on an env id, its number of trials and the budget of each, in decisions."""

    algo: str
    env_id: str
    trials: int
    decisions: int | None = None
    """Agent decisions per trial; ``None``: the budget of the env's YAML block (``n_timesteps``)."""
    eval_freq: int | None = None
    """Decisions between two validation evaluations; ``None``: one per share of the budget (``PRUNING_POINTS``)."""
    seed: int = 0
    """The seed of every trial's training (common random numbers across trials) and of the sampler."""
    discount: str = field(init=False, default="")
    """The env argument that follows the sampled ``gamma`` (the one of :data:`ENV_DISCOUNTS` the env takes)."""
    period: int = field(init=False, default=1)
    """Env steps per decision of the block's wrappers."""

    def __post_init__(self) -> None:
        """Refuse what cannot be tuned; fill the budget, the evaluation interval and the env's discount from the block."""
        if self.algo not in SEARCH_SPACES:
            raise ValueError(f"--algo must be one of {', '.join(SEARCH_SPACES)} (a search space exists), got {self.algo!r}")
        if self.trials < 1:
            raise ValueError(f"--trials must be >= 1, got {self.trials}")
        block = load_hyperparams(self.algo, self.env_id)
        hyperparams = Hyperparams.from_block(block)
        decisions = hyperparams.n_timesteps if self.decisions is None else self.decisions
        if decisions < 1:
            raise ValueError(f"--decisions must be >= 1, got {decisions}")
        interval = max(1, decisions // PRUNING_POINTS) if self.eval_freq is None else self.eval_freq
        if interval < 1:
            raise ValueError(f"--eval-freq must be >= 1, got {interval}")
        discounts = [key for key in ENV_DISCOUNTS if key in (env_parameters(self.env_id) or ())]
        if len(discounts) != 1:
            raise ValueError(
                f"{self.env_id} must take one env-side discount ({' or '.join(ENV_DISCOUNTS)}) for the sampled gamma "
                f"to follow, it takes {discounts or 'none'}"
            )
        env = make_evaluation_env(self.env_id, hyperparams, hyperparams.env_kwargs)
        try:
            period = decision_period(env)
        finally:
            env.close()
        for name, value in (("decisions", decisions), ("eval_freq", interval), ("discount", discounts[0]), ("period", period)):
            object.__setattr__(self, name, value)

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
    study = optuna.create_study(
        study_name=spec.name,
        storage=storage,
        load_if_exists=True,
        direction="maximize",
        pruner=optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=3),
    )
    # Seeded by the trials already in the journal: a resumed study draws new settings, not its first
    # ones again (a sampler seeded alike on every start repeats its random start-up trials).
    study.sampler = optuna.samplers.TPESampler(seed=spec.seed + len(study.trials), n_startup_trials=5, multivariate=True)
    return study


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


def trial_overrides(spec: StudySpec, sampled: dict[str, Any]) -> dict[str, Any]:
    """The sampled hyperparameters, with the block's env kwargs whose discount follows the sampled ``gamma``.

    ``gamma`` is per decision; the env discounts per env step, ``gamma ** (1 / period)`` with ``period`` env
    steps per decision, so that the shaping (the dense reward) telescopes over a decision.
    """
    overrides = dict(sampled)
    if "gamma" in overrides:
        env_kwargs = dict(load_hyperparams(spec.algo, spec.env_id).get("env_kwargs") or {})
        env_kwargs[spec.discount] = float(overrides["gamma"]) ** (1.0 / spec.period)
        overrides["env_kwargs"] = env_kwargs
    return overrides


def objective(spec: StudySpec, runs: Path) -> Callable[[Any], float]:
    """Train one agent with the trial's hyperparameters for the budget in decisions; its best validation score."""
    import optuna  # the optional extra "tune": imported when a study runs

    def run_trial(trial: Any) -> float:
        overrides = trial_overrides(spec, SEARCH_SPACES[spec.algo](trial))
        trial.set_user_attr("overrides", overrides)
        config = TrainConfig(
            algo=spec.algo,
            env_id=spec.env_id,
            seed=spec.seed,
            timesteps=spec.decisions,
            overrides=overrides,
            out=str(runs),
            run_name=f"{spec.name}__trial{trial.number}",
            eval_freq=spec.eval_freq,
            eval_episodes=VALIDATION_EPISODES,
            progress_bar=False,
        )
        trainer = PrunedTrainer(config, trial)
        try:
            trainer.run()
        except optuna.TrialPruned:
            trial.set_user_attr("decisions", trainer.decisions)
            raise
        trial.set_user_attr("decisions", trainer.decisions)
        trial.set_user_attr("train_seconds", trainer.train_seconds())
        return float(trainer.best_score)

    class PrunedTrainer(Trainer):
        """A trainer that reports its best score at equal shares of the decisions and stops when the pruner says so."""

        def __init__(self, config: TrainConfig, trial: Any) -> None:
            super().__init__(config)
            self.trial, self.reported, self.decisions = trial, -1, 0

        def record_evaluation(self, model: Any, logger: Any, final: bool = False) -> None:
            super().record_evaluation(model, logger, final)
            self.decisions = int(model.num_timesteps)
            share = min(PRUNING_POINTS - 1, self.decisions * PRUNING_POINTS // int(spec.decisions or 1))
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
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(trial.number, state=TrialState.FAIL)  # cut off by an interruption: run again, first
        if trial.params:
            study.enqueue_trial(trial.params)
        log(f"trial {trial.number} was interrupted; marked failed, its settings run again")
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
