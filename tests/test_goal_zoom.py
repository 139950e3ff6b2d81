"""The goal-zoom wrapper: the goal errors seen again at the scale of the goal box (an observation design).

The expected observations are computed here from an unwrapped env stepped with the same seed and
actions (its observations and its task's tolerance), never from the wrapper.
"""

from __future__ import annotations

import os
import warnings

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # the env checker renders (as tests/test_env_contract.py)

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env

import envs  # noqa: F401  (registers the ids)
from agents.hyperparams import Hyperparams
from agents.rollout import decision_period
from agents.shipping import canonical_wrappers
from agents.shipping.policy import wrapped_env
from envs.wrappers import WRAPPERS, ActionRepeat, GoalZoom, ObservationHistory, wrappers_from_spec

FAMILY = "ViscoElasticRestToRestRandom-v0"
ACTIONS = [1.0, 1.0, -0.4, -1.0, 0.2, 0.0, -2.0]


def plain(seed: int, actions: list[float]) -> list[np.ndarray]:
    env = gym.make(FAMILY)
    observation, _ = env.reset(seed=seed)
    seen = [observation]
    for action in actions:
        seen.append(env.step(np.array([action], dtype=np.float32))[0])
    return seen


def zoom(errors: np.ndarray, unit: float) -> np.ndarray:
    return np.tanh(np.asarray(errors, dtype=np.float64) / unit)


def test_the_zoom_is_tanh_of_each_goal_error_over_factor_boxes_appended():
    seen = plain(7, ACTIONS)
    env = GoalZoom(gym.make(FAMILY), factor=2.5)
    got = [env.reset(seed=7)[0]] + [env.step(np.array([a], dtype=np.float32))[0] for a in ACTIONS]
    unit = 2.5 * 0.01  # the family's box: 1 % of each error's scale
    for raw, zoomed in zip(seen, got, strict=True):
        assert zoomed.dtype == np.float32 and zoomed.shape == (raw.size + 4,)
        np.testing.assert_array_equal(zoomed[: raw.size], raw)
        np.testing.assert_allclose(zoomed[raw.size :], zoom(raw[:4], unit), rtol=1e-6, atol=1e-7)
    # near the goal the zoom resolves what the raw errors barely show: a start just off the target, at rest
    observation, _ = env.reset(seed=7, options={"target": 9.0, "initial_decoupled_state": [9.01, 0.0, 0.0, 0.0]})
    assert 0.0 < observation[0] < 0.02 and observation[1:4].tolist() == [0, 0, 0]
    assert observation[9] == pytest.approx(np.tanh(observation[0] / unit), rel=1e-5)
    assert observation[10:].tolist() == [0, 0, 0]
    assert observation[9] > 10 * observation[0]


