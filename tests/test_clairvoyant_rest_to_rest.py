"""The clairvoyant bound of disturbed rest-to-rest episodes (issue 28, item 4): exact, and never beaten by a policy."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the ids)
from agents.problems import problem_of
from agents.problems.rest_to_rest.problem import clairvoyant_bound
from agents.rollout import run_episodes
from agents.scoring import score_episodes
from envs.models.goal_box import GoalBox
from envs.models.visco_elastic import ViscoElasticJoint, zoh_step
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.wrappers import ActionRepeat
from optimal.rest_to_rest import RestToRestProblem, solve_discrete_rest_to_rest
from optimal.rest_to_rest.clairvoyant import clairvoyant_steps
from optimal.rest_to_rest.discrete import replay

GRID = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])


# ---------------------------------------------------------------------- without disturbance: the certified N*
@pytest.mark.parametrize(
    ("case", "start"),
    [("A", (0.0, 0.0, 0.0, 0.0)), ("B", (1.0, 0.05, 0.2, -0.1)), ("C", (-0.5, -0.02, -0.3, 0.2))],
)
def test_without_disturbance_the_bound_is_the_certified_optimum(case, start):
    """No noise, no kick, the episode's own plant: N_c is the discrete solver's N* from the same start."""
    env = ViscoElasticRestToRestEnv(case=case)
    grid = env.task.discretisation(env.episode_target)
    joint = env.episode_joint
    optimum = solve_discrete_rest_to_rest(RestToRestProblem(joint, env.episode_target, grid), initial_state=start)
    assert optimum.success
    bound = clairvoyant_steps(joint, grid.dt, grid.goal_box, start, grid.max_steps)
    assert bound.steps == optimum.diagnostics.steps
    assert replay(grid, joint, np.array(start), bound.controls)[0] == bound.steps  # enters the box there, not before
    final = _step_with_disturbance(joint, grid.dt, start, bound.controls, np.zeros(bound.steps), -1, None)
    box = grid.goal_box
    assert np.max(np.abs(final - box.center) / box.half_widths) == pytest.approx(bound.inflation, abs=1e-9)
    assert bound.inflation <= 1.0 and len(bound.lower_bounds) == bound.steps - 1 and min(bound.lower_bounds) > 1.0
    if start == (0.0, 0.0, 0.0, 0.0):
        assert bound.steps == 182  # case A from the paper's start (the certified N*)


# ---------------------------------------------------------------------- against an exhaustive search
def _exhaustive(joint, dt, box, noise, impulse_step, kick, most):
    """The least N with a grid sequence reaching the box, every sequence stepped as the env steps (None: beyond most)."""
    coefficients = joint.zoh(dt)
    for steps in range(1, most + 1):
        sequences = np.array(list(itertools.product(GRID, repeat=steps))).T
        r, phi, v, w = (np.zeros(sequences.shape[1]) for _ in range(4))
        for k in range(steps):
            if k == impulse_step:
                r, phi, v, w = r + kick[0], phi + kick[1], v + kick[2], w + kick[3]
            r, phi, v, w = zoh_step(r, phi, v, w, sequences[k] + noise[k], coefficients)
        if box.contains(np.stack([r, phi, v, w], axis=-1)).any():
            return steps
    return None


@pytest.mark.parametrize(
    ("target", "half_widths", "equal"),
    [((1.5, (0.05, 0.1, 0.1, 0.2), True)), ((1.0, (0.1, 0.1, 0.1, 0.1), False))],
)
@pytest.mark.parametrize("impulse", [False, True])
def test_the_lp_is_never_above_an_exhaustive_search_and_equal_where_the_grid_holds_an_optimum(
    target, half_widths, equal, impulse
):
    """dt = 0.5 s, noise of 0.1 u_max, a kick at step 2: every sequence of {-1, -1/2, 0, 1/2, 1} up to 7 steps."""
    joint, dt = ViscoElasticJoint(m=0.5, b=0.5, k=1.0, d=0.5), 0.5
    noise = 0.1 * np.random.default_rng(3).standard_normal(10)
    impulse_step, kick = (2, np.array([0.0, 0.0, 0.25, 0.5])) if impulse else (-1, np.zeros(4))
    box = GoalBox(np.array([target, 0.0, 0.0, 0.0]), np.array(half_widths))
    bound = clairvoyant_steps(joint, dt, box, np.zeros(4), 8, noise=noise, impulse_step=impulse_step, kick=kick)
    exhaustive = _exhaustive(joint, dt, box, noise, impulse_step, kick, 7)
    assert exhaustive is not None and bound.found
    assert bound.steps <= exhaustive
    if equal:  # the grid holds a sequence of the least length: the LP finds no shorter one
        assert bound.steps == exhaustive == 7
    else:  # a continuous control arrives a step before any grid sequence
        assert bound.steps == exhaustive - 1
    landed = _step_with_disturbance(joint, dt, np.zeros(4), bound.controls, noise, impulse_step, kick)
    assert box.contains(landed)  # the certificate lands in the box, stepped as the env steps


def _step_with_disturbance(joint, dt, start, controls, noise, impulse_step, kick):
    """The state after ``controls`` from ``start`` with the known noise and kick, by the env's own step function."""
    coefficients = joint.zoh(dt)
    r, phi, v, w = start
    for k, u in enumerate(controls):
        if k == impulse_step:
            r, phi, v, w = r + kick[0], phi + kick[1], v + kick[2], w + kick[3]
        r, phi, v, w = zoh_step(r, phi, v, w, float(u) + noise[k], coefficients)
    return np.array([r, phi, v, w])


