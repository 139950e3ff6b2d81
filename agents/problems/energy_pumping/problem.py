r"""VSA energy pumping of seed 001 (Sect. 4.4) as the generic layers see it.

Score of an episode: :math:`|\phi(T)| / \max|\phi(T)|` with the optimum of seed 001's indirect
method (:mod:`optimal.vsa`) for the episode's own joint, horizon and start. Every episode runs to
its final time, so every episode "arrives".

The throwing task of the same paper (:mod:`agents.problems.throwing`) is this class with another
objective.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from agents.policies import episode_step
from agents.problems.base import (
    ENERGY_PUMPING_DAGGER,
    MEASURED_CLONE,
    Outcome,
    PolicySpec,
    Problem,
    StartSizing,
    as_float_tuple,
)
from agents.problems.energy_pumping import starts
from agents.problems.energy_pumping.episode import PumpingEpisode, VSADisturbance
from agents.problems.energy_pumping.errata import seed_001_errata
from agents.problems.energy_pumping.expert import VSAExpert
from agents.problems.energy_pumping.policies import VSAFeedbackPolicy, open_loop, outward, stiff
from agents.problems.records import EpisodeRecord
from envs.models.vsa import preset_joint
from envs.reset_options import NOMINAL_START
from envs.vsa_task import VSATask
from optimal.vsa import PumpingProblem, optimal_curve, solve_indirect
from optimal.vsa.clairvoyant import ClairvoyantBound, ClairvoyantProblem, polish_with_policy, solve_clairvoyant

__all__ = ["PROBLEM", "PumpingEpisode", "VSADisturbance", "VSAProblem"]


class VSAProblem(Problem):
    """Seed 001: switch a VSA between a soft and a stiff spring to maximise an objective at a fixed final time."""

    name = "energy-pumping"
    title = "VSA energy pumping (seed 001)"
    objective: ClassVar[str] = "deflection"
    """The env's ``objective`` that makes an env this problem's."""
    achieved_label: ClassVar[str] = "abs(phi(T)) (rad)"
    """What the report's tables call the achieved objective."""
    presets = (
        "VSAEnergyPumpingLinearT2-v0",
        "VSAEnergyPumpingLinearT4-v0",
        "VSAEnergyPumpingCubicT2-v0",
        "VSAEnergyPumpingCubicT4-v0",
    )
    quick_presets = ("VSAEnergyPumpingLinearT2-v0",)
    families: ClassVar[tuple[str, ...]] = ("VSAEnergyPumpingLinearRandom-v0", "VSAEnergyPumpingCubicRandom-v0")
    # Behaviour cloning of the feedback optimum scores 0.999 on linear T2 before any RL (8 s; DAgger adds nothing
    # there: the clone stays on the expert's trajectory), 2026-12-15, agents/guided/imitation.py.
    guided_training: ClassVar[tuple[str, str]] = ("ppo", "bc")
    # No fine-tuning settings of their own: on the cubic spring at 4 s the clone scores 0.22 and PPO with its YAML
    # settings takes it to 0.60 in 3 min, but only to 0.25 with rest-to-rest's log std -2 and lr 5e-5 (seed 0, 2026-12-15).
    # The clone of the expert's noise-free episode fitted until its loss is at most 1e-10 (1110-1170 epochs, 13-15 s)
    # scores the expert's own episode: cubic T4 0.9974 (seeds 0, 1), linear T4 0.9993 (seed 0), where the default 10
    # episodes under action noise 0.2 fitted for 200 epochs gave the protocol 0.985-0.994 (2026-12-22, docs/tuning.md).
    guided_settings: ClassVar[dict[str, Any]] = dict(MEASURED_CLONE)  # 20 drawn starts (issue 26), not the paper's one
    distillation_settings: ClassVar[dict[str, Any]] = ENERGY_PUMPING_DAGGER
    expert = VSAExpert
    disturbance: ClassVar[dict[str, Any]] = {"torque_noise": 0.2}
    """The robustness track's disturbance: Gaussian torque noise of 0.2 N m on the link at every step (the preset
    springs' torque at the deflection scale is 1.4-5.7 N m for the linear pair)."""
    speed_envs: ClassVar[dict[str, dict[str, Any]]] = {
        "vsa_linear": {
            "env_id": "VSAEnergyPumping-v0",
            "env_kwargs": {"spring": "linear"},
            "against": {"single": ("Pendulum-v1", None)},
        },
        "vsa_cubic": {
            "env_id": "VSAEnergyPumping-v0",
            "env_kwargs": {"spring": "cubic"},
            "against": {"single": ("Pendulum-v1", 0.8), "vector": ("CartPole-v1", 0.5)},
        },
    }
    """Timed by ``ejgym bench envs`` beside Pendulum, and CartPole's vector env (Pendulum has none)."""
    track_policies: ClassVar[dict[str, tuple[str, ...]]] = {
        "generalisation": ("optimal",),
        "robustness": ("open-loop", "optimal"),
    }
    score_definition = "VSA energy pumping: `|phi(T)| / max |phi(T)|` against the optimum of seed 001's indirect method."
    curve_name: ClassVar[str | None] = "fig6"
    curve_horizon: ClassVar[float] = 4.0
    """The curve spans final times in ``(0, 4]`` s, as Fig. 6 of seed 001."""

    reference_schema: ClassVar[dict[str, Any]] = {
        "spring": str,
        "optimum": {"objective_value": (int, float), "potential_energy_stiff": (int, float)},
        "policies": {"optimal": dict},
    }
    """What the report reads of a preset's reference file beyond what every problem's holds."""
    curve_schema: ClassVar[dict[str, Any]] = {"final_times": list}
    """What the report reads of the curve file."""

    def __init__(self) -> None:
        """Bind the policies to this instance (subclasses share them)."""
        self.policies = {
            "optimal": PolicySpec(
                "optimal",
                "reference",
                "the optimum of seed 001's indirect method: open loop (each step holding the sign that holds for most "
                "of it), or re-solved at every decision when the env is disturbed",
                lambda env: VSAFeedbackPolicy(env, self) if env.unwrapped.task.disturbed else open_loop(env, self),
            ),
            "open-loop": PolicySpec(
                "open-loop",
                "reference",
                "the optimum of the episode's start played open loop, disturbed or not",
                lambda env: open_loop(env, self),
                in_references=False,
            ),
            "stiff": PolicySpec("stiff", "baseline", "never switch, u = +1", stiff),
            "outward": PolicySpec("outward", "baseline", "stiff while |phi| grows, soft while it shrinks", outward),
        }

    def start_sizing(self) -> StartSizing:
        """The sizing of the presets' start regions (:mod:`.starts`)."""
        return starts.start_sizing(self)

    def handles(self, env: gym.Env) -> bool:
        """VSA environments whose objective is this problem's."""
        task = getattr(env.unwrapped, "task", None)
        return isinstance(task, VSATask) and task.objective == self.objective

    def episode(self, env: gym.Env) -> PumpingEpisode:
        """The env's joint, its current state and the time left: the episode it has been reset to, or the rest of it.

        Taken ``k`` steps into the episode (``k > 0``), the rest of it as an episode of its own: from the
        current state over the final time ``(N - k) dt`` of its ``N - k`` steps left (the dynamics do not
        depend on time), as a reset at ``start_step`` would give; after the final time, a ``ValueError``.
        """
        base = env.unwrapped
        task: VSATask = base.episode_task  # the episode's own (the nominal task unless randomised)
        final_time, steps = float(task.final_time), int(task.steps)
        elapsed = episode_step(env)
        if elapsed:
            steps -= elapsed
            if steps <= 0:
                raise ValueError(
                    f"env: the episode has ended (step {elapsed} of {task.steps}); reset it before taking its episode"
                )
            final_time = steps * float(task.dt)
        return PumpingEpisode(
            joint=task.joint,
            final_time=final_time,
            initial_state=as_float_tuple(base.state),  # type: ignore[arg-type]
            objective=task.objective,
            dt=float(task.dt),
            steps=steps,
        )

    def outcome(self, episode: Any, terminated: bool, truncated: bool, info: dict[str, Any]) -> Outcome:
        """Every episode that ran to its final time counts as arrived; the final deflection and energies are kept."""
        fields = {
            "deflection": float(info["deflection"]),
            "link_velocity": float(info["link_velocity"]),
            "potential_energy_soft": float(info["potential_energy_soft"]),
            "potential_energy_stiff": float(info["potential_energy_stiff"]),
        }
        return Outcome(bool(terminated), fields)

    def start_options(self, state: Sequence[float], step: int) -> dict[str, Any]:
        """``initial_state`` at ``start_step``: the episode goes on to its final time with the whole episode's clock."""
        return {"initial_state": [float(v) for v in state], "start_step": int(step)}

    def realised_disturbance(self, env: gym.Env) -> VSADisturbance | None:
        """The plant the env steps and the noise torque of every env step of the episode (``None``: undisturbed).

        Both are drawn at the reset (:func:`envs.vsa_episodes.sample_episode`), so the answer is the same after the
        reset and once the episode is over; after a reset at ``start_step`` the noise is that of the steps left.
        """
        base = env.unwrapped
        if not base.task.disturbed:
            return None
        noise = base.torque_noise_drawn  # drawn at the reset, one torque per step of the whole episode's clock
        steps = int(base.episode_task.steps)
        return VSADisturbance(base.plant_joint, as_float_tuple(noise[noise.size - steps :]) if noise.size else ())

    def clairvoyant(self, record: EpisodeRecord) -> dict[str, Any] | None:
        """The episode against the best objective any control reaches knowing its plant and noise in advance.

        :mod:`optimal.vsa.clairvoyant`: the plant's certified optimum without noise; with noise, the direct method
        with the realised torques (a search over continuous switching times, cached per episode and noise: the same
        for every policy), polished once more from this policy's own schedule and never below its replay, so
        ``score_clairvoyant <= 1`` by construction. ``clairvoyant_tolerance``: the bound's relative tolerance
        (1e-9 for linear springs, closed form; ``rtol`` times the steps where the pieces are integrated).
        """
        drawn = (record.disturbance or {}).get("drawn")
        if drawn is None:
            return None
        episode: PumpingEpisode = record.episode_spec  # type: ignore[assignment]
        period = int(record.disturbance["decision_period"])  # type: ignore[index]
        commands = np.repeat(np.asarray(record.disturbance["actions"], dtype=np.float64), period)[: episode.steps]  # type: ignore[index]
        if commands.size != episode.steps:
            raise ValueError(f"record: {commands.size} commands for an episode of {episode.steps} env steps")
        problem = ClairvoyantProblem(
            drawn.plant, episode.initial_state, episode.dt, drawn.noise or (0.0,) * episode.steps, episode.objective
        )
        bound = polish_with_policy(problem, self.clairvoyant_bound(problem, episode), commands.tolist())
        achieved = self.achieved(record)
        return {
            "score_clairvoyant": achieved / bound.objective_value,
            "clairvoyant_objective": bound.objective_value,
            "clairvoyant_tolerance": bound.tolerance,
        }

    def clairvoyant_bound(self, problem: ClairvoyantProblem, episode: PumpingEpisode) -> ClairvoyantBound:
        """The bound of ``problem`` before any policy's schedule, solved once per distinct episode and noise.

        Started also from the nominal optimum's schedule, and from the plant's optimum's under a model mismatch.
        """
        if problem not in _BOUNDS:
            guesses = [self.optimum(episode)]
            if any(problem.noise) and problem.plant != episode.joint:
                guesses.append(self.optimum(replace(episode, joint=problem.plant)))
            schedules = [(float(s.control_signs[0]), s.switching_times) for s in guesses]
            _BOUNDS[problem] = solve_clairvoyant(problem, schedules)
        return _BOUNDS[problem]

    def solve(self, episode: Any) -> Any:
        """The indirect method of seed 001 (a :class:`optimal.vsa.PumpingSolution`)."""
        problem = PumpingProblem(episode.joint, episode.final_time, episode.initial_state, episode.objective)
        solution = solve_indirect(problem)
        if not solution.success:
            raise RuntimeError(f"no optimum for this VSA episode: {solution.message}")
        return solution

    def achieved(self, record: EpisodeRecord) -> float:
        r"""The objective the episode reached, :math:`|\phi(T)|` here."""
        return abs(float(record.outcome["deflection"]))

    def score(self, record: EpisodeRecord) -> dict[str, Any]:
        """``score = achieved / optimum`` and the optimum's stored energies."""
        optimum = self.optimum(record.episode_spec)
        achieved = self.achieved(record)
        return {
            "score": achieved / optimum.objective_value,
            "optimum": optimum.objective_value,
            "achieved": achieved,
            "optimal_potential_energy_soft": optimum.potential_energy_soft,
            "optimal_potential_energy_stiff": optimum.potential_energy_stiff,
        }

    def summary(self, records: Sequence[EpisodeRecord], scores: Sequence[dict[str, Any]]) -> dict[str, float]:
        """Medians of the achieved objective, the optimum and the stored energies."""
        return {
            "median_achieved": float(np.median([s["achieved"] for s in scores])),
            "optimum": float(np.median([s["optimum"] for s in scores])),
            "median_potential_energy_stiff": float(np.median([r.outcome["potential_energy_stiff"] for r in records])),
            "median_potential_energy_soft": float(np.median([r.outcome["potential_energy_soft"] for r in records])),
        }

    def summary_line(self, summary: dict[str, float]) -> str:
        """The achieved objective against the optimum."""
        return f"  median |objective(T)| {summary['median_achieved']:.4f}; optimum {summary['optimum']:.4f}"

    def curve(self, points: int) -> dict[str, Any]:
        """The optimum on ``points`` final times in ``(0, 4]`` s for the paper's linear and cubic springs (Fig. 6)."""
        times = np.linspace(self.curve_horizon / points, self.curve_horizon, points)
        curves: dict[str, Any] = {"final_times": times, "objective": self.objective}
        for spring in ("linear", "cubic"):
            curve = optimal_curve(preset_joint(spring), times, objective=self.objective)
            curves[spring] = {
                "max_deflection": curve.objective_values,
                "potential_energy_stiff": curve.potential_energy_stiff,
                "success": curve.success,
            }
        return curves

    errata_schema: ClassVar[dict[str, Any]] = {
        "table_1_cubic_c": {"points": [{"x": (int, float), "table_1": (int, float), "eq_28_quadrature": (int, float)}]},
        "energies": {"final_time": (int, float), "springs": dict},
    }
    """What the report reads of the errata file."""

    def errata(self) -> dict[str, Any] | None:
        """Seed 001's Table 1 cubic ``C(x)`` and Sect. 4.4's energies (:mod:`agents.problems.energy_pumping.errata`)."""
        return seed_001_errata()

    def reference(self, env: gym.Env) -> dict[str, Any]:
        """The optimum sampled on 401 points of ``[0, T]``, from one solve, of the nominal episode (the paper's).

        ``env`` is reset with ``options={"start": "nominal"}`` first (a preset draws its start otherwise).
        """
        env.reset(options=NOMINAL_START)
        task: VSATask = env.unwrapped.task
        solution = self.optimum(self.episode(env))
        t, x, u = solution.sample(np.linspace(0.0, task.final_time, 401))
        return {
            "title": f"{task.spring} springs, T = {task.final_time:g} s",
            "dt": task.dt,
            "spring": task.spring,
            "objective": task.objective,
            "optimum": {
                "final_time": solution.final_time,
                "objective_value": solution.objective_value,
                "max_deflection": solution.max_deflection,
                "final_deflection": solution.final_deflection,
                "max_link_velocity": solution.max_link_velocity,
                "switching_times": solution.switching_times,
                "control_signs": solution.control_signs,
                "potential_energy_soft": solution.potential_energy_soft,
                "potential_energy_stiff": solution.potential_energy_stiff,
                "success": solution.success,
                "message": solution.message,
                "samples": {"t": t, "state": x, "u": u},
            },
        }


_BOUNDS: dict[ClairvoyantProblem, ClairvoyantBound] = {}
"""The clairvoyant bounds solved in this process, by episode and noise (every policy's episodes of a seed share one)."""

PROBLEM = VSAProblem()
