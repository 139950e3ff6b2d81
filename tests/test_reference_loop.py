"""Issue 27, item 9: the reference policies in the loop every stable-baselines3 user writes.

``action, _ = policy.predict(obs)`` passes no ``state`` and no ``episode_start``. The policies bound to an
env read their episode and its clock from the env, so that loop (and one that passes a stale state across
a reset, or a vectorised observation of shape ``(1, n)``) plays, step for step, what ``ejgym evaluate``'s
path (:func:`agents.evaluate.evaluate_named_policy`) plays on the same episode, and scores what it scores.
An episode taken mid-way (:meth:`agents.problems.Problem.episode`) is the rest of it, over the time left.

Known values: the optima quoted in the issue and the README's table (VSA linear springs at T = 2 s,
|phi(T)| = 0.973 rad and |q'(T)| = 1.875 rad/s; cubic springs at T = 4 s, 2.3741 rad) and seed 000's
certified N* = 182 steps for rest-to-rest A.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from agents.evaluate import evaluate_named_policy
from agents.problems import PROBLEMS, problem_of
from agents.problems.base import clear_optima
from agents.reference import make_policy
from agents.rollout import EpisodeRecord
from agents.scoring import score_episodes


def _short(problem_name: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The disturbed VSA feedback solves at every step: half a second of episode keeps it cheap."""
    if problem_name in ("energy-pumping", "throwing"):
        return {**kwargs, "final_time": 0.5}
    return kwargs


# The presets' start regions switched off: the paper's start at every seed (a preset draws its own, issue 26).
NOMINAL_START = {
    "rest-to-rest": {"start_range": None},
    "energy-pumping": {"initial_angle_range": None, "initial_rate_range": None},
    "throwing": {"initial_angle_range": None, "initial_rate_range": None},
}

# Every problem's quick preset with every policy name, nominal and under the robustness track's disturbance
# (which makes the VSA's 'optimal' the re-solving feedback), plus the cubic T = 4 s preset the issue measured.
CASES = [
    pytest.param(problem.quick_presets[0], kwargs, name, id=f"{problem.quick_presets[0]}-{label}-{name}")
    for problem in PROBLEMS.values()
    for label, kwargs in (
        ("nominal", NOMINAL_START[problem.name]),
        ("disturbed", _short(problem.name, dict(problem.disturbance))),
    )
    for name in problem.policies
] + [
    pytest.param(
        "VSAEnergyPumpingCubicT4-v0", NOMINAL_START["energy-pumping"], name, id=f"VSAEnergyPumpingCubicT4-v0-nominal-{name}"
    )
    for name in ("optimal", "open-loop")
]

KNOWN = {
    ("VSAEnergyPumpingLinearT2-v0", "optimal"): ("deflection", 0.973),
    ("VSAEnergyPumpingLinearT2-v0", "open-loop"): ("deflection", 0.973),
    ("VSAThrowingLinearT2-v0", "optimal"): ("link_velocity", 1.875),
    ("VSAThrowingLinearT2-v0", "open-loop"): ("link_velocity", 1.875),
    ("VSAEnergyPumpingCubicT4-v0", "optimal"): ("deflection", 2.3741),
    ("VSAEnergyPumpingCubicT4-v0", "open-loop"): ("deflection", 2.3741),
}
"""The known optima (issue 27, README) the nominal episodes of the open-loop optimum reach, to 5e-4 / 1e-3."""


def _plain_loop(
    env: gym.Env, policy: Any, expected: list[float], seed: int, batched: bool = False, state: Any = None, told: bool = True
) -> tuple[int, dict[str, Any], bool, bool, Any]:
    """One episode, asserting each action against ``expected``; ``told=False`` passes a stale state and no start."""
    observation, _ = env.reset(seed=seed)
    steps = 0
    while True:
        obs = observation[None, :] if batched else observation
        if told:
            action, _ = policy.predict(obs)
        else:
            action, state = policy.predict(obs, state=state, episode_start=np.zeros(1, dtype=bool))
        assert np.asarray(action).shape == ((1, 1) if batched else (1,))
        applied = float(np.clip(np.asarray(action).reshape(-1)[0], -1.0, 1.0))
        assert steps < len(expected), f"the episode goes on past evaluate's {len(expected)} steps"
        assert applied == expected[steps], f"step {steps}: {applied} against evaluate's {expected[steps]}"
        observation, _, terminated, truncated, info = env.step(np.asarray(action).reshape(1))
        steps += 1
        if terminated or truncated:
            return steps, info, bool(terminated), bool(truncated), state


