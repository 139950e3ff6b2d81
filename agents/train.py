"""Train PPO or SAC on our environments: one typed config, checkpoints, resume, evaluation against the optimum.

A run lives in ``<out>/<env>__<algo>__<seed>__<time>/``:

- ``config.json``: every setting (:class:`TrainConfig`, the resolved hyperparameters, the package
  version and git commit);
- ``tb/``: TensorBoard logs, including ``eval/score`` (1.0 = optimal) and raw outcomes;
- ``checkpoint/``: the latest checkpoint (model with its optimiser, replay buffer, normalisation
  statistics, step count), rewritten every ``checkpoint_freq`` steps and on Ctrl-C;
- ``best_model.zip`` with ``best_vecnormalize.pkl`` beside it, ``final_model.zip`` and
  ``final_vecnormalize.pkl``; ``evaluations.json``: the learning curve.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.algorithms import algorithm as algorithm_spec
from agents.checkpoint import (
    CheckpointError,
    TrainingInterrupted,
    atomic_save,
    atomic_write_text,
    checkpoint_ready,
    load_part,
    read_state,
    write_checkpoint,
)
from agents.checks import (
    check_counts,
    check_env,
    check_model_kwargs,
    check_out_folder,
    check_run_name,
    registered_env,
)
from agents.episode_sets import VALIDATION_SEED
from agents.hyperparams import ALGOS, Hyperparams, load_hyperparams
from agents.locks import FolderLock
from agents.rollout import EpisodeRecord, decision_period, run_episodes
from agents.scoring import score_episodes


@dataclass
class TrainConfig:
    """Every setting of one training run; saved as ``config.json`` beside the run."""

    algo: str
    """A name of :data:`agents.algorithms.ALGORITHMS` (``'ppo'``, ``'sac'``, ``'tqc'``, ``'crossq'``)."""
    env_id: str
    """A registered id, e.g. ``'ViscoElasticRestToRest-v0'`` or a preset id such as ``'ViscoElasticRestToRestA-v0'``."""
    seed: int = 0
    """Seed of the algorithm, the environments and the evaluation episodes."""
    timesteps: int | None = None
    """Training budget in environment steps; ``None`` takes ``n_timesteps`` of the YAML block."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the environment, on top of the YAML block's ``env_kwargs``."""
    hyperparams_file: str | None = None
    """A zoo-format YAML file; default ``agents/hyperparams/<algo>.yml``."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Hyperparameters replacing those of the YAML block (same keys and syntax)."""
    out: str = "runs"
    """Folder that receives the run folder."""
    run_name: str | None = None
    """Name of the run folder inside ``out``, a single folder name; default ``<env>__<algo>__<seed>__<UTC time>``."""
    eval_freq: int = 20_000
    """Evaluate every this many environment steps (0: never during training)."""
    eval_episodes: int = 3
    """Deterministic episodes per evaluation."""
    checkpoint_freq: int = 50_000
    """Rewrite the latest checkpoint every this many environment steps."""
    torch_threads: int = 1
    """``torch.set_num_threads``: 1 lets two runs share two cores without oversubscription."""
    device: str = "cpu"
    """Torch device."""
    progress_bar: bool = True
    """Show stable-baselines3's progress bar (needs tqdm and rich)."""
    verbose: int = 0
    """Verbosity of stable-baselines3."""
    curriculum: dict[str, float] | None = None
    """Rest-to-rest only: tighten the goal box during training, e.g. ``{"tolerance_start": 0.1,
    "fraction": 0.5}``: the training envs' tolerance goes geometrically from ``tolerance_start`` to
    the task's own (``tolerance_end``, default the env's tolerance) over the first ``fraction`` of
    the budget. Evaluation always uses the task's own goal box."""
    wall_clock_budget: float | None = None
    """Stop the run when its wall-clock (training, the periodic validation evaluations and a guided method's
    pretraining, over all resumed parts) reaches this many seconds; ``timesteps`` stays the cap. ``None``: the
    budget is ``timesteps`` alone. The benchmark gives every algorithm the same (issue 13)."""
    guided: dict[str, Any] | None = None
    """Train with the optimum (:mod:`agents.guided`): ``{"method": "curriculum" | "bc" | "dagger", setting: value}``.
    Such an agent is reported apart from pure RL."""
    search: dict[str, Any] | None = None
    """PPO under a ``wall_clock_budget`` only: after RL, a local search on the output layer of the best model
    (:mod:`agents.search`, pure RL), e.g. ``{"share": 0.2, "sigma": 0.3}``: RL gets ``1 - share`` of the budget
    (its schedules end there), the search the rest. ``None``: no search."""

    def __post_init__(self) -> None:
        """Validate the settings."""
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {self.algo!r}")
        registered_env(self.env_id, "env_id (--env)")
        check_run_name(self.run_name)
        for name in ("eval_freq", "checkpoint_freq"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.eval_episodes < 1:
            raise ValueError(f"eval_episodes must be >= 1, got {self.eval_episodes!r}")
        if self.timesteps is not None and self.timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {self.timesteps!r}")
        if self.torch_threads < 1:
            raise ValueError(f"torch_threads must be >= 1, got {self.torch_threads!r}")
        budget = self.wall_clock_budget
        if budget is not None and not (isinstance(budget, int | float) and np.isfinite(budget) and budget > 0):
            raise ValueError(f"wall_clock_budget must be a number of seconds > 0, got {self.wall_clock_budget!r}")
        if self.guided is not None:
            from agents.guided import GUIDED

            if not isinstance(self.guided, dict) or self.guided.get("method") not in GUIDED:
                raise ValueError(f"guided must be a dict with 'method' among {', '.join(GUIDED)}, got {self.guided!r}")
        if self.search is not None:
            from agents.search import SEARCH_ALGORITHM, check_search

            check_search(self.search)
            if self.algo != SEARCH_ALGORITHM:
                raise ValueError(f"search (the output-layer search) needs algo {SEARCH_ALGORITHM!r}, got {self.algo!r}")
            if self.wall_clock_budget is None:
                raise ValueError("search needs a wall_clock_budget: the search runs in its share of it")
        if self.curriculum is not None:
            unknown = set(self.curriculum) - {"tolerance_start", "tolerance_end", "fraction"}
            if unknown or "tolerance_start" not in self.curriculum:
                raise ValueError(
                    f"curriculum needs tolerance_start (and optionally tolerance_end, fraction), got {self.curriculum!r}"
                )
            if not 0.0 < float(self.curriculum.get("fraction", 0.5)) <= 1.0:
                raise ValueError(f"curriculum fraction must lie in (0, 1], got {self.curriculum.get('fraction')!r}")

    def resolved_hyperparams(self) -> tuple[dict[str, Any], Hyperparams]:
        """The YAML block with the overrides, raw and preprocessed."""
        block = load_hyperparams(self.algo, self.env_id, self.hyperparams_file)
        block.update(self.overrides)
        try:
            return block, Hyperparams.from_block(block)
        except (SyntaxError, NameError, TypeError, ImportError, AttributeError) as error:  # a zoo string that is no expression
            raise ValueError(f"hyperparameters (--set/--hyperparams) of {self.env_id}: {error}") from None

    def default_run_name(self) -> str:
        """``env__algo__seed__time``, as CleanRL names its runs."""
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        return f"{self.env_id}__{self.algo}__{self.seed}__{stamp}"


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


def git_commit() -> str | None:
    """The commit of the checkout this package runs from, if it is one."""
    try:
        here = Path(__file__).resolve().parent
        result = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        if result.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=here, capture_output=True, text=True, timeout=10)
        return result.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def package_version() -> str:
    """The installed version of elastic-joint-gym."""
    try:
        return metadata.version("elastic-joint-gym")
    except metadata.PackageNotFoundError:
        return "unknown"


