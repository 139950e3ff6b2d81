"""The sweep of one benchmark protocol: which units are done, running the rest (in processes or on Ray), git commits."""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from agents.problems import PROBLEMS
from agents.problems.base import cached_optima
from agents.shipping import same_policy
from experiments.benchmark import EvaluationJob, Protocol, TrainingJob
from experiments.processes import Interrupted, Task, commit_file, run_in_workers
from experiments.ray_cluster import connect_ray, run_on_ray
from experiments.result_files import (
    ERRATA_PREFIX,
    is_complete,
    json_default,
    load_agent,
    load_curve,
    load_errata,
    load_evaluation,
    load_reference,
    read_json,
    write_json,
)
from experiments.units import (
    _remote_training,
    _worker_evaluation_parts,
    _worker_evaluations,
    _worker_training,
    assembled_evaluation,
    current_guided_settings,
    current_hyperparameters,
    curve_result,
    errata_result,
    evaluation_identity,
    reference_identity,
    reference_result,
    track_evaluation,
    training_result,
)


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
    evaluation_part_episodes: int = 10
    """Episodes per part of an evaluation run in workers (:meth:`run_evaluations`)."""
    done: list[str] = field(default_factory=list)
    warned: set[str] = field(default_factory=set)
    evaluations_finished: int | None = None
    """Track evaluations finished, counted by :meth:`run_evaluations` from its start on, one per file it logs."""

    def __post_init__(self) -> None:
        """``ValueError`` unless the parts of an evaluation hold at least one episode."""
        size = self.evaluation_part_episodes
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ValueError(f"evaluation_part_episodes must be an integer >= 1, got {size!r}")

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
            or not self._about(self.evaluation_path(job), evaluation_identity(job, read_json(self.evaluation_path(job))))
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
        """Score the tracks' policies: reference policies and trained models, no training.

        With ``jobs`` > 1, in worker processes: each evaluation's episodes in parts of ``evaluation_part_episodes``,
        one task per env (and disturbance) and part, so that the parts of one long evaluation run side by side while
        what the evaluations of one episode share (its optimum, its clairvoyant bound) is solved once, in one worker;
        each evaluation's file is put together from its parts (:func:`experiments.units.assembled_evaluation`) once
        they are all written. The worst episodes' replays stay one task per env. Else all in this process.
        """
        pending = self.pending_evaluations()
        if self.commit:  # a worker interrupted after some of its evaluations: their files, written, not yet committed
            finished = [self.evaluation_path(job) for job in self.protocol.evaluations if job not in pending]
            if finished:
                self._commit(finished[0], f"benchmark {self.protocol.name}: track evaluations", finished[1:])
        if not pending:
            return
        self.evaluations_finished = len(self.protocol.evaluations) - len(pending)
        self.log(f"{self.evaluations_finished} of {len(self.protocol.evaluations)} track evaluations finished")
        ready = [(job, model) for job in pending for model in [self._evaluated_model(job)] if model is not False]
        if self.jobs <= 1:
            for job, model in ready:
                result = track_evaluation(job, model, self._agent_file(job))
                self._finished(self.evaluation_path(job), result, job.name)
            return
        tasks, names = self._replay_tasks([(job, model) for job, model in ready if job.worst])
        parted = {job.name: (job, model) for job, model in ready if not job.worst}
        owner: dict[str, str] = {}  # part file -> its evaluation's name
        part_groups: dict[tuple[str, int, int], list[tuple[EvaluationJob, str | None, str]]] = {}
        for job, model in parted.values():
            for start, stop in self.parts_of(job):
                path = self.part_path(job, start, stop)
                owner[str(path)] = job.name
                if not self._part_written(path, job, model, start, stop):
                    part_groups.setdefault((_group(job), start, stop), []).append((job, _text(model), str(path)))
        for name in [name for name, (job, model) in parted.items() if self._all_parts_written(job, model)]:
            self._assemble(*parted.pop(name))  # every part written by an interrupted run
        optima = cached_optima()  # one solve per preset per benchmark, as for the trainings
        for (key, start, stop), items in part_groups.items():
            task_key = f"{key}, episodes {start}-{stop - 1}"
            names[task_key] = len(items)
            tasks.append((len(items) * (stop - start), Task(task_key, _worker_evaluation_parts, (items, start, stop, optima))))
        tasks.sort(key=lambda task: -task[0])  # the longest first: the others fill in

        def written(key: str, paths: list[str]) -> None:
            for path in paths:
                if path in owner:
                    name = owner[path]
                    if name in parted and self._all_parts_written(*parted[name]):
                        self._assemble(*parted.pop(name))
                    continue
                self._finished(Path(path), None, Path(path).stem, commit_only=True)  # written by the worker

        run_in_workers(
            [task for _, task in tasks],
            self.jobs,
            on_result=written,
            on_start=lambda key, pid: self.log(f"evaluating {key} ({names[key]} evaluations) in worker pid {pid} ..."),
        )

    def _replay_tasks(self, ready: list[tuple[EvaluationJob, Path | None]]) -> tuple[list[tuple[int, Task]], dict[str, int]]:
        """The worst episodes' replays, one task per env (they share its optima); each with its size, and the counts."""
        groups: dict[str, list[tuple[EvaluationJob, Path | None]]] = {}
        for job, model in ready:
            groups.setdefault(_group(job), []).append((job, model))
        optima = cached_optima()
        tasks = []
        for key, items in groups.items():
            work = [(job, _text(model), str(self.evaluation_path(job)), str(self._agent_file(job))) for job, model in items]
            tasks.append((sum(job.worst for job, _ in items), Task(key, _worker_evaluations, (work, optima))))
        return tasks, {key: len(items) for key, items in groups.items()}

    def parts_of(self, job: EvaluationJob) -> list[tuple[int, int]]:
        """The episode ranges ``(start, stop)`` of an evaluation's parts (``evaluation_part_episodes`` each)."""
        size = self.evaluation_part_episodes
        return [(start, min(start + size, job.episodes)) for start in range(0, job.episodes, size)]

    def parts_folder(self, job: EvaluationJob) -> Path:
        """``<runs>/<protocol>/evaluation_parts/<evaluation>/``: its parts until they are put together (not committed)."""
        return self.runs_dir / self.protocol.name / "evaluation_parts" / job.name

    def part_path(self, job: EvaluationJob, start: int, stop: int) -> Path:
        """The file of one part of an evaluation: its episodes ``start`` to ``stop - 1``."""
        return self.parts_folder(job) / f"{start:06d}-{stop:06d}.json"

    def _all_parts_written(self, job: EvaluationJob, model: Path | None) -> bool:
        return all(self._part_written(self.part_path(job, *part), job, model, *part) for part in self.parts_of(job))

    def _part_written(self, path: Path, job: EvaluationJob, model: Path | None, start: int, stop: int) -> bool:
        """Whether ``path`` is a written part of this very evaluation (its job, episodes and model as recorded)."""
        if not path.exists():
            return False
        try:
            record = read_json(path)
        except (OSError, ValueError):
            return False
        expected = json.loads(json.dumps(asdict(job), default=json_default))
        return (
            isinstance(record, dict)
            and record.get("job") == expected
            and record.get("start") == start
            and record.get("stop") == stop
            and record.get("model") == _text(model)
            and isinstance(record.get("records"), list)
            and isinstance(record.get("scores"), list)
        )

    def _assemble(self, job: EvaluationJob, model: Path | None) -> None:
        """Write (and commit) an evaluation's file from its parts, then remove them."""
        parts = [read_json(self.part_path(job, start, stop)) for start, stop in self.parts_of(job)]
        self._finished(self.evaluation_path(job), assembled_evaluation(job, parts), job.name)
        shutil.rmtree(self.parts_folder(job), ignore_errors=True)

    def _evaluated_model(self, job: EvaluationJob) -> Path | bool | None:
        """The model an evaluation scores (``None``: a reference policy), or ``False`` when it cannot run yet (logged)."""
        if job.agent is None:
            return None
        model = self.agent_model(job.agent)
        if model is None:
            runs_dir = self.runs_dir / self.protocol.name
            self.log(f"skipped: {job.name} (no trained model {job.agent} in {self.folder / 'shipped'} or {runs_dir})")
            return False
        if job.worst:
            agent_file = self._agent_file(job)
            if not self._complete(agent_file, load_agent):
                self.log(f"skipped: {job.name} (no result file {agent_file})")
                return False
        return model

    def _agent_file(self, job: EvaluationJob) -> Path:
        """The result file of the agent an evaluation scores (the worst episodes' replays read its scores)."""
        return self.folder / "agents" / f"{job.agent}.json"

    def agent_model(self, agent: str) -> Path | None:
        """The selected model of the protocol's unit ``agent``: shipped (data) if it is, else the run's ``best_model.zip``."""
        shipped = self.shipped_path(agent) / "selected"
        if (shipped / "policy.json").exists():
            return shipped
        pickled = self.runs_dir / self.protocol.name / agent / "best_model.zip"
        return pickled if pickled.exists() else None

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
        expected = json.loads(json.dumps(asdict(job), default=json_default))
        defaults = json.loads(json.dumps(asdict(TrainingJob(job.env_id, job.algo, job.seed, None, 0)), default=json_default))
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

    def _finished(self, path: Path, data: Any, label: str, extra: Iterable[Path] = (), commit_only: bool = False) -> None:
        """Write a unit's file (``commit_only``: a worker wrote it), log it and commit it."""
        if not commit_only:
            write_json(path, data)
        self.done.append(str(path))
        self.log(f"done: {label} -> {path}{self._progress(path)}")
        if self.commit:
            self._commit(path, f"benchmark {self.protocol.name}: {label}", [p for p in extra if p.exists()])

    def _progress(self, path: Path) -> str:
        """`` (k/n agents finished)`` after an agent's file, `` (k/n track evaluations finished)`` after an evaluation's."""
        if path.parent == self.folder / "agents":
            total, pending = len(self.protocol.training), len(self.pending_training())
            return f" ({total - pending}/{total} agents finished)"
        if path.parent == self.folder / "evaluations":
            total = len(self.protocol.evaluations)
            if self.evaluations_finished is None:
                return f" ({total - len(self.pending_evaluations())}/{total} track evaluations finished)"
            # Counted as logged: a worker writes a batch of files (the worst episodes' replays of one env) before
            # it returns, and counting the files on disk would give every line of the batch the batch's last count.
            self.evaluations_finished += 1
            return f" ({self.evaluations_finished}/{total} track evaluations finished)"
        return ""

    def _trained(self, job: TrainingJob, result: dict[str, Any]) -> None:
        """Write a trained agent's file; the evaluations of the agent it replaces are stale: removed, to be redone."""
        stale = [
            self.evaluation_path(evaluation)
            for evaluation in self.protocol.evaluations
            if evaluation.agent == job.name and self.evaluation_path(evaluation).exists()
        ]
        for evaluation in self.protocol.evaluations:  # parts of an evaluation of the agent trained before
            if evaluation.agent == job.name and self.parts_folder(evaluation).exists():
                shutil.rmtree(self.parts_folder(evaluation))
        for path in stale:
            path.unlink()
            self.log(f"removed: {path.name} (an evaluation of the agent {job.name} trained before)")
            if self.commit:
                tracked = subprocess.run(["git", "ls-files", "--error-unmatch", "--", str(path)], capture_output=True)
                if tracked.returncode == 0:
                    subprocess.run(["git", "rm", "-q", "--cached", "--", str(path)], capture_output=True)
                    message = f"benchmark {self.protocol.name}: {path.stem} is stale (its agent was trained again)"
                    subprocess.run(["git", "commit", "-q", "-m", message, "--", str(path)], capture_output=True)
        result = self._ship(job, result)
        self._finished(self.agent_path(job), result, job.name, extra=[self.shipped_path(job)])

    def shipped_path(self, job: TrainingJob | str) -> Path:
        """``<results>/<protocol>/shipped/<unit>/``: the unit's shipped models (``selected/``, ``final/``, ``clone/``)."""
        return self.folder / "shipped" / (job if isinstance(job, str) else job.name)

    def _ship(self, job: TrainingJob, result: dict[str, Any]) -> dict[str, Any]:
        """Copy the unit's shipped models from its run folder into the results; the record names them relative to it."""
        target = self.shipped_path(job)
        if target.exists():
            shutil.rmtree(target)
        shipped: dict[str, str] = {}
        for name, source in dict(result.get("shipped") or {}).items():
            # A model equal to one already shipped (the final model that is the selected one, a clone that
            # RL did not change) is named by that folder instead of being copied twice.
            same = next(
                (folder for earlier, folder in shipped.items() if same_policy(source, result["shipped"][earlier])), None
            )
            if same is None:
                shutil.copytree(source, target / name)
                same = str((target / name).relative_to(self.folder))
            shipped[name] = same
        return {**result, "shipped": shipped}

    def _commit(self, path: Path, message: str, extra: Iterable[Path] = ()) -> None:
        """Commit one file (and the folders ``extra``) and only them (:func:`experiments.processes.commit_file`)."""
        if not commit_file([path, *extra], message):
            self.log(f"warning: could not commit {path}; it stays in the work tree")

    def run_references(self) -> None:
        """Solve and evaluate every preset, the curves of their problems and their papers' errata (cheap, in this process)."""
        trained = {job.env_id for job in self.protocol.training}  # their agents' test episodes, scored by the policies too
        for env_id in self.pending_references():
            result = reference_result(env_id, self.protocol.budget.test_episodes if env_id in trained else 0)
            self._finished(self.reference_path(env_id), result, f"optimum of {env_id}")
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
        """Each unit a Ray task (:func:`experiments.ray_cluster.run_on_ray`); a lost worker or node is retried."""
        jobs = {job.name: job for job in pending}
        run_on_ray(
            self.connect_ray(),
            [(job.name, job) for job in jobs.values()],
            _remote_training,
            str(Path(runs_dir).resolve()),  # the workers do not run in this folder
            on_result=lambda name, result: self._trained(jobs[name], result),
        )


def _group(job: EvaluationJob) -> str:
    """The env (and disturbance) of an evaluation: what its episodes share with the others'."""
    under = ", ".join(f"{key}={value}" for key, value in job.env_kwargs)
    return f"{job.env_id} under {under}" if under else job.env_id


def _text(model: Path | None) -> str | None:
    return None if model is None else str(model)


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
