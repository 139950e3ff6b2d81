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

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from agents.algorithms import ALGORITHMS, benchmarked
from agents.episode_sets import HELD_OUT_EPISODES, HELD_OUT_SEED
from agents.problems import PROBLEMS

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
