"""Train an agent of :mod:`agents.algorithms` on our environments: checkpoints, resume, evaluation against the optimum.

A run lives in ``<out>/<env>__<algo>__<seed>__<time>/``:

- ``config.json``: every setting (:class:`TrainConfig`, the resolved hyperparameters, the package
  version and git commit);
- ``tb/``: TensorBoard logs, including ``eval/score`` (1.0 = optimal) and raw outcomes;
- ``checkpoint/``: the latest checkpoint (model with its optimiser, replay buffer, normalisation
  statistics, step count), rewritten every ``checkpoint_freq`` steps and on Ctrl-C;
- ``best_model.zip`` with ``best_vecnormalize.pkl`` beside it, ``final_model.zip`` and
  ``final_vecnormalize.pkl``; ``evaluations.json``: the learning curve.

The settings are :class:`agents.train_config.TrainConfig`; during ``learn()`` the run is the callbacks of
:mod:`agents.callbacks` (budget, evaluation, checkpoint, curriculum), after it the output-layer search
(:mod:`agents.search`) when the config asks for it.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import time
from collections.abc import Callable
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecNormalize

import envs  # noqa: F401  (registers the ids)
from agents.algorithms import algorithm as algorithm_spec
from agents.callbacks import (
    BudgetCallback,
    CheckpointCallback,
    EvaluationCallback,
    ToleranceCurriculum,
    TrainingProgress,
    instrumented,
    interrupted_as,
    load_model_checkpoint,
    quiet_logger,
    save_model_checkpoint,
    tolerance_schedule,
)
from agents.checkpoint import MODEL_SUFFIX, atomic_save, atomic_write_text, normalizer_file, recorded_train_seconds
from agents.checks import (
    check_counts,
    check_env,
    check_model_kwargs,
    check_out_folder,
)
from agents.episode_sets import TEST_SEED, VALIDATION_SEED
from agents.evaluate import Scorer, validation_summary
from agents.guided import GuidedContext, guided_method
from agents.locks import FolderLock
from agents.rollout import decision_period, run_episodes
from agents.scoring import score_episodes
from agents.search import check_search, load_best_model, search_output_layer, validation_scorer
from agents.train_config import TrainConfig, recorded_config, resumed_config
from agents.training_envs import make_evaluation_env, make_training_env

__all__ = ["Scorer", "TrainConfig", "Trainer", "make_evaluation_env", "make_training_env", "recorded_config", "train"]


def _require_training_extras(progress_bar: bool) -> None:
    missing = []
    for module in ("tensorboard", "yaml") + (("tqdm", "rich") if progress_bar else ()):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    if missing:
        raise ImportError(
            f'ejgym train needs {", ".join(missing)}: pip install "elastic-joint-gym[experiments]" '
            "(or pass progress_bar=False / --no-progress-bar to do without tqdm and rich)"
        )


CODE_PATHS = ("envs", "optimal", "agents", "experiments", "pyproject.toml")
"""What runs, relative to the checkout's root: its packages (their YAML settings too) and the project file."""


def git_commit(root: Path | None = None) -> str | None:
    """The commit of the checkout this package runs from (or of ``root``), if it is one.

    ``+dirty`` when the code (:data:`CODE_PATHS`) differs from that commit, by a change, a new file or a deletion.
    Result files, reports and the benchmark's own lock beside it are not code: a campaign that writes them as it
    goes still runs the commit it names.
    """
    try:
        here = Path(__file__).resolve().parents[1] if root is None else Path(root)
        result = subprocess.run(
            ["git", "rev-parse", "HEAD", "--show-toplevel"], cwd=here, capture_output=True, text=True, timeout=10
        )
        if result.returncode != 0:
            return None
        commit, top = result.stdout.splitlines()[:2]
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", *CODE_PATHS],
            cwd=top,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if dirty.returncode != 0:
            return None
        return commit + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def package_version() -> str:
    """The installed version of elastic-joint-gym."""
    try:
        return metadata.version("elastic-joint-gym")
    except metadata.PackageNotFoundError:
        return "unknown"


