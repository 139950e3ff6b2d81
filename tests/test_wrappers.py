"""The action-repeat wrapper keeps the env's clock, physics and episode ends."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from envs.wrappers import ActionRepeat, DiscreteActions, EnergyWarmup


def test_action_repeat_sums_rewards_and_keeps_the_env_clock():
    plain = gym.make("ViscoElasticRestToRestA-v0", time_limit=1.0)
    wrapped = ActionRepeat(gym.make("ViscoElasticRestToRestA-v0", time_limit=1.0), repeat=4)
    plain.reset(seed=0)
    wrapped.reset(seed=0)
    action = np.array([0.7], dtype=np.float32)
    total = 0.0
    for _ in range(4):
        _, reward, *_ = plain.step(action)
        total += reward
    observation, reward, terminated, truncated, info = wrapped.step(action)
    assert reward == pytest.approx(total) and info["time"] == pytest.approx(0.2)
    assert np.array_equal(observation, plain.unwrapped.task.observe(plain.unwrapped._errors, plain.unwrapped._extras))
    steps = 1
    while not (terminated or truncated):
        *_, terminated, truncated, info = wrapped.step(action)
        steps += 1
    assert truncated and info["time"] == pytest.approx(1.0) and steps == 5


def test_action_repeat_stops_at_the_final_time():
    env = ActionRepeat(gym.make("VSAEnergyPumpingLinearT2-v0", final_time=0.07), repeat=4)
    env.reset(seed=0)
    assert not env.step(np.ones(1, dtype=np.float32))[2]
    *_, terminated, _, info = env.step(np.ones(1, dtype=np.float32))
    assert terminated and info["time"] == pytest.approx(0.07)


def test_action_repeat_rejects_bad_counts():
    with pytest.raises(ValueError, match="repeat"):
        ActionRepeat(gym.make("VSAEnergyPumping-v0"), repeat=0)


@pytest.mark.parametrize(
    ("measure", "reward"), [("objective", "dense"), ("total_energy", "dense"), ("total_energy", "terminal")]
)
@pytest.mark.parametrize("objective", ["deflection", "link_velocity"])
def test_energy_warmup_pays_the_final_energy_until_its_fraction_of_training(measure, reward, objective):
    """Warming up, the return is the energy reach at T minus the start's potential; after, the env's own rewards."""
    kwargs = {"spring": "cubic", "final_time": 0.5, "objective": objective, "reward_measure": measure, "reward": reward}
    plain = gym.make("VSAEnergyPumping-v0", **kwargs)
    wrapped = EnergyWarmup(gym.make("VSAEnergyPumping-v0", **kwargs), until=0.5)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(50, 1)).astype(np.float32)
    task = plain.unwrapped.task

    def returns(progress):
        wrapped.set_training_progress(progress)
        plain.reset(seed=0)
        wrapped.reset(seed=0)
        start = plain.unwrapped.state
        pairs = [(plain.step(a)[1], wrapped.step(a)[1]) for a in actions]
        return np.array(pairs), start, plain.unwrapped.state

    pairs, start, final = returns(0.2)
    assert np.array_equal(pairs[:-1, 0], pairs[:-1, 1])  # only the final step changes
    potential = task.energy_reach(*start) if measure == "total_energy" else task.objective_value(*start)
    potential = potential if reward == "dense" else 0.0  # a terminal reward pays the final value alone
    assert pairs[:, 1].sum() == pytest.approx(float(task.energy_reach(*final) - potential), rel=1e-10)
    assert pairs[:, 0].sum() == pytest.approx(float(task.objective_value(*final) - potential), rel=1e-10)
    for progress in (0.5, 0.9):
        pairs, *_ = returns(progress)
        assert np.array_equal(pairs[:, 0], pairs[:, 1])
    fresh = EnergyWarmup(gym.make("VSAEnergyPumping-v0", **kwargs))  # no trainer: the plain env
    fresh.reset(seed=0)
    plain.reset(seed=0)
    assert [fresh.step(a)[1] for a in actions] == [plain.step(a)[1] for a in actions]


def test_energy_warmup_refuses_what_it_cannot_warm_up():
    with pytest.raises(ValueError, match=r"^until must be a fraction of training in \[0, 1\], got 1.5"):
        EnergyWarmup(gym.make("VSAEnergyPumping-v0"), until=1.5)
    with pytest.raises(ValueError, match=r"^until must"):
        EnergyWarmup(gym.make("VSAEnergyPumping-v0"), until=float("nan"))
    with pytest.raises(ValueError, match=r"^EnergyWarmup needs a VSA env"):
        EnergyWarmup(gym.make("ViscoElasticRestToRestA-v0"))
    with pytest.raises(ValueError, match=r"^EnergyWarmup needs reward_measure 'objective' or 'total_energy'"):
        EnergyWarmup(gym.make("VSAEnergyPumping-v0", reward_measure="energy"))


def test_discrete_actions_apply_evenly_spaced_forces_and_keep_the_physics():
    plain = gym.make("ViscoElasticRestToRestB-v0")
    wrapped = DiscreteActions(gym.make("ViscoElasticRestToRestB-v0"), n=3)
    assert wrapped.action_space == gym.spaces.Discrete(3)
    assert wrapped.values.tolist() == [-1.0, 0.0, 1.0]
    plain.reset(seed=0)
    wrapped.reset(seed=0)
    for choice, force in [(2, 1.0), (2, 1.0), (0, -1.0), (1, 0.0), (np.array([2]), 1.0)]:
        expected = plain.step(np.array([force], dtype=np.float32))
        got = wrapped.step(choice)
        assert np.array_equal(got[0], expected[0]) and got[1] == expected[1]
    assert DiscreteActions(gym.make("ViscoElasticRestToRestB-v0"), n=5).values.tolist() == [-1.0, -0.5, 0.0, 0.5, 1.0]


def test_discrete_actions_refuse_bad_counts_spaces_and_choices():
    with pytest.raises(ValueError, match=r"^n must be an integer >= 2"):
        DiscreteActions(gym.make("ViscoElasticRestToRestA-v0"), n=1)
    with pytest.raises(ValueError, match=r"^n must be an integer >= 2"):
        DiscreteActions(gym.make("ViscoElasticRestToRestA-v0"), n=2.5)
    with pytest.raises(ValueError, match=r"^DiscreteActions needs a bounded one-dimensional Box"):
        DiscreteActions(DiscreteActions(gym.make("ViscoElasticRestToRestA-v0")))
    env = DiscreteActions(gym.make("ViscoElasticRestToRestA-v0"), n=3)
    env.reset(seed=0)
    for bad in (3, -1, 1.5, np.array([0, 1]), float("nan")):
        with pytest.raises(ValueError, match=r"^action must be one integer in 0\.\.2"):
            env.step(bad)


def test_a_rollout_records_the_force_a_discrete_choice_applies():
    from agents.rollout import run_episodes

    class Choices:  # a policy that plays the choices 2, 2, 0, 1, 0 (and 1 after them)
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            step = 0 if state is None else state
            return np.array([[2, 2, 0, 1, 0][step] if step < 5 else 1]), step + 1

    env = ActionRepeat(DiscreteActions(gym.make("ViscoElasticRestToRestA-v0", time_limit=1.0), n=3), repeat=4)
    record = run_episodes(Choices(), env, 1, record_actions=True)[0]
    assert record.actions == [1.0, 1.0, -1.0, 0.0, -1.0]
