"""Every fixed preset draws its start at ``reset(seed=...)`` from its region; the paper's start stays one option away.

Issue 26, item 1: a fixed preset's test episodes must differ from its validation episodes, so each preset draws
its start from a small region around the paper's (:data:`envs.START_REGIONS`, sized by ``ejgym bench starts``),
``reset(options={"start": "nominal"})`` gives the paper's exact start, every episode is scored against its own
optimum, and the randomised families and the generic ids are the episodes they were.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import envs
from agents.problems import problem_of
from envs.rest_to_rest import ViscoElasticRestToRestEnv
from envs.rest_to_rest_vector import ViscoElasticRestToRestVectorEnv
from envs.vsa_energy_pumping import VSAEnergyPumpingEnv
from envs.vsa_vector import VSAEnergyPumpingVectorEnv
from experiments.commands import bench_starts
from optimal.rest_to_rest import RestToRestProblem, solve_rest_to_rest

REST_TO_REST = ["ViscoElasticRestToRestA-v0", "ViscoElasticRestToRestB-v0", "ViscoElasticRestToRestC-v0"]
VSA = [
    f"VSA{task}{spring}T{final_time}-v0"
    for task in ("EnergyPumping", "Throwing")
    for spring in ("Linear", "Cubic")
    for final_time in (2, 4)
]
PRESETS = REST_TO_REST + VSA

# Seed 000's certified optimum from the paper's start, and the LP's N* at dt = 0.05 s (docs/results.md).
PAPER = {
    "ViscoElasticRestToRestA-v0": (9.247380324, 182),
    "ViscoElasticRestToRestB-v0": (7.874675850, 156),
    "ViscoElasticRestToRestC-v0": (7.140746404, 142),
}


def _start(env_id: str, info: dict) -> np.ndarray:
    return np.asarray(info["state"], dtype=np.float64)


def _in_region(env_id: str, state: np.ndarray) -> bool:
    size = envs.START_REGIONS[env_id]
    if env_id in REST_TO_REST:
        return bool(-size <= state[0] <= size and np.all(state[1:] == 0.0))
    b = envs.VSA_RATE_SPREAD
    return bool(-size <= state[0] <= size and 1.0 - b <= state[1] <= 1.0 + b)


def test_every_fixed_preset_has_a_region():
    """The presets of the problems are the ids with a region, and nothing else has one."""
    assert sorted(envs.START_REGIONS) == sorted(PRESETS) == sorted(bench_starts.fixed_presets())


@pytest.mark.parametrize("env_id", PRESETS)
def test_seeds_draw_different_starts_inside_the_region(env_id):
    env = gym.make(env_id)
    starts = []
    for seed in (0, 1, 2, 10_000, 1_000_000):
        _, info = env.reset(seed=seed)
        start = _start(env_id, info)
        assert _in_region(env_id, start), (seed, start)
        starts.append(start)
    # pairwise different, and different from the nominal start
    assert len({tuple(s) for s in starts}) == len(starts)
    nominal = (0.0, 0.0, 0.0, 0.0) if env_id in REST_TO_REST else (0.0, 1.0)
    assert nominal not in {tuple(s) for s in starts}


def _trajectory_digest(env: gym.Env, seed: int, steps: int = 2000) -> str:
    """A digest of the observations, rewards and flags of ``steps`` random actions from ``reset(seed=seed)``."""
    digest = hashlib.sha256()
    actions = np.random.default_rng(12345).uniform(-1.0, 1.0, size=(steps, 1)).astype(np.float32)
    observation, info = env.reset(seed=seed)
    digest.update(observation.tobytes() + np.asarray(info["state"]).tobytes())
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        digest.update(observation.tobytes() + np.float64(reward).tobytes() + bytes([terminated, truncated]))
        if terminated or truncated:
            observation, info = env.reset()
            digest.update(observation.tobytes())
    return digest.hexdigest()


@pytest.mark.parametrize("env_id", PRESETS)
def test_the_same_seed_gives_the_same_episodes_bit_for_bit(env_id):
    first = _trajectory_digest(gym.make(env_id), 7)
    assert _trajectory_digest(gym.make(env_id), 7) == first
    assert _trajectory_digest(gym.make(env_id), 8) != first


@pytest.mark.parametrize("env_id", PRESETS)
def test_the_nominal_start_option_gives_the_papers_start(env_id):
    env = gym.make(env_id)
    for seed in (0, 3, None):
        _, info = env.reset(seed=seed, options={"start": "nominal"})
        expected = [0.0, 0.0, 0.0, 0.0] if env_id in REST_TO_REST else [0.0, 1.0]
        assert _start(env_id, info).tolist() == expected
    if env_id in VSA:  # the episode is the task's own, the paper's
        assert env.unwrapped.episode_task.initial_state.tolist() == [0.0, 1.0]


@pytest.mark.parametrize("env_id", REST_TO_REST)
def test_the_nominal_start_has_the_certified_numbers(env_id):
    env = gym.make(env_id)
    problem = problem_of(env)
    env.reset(seed=11, options={"start": "nominal"})
    optimum = problem.optimum(problem.episode(env))
    final_time, steps = PAPER[env_id]
    assert optimum.lp_steps == steps
    assert optimum.certified
    assert optimum.continuous_time == pytest.approx(final_time, abs=5e-9)
    reference = problem.reference(env)  # the benchmark's reference unit: the nominal episode
    assert reference["discrete"]["steps"] == steps
    assert reference["optimum"]["final_time"] == pytest.approx(final_time, abs=5e-9)


def test_the_reference_describes_the_nominal_episode_after_a_seeded_reset():
    env = gym.make("VSAEnergyPumpingLinearT2-v0")
    problem = problem_of(env)
    env.reset(seed=5)
    assert env.unwrapped.state.tolist() != [0.0, 1.0]
    reference = problem.reference(env)
    nominal = gym.make("VSAEnergyPumping-v0", spring="linear", final_time=2.0)  # the generic id: the nominal start
    nominal.reset(seed=5)
    assert reference["optimum"]["objective_value"] == problem.optimum(problem.episode(nominal)).objective_value
    assert env.unwrapped.state.tolist() == [0.0, 1.0]


@pytest.mark.parametrize("env_id", REST_TO_REST)
def test_the_continuous_optimum_of_a_start_offset_is_that_of_the_shorter_target(env_id):
    env = gym.make(env_id)
    problem = problem_of(env)
    _, info = env.reset(seed=21)
    r0 = float(info["state"][0])
    assert r0 != 0.0
    optimum = problem.optimum(problem.episode(env))
    joint = env.unwrapped.episode_joint
    independent = solve_rest_to_rest(RestToRestProblem(joint, env.unwrapped.episode_target - r0))
    assert independent.diagnostics.certified and optimum.certified
    assert optimum.continuous_time == independent.final_time
    nominal_time = PAPER[env_id][0]
    assert (optimum.continuous_time > nominal_time) == (r0 < 0.0)  # farther to go from behind the origin


def test_no_continuous_optimum_from_a_start_that_is_not_at_rest():
    env = gym.make("ViscoElasticRestToRestB-v0")
    problem = problem_of(env)
    env.reset(options={"initial_decoupled_state": [0.1, 0.0, 0.05, 0.0]})
    optimum = problem.optimum(problem.episode(env))
    assert not optimum.certified and math.isnan(optimum.continuous_time)
    assert optimum.lp_steps > 0  # the LP bound starts from any state
    with pytest.raises(RuntimeError, match="neither at rest nor undeformed"):
        problem.policies["optimal"].make(env).predict(np.zeros(4, dtype=np.float32), episode_start=np.ones(1, dtype=bool))


@pytest.mark.parametrize("env_id", PRESETS)
def test_bad_start_options_are_one_clear_line(env_id):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=r"options\['start'\] must be 'nominal'") as error:
        env.reset(options={"start": "paper"})
    assert "\n" not in str(error.value)
    state = "initial_decoupled_state" if env_id in REST_TO_REST else "initial_state"
    value = [0.0, 0.0, 0.0, 0.0] if env_id in REST_TO_REST else [0.0, 1.0]
    with pytest.raises(ValueError, match="not both"):
        env.reset(options={"start": "nominal", state: value})


def test_bad_region_arguments_name_themselves():
    with pytest.raises(ValueError, match="start_range must be None or a pair"):
        gym.make("ViscoElasticRestToRest-v0", start_range=(0.2, -0.2))
    with pytest.raises(ValueError, match="start_range must be None or a pair"):
        gym.make("ViscoElasticRestToRest-v0", start_range=(float("nan"), 0.2))
    with pytest.raises(ValueError, match=r"start_range = .* must keep every start within"):
        gym.make("ViscoElasticRestToRest-v0", start_range=(-1e300, 1e300))
    with pytest.raises(ValueError, match="initial_angle_range must be None or a pair"):
        gym.make("VSAEnergyPumping-v0", initial_angle_range=(0.5, -0.5))
    with pytest.raises(ValueError, match="on one side of 0 when the initial rate can be 0"):
        gym.make("VSAEnergyPumping-v0", initial_angle_range=(-0.5, 0.5), initial_rate=0.0, initial_deflection=0.3)


@pytest.mark.parametrize("env_id", PRESETS)
def test_a_start_region_keeps_the_observation_space(env_id):
    """A preset's observation space is the generic task's: shipped agents and their checks of the spaces still fit."""
    kwargs = dict(gym.spec(env_id).kwargs)
    kwargs.pop("start_range", None), kwargs.pop("initial_angle_range", None), kwargs.pop("initial_rate_range", None)
    generic = "ViscoElasticRestToRest-v0" if env_id in REST_TO_REST else "VSAEnergyPumping-v0"
    assert gym.make(env_id).observation_space == gym.make(generic, **kwargs).observation_space


@pytest.mark.parametrize("env_id", ["VSAThrowingCubicT4-v0", "VSAEnergyPumpingLinearT4-v0"])
def test_the_optimum_from_the_region_stays_inside_the_observation_bound(env_id):
    """The corners of a VSA box keep the fixed task's clipping bound of 100 scales (the largest energies)."""
    env = gym.make(env_id)
    problem = problem_of(env)
    task = env.unwrapped.task
    a, b = envs.START_REGIONS[env_id], envs.VSA_RATE_SPREAD
    for start in ((a, 1.0 + b), (-a, 1.0 + b)):
        env.reset(options={"initial_state": list(start)})
        _, x, _ = problem.optimum(problem.episode(env)).sample(np.linspace(0.0, task.final_time, 401))
        assert np.max(np.abs(x[:, 0])) / task.deflection_scale < task.observation_bound
        assert np.max(np.abs(x[:, 1])) / task.rate_scale < task.observation_bound


