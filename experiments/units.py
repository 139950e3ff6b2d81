"""What one unit of the benchmark computes: a preset's reference, a curve, errata, a trained agent, an evaluation.

Each function returns the record its result file holds (:mod:`experiments.result_files`); the sweep
(:class:`experiments.orchestration.BenchmarkRun`) decides which units to run and writes the files.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import MISSING, asdict, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

import envs  # noqa: F401  (registers the env ids)
from agents.algorithms import algorithm as algorithm_spec
from agents.checkpoint import CheckpointError, atomic_write_text, checkpoint_problem, checkpoint_ready
from agents.episode_sets import TEST_EPISODES, TEST_SEED, VALIDATION_SEED
from agents.evaluate import Evaluation, evaluate_model, evaluate_named_policy, evaluate_shipped
from agents.guided import GUIDED
from agents.hyperparams import load_hyperparams
from agents.problems import PROBLEMS, problem_of, problem_of_id
from agents.problems.base import seed_optima
from agents.problems.records import EpisodeRecord
from agents.scoring import summarize_episodes
from agents.shipping import export_run
from agents.train import TrainConfig, Trainer
from envs.reset_options import NOMINAL_START
from experiments.benchmark import EvaluationJob, TrainingJob
from experiments.machine import machine_info, speed_probe
from experiments.result_files import json_default


# ---------------------------------------------------------------------- references
def reference_result(env_id: str, test_episodes: int = TEST_EPISODES) -> dict[str, Any]:
    """The optimum of one preset (one solve, sampled for the figures) and its problem's policies scored.

    The policies are scored on the paper's exact start (``policies``, with trajectories) and on the first
    ``test_episodes`` test episodes of the preset (``test_policies``), those its agents are scored on (0: none, for
    a preset on which the protocol trains no agent).
    """
    started = time.perf_counter()
    env = gym.make(env_id)
    problem = problem_of(env)
    result: dict[str, Any] = {"env_id": env_id, "kind": problem.name, **problem.reference(env)}
    env.close()
    result["optimum_inputs"] = reference_identity(env_id)["optimum_inputs"]
    # The policies on the paper's exact start (the optimum solved above, cached), with their trajectories, and on
    # the test episodes every agent of the preset is scored on (each against its own optimum).
    names = [name for name, spec in problem.policies.items() if spec.in_references]
    nominal = {"record_trajectory": True, "reset_options": NOMINAL_START}
    result["policies"] = {name: evaluate_named_policy(name, env_id, **nominal).as_dict() for name in names}
    result["test"] = {"episodes": test_episodes, "first_seed": TEST_SEED}
    result["test_policies"] = {
        name: slim_evaluation(evaluate_named_policy(name, env_id, episodes=test_episodes, seed=TEST_SEED).as_dict(), False)
        for name in (names if test_episodes else [])
    }
    result["seconds"] = time.perf_counter() - started
    return result


def reference_identity(env_id: str) -> dict[str, Any]:
    """What a preset's reference file is about: its id, its problem, its step and the inputs of its optimum.

    ``optimum_inputs`` is the problem's description of the nominal episode (:meth:`Problem.episode`: the joint,
    horizon, initial state, objective or target, step), as text: all the optimum depends on.
    """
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


def evaluation_identity(job: EvaluationJob, record: dict[str, Any]) -> dict[str, Any]:
    """What a track evaluation's file must be about: its job, env, track and policy.

    The job as ``record`` (the file) holds it, with each field the file lacks (one added to
    :class:`EvaluationJob` after it was written) counted as that field's default.
    """
    expected = json.loads(json.dumps(asdict(job), default=json_default))
    defaults = {item.name: item.default for item in fields(EvaluationJob) if item.default is not MISSING}
    recorded = record.get("job")
    if isinstance(recorded, dict) and all(recorded.get(key, defaults.get(key)) == value for key, value in expected.items()):
        expected = recorded  # the same job, written with fewer fields
    return {"job": expected, "env_id": job.env_id, "track": job.track, "policy": job.policy or job.agent}


def curve_result(problem_name: str, points: int) -> dict[str, Any]:
    """The optimal curve of one problem (a figure of its paper, :meth:`agents.problems.Problem.curve`) on ``points`` points."""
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
    machine = machine_info(speed=speed_probe())  # what the wall-clock budget buys on this machine, now
    config = train_config(job, runs_dir)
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
    return _trained_record(job, run_dir, machine)


def train_config(job: TrainingJob, runs_dir: str) -> TrainConfig:
    """The training configuration of ``job``: its run folder under ``runs_dir``, one torch thread, no progress bar."""
    return TrainConfig(
        algo=job.algo,
        env_id=job.env_id,
        seed=job.seed,
        timesteps=job.timesteps,
        out=runs_dir,
        run_name=job.name,
        eval_freq=job.eval_freq,
        eval_episodes=job.eval_episodes,
        curve_test_episodes=job.curve_test_episodes,
        overrides=dict(job.overrides),
        env_kwargs=dict(job.env_kwargs),
        progress_bar=False,
        torch_threads=1,
        wall_clock_budget=job.wall_clock_budget,
        guided=dict(job.guided) or None,
        search=dict(job.search) or None,
    )


EPISODE_FIELDS = ("seed", "score", "score_continuous", "success", "time")
"""What a result record keeps of each test episode of its final and clone models (its seed replays it; its score is
against its own optimum)."""
BULKY_FIELDS = ("actions", "states", "final_state", "task", "episode", "episode_return")
"""What a record leaves out of its selected model's test episodes (which keep the problem's own fields: a family's
episode parameters, for the generalisation track's groups)."""


