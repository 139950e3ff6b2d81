"""What the generic layers need to know of a problem, as one typed object per problem.

A :class:`Problem` says which environments are its own, what the optimum of one episode is
(computed from the episode as the environment reports it, and cached by value), how an episode is
scored against it, and which reference and baseline policies it offers. Rollout, scoring,
evaluation, the benchmark and the report look problems up in :mod:`agents.problems` and never
compare a problem's name or import an environment class.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np

from agents.problems.records import EpisodeRecord

PolicyKind = Literal["reference", "baseline"]

MEASURED_CLONE: dict[str, Any] = {"episodes": 20, "action_noise": 0.1, "epochs": 2_000, "fit_tolerance": 1e-10}
"""Guided settings of behaviour cloning (``bc``) in the measured protocol (issue 26): the expert's episodes from 20
starts of the training seeds' draws (a fixed preset's start is drawn from its region, so one episode is one start
of many), each but the first under an action noise of 0.1 with the expert's labels (DART), fitted for 2000 epochs
at most (or until the fit loss is 1e-10). Set once for every problem, before any of its test episodes was scored."""

MEASURED_DAGGER: dict[str, Any] = {
    "iterations": 10,
    "episodes": 20,
    "beta": 1.0,
    "beta_decay": 0.5,
    "action_noise": 0.1,
    "max_queries": 12_000,
    "epochs": 300,
    "batch_size": 256,
    "validate_every": 50,
    "select": True,
    "log_std": -2.0,
}
"""Guided settings of DAgger (``dagger``) distilling the optimal feedback over a randomised family (issue 28):
10 iterations of 20 episodes of the family (its joints, targets and starts drawn from the training seeds), the
first the expert's own (beta 1, halved each iteration), every visited state labelled by the expert, 12 000 labels
in all, each refit 300 epochs on the whole dataset; the clone that validates best on the validation episodes is
kept, and the RL that follows starts from it with a small log std. Set once for every problem, from the expert's
cost per label (tens of ms) and before any test episode of a family was scored by a distilled policy."""

FAMILY_DAGGER: dict[str, Any] = {
    **MEASURED_DAGGER,
    "episodes": 60,
    "epochs": 100,
    "batch_size": 512,
    "learning_rate_final": 1e-5,
    "validate_every": 0,
}
"""DAgger with more episodes and shorter refits (issue 28, 2026-12-24): 10 iterations of 60 episodes, each refit 100
epochs on the whole dataset in batches of 512 with the learning rate decayed by a cosine from 1e-3 to 1e-5, each
refit validated once and the best of the 10 kept. Each problem sets its expert's budget (``max_queries``)."""

REST_TO_REST_DAGGER: dict[str, Any] = {**FAMILY_DAGGER, "max_queries": 60_000}
"""DAgger over the rest-to-rest family: :data:`FAMILY_DAGGER` (about 3,100 labels an iteration, at 7 ms a label).
Chosen on validation episodes only (seeds 10000-10049, one training seed, six variants; docs/tuning.md,
"Distilling over the rest-to-rest family: the observation near the goal"), with the family's observation holding
the goal errors at 3 and 30 goal boxes."""

ENERGY_PUMPING_DAGGER: dict[str, Any] = {**FAMILY_DAGGER, "max_queries": 36_000}
"""DAgger over the energy-pumping families: :data:`FAMILY_DAGGER` (3,600 labels an iteration). On 50 validation
episodes of the linear family (seeds 10000-10049, one training seed) its clone scored a median of 0.999 with 48 of
50 at 0.983 or more, where :data:`MEASURED_DAGGER`'s scored 0.998 with 10 of 50 below 0.97 (docs/tuning.md,
"Distilling over the energy-pumping family: more episodes per iteration"). The labels cost about 15 ms each off
the expert's own trajectory (linear family), so a unit's DAgger takes 10-15 min there."""

DISTILLATION_HYPERPARAMETERS: dict[str, Any] = {"learning_rate": "lin_5e-5"}
"""The RL after the distillation: the family's PPO block with a small learning rate, so that it refines the
distilled policy rather than replacing it (the guided rest-to-rest row's setting)."""

EXACT_CLONE: dict[str, Any] = {"episodes": 1, "action_noise": 0.0, "epochs": 20_000, "fit_tolerance": 1e-10}
"""Guided settings of behaviour cloning (``bc``) that clone the expert's own noise-free episode, fitted until the
fit loss is at most 1e-10 (20000 epochs at most): the clone then replays the expert's episode (docs/tuning.md,
"Fitted to a tolerance, not for a number of epochs")."""