# Digests of 300 random actions after each of three seeded resets and 200 vector steps, computed on main at
# bdbf385 before the start regions were added (/tmp script of the change, kept here as its function below).
BEFORE = {
    ("ViscoElasticRestToRestRandom-v0", ()): "eeca1572fe13c3fa",
    ("ViscoElasticRestToRestRandom-v0", (("force_noise", 0.1),)): "feebab13b82e11d5",
    ("VSAEnergyPumpingLinearRandom-v0", ()): "a57581befbd265f3",
    ("VSAEnergyPumpingLinearRandom-v0", (("torque_noise", 0.2),)): "e69112d86013db55",
    # The cubic springs' torque, stiffness and amplitude no longer use ``**`` (2026-12-24: C's pow and NumPy's
    # vectorised power differ in the last bit on AVX-512 machines): the same episodes are drawn (their starts and
    # parameters hash as before), their steps differ in the last bits, so these two digests were recomputed.
    ("VSAEnergyPumpingCubicRandom-v0", ()): "96ac6a9d45788fe2",
    ("VSAEnergyPumpingCubicRandom-v0", (("torque_noise", 0.2),)): "dc3a0096771369a6",
    ("ViscoElasticRestToRest-v0", ()): "b54e612239562aea",
    ("ViscoElasticRestToRest-v0", (("force_noise", 0.1),)): "ef74cc21a6079e7f",
    ("VSAEnergyPumping-v0", ()): "c6c14725410ed62d",
    ("VSAEnergyPumping-v0", (("torque_noise", 0.2),)): "af2a0a59dc5d64db",
}