def _trained_record(job: TrainingJob, run_dir: Path, machine: dict[str, Any]) -> dict[str, Any]:
    """The result record of a finished run: its budget, learning curve and its models scored on the test episodes.

    The run's selected (chosen on validation episodes), final and, for a guided run, clone models are shipped
    as data (:func:`agents.shipping.export_run`, into ``<run>/shipped/``) and each is scored from its shipped
    files on the job's test episodes, so that ``ejgym report --reevaluate`` re-scores exactly what is recorded.
    """
    summary = json.loads((run_dir / "evaluations.json").read_text())
    record = json.loads((run_dir / "config.json").read_text())
    shipped_dir = run_dir / "shipped"
    if shipped_dir.exists():
        shutil.rmtree(shipped_dir)
    shipped = export_run(run_dir, shipped_dir)
    curve = [entry for entry in summary["evaluations"] if not entry.get("search")]
    selected_at = _selected_entry(curve)
    models = {name: _scored_model(job, folder, minimal=name != "selected") for name, folder in shipped.items()}
    for name, entry in (("selected", selected_at), ("final", curve[-1] if curve else None)):
        if name in models and entry is not None:
            models[name].update(timesteps=int(entry["timesteps"]), validation_median=float(entry["score"]))
    guided = json.loads((run_dir / "guided.json").read_text()) if (run_dir / "guided.json").exists() else None
    if guided is not None and "clone" in models:
        clone = next((entry for entry in curve if entry.get("clone")), None)
        models["clone"].update(timesteps=0, validation_median=float(clone["score"]) if clone else None)
        guided = {**guided, "clone": models.pop("clone"), "selected_is_clone": bool(selected_at and selected_at.get("clone"))}
    spec = algorithm_spec(job.algo)
    decisions = int(record["timesteps"])
    return {
        "job": asdict(job),
        "env_id": job.env_id,
        "algo": job.algo,
        "seed": job.seed,
        "kind": "guided" if job.guided else "agent",
        "pure_rl": not job.guided,
        "budget": {
            "decisions": decisions,
            "update_ratio": update_ratio(record["hyperparams"]) if spec.off_policy else None,
            "source": "the job's timesteps" if job.timesteps is not None else f"n_timesteps of its block in {job.algo}.yml",
        },
        "timesteps": summary["timesteps"],
        "train_seconds": summary["train_seconds"],  # over all parts of a resumed run
        "cpu_seconds": summary.get("cpu_seconds"),
        "stopped_by": summary.get("stopped_by", "timesteps"),
        "gradient_seconds": summary.get("gradient_seconds"),
        "wall_clock_budget": job.wall_clock_budget,
        "guided": guided,
        "guided_settings": current_guided_settings(job),
        "search": json.loads((run_dir / "search.json").read_text()) if (run_dir / "search.json").exists() else None,
        "learning_curve": [_curve_point(entry) for entry in curve],
        "checkpoints_compared": len(curve),
        "validation": {"episodes": job.eval_episodes, "first_seed": VALIDATION_SEED},
        "test": {"episodes": job.test_episodes, "first_seed": job.test_seed},
        "selected": models.get("selected"),
        "final": models.get("final"),
        "evaluation": (models.get("selected") or models["final"])["evaluation"],
        "shipped": {name: str(folder) for name, folder in shipped.items()},
        "config": record,
        "run_dir": str(run_dir),
        "machine": machine,
    }