@dataclass(frozen=True)
class PolicySpec:
    """A policy that is not learned, offered by a problem (``ejgym evaluate --policy NAME``)."""

    name: str
    """The name on the command line; ``'optimal'`` is the optimum of every problem."""
    kind: PolicyKind
    """``'reference'`` (an optimum, privileged: it reads the episode's parameters) or ``'baseline'``."""
    help: str
    """One line for ``--help`` and the report."""
    make: Callable[[gym.Env], Any]
    """Builds the policy (with SB3's ``predict``) bound to the environment it will act in."""
    in_references: bool = True
    """Whether the benchmark's reference unit of every preset scores it (a variant kept for one track: no)."""


@dataclass(frozen=True)
class Outcome:
    """How one episode ended, in physical units: the problem's own fields go to the result files."""

    success: bool
    """Whether the episode did what the task asks (reached the goal, ran to its final time)."""
    fields: dict[str, Any]
    """Problem-specific values (e.g. ``target`` and ``parameters``, or ``deflection``), JSON-ready."""


@dataclass(frozen=True)
class StateProbe:
    """The optimal feedback of one episode solved fresh from any state, and how far a unit move of the state is.

    ``ejgym diagnose precision --perturb`` moves each state a network visits by ``scale`` times a Gaussian in each
    coordinate and compares the feedback's action there with its action at the state itself.
    """

    scale: np.ndarray
    """Per coordinate of the env's ``state``: the move of one unit of perturbation."""
    unit: str
    """What one unit is, in words (``'the goal box's half-width in each coordinate'``)."""
    solve: Callable[[np.ndarray], tuple[float, int] | None]
    """``solve(state)``: the feedback's action from ``state`` and its number of steps to go (no warm start), or
    ``None`` where it finds none."""


@dataclass(frozen=True)
class StartSizing:
    """How ``ejgym bench starts`` sizes the seeded start regions of a problem's fixed presets (issue 26, item 1).

    A region has one size, its half-width around the nominal start, tried on the grid ``step, 2 step, ...``.
    The command replays the problem's :attr:`replay_policy` recorded on the nominal episode over the region's
    episodes, and checks the optimum's switching structure at the :attr:`probes` of the region.
    """

    step: float
    """The grid's step (in :attr:`unit`)."""
    unit: str
    """The size's unit, for the text output (``'m'``)."""
    symbol: str
    """The size's name, for the text output (``'delta'``)."""
    replay_policy: str
    """The name (a key of :attr:`Problem.policies`) of the open-loop optimum recorded on the nominal episode."""
    nominal_start: tuple[float, ...]
    """The start (as :attr:`structure_at` takes it) of the paper: the structure every region must keep."""
    region: Callable[[float], dict[str, Any]]
    """``region(size)``: the env keyword arguments of the region of that half-width around the nominal start."""
    probes: Callable[[float], list[tuple[float, ...]]]
    """``probes(size)``: the starts at which the structure is checked over the region of that size."""
    structure_at: Callable[[str, tuple[float, ...]], Hashable | None]
    """``structure_at(env_id, start)``: the optimum's switching structure from ``start`` (JSON-ready), or
    ``None`` where there is no optimum from there."""
    grid: str
    """The grid in words, for ``--help`` (problems that share it give the same words)."""
    rule: dict[str, float]
    """The grid's constants as the JSON output's ``rule`` states them (problems that share them give the same)."""


