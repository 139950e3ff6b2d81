r"""The time-optimal rest-to-rest problem of seed 000 as the generic layers see it.

Score of an episode: ``t_lp / t`` with ``t_lp = N* dt`` the discrete-time optimum of the very
environment from the episode's own start, target and joint (LP, :mod:`optimal.rest_to_rest.discrete`; 1.0 is
the best any policy can do there), and ``score_continuous = t_f* / t`` against the certified
continuous optimum of seed 000 (:mod:`optimal.rest_to_rest`; a goal box lets a policy beat it, so it
can exceed 1). An episode that never reaches the goal box scores 0 on both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np

from agents.policies import BoundPolicy, episode_step
from agents.problems.base import EXACT_CLONE, Outcome, PolicySpec, Problem, as_float_tuple
from agents.problems.rest_to_rest.expert import RestToRestExpert
from envs.models.visco_elastic import ViscoElasticJoint
from envs.rest_to_rest_task import RestToRestTask

if TYPE_CHECKING:
    from agents.rollout import EpisodeRecord


@dataclass(frozen=True)
class RestToRestEpisode:
    """All the optimum of one rest-to-rest episode depends on (hashable: the cache key)."""

    joint: ViscoElasticJoint
    """The episode's own joint (randomised or nominal)."""
    target: float
    """The episode's own displacement :math:`r_f` in m."""
    initial_state: tuple[float, float, float, float]
    """Decoupled state ``(r, phi, r', phi')`` at the reset (the current state when taken mid-way)."""
    settings: tuple[Any, ...]
    """What of the task defines the goal box and the clock: nominal joint and target (the box's
    scales), ``dt``, the time limit in steps and the tolerance."""
    task: RestToRestTask = field(compare=False, repr=False)
    """The environment's task, for the solvers (compared through ``settings``)."""
    elapsed_steps: int = 0
    """Steps of the env's clock already run when the episode was taken (0 at the reset): taken mid-way,
    :attr:`initial_state` is the current state and the time limit leaves :attr:`steps_left` steps."""

    @property
    def steps_left(self) -> int:
        """Steps before the env's time limit truncates the episode."""
        return int(self.task.max_steps) - self.elapsed_steps

    @property
    def parameters(self) -> dict[str, float]:
        """The joint as plain numbers, for the result files."""
        joint = self.joint
        return {"m": joint.m, "b": joint.b, "k": joint.k, "d": joint.d, "u_max": joint.u_max}


@dataclass(frozen=True)
class RestToRestOptimum:
    """The two yardsticks of one episode."""

    lp_steps: int
    """:math:`N^*`, least env steps to the goal box."""
    lp_time: float
    """:math:`N^* dt` in s."""
    lp_controls: np.ndarray = field(compare=False, repr=False)
    """The LP's optimal control sequence (one action per step)."""
    continuous_time: float = math.nan
    """Certified :math:`t_f^*` of seed 000 in s (NaN when the solver could not certify)."""
    certified: bool = False
    """Whether the continuous optimum carries its certificate."""
    continuous: Any = field(default=None, compare=False, repr=False)
    """The :class:`optimal.rest_to_rest.RestToRestSolution` itself."""
    discrete: Any = field(default=None, compare=False, repr=False)
    """The :class:`optimal.rest_to_rest.discrete.DiscreteOptimum` itself."""


def _open_loop(env: gym.Env, actions_of: Any) -> Any:
    from agents.reference import EpisodeOptimumPolicy

    return EpisodeOptimumPolicy(env, PROBLEM, actions_of)


def _from_the_start(policy: str, episode: RestToRestEpisode) -> None:
    """Refuse an episode taken mid-way for a sequence that exists only from the episode's start, at rest."""
    if episode.elapsed_steps:
        raise ValueError(
            f"the {policy!r} policy plays a sequence from the episode's start at rest, but it was first asked at step "
            f"{episode.elapsed_steps} (t = {episode.elapsed_steps * episode.task.dt:g} s) of an episode it did not see "
            "begin; ask it from the reset on (or use 'lp' or 'lp-open-loop', which start from any state)"
        )


def _continuous_actions(env: gym.Env, episode: RestToRestEpisode) -> np.ndarray:
    _from_the_start("optimal", episode)
    optimum = PROBLEM.optimum(episode)
    if not optimum.certified:
        raise RuntimeError(f"no certified optimum for this episode: {optimum.continuous.message}")
    return optimum.continuous.env_actions(episode.task.dt).reshape(-1).astype(np.float64)