def _selected_entry(curve: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The evaluation whose model is ``best_model.zip``: the first with the best validation score (as the trainer keeps it)."""
    best: dict[str, Any] | None = None
    for entry in curve:
        if best is None or entry["score"] > best["score"]:
            best = entry
    return best


def _scored_model(job: TrainingJob, folder: Path, minimal: bool) -> dict[str, Any]:
    """A shipped model scored on the job's test episodes and, on a fixed preset, on the paper's exact start."""
    kwargs = dict(job.env_kwargs) if job.env_kwargs else None
    test = evaluate_shipped(folder, job.test_episodes, job.test_seed, env_id=job.env_id, env_kwargs=kwargs)
    scored: dict[str, Any] = {"evaluation": slim_evaluation(test.as_dict(), minimal)}
    if job.env_id in problem_of_id(job.env_id, dict(job.env_kwargs)).presets and not job.env_kwargs:
        # the selected model's episode from the paper's start is the figures' learned episode: with its trajectory
        options = {"reset_options": NOMINAL_START, "record_trajectory": not minimal}
        nominal = evaluate_shipped(folder, 1, job.test_seed, env_id=job.env_id, **options)
        scored["nominal"] = nominal.as_dict()
    return scored


def slim_evaluation(evaluation: dict[str, Any], minimal: bool = True) -> dict[str, Any]:
    """An evaluation with only :data:`EPISODE_FIELDS` of each episode (``minimal``) or without :data:`BULKY_FIELDS`.

    100 test episodes of up to three models per record stay small this way.
    """
    kept = (lambda key: key in EPISODE_FIELDS) if minimal else (lambda key: key not in BULKY_FIELDS)
    episodes = [{key: value for key, value in episode.items() if kept(key)} for episode in evaluation["episodes"]]
    return {**evaluation, "episodes": episodes}


def _curve_point(entry: dict[str, Any]) -> dict[str, Any]:
    """A learning-curve point: decisions, clocks, the validation scores (and the test subset's)."""
    point = {key: entry[key] for key in ("timesteps", "train_seconds", "cpu_seconds", "success_rate", "score") if key in entry}
    scores = entry.get("validation_scores")
    if scores:
        point["validation"] = {"median": float(np.median(scores)), "mean": float(np.mean(scores)), "scores": scores}
    if "test" in entry:
        point["test"] = entry["test"]
    point["clone"] = bool(entry.get("clone", False))
    point["final"] = bool(entry.get("final", False))
    return point


def update_ratio(hyperparams: dict[str, Any]) -> float:
    """Gradient steps per decision of an off-policy block: ``gradient_steps / (train_freq * n_envs)``.

    SB3's defaults (``train_freq`` 1, ``gradient_steps`` 1, one env) where the block is silent; a
    ``gradient_steps`` of -1 means as many as decisions collected (ratio 1).
    """
    n_envs = int(hyperparams.get("n_envs", 1))
    frequency = hyperparams.get("train_freq", 1)
    frequency = int(frequency[0] if isinstance(frequency, list | tuple) else frequency)
    steps = int(hyperparams.get("gradient_steps", 1))
    if steps < 0:
        return 1.0
    return steps / (frequency * n_envs)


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
            default=json_default,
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
    makes the benchmark train the unit again, as a changed YAML block does. A setting added since (a key of the
    method's ``settings_introduced``) is left out while it has the value that does what the method did before it
    existed, so that the units recorded before it are not trained again for nothing.
    """
    if not job.guided:
        return None
    settings = dict(job.guided)
    method = GUIDED[settings.pop("method")].load_class()
    effective = {**method.settings_defaults, **settings}
    introduced = method.settings_introduced
    kept = {key: value for key, value in effective.items() if key not in introduced or value != introduced[key]}
    return json.loads(json.dumps(kept, default=str))


def current_hyperparameters(job: TrainingJob) -> dict[str, Any]:
    """The hyperparameters ``job`` would train with now (its YAML block and overrides), as ``config.json`` records them."""
    block = load_hyperparams(job.algo, job.env_id)
    block.update(dict(job.overrides))
    recorded = {key: repr(value) if callable(value) else value for key, value in block.items()}
    return json.loads(json.dumps(recorded, default=str))


def _remote_training(job: TrainingJob, runs_dir: str) -> dict[str, Any]:
    return training_result(job, runs_dir)


def worst_episodes_result(job: EvaluationJob, model: Path, agent: dict[str, Any]) -> dict[str, Any]:
    """The agent's ``job.worst`` lowest-scoring held-out episodes replayed with trajectories, and the optimum's.

    ``model`` is the agent's selected model (shipped folder or ``.zip``), ``agent`` its result file (its
    per-episode scores). Each episode is replayed by its seed
    (the policy is deterministic and the episode is drawn from the seed, so it is the scored episode);
    the reference policy, the first of the problem's generalisation track, runs the same seeds.
    """
    started = time.perf_counter()
    episodes = sorted(agent["evaluation"]["episodes"], key=lambda episode: episode["score"])[: job.worst]
    seeds = [int(episode["seed"]) for episode in episodes]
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


def _evaluation(job: EvaluationJob, model: Path | None, episodes: int, seed: int) -> Evaluation:
    """The job's reference policy, or its agent's ``model``, scored on ``episodes`` episodes from ``seed``."""
    kwargs = dict(job.env_kwargs)
    if job.policy is not None:
        return evaluate_named_policy(job.policy, job.env_id, kwargs, episodes=episodes, seed=seed)
    if model is None:
        raise ValueError(f"evaluation {job.name}: the agent {job.agent} has no model to score")
    return evaluate_model(model, episodes=episodes, seed=seed, env_id=job.env_id, env_kwargs=kwargs)


def _evaluation_file(job: EvaluationJob, evaluation: Evaluation, seconds: float) -> dict[str, Any]:
    """What a track evaluation's file holds: its job, what it scored and the scored episodes."""
    return {
        "job": asdict(job),
        "track": job.track,
        "env_id": job.env_id,
        "policy": job.policy or job.agent,
        "kind": "agent" if job.policy is None else "policy",
        "evaluation": evaluation.as_dict(),
        "seconds": seconds,
    }


def evaluation_result(job: EvaluationJob, model: Path | None = None) -> dict[str, Any]:
    """Score a reference policy or a trained agent (its selected ``model``) on the job's episodes, each against its optimum."""
    started = time.perf_counter()
    evaluation = _evaluation(job, model, job.episodes, job.seed)
    return _evaluation_file(job, evaluation, time.perf_counter() - started)


def evaluation_part(job: EvaluationJob, model: Path | None, start: int, stop: int) -> dict[str, Any]:
    """Episodes ``start`` to ``stop - 1`` of an evaluation (seeds ``job.seed + start`` ...), scored: a part of its file.

    What :func:`evaluation_result` computes for those episodes, kept as data (the records and their scores apart)
    so that :func:`assembled_evaluation` can put the parts together into the file one process would have written.
    """
    if not 0 <= start < stop <= job.episodes:
        raise ValueError(f"evaluation {job.name}: episodes {start} to {stop} are not within its {job.episodes}")
    started = time.perf_counter()
    evaluation = _evaluation(job, model, stop - start, job.seed + start)
    records = []
    for record in evaluation.records:
        entry = record.as_dict()
        entry["episode"] += start  # its index in the whole evaluation
        records.append(entry)
    return {
        "job": asdict(job),
        "start": start,
        "stop": stop,
        "model": None if model is None else str(model),
        "policy": evaluation.policy,
        "extra": evaluation.extra,
        "records": records,
        "scores": evaluation.scores,
        "seconds": time.perf_counter() - started,
    }


def assembled_evaluation(job: EvaluationJob, parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The result of an evaluation from its parts (:func:`evaluation_part`, covering its episodes once, in any order).

    The episodes, their scores and the summary over all of them are those :func:`evaluation_result` gives in one
    process (``tests/test_tracks.py`` checks it file for file); ``seconds`` is the parts' sum.
    """
    parts = sorted(parts, key=lambda part: part["start"])
    covered = [(part["start"], part["stop"]) for part in parts]
    if [a for a, _ in covered] != [0, *(b for _, b in covered[:-1])] or covered[-1][1] != job.episodes:
        raise ValueError(f"evaluation {job.name}: its parts cover episodes {covered}, not 0 to {job.episodes} once")
    records = [EpisodeRecord.from_dict(entry) for part in parts for entry in part["records"]]
    scores = [score for part in parts for score in part["scores"]]
    if len(records) != job.episodes or len(scores) != job.episodes:
        raise ValueError(f"evaluation {job.name}: its parts hold {len(records)} records and {len(scores)} scores")
    first = parts[0]
    evaluation = Evaluation(
        first["policy"],
        job.env_id,
        dict(job.env_kwargs),
        [{**record.as_dict(), **score} for record, score in zip(records, scores, strict=True)],
        summarize_episodes(records, scores),
        first["extra"],
    )
    return _evaluation_file(job, evaluation, sum(float(part["seconds"]) for part in parts))


def track_evaluation(job: EvaluationJob, model: Path | None, agent_file: Path) -> dict[str, Any]:
    """The result of one track evaluation, in this process or a worker's.

    The worst episodes' replays (``job.worst``; the agent's result file ``agent_file`` names them) or the scores of
    a reference policy or of an agent's selected ``model``.
    """
    if job.worst:
        from experiments.result_files import load_agent

        return worst_episodes_result(job, Path(str(model)), load_agent(agent_file))
    return evaluation_result(job, model)


def _worker_evaluations(items: list[tuple[EvaluationJob, str | None, str, str]], optima: dict[Any, Any]) -> list[str]:
    """A worker's evaluations of one env (``(job, model, result file, agent file)`` in turn); returns the files it wrote.

    One env's evaluations share a process, so that what they have in common (each episode's optimum, a disturbed
    episode's clairvoyant bound) is solved once. Each file is written as soon as its evaluation is done: after
    Ctrl-C the finished ones stay and are not redone.
    """
    from experiments.result_files import write_json

    _worker_start(optima)
    written = []
    for job, model, path, agent_file in items:
        write_json(Path(path), track_evaluation(job, None if model is None else Path(model), Path(agent_file)))
        written.append(path)
    return written


def _worker_evaluation_parts(
    items: list[tuple[EvaluationJob, str | None, str]], start: int, stop: int, optima: dict[Any, Any]
) -> list[str]:
    """A worker's parts of one env's evaluations: episodes ``start`` to ``stop - 1`` of each (``(job, model, part file)``).

    They share a process, so that each of those episodes' optimum and clairvoyant bound is solved once; each part
    file is written as soon as it is done (after Ctrl-C the finished ones stay and are not redone).
    """
    from experiments.result_files import write_json

    _worker_start(optima)
    written = []
    for job, model, path in items:
        write_json(Path(path), evaluation_part(job, None if model is None else Path(model), start, stop))
        written.append(path)
    return written


def _worker_training(job: TrainingJob, runs_dir: str, optima: dict[Any, Any]) -> dict[str, Any]:
    _worker_start(optima)
    return training_result(job, runs_dir)


def _worker_start(optima: dict[Any, Any]) -> None:
    """A worker: one thread, and the optima the main process solved (one solve per preset per benchmark)."""
    _one_thread()
    seed_optima(optima)


def _one_thread() -> None:
    # One torch (and BLAS) thread per job: two jobs on two cores must not oversubscribe them.
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)