class Trainer:
    """One training run, from scratch or resumed from its last checkpoint.

    The run's state (its clock, learning curve, best score) lives here; what happens during ``learn()`` is
    the callbacks of :mod:`agents.callbacks` (:meth:`_learning_setup`), what happens after it is
    :meth:`run`'s steps (final evaluation and models, the output-layer search, the summary).
    """

    def __init__(self, config: TrainConfig, run_dir: Path | None = None, scorer: Scorer | None = None) -> None:
        """Prepare the run folder and resolve the hyperparameters."""
        self.config = config
        self.raw_hyperparams, self.hyperparams = config.resolved_hyperparams()
        self.env_kwargs = {**self.hyperparams.env_kwargs, **config.env_kwargs}
        self.timesteps = int(config.timesteps if config.timesteps is not None else self.hyperparams.n_timesteps)
        # Everything that can be refused is refused before a file is written.
        check_env(config.env_id, self.env_kwargs).close()
        where = "hyperparameters (--set/--hyperparams)"
        check_counts(self.hyperparams.n_envs, self.hyperparams.n_timesteps, where)
        check_model_kwargs(algorithm_spec(config.algo).load_class(), self.hyperparams.model_kwargs, where)
        if run_dir is None:
            run_dir = check_out_folder(config.out) / (config.run_name or config.default_run_name())
        self.run_dir = Path(run_dir)
        self.scorer = scorer if scorer is not None else score_episodes
        self.evaluations: list[dict[str, Any]] = []
        self.best_score = -np.inf
        self.train_seconds_before = 0.0  # wall-clock of the earlier parts of a resumed run
        self._segment_started = time.time()
        self.cpu_seconds_before = 0.0
        self._segment_cpu = time.process_time()
        self.stopped_by = "timesteps"
        self.gradient_seconds = 0.0  # of the wall-clock, spent in the algorithm's train() (gradient updates)
        self.guided = self._guided_method()

    def _guided_method(self) -> Any:
        """The guided method of the config (:mod:`agents.guided`), or ``None``."""
        if self.config.guided is None:
            return None
        holder: list[Any] = []

        def make_env() -> gym.Env:
            return make_evaluation_env(self.config.env_id, self.hyperparams, self.env_kwargs, inner=holder[0].wrap_env)

        context = GuidedContext(
            self.config.env_id,
            dict(self.env_kwargs),
            self.config.seed,
            self.timesteps,
            make_env,
            wall_clock_budget=self.config.wall_clock_budget,
            train_seconds=self.train_seconds,
            validate=self._validation,
        )
        holder.append(guided_method(self.config.guided, context))
        return holder[0]

    @property
    def rl_budget(self) -> float | None:
        """The seconds of the wall-clock budget for RL: all of it, or what the output-layer search leaves."""
        budget = self.config.wall_clock_budget
        if budget is None or self.config.search is None:
            return budget
        return budget * (1.0 - check_search(self.config.search)["share"])

    def train_seconds(self) -> float:
        """Wall-clock time of the run so far, over all its resumed parts."""
        return self.train_seconds_before + (time.time() - self._segment_started)

    def cpu_seconds(self) -> float:
        """CPU time of this process's run so far (all threads), over all its resumed parts: measured, never a budget."""
        return self.cpu_seconds_before + (time.process_time() - self._segment_cpu)

    def _stopped_by_wall_clock(self) -> None:
        self.stopped_by = "wall_clock"

    def _validation(self, model: Any) -> tuple[float, float]:
        """``(score, return)`` of the current policy on the validation episodes (:attr:`GuidedContext.validate`)."""
        entry = self.evaluate(model)
        return float(entry["score"]), float(entry["return"])

    # ------------------------------------------------------------------ files
    @property
    def checkpoint_dir(self) -> Path:
        """Where the latest checkpoint lives."""
        return self.run_dir / "checkpoint"

    def write_config(self) -> None:
        """``config.json``: the typed config, the resolved hyperparameters, version and commit."""
        record = {
            "config": dataclasses.asdict(self.config),
            "hyperparams": {key: repr(value) if callable(value) else value for key, value in self.raw_hyperparams.items()},
            "env_kwargs": self.env_kwargs,
            "timesteps": self.timesteps,
            "decision_period": self.decision_period(),
            "package_version": package_version(),
            "git_commit": git_commit(),
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        self.run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.run_dir / "config.json", json.dumps(record, indent=2, default=str))

    def decision_period(self) -> int:
        """Env steps per agent decision (the action repeat of the training wrappers; 1 without)."""
        env = make_evaluation_env(self.config.env_id, self.hyperparams, self.env_kwargs)
        try:
            return decision_period(env)
        finally:
            env.close()

    def save_checkpoint(self, model: Any) -> None:
        """Model (with optimiser), replay buffer, normalisation statistics and the learning curve so far."""
        counted = getattr(model, "checkpoint_timesteps", lambda: int(model.num_timesteps))()

        def state() -> dict[str, Any]:
            return {
                "num_timesteps": counted,
                "evaluations": self.evaluations,
                "best_score": self.best_score,
                "gradient_seconds": self.gradient_seconds,
                "train_seconds": self.train_seconds(),
                "cpu_seconds": self.cpu_seconds(),
            }

        steps, model.num_timesteps = model.num_timesteps, counted  # the model's own count, saved in model.zip
        try:
            save_model_checkpoint(self.checkpoint_dir, model, state)
        finally:
            model.num_timesteps = steps

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, model: Any, normalize: Callable[[np.ndarray], np.ndarray] | None = None) -> dict[str, Any]:
        """Deterministic episodes of the current policy on the validation episodes, scored by the run's scorer.

        ``normalize``: the observation normalisation (default: the model's own ``VecNormalize``, if any).
        """
        env = make_evaluation_env(self.config.env_id, self.hyperparams, self.env_kwargs)
        if normalize is None:
            normalizer = model.get_vec_normalize_env()
            normalize = normalizer.normalize_obs if normalizer is not None else None
        records = run_episodes(model, env, self.config.eval_episodes, seed=VALIDATION_SEED, normalize_observation=normalize)
        entry: dict[str, Any] = {
            "timesteps": int(model.num_timesteps),
            "wall_time": time.time(),
            "train_seconds": self.train_seconds(),
            "cpu_seconds": self.cpu_seconds(),
        }
        scores = self.scorer(records)  # once: a scorer may be costly, or count its calls
        entry.update(validation_summary(records, lambda _: scores))
        entry["validation_scores"] = [float(s["score"]) for s in scores]
        if self.config.curve_test_episodes:
            # The first test episodes, for the learning curve on test episodes: recorded, never compared.
            tests = run_episodes(model, env, self.config.curve_test_episodes, seed=TEST_SEED, normalize_observation=normalize)
            scores = [float(s["score"]) for s in self.scorer(tests)]
            entry["test"] = {"median": float(np.median(scores)), "mean": float(np.mean(scores)), "scores": scores}
        env.close()
        return entry

    def record_evaluation(self, model: Any, logger: Any, final: bool = False) -> None:
        """Evaluate, log to TensorBoard, keep the best model with its normalisation statistics."""
        if self.evaluations and self.evaluations[-1]["timesteps"] == int(model.num_timesteps):
            return  # already evaluated at this step (the last periodic evaluation)
        entry = self.evaluate(model)
        entry["final"] = final
        quality = entry["score"]
        if quality > self.best_score:
            # The best model first, its record after: Ctrl-C in between (the checkpoint saved then keeps the
            # old record) makes the resumed run evaluate this step again, never lose its best model.
            normalizer = model.get_vec_normalize_env()
            if normalizer is not None:
                atomic_save(self.run_dir / "best_vecnormalize.pkl", lambda path: normalizer.save(str(path)))
            atomic_save(self.run_dir / "best_model.zip", model.save)
            self.best_score = float(quality)
        self.evaluations.append(entry)
        for key, value in entry.items():
            if key not in ("timesteps", "wall_time", "train_seconds", "final"):
                logger.record(f"eval/{key}", value)
        logger.dump(int(model.num_timesteps))

    # ------------------------------------------------------------------ the run
    def run(self, resume: bool = False) -> Path:
        """Train (or continue) to the budget; returns the run folder."""
        config = self.config
        self._segment_started = time.time()  # the run's clock: model set-up and a guided pretraining count
        self._segment_cpu = time.process_time()
        _require_training_extras(config.progress_bar)
        torch.set_num_threads(config.torch_threads)
        set_random_seed(config.seed)
        algorithm = instrumented(algorithm_spec(config.algo).load_class(), self)
        vec_env = self._training_env()
        model, vec_env = self._resume(algorithm, vec_env) if resume else self._start(algorithm, vec_env)
        # From here to the last checkpoint an interruption leaves a checkpoint: the run folder has its
        # config.json, and Ctrl-C can land in the setup before learn() or in the final evaluation after it.
        stopped = f"interrupted: checkpoint saved at {self.checkpoint_dir}; continue with ejgym train --resume {self.run_dir}"
        with interrupted_as(stopped, lambda: self.save_checkpoint(model), vec_env.close):
            self._learn(model, vec_env, resume)
        self._save_final(model)
        if config.search is not None and not (self.run_dir / "search.json").exists():
            stopped = (
                f"interrupted during the output-layer search: best_model.zip is RL's best; continue with "
                f"ejgym train --resume {self.run_dir}"
            )
            with interrupted_as(stopped, vec_env.close):
                self.search_best_model(algorithm)
        self._write_summary(model)
        vec_env.close()
        return self.run_dir

    def _training_env(self) -> Any:
        """The training ``VecEnv`` (wrapped by a guided method that wraps envs); a wrapper's bad arguments by name."""
        config = self.config
        try:
            inner = self.guided.wrap_env if self.guided is not None and self.guided.wraps_env else None
            return make_training_env(config.env_id, self.hyperparams, self.env_kwargs, config.seed, inner=inner)
        except TypeError as error:  # a wrapper's arguments
            raise ValueError(f"hyperparameters (--set/--hyperparams): env_wrapper of {config.env_id}: {error}") from None

    def _resume(self, algorithm: type, vec_env: Any) -> tuple[Any, Any]:
        """The model and env of the checkpoint, and the run's state (learning curve, best score, clock) from it."""
        normalizes = self.hyperparams.normalize is not None
        model, vec_env, state = load_model_checkpoint(self.checkpoint_dir, algorithm, vec_env, self.config.device, normalizes)
        self.evaluations = state["evaluations"]
        self.best_score = state["best_score"]
        self.gradient_seconds = float(state.get("gradient_seconds", 0.0))
        self.train_seconds_before = recorded_train_seconds(self.run_dir, state)
        self.cpu_seconds_before = float(state.get("cpu_seconds", 0.0))
        return model, vec_env

    def _start(self, algorithm: type, vec_env: Any) -> tuple[Any, Any]:
        """A new model (SB3 checks its hyperparameters), then ``config.json``, then a guided method's pretraining."""
        config = self.config
        try:
            if self.hyperparams.normalize is not None:
                vec_env = VecNormalize(vec_env, **self.hyperparams.normalize)
            model = algorithm(
                env=vec_env,
                seed=config.seed,
                device=config.device,
                verbose=config.verbose,
                tensorboard_log=str(self.run_dir / "tb"),
                **self.hyperparams.model_kwargs,
            )
        except (TypeError, AssertionError) as error:  # SB3's own checks of the hyperparameters
            vec_env.close()
            raise ValueError(f"hyperparameters (--set/--hyperparams) rejected by {algorithm.__name__}: {error}") from None
        self.write_config()  # only now: a refused setting leaves no run folder behind
        if self.guided is not None:
            self._pretrain(model)
        return model, vec_env

    def _pretrain(self, model: Any) -> None:
        """The guided method's pretraining, before RL and on the run's clock (its cost counts in the budget)."""
        report = self.guided.pretrain(model)
        atomic_write_text(self.run_dir / "guided.json", json.dumps(report, indent=2, default=float))
        if self.guided.pretrains:  # the pretrained policy's score starts the learning curve (and may be the best)
            self.record_evaluation(model, quiet_logger())
            self.evaluations[-1]["clone"] = True
            self._save_model(model, "clone")  # scored on the test episodes beside the selected and final models
        self.save_checkpoint(model)  # an interruption from here on keeps the pretrained policy

    def _learn(self, model: Any, vec_env: Any, resume: bool) -> None:
        """``learn()`` with the run's callbacks for the steps left, then the final evaluation."""
        callbacks, remaining = self._learning_setup(model, vec_env)
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList(callbacks),
                progress_bar=self.config.progress_bar,
                reset_num_timesteps=not resume,
                tb_log_name="run",
            )
        self.record_evaluation(model, model.logger, final=True)  # a resumed run evaluates again

    def _learning_setup(self, model: Any, vec_env: Any) -> tuple[list[BaseCallback], int]:
        """The callbacks of :meth:`run`'s ``learn()`` (:mod:`agents.callbacks`) and the steps left to train (0: none)."""
        config = self.config
        start = int(model.num_timesteps)
        callbacks: list[BaseCallback] = []
        schedule = self._tolerance_schedule()
        if schedule is not None:
            callbacks.append(ToleranceCurriculum(schedule))
        if vec_env.has_attr("set_training_progress"):  # envs that follow the run's progress
            callbacks.append(TrainingProgress())
        callbacks.append(EvaluationCallback(config.eval_freq, start, self.record_evaluation))
        callbacks.append(CheckpointCallback(config.checkpoint_freq, start, self.save_checkpoint))
        budget = self.rl_budget
        if budget is not None:
            callbacks.append(BudgetCallback(self.train_seconds, budget, self._stopped_by_wall_clock))
        remaining = self.timesteps - start
        if budget is not None and self.train_seconds() >= budget:
            remaining, self.stopped_by = 0, "wall_clock"  # resumed after the budget was spent
        guided_callback = self.guided.callback() if self.guided is not None else None
        if guided_callback is not None:
            callbacks.append(guided_callback)
        if remaining <= 0:
            model.set_logger(quiet_logger())  # nothing left to train (a finished run resumed): learn() is not called
        return callbacks, remaining

    def _tolerance_schedule(self) -> Callable[[int], float] | None:
        """Training tolerance as a function of the step count (``None``: no curriculum)."""
        if self.config.curriculum is None:
            return None
        env = gym.make(self.config.env_id, **self.env_kwargs)
        try:
            return tolerance_schedule(env, self.config.curriculum, self.timesteps)
        finally:
            env.close()

    def _save_final(self, model: Any) -> None:
        """The last checkpoint, ``final_model.zip`` and ``final_vecnormalize.pkl``."""
        self.save_checkpoint(model)
        self._save_model(model, "final")

    def _save_model(self, model: Any, name: str) -> None:
        """``<name>_model.zip`` and, with a normaliser, ``<name>_vecnormalize.pkl`` in the run folder."""
        model_file = name + MODEL_SUFFIX
        atomic_save(self.run_dir / model_file, model.save)
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            atomic_save(self.run_dir / normalizer_file(model_file), lambda path: normalizer.save(str(path)))

    def search_best_model(self, algorithm: type) -> dict[str, Any]:
        """The output-layer search on the best model, in what is left of the budget; a better model replaces it.

        The search scores candidates on the run's validation episodes, the ones that chose the best model,
        so its result is the best model's score or above; ``search.json`` records what it did.
        """
        config = self.config
        env = make_evaluation_env(config.env_id, self.hyperparams, self.env_kwargs)

        # the statistics' holder is another wrapped env (a wrapper may change the observation's shape), not the one
        # the search scores on: sharing it would let the holder touch the episodes the search compares
        def holder() -> gym.Env:
            return make_evaluation_env(config.env_id, self.hyperparams, self.env_kwargs)

        model, normalize = load_best_model(self.run_dir, algorithm, config.device, holder)
        score = validation_scorer(env, config.eval_episodes, VALIDATION_SEED, normalize, self.scorer)
        seconds = max(0.0, float(config.wall_clock_budget or 0.0) - self.train_seconds())
        rng = np.random.default_rng(config.seed)
        report = search_output_layer(model, score, seconds, dict(config.search or {}), rng)
        if report["score"] > report["score_before"]:
            atomic_save(self.run_dir / "best_model.zip", model.save)
            self.best_score = max(self.best_score, float(report["score"]))
            entry = self.evaluate(model, normalize)  # the searched model's validation episodes, recorded
            entry.update(final=False, search=True)
            self.evaluations.append(entry)
        report["train_seconds"] = self.train_seconds()
        atomic_write_text(self.run_dir / "search.json", json.dumps(report, indent=2, default=float))
        return report

    def _write_summary(self, model: Any) -> None:
        """``evaluations.json``: the learning curve, the steps and seconds spent and what stopped the run."""
        summary = {
            "timesteps": int(model.num_timesteps),
            "train_seconds": self.train_seconds(),
            "cpu_seconds": self.cpu_seconds(),
            "stopped_by": self.stopped_by,
            "gradient_seconds": self.gradient_seconds,
            "wall_clock_budget": self.config.wall_clock_budget,
            "evaluations": self.evaluations,
        }
        atomic_write_text(self.run_dir / "evaluations.json", json.dumps(summary, indent=2, default=float))


