"""The clairvoyant bound of disturbed VSA episodes (issue 28 item 4): optimal/vsa/clairvoyant.py and the problems."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_allclose

import envs  # noqa: F401  (registers the ids)
from agents.problems import problem_of
from agents.problems.energy_pumping.episode import VSADisturbance
from agents.problems.energy_pumping.problem import _BOUNDS
from agents.problems.records import EpisodeRecord
from agents.rollout import run_episodes
from agents.scoring import score_episodes
from envs.models.vsa import preset_joint
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from optimal.vsa import PumpingProblem, solve_indirect
from optimal.vsa.clairvoyant import CLOSED_FORM_TOLERANCE, ClairvoyantProblem, final_states, replay, solve_clairvoyant

FIELDS = {"score_clairvoyant", "clairvoyant_objective", "clairvoyant_tolerance"}


def _problem_of_record(record: EpisodeRecord) -> tuple[ClairvoyantProblem, list[float]]:
    episode, disturbance = record.episode_spec, record.disturbance
    drawn = disturbance["drawn"]
    noise = drawn.noise or (0.0,) * episode.steps
    problem = ClairvoyantProblem(drawn.plant, episode.initial_state, episode.dt, noise, episode.objective)
    commands = np.repeat(disturbance["actions"], disturbance["decision_period"])[: episode.steps]
    return problem, [float(u) for u in commands]


@pytest.mark.parametrize("objective", ["deflection", "link_velocity"])
def test_without_noise_the_direct_search_finds_the_certified_optimum(objective):
    """Zero torques: the search (no guesses, forced past the indirect shortcut) equals the indirect optimum."""
    joint = preset_joint("linear")
    start = (0.1, 0.9)
    optimum = solve_indirect(PumpingProblem(joint, 2.0, start, objective))
    problem = ClairvoyantProblem(joint, start, 0.01, (0.0,) * 200, objective)
    bound = solve_clairvoyant(problem, method="direct")
    assert bound.method == "direct" and bound.tolerance == CLOSED_FORM_TOLERANCE
    assert abs(bound.objective_value - optimum.objective_value) <= bound.tolerance * optimum.objective_value
    assert len(bound.switching_times) == len(optimum.switching_times)


def test_a_zero_drawn_noise_scores_against_the_nominal_optimum():
    """A record whose drawn noise is all zeros: the clairvoyant objective is the episode's certified optimum."""
    env = gym.make("VSAEnergyPumpingLinearT2-v0", torque_noise=0.2)
    problem = problem_of(env)
    record = run_episodes(problem.policy("open-loop", env), env, 1, seed=5)[0]
    episode = record.episode_spec
    record.disturbance["drawn"] = VSADisturbance(episode.joint, (0.0,) * episode.steps)
    fields = problem.clairvoyant(record)
    optimum = problem.optimum(episode).objective_value
    assert abs(fields["clairvoyant_objective"] - optimum) <= fields["clairvoyant_tolerance"] * optimum


def test_the_direct_method_beats_every_per_step_schedule_of_a_coarse_grid():
    """12 decisions of 0.1 s under the realised noise: all 2^12 sign schedules, stepped by the env's own step."""
    env = VSAEnergyPumpingEnv(spring="linear", final_time=1.2, torque_noise=0.4)
    env.reset(seed=11)
    problem = problem_of(env)
    drawn = problem.realised_disturbance(env)
    assert len(drawn.noise) == 120 and drawn.plant == env.task.joint
    schedules = np.array(list(itertools.product((-1.0, 1.0), repeat=12)))  # (4096, 12)
    commands = np.repeat(schedules, 10, axis=1)  # (4096, 120)
    phi = np.full(len(schedules), env.task.initial_state[0])
    rate = np.full(len(schedules), env.task.initial_state[1])
    for k, torque in enumerate(drawn.noise):  # the env's step on arrays (VSAEnergyPumpingEnv.step)
        phi, rate = drawn.plant.propagate_disturbed(phi, rate, commands[:, k], env.task.dt, torque)
    best = int(np.argmax(np.abs(phi)))
    exhaustive = float(np.abs(phi[best]))
    clairvoyant = ClairvoyantProblem(drawn.plant, tuple(env.task.initial_state), env.task.dt, drawn.noise)
    assert replay(clairvoyant, commands[best].tolist()) == pytest.approx(exhaustive, rel=1e-13)
    bound = solve_clairvoyant(clairvoyant)
    assert bound.objective_value >= exhaustive * (1.0 - bound.tolerance)
    # the bound is a schedule's objective: re-simulated with the env's step at its switching times, it holds
    fine = _resimulate(drawn, env.task.initial_state, env.task.dt, bound.first_control, bound.switching_times)
    assert fine == pytest.approx(bound.objective_value, rel=1e-12)


