"""The action-repeat wrapper keeps the env's clock, physics and episode ends."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from envs.wrappers import ActionRepeat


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