def _family_digest(env_id: str, kwargs: dict) -> str:
    env = gym.make(env_id, **kwargs)
    digest = hashlib.sha256()
    rng = np.random.default_rng(7)
    for seed in (0, 1, 10_000):
        observation, _ = env.reset(seed=seed)
        digest.update(observation.tobytes())
        for _ in range(300):
            observation, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, size=(1,)).astype(np.float32))
            digest.update(observation.tobytes())
            digest.update(np.float64(reward).tobytes())
            if terminated or truncated:
                observation, _ = env.reset()
                digest.update(observation.tobytes())
    vector = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    observation, _ = vector.reset(seed=5)
    digest.update(observation.tobytes())
    for _ in range(200):
        observation, *_ = vector.step(rng.uniform(-1, 1, size=(3, 1)).astype(np.float32))
        digest.update(observation.tobytes())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize(("env_id", "kwargs"), list(BEFORE))
def test_families_and_generic_ids_keep_their_episodes(env_id, kwargs):
    """The randomised families (and the generic ids, disturbed or not) draw exactly what they drew before."""
    assert _family_digest(env_id, dict(kwargs)) == BEFORE[(env_id, kwargs)]


def test_the_episodes_are_the_same_bits_without_the_machines_widest_vector_instructions():
    """NumPy picks its loops by the CPU (AVX-512 or not), and some of them round differently: every family's and
    generic id's trajectories must not depend on it. The same digests with AVX-512 disabled, in another process."""
    script = (
        "import sys; sys.path.insert(0, 'tests'); from test_seeded_starts import BEFORE, _family_digest; "
        "print(' '.join(_family_digest(e, dict(k)) for e, k in BEFORE))"
    )
    environment = {**os.environ, "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR", "PYTHONWARNINGS": "ignore"}
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", script], cwd=root, env=environment, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    here = [_family_digest(env_id, dict(kwargs)) for env_id, kwargs in BEFORE]  # with whatever this CPU has
    assert out.stdout.split() == here
    assert here == list(BEFORE.values())


