"""The benchmark protocols: solve every preset, train the agents, evaluate everything, write result files.

Every unit of work writes one JSON file under ``<results>/<protocol>/``; the report
(:mod:`experiments.report`) is built from those files alone. A unit whose file is complete and valid
(:mod:`experiments.result_files`) is not redone, so an interrupted sweep resumes where it stopped (a
training run with a checkpoint but no result resumes from its checkpoint), and the files can be
committed as they finish so that another machine picks up the rest.

- ``references/<env id>.json``: the optimum of a preset (continuous and LP for rest-to-rest, the
  indirect method for the VSA), sampled for the figures, and the evaluation of the reference and
  baseline policies;
- ``references/fig6.json``: ``max |phi(T)|`` against ``T`` for both springs (seed 001, Fig. 6);
- ``agents/<env id>__<algo>__<seed>.json``: one trained agent: its config, budget, wall-clock time,
  learning curve (score against the optimum) and final evaluation with its trajectory.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from experiments.processes import Interrupted, Task, run_in_workers
from experiments.result_files import is_complete, load_agent, load_fig6, load_reference

REST_TO_REST_PRESETS = ("ViscoElasticRestToRestA-v0", "ViscoElasticRestToRestB-v0", "ViscoElasticRestToRestC-v0")
VSA_PRESETS = (
    "VSAEnergyPumpingLinearT2-v0",
    "VSAEnergyPumpingLinearT4-v0",
    "VSAEnergyPumpingCubicT2-v0",
    "VSAEnergyPumpingCubicT4-v0",
)
ALL_PRESETS = REST_TO_REST_PRESETS + VSA_PRESETS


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
    overrides: tuple[tuple[str, Any], ...] = ()
    """Hyperparameters replacing those of the YAML block, as ``(key, value)`` pairs."""

    @property
    def name(self) -> str:
        """``env__algo__seed``: the result file's name and the run folder's."""
        return f"{self.env_id}__{self.algo}__{self.seed}"


@dataclass(frozen=True)
class Protocol:
    """What a benchmark trains and evaluates."""

    name: str
    training: tuple[TrainingJob, ...]
    fig6_points: int
    """Final times of the Fig. 6 curve per spring (0: no curve)."""
    presets: tuple[str, ...] = ALL_PRESETS


def quick_protocol() -> Protocol:
    """The README's main job: every preset solved, a small PPO and SAC on case A and on VSA linear T = 2 s."""
    # Budgets in agent decisions (4 env steps each), about 3 minutes per agent, two at a time.
    jobs = (
        TrainingJob("ViscoElasticRestToRestA-v0", "ppo", 0, 500_000, 50_000),
        TrainingJob("ViscoElasticRestToRestA-v0", "sac", 0, 20_000, 2_000),
        TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", 0, 500_000, 50_000),
        TrainingJob("VSAEnergyPumpingLinearT2-v0", "sac", 0, 20_000, 2_000),
    )
    return Protocol("quick", jobs, fig6_points=100)


def full_protocol() -> Protocol:
    """Every preset x {PPO, SAC} x 3 seeds at the budgets of the hyperparameter files."""
    jobs = tuple(
        TrainingJob(env_id, algo, seed, None, 2_000 if algo == "sac" else 50_000)
        for env_id in ALL_PRESETS
        for algo in ("ppo", "sac")
        for seed in (0, 1, 2)
    )
    return Protocol("full", jobs, fig6_points=200)