def make_training_env(
    env_id: str,
    hyperparams: Hyperparams,
    env_kwargs: dict[str, Any],
    seed: int,
    inner: Callable[[gym.Env], gym.Env] | None = None,
) -> Any:
    """The training ``VecEnv``: our batched env (no wrappers) or SB3's DummyVecEnv (with wrappers), monitored.

    ``inner`` wraps each env before the hyperparameters' wrappers (a guided method's, :mod:`agents.guided`).
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    from envs.sb3 import make_sb3_vec_env

    if hyperparams.env_wrappers or inner is not None:

        def wrap(env: gym.Env) -> gym.Env:
            if inner is not None:
                env = inner(env)
            for wrapper, kwargs in hyperparams.env_wrappers:
                env = wrapper(env, **kwargs)
            return env

        vec_env = make_vec_env(env_id, n_envs=hyperparams.n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=wrap)
    else:
        vec_env = VecMonitor(make_sb3_vec_env(env_id, hyperparams.n_envs, **env_kwargs))
        vec_env.seed(seed)
    return vec_env


def make_evaluation_env(
    env_id: str, hyperparams: Hyperparams, env_kwargs: dict[str, Any], inner: Callable[[gym.Env], gym.Env] | None = None
) -> gym.Env:
    """One environment with the training wrappers, for deterministic evaluation episodes (``inner``: see above)."""
    env = gym.make(env_id, **env_kwargs)
    if inner is not None:
        env = inner(env)
    for wrapper, kwargs in hyperparams.env_wrappers:
        env = wrapper(env, **kwargs)
    return env


def instrumented(algorithm: type, trainer: Trainer) -> type:
    """``algorithm`` timing its gradient updates, with its schedules on the wall clock under a wall-clock budget.

    ``train()`` (the gradient updates of every SB3 algorithm) adds its time to ``trainer.gradient_seconds``:
    with the run's wall-clock that says whether simulation or learning limits an algorithm. Under
    ``wall_clock_budget`` the progress that drives the learning-rate and clip-range schedules is the
    fraction of the budget spent, so that a schedule annealed over the step budget ends where the run
    ends. The saved model is the algorithm's own (SB3 stores no class).
    """

    class Instrumented(algorithm):  # type: ignore[misc,valid-type]
        def train(self, *args: Any, **kwargs: Any) -> Any:
            started = time.perf_counter()
            try:
                return super().train(*args, **kwargs)
            finally:
                trainer.gradient_seconds += time.perf_counter() - started

        def _update_current_progress_remaining(self, num_timesteps: int, total_timesteps: int) -> None:
            budget = trainer.rl_budget
            if budget is None:
                super()._update_current_progress_remaining(num_timesteps, total_timesteps)
            else:
                self._current_progress_remaining = max(0.0, 1.0 - trainer.train_seconds() / budget)

    Instrumented.__name__ = Instrumented.__qualname__ = algorithm.__name__
    return Instrumented


Scorer = Callable[[list[EpisodeRecord]], list[dict[str, Any]]]
"""Scores a list of episodes (default: :func:`agents.scoring.score_episodes`, each against its own optimum)."""


class Trainer:
    """One training run, from scratch or resumed from its last checkpoint."""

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
        self.stopped_by = "timesteps"
        self.gradient_seconds = 0.0  # of the wall-clock, spent in the algorithm's train() (gradient updates)
        self.guided = self._guided_method()

    def _guided_method(self) -> Any:
        """The guided method of the config (:mod:`agents.guided`), or ``None``."""
        if self.config.guided is None:
            return None
        from agents.guided import GuidedContext, guided_method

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
        from agents.search import check_search

        return budget * (1.0 - check_search(self.config.search)["share"])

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

        def write_parts(directory: Path) -> None:
            model.save(directory / "model.zip")
            if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
                model.save_replay_buffer(directory / "replay_buffer.pkl")
            normalizer = model.get_vec_normalize_env()
            if normalizer is not None:
                normalizer.save(str(directory / "vecnormalize.pkl"))

        def state() -> dict[str, Any]:
            return {
                "num_timesteps": int(model.num_timesteps),
                "evaluations": self.evaluations,
                "best_score": self.best_score,
                "gradient_seconds": self.gradient_seconds,
                "train_seconds": self.train_seconds(),
            }

        write_checkpoint(self.checkpoint_dir, write_parts, state)  # all parts from one step, swapped in at once

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, model: Any, normalize: Callable[[np.ndarray], np.ndarray] | None = None) -> dict[str, Any]:
        """Deterministic episodes of the current policy, scored against the optimum when possible.

        ``normalize``: the observation normalisation (default: the model's own ``VecNormalize``, if any).
        """
        env = make_evaluation_env(self.config.env_id, self.hyperparams, self.env_kwargs)
        if normalize is None:
            normalizer = model.get_vec_normalize_env()
            normalize = normalizer.normalize_obs if normalizer is not None else None
        records = run_episodes(
            model, env, self.config.eval_episodes, seed=VALIDATION_SEED + self.config.seed, normalize_observation=normalize
        )
        entry: dict[str, Any] = {
            "timesteps": int(model.num_timesteps),
            "wall_time": time.time(),
            "train_seconds": self.train_seconds(),
            "success_rate": float(np.mean([r.success for r in records])),
            "time": float(np.mean([r.time for r in records])),
            "return": float(np.mean([r.episode_return for r in records])),
        }
        scores = self.scorer(records)
        entry["score"] = float(np.median([s["score"] for s in scores]))
        return entry

    # ------------------------------------------------------------------ the run
    def run(self, resume: bool = False) -> Path:
        """Train (or continue) to the budget; returns the run folder."""
        import torch
        from stable_baselines3.common.callbacks import CallbackList
        from stable_baselines3.common.utils import set_random_seed
        from stable_baselines3.common.vec_env import VecNormalize

        config = self.config
        self._segment_started = time.time()  # the run's clock: model set-up and a guided pretraining count
        _require_training_extras(config.progress_bar)
        torch.set_num_threads(config.torch_threads)
        set_random_seed(config.seed)
        algorithm = instrumented(algorithm_spec(config.algo).load_class(), self)
        try:
            inner = self.guided.wrap_env if self.guided is not None and self.guided.wraps_env else None
            vec_env = make_training_env(config.env_id, self.hyperparams, self.env_kwargs, config.seed, inner=inner)
        except TypeError as error:  # a wrapper's arguments
            raise ValueError(f"hyperparameters (--set/--hyperparams): env_wrapper of {config.env_id}: {error}") from None
        directory = self.checkpoint_dir
        checkpoint = directory / "model.zip"
        if resume:
            if not checkpoint_ready(directory) or not checkpoint.exists():
                raise ValueError(f"nothing to resume: no checkpoint at {checkpoint}")
            state = read_state(directory)
            if self.hyperparams.normalize is not None and not (directory / "vecnormalize.pkl").exists():
                # resumed without its statistics, the model would see raw observations
                raise CheckpointError(
                    f"{directory / 'vecnormalize.pkl'} (the observation normaliser) is missing from the checkpoint; "
                    f"delete {directory} to train the run again from the start"
                )
            # Loading a .pkl or .zip runs the code it holds: resume only runs you made or trust.
            if (directory / "vecnormalize.pkl").exists():
                training_env, statistics = vec_env, directory / "vecnormalize.pkl"
                vec_env = load_part(statistics, lambda: VecNormalize.load(str(statistics), training_env))
            loaded_env = vec_env
            model = load_part(checkpoint, lambda: algorithm.load(checkpoint, env=loaded_env, device=config.device))
            if (directory / "replay_buffer.pkl").exists():
                load_part(directory / "replay_buffer.pkl", lambda: model.load_replay_buffer(directory / "replay_buffer.pkl"))
            elif getattr(model, "replay_buffer", None) is not None and state["num_timesteps"] > 0:
                raise CheckpointError(
                    f"{directory / 'replay_buffer.pkl'} is missing from the checkpoint of an off-policy run; delete "
                    f"{directory} to train the run again from the start"
                )
            self.evaluations = state["evaluations"]
            self.best_score = state["best_score"]
            self.gradient_seconds = float(state.get("gradient_seconds", 0.0))
            self.train_seconds_before = self._recorded_train_seconds(state)
        else:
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
                # Before RL, on the run's clock: its cost counts in the wall-clock budget.
                report = self.guided.pretrain(model)
                atomic_write_text(self.run_dir / "guided.json", json.dumps(report, indent=2, default=float))
                if self.guided.pretrains:  # the pretrained policy's score starts the learning curve (and may be the best)
                    from stable_baselines3.common.logger import Logger

                    self.record_evaluation(model, Logger(folder=None, output_formats=[]))
                self.save_checkpoint(model)  # an interruption from here on keeps the pretrained policy
        # From here to the last checkpoint an interruption leaves a checkpoint: the run folder has its
        # config.json, and Ctrl-C can land in the setup before learn() or in the final evaluation after it.
        try:
            callbacks, remaining = self._learning_setup(model, vec_env)
            if remaining > 0:
                model.learn(
                    total_timesteps=remaining,
                    callback=CallbackList(callbacks),
                    progress_bar=config.progress_bar,
                    reset_num_timesteps=not resume,
                    tb_log_name="run",
                )
            self.record_evaluation(model, model.logger, final=True)  # a resumed run evaluates again
        except KeyboardInterrupt:
            self.save_checkpoint(model)
            vec_env.close()
            raise TrainingInterrupted(
                f"interrupted: checkpoint saved at {self.checkpoint_dir}; continue with ejgym train --resume {self.run_dir}"
            ) from None
        self.save_checkpoint(model)
        atomic_save(self.run_dir / "final_model.zip", model.save)
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            atomic_save(self.run_dir / "final_vecnormalize.pkl", lambda path: normalizer.save(str(path)))
        if config.search is not None and not (self.run_dir / "search.json").exists():
            try:
                self.search_best_model(algorithm)
            except KeyboardInterrupt:
                vec_env.close()
                raise TrainingInterrupted(
                    f"interrupted during the output-layer search: best_model.zip is RL's best; continue with "
                    f"ejgym train --resume {self.run_dir}"
                ) from None
        summary = {
            "timesteps": int(model.num_timesteps),
            "train_seconds": self.train_seconds(),
            "stopped_by": self.stopped_by,
            "gradient_seconds": self.gradient_seconds,
            "wall_clock_budget": config.wall_clock_budget,
            "evaluations": self.evaluations,
        }
        atomic_write_text(self.run_dir / "evaluations.json", json.dumps(summary, indent=2, default=float))
        vec_env.close()
        return self.run_dir

    def _learning_setup(self, model: Any, vec_env: Any) -> tuple[list[Any], int]:
        """The callbacks of :meth:`run`'s ``learn()`` and the steps left to train (0: nothing left)."""
        from stable_baselines3.common.callbacks import BaseCallback

        config = self.config
        trainer = self
        budget = self.rl_budget
        tolerance_schedule = self._tolerance_schedule()
        tells_progress = vec_env.has_attr("set_training_progress")

        class Periodic(BaseCallback):
            def __init__(self) -> None:
                super().__init__()
                self.next_eval = (model.num_timesteps // config.eval_freq + 1) * config.eval_freq if config.eval_freq else None
                self.next_checkpoint = (
                    (model.num_timesteps // config.checkpoint_freq + 1) * config.checkpoint_freq
                    if config.checkpoint_freq
                    else None
                )

            def _on_rollout_start(self) -> None:
                # the fraction of the run spent (the schedules' progress), for envs that follow it (EnergyWarmup)
                if tells_progress:
                    self.training_env.env_method("set_training_progress", 1.0 - float(self.model._current_progress_remaining))

            def _on_step(self) -> bool:
                if tolerance_schedule is not None and self.n_calls % 64 == 1:
                    self.training_env.env_method("set_tolerance", tolerance_schedule(self.num_timesteps))
                if self.next_eval is not None and self.num_timesteps >= self.next_eval:
                    self.next_eval += config.eval_freq
                    trainer.record_evaluation(self.model, self.logger)
                if self.next_checkpoint is not None and self.num_timesteps >= self.next_checkpoint:
                    self.next_checkpoint += config.checkpoint_freq
                    trainer.save_checkpoint(self.model)
                if budget is not None and trainer.train_seconds() >= budget:
                    trainer.stopped_by = "wall_clock"
                    return False
                return True

        remaining = self.timesteps - int(model.num_timesteps)
        if budget is not None and self.train_seconds() >= budget:
            remaining, self.stopped_by = 0, "wall_clock"  # resumed after the budget was spent
        callbacks: list[Any] = [Periodic()]
        guided_callback = self.guided.callback() if self.guided is not None else None
        if guided_callback is not None:
            callbacks.append(guided_callback)
        if remaining <= 0:
            # Nothing left to train (a finished run resumed): learn() would set up the logger. SB3's
            # configure(None, []) would create an empty SB3-<date> folder in the system's temp dir.
            from stable_baselines3.common.logger import Logger

            model.set_logger(Logger(folder=None, output_formats=[]))
        return callbacks, remaining

    def search_best_model(self, algorithm: type) -> dict[str, Any]:
        """The output-layer search on the best model, in what is left of the budget; a better model replaces it.

        The search scores candidates on the run's validation episodes, the ones that chose the best model,
        so its result is the best model's score or above; ``search.json`` records what it did.
        """
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        from agents.search import search_output_layer, validation_scorer

        best_path, statistics_path = self.run_dir / "best_model.zip", self.run_dir / "best_vecnormalize.pkl"
        model = load_part(best_path, lambda: algorithm.load(best_path, device=self.config.device))
        normalize = None
        if statistics_path.exists():
            holder = DummyVecEnv([lambda: gym.make(self.config.env_id, **self.env_kwargs)])
            normalizer = load_part(statistics_path, lambda: VecNormalize.load(str(statistics_path), holder))
            normalizer.training = False
            normalize = normalizer.normalize_obs
        env = make_evaluation_env(self.config.env_id, self.hyperparams, self.env_kwargs)
        score = validation_scorer(env, self.config.eval_episodes, VALIDATION_SEED + self.config.seed, normalize, self.scorer)
        seconds = max(0.0, float(self.config.wall_clock_budget or 0.0) - self.train_seconds())
        rng = np.random.default_rng(self.config.seed)
        report = search_output_layer(model, score, seconds, dict(self.config.search or {}), rng)
        if report["score"] > report["score_before"]:
            atomic_save(best_path, model.save)
            self.best_score = max(self.best_score, float(report["score"]))
            entry = self.evaluate(model, normalize)  # the searched model's validation episodes, recorded
            entry.update(final=False, search=True)
            self.evaluations.append(entry)
        report["train_seconds"] = self.train_seconds()
        atomic_write_text(self.run_dir / "search.json", json.dumps(report, indent=2, default=float))
        return report

    def train_seconds(self) -> float:
        """Wall-clock time of the run so far, over all its resumed parts."""
        return self.train_seconds_before + (time.time() - self._segment_started)

    def _recorded_train_seconds(self, state: dict[str, Any]) -> float:
        if "train_seconds" in state:
            return float(state["train_seconds"])
        # A checkpoint from before the wall-clock was recorded: the finished run's own record, else the
        # span from the run's creation to the checkpoint.
        record = self.run_dir / "evaluations.json"
        if record.exists():
            summary = json.loads(record.read_text())
            if summary.get("timesteps") == state["num_timesteps"] and "train_seconds" in summary:
                return float(summary["train_seconds"])
        created = datetime.fromisoformat(json.loads((self.run_dir / "config.json").read_text())["created"])
        return max(0.0, (self.checkpoint_dir / "state.json").stat().st_mtime - created.timestamp())

    def _tolerance_schedule(self) -> Callable[[int], float] | None:
        """Training tolerance as a function of the step count (``None``: no curriculum)."""
        curriculum = self.config.curriculum
        if curriculum is None:
            return None
        env = gym.make(self.config.env_id, **self.env_kwargs)
        if not hasattr(env.unwrapped, "set_tolerance"):
            raise ValueError(f"a tolerance curriculum needs the rest-to-rest task, not {self.config.env_id}")
        start = float(curriculum["tolerance_start"])
        end = float(curriculum.get("tolerance_end", float(np.max(env.unwrapped.task.tolerance))))
        span = float(curriculum.get("fraction", 0.5)) * self.timesteps

        def tolerance(step: int) -> float:
            progress = min(1.0, step / span)
            return start * (end / start) ** progress

        return tolerance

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


_DISPLAY = ("progress_bar", "verbose", "torch_threads", "device")
"""Settings of how a run is shown and where it computes, not of what it trains: a resumed run takes the caller's."""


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
        recorded = recorded_config(run_dir)
        defaults = TrainConfig(algo=config.algo, env_id=config.env_id)
        for name in (f.name for f in dataclasses.fields(TrainConfig)):
            if name in (*_DISPLAY, "timesteps", "algo", "env_id"):
                continue
            given, own = getattr(config, name), recorded.get(name, getattr(defaults, name))
            if given != getattr(defaults, name) and given != own:
                raise ValueError(
                    f"{name} {given!r} cannot change the resumed run in {run_dir} (it has {own!r}); "
                    "--resume takes the run's own settings"
                )
        display = {name: getattr(config, name) for name in _DISPLAY}
        config = TrainConfig(**{**recorded, **display, "timesteps": config.timesteps or recorded["timesteps"]})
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


def recorded_config(run_dir: str | Path) -> dict[str, Any]:
    """The :class:`TrainConfig` fields recorded in ``<run_dir>/config.json`` (``ValueError`` naming what is missing)."""
    path = Path(run_dir) / "config.json"
    if not Path(run_dir).is_dir():
        raise ValueError(f"--resume: no run folder at {run_dir}")
    try:
        recorded = json.loads(path.read_text())["config"]
    except FileNotFoundError:
        raise ValueError(f"--resume: {run_dir} is not a run folder (no config.json)") from None
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"--resume: {path} is damaged ({error}); it cannot be resumed") from None
    fields = {f.name for f in dataclasses.fields(TrainConfig)}
    if not isinstance(recorded, dict) or not {"algo", "env_id"} <= set(recorded):
        raise ValueError(f"--resume: {path} records no algo and env_id; it cannot be resumed")
    return {key: value for key, value in recorded.items() if key in fields}