@pytest.mark.parametrize(
    ("single_cls", "vector_cls", "env_id"),
    [(ViscoElasticRestToRestEnv, ViscoElasticRestToRestVectorEnv, env_id) for env_id in REST_TO_REST]
    + [(VSAEnergyPumpingEnv, VSAEnergyPumpingVectorEnv, env_id) for env_id in VSA],
)
def test_the_vector_env_draws_the_single_envs_starts(single_cls, vector_cls, env_id):
    """Copy ``i`` of ``reset(seed=s)`` starts where a single env reset with ``s + i`` does, autoresets included."""
    kwargs = dict(gym.spec(env_id).kwargs)
    kwargs["time_limit" if env_id in REST_TO_REST else "final_time"] = 0.3
    count = 3
    vector = vector_cls(num_envs=count, **kwargs)
    singles = [single_cls(**kwargs) for _ in range(count)]
    _, vector_info = vector.reset(seed=40)
    for i, env in enumerate(singles):
        _, info = env.reset(seed=40 + i)
        assert np.array_equal(info["state"], vector_info["state"][i])
    rng = np.random.default_rng(0)
    restart = np.zeros(count, dtype=bool)
    restarts = 0
    for _ in range(70):  # 0.3 s: several episodes of each copy, restarted by the (next-step) autoreset
        actions = rng.uniform(-1.0, 1.0, size=(count, 1)).astype(np.float32)
        _, _, terminated, truncated, vector_info = vector.step(actions)
        for i, env in enumerate(singles):
            if restart[i]:  # the vector copy restarted and ignored its action
                _, info = env.reset()
                restarts += 1
                done = False
            else:
                _, _, done_terminated, done_truncated, info = env.step(actions[i])
                done = done_terminated or done_truncated
            assert np.array_equal(info["state"], vector_info["state"][i])
            assert done == (terminated[i] or truncated[i])
            restart[i] = done
    assert restarts >= count