def _resimulate(drawn, state, dt, first, times, objective="deflection"):
    """A bang-bang schedule stepped piece by piece with the env's step, each env step cut at the switchings inside it."""
    phi, rate = (float(v) for v in state)
    for k, torque in enumerate(drawn.noise):
        start, end = k * dt, (k + 1) * dt
        cuts = [start, *[t for t in times if start < t < end], end]
        for a, b in itertools.pairwise(cuts):
            sign = first * (-1.0) ** sum(t <= a for t in times)
            phi, rate = drawn.plant.propagate_disturbed(phi, rate, sign, b - a, torque)
    return abs(phi) if objective == "deflection" else abs(rate)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "seeds"),
    [
        ("VSAEnergyPumpingLinearT2-v0", {"torque_noise": 0.2}, 3),
        ("VSAThrowingLinearT2-v0", {"torque_noise": 0.2}, 2),
        ("VSAEnergyPumpingLinearT2-v0", {"model_mismatch": 0.3}, 2),
    ],
)
def test_the_optimal_feedback_never_beats_its_clairvoyant_bound(env_id, kwargs, seeds):
    env = gym.make(env_id, **kwargs)
    problem = problem_of(env)
    records = run_episodes(problem.policy("optimal", env), env, seeds, seed=100)
    scores = score_episodes(records)
    for record, score in zip(records, scores, strict=True):
        assert FIELDS <= set(score)
        assert score["score_clairvoyant"] <= 1.0 + score["clairvoyant_tolerance"]
        assert score["clairvoyant_objective"] >= score["achieved"]
        clairvoyant, commands = _problem_of_record(record)
        assert replay(clairvoyant, commands) == score["achieved"]  # the env's own trajectory, bit for bit
        if "model_mismatch" in kwargs:  # the plant's certified optimum, from the env's own plant
            env.reset(seed=record.seed)  # the same draws again
            plant, episode = env.unwrapped.plant_joint, record.episode_spec
            optimum = solve_indirect(PumpingProblem(plant, episode.final_time, episode.initial_state, episode.objective))
            assert plant != episode.joint
            assert score["clairvoyant_objective"] == pytest.approx(optimum.objective_value, rel=1e-12)
        else:  # the search alone, before this policy's schedule is polished in, already reaches the feedback
            bound = _BOUNDS[clairvoyant]
            assert bound.objective_value >= score["achieved"] * (1.0 - score["clairvoyant_tolerance"])
            drawn = record.disturbance["drawn"]
            episode = record.episode_spec
            fine = _resimulate(
                drawn, episode.initial_state, episode.dt, bound.first_control, bound.switching_times, episode.objective
            )
            assert fine == pytest.approx(bound.objective_value, rel=1e-12)


def test_an_integrated_spring_pair_is_bounded_with_the_envs_integrator():
    """Cubic springs under noise: searched with RK4, reported by DOP853 at the env's rtol (tolerance rtol x steps)."""
    env = gym.make("VSAEnergyPumping-v0", spring="cubic", final_time=0.5, torque_noise=0.3)
    problem = problem_of(env)
    record = run_episodes(problem.policy("open-loop", env), env, 1, seed=3)[0]
    score = score_episodes([record])[0]
    assert score["clairvoyant_tolerance"] == pytest.approx(50 * env.unwrapped.plant_joint.rtol)
    assert score["score_clairvoyant"] <= 1.0 + score["clairvoyant_tolerance"]
    clairvoyant, commands = _problem_of_record(record)
    assert replay(clairvoyant, commands) == score["achieved"]
    bound = _BOUNDS[clairvoyant]
    assert bound.objective_value >= score["achieved"] * (1.0 - score["clairvoyant_tolerance"])
    drawn = record.disturbance["drawn"]
    fine = _resimulate(drawn, record.episode_spec.initial_state, 0.01, bound.first_control, bound.switching_times)
    assert fine == pytest.approx(bound.objective_value, rel=score["clairvoyant_tolerance"])
    # the search's RK4 model is the env's dynamics: on the bound's schedule it agrees with DOP853 (measured 1e-9)
    schedule = np.array([bound.switching_times])
    model = final_states(clairvoyant, [bound.first_control], schedule, accurate=False)
    assert_allclose(model, final_states(clairvoyant, [bound.first_control], schedule), rtol=1e-7)