class Problem(ABC):
    """One optimal-control problem: its environments, its optimum per episode, its score, its policies."""

    name: ClassVar[str]
    """Registry key and the ``task`` field of the result files (``'rest-to-rest'``)."""
    title: ClassVar[str]
    """Heading of its part of the report."""
    presets: ClassVar[tuple[str, ...]]
    """The env ids of its fixed presets, in the benchmark's order."""
    quick_presets: ClassVar[tuple[str, ...]]
    """The presets on which the quick benchmark trains agents (every preset gets its references)."""
    score_definition: ClassVar[str]
    """One sentence: what the score of an episode is."""
    policies: dict[str, PolicySpec]
    """The reference and baseline policies, by name (set by each problem's ``__init__``)."""
    families: ClassVar[tuple[str, ...]] = ()
    """Env ids of its randomised families (the benchmark's generalisation track)."""
    disturbance: ClassVar[dict[str, Any]] = {}
    """The env keyword arguments of its default disturbance (the benchmark's robustness track; none: no track)."""
    track_policies: ClassVar[dict[str, tuple[str, ...]]] = {"generalisation": ("optimal",), "robustness": ("optimal",)}
    """The reference policies each track scores."""
    expert: ClassVar[Callable[..., Any] | None] = None
    """The optimal-feedback expert that behaviour cloning and DAgger imitate: ``expert(env, problem, period)``
    builds an :class:`agents.guided.experts.ProblemExpert`; ``None``: the problem has none."""
    distillation: ClassVar[tuple[str, str] | None] = ("ppo", "dagger")
    """The full protocol's distilled agents of this problem's families: ``(algorithm, guided method)``, trained with
    :attr:`distillation_settings` and :attr:`distillation_hyperparameters` (``None``: none; a problem without an
    :attr:`expert` or without families has none either)."""
    distillation_settings: ClassVar[dict[str, Any]] = MEASURED_DAGGER
    distillation_hyperparameters: ClassVar[dict[str, Any]] = DISTILLATION_HYPERPARAMETERS
    guided_training: ClassVar[tuple[str, str]] = ("ppo", "curriculum")
    """The full protocol's guided agents of this problem's presets: ``(algorithm, guided method)`` (:mod:`agents.guided`)."""
    guided_settings: ClassVar[dict[str, Any]] = {}
    """The guided method's settings in the full protocol (``--guided-set``; part of each job, so a change redoes it)."""
    guided_hyperparameters: ClassVar[dict[str, Any]] = {}
    """Hyperparameters of the RL that follows the guided pretraining in the full protocol (``--set``, on top of the YAML)."""
    guided_preset_settings: ClassVar[dict[str, dict[str, Any]]] = {}
    """Per preset (a key of :attr:`presets`): guided settings on top of :attr:`guided_settings`."""
    guided_preset_hyperparameters: ClassVar[dict[str, dict[str, Any]]] = {}
    """Per preset (a key of :attr:`presets`): hyperparameters on top of :attr:`guided_hyperparameters`."""
    searched_presets: ClassVar[tuple[str, ...]] = ()
    """Presets (keys of :attr:`presets`) whose full protocol adds a pure-RL row of PPO followed by the
    output-layer search on its deterministic policy (:mod:`agents.search`), 3 seeds, the same budget."""
    search_settings: ClassVar[dict[str, Any]] = {}
    """The search's settings there, on top of :data:`agents.search.SEARCH_DEFAULTS` (part of each job)."""
    curve_name: ClassVar[str | None] = None
    """The name of the problem's optimal curve over a parameter (its benchmark file), if it has one."""
    speed_envs: ClassVar[dict[str, dict[str, Any]]] = {}
    """What ``ejgym bench envs`` times beside Gymnasium's own envs, by the prefix of its ratios' names: each an
    ``env_id`` with its ``env_kwargs``, timed through ``gym.make`` and through its native vector env, and ``against``,
    per mode (``"single"``, ``"vector"``), the Gymnasium env its steps per second are divided by and the goal of that
    ratio (``None``: no goal). None: not timed."""

    # ------------------------------------------------------------------ environments
    @abstractmethod
    def handles(self, env: gym.Env) -> bool:
        """Whether ``env`` (wrapped or not) is one of this problem's environments."""

    @abstractmethod
    def episode(self, env: gym.Env) -> Hashable:
        """The episode ``env`` has just been reset to, as a hashable value: all its optimum depends on.

        Read from what the environment reports of its episode (its own target, parameters, initial
        state and settings), so that randomised episodes are each scored against their own optimum.
        Taken after the env has stepped, it must describe the rest of the episode -- from the current
        state, with the time left -- or refuse with a ``ValueError``; never the current state with
        the whole episode's horizon.
        """

    @abstractmethod
    def outcome(self, episode: Hashable, terminated: bool, truncated: bool, info: dict[str, Any]) -> Outcome:
        """The outcome of an episode from the ``info`` of its last step."""

    def start_options(self, state: Sequence[float], step: int) -> dict[str, Any]:
        """The ``reset(options=...)`` that start an episode part-way: in ``state`` at step ``step`` of its clock.

        ``state`` as the env's ``info["state"]`` reports it; used by the start-state curriculum
        (:mod:`agents.guided.curriculum`) to start episodes on the optimal trajectory.
        """
        raise NotImplementedError(f"the {self.title} problem cannot start its episodes part-way")

    def realised_disturbance(self, env: gym.Env) -> Any | None:
        """What the disturbances of ``env``'s current episode drew and hide from the policy, so far.

        E.g. the perturbed plant of a model mismatch, an impulse's step, the noise of every env step
        taken. The rollout asks after the reset (``None``: the episode has no disturbance) and again
        once the episode is over, and records the answer (:attr:`EpisodeRecord.disturbance`).
        """
        return None

    def start_sizing(self) -> StartSizing | None:
        """How ``ejgym bench starts`` sizes the start regions of the fixed presets; ``None``: no seeded starts."""
        return None

    # ------------------------------------------------------------------ the optimum
    @abstractmethod
    def solve(self, episode: Hashable) -> Any:
        """The optimum of one episode (not cached: use :meth:`optimum`)."""

    def optimum(self, episode: Hashable) -> Any:
        """The optimum of one episode, solved once per distinct episode (a cache keyed by value)."""
        key = (self.name, episode)
        if key not in _OPTIMA:
            _OPTIMA[key] = self.solve(episode)
        return _OPTIMA[key]

    # ------------------------------------------------------------------ scoring
    def state_probe(self, env: gym.Env, period: int) -> StateProbe | None:
        """The optimal feedback of ``env``'s current episode (held ``period`` env steps) as a :class:`StateProbe`.

        ``None`` (the default): the problem has no distance in its states to move them by (no goal box).
        """
        return None

    def clairvoyant(self, record: EpisodeRecord) -> dict[str, Any] | None:
        """The disturbed episode ``record`` scored against the best any policy could have done in it.

        The bound knows the realised disturbance (:attr:`EpisodeRecord.disturbance`) in advance, so no
        causal policy can beat it: ``{"score_clairvoyant": ... <= 1, ...}`` beside the nominal-optimum
        score. ``None``: the episode is not disturbed, or the problem has no such bound.
        """
        return None

    @abstractmethod
    def score(self, record: EpisodeRecord) -> dict[str, Any]:
        """``{"score": ..., ...}``: one episode against its own optimum (1.0 = optimal)."""

    @abstractmethod
    def summary(self, records: Sequence[EpisodeRecord], scores: Sequence[dict[str, Any]]) -> dict[str, float]:
        """Problem-specific medians over scored episodes, added to the generic summary."""

    @abstractmethod
    def summary_line(self, summary: dict[str, float]) -> str:
        """One line of ``ejgym evaluate``'s text output with those medians."""

    # ------------------------------------------------------------------ the benchmark's reference unit
    @abstractmethod
    def reference(self, env: gym.Env) -> dict[str, Any]:
        """The optimum of ``env``'s nominal episode, sampled for the report's tables and figures (JSON-ready)."""

    def curve(self, points: int) -> dict[str, Any]:
        """The optimum on ``points`` values of a parameter (e.g. Fig. 6 of seed 001), JSON-ready."""
        raise NotImplementedError(f"the {self.title} problem has no optimal curve")

    errata_schema: ClassVar[dict[str, Any]] = {}
    """What the report reads of the problem's errata file beyond what every errata file holds."""

    def errata(self) -> dict[str, Any] | None:
        """The errata of the problem's paper, computed by the project's solvers (JSON-ready), or ``None``.

        Each erratum is the paper's claim or formula set against what the solvers compute, with the
        evidence (the benchmark writes it to ``references/errata__<name>.json`` and the report states it
        from there). It must stay cheap: a few seconds, since every protocol computes it.
        """
        return None

    def policy(self, name: str, env: gym.Env) -> Any:
        """Policy ``name`` bound to ``env``; a ``ValueError`` naming this problem's policies otherwise."""
        if name not in self.policies:
            raise ValueError(
                f"policy {name!r} is not defined for the {self.title} problem; its policies: {', '.join(self.policies)}"
            )
        return self.policies[name].make(env)


_OPTIMA: dict[tuple[str, Hashable], Any] = {}
"""The optima solved in this process, by (problem, episode)."""


def cached_optima() -> dict[tuple[str, Hashable], Any]:
    """A copy of the optima solved so far (to hand them to worker processes)."""
    return dict(_OPTIMA)


def seed_optima(optima: dict[tuple[str, Hashable], Any]) -> None:
    """Add optima solved elsewhere (e.g. by the benchmark's main process) to this process's cache."""
    _OPTIMA.update(optima)


def clear_optima() -> None:
    """Forget every cached optimum (tests)."""
    _OPTIMA.clear()


def as_float_tuple(values: Any) -> tuple[float, ...]:
    """A hashable tuple of floats from an array or sequence."""
    return tuple(float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1))