class LPFeedbackPolicy(BoundPolicy):
    r"""The exact discrete-time optimum of the env as a feedback: :math:`N^*(x)` re-solved at every decision.

    Privileged, like every reference policy: it reads the measured decoupled state of the env it is
    bound to (not the observation) and the episode's joint and target as the env reports them, and
    plays the first action of an optimal sequence from there (:class:`optimal.rest_to_rest.feedback.
    RestToRestFeedback`, warm-started from its previous decision). On an undisturbed episode it
    arrives in exactly :math:`N^*` steps, as the open-loop LP sequence does; after a disturbance it
    re-plans from where the joint is. Where the goal box cannot be reached within the search
    horizon it pushes towards the target at full force. The episode is the env's
    (:class:`agents.policies.BoundPolicy`), not the caller's ``state``.
    """

    def __init__(self, env: gym.Env) -> None:
        """Bind to ``env``."""
        super().__init__(env)
        self._feedback: Any = None
        self.decisions: list[Any] = []
        """The decisions of the current episode (:class:`FeedbackDecision`, with their cost)."""

    def begin(self, step: int) -> None:
        """The LP feedback of the episode the env is in."""
        self._feedback = episode_feedback(PROBLEM.episode(self.env))
        self.decisions = []

    def act(self, step: int) -> float:
        """The optimal action from the env's current state."""
        state = self.env.unwrapped.state
        decision = self._feedback.decide(state)
        self.decisions.append(decision)
        return float(decision.action) if decision.success else math.copysign(1.0, self._feedback.target - state[0])


def episode_feedback(episode: RestToRestEpisode, hold: int = 1) -> Any:
    """The LP feedback of one episode (its joint, target and goal box), searching :func:`_search_horizon` steps.

    ``hold``: env steps each decision's action is held for. The ``lp`` reference policy, the guided
    expert and ``ejgym diagnose rest-to-rest`` all use it.
    """
    from optimal.rest_to_rest import RestToRestFeedback, RestToRestProblem

    problem = RestToRestProblem(episode.joint, episode.target, episode.task.discretisation(episode.target))
    return RestToRestFeedback(problem, max_steps=_search_horizon(episode), hold=hold)


def _search_horizon(episode: RestToRestEpisode) -> int:
    """How far the LP searches: the env's time limit, or 20 rigid-body times if longer (the bound may lie past it)."""
    task = episode.task
    return max(task.max_steps, math.ceil(20.0 * episode.joint.rigid_body_time(episode.target) / task.dt))


def _rigid_actions(env: gym.Env, episode: RestToRestEpisode) -> np.ndarray:
    from agents.policies import rigid_body_policy

    _from_the_start("rigid", episode)
    return rigid_body_policy(episode.joint, episode.target, episode.task.dt).actions