def _scored(env: gym.Env, spec: Any, seed: int, steps: int, info: dict[str, Any], terminated: bool, truncated: bool) -> float:
    problem = problem_of(env)
    outcome = problem.outcome(spec, terminated, truncated, info)
    record = EpisodeRecord(
        0,
        seed,
        problem.name,
        steps,
        float(info["time"]),
        0.0,
        outcome.success,
        list(info["state"]),
        outcome.fields,
        episode_spec=spec,
    )
    return float(score_episodes([record])[0]["score"])


@pytest.mark.parametrize(("env_id", "kwargs", "name"), CASES)
def test_the_plain_predict_loop_plays_and_scores_what_evaluate_does(env_id, kwargs, name):
    """``action, _ = policy.predict(obs)``: evaluate's actions at every step, its final state, its score."""
    (expected,) = evaluate_named_policy(name, env_id, kwargs, episodes=1, seed=0, record_trajectory=True).episodes
    env = gym.make(env_id, **kwargs)
    policy = make_policy(name, env)
    env.reset(seed=0)
    spec = problem_of(env).episode(env)
    steps, info, terminated, truncated, _ = _plain_loop(env, policy, expected["actions"], seed=0)
    assert steps == expected["steps"] and info["time"] == expected["time"]
    np.testing.assert_array_equal(info["state"], expected["final_state"])
    assert _scored(env, spec, 0, steps, info, terminated, truncated) == expected["score"]
    # The feedbacks keep one decision per step of the episode (warm-started from the last), not one per call.
    nominal = kwargs == NOMINAL_START[problem_of(env).name]
    if hasattr(policy, "decisions"):
        assert len(policy.decisions) == steps
        assert all(d.warm for d in policy.decisions[1:]) or not nominal  # nominal: each decision on the last plan
    if hasattr(policy, "decision_seconds"):
        assert len(policy.decision_seconds) == steps
    if (env_id, name) in KNOWN and nominal:
        field, optimum = KNOWN[env_id, name]
        assert abs(info[field]) == pytest.approx(optimum, abs=5e-4 if optimum < 2 else 1e-3)


@pytest.mark.parametrize(
    ("env_id", "name"), [(problem.quick_presets[0], name) for problem in PROBLEMS.values() for name in problem.policies]
)
def test_a_vectorised_observation_of_one_copy_gets_the_same_actions(env_id, name):
    """``predict(obs[None, :])`` (a VecEnv of one): actions of shape (1, 1), the same as evaluate's."""
    (expected,) = evaluate_named_policy(name, env_id, episodes=1, seed=0, record_trajectory=True).episodes
    env = gym.make(env_id)
    steps, info, _, _, _ = _plain_loop(env, make_policy(name, env), expected["actions"], seed=0, batched=True)
    assert steps == expected["steps"]
    np.testing.assert_array_equal(info["state"], expected["final_state"])


@pytest.mark.parametrize(
    ("env_id", "name"),
    [((problem.families or problem.presets)[0], name) for problem in PROBLEMS.values() for name in problem.policies],
)
def test_a_reset_the_policy_is_not_told_of_starts_the_new_episode(env_id, name):
    """Two episodes (a randomised family's: different ones), the state passed on across the reset, no episode start."""
    expected = evaluate_named_policy(name, env_id, episodes=2, seed=0, record_trajectory=True).episodes
    env = gym.make(env_id)
    policy = make_policy(name, env)
    state = None
    for seed, episode in enumerate(expected):
        steps, info, _, _, state = _plain_loop(env, policy, episode["actions"], seed=seed, state=state, told=False)
        assert steps == episode["steps"]
        np.testing.assert_array_equal(info["state"], episode["final_state"])


