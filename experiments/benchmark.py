"""The benchmark's protocols: what a sweep solves, trains and evaluates, as jobs expanded from data.

A protocol is data (``experiments/protocols.yml``, read with ``yaml.safe_load`` and checked by
:mod:`experiments.protocol_schema`): which presets are solved, which rows of agents are trained
(presets x algorithms x seeds, the searched and the guided rows), on what budget, and which tracks
are scored. :func:`load_protocol` expands it into :class:`TrainingJob` and :class:`EvaluationJob`
lists, taking problems, presets and algorithms from the registries (:data:`agents.problems.PROBLEMS`,
:data:`agents.algorithms.ALGORITHMS`). The sweep that runs the jobs is
:class:`experiments.orchestration.BenchmarkRun`; each unit writes one JSON file under ``<results>/<protocol>/``:

- ``references/<env id>.json``: the optimum of a preset as its problem describes it
  (:meth:`agents.problems.Problem.reference`), sampled for the figures, and the evaluation of the
  problem's reference and baseline policies;
- ``references/<curve>.json``: a problem's optimal curve (:meth:`agents.problems.Problem.curve`: the
  optimum against a parameter of the problem, as a figure of its paper shows it);
- ``references/errata__<problem>.json``: the errata of a problem's paper, computed by the solvers
  (:meth:`agents.problems.Problem.errata`: a claim of the paper against the certified answer that
  contradicts it), for the report's "Errata of the papers";
- ``agents/<env id>__<algo>__<seed>.json``: one trained agent: its config, budget, wall-clock time,
  learning curve (score against the optimum) and final evaluation with its trajectory;
- ``evaluations/<name>.json``: a policy or a trained agent scored on a track's episodes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS, eval_freq, quick_budget
from agents.episode_sets import (
    CURVE_TEST_EPISODES,
    HELD_OUT_EPISODES,
    HELD_OUT_SEED,
    MAX_TRAINING_ENVS,
    TEST_EPISODES,
    TEST_SEED,
    TRAINING_SEED_LIMIT,
    VALIDATION_EPISODES,
)
from agents.hyperparams import load_hyperparams
from agents.problems import PROBLEMS, problem_of_id
from agents.search import SEARCH_ALGORITHM, check_search
from experiments.protocol_schema import HELD_OUT, PROTOCOLS_FILE, ROWS, all_presets, protocol_names, read_protocols

ALL_PRESETS = all_presets()
"""Every registered problem's presets, in the registry's order."""

STEP_CAP = 50_000_000
"""The step cap of a wall-clock-budgeted agent: far beyond what minutes reach, so that the clock ends the run."""

QUICK_EVALUATIONS = 10
"""Validation evaluations of a quick-job agent (every ``budget // 10`` decisions, and at the end)."""


@dataclass(frozen=True)
class Budget:
    """What a protocol's agents train for: decisions (of their YAML block, or the quick job's), or legacy wall-clock.

    ``"yaml"``: each agent's ``n_timesteps`` (agent decisions) of its YAML block, the budget calibrated once
    on a stated reference run (``agents/hyperparams/*.yml``, ``ejgym bench budgets``); ``"quick"``: the quick
    job's budget of each algorithm on each problem (:func:`agents.algorithms.quick_budget`), calibrated the same
    way; ``"wall_clock"``: ``seconds`` of wall-clock per agent with a step cap far beyond (the old protocols:
    what a unit learns then depends on the machine and its load).
    """

    kind: str = "yaml"
    seconds: float | None = None
    validation_episodes: int = VALIDATION_EPISODES
    test_episodes: int = TEST_EPISODES

    def decisions(self, env_id: str, algo: str, env_kwargs: dict[str, Any] | None = None) -> int | None:
        """The agent's budget in decisions (``None``: the YAML block's, resolved by the trainer)."""
        if self.kind == "wall_clock":
            return STEP_CAP
        if self.kind == "quick":
            return quick_budget(algo, problem_of_id(env_id, dict(env_kwargs or {})).name)
        return None

    def eval_freq(self, env_id: str, algo: str, env_kwargs: dict[str, Any] | None = None) -> int:
        """Decisions between validation evaluations: 10-12 per unit (:func:`agents.algorithms.eval_freq`)."""
        if self.kind == "wall_clock":
            return ALGORITHMS[algo].eval_freq
        problem = problem_of_id(env_id, dict(env_kwargs or {})).name
        if self.kind == "quick":
            return max(1, quick_budget(algo, problem) // QUICK_EVALUATIONS)
        return eval_freq(algo, problem)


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
    test_episodes: int = TEST_EPISODES
    """Test episodes the selected and the final model are each scored on after training."""
    test_seed: int = TEST_SEED
    """Seed of the first of them (:mod:`agents.episode_sets`: never a validation or training seed)."""
    curve_test_episodes: int = CURVE_TEST_EPISODES
    """The first test episodes, also scored at every validation evaluation (the learning curve on test episodes)."""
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
    """Points of each problem's optimal curve (the figure of its paper that the curve reproduces)."""
    presets: tuple[str, ...] = ALL_PRESETS
    curves: tuple[str, ...] = tuple(name for name, problem in PROBLEMS.items() if problem.curve_name is not None)
    """The problems whose optimal curve the protocol computes (default: every problem that has one)."""
    evaluations: tuple[EvaluationJob, ...] = ()
    """Policies scored on the tracks' episode sets, after the training."""
    errata: tuple[str, ...] | None = None
    """The problems whose errata the protocol computes (``None``: every problem with a preset in ``presets``)."""
    budget: Budget = Budget()
    """What every agent of the protocol trains for (decisions, or the old wall-clock)."""

    @property
    def wall_clock(self) -> float | None:
        """Seconds of wall-clock per agent of a wall-clock protocol (``None``: budgets in decisions)."""
        return self.budget.seconds if self.budget.kind == "wall_clock" else None

    @property
    def errata_problems(self) -> tuple[str, ...]:
        """The problems whose errata files the protocol writes (those whose :meth:`Problem.errata` is not ``None``)."""
        if self.errata is not None:
            return self.errata
        return tuple(name for name, problem in PROBLEMS.items() if set(problem.presets) & set(self.presets))


def load_protocol(name: str, path: Path = PROTOCOLS_FILE) -> Protocol:
    """The protocol ``name`` of the data file ``path``, checked against its schema and expanded into jobs."""
    spec = read_protocols(path)[name]
    budget = protocol_budget(spec)
    training = tuple(job for row in spec["training"] for job in row_jobs(row, budget))
    track_training, evaluations = track_jobs(spec["tracks"], budget, training) if "tracks" in spec else ((), ())
    given: dict[str, Any] = {key: tuple(spec[key]) for key in ("curves", "errata") if key in spec}
    if spec.get("presets", "all") != "all":
        given["presets"] = tuple(spec["presets"])
    return Protocol(
        name,
        training + track_training,
        curve_points=spec["curve_points"],
        evaluations=evaluations,
        budget=budget,
        **given,
    )


def protocol_budget(spec: dict[str, Any]) -> Budget:
    """The :class:`Budget` of a checked protocol: ``wall_clock`` seconds (the old protocols) or ``budget``."""
    episodes = {key: int(spec[key]) for key in ("validation_episodes", "test_episodes") if key in spec}
    if spec.get("wall_clock") is not None:
        return Budget("wall_clock", float(spec["wall_clock"]), **episodes)
    return Budget(str(spec.get("budget", "yaml")), **episodes)


PROTOCOLS: dict[str, Callable[[], Protocol]] = {name: partial(load_protocol, name) for name in protocol_names()}
"""Every protocol of the data file by name, each built when called."""


def quick_protocol() -> Protocol:
    """The README's main job (``quick`` in ``experiments/protocols.yml``)."""
    return load_protocol("quick")


def full_protocol() -> Protocol:
    """Every preset x algorithm x 3 seeds, the searched and guided rows, the tracks (``full`` in the data file)."""
    return load_protocol("full")


def budgeted(env_id: str, algo: str, seed: int, budget: Budget, **fields: Any) -> TrainingJob:
    """An agent trained for ``budget``, validated on its validation episodes and scored on its test episodes."""
    limit = TRAINING_SEED_LIMIT - MAX_TRAINING_ENVS
    if not 0 <= seed < limit:
        raise ValueError(f"seeds must lie in [0, {limit}) (their envs' seeds stay below the validation seeds), got {seed!r}")
    kwargs = dict(fields.get("env_kwargs", ()))
    job = TrainingJob(
        env_id,
        algo,
        seed,
        budget.decisions(env_id, algo, kwargs),
        budget.eval_freq(env_id, algo, kwargs),
        eval_episodes=budget.validation_episodes,
        test_episodes=budget.test_episodes,
        wall_clock_budget=budget.seconds if budget.kind == "wall_clock" else None,
    )
    return replace(job, **fields)


def algorithms(selector: list[str] | dict[str, list[str]]) -> tuple[str, ...]:
    """A row's algorithms: a list of names, or ``{with: [flags]}``: every algorithm with all those flags, in table order."""
    if isinstance(selector, dict):
        return tuple(name for name, spec in ALGORITHMS.items() if all(getattr(spec, flag) for flag in selector["with"]))
    return tuple(selector)


def presets(selector: str | list[str]) -> tuple[str, ...]:
    """A row's presets: ``all``, ``quick`` (each problem's quick presets) or a list of ids."""
    if selector == "all":
        return ALL_PRESETS
    if selector == "quick":
        return tuple(env_id for problem in PROBLEMS.values() for env_id in problem.quick_presets)
    return tuple(selector)


def row_jobs(row: dict[str, Any], budget: Budget) -> tuple[TrainingJob, ...]:
    """The agents of one training row of a protocol (in the order presets, then algorithms, then seeds)."""
    seeds = tuple(row["seeds"])
    if row["kind"] == "searched":
        return search_jobs(budget, seeds)
    if row["kind"] == "guided":
        return guided_jobs(budget, seeds)
    overrides = tuple(row.get("overrides", {}).items())
    steps = {key: row[key] for key in ("timesteps", "eval_freq") if key in row}
    return tuple(
        replace(budgeted(env_id, algo, seed, budget, overrides=overrides), **steps)
        for env_id in presets(row["presets"])
        for algo in algorithms(row["algorithms"])
        for seed in seeds
    )


def track_jobs(
    tracks: dict[str, Any], budget: Budget, rows: tuple[TrainingJob, ...] = ()
) -> tuple[tuple[TrainingJob, ...], tuple[EvaluationJob, ...]]:
    """The generalisation and robustness tracks of every problem (issue 11), as a protocol's ``tracks`` give them.

    Generalisation: each randomised family of a problem, its reference policies on its held-out set and,
    with ``training``, agents trained on the family (the selected model chosen on validation episodes), with
    their worst held-out episodes replayed. Robustness: each problem's quick presets under its default
    disturbance: the open-loop and the feedback optimum, the ``agents`` trained without the disturbance
    (``rows``: every agent of the protocol's training ``rows`` on those presets, pure RL and guided) and,
    with ``training``, agents trained under it; and each family under the same disturbance, its references and
    the generalisation track's agents (:func:`_family_robustness`).
    """
    training: list[TrainingJob] = []
    evaluations: list[EvaluationJob] = []
    for problem in PROBLEMS.values():
        _generalisation(problem, tracks["generalisation"], budget, training, evaluations)
        if problem.disturbance:
            _robustness(problem, tracks["robustness"], budget, rows, training, evaluations)
            if tracks["robustness"].get("families", False):
                _family_robustness(problem, tracks["robustness"], training, evaluations)
    return tuple(training), tuple(evaluations)


def _family_robustness(
    problem: Any, spec: dict[str, Any], training: list[TrainingJob], evaluations: list[EvaluationJob]
) -> None:
    """Each family of the problem under its default disturbance: its robustness references and its observed agents.

    Issue 28 asks the distilled policy's score under the default disturbance, beside the pure-RL and optimal rows
    of the family (item 5): the family's held-out starts, joints and targets, each episode disturbed, scored
    against its nominal optimum and its clairvoyant bound. The family's agents are the generalisation track's
    (pure RL and distilled, trained undisturbed; the hidden-parameter rows are not scored here).
    """
    for family in problem.families:
        agents = [job.name for job in training if job.env_id == family and not job.tag and not job.env_kwargs]
        evaluations += _disturbed(problem, family, spec["episodes"], agents)


def _disturbed(problem: Any, env_id: str, count: int, agents: list[str]) -> list[EvaluationJob]:
    """``env_id``'s held-out episodes under the problem's default disturbance: its robustness references, then ``agents``."""
    disturbed = tuple(sorted(problem.disturbance.items()))
    jobs = [
        EvaluationJob(f"{env_id}__{policy}__disturbed", "robustness", env_id, disturbed, count, HELD_OUT_SEED, policy)
        for policy in problem.track_policies["robustness"]
    ]
    return jobs + [
        EvaluationJob(f"{agent}__disturbed", "robustness", env_id, disturbed, count, HELD_OUT_SEED, agent=agent)
        for agent in agents
    ]


def _generalisation(
    problem: Any, spec: dict[str, Any], budget: Budget, training: list[TrainingJob], evaluations: list[EvaluationJob]
) -> None:
    """One problem's generalisation track, appended to ``training`` and ``evaluations``."""
    held_out = HELD_OUT_EPISODES if spec["episodes"] == HELD_OUT else spec["episodes"]
    train = spec.get("training")
    for family in problem.families:
        for policy in problem.track_policies["generalisation"]:
            evaluations.append(
                EvaluationJob(f"{family}__{policy}", "generalisation", family, (), held_out, HELD_OUT_SEED, policy=policy)
            )
        if "distilled" in spec and problem.distillation is not None and problem.expert is not None:
            distilled = _distilled(problem, family, spec["distilled"], budget, held_out)
            training += distilled
            worst = spec["distilled"].get("worst", 0)
            for job in distilled if worst else ():  # where the distilled policy loses (issue 28), beside the optimum
                evaluations.append(
                    EvaluationJob(
                        f"{job.name}__worst", "generalisation", family, (), worst, HELD_OUT_SEED, agent=job.name, worst=worst
                    )
                )
        if "hidden" in spec:
            training += _hidden(problem, family, spec["hidden"], budget, held_out)
        if train is None:
            continue
        for algo in algorithms(train["algorithms"]):
            for seed in train["seeds"]:
                job = budgeted(family, algo, seed, budget, eval_episodes=train["validation_episodes"])
                training.append(replace(job, test_episodes=held_out, test_seed=HELD_OUT_SEED))
                worst = train["worst"]
                evaluations.append(
                    EvaluationJob(
                        f"{job.name}__worst", "generalisation", family, (), worst, HELD_OUT_SEED, agent=job.name, worst=worst
                    )
                )


def _distilled(problem: Any, family: str, spec: dict[str, Any], budget: Budget, held_out: int) -> list[TrainingJob]:
    """The agents that distil the problem's optimal feedback over ``family`` (:attr:`Problem.distillation`), one per seed.

    Guided agents (trained with the optimum, reported apart), scored on the family's held-out episodes.
    """
    algo, method = problem.distillation
    guided = (("method", method), *sorted(problem.distillation_settings.items()))
    overrides = tuple(sorted(problem.distillation_hyperparameters.items()))
    jobs = []
    for seed in spec["seeds"]:
        validation = spec["validation_episodes"]
        job = budgeted(family, algo, seed, budget, guided=guided, overrides=overrides, eval_episodes=validation)
        jobs.append(replace(job, test_episodes=held_out, test_seed=HELD_OUT_SEED))
    return jobs


HIDDEN = (("observe_parameters", False),)
"""The env keyword arguments of a family whose randomised quantities the policy does not observe."""

HIDDEN_TAG = "hidden"
"""The tag of the units trained and scored on a family with its parameters hidden (issue 28 item 3)."""


def history_wrappers(algo: str, env_id: str, length: int) -> list[dict[str, Any]]:
    """The block's wrappers of ``algo`` on ``env_id`` with an observation history of ``length`` decisions outermost."""
    block = load_hyperparams(algo, env_id)
    return [*list(block.get("env_wrapper") or []), {"envs.wrappers.ObservationHistory": {"length": int(length)}}]


def _hidden(problem: Any, family: str, spec: dict[str, Any], budget: Budget, held_out: int) -> list[TrainingJob]:
    """The agents of ``family`` with its parameters hidden: each given a history of its observations and actions.

    The policy must infer the joint from how it responds (issue 28 item 3): pure RL of ``spec["algorithms"]`` and,
    where the problem has one, its distillation, each with the block's wrappers and an
    :class:`envs.wrappers.ObservationHistory` of ``spec["history"]`` decisions, tagged :data:`HIDDEN_TAG`.
    """
    validation, length = spec["validation_episodes"], spec["history"]
    rows: list[tuple[str, dict[str, Any]]] = [(algo, {}) for algo in algorithms(spec["algorithms"])]
    if problem.distillation is not None and problem.expert is not None:
        algo, method = problem.distillation
        guided = (("method", method), *sorted(problem.distillation_settings.items()))
        rows.append((algo, {"guided": guided, "extra": tuple(sorted(problem.distillation_hyperparameters.items()))}))
    jobs = []
    for algo, fields in rows:
        overrides = (*fields.pop("extra", ()), ("env_wrapper", history_wrappers(algo, family, length)))
        for seed in spec["seeds"]:
            job = budgeted(
                family, algo, seed, budget, env_kwargs=HIDDEN, overrides=overrides, eval_episodes=validation, **fields
            )
            jobs.append(replace(job, test_episodes=held_out, test_seed=HELD_OUT_SEED, tag=HIDDEN_TAG))
    return jobs


def _robustness(
    problem: Any,
    spec: dict[str, Any],
    budget: Budget,
    rows: tuple[TrainingJob, ...],
    training: list[TrainingJob],
    evaluations: list[EvaluationJob],
) -> None:
    """One problem's robustness track (its quick presets under its default disturbance), appended to the lists."""
    disturbed = tuple(sorted(problem.disturbance.items()))
    count = spec["episodes"]
    agents = spec.get("agents", {"algorithms": [], "seeds": []})
    train = spec.get("training")
    for env_id in problem.quick_presets:
        if agents == ROWS:
            names = [job.name for job in rows if job.env_id == env_id and not job.env_kwargs and not job.tag]
        else:
            chosen = [(algo, seed) for algo in algorithms(agents["algorithms"]) for seed in agents["seeds"]]
            names = [budgeted(env_id, algo, seed, budget).name for algo, seed in chosen]
        evaluations += _disturbed(problem, env_id, count, names)
        if train is None:
            continue
        validation = train["validation_episodes"]
        for algo in algorithms(train["algorithms"]):
            for seed in train["seeds"]:
                job = budgeted(env_id, algo, seed, budget, eval_episodes=validation, env_kwargs=disturbed)
                training.append(replace(job, test_episodes=count, test_seed=HELD_OUT_SEED, tag="disturbed"))


def guided_jobs(budget: Budget, seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[TrainingJob, ...]:
    """Each fixed preset's guided agents, one per seed.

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
                jobs.append(budgeted(env_id, algo, seed, budget, guided=guided, overrides=overrides))
    return tuple(jobs)


def search_jobs(budget: Budget, seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[TrainingJob, ...]:
    """RL followed by the output-layer search (pure RL) on the problems' searched presets, one per seed.

    :attr:`Problem.searched_presets` names them; :mod:`agents.search` is the search. It runs in a share of a
    wall-clock budget only (the old protocols): a protocol budgeted in decisions has no searched row.
    """
    if budget.kind != "wall_clock":
        raise ValueError("a searched row needs a wall_clock protocol: the output-layer search runs in a share of its seconds")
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
                jobs.append(budgeted(env_id, SEARCH_ALGORITHM, seed, budget, search=settings))
    return tuple(jobs)
