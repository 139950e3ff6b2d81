r"""The time-optimal rest-to-rest problem of seed 000 as the generic layers see it.

Score of an episode: ``t_lp / t`` with ``t_lp = N* dt`` the discrete-time optimum of the very
environment from the episode's own start, target and joint (LP, :mod:`optimal.rest_to_rest.discrete`; 1.0 is
the best any policy can do there), and ``score_continuous = t_f* / t`` against the certified
continuous optimum of seed 000 (:mod:`optimal.rest_to_rest`; a goal box lets a policy beat it, so it
can exceed 1). An episode that never reaches the goal box scores 0 on both.

A disturbed episode also scores ``score_clairvoyant = N_c dt / t``: :math:`N_c` is the least number of steps in
which any control sequence could have brought the simulated plant into the goal box with the episode's realised
disturbance (force noise, impulse, mismatched plant) known in advance (:mod:`optimal.rest_to_rest.clairvoyant`),
so no causal policy arrives earlier and the score is at most 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from functools import partial
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from agents.policies import episode_step
from agents.problems.base import (
    MEASURED_CLONE,
    REST_TO_REST_DAGGER,
    Outcome,
    PolicySpec,
    Problem,
    StartSizing,
    StateProbe,
    as_float_tuple,
)
from agents.problems.records import EpisodeRecord
from agents.problems.rest_to_rest import starts
from agents.problems.rest_to_rest.episode import RestToRestDisturbance, RestToRestEpisode, RestToRestOptimum
from agents.problems.rest_to_rest.errata import three_switchings_erratum
from agents.problems.rest_to_rest.expert import RestToRestExpert
from agents.problems.rest_to_rest.policies import (
    LPFeedbackPolicy,
    continuous_actions,
    episode_feedback,
    lp_actions,
    open_loop,
    rigid_actions,
    search_horizon,
)
from envs.models.visco_elastic import ViscoElasticJoint
from envs.reset_options import NOMINAL_START
from envs.rest_to_rest_task import RestToRestTask
from optimal.rest_to_rest import RestToRestProblem, solve_discrete_rest_to_rest, solve_rest_to_rest
from optimal.rest_to_rest.clairvoyant import ClairvoyantBound, clairvoyant_steps

__all__ = ["PROBLEM", "RestToRest", "RestToRestEpisode", "RestToRestOptimum", "episode_feedback"]


class RestToRest(Problem):
    """Seed 000: move a visco-elastic two-mass joint from rest to rest in minimum time.

    (The agents' side of the problem; :class:`optimal.rest_to_rest.RestToRestProblem` is the solvers' statement
    of one instance of it.)
    """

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
    # The measured protocol (issue 26) clones 20 expert episodes from drawn starts (MEASURED_CLONE): the clone of the
    # paper's one episode above replays that episode and nothing else.
    guided_settings: ClassVar[dict[str, Any]] = {**MEASURED_CLONE, "log_std": -2.0}
    guided_hyperparameters: ClassVar[dict[str, Any]] = {"learning_rate": "lin_5e-5"}
    distillation_settings: ClassVar[dict[str, Any]] = REST_TO_REST_DAGGER
    # PPO's own exploration noise makes settling its optimum, not the optimum's pulse (docs/tuning.md,
    # "Rest-to-rest: a search on the deterministic policy, after PPO"): a row with the search after PPO.
    searched_presets = presets
    expert = staticmethod(partial(RestToRestExpert, feedback=episode_feedback))
    disturbance: ClassVar[dict[str, Any]] = {"force_noise": 0.1}
    """The robustness track's disturbance: Gaussian force noise of 10 % of u_max on every step."""
    speed_envs: ClassVar[dict[str, dict[str, Any]]] = {
        "rest_to_rest": {
            "env_id": "ViscoElasticRestToRest-v0",
            "env_kwargs": {},
            "against": {"single": ("CartPole-v1", 1.0), "vector": ("CartPole-v1", 2.0)},
        },
    }
    """Timed by ``ejgym bench envs`` beside CartPole (the goals: docs/results.md, "Speed of the environments")."""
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
                lambda env: open_loop(env, self, continuous_actions),
            ),
            "lp": PolicySpec(
                "lp",
                "reference",
                "the exact discrete-time optimum of the env (LP), re-solved from the measured state at every decision",
                lambda env: LPFeedbackPolicy(env, self),
            ),
            "lp-open-loop": PolicySpec(
                "lp-open-loop",
                "reference",
                "the LP's optimal sequence from the episode's start, played open loop",
                lambda env: open_loop(env, self, lp_actions),
                in_references=False,
            ),
            "rigid": PolicySpec(
                "rigid",
                "baseline",
                "rigid-body bang-bang, one switch at half time, blind to the spring",
                lambda env: open_loop(env, self, rigid_actions),
            ),
        }

    def start_sizing(self) -> StartSizing:
        """The sizing of the presets' start regions (:mod:`.starts`)."""
        return starts.start_sizing(self)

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

    def realised_disturbance(self, env: gym.Env) -> RestToRestDisturbance | None:
        """The plant, the impulse's step and kick and the force noise of every env step so far (``None``: undisturbed)."""
        base = env.unwrapped
        disturbances = base.task.disturbances
        if not disturbances.active:
            return None
        impulse = base.impulse_time is not None
        return RestToRestDisturbance(
            plant_joint=base.plant_joint,
            impulse_step=round(base.impulse_time / base.task.dt) if impulse else -1,
            impulse_velocity=float(disturbances.impulse[0]) if impulse else 0.0,
            force_noise=base.force_noise_drawn,
        )

    def solve(self, episode: Any) -> RestToRestOptimum:
        """The LP bound from the episode's start and the certified continuous optimum (from rest, at any position).

        The continuous optimum of seed 000 is from rest: a start at rest and undeformed at :math:`r_0` (a drawn
        start of the fixed presets) is the problem of the target :math:`r_f - r_0` from the origin, and it is
        solved for that; from any other start there is none (NaN, not certified). The LP bound starts from any state.
        """
        task, joint = episode.task, episode.joint
        # The bound may lie beyond the env's time limit (then no policy arrives and every score is 0,
        # but the bound is still reported): search up to 20 rigid-body times too.
        horizon = search_horizon(episode)
        problem = RestToRestProblem(joint, episode.target, task.discretisation(episode.target))
        discrete = solve_discrete_rest_to_rest(problem, initial_state=np.asarray(episode.initial_state), max_steps=horizon)
        if not discrete.success:
            raise RuntimeError(f"no discrete-time optimum for this episode: {discrete.message}")
        r0, *rest = episode.initial_state
        if any(rest):  # not at rest and undeformed: no continuous optimum of seed 000 from there
            return RestToRestOptimum(
                lp_steps=discrete.diagnostics.steps,
                lp_time=discrete.final_time,
                lp_controls=discrete.diagnostics.controls,
                discrete=discrete,
            )
        continuous = solve_rest_to_rest(RestToRestProblem(joint, episode.target - r0))
        certified = continuous.diagnostics.certified
        return RestToRestOptimum(
            lp_steps=discrete.diagnostics.steps,
            lp_time=discrete.final_time,
            lp_controls=discrete.diagnostics.controls,
            continuous_time=continuous.final_time if certified else math.nan,
            certified=bool(certified),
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

    def state_probe(self, env: gym.Env, period: int) -> StateProbe:
        """The LP feedback of the episode (no warm start: each state solved afresh); a unit move is the goal box's."""
        episode = self.episode(env)
        feedback = episode_feedback(episode, hold=period)

        def solve(state: np.ndarray) -> tuple[float, int] | None:
            feedback.reset()
            decision = feedback.decide(state)
            return (float(decision.action), int(decision.steps)) if decision.success else None

        half_widths = np.asarray(episode.task.goal_box(episode.target).half_widths, dtype=np.float64)
        return StateProbe(half_widths, "the goal box's half-width in each coordinate (Gaussian)", solve)

    def clairvoyant(self, record: EpisodeRecord) -> dict[str, Any] | None:
        """``score_clairvoyant = N_c dt / t`` (0 for an episode that never arrives), with :math:`N_c` and its LP counts.

        :math:`N_c` is searched up to the episode's own arrival step (feasible there: the episode's controls are a
        solution), or up to its last step if it never arrived (``clairvoyant_steps`` 0 when not reachable there).
        """
        if record.disturbance is None or record.disturbance.get("drawn") is None:
            return None
        bound = clairvoyant_bound(record)
        dt = record.episode_spec.task.dt
        found = record.success and bound.found
        return {
            "score_clairvoyant": bound.steps * dt / record.time if found else 0.0,
            "clairvoyant_steps": bound.steps,
            "clairvoyant_time": bound.steps * dt if bound.found else math.nan,
            "clairvoyant_inflation": bound.inflation,
            "clairvoyant_lps": bound.lps,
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
        return {"three_switchings": three_switchings_erratum()}

    def reference(self, env: gym.Env) -> dict[str, Any]:
        """The certified optimum sampled for Figs. 2-4 and the LP's sequence, from one solve of each.

        Of the nominal episode, the paper's: ``env`` is reset with ``options={"start": "nominal"}`` first.
        """
        env.reset(options=NOMINAL_START)
        optimum = self.optimum(self.episode(env))
        solution, discrete = optimum.continuous, optimum.discrete
        certificate, lp = solution.diagnostics, discrete.diagnostics
        task = env.unwrapped.task
        t, x, u = solution.sample(400)
        return {
            "title": _case_title(task.joint),
            "dt": task.dt,
            "optimum": {
                "final_time": solution.final_time,
                "switching_times": certificate.switching_times,
                "control_signs": certificate.control_signs,
                "alpha": certificate.alpha,
                "beta": certificate.beta,
                "certified": certificate.certified,
                "certificate_margin": certificate.certificate_margin,
                "residual": certificate.residual,
                "message": solution.message,
                "structure": certificate.structure,
                "samples": {"t": t, "state": x, "u": u, "switching_function": solution.switching_function(t)},
            },
            "discrete": {
                "steps": lp.steps,
                "dt": lp.dt,
                "final_time": discrete.final_time,
                "controls": lp.controls,
                "success": discrete.success,
                "inflation": lp.inflation,
                "inflation_below": lp.inflation_below,
            },
        }


_CLAIRVOYANT: dict[tuple[Any, ...], list[tuple[tuple[float, ...], ClairvoyantBound]]] = {}
"""Clairvoyant bounds solved in this process, by episode and drawn plant and impulse, each with the noise prefix
it depends on: :math:`N_c` depends on the noise of its first :math:`N_c` steps only, which a seed draws alike for
every policy (the noise does not depend on the actions), so every policy arriving later reuses it."""


def clairvoyant_bound(record: EpisodeRecord) -> ClairvoyantBound:
    """The clairvoyant bound of a disturbed record, from the cache when an equal episode and noise prefix was solved."""
    episode: RestToRestEpisode = record.episode_spec
    drawn: RestToRestDisturbance = record.disturbance["drawn"]  # type: ignore[index]
    if episode.elapsed_steps:
        raise ValueError(
            f"the clairvoyant bound needs the episode from its reset, got one taken at step {episode.elapsed_steps}"
        )
    steps = round(record.time / episode.task.dt)  # env steps taken (a decision may hold several)
    noise = drawn.force_noise
    if noise and len(noise) != steps:
        raise ValueError(f"the episode took {steps} env steps but its disturbance holds the noise of {len(noise)}")
    key = (episode, drawn.plant_joint, drawn.impulse_step, drawn.impulse_velocity)
    for prefix, bound in _CLAIRVOYANT.get(key, []):
        if bound.found and steps >= bound.steps and noise[: bound.steps] == prefix:
            return bound
        if not bound.found and not record.success and steps <= bound.limit and noise == prefix[:steps]:
            return replace(bound, limit=steps, lower_bounds=bound.lower_bounds[:steps])
    bound = _solve_clairvoyant(record, episode, drawn, steps)
    _CLAIRVOYANT.setdefault(key, []).append((noise[: bound.steps] if bound.found else noise, bound))
    return bound


def _solve_clairvoyant(
    record: EpisodeRecord, episode: RestToRestEpisode, drawn: RestToRestDisturbance, steps: int
) -> ClairvoyantBound:
    """Solve the bound of one record: the plant in its own coordinates, the goal box in the episode joint's."""
    joint, plant, task = episode.joint, drawn.plant_joint, episode.task
    grid = task.discretisation(episode.target)
    # The env simulates the plant in its own coordinates and reports r = r_plant + shift * phi (and the speeds alike).
    shift = joint.b / joint.total_mass - plant.b / plant.total_mass
    output = np.eye(4)
    output[0, 1] = output[2, 3] = shift
    r, phi, v, w = episode.initial_state
    start = (r - shift * phi, phi, v - shift * w, w)
    kick = (0.0, 0.0, plant.b / plant.total_mass * drawn.impulse_velocity, drawn.impulse_velocity)
    controls = None
    if record.success:
        period = int(record.disturbance["decision_period"])  # type: ignore[index]
        controls = np.repeat(np.asarray(record.disturbance["actions"], dtype=np.float64), period)[:steps]  # type: ignore[index]
    noise = np.asarray(drawn.force_noise, dtype=np.float64) / joint.u_max if drawn.force_noise else None
    return clairvoyant_steps(
        plant, grid.dt, grid.goal_box, start, steps, noise=noise, impulse_step=drawn.impulse_step, kick=kick,
        output=output, episode_controls=controls,
    )  # fmt: skip


_EIGENVALUES = {"real-distinct": "real eigenvalues", "coincident": "coincident eigenvalues", "complex": "complex eigenvalues"}


def _case_title(joint: ViscoElasticJoint) -> str:
    """``'k = 0.5 N/m, d = 1 N s/m, real eigenvalues'`` from the joint itself."""
    return f"k = {joint.k:g} N/m, d = {joint.d:g} N s/m, {_EIGENVALUES[joint.eigenvalue_case]}"


PROBLEM = RestToRest()