def test_a_blended_policy_is_bounded_by_its_own_replay():
    """A policy that blends the springs (u = 0.3 throughout): the bound is at least what it reached."""
    env = gym.make("VSAEnergyPumpingLinearT2-v0", torque_noise=0.2)
    problem = problem_of(env)

    class Blend:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.array([0.3], dtype=np.float32), state

    record = run_episodes(Blend(), env, 1, seed=7)[0]
    fields = problem.clairvoyant(record)
    assert fields["clairvoyant_objective"] >= problem.achieved(record)
    assert fields["score_clairvoyant"] < 0.9  # never switching is far from the best


def test_an_undisturbed_episode_gets_no_clairvoyant_fields():
    env = gym.make("VSAEnergyPumpingLinearT2-v0")
    problem = problem_of(env)
    env.reset(seed=0)
    assert problem.realised_disturbance(env) is None
    record = run_episodes(problem.policy("optimal", env), env, 1, seed=0)[0]
    assert record.disturbance is None
    assert not FIELDS & set(score_episodes([record])[0])
    assert problem.clairvoyant(record) is None


def _stacked_rk4(problem: ClairvoyantProblem, state, first, times):
    """The search's RK4 model in its plain form: the stacked state, the joint's own torque at every stage."""
    plant, dt, last = problem.plant, problem.dt, problem.steps - 1
    for k, torque in enumerate(problem.noise):
        start, end = k * dt, (problem.final_time if k == last else (k + 1) * dt)
        inside = (times > start) & (times < end)
        cuts = np.sort(np.where(inside, times, end), axis=1)[:, : int(inside.sum(axis=1).max(initial=0))]
        edges = np.concatenate([np.full((len(state), 1), start), cuts, np.full((len(state), 1), end)], axis=1)
        switched = (times <= start).sum(axis=1)
        for piece in range(edges.shape[1] - 1):
            u = first * np.where((switched + piece) % 2 == 0, 1.0, -1.0)
            h = (edges[:, piece + 1] - edges[:, piece]) / 4

            def rhs(y, u=u, torque=torque):
                return np.stack([y[:, 1], -(plant.torque(y[:, 0], u) + torque) / plant.inertia], axis=1)

            for _ in range(4):
                k1 = rhs(state)
                k2 = rhs(state + 0.5 * h[:, None] * k1)
                k3 = rhs(state + 0.5 * h[:, None] * k2)
                k4 = rhs(state + h[:, None] * k3)
                state = state + (h[:, None] / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return state


@pytest.mark.parametrize("spring", ["cubic", "linear"])
def test_the_searchs_rk4_model_gives_the_bits_of_its_plain_form(spring):
    """The search's model of an integrated pair (angle and rate apart, each piece's spring weights once) is the
    plain RK4 of the joint's torque on the stacked state, bit for bit, on random schedules of 0 to 9 switchings
    (some inside one env step) under a drawn noise; a linear pair's stepped model (not the search's) too."""
    from optimal.vsa import clairvoyant

    assert clairvoyant.SEARCH_SUBSTEPS == 4  # the plain form above is written for it
    rng = np.random.default_rng(7)
    joint = preset_joint(spring)
    problem = ClairvoyantProblem(joint, (0.05, -0.2), 0.01, tuple(rng.normal(0.0, 0.3, 60)), "deflection")
    for count in range(10):
        times = np.sort(rng.uniform(0.0, problem.final_time, (5, count)), axis=1)
        if count >= 2:
            times[0, 1] = times[0, 0] + 0.001  # two switchings in one env step
        first = rng.choice([-1.0, 1.0], 5)
        start = np.broadcast_to(np.asarray(problem.initial_state), (5, 2)).copy()
        ours = clairvoyant._stepped_rk4(problem, start.copy(), first, times)
        np.testing.assert_array_equal(ours, _stacked_rk4(problem, start.copy(), first, times))
    if spring == "cubic":
        assert not problem.exact  # final_states(accurate=False) is this model for the cubic pair
