"""The benchmark protocols: solve every preset, train the agents, evaluate everything, write result files.

Every unit of work writes one JSON file under ``<results>/<protocol>/``; the report
(:mod:`experiments.report`) is built from those files alone. A unit whose file is complete and valid
(:mod:`experiments.result_files`) is not redone, so an interrupted sweep resumes where it stopped (a
training run with a checkpoint but no result resumes from its checkpoint), and the files can be
committed as they finish so that another machine picks up the rest.

- ``references/<env id>.json``: the optimum of a preset as its problem describes it
  (:meth:`agents.problems.Problem.reference`), sampled for the figures, and the evaluation of the
  problem's reference and baseline policies;
- ``references/<curve>.json``: a problem's optimal curve, e.g. ``fig6.json``, ``max |phi(T)|`` against
  ``T`` for both springs (seed 001, Fig. 6);
- ``references/errata__<problem>.json``: the errata of a problem's paper, computed by the solvers
  (:meth:`agents.problems.Problem.errata`: e.g. seed 000's "always three switchings" against a joint
  that needs five), for the report's "Errata of the papers";
- ``agents/<env id>__<algo>__<seed>.json``: one trained agent: its config, budget, wall-clock time,
  learning curve (score against the optimum) and final evaluation with its trajectory.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Callable, Iterable
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS, benchmarked
from agents.episode_sets import HELD_OUT_EPISODES, HELD_OUT_SEED
from agents.problems import PROBLEMS, problem_of, problem_of_id
from agents.problems.base import cached_optima
from experiments.processes import Interrupted, Task, WorkerError, commit_file, run_in_workers
from experiments.result_files import (
    ERRATA_PREFIX,
    is_complete,
    load_agent,
    load_curve,
    load_errata,
    load_evaluation,
    load_reference,
    read_json,
)

ALL_PRESETS = tuple(env_id for problem in PROBLEMS.values() for env_id in problem.presets)
"""Every registered problem's presets, in the registry's order."""


@dataclass(frozen=True)
class TrainingJob:
    """One agent to train and evaluate."""

    env_id: str
    algo: str
    seed: int
    timesteps: int | None
    """``None``: the budget of the YAML block (the agents issue's budgets)."""
    eval_freq: int
    eval_episodes: int = 1
    """Episodes of each evaluation during training (the validation episodes that choose the best model)."""
    overrides: tuple[tuple[str, Any], ...] = ()
    """Hyperparameters replacing those of the YAML block, as ``(key, value)`` pairs."""
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    """Env keyword arguments on top of the YAML block's (e.g. a disturbance to train under)."""
    test_episodes: int = 1
    """Episodes the best model is scored on after training (one suffices for a fixed preset: it is deterministic)."""
    test_seed: int = 0
    """Seed of the first of them: :data:`agents.evaluate.HELD_OUT_SEED` for a randomised family's held-out set."""
    tag: str = ""
    """Appended to the name when the same (env, algo, seed) is trained twice in one protocol (``'disturbed'``)."""
    wall_clock_budget: float | None = None
    """Seconds of wall-clock after which the run stops (``timesteps`` stays the cap): the same for every algorithm."""
    guided: tuple[tuple[str, Any], ...] = ()
    """A guided method (:mod:`agents.guided`) as ``(("method", NAME), (setting, value), ...)``; empty: pure RL."""
    search: tuple[tuple[str, Any], ...] = ()
    """The output-layer search after RL (:mod:`agents.search`, pure RL) as ``(setting, value)`` pairs, every
    setting given; empty: none."""

    @property
    def guided_method(self) -> str | None:
        """The name of the guided method, ``None`` for pure RL."""
        return dict(self.guided).get("method")

    @property
    def name(self) -> str:
        """``env__algo__seed`` (``__method``) (``__search``) (``__tag``): the result file's name and the run folder's."""
        parts = [self.env_id, self.algo, str(self.seed), self.guided_method or "", "search" if self.search else "", self.tag]
        return "__".join(part for part in parts if part)


@dataclass(frozen=True)
class EvaluationJob:
    """A policy scored on a set of episodes of one env: a reference policy, or a trained agent of the protocol."""

    name: str
    """The result file's name."""
    track: str
    """``'generalisation'`` (a randomised family's held-out set) or ``'robustness'`` (a preset under a disturbance)."""
    env_id: str
    env_kwargs: tuple[tuple[str, Any], ...]
    episodes: int
    seed: int
    """Seed of the first episode (the held-out seeds: no training or model selection sees them)."""
    policy: str | None = None
    """A reference or baseline policy of the env's problem; or ``None`` with ``agent``."""
    agent: str | None = None
    """The name of a :class:`TrainingJob` of the protocol whose best model is scored."""
    worst: int = 0
    """With ``agent``: replay that agent's ``worst`` lowest-scoring held-out episodes with their trajectories, beside
    the problem's first generalisation reference policy on the same episodes (the report's worst-episode figure)."""


@dataclass(frozen=True)
class Protocol:
    """What a benchmark trains and evaluates."""

    name: str
    training: tuple[TrainingJob, ...]
    curve_points: int
    """Final times of each problem's optimal curve (Fig. 6 of seed 001)."""
    presets: tuple[str, ...] = ALL_PRESETS
    curves: tuple[str, ...] = tuple(name for name, problem in PROBLEMS.items() if problem.curve_name is not None)
    """The problems whose optimal curve the protocol computes (default: every problem that has one)."""
    evaluations: tuple[EvaluationJob, ...] = ()
    """Policies scored on the tracks' episode sets, after the training."""
    errata: tuple[str, ...] | None = None
    """The problems whose errata the protocol computes (``None``: every problem with a preset in ``presets``)."""

    @property
    def errata_problems(self) -> tuple[str, ...]:
        """The problems whose errata files the protocol writes (those whose :meth:`Problem.errata` is not ``None``)."""
        if self.errata is not None:
            return self.errata
        return tuple(name for name, problem in PROBLEMS.items() if set(problem.presets) & set(self.presets))


FULL_WALL_CLOCK = 300.0
"""Seconds of wall-clock per agent in the full protocol, the same for every algorithm and guided method (issue 13)."""

QUICK_WALL_CLOCK = 90.0
"""Seconds of wall-clock per agent in the quick protocol (six agents, two at a time: under 10 minutes in all)."""

STEP_CAP = 50_000_000
"""The step cap of a wall-clock-budgeted agent: far beyond what minutes reach, so that the clock ends the run."""


def track_algorithms() -> tuple[str, ...]:
    """The algorithms the tracks train: the benchmarked ones that are also ``on_tracks`` (:mod:`agents.algorithms`)."""
    return tuple(spec.name for spec in benchmarked() if spec.on_tracks)


def preset_algorithms() -> tuple[str, ...]:
    """The algorithms trained on the fixed presets: every benchmarked one (PPO, SAC and the tuned TQC or CrossQ)."""
    return tuple(spec.name for spec in benchmarked())


def budgeted(env_id: str, algo: str, seed: int, wall_clock: float | None, **fields: Any) -> TrainingJob:
    """An agent with a wall-clock budget (``None``: the step budget of its YAML block)."""
    spec = ALGORITHMS[algo]
    timesteps = STEP_CAP if wall_clock is not None else None
    return TrainingJob(env_id, algo, seed, timesteps, spec.eval_freq, wall_clock_budget=wall_clock, **fields)


def track_jobs(
    episodes: dict[str, int], train: bool, wall_clock: float | None = None
) -> tuple[tuple[TrainingJob, ...], tuple[EvaluationJob, ...]]:
    """The generalisation and robustness tracks of every problem (issue 11).

    Generalisation: each randomised family of a problem, its reference policies on its held-out set
    of ``episodes["generalisation"]`` episodes and, with ``train``, agents trained on the family
    (3 seeds of each of :func:`track_algorithms`, the best model chosen on validation episodes), with
    their worst held-out episodes replayed. Robustness: each problem's quick presets under its default
    disturbance: the open-loop and the feedback optimum, the agents trained without the disturbance and,
    with ``train``, agents trained under it. ``wall_clock``: the agents' budget (``None``: their YAML steps).
    """
    training: list[TrainingJob] = []
    evaluations: list[EvaluationJob] = []
    held_out = episodes["generalisation"]
    for problem in PROBLEMS.values():
        for family in problem.families:
            for policy in problem.track_policies["generalisation"]:
                evaluations.append(
                    EvaluationJob(f"{family}__{policy}", "generalisation", family, (), held_out, HELD_OUT_SEED, policy=policy)
                )
            if train:
                for algo in track_algorithms():
                    for seed in (0, 1, 2):
                        job = budgeted(family, algo, seed, wall_clock, eval_episodes=10)
                        training.append(replace(job, test_episodes=held_out, test_seed=HELD_OUT_SEED))
                        evaluations.append(
                            EvaluationJob(
                                f"{job.name}__worst", "generalisation", family, (), 3, HELD_OUT_SEED, agent=job.name, worst=3
                            )
                        )
        if not problem.disturbance:
            continue
        disturbed = tuple(sorted(problem.disturbance.items()))
        count = episodes["robustness"]
        for env_id in problem.quick_presets:
            for policy in problem.track_policies["robustness"]:
                evaluations.append(
                    EvaluationJob(
                        f"{env_id}__{policy}__disturbed", "robustness", env_id, disturbed, count, HELD_OUT_SEED, policy
                    )
                )
            seeds = (0, 1, 2) if train else (0,)
            for algo in track_algorithms():
                for seed in seeds:
                    agent = budgeted(env_id, algo, seed, wall_clock).name
                    evaluations.append(
                        EvaluationJob(
                            f"{agent}__disturbed", "robustness", env_id, disturbed, count, HELD_OUT_SEED, agent=agent
                        )
                    )
                    if train:
                        job = budgeted(env_id, algo, seed, wall_clock, eval_episodes=5, env_kwargs=disturbed)
                        training.append(replace(job, test_episodes=count, test_seed=HELD_OUT_SEED, tag="disturbed"))
    return tuple(training), tuple(evaluations)


def guided_jobs(wall_clock: float | None, seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[TrainingJob, ...]:
    """Each fixed preset's guided agents, 3 seeds.

    The problem names the method, its settings and the fine-tuning's hyperparameters
    (:attr:`Problem.guided_training`, :attr:`Problem.guided_settings`, :attr:`Problem.guided_hyperparameters`),
    with a preset's own on top (:attr:`Problem.guided_preset_settings`, :attr:`Problem.guided_preset_hyperparameters`).
    """
    jobs = []
    for problem in PROBLEMS.values():
        algo, method = problem.guided_training
        for field_name in ("guided_preset_settings", "guided_preset_hyperparameters"):
            unknown = sorted(set(getattr(problem, field_name)) - set(problem.presets))
            if unknown:
                raise ValueError(
                    f"{type(problem).__name__}.{field_name} names {', '.join(unknown)}, not among its presets "
                    f"({', '.join(problem.presets)})"
                )
        for env_id in problem.presets:
            settings = {**problem.guided_settings, **problem.guided_preset_settings.get(env_id, {})}
            guided = (("method", method), *sorted(settings.items()))
            hyperparameters = {**problem.guided_hyperparameters, **problem.guided_preset_hyperparameters.get(env_id, {})}
            overrides = tuple(sorted(hyperparameters.items()))
            for seed in seeds:
                jobs.append(budgeted(env_id, algo, seed, wall_clock, guided=guided, overrides=overrides))
    return tuple(jobs)


def search_jobs(wall_clock: float, seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[TrainingJob, ...]:
    """PPO followed by the output-layer search (pure RL) on the problems' searched presets, 3 seeds.

    :attr:`Problem.searched_presets` names them; :mod:`agents.search` is the search. Each unit gets the
    same wall-clock budget as every agent, RL and the search within it. The job holds every setting of
    the search (its defaults and the problem's), so that a changed default trains the unit again.
    """
    from agents.search import SEARCH_ALGORITHM, check_search

    jobs = []
    for problem in PROBLEMS.values():
        unknown = sorted(set(problem.searched_presets) - set(problem.presets))
        if unknown:
            raise ValueError(
                f"{type(problem).__name__}.searched_presets names {', '.join(unknown)}, not among its presets "
                f"({', '.join(problem.presets)})"
            )
        if not problem.searched_presets:
            continue
        settings = tuple(sorted(check_search(dict(problem.search_settings)).items()))
        for env_id in problem.searched_presets:
            for seed in seeds:
                jobs.append(budgeted(env_id, SEARCH_ALGORITHM, seed, wall_clock, search=settings))
    return tuple(jobs)


def quick_protocol() -> Protocol:
    """The README's main job: every preset solved; each problem's quick presets x the benchmarked algorithms, small."""
    # Every agent gets the same wall-clock, two at a time.
    jobs = tuple(
        budgeted(env_id, spec.name, 0, QUICK_WALL_CLOCK)
        for problem in PROBLEMS.values()
        for env_id in problem.quick_presets
        for spec in benchmarked()
        if spec.in_quick
    )
    # A slice of the tracks: the references on a few held-out and disturbed episodes, the quick agents disturbed.
    _, evaluations = track_jobs({"generalisation": 10, "robustness": 2}, train=False)
    return Protocol("quick", jobs, curve_points=100, evaluations=evaluations)


def full_protocol() -> Protocol:
    """Every preset x the benchmarked algorithms x 3 seeds, the searched PPO rows, the guided ones, the tracks.

    PPO with the output-layer search on each problem's searched presets (:func:`search_jobs`), a guided method
    per preset (:func:`guided_jobs`), 5 min per agent. Every agent, pure RL or guided, on a preset or on a
    track, gets the same wall-clock budget (:data:`FULL_WALL_CLOCK`); with ``--jobs 2`` on two cores, about
    7.5 hours in all.
    """
    algos = preset_algorithms()
    seeds = (0, 1, 2)
    jobs = tuple(budgeted(env_id, algo, seed, FULL_WALL_CLOCK) for env_id in ALL_PRESETS for algo in algos for seed in seeds)
    tracks, evaluations = track_jobs({"generalisation": HELD_OUT_EPISODES, "robustness": 20}, True, FULL_WALL_CLOCK)
    searched = search_jobs(FULL_WALL_CLOCK)
    return Protocol("full", jobs + searched + guided_jobs(FULL_WALL_CLOCK) + tracks, curve_points=200, evaluations=evaluations)


def smoke_protocol() -> Protocol:
    """For the fault tests: two 64-step PPO units with tiny networks on the cheapest preset, no Fig. 6 curve, no errata."""
    tiny = (("n_envs", 2), ("n_steps", 16), ("batch_size", 16), ("policy_kwargs", "dict(net_arch=[8])"))
    jobs = tuple(TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", seed, 64, 32, overrides=tiny) for seed in (0, 1))
    return Protocol("smoke", jobs, curve_points=0, presets=("VSAEnergyPumpingLinearT2-v0",), curves=(), errata=())


PROTOCOLS: dict[str, Callable[[], Protocol]] = {"quick": quick_protocol, "full": full_protocol, "smoke": smoke_protocol}


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` atomically (a half-written file must not count as a finished unit)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial")
    partial.write_text(json.dumps(data, indent=1, default=_json_default))
    os.replace(partial, path)


def _json_default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return list(value)
    return str(value)


# ---------------------------------------------------------------------- references
def reference_result(env_id: str) -> dict[str, Any]:
    """The optimum of one preset (one solve, sampled for the figures) and its problem's policies scored."""
    import gymnasium as gym

    import envs  # noqa: F401
    from agents.evaluate import evaluate_named_policy

    started = time.perf_counter()
    env = gym.make(env_id)
    problem = problem_of(env)
    result: dict[str, Any] = {"env_id": env_id, "kind": problem.name, **problem.reference(env)}
    env.close()
    result["optimum_inputs"] = reference_identity(env_id)["optimum_inputs"]
    # The policies' episodes are the preset's nominal one: they reuse the optimum solved above (cached).
    result["policies"] = {
        name: evaluate_named_policy(name, env_id, record_trajectory=True).as_dict()
        for name, spec in problem.policies.items()
        if spec.in_references
    }
    result["seconds"] = time.perf_counter() - started
    return result


def reference_identity(env_id: str) -> dict[str, Any]:
    """What a preset's reference file is about: its id, its problem, its step and the inputs of its optimum.

    ``optimum_inputs`` is the problem's description of the nominal episode (:meth:`Problem.episode`: the joint,
    horizon, initial state, objective or target, step), as text: all the optimum depends on.
    """
    import gymnasium as gym

    import envs  # noqa: F401

    env = gym.make(env_id)
    try:
        problem = problem_of(env)
        identity: dict[str, Any] = {"env_id": env_id, "kind": problem.name}
        task = getattr(env.unwrapped, "task", None)
        if isinstance(getattr(task, "dt", None), float | int):
            identity["dt"] = task.dt
        identity["optimum_inputs"] = repr(problem.episode(env))
        return identity
    finally:
        env.close()


def _evaluation_identity(job: EvaluationJob, record: dict[str, Any]) -> dict[str, Any]:
    """What a track evaluation's file must be about: its job, env, track and policy.

    The job as ``record`` (the file) holds it, with each field the file lacks (one added to
    :class:`EvaluationJob` after it was written) counted as that field's default.
    """
    expected = json.loads(json.dumps(asdict(job), default=_json_default))
    defaults = {item.name: item.default for item in fields(EvaluationJob) if item.default is not MISSING}
    recorded = record.get("job")
    if isinstance(recorded, dict) and all(recorded.get(key, defaults.get(key)) == value for key, value in expected.items()):
        expected = recorded  # the same job, written with fewer fields
    return {"job": expected, "env_id": job.env_id, "track": job.track, "policy": job.policy or job.agent}


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def curve_result(problem_name: str, points: int) -> dict[str, Any]:
    """The optimal curve of one problem (e.g. Fig. 6 of seed 001) on ``points`` final times."""
    return PROBLEMS[problem_name].curve(points)


def errata_result(problem_name: str) -> dict[str, Any] | None:
    """The errata of one problem's paper with their evidence (``None``: the problem states none)."""
    started = time.perf_counter()
    errata = PROBLEMS[problem_name].errata()
    if errata is None:
        return None
    return {"problem": problem_name, "title": PROBLEMS[problem_name].title, **errata, "seconds": time.perf_counter() - started}


# ---------------------------------------------------------------------- agents
def training_result(job: TrainingJob, runs_dir: str, log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Train (or resume) one agent, evaluate its best model, and return the result record.

    A run folder with a checkpoint resumes from it. A checkpoint that is damaged or partial (a part missing
    or cut short, no normaliser for a run that normalises) cannot be resumed: the unit starts again from
    scratch, with one warning through ``log`` naming what was wrong (its folder is kept under ``.stale/``).
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from agents.checkpoint import CheckpointError, atomic_write_text, checkpoint_problem, checkpoint_ready
    from agents.evaluate import evaluate_model
    from agents.train import TrainConfig, Trainer
    from experiments.machine import machine_info, speed_probe

    machine = machine_info(speed=speed_probe())  # what the wall-clock budget buys on this machine, now

    config = TrainConfig(
        algo=job.algo,
        env_id=job.env_id,
        seed=job.seed,
        timesteps=job.timesteps,
        out=runs_dir,
        run_name=job.name,
        eval_freq=job.eval_freq,
        eval_episodes=job.eval_episodes,
        overrides=dict(job.overrides),
        env_kwargs=dict(job.env_kwargs),
        progress_bar=False,
        torch_threads=1,
        wall_clock_budget=job.wall_clock_budget,
        guided=dict(job.guided) or None,
        search=dict(job.search) or None,
    )
    say = log if log is not None else (lambda message: print(message, flush=True))
    run_dir = Path(runs_dir) / job.name
    identity = job_identity(job)
    if run_dir.exists() and _recorded_identity(run_dir) != identity:
        # another job's run (an older budget, YAML block or guided setting): its checkpoint must not be resumed
        _set_aside(run_dir, job)
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run_dir / "job.json", json.dumps(identity, indent=1))
    trainer = Trainer(config, run_dir=run_dir)
    checkpoint = run_dir / "checkpoint"
    resume = checkpoint_ready(checkpoint) or (checkpoint / "state.json").exists()
    if resume:
        from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

        from agents.algorithms import algorithm as algorithm_spec

        off_policy = issubclass(algorithm_spec(job.algo).load_class(), OffPolicyAlgorithm)
        problem = checkpoint_problem(checkpoint, trainer.hyperparams.normalize is not None, off_policy)
        if problem is not None:
            trainer, resume = _start_again(job, config, run_dir, identity, problem, say), False
    try:
        trainer.run(resume=resume)
    except CheckpointError as error:  # damaged in a way only loading it shows (a pickle cut inside)
        if not resume:
            raise
        _start_again(job, config, run_dir, identity, str(error).split(";")[0], say).run(resume=False)
    summary = json.loads((run_dir / "evaluations.json").read_text())
    evaluation = evaluate_model(
        run_dir / "best_model.zip", episodes=job.test_episodes, seed=job.test_seed, record_trajectory=job.test_episodes <= 10
    )
    record = json.loads((run_dir / "config.json").read_text())
    return {
        "job": asdict(job),
        "env_id": job.env_id,
        "algo": job.algo,
        "seed": job.seed,
        "timesteps": summary["timesteps"],
        "train_seconds": summary["train_seconds"],  # over all parts of a resumed run
        "stopped_by": summary.get("stopped_by", "timesteps"),
        "gradient_seconds": summary.get("gradient_seconds"),
        "wall_clock_budget": job.wall_clock_budget,
        "kind": "guided" if job.guided else "agent",
        "guided": json.loads((run_dir / "guided.json").read_text()) if (run_dir / "guided.json").exists() else None,
        "guided_settings": current_guided_settings(job),
        "search": json.loads((run_dir / "search.json").read_text()) if (run_dir / "search.json").exists() else None,
        "learning_curve": summary["evaluations"],
        "evaluation": evaluation.as_dict(),
        "config": record,
        "run_dir": str(run_dir),
        "machine": machine,
    }


def _set_aside(run_dir: Path, job: TrainingJob) -> Path:
    """Move a run folder that must not be resumed to ``<runs>/.stale/`` (kept, not deleted: it may be inspected)."""
    stale = run_dir.parent / ".stale" / f"{job.name}-{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}"
    stale.parent.mkdir(parents=True, exist_ok=True)
    run_dir.rename(stale)
    return stale


def _start_again(
    job: TrainingJob, config: Any, run_dir: Path, identity: dict[str, Any], problem: str, log: Callable[[str], None]
) -> Any:
    """A fresh run folder for ``job`` after its checkpoint was found unusable; one warning names what was wrong."""
    from agents.checkpoint import atomic_write_text
    from agents.train import Trainer

    stale = _set_aside(run_dir, job)
    log(
        f"warning: {job.name}: its checkpoint cannot be resumed ({problem}); the unit starts again from scratch "
        f"(the old run folder is kept as {stale})"
    )
    run_dir.mkdir(parents=True)
    atomic_write_text(run_dir / "job.json", json.dumps(identity, indent=1))
    return Trainer(config, run_dir=run_dir)


def job_identity(job: TrainingJob) -> dict[str, Any]:
    """What a run folder must have been started for to be resumed by ``job``.

    Its fields, its YAML block and its guided method's effective settings.
    """
    return json.loads(
        json.dumps(
            {
                "job": asdict(job),
                "hyperparams": current_hyperparameters(job),
                "guided_settings": current_guided_settings(job),
            },
            default=_json_default,
        )
    )


def _recorded_identity(run_dir: Path) -> Any:
    try:
        return json.loads((run_dir / "job.json").read_text())
    except (OSError, ValueError):
        return None  # a run from before job.json was written, or a damaged one: not resumed


def current_guided_settings(job: TrainingJob) -> dict[str, Any] | None:
    """The settings ``job``'s guided method would train with now (its defaults and the job's), JSON-ready; ``None``: pure RL.

    Recorded with each guided agent: a changed default of the method (a new setting, another value)
    makes the benchmark train the unit again, as a changed YAML block does.
    """
    if not job.guided:
        return None
    from agents.guided import GUIDED

    settings = dict(job.guided)
    method = GUIDED[settings.pop("method")].load_class()
    return json.loads(json.dumps({**method.settings_defaults, **settings}, default=str))


def current_hyperparameters(job: TrainingJob) -> dict[str, Any]:
    """The hyperparameters ``job`` would train with now (its YAML block and overrides), as ``config.json`` records them."""
    from agents.hyperparams import load_hyperparams

    block = load_hyperparams(job.algo, job.env_id)
    block.update(dict(job.overrides))
    recorded = {key: repr(value) if callable(value) else value for key, value in block.items()}
    return json.loads(json.dumps(recorded, default=str))


def _remote_training(job: TrainingJob, runs_dir: str) -> dict[str, Any]:
    return training_result(job, runs_dir)


def worst_episodes_result(job: EvaluationJob, runs_dir: str, agent: dict[str, Any]) -> dict[str, Any]:
    """The agent's ``job.worst`` lowest-scoring held-out episodes replayed with trajectories, and the optimum's.

    ``agent`` is the agent's result file (its per-episode scores). Each episode is replayed by its seed
    (the policy is deterministic and the episode is drawn from the seed, so it is the scored episode);
    the reference policy, the first of the problem's generalisation track, runs the same seeds.
    """
    from agents.evaluate import evaluate_model, evaluate_named_policy

    started = time.perf_counter()
    episodes = sorted(agent["evaluation"]["episodes"], key=lambda episode: episode["score"])[: job.worst]
    seeds = [int(episode["seed"]) for episode in episodes]
    model = Path(runs_dir) / str(job.agent) / "best_model.zip"
    kwargs = dict(job.env_kwargs)
    policy = problem_of_id(job.env_id, kwargs).track_policies["generalisation"][0]
    replays, optima = [], []
    for seed in seeds:
        replay = evaluate_model(model, 1, seed, env_id=job.env_id, env_kwargs=kwargs, record_trajectory=True).as_dict()
        optimum = evaluate_named_policy(policy, job.env_id, kwargs, 1, seed, record_trajectory=True)
        replays.append(replay)
        optima.append(optimum.as_dict())
    evaluation = dict(replays[0])
    evaluation["episodes"] = [episode for replay in replays for episode in replay["episodes"]]
    return {
        "job": asdict(job),
        "track": job.track,
        "env_id": job.env_id,
        "policy": str(job.agent),
        "kind": "worst",
        "algo": agent["algo"],
        "decision_period": int(agent["config"].get("decision_period", 1)),
        "reference_policy": policy,
        "evaluation": evaluation,
        "optimum": [episode for optimum in optima for episode in optimum["episodes"]],
        "seconds": time.perf_counter() - started,
    }


def evaluation_result(job: EvaluationJob, runs_dir: str) -> dict[str, Any]:
    """Score a reference policy or a trained agent on the job's episodes (each against its own optimum)."""
    from agents.evaluate import evaluate_model, evaluate_named_policy

    kwargs = dict(job.env_kwargs)
    started = time.perf_counter()
    if job.policy is not None:
        evaluation = evaluate_named_policy(job.policy, job.env_id, kwargs, episodes=job.episodes, seed=job.seed)
    else:
        model = Path(runs_dir) / str(job.agent) / "best_model.zip"
        evaluation = evaluate_model(model, episodes=job.episodes, seed=job.seed, env_id=job.env_id, env_kwargs=kwargs)
    return {
        "job": asdict(job),
        "track": job.track,
        "env_id": job.env_id,
        "policy": job.policy or job.agent,
        "kind": "agent" if job.policy is None else "policy",
        "evaluation": evaluation.as_dict(),
        "seconds": time.perf_counter() - started,
    }


# ---------------------------------------------------------------------- the sweep
@dataclass
class BenchmarkRun:
    """Drive one protocol: which units are done, run the rest (in parallel), optionally commit the files."""

    protocol: Protocol
    results_dir: Path
    runs_dir: Path
    jobs: int = 1
    ray_address: str | None = None
    commit: bool = False
    log: Callable[[str], None] = print
    done: list[str] = field(default_factory=list)
    warned: set[str] = field(default_factory=set)

    @property
    def folder(self) -> Path:
        """``<results>/<protocol>/``."""
        return self.results_dir / self.protocol.name

    def reference_path(self, env_id: str) -> Path:
        """Result file of one preset's optimum and reference policies."""
        return self.folder / "references" / f"{env_id}.json"

    def errata_path(self, problem_name: str) -> Path:
        """Result file of one problem's errata."""
        return self.folder / "references" / f"{ERRATA_PREFIX}{problem_name}.json"

    def agent_path(self, job: TrainingJob) -> Path:
        """Result file of one trained agent."""
        return self.folder / "agents" / f"{job.name}.json"

    def evaluation_path(self, job: EvaluationJob) -> Path:
        """Result file of one track evaluation."""
        return self.folder / "evaluations" / f"{job.name}.json"

    def pending_evaluations(self) -> list[EvaluationJob]:
        """The track evaluations without a result file of their job (an agent's waits for its training)."""
        return [
            job
            for job in self.protocol.evaluations
            if not self._complete(self.evaluation_path(job), load_evaluation)
            or not self._about(self.evaluation_path(job), _evaluation_identity(job, read_json(self.evaluation_path(job))))
        ]

    def pending_references(self) -> list[str]:
        """The presets without a reference file about them (the preset's id, problem, step and optimum's inputs)."""
        return [
            env_id
            for env_id in self.protocol.presets
            if not self._complete(self.reference_path(env_id), load_reference)
            or not self._about(self.reference_path(env_id), reference_identity(env_id), optional=("optimum_inputs",))
        ]

    def _about(self, path: Path, expected: dict[str, Any], optional: tuple[str, ...] = ()) -> bool:
        """Whether the valid result file ``path`` is about what its name says: each of ``expected``'s fields as recorded.

        A file of another unit copied or renamed onto this one (``references/X-T2.json`` holding the T4 preset)
        is redone, with one warning naming it and what differs. A key of ``optional`` a file lacks (one written
        before it was recorded) is not compared.
        """
        record = json.loads(path.read_text())
        for key, value in expected.items():
            if key not in record and key in optional:
                continue
            if record.get(key) != value:
                if str(path) not in self.warned:
                    self.warned.add(str(path))
                    self.log(
                        f"warning: {path} is not the result of its unit ({key} is {_short(record.get(key))}, "
                        f"expected {_short(value)}); its unit is redone"
                    )
                return False
        return True

    def run_evaluations(self) -> None:
        """Score the tracks' policies (in this process: reference policies and trained models, no training)."""
        pending = self.pending_evaluations()
        if not pending:
            return
        runs_dir = self.runs_dir / self.protocol.name
        self.log(
            f"{len(self.protocol.evaluations) - len(pending)} of {len(self.protocol.evaluations)} track evaluations finished"
        )
        for job in pending:
            if job.agent is not None and not (runs_dir / job.agent / "best_model.zip").exists():
                self.log(f"skipped: {job.name} (no trained model {job.agent} in {runs_dir})")
                continue
            if job.worst:
                agent_file = self.folder / "agents" / f"{job.agent}.json"
                if not self._complete(agent_file, load_agent):
                    self.log(f"skipped: {job.name} (no result file {agent_file})")
                    continue
                result = worst_episodes_result(job, str(runs_dir), load_agent(agent_file))
            else:
                result = evaluation_result(job, str(runs_dir))
            self._finished(self.evaluation_path(job), result, job.name)

    def pending_training(self) -> list[TrainingJob]:
        """The training jobs without a result file, or whose file was trained under another job (redone)."""
        return [
            job
            for job in self.protocol.training
            if not self._complete(self.agent_path(job), load_agent)
            or not self._about(self.agent_path(job), {"env_id": job.env_id, "algo": job.algo, "seed": job.seed})
            or not self._same_job(self.agent_path(job), job)
        ]

    def _same_job(self, path: Path, job: TrainingJob) -> bool:
        """Whether the agent in ``path`` was trained under ``job`` (a field its file lacks counts as its default).

        A protocol that changes a unit's budget or settings keeps its name: the unit is trained again rather
        than its old file standing for the new job.
        """
        record = json.loads(path.read_text())
        recorded = record.get("job", {})
        expected = json.loads(json.dumps(asdict(job), default=_json_default))
        defaults = json.loads(json.dumps(asdict(TrainingJob(job.env_id, job.algo, job.seed, None, 0)), default=_json_default))
        differing = [key for key, value in expected.items() if recorded.get(key, defaults[key]) != value]
        if record.get("config", {}).get("hyperparams") != current_hyperparameters(job):
            differing.append("hyperparameters (the YAML block)")
        if record.get("guided_settings") != current_guided_settings(job):
            differing.append("the guided method's settings")
        if differing and str(path) not in self.warned:
            self.warned.add(str(path))
            self.log(f"redone: {path.name} was trained under another job ({', '.join(differing)} differ)")
        return not differing

    def _complete(self, path: Path, loader: Callable[[Path], Any]) -> bool:
        """Whether ``path`` is a valid result file; a damaged one is redone, with one warning naming it."""
        complete, problem = is_complete(path, loader)
        if problem is not None and str(path) not in self.warned:
            self.warned.add(str(path))
            self.log(f"warning: {problem}; its unit is redone")
        return complete

    def _finished(self, path: Path, data: Any, label: str) -> None:
        write_json(path, data)
        self.done.append(str(path))
        finished = len(self.protocol.training) - len(self.pending_training())
        self.log(f"done: {label} -> {path} ({finished}/{len(self.protocol.training)} agents finished)")
        if self.commit:
            self._commit(path, f"benchmark {self.protocol.name}: {label}")

    def _trained(self, job: TrainingJob, result: dict[str, Any]) -> None:
        """Write a trained agent's file; the evaluations of the agent it replaces are stale: removed, to be redone."""
        stale = [
            self.evaluation_path(evaluation)
            for evaluation in self.protocol.evaluations
            if evaluation.agent == job.name and self.evaluation_path(evaluation).exists()
        ]
        for path in stale:
            path.unlink()
            self.log(f"removed: {path.name} (an evaluation of the agent {job.name} trained before)")
            if self.commit:
                tracked = subprocess.run(["git", "ls-files", "--error-unmatch", "--", str(path)], capture_output=True)
                if tracked.returncode == 0:
                    subprocess.run(["git", "rm", "-q", "--cached", "--", str(path)], capture_output=True)
                    message = f"benchmark {self.protocol.name}: {path.stem} is stale (its agent was trained again)"
                    subprocess.run(["git", "commit", "-q", "-m", message, "--", str(path)], capture_output=True)
        self._finished(self.agent_path(job), result, job.name)

    def _commit(self, path: Path, message: str) -> None:
        """Commit one file and only it (:func:`experiments.processes.commit_file`); a failure is only logged."""
        if not commit_file(path, message):
            self.log(f"warning: could not commit {path}; it stays in the work tree")

    def run_references(self) -> None:
        """Solve and evaluate every preset, the curves of their problems and their papers' errata (cheap, in this process)."""
        for env_id in self.pending_references():
            self._finished(self.reference_path(env_id), reference_result(env_id), f"optimum of {env_id}")
        for name in self.protocol.curves:
            path = self.folder / "references" / f"{PROBLEMS[name].curve_name}.json"
            if not self._complete(path, load_curve):
                self._finished(path, curve_result(name, self.protocol.curve_points), f"{path.stem} curve of {name}")
        for name in self.protocol.errata_problems:
            path = self.errata_path(name)
            if not self._complete(path, load_errata) or not self._about(path, {"problem": name}):
                errata = errata_result(name)
                if errata is not None:
                    self._finished(path, errata, f"errata of {name}")

    def run_training(self) -> None:
        """Train every pending agent, ``jobs`` at a time (processes, or Ray tasks with ``ray_address``)."""
        pending = self.pending_training()
        total = len(self.protocol.training)
        self.log(f"{total - len(pending)} of {total} training runs already finished; {len(pending)} to go")
        if not pending:
            return
        runs_dir = str(self.runs_dir / self.protocol.name)
        if self.ray_address is not None:
            self._run_on_ray(pending, runs_dir)
            return
        if self.jobs <= 1:
            for job in pending:
                self.log(f"training {job.name} (budget {job.timesteps or 'of the YAML'}) ...")
                try:
                    result = training_result(job, runs_dir)  # its warnings go to stdout, as a worker's do
                except KeyboardInterrupt as interrupt:
                    raise Interrupted(
                        f"interrupted: {job.name} saved its checkpoint; run the same command again to continue",
                        getattr(interrupt, "signum", 2),
                    ) from None
                self._trained(job, result)
            return
        # Each unit in a fresh spawned process that dies with this one and stops on Ctrl-C (experiments.processes).
        jobs, optima = {job.name: job for job in pending}, cached_optima()  # one solve per preset per benchmark
        run_in_workers(
            [Task(job.name, _worker_training, (job, runs_dir, optima)) for job in pending],
            self.jobs,
            on_result=lambda name, result: self._trained(jobs[name], result),
            on_start=lambda name, pid: self.log(f"training {name} in worker pid {pid} ..."),
        )

    def connect_ray(self) -> Any:
        """Connect to the Ray cluster at ``ray_address`` (``'local'``: start one here); a ``ValueError`` if none answers.

        Called before anything is written, so that a bad ``--ray-address`` leaves no folder behind.
        """
        return connect_ray(str(self.ray_address), self.jobs)

    def _run_on_ray(self, pending: Iterable[TrainingJob], runs_dir: str) -> None:
        """Each unit a Ray task; a lost worker or node is retried, resuming from the unit's checkpoint.

        Ray re-runs a task whose worker process or node died (``max_retries``, :data:`RAY_RETRIES`); the retry
        runs :func:`training_result` again, which resumes the unit from the checkpoint in its run folder (the
        run folders must be on a file system every node sees). A unit's file is written once, when its task
        returns. Ctrl-C (or ``SIGTERM``) cancels the tasks (each running unit saves its checkpoint, as on
        Ctrl-C of ``ejgym train``), keeps the results of those that finish within the grace period, and
        raises :class:`Interrupted`. A unit that still fails is reported after the others have finished.
        """
        import ray

        self.connect_ray()
        jobs = list(pending)
        runs_dir = str(Path(runs_dir).resolve())  # the workers do not run in this folder
        remote = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(_remote_training)
        futures = {remote.remote(job, runs_dir): job for job in jobs}
        remaining = list(futures)
        failures: list[str] = []
        try:
            while remaining:
                ready, remaining = ray.wait(remaining, num_returns=1, timeout=1.0)
                for future in ready:
                    self._collect_ray(ray, future, futures[future], failures)
        except KeyboardInterrupt as interrupt:
            saved = self._cancel_ray(ray, remaining, futures)
            raise Interrupted(
                f"interrupted: the Ray tasks were cancelled, {saved} finished units kept, the running units saved "
                "their checkpoints; run the same command again to continue",
                getattr(interrupt, "signum", 2),
            ) from None
        finally:
            ray.shutdown()
        if failures:
            raise WorkerError(failures[0] + (f" (and {len(failures) - 1} more units failed)" if len(failures) > 1 else ""))

    def _collect_ray(self, ray: Any, future: Any, job: TrainingJob, failures: list[str]) -> bool:
        """Write one finished task's result; a task that failed (after its retries) is noted in ``failures``."""
        from ray import exceptions

        try:
            result = ray.get(future)
        except exceptions.TaskCancelledError:
            return False
        except exceptions.RayTaskError as error:  # the unit raised (a refusal, a bug): its own message
            cause = error.as_instanceof_cause() if hasattr(error, "as_instanceof_cause") else error
            failures.append(f"{job.name} failed in its Ray task: {str(cause).strip().splitlines()[-1]}")
            return False
        except exceptions.RayError as error:  # its worker or node was lost more often than it is retried
            failures.append(f"{job.name}: its Ray worker was lost {RAY_RETRIES + 1} times ({type(error).__name__})")
            return False
        self._trained(job, result)
        return True

    def _cancel_ray(self, ray: Any, remaining: list[Any], futures: dict[Any, TrainingJob]) -> int:
        """Cancel the tasks not yet collected (a running unit gets a KeyboardInterrupt: it saves its checkpoint)."""
        import signal

        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the saving short
        try:
            for future in remaining:
                ray.cancel(future, force=False)
            saved, failures = 0, []
            deadline = time.monotonic() + RAY_GRACE_SECONDS
            while remaining and time.monotonic() < deadline:
                ready, remaining = ray.wait(remaining, num_returns=1, timeout=1.0)
                for future in ready:
                    saved += self._collect_ray(ray, future, futures[future], failures)
            for future in remaining:  # still running after the grace period
                ray.cancel(future, force=True)
            return saved
        finally:
            signal.signal(signal.SIGINT, previous)


RAY_RETRIES = 3
"""Times a Ray task is run again after its worker process or node died (Ray's ``max_retries``)."""

RAY_GRACE_SECONDS = 60.0
"""After Ctrl-C, how long the cancelled Ray tasks may take to save their checkpoints."""

RAY_CONNECT_SECONDS = 30.0
"""How long ``--ray-address`` may take to answer (Ray itself would wait for minutes)."""


def connect_ray(address: str, jobs: int) -> Any:
    """``ray.init`` of ``address`` (``'local'``: a cluster started here with ``jobs`` CPUs), bounded in time.

    A bad address is a ``ValueError`` naming ``--ray-address``: a host that does not resolve, a port nothing
    listens on, or no Ray answering within :data:`RAY_CONNECT_SECONDS`.
    """
    import socket
    import threading

    try:
        import ray
    except ImportError as error:
        raise ValueError('--ray-address needs Ray: pip install "elastic-joint-gym[cluster]"') from error
    if ray.is_initialized():
        return ray
    if address == "local":
        ray.init(num_cpus=max(1, jobs), include_dashboard=False, log_to_driver=False)
        return ray
    if address != "auto":
        target = address.removeprefix("ray://")
        host, _, port = target.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"--ray-address must be HOST:PORT (port 1-65535), 'auto' or 'local', got {address!r}")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=5.0):
                pass
        except OSError as error:
            raise ValueError(f"--ray-address {address}: no Ray cluster answers there ({error.strerror or error})") from None
    outcome: list[BaseException | None] = []

    def init() -> None:
        try:  # every node needs this package installed (pip install elastic-joint-gym)
            ray.init(address=address, log_to_driver=False)
            outcome.append(None)
        except BaseException as error:  # reported in the caller's thread
            outcome.append(error)

    thread = threading.Thread(target=init, name="ray-init", daemon=True)
    thread.start()
    thread.join(RAY_CONNECT_SECONDS)
    if not outcome:
        raise ValueError(f"--ray-address {address}: no Ray cluster answered within {RAY_CONNECT_SECONDS:g} s")
    if outcome[0] is not None:
        detail = str(outcome[0]).strip().splitlines()[0] if str(outcome[0]).strip() else type(outcome[0]).__name__
        raise ValueError(f"--ray-address {address}: cannot connect to a Ray cluster ({detail})")
    return ray


def _worker_training(job: TrainingJob, runs_dir: str, optima: dict[Any, Any]) -> dict[str, Any]:
    _worker_start(optima)
    return training_result(job, runs_dir)


def _worker_start(optima: dict[Any, Any]) -> None:
    """A worker: one thread, and the optima the main process solved (one solve per preset per benchmark)."""
    from agents.problems.base import seed_optima

    _one_thread()
    seed_optima(optima)


def _one_thread() -> None:
    # One torch (and BLAS) thread per job: two jobs on two cores must not oversubscribe them.
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)