@pytest.mark.parametrize("env_id", REST_TO_REST)
def test_the_structure_is_kept_over_the_region(env_id):
    nominal = bench_starts.structure_at(env_id, (0.0,))
    assert nominal == ("three-switching", 3)
    for probe in bench_starts.probes(env_id, envs.START_REGIONS[env_id]):
        assert bench_starts.structure_at(env_id, probe) == nominal


REPLAY_SAMPLE = bench_starts.SIZING_EPISODES  # the rule itself: 30 episodes put linear T = 2 s at 0.914
FAST_REPLAY = [*REST_TO_REST, "VSAEnergyPumpingLinearT2-v0", "VSAThrowingLinearT2-v0"]


def _replay_median(env_id: str) -> float:
    actions = bench_starts.nominal_actions(env_id)
    kwargs = bench_starts.region_kwargs(env_id, envs.START_REGIONS[env_id])
    assert all(gym.spec(env_id).kwargs[name] == value for name, value in kwargs.items())  # the registered region
    return float(np.median(bench_starts.replay_scores(env_id, kwargs, actions, REPLAY_SAMPLE)))


@pytest.mark.parametrize("env_id", FAST_REPLAY)
def test_replaying_the_nominal_optimum_does_not_pass_for_a_policy(env_id):
    """The sizing rule: the nominal optimal sequence replayed on the 100 sizing episodes scores a median <= 0.9."""
    assert _replay_median(env_id) <= bench_starts.REPLAY_MEDIAN


@pytest.mark.slow
@pytest.mark.parametrize("env_id", [env_id for env_id in PRESETS if env_id not in FAST_REPLAY])
def test_replaying_the_nominal_optimum_does_not_pass_for_a_policy_slow(env_id):
    assert _replay_median(env_id) <= bench_starts.REPLAY_MEDIAN


def test_the_replay_of_the_nominal_episode_itself_scores_one():
    """The replayed sequence is the optimum: on the nominal start it arrives with the LP bound (the test above can fail)."""
    env_id = "ViscoElasticRestToRestA-v0"
    actions = bench_starts.nominal_actions(env_id)
    assert actions.size == PAPER[env_id][1]
    scores = bench_starts.replay_scores(env_id, {"start_range": (-1e-9, 1e-9)}, actions, 3)
    assert scores == [1.0, 1.0, 1.0]


@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRestA-v0", "ViscoElasticRestToRestC-v0"])
def test_the_rigid_baseline_plans_the_distance_from_the_drawn_start(env_id):
    """From a start at rest at r0 the rigid body must travel r_f - r0 (it planned r_f, and never arrived)."""
    from agents.evaluate import evaluate_named_policy
    from agents.problems.rest_to_rest.policies import rigid_body_policy

    evaluation = evaluate_named_policy("rigid", env_id, episodes=3, seed=1_000_000, record_trajectory=True)
    env = gym.make(env_id)
    for episode in evaluation.episodes:
        env.reset(seed=episode["seed"])
        r0 = float(env.unwrapped.state[0])
        assert r0 != 0.0
        task = env.unwrapped.task
        planned = rigid_body_policy(env.unwrapped.episode_joint, task.target - r0, task.dt).actions
        assert episode["actions"][: len(planned)] == pytest.approx(list(planned), abs=1e-6)
        assert episode["success"], episode["seed"]