def train(config: TrainConfig, resume_dir: str | Path | None = None, scorer: Scorer | None = None) -> Path:
    """Train one agent into a new run folder (or resume the run in ``resume_dir``); returns the run folder.

    The run folder is held with a :class:`agents.locks.FolderLock` while it trains: a second
    ``train --resume`` of the same run, or a training into it, is refused while the first one lives. A new
    run refuses an existing folder (``--run-name`` of an earlier run: continue that with ``--resume``). A
    resumed run keeps its recorded settings; ``config.timesteps`` extends its budget, and a setting of
    ``config`` that differs from both its default and the run's own is refused, not ignored.
    """
    if resume_dir is not None:
        run_dir = Path(resume_dir)
        config = resumed_config(config, run_dir)
        with FolderLock(run_dir, "another training"):
            return Trainer(config, run_dir=run_dir, scorer=scorer).run(resume=True)
    trainer = Trainer(config, scorer=scorer)
    run_dir = trainer.run_dir
    try:
        run_dir.mkdir()  # atomic: of two trainings given the same name, one gets the folder
    except FileExistsError:
        raise ValueError(
            f"--run-name: the run folder {run_dir} exists already; continue that run with --resume {run_dir}, "
            "or choose another --run-name"
        ) from None
    except OSError as error:
        raise ValueError(f"--run-name: cannot create the run folder {run_dir} ({error.strerror or error})") from None
    try:
        with FolderLock(run_dir, "another training"):
            return trainer.run()
    except BaseException:
        if not (run_dir / "config.json").exists():  # refused (or stopped) before the run began: nothing to keep
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