def smoke_protocol() -> Protocol:
    """For the fault tests: two 64-step PPO units with tiny networks on the cheapest preset, no Fig. 6 curve."""
    tiny = (("n_envs", 2), ("n_steps", 16), ("batch_size", 16), ("policy_kwargs", "dict(net_arch=[8])"))
    jobs = tuple(TrainingJob("VSAEnergyPumpingLinearT2-v0", "ppo", seed, 64, 32, overrides=tiny) for seed in (0, 1))
    return Protocol("smoke", jobs, fig6_points=0, presets=("VSAEnergyPumpingLinearT2-v0",))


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
    """The optimum of one preset, sampled for the figures, and the reference and baseline policies scored."""
    import gymnasium as gym
    import numpy as np

    import envs  # noqa: F401
    from agents.evaluate import evaluate_named_policy

    started = time.perf_counter()
    env = gym.make(env_id)
    task = env.unwrapped.task
    result: dict[str, Any] = {"env_id": env_id, "kind": "rest-to-rest" if env_id in REST_TO_REST_PRESETS else "vsa"}
    if result["kind"] == "rest-to-rest":
        from optimal.discrete import solve_discrete_rest_to_rest
        from optimal.rest_to_rest import solve_rest_to_rest

        solution = solve_rest_to_rest(task.joint, task.target)
        t, x, u = solution.sample(400)
        result["optimum"] = {
            "final_time": solution.final_time,
            "switching_times": solution.switching_times,
            "control_signs": solution.control_signs,
            "alpha": solution.alpha,
            "beta": solution.beta,
            "certified": solution.certified,
            "certificate_margin": solution.certificate_margin,
            "residual": solution.residual,
            "message": solution.message,
            "structure": solution.structure,
            "samples": {"t": t, "state": x, "u": u, "switching_function": solution.switching_function(t)},
        }
        discrete = solve_discrete_rest_to_rest(task)
        result["discrete"] = {
            "steps": discrete.steps,
            "dt": discrete.dt,
            "final_time": discrete.final_time,
            "controls": discrete.controls,
            "success": discrete.success,
            "inflation": discrete.inflation,
            "inflation_below": discrete.inflation_below,
        }
        policies = ("lp", "optimal", "rigid")
    else:
        from agents.scoring import vsa_reference

        solution = vsa_reference(task)
        t, x, u = solution.sample(np.linspace(0.0, task.final_time, 401))
        result["optimum"] = {
            "final_time": solution.final_time,
            "max_deflection": solution.max_deflection,
            "final_deflection": solution.final_deflection,
            "switching_times": solution.switching_times,
            "control_signs": solution.control_signs,
            "potential_energy_soft": solution.potential_energy_soft,
            "potential_energy_stiff": solution.potential_energy_stiff,
            "success": solution.success,
            "message": solution.message,
            "samples": {"t": t, "state": x, "u": u},
        }
        policies = ("vsa-optimal", "stiff", "outward")
    result["policies"] = {}
    for name in policies:
        evaluation = evaluate_named_policy(name, env_id, record_trajectory=True)
        result["policies"][name] = evaluation.as_dict()
    result["dt"] = task.dt
    result["seconds"] = time.perf_counter() - started
    return result


def fig6_result(points: int) -> dict[str, Any]:
    """``max |phi(T)|`` on ``T`` in ``(0, 4]`` for the paper's linear and cubic springs (Fig. 6 of seed 001)."""
    import numpy as np

    from optimal.vsa import PumpingProblem, preset_joint, solve_indirect

    times = np.linspace(4.0 / points, 4.0, points)
    curves: dict[str, Any] = {"final_times": times}
    for spring in ("linear", "cubic"):
        joint = preset_joint(spring)
        values, stiff_energy, success = [], [], []
        for final_time in times:
            solution = solve_indirect(PumpingProblem(joint, float(final_time)))
            values.append(solution.max_deflection)
            stiff_energy.append(solution.potential_energy_stiff)
            success.append(solution.success)
        curves[spring] = {"max_deflection": values, "potential_energy_stiff": stiff_energy, "success": success}
    return curves