# ---------------------------------------------------------------------- never above the causal optimal feedback
DEFORMED = {"initial_decoupled_state": [1.0, 0.8, 0.5, -0.4]}
"""A start far from rest and deformed: the plant's coordinates differ from the reported ones under a mismatch."""
DISTURBED = [
    ({"force_noise": 0.1}, 1, None),
    ({"force_noise": 0.1, "impulse": (0.5, (2.0, 6.0))}, 1, None),
    ({"model_mismatch": 0.3}, 1, None),
    ({"model_mismatch": 0.3}, 1, DEFORMED),
    ({"model_mismatch": 0.3, "tolerance": (0.01, 0.5, 0.01, 0.5)}, 1, None),  # deflection at the goal moves r
    ({"force_noise": 0.1, "model_mismatch": 0.3, "impulse": (-0.5, (1.0, 4.0))}, 2, None),
]


@pytest.mark.parametrize(("disturbance", "repeat", "options"), DISTURBED)
def test_the_bound_is_never_above_the_optimal_feedbacks_arrival(disturbance, repeat, options):
    """The LP feedback (causal) on the realised episodes: 0 < score_clairvoyant <= 1 and N_c <= its arrival step.

    The certificate is checked in the env itself: replayed from the same seed (the noise does not depend on the
    actions), it enters the goal box at step N_c and not before.
    """
    env = gym.make("ViscoElasticRestToRestA-v0", **disturbance)
    if repeat > 1:
        env = ActionRepeat(env, repeat)
    problem = problem_of(env)
    records = run_episodes(problem.policy("lp", env), env, 2, seed=200, reset_options=options)
    scores = score_episodes(records)
    for record, score in zip(records, scores, strict=True):
        assert record.success
        dt = env.unwrapped.task.dt
        arrival = round(record.time / dt)
        assert len(record.disturbance["drawn"].force_noise) == (arrival if "force_noise" in disturbance else 0)
        assert record.disturbance["decision_period"] == repeat
        assert 0.0 < score["score_clairvoyant"] <= 1.0
        assert 0 < score["clairvoyant_steps"] <= arrival
        assert score["score_clairvoyant"] == pytest.approx(score["clairvoyant_steps"] / arrival, rel=1e-12)
        bound = clairvoyant_bound(record)
        assert bound.source == "lp" and bound.inflation < 1.0 - 1e-6
        assert _replayed_arrival(disturbance, record.seed, options, bound.controls) == bound.steps


def _replayed_arrival(disturbance, seed, options, controls):
    """The step at which ``controls`` enter the goal box in a fresh env reset with ``seed`` (0: never)."""
    env = gym.make("ViscoElasticRestToRestA-v0", **disturbance).unwrapped
    env.reset(seed=seed, options=options)
    for step, u in enumerate(controls, start=1):
        _, _, terminated, truncated, _ = env.step(np.array([u], dtype=np.float32))
        if terminated:
            return step
        if truncated:
            return 0
    return 0


def test_the_env_keeps_the_noise_of_every_step_under_an_action_repeat():
    """force_noise_drawn is each env step's info noise, also those an ActionRepeat hides, and a reset clears it."""
    base = ViscoElasticRestToRestEnv(case="A", force_noise=0.1)
    base.reset(seed=5)
    seen = [base.step(np.array([0.3], dtype=np.float32))[4]["disturbance"]["force_noise"] for _ in range(7)]
    assert base.force_noise_drawn == tuple(seen) and len(set(seen)) == 7
    wrapped = ActionRepeat(ViscoElasticRestToRestEnv(case="A", force_noise=0.1), 3)
    wrapped.reset(seed=5)
    for _ in range(3):
        wrapped.step(np.array([0.3], dtype=np.float32))
    assert wrapped.unwrapped.force_noise_drawn[:7] == tuple(seen) and len(wrapped.unwrapped.force_noise_drawn) == 9
    wrapped.reset(seed=6)
    assert wrapped.unwrapped.force_noise_drawn == ()


def test_a_cached_bound_is_reused_only_for_the_same_noise_prefix():
    """Two policies arriving at different steps of one seed share its bound; the same episode with another seed's
    noise gets its own (from the paper's start, the episode is the same for every seed: only the noise differs)."""
    env = gym.make("ViscoElasticRestToRestA-v0", force_noise=0.1)
    held = ActionRepeat(gym.make("ViscoElasticRestToRestA-v0", force_noise=0.1), 3)
    problem = problem_of(env)
    nominal = {"start": "nominal"}
    first = run_episodes(problem.policy("lp", env), env, 1, seed=300, reset_options=nominal)[0]
    again = run_episodes(problem.policy("lp", held), held, 1, seed=300, reset_options=nominal)[0]
    other = run_episodes(problem.policy("lp", env), env, 1, seed=301, reset_options=nominal)[0]
    assert first.success and again.success and first.time != again.time and other.episode_spec == first.episode_spec
    assert clairvoyant_bound(again) is clairvoyant_bound(first)
    assert clairvoyant_bound(other) is not clairvoyant_bound(first)
    assert clairvoyant_bound(other) is clairvoyant_bound(other)  # and the cache answers it again


# ---------------------------------------------------------------------- undisturbed episodes have no bound
def test_an_undisturbed_episode_gets_no_clairvoyant_fields():
    env = gym.make("ViscoElasticRestToRestA-v0")
    problem = problem_of(env)
    env.reset(seed=0)
    assert problem.realised_disturbance(env) is None
    records = run_episodes(problem.policy("lp-open-loop", env), env, 2, seed=0)
    assert all(record.disturbance is None for record in records)
    for score in score_episodes(records):
        assert "score" in score and not [key for key in score if "clairvoyant" in key]
    disturbed = gym.make("ViscoElasticRestToRestA-v0", force_noise=0.1)
    disturbed.reset(seed=0)
    assert problem_of(disturbed).realised_disturbance(disturbed) is not None
