"""Every id this package registers meets the env contract the generic layers rely on (envs/contract.py)."""

from __future__ import annotations

import math
import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import gymnasium as gym
import numpy as np
import pytest

import envs
from agents.policies import episode_step
from agents.problems import PROBLEMS, problem_of
from envs.contract import INFO_KEYS, RENDER_MODE, EnvContract, TaskContract

OUR_IDS = sorted(key for key, spec in gym.registry.items() if str(spec.entry_point).startswith("envs."))


def test_the_ids_checked_are_every_id_of_the_package() -> None:
    assert OUR_IDS == sorted(envs.ENV_IDS)
    for problem in PROBLEMS.values():  # every problem's presets and families are among them
        assert set(problem.presets) | set(problem.families) <= set(OUR_IDS), problem.name


def _check_info(info: dict, size: int | None, time: float) -> int:
    for key in INFO_KEYS:
        assert key in info, key
    state = np.asarray(info["state"], dtype=np.float64).reshape(-1)
    assert state.size > 0 and np.all(np.isfinite(state))
    assert size is None or state.size == size
    assert math.isclose(float(info["time"]), time, rel_tol=1e-9, abs_tol=1e-12)
    return int(state.size)


@pytest.mark.parametrize("env_id", OUR_IDS)
def test_every_registered_id_meets_the_contract(env_id: str) -> None:
    env = gym.make(env_id)
    try:
        base = env.unwrapped
        assert isinstance(base, EnvContract)
        assert isinstance(base.task, TaskContract) and float(base.task.dt) > 0
        assert problem_of(env) is not None  # some registered problem claims it
        _, info = env.reset(seed=3)
        size = _check_info(info, None, 0.0)
        assert base.elapsed_time == 0.0 and episode_step(env) == 0
        dt = float(base.task.dt)
        for step in range(1, 4):
            *_, terminated, truncated, info = env.step(env.action_space.sample())
            _check_info(info, size, step * dt)
            assert math.isclose(base.elapsed_time, step * dt, rel_tol=1e-9) and episode_step(env) == step
            assert not (terminated or truncated)
        with pytest.raises(ValueError, match="not_an_option"):
            env.reset(seed=0, options={"not_an_option": 1})
        env.reset(seed=0, options=None)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", OUR_IDS)
def test_every_registered_id_starts_part_way_from_its_problems_start_options(env_id: str) -> None:
    env = gym.make(env_id)
    try:
        problem = problem_of(env)
        _, info = env.reset(seed=0)
        for _ in range(2):
            *_, info = env.step(env.action_space.sample())
        options = problem.start_options(info["state"], 2)
        _, again = env.reset(seed=0, options=options)
        assert np.allclose(np.asarray(again["state"]), np.asarray(info["state"]), atol=1e-9)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", OUR_IDS)
def test_every_registered_id_renders_rgb_array_frames(env_id: str) -> None:
    pytest.importorskip("pygame", reason="rendering needs the 'render' extra")
    env = gym.make(env_id, render_mode=RENDER_MODE)
    try:
        assert RENDER_MODE in env.unwrapped.metadata["render_modes"]
        env.reset(seed=0)
        frame = env.render()
        assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    finally:
        env.close()