@pytest.mark.parametrize(
    ("env_id", "name"),
    [
        (problem.quick_presets[0], name)
        for problem in PROBLEMS.values()
        for name, spec in problem.policies.items()
        if spec.kind == "reference" and name != "lp"  # the LP feedback solves its own LPs, warm-started (counted above)
    ]
    + [("VSAEnergyPumpingCubicT4-v0", "open-loop")],
)
def test_the_plain_loop_solves_the_optimum_once_per_episode(monkeypatch, env_id, name):
    """Not once per step from the current state (rest-to-rest 'optimal' did not finish an episode in 90 s)."""
    env = gym.make(env_id)
    problem = problem_of(env)
    solve, solved = type(problem).solve, []

    def counted(self: Any, episode: Any) -> Any:
        solved.append(episode)
        assert len(solved) == 1, f"the optimum was solved again, from {episode}"
        return solve(self, episode)

    clear_optima()
    monkeypatch.setattr(type(problem), "solve", counted)
    policy = make_policy(name, env)
    observation, _ = env.reset(seed=0)
    start = problem.episode(env)
    while True:
        action, _ = policy.predict(observation)
        observation, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert solved == [start]  # the episode's, from its start
    clear_optima()


def _replay(env: gym.Env, actions: list[float], steps: int) -> tuple[np.ndarray, dict[str, Any]]:
    observation, info = env.reset(seed=0)
    for action in actions[:steps]:
        observation, _, _, _, info = env.step(np.array([action], dtype=np.float32))
    return observation, info


def _finish(env: gym.Env, policy: Any, observation: np.ndarray) -> tuple[int, dict[str, Any]]:
    steps = round(env.unwrapped.elapsed_time / env.unwrapped.task.dt)
    while True:
        action, _ = policy.predict(observation)
        observation, _, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            return steps, info


def test_a_vsa_episode_taken_mid_way_is_the_rest_of_it_over_the_time_left():
    """Cubic springs, T = 4 s, at t = 1.62 s: 2.38 s left, from the state there (the issue: not the whole 4 s).

    Over the time left the optimum from there is the rest of the optimum (Bellman): a policy first asked
    there ends where evaluate's episode ends, at the README's optimum 2.3741 rad.
    """
    env_id, nominal = "VSAEnergyPumpingCubicT4-v0", NOMINAL_START["energy-pumping"]
    (expected,) = evaluate_named_policy("open-loop", env_id, nominal, episodes=1, seed=0, record_trajectory=True).episodes
    for name in ("open-loop", "optimal"):
        env = gym.make(env_id, **nominal)
        problem = problem_of(env)
        observation, info = _replay(env, expected["actions"], 162)
        episode = problem.episode(env)
        assert episode.final_time == pytest.approx(4.0 - 1.62, abs=1e-12) and episode.steps == 400 - 162
        assert episode.initial_state == tuple(info["state"]) and episode.dt == 0.01
        assert problem.optimum(episode).objective_value == pytest.approx(2.3741, abs=1e-3)
        steps, info = _finish(env, make_policy(name, env), observation)
        assert steps == 400 and abs(info["deflection"]) == pytest.approx(abs(expected["deflection"]), rel=1e-6)
        assert abs(info["deflection"]) == pytest.approx(2.3741, abs=1e-3)


def test_a_vsa_episode_taken_after_its_end_is_refused():
    env = gym.make("VSAThrowingLinearT2-v0", final_time=0.1)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.ones(1, dtype=np.float32))
    with pytest.raises(ValueError, match="the episode has ended"):
        problem_of(env).episode(env)


def test_a_rest_to_rest_episode_taken_mid_way_carries_the_steps_left():
    """Case A after 60 of the LP's steps: the LP from there arrives at N* = 182; the sequences from rest refuse."""
    env_id, nominal = "ViscoElasticRestToRestA-v0", NOMINAL_START["rest-to-rest"]
    (expected,) = evaluate_named_policy("lp-open-loop", env_id, nominal, episodes=1, seed=0, record_trajectory=True).episodes
    assert expected["steps"] == 182
    for name in ("lp", "lp-open-loop"):
        env = gym.make(env_id, **nominal)
        observation, info = _replay(env, expected["actions"], 60)
        episode = problem_of(env).episode(env)
        assert episode.elapsed_steps == 60 and episode.steps_left == env.unwrapped.task.max_steps - 60
        assert episode.initial_state == tuple(info["state"])
        steps, info = _finish(env, make_policy(name, env), observation)
        assert info["is_success"] and steps == 182
    for name in ("optimal", "rigid"):
        env = gym.make(env_id, **nominal)
        observation, _ = _replay(env, expected["actions"], 60)
        with pytest.raises(ValueError, match=rf"'{name}' policy .* first asked at step 60 \(t = 3 s\)"):
            make_policy(name, env).predict(observation)