class RestToRestProblem(Problem):
    """Seed 000: move a visco-elastic two-mass joint from rest to rest in minimum time."""

    name = "rest-to-rest"
    title = "Rest-to-rest (seed 000)"
    presets = ("ViscoElasticRestToRestA-v0", "ViscoElasticRestToRestB-v0", "ViscoElasticRestToRestC-v0")
    quick_presets = ("ViscoElasticRestToRestA-v0",)
    families = ("ViscoElasticRestToRestRandom-v0",)
    # Behaviour cloning of the held LP feedback on its own noise-free episode, fitted to rounding: 200 epochs left
    # the fit loss at 0.0095 (case C; the clone never arrives), 2000 take it to 1e-15 and the clone replays the
    # expert's episode, arriving with the held optimum (A 0.9945, B and C 1.0; 40 s each, 2026-12-21 night,
    # docs/tuning.md "Rest-to-rest: a clone fitted to rounding"). Under the action noise of 0.2 the same 2000 epochs
    # end at 0.0043 and the clone scores 0.83. DAgger (the protocol's method until then: 0.986-0.989) aggregates
    # the learner's states, whose labels jump across the switching surfaces, and its fits stayed at 0.005-0.03.
    # The protocol's 9 units with 2000 epochs: fits of 0 to 6e-7, except C seed 1 at 2e-6, whose clone never arrives
    # (5000 epochs: 1.4e-9 and 1.0). So the fit runs until its loss is at most 1e-10 (20000 epochs at most): the 9
    # fits stop after 370-3110 epochs (1.4-10 s) at 3e-12 to 9e-11 and every clone arrives, A 0.9945, B and C 1.0
    # (2026-12-22, docs/tuning.md).
    guided_training = ("ppo", "bc")
    # PPO's fine-tuning from the clone, case A, 3 min, 2026-12-15: with the YAML's exploration (log std 0) and
    # learning rate (5e-4) every run (6 of 6) stopped arriving from the first evaluation after cloning on; with
    # log std -2 and 5e-5 both runs kept arriving (0.94-0.97 at the end; best 0.989, the clone, and 0.984).
    guided_settings: ClassVar[dict[str, Any]] = {**EXACT_CLONE, "log_std": -2.0, "budget_share": 0.5}
    guided_hyperparameters: ClassVar[dict[str, Any]] = {"learning_rate": "lin_5e-5"}
    # PPO's own exploration noise makes settling its optimum, not the optimum's pulse (docs/tuning.md,
    # "Rest-to-rest: a search on the deterministic policy, after PPO"): a row with the search after PPO.
    searched_presets = presets
    expert = staticmethod(partial(RestToRestExpert, feedback=episode_feedback))
    disturbance: ClassVar[dict[str, Any]] = {"force_noise": 0.1}
    """The robustness track's disturbance: Gaussian force noise of 10 % of u_max on every step."""
    track_policies: ClassVar[dict[str, tuple[str, ...]]] = {
        "generalisation": ("lp", "optimal"),
        "robustness": ("lp-open-loop", "lp"),
    }
    score_definition = (
        "rest-to-rest `t_lp / t`, the discrete-time optimum of the very environment (LP) over the policy's arrival "
        "time (1.0 is the best any policy can do in the env, 0 for an episode that never arrives); `t_f* / t` against "
        "the certified continuous optimum of seed 000, which a goal box lets a policy beat."
    )

    reference_schema: ClassVar[dict[str, Any]] = {
        "optimum": {"samples": {"switching_function": list}},
        "discrete": {"final_time": (int, float), "steps": int},
        "policies": {"lp": dict, "optimal": dict},
    }
    """What the report reads of a preset's reference file beyond what every problem's holds."""

    def __init__(self) -> None:
        """The policies: the two optima and the rigid-body baseline."""
        self.policies = {
            "optimal": PolicySpec(
                "optimal",
                "reference",
                "the certified continuous optimum of seed 000, the mean of u* over each step",
                lambda env: _open_loop(env, _continuous_actions),
            ),
            "lp": PolicySpec(
                "lp",
                "reference",
                "the exact discrete-time optimum of the env (LP), re-solved from the measured state at every decision",
                LPFeedbackPolicy,
            ),
            "lp-open-loop": PolicySpec(
                "lp-open-loop",
                "reference",
                "the LP's optimal sequence from the episode's start, played open loop",
                lambda env: _open_loop(env, lambda _, episode: PROBLEM.optimum(episode).lp_controls),
                in_references=False,
            ),
            "rigid": PolicySpec(
                "rigid",
                "baseline",
                "rigid-body bang-bang, one switch at half time, blind to the spring",
                lambda env: _open_loop(env, _rigid_actions),
            ),
        }

    def handles(self, env: gym.Env) -> bool:
        """Environments whose task is a :class:`RestToRestTask`."""
        return isinstance(getattr(env.unwrapped, "task", None), RestToRestTask)

    def episode(self, env: gym.Env) -> RestToRestEpisode:
        """The episode the env reports: its own joint, target and start, and the task's goal box and clock.

        Taken mid-way, from the current state, with the steps already run (:attr:`RestToRestEpisode.elapsed_steps`:
        the time limit leaves :attr:`RestToRestEpisode.steps_left`); the LP bound is then the one from there.
        """
        base = env.unwrapped
        task: RestToRestTask = base.task
        settings = (task.joint, task.target, task.dt, task.max_steps, as_float_tuple(task.tolerance))
        return RestToRestEpisode(
            joint=base.episode_joint,
            target=float(base.episode_target),
            initial_state=as_float_tuple(base.state),  # type: ignore[arg-type]
            settings=settings,
            task=task,
            elapsed_steps=episode_step(env),
        )

    def outcome(self, episode: Any, terminated: bool, truncated: bool, info: dict[str, Any]) -> Outcome:
        """Arrived when the goal box was reached; the target and joint go to the result file."""
        return Outcome(bool(info["is_success"]), {"target": episode.target, "parameters": episode.parameters})

    def start_options(self, state: Sequence[float], step: int) -> dict[str, Any]:
        """``initial_decoupled_state``: the joint's dynamics and the observation do not depend on time (``step`` unused).

        The episode keeps the env's target and joint (of a fixed preset; a family would draw new ones) and
        its time limit counts from the reset.
        """
        return {"initial_decoupled_state": [float(v) for v in state]}

    def solve(self, episode: Any) -> RestToRestOptimum:
        """The LP bound from the episode's start and the certified continuous optimum (from rest)."""
        from optimal.rest_to_rest import RestToRestProblem, solve_discrete_rest_to_rest, solve_rest_to_rest

        task, joint = episode.task, episode.joint
        # The bound may lie beyond the env's time limit (then no policy arrives and every score is 0,
        # but the bound is still reported): search up to 20 rigid-body times too.
        horizon = _search_horizon(episode)
        problem = RestToRestProblem(joint, episode.target, task.discretisation(episode.target))
        discrete = solve_discrete_rest_to_rest(problem, initial_state=np.asarray(episode.initial_state), max_steps=horizon)
        if not discrete.success:
            raise RuntimeError(f"no discrete-time optimum for this episode: {discrete.message}")
        continuous = solve_rest_to_rest(RestToRestProblem(joint, episode.target))
        return RestToRestOptimum(
            lp_steps=discrete.steps,
            lp_time=discrete.final_time,
            lp_controls=discrete.controls,
            continuous_time=continuous.final_time if continuous.certified else math.nan,
            certified=bool(continuous.certified),
            continuous=continuous,
            discrete=discrete,
        )

    def score(self, record: EpisodeRecord) -> dict[str, Any]:
        """``score = t_lp / t`` and ``score_continuous = t_f* / t`` (0 for an episode that never arrives)."""
        optimum = self.optimum(record.episode_spec)
        return {
            "score": optimum.lp_time / record.time if record.success else 0.0,
            "score_continuous": optimum.continuous_time / record.time if record.success else 0.0,
            "lp_time": optimum.lp_time,
            "lp_steps": optimum.lp_steps,
            "continuous_time": optimum.continuous_time,
        }

    def summary(self, records: Sequence[EpisodeRecord], scores: Sequence[dict[str, Any]]) -> dict[str, float]:
        """Medians of the arrival time and of both yardsticks (each episode has its own)."""
        reached = [r.time for r in records if r.success]
        return {
            "median_score_continuous": float(np.median([s["score_continuous"] for s in scores])),
            "median_time": float(np.median(reached)) if reached else math.nan,
            "lp_time": float(np.median([s["lp_time"] for s in scores])),
            "continuous_time": float(np.median([s["continuous_time"] for s in scores])),
        }

    def summary_line(self, summary: dict[str, float]) -> str:
        """Arrival time against both yardsticks."""
        arrived = "no episode arrived" if math.isnan(summary["median_time"]) else f"median time {summary['median_time']:.3f} s"
        return (
            f"  {arrived}; LP bound {summary['lp_time']:.3f} s; continuous optimum {summary['continuous_time']:.4f} s "
            f"(score vs it {summary['median_score_continuous']:.4f})"
        )

    errata_schema: ClassVar[dict[str, Any]] = {
        "three_switchings": {
            "joint": dict,
            "target": (int, float),
            "optimum": {"final_time": (int, float), "switching_times": list, "certified": bool},
            "three_switching": {"extremals": int, "best": {"final_time": (int, float), "switching_function": dict}},
            "lp": {"final_time": (int, float), "steps": int, "dt": (int, float)},
        }
    }
    """What the report reads of the errata file."""

    def errata(self) -> dict[str, Any]:
        """Seed 000's "always three switchings" against a lightly damped joint (:mod:`agents.problems.rest_to_rest.errata`)."""
        from agents.problems.rest_to_rest.errata import three_switchings_erratum

        return {"three_switchings": three_switchings_erratum()}

    def reference(self, env: gym.Env) -> dict[str, Any]:
        """The certified optimum sampled for Figs. 2-4 and the LP's sequence, from one solve of each."""
        optimum = self.optimum(self.episode(env))
        solution, discrete = optimum.continuous, optimum.discrete
        task = env.unwrapped.task
        t, x, u = solution.sample(400)
        return {
            "title": _case_title(task.joint),
            "dt": task.dt,
            "optimum": {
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
            },
            "discrete": {
                "steps": discrete.steps,
                "dt": discrete.dt,
                "final_time": discrete.final_time,
                "controls": discrete.controls,
                "success": discrete.success,
                "inflation": discrete.inflation,
                "inflation_below": discrete.inflation_below,
            },
        }


_EIGENVALUES = {"real-distinct": "real eigenvalues", "coincident": "coincident eigenvalues", "complex": "complex eigenvalues"}


def _case_title(joint: ViscoElasticJoint) -> str:
    """``'k = 0.5 N/m, d = 1 N s/m, real eigenvalues'`` from the joint itself."""
    return f"k = {joint.k:g} N/m, d = {joint.d:g} N s/m, {_EIGENVALUES[joint.eigenvalue_case]}"


PROBLEM = RestToRestProblem()