def test_two_zooms_give_two_scales_of_the_same_errors():
    seen = plain(4, ACTIONS)
    env = GoalZoom(GoalZoom(gym.make(FAMILY), factor=3.0), factor=30.0)
    got = [env.reset(seed=4)[0]] + [env.step(np.array([a], dtype=np.float32))[0] for a in ACTIONS]
    for raw, zoomed in zip(seen, got, strict=True):
        assert zoomed.shape == (raw.size + 8,)
        np.testing.assert_allclose(zoomed[9:13], zoom(raw[:4], 0.03), rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(zoomed[13:], zoom(raw[:4], 0.3), rtol=1e-6, atol=1e-7)


def test_the_zoom_follows_a_changed_tolerance():
    env = GoalZoom(gym.make(FAMILY), factor=1.0)
    observation, _ = env.reset(seed=3)
    env.unwrapped.set_tolerance(0.1)
    again, *_ = env.step(np.array([0.0], dtype=np.float32))
    np.testing.assert_allclose(again[9:], zoom(again[:4], 0.1), rtol=1e-6, atol=1e-7)
    assert observation[9] == pytest.approx(np.tanh(observation[0] / 0.01), abs=1e-7)


def test_the_bounds_and_the_checkers():
    inner = gym.make(FAMILY)
    env = GoalZoom(inner)
    np.testing.assert_array_equal(env.observation_space.low, np.r_[inner.observation_space.low, -np.ones(4)])
    np.testing.assert_array_equal(env.observation_space.high, np.r_[inner.observation_space.high, np.ones(4)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gymnasium_check_env(GoalZoom(gym.make(FAMILY).unwrapped, factor=3.0))
    assert [str(w.message) for w in caught if "is different from the unwrapped version" not in str(w.message)] == []


@pytest.mark.parametrize("factor", [0.0, -1.0, 0.05, 2000.0, float("nan"), float("inf"), True, "3", None])
def test_a_bad_factor_is_refused_naming_factor_and_its_range(factor):
    message = r"factor must (be a number in|lie in) \[0\.1, 1000\]"
    with pytest.raises(ValueError, match="^" + message):
        GoalZoom(gym.make(FAMILY), factor=factor)
    with pytest.raises(ValueError, match=r"^env_wrapper: envs\.wrappers\.GoalZoom: " + message):
        wrappers_from_spec([{"envs.wrappers.GoalZoom": {"factor": factor}}])


def test_an_env_without_a_goal_box_is_refused():
    with pytest.raises(ValueError, match=r"^GoalZoom needs an env with a goal box .*VSAEnergyPumpingLinearT2-v0 has none"):
        GoalZoom(gym.make("VSAEnergyPumpingLinearT2-v0"))


def test_a_yaml_block_and_a_shipped_config_name_it_and_it_composes_with_the_history():
    assert WRAPPERS["GoalZoom"] is GoalZoom
    spec = [
        {"envs.wrappers.ActionRepeat": {"repeat": 4}},
        {"envs.wrappers.GoalZoom": {"factor": 3.0}},
        {"envs.wrappers.ObservationHistory": {"length": 3}},
    ]
    expected = [(ActionRepeat, {"repeat": 4}), (GoalZoom, {"factor": 3.0}), (ObservationHistory, {"length": 3})]
    assert wrappers_from_spec(spec) == expected
    assert Hyperparams.from_block({"n_timesteps": 64, "env_wrapper": spec}).env_wrappers == expected
    shipped = canonical_wrappers(spec)
    assert shipped[1] == {"name": "GoalZoom", "kwargs": {"factor": 3.0}}
    env = wrapped_env(FAMILY, {}, shipped)
    assert type(env.env) is GoalZoom and decision_period(env) == 4
    assert env.observation_space.shape == (3 * 13 + 2,)
    observation, _ = env.reset(seed=11)
    zoomed = observation[2 * 13 : 3 * 13][9:]
    np.testing.assert_allclose(zoomed, zoom(observation[2 * 13 : 2 * 13 + 4], 0.03), rtol=1e-6, atol=1e-7)


def test_a_ppo_agent_on_the_zoomed_family_ships_and_scores_as_its_torch_model(tmp_path):
    pytest.importorskip("torch")
    from agents.evaluate import evaluate_model, evaluate_shipped, load_shipped
    from agents.hyperparams import load_hyperparams
    from agents.shipping import export_run
    from agents.train import Trainer
    from agents.train_config import TrainConfig

    wrappers = load_hyperparams("ppo", FAMILY)["env_wrapper"]  # the family's block: ActionRepeat, then two zooms
    config = TrainConfig(
        algo="ppo",
        env_id=FAMILY,
        out=str(tmp_path / "train"),
        run_name="run",
        overrides={"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"},
        timesteps=64,
        eval_freq=0,
        eval_episodes=1,
        checkpoint_freq=0,
        progress_bar=False,
    )
    run_dir = Trainer(config).run()
    shipped = export_run(run_dir, tmp_path / "shipped")
    policy = load_shipped(shipped["selected"])
    assert policy.wrappers == canonical_wrappers(wrappers)
    assert [w["name"] for w in policy.wrappers] == ["ActionRepeat", "GoalZoom", "GoalZoom"]
    assert policy.observation_space.shape == (9 + 8,)
    ours = evaluate_shipped(shipped["selected"], episodes=2, record_trajectory=True).episodes
    theirs = evaluate_model(run_dir / "best_model.zip", episodes=2, record_trajectory=True).episodes
    for a, b in zip(ours, theirs, strict=True):
        assert a["seed"] == b["seed"] and a["steps"] == b["steps"] and a["success"] == b["success"]
        largest = float(np.max(np.abs(b["actions"])))
        assert 0 < largest < 0.99 and len(set(b["actions"])) > 1  # the network, not the clipping, is compared
        # torch computes in float32 on unit-scale activations, the shipped policy in float64 (as tests/test_shipping.py)
        np.testing.assert_allclose(a["actions"], b["actions"], rtol=0, atol=1e-6)