# ---------------------------------------------------------------------- agents
def training_result(job: TrainingJob, runs_dir: str) -> dict[str, Any]:
    """Train (or resume) one agent, evaluate its best model, and return the result record."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from agents.checkpoint import checkpoint_ready
    from agents.evaluate import evaluate_model
    from agents.train import TrainConfig, Trainer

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
        progress_bar=False,
        torch_threads=1,
    )
    run_dir = Path(runs_dir) / job.name
    trainer = Trainer(config, run_dir=run_dir)
    trainer.run(resume=checkpoint_ready(run_dir / "checkpoint"))
    summary = json.loads((run_dir / "evaluations.json").read_text())
    evaluation = evaluate_model(run_dir / "best_model.zip", episodes=job.eval_episodes, seed=0, record_trajectory=True)
    record = json.loads((run_dir / "config.json").read_text())
    return {
        "job": asdict(job),
        "env_id": job.env_id,
        "algo": job.algo,
        "seed": job.seed,
        "timesteps": summary["timesteps"],
        "train_seconds": summary["train_seconds"],  # over all parts of a resumed run
        "learning_curve": summary["evaluations"],
        "evaluation": evaluation.as_dict(),
        "config": record,
        "run_dir": str(run_dir),
    }


def _remote_training(job: TrainingJob, runs_dir: str) -> dict[str, Any]:
    return training_result(job, runs_dir)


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

    def agent_path(self, job: TrainingJob) -> Path:
        """Result file of one trained agent."""
        return self.folder / "agents" / f"{job.name}.json"

    def pending_training(self) -> list[TrainingJob]:
        """The training jobs without a result file."""
        return [job for job in self.protocol.training if not self._complete(self.agent_path(job), load_agent)]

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

    def _commit(self, path: Path, message: str) -> None:
        """Commit one file and only it; a busy index (another git command) is retried, a failure only logged.

        A sweep runs for hours beside other work in the same checkout, so a commit that cannot be
        made must not stop it: the file stays in the work tree and the next run commits it.
        """
        for attempt in range(10):
            added = subprocess.run(["git", "add", "--", str(path)], capture_output=True, text=True)
            if added.returncode == 0:
                staged = subprocess.run(["git", "diff", "--cached", "--quiet", "--", str(path)], capture_output=True)
                if staged.returncode == 0:
                    return  # nothing to commit: the file is already committed as it is
                committed = subprocess.run(
                    ["git", "commit", "-q", "-m", message, "--", str(path)], capture_output=True, text=True
                )
                if committed.returncode == 0:
                    return
            time.sleep(1.0 + attempt)
        self.log(f"warning: could not commit {path}; it stays in the work tree")

    def run_references(self) -> None:
        """Solve and evaluate every preset (cheap, in this process)."""
        for env_id in self.protocol.presets:
            path = self.reference_path(env_id)
            if not self._complete(path, load_reference):
                self._finished(path, reference_result(env_id), f"optimum of {env_id}")
        fig6 = self.folder / "references" / "fig6.json"
        if self.protocol.fig6_points > 0 and not self._complete(fig6, load_fig6):
            self._finished(fig6, fig6_result(self.protocol.fig6_points), "Fig. 6 curve")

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
                    result = training_result(job, runs_dir)
                except KeyboardInterrupt as interrupt:
                    raise Interrupted(
                        f"interrupted: {job.name} saved its checkpoint; run the same command again to continue",
                        getattr(interrupt, "signum", 2),
                    ) from None
                self._finished(self.agent_path(job), result, job.name)
            return
        # Each unit in a fresh spawned process that dies with this one and stops on Ctrl-C (experiments.processes).
        jobs = {job.name: job for job in pending}
        run_in_workers(
            [Task(job.name, _worker_training, (job, runs_dir)) for job in pending],
            self.jobs,
            on_result=lambda name, result: self._finished(self.agent_path(jobs[name]), result, name),
            on_start=lambda name, pid: self.log(f"training {name} in worker pid {pid} ..."),
        )

    def _run_on_ray(self, pending: Iterable[TrainingJob], runs_dir: str) -> None:
        try:
            import ray
        except ImportError as error:
            raise ValueError('--ray-address needs Ray: pip install "elastic-joint-gym[cluster]"') from error
        if self.ray_address == "local":
            ray.init(num_cpus=max(1, self.jobs), include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
        else:  # every node needs this package installed (pip install elastic-joint-gym)
            ray.init(address=self.ray_address, ignore_reinit_error=True)
        remote = ray.remote(num_cpus=1)(_remote_training)
        futures = {remote.remote(job, runs_dir): job for job in pending}
        remaining = list(futures)
        while remaining:
            ready, remaining = ray.wait(remaining, num_returns=1)
            job = futures[ready[0]]
            self._finished(self.agent_path(job), ray.get(ready[0]), job.name)


def _worker_training(job: TrainingJob, runs_dir: str) -> dict[str, Any]:
    _one_thread()
    return training_result(job, runs_dir)


def _one_thread() -> None:
    # One torch (and BLAS) thread per job: two jobs on two cores must not oversubscribe them.
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)
