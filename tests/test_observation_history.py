"""The observation-history wrapper lets an MLP policy infer a joint it does not observe (issue 28, item 3).

The expected observations are built here from an unwrapped env stepped with the same seed and actions
(its observations recorded one by one, the actions clipped to [-1, 1] as the env applies them), never
from the wrapper. The training tests are tiny (64 PPO steps, a 2 x 1 episode DAgger): they check the
plumbing (the history reaches the network, the shipped file and the imitation dataset), not learning.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Any

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # the env checker renders (as tests/test_env_contract.py)

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.utils.env_checker import check_env as gymnasium_check_env

import envs  # noqa: F401  (registers the ids)
from agents.checks import check_env
from agents.hyperparams import Hyperparams
from agents.policies import episode_step
from agents.problems import problem_of
from agents.rollout import applied_action, decision_period, run_episodes
from agents.shipping import canonical_wrappers
from agents.shipping.policy import wrapped_env
from envs.contract import INFO_KEYS
from envs.wrappers import WRAPPERS, ActionRepeat, DiscreteActions, ObservationHistory, wrappers_from_spec

FAMILY = "ViscoElasticRestToRestRandom-v0"
HIDDEN = {"observe_parameters": False}  # the joint's parameters are not observed: 4 normalised errors
WIDTH = 4
ACTIONS = [0.5, -1.7, 0.25, 1.0, -0.3, 2.0]  # -1.7 and 2.0 are clipped by the env to -1 and 1
SNIPPET = """
env_kwargs: {observe_parameters: false}
env_wrapper:
  - envs.wrappers.ActionRepeat: {repeat: 4}
  - envs.wrappers.ObservationHistory: {length: 8}
"""
"""The ``env_wrapper`` of a YAML block on the partially observed family: a history of 8 decisions."""


def plain_observations(actions: list[float], seed: int, repeat: int = 1) -> list[np.ndarray]:
    """The unwrapped family env's observation at its reset and after each decision (``repeat`` env steps each)."""
    env = gym.make(FAMILY, **HIDDEN)
    observation, _ = env.reset(seed=seed)
    seen = [observation]
    for action in actions:
        for _ in range(repeat):
            observation, *_ = env.step(np.array([action], dtype=np.float32))
        seen.append(observation)
    return seen


def expected_history(seen: list[np.ndarray], applied: list[float], k: int, length: int) -> np.ndarray:
    """Observations ``k-length+1 .. k`` then actions ``k-length+1 .. k-1``, zeros before the episode's start."""
    observations = [seen[j] if j >= 0 else np.zeros(WIDTH) for j in range(k - length + 1, k + 1)]
    actions = [applied[j] if j >= 0 else 0.0 for j in range(k - length + 1, k)]
    return np.concatenate([np.concatenate(observations), np.array(actions)]).astype(np.float32)


def drive(env: gym.Env, actions: list[Any], seed: int) -> list[np.ndarray]:
    observation, _ = env.reset(seed=seed)
    return [observation] + [env.step(np.asarray([a], dtype=np.float32) if isinstance(a, float) else a)[0] for a in actions]


def test_the_history_holds_the_last_observations_and_actions_newest_last_zero_padded_at_the_reset():
    length = 3
    env = ObservationHistory(gym.make(FAMILY, **HIDDEN), length=length)
    seen = plain_observations(ACTIONS, seed=5)
    assert seen[0].shape == (WIDTH,) and seen[0][0] != 0.0  # at rest off the target: the padding is told apart
    applied = [float(np.clip(a, -1.0, 1.0)) for a in ACTIONS]
    got = drive(env, ACTIONS, seed=5)
    assert env.observation_space.shape == (length * WIDTH + length - 1,) == got[0].shape
    reset = np.concatenate([np.zeros(2 * WIDTH), seen[0], np.zeros(2)]).astype(np.float32)
    assert np.array_equal(got[0], reset)
    for k, observation in enumerate(got):
        assert observation.dtype == np.float32 and env.observation_space.contains(observation)
        assert np.array_equal(observation, expected_history(seen, applied, k, length)), k
    np.testing.assert_array_equal(got[-1][-2:], np.float32([-0.3, 1.0]))  # the last two actions, the second clipped
    # a reset clears the history; equal seeds and actions give equal observations
    again = ObservationHistory(gym.make(FAMILY, **HIDDEN), length=length)
    assert all(np.array_equal(a, b) for a, b in zip(drive(again, ACTIONS, seed=5), got, strict=True))
    other = plain_observations([], seed=6)[0]
    observation, _ = env.reset(seed=6)
    assert np.array_equal(observation, np.concatenate([np.zeros(2 * WIDTH), other, np.zeros(2)]).astype(np.float32))
    without = ObservationHistory(gym.make(FAMILY, **HIDDEN), length=length, actions=False)
    for k, observation in enumerate(drive(without, ACTIONS, seed=5)):
        assert np.array_equal(observation, expected_history(seen, applied, k, length)[: length * WIDTH]), k


def test_the_bounds_are_the_wrapped_bounds_repeated_then_the_action_bounds():
    plain = gym.make(FAMILY, **HIDDEN)
    space = ObservationHistory(gym.make(FAMILY, **HIDDEN), length=4).observation_space
    assert space.dtype == np.float32
    np.testing.assert_array_equal(space.low, np.concatenate([np.tile(plain.observation_space.low, 4), -np.ones(3)]))
    np.testing.assert_array_equal(space.high, np.concatenate([np.tile(plain.observation_space.high, 4), np.ones(3)]))
    discrete = ObservationHistory(DiscreteActions(gym.make(FAMILY, **HIDDEN), n=3), length=2).observation_space
    np.testing.assert_array_equal(discrete.high[-1:], [2.0])  # the choice's number, 0..n-1
    np.testing.assert_array_equal(discrete.low[-1:], [0.0])


def test_outside_action_repeat_the_history_is_of_decisions():
    decisions = [0.5, -0.2, 0.9]
    env = ObservationHistory(ActionRepeat(gym.make(FAMILY, **HIDDEN), repeat=4), length=3)
    seen = plain_observations(decisions, seed=2, repeat=4)  # the env's steps 0, 4, 8, 12
    for k, observation in enumerate(drive(env, decisions, seed=2)):
        assert np.array_equal(observation, expected_history(seen, decisions, k, 3)), k
    assert decision_period(env) == 4
    np.testing.assert_array_equal(applied_action(env, np.float32([0.3])), np.float32([0.3]))
    # with discrete choices inside: the history holds the choice, the env receives its force
    choices = ObservationHistory(ActionRepeat(DiscreteActions(gym.make(FAMILY, **HIDDEN), n=3), repeat=4), length=2)
    forces = plain_observations([1.0], seed=2, repeat=4)
    observation = drive(choices, [2], seed=2)[-1]
    assert np.array_equal(observation, np.concatenate([forces[0], forces[1], [2.0]]).astype(np.float32))
    assert decision_period(choices) == 4 and np.array_equal(applied_action(choices, 2), [1.0])


def test_inside_action_repeat_the_history_is_of_env_steps():
    env = ActionRepeat(ObservationHistory(gym.make(FAMILY, **HIDDEN), length=5), repeat=4)
    seen = plain_observations([0.7] * 4, seed=3)  # the env's steps 0..4
    observation = drive(env, [0.7], seed=3)[-1]
    expected = np.concatenate([*seen, [0.7] * 4]).astype(np.float32)
    assert np.array_equal(observation, expected)
    assert decision_period(env) == 4


def test_a_rollout_feeds_the_history_to_the_policy_and_records_its_decisions():
    class Scripted:  # checks the history it is given: its own last decision, newest last
        def __init__(self) -> None:
            self.decisions = [0.5, -0.25, 1.0, -1.0, 0.0]
            self.shapes: set[tuple[int, ...]] = set()

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            step = 0 if state is None else state
            self.shapes.add(observation.shape)
            previous = self.decisions[step - 1] if 0 < step <= len(self.decisions) else 0.0
            assert observation[-1] == np.float32(previous), (step, observation)
            return np.array([self.decisions[step] if step < len(self.decisions) else 0.0]), step + 1

    inner = gym.make(FAMILY, time_limit=1.0, **HIDDEN)
    policy = Scripted()
    record = run_episodes(policy, ObservationHistory(ActionRepeat(inner, repeat=4), length=4), 1, record_actions=True)[0]
    assert policy.shapes == {(4 * WIDTH + 3,)}
    assert record.steps == 5 and record.actions == policy.decisions and record.time == pytest.approx(1.0)


def test_the_wrapped_env_passes_gymnasiums_checker_and_the_project_contract():
    def quiet_check(env: gym.Env, **skips: bool) -> None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gymnasium_check_env(env, **skips)
        # the checker only warns of an observation outside its space or of the wrong dtype: none may be raised
        raised = [str(w.message) for w in caught if "is different from the unwrapped version" not in str(w.message)]
        assert raised == []

    for actions in (True, False):
        quiet_check(ObservationHistory(check_env(FAMILY, HIDDEN), length=4, actions=actions))
    # ActionRepeat records no constructor arguments, so the checker cannot remake a chain holding it
    quiet_check(
        ObservationHistory(ActionRepeat(check_env(FAMILY, HIDDEN), 4), 3), skip_render_check=True, skip_close_check=True
    )
    env = ObservationHistory(ActionRepeat(check_env(FAMILY, HIDDEN), 4), length=3)  # tests/test_env_contract.py's checks
    assert problem_of(env) is not None
    _, info = env.reset(seed=3)
    assert all(key in info for key in INFO_KEYS) and episode_step(env) == 0
    for step in range(1, 4):
        *_, info = env.step(env.action_space.sample())
        assert math.isclose(float(info["time"]), step * 4 * 0.05, rel_tol=1e-9) and episode_step(env) == 4 * step
    with pytest.raises(ValueError, match="not_an_option"):
        env.reset(seed=0, options={"not_an_option": 1})
    options = problem_of(env).start_options(info["state"], 12)
    observation, again = env.reset(seed=3, options=options)
    assert np.allclose(np.asarray(again["state"]), np.asarray(info["state"]), atol=1e-9)
    assert not np.any(observation[: 2 * WIDTH]) and not np.any(observation[-2:])  # a part-way start: no history yet


@pytest.mark.parametrize("length", [1, 0, -3, 2.5, True, "4", None])
def test_a_bad_length_is_refused_naming_length_and_its_range(length):
    message = r"length must be an integer >= 2 \(the observations in the history\), got "
    with pytest.raises(ValueError, match="^" + message):
        ObservationHistory(gym.make(FAMILY, **HIDDEN), length=length)
    spec = [{"envs.wrappers.ObservationHistory": {"length": length}}]
    with pytest.raises(ValueError, match=r"^env_wrapper: envs\.wrappers\.ObservationHistory: " + message):
        wrappers_from_spec(spec)
    with pytest.raises(ValueError, match=r"^wrappers: ObservationHistory: " + message):
        canonical_wrappers([{"name": "ObservationHistory", "kwargs": {"length": length}}])


def test_the_other_bad_arguments_are_refused():
    with pytest.raises(ValueError, match=r"^env_wrapper: ObservationHistory: length must be an integer >= 2.*got None$"):
        wrappers_from_spec("ObservationHistory")  # the length has no default
    with pytest.raises(ValueError, match=r"^env_wrapper: ObservationHistory: actions must be true or false"):
        wrappers_from_spec([{"ObservationHistory": {"length": 3, "actions": "yes"}}])
    with pytest.raises(ValueError, match=r"^ObservationHistory needs a Box observation space"):
        ObservationHistory(gym.make("FrozenLake-v1"), length=2)
    with pytest.raises(
        ValueError, match=r"hyperparameters \(--set/--hyperparams\): env_wrapper: envs\.wrappers\.ObservationHistory: length"
    ):
        Hyperparams.from_block({"n_timesteps": 64, "env_wrapper": [{"envs.wrappers.ObservationHistory": {"length": 1}}]})


def test_a_yaml_block_and_a_shipped_config_name_it_by_the_registry():
    assert WRAPPERS["ObservationHistory"] is ObservationHistory
    block = yaml.safe_load(SNIPPET)
    expected = [(ActionRepeat, {"repeat": 4}), (ObservationHistory, {"length": 8})]
    assert wrappers_from_spec(block["env_wrapper"]) == expected
    hyperparams = Hyperparams.from_block({"n_timesteps": 64, **block})
    assert hyperparams.env_wrappers == expected and hyperparams.env_kwargs == HIDDEN
    shipped = canonical_wrappers(block["env_wrapper"])
    assert shipped == [
        {"name": "ActionRepeat", "kwargs": {"repeat": 4}},
        {"name": "ObservationHistory", "kwargs": {"length": 8}},
    ]
    env = wrapped_env(FAMILY, HIDDEN, shipped)
    assert type(env) is ObservationHistory and type(env.env) is ActionRepeat and decision_period(env) == 4
    assert env.observation_space.shape == (8 * WIDTH + 7,)


TINY_PPO = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"}


def tiny_config(tmp_path: Any, guided: dict[str, Any] | None = None) -> Any:
    from agents.train_config import TrainConfig

    return TrainConfig(
        algo="ppo",
        env_id=FAMILY,
        env_kwargs=dict(HIDDEN),
        out=str(tmp_path),
        run_name="run",
        overrides={**TINY_PPO, "env_wrapper": yaml.safe_load(SNIPPET)["env_wrapper"]},
        timesteps=64,
        eval_freq=0,
        eval_episodes=1,
        checkpoint_freq=0,
        progress_bar=False,
        guided=guided,
    )


def test_a_ppo_agent_on_the_history_ships_and_scores_as_its_torch_model(tmp_path):
    pytest.importorskip("torch")
    from agents.algorithms import algorithm as algorithm_spec
    from agents.evaluate import evaluate_model, evaluate_shipped, load_shipped
    from agents.shipping import export_run
    from agents.train import Trainer

    trainer = Trainer(tiny_config(tmp_path / "train"))
    run_dir = trainer.run()
    shipped = export_run(run_dir, tmp_path / "shipped")
    policy = load_shipped(shipped["selected"])
    assert policy.wrappers[-1] == {"name": "ObservationHistory", "kwargs": {"length": 8}}
    assert policy.observation_space.shape == (8 * WIDTH + 7,)
    ours = evaluate_shipped(shipped["selected"], episodes=2, record_trajectory=True).episodes
    theirs = evaluate_model(run_dir / "best_model.zip", episodes=2, record_trajectory=True).episodes
    for a, b in zip(ours, theirs, strict=True):
        assert a["seed"] == b["seed"] and a["steps"] == b["steps"] and a["success"] == b["success"]
        np.testing.assert_allclose(a["score"], b["score"], rtol=1e-6)
        largest = float(np.max(np.abs(b["actions"])))
        assert 0 < largest < 0.99 and len(set(b["actions"])) > 1  # the network, not the clipping, is compared
        np.testing.assert_allclose(a["actions"], b["actions"], rtol=0, atol=1e-6 * largest)
        np.testing.assert_allclose(a["final_state"], b["final_state"], rtol=1e-6, atol=1e-8)
    # the output-layer search reloads the best model's statistics beside the wrapped env's spaces (no time: one score)
    report = trainer.search_best_model(algorithm_spec("ppo").load_class())
    assert report["candidates"] == 1 and report["score"] == report["score_before"]


def test_dagger_labels_the_histories_of_its_rollouts(tmp_path):
    torch = pytest.importorskip("torch")
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.algorithms import algorithm as algorithm_spec
    from agents.train import Trainer, make_training_env

    torch.set_num_threads(1)
    guided = {"method": "dagger", "iterations": 2, "episodes": 1, "epochs": 2, "select": False}
    trainer = Trainer(tiny_config(tmp_path, guided))
    hyperparams = trainer.hyperparams
    vec_env = VecNormalize(make_training_env(FAMILY, hyperparams, trainer.env_kwargs, 0), **hyperparams.normalize)
    model = algorithm_spec("ppo").load_class()(env=vec_env, seed=0, **hyperparams.model_kwargs)
    assert model.observation_space.shape == (8 * WIDTH + 7,)
    report = trainer.guided.pretrain(model)
    assert len(report["iterations"]) == 2 and report["expert_failures"] == 0 and report["expert_period"] == 4
    observations = np.asarray(trainer.guided.dataset.observations)
    assert observations.shape == (report["dataset_size"], 8 * WIDTH + 7)
    starts = np.flatnonzero(~observations[:, : 7 * WIDTH].any(axis=1))  # zero padding: the episodes' resets
    assert starts.tolist() == [0, report["iterations"][0]["dataset_size"]]
    assert not observations[starts, 8 * WIDTH :].any()
    for t in range(len(observations) - 1):  # within an episode the history moves on by one decision
        if t + 1 not in starts:
            np.testing.assert_array_equal(observations[t + 1, : 7 * WIDTH], observations[t, WIDTH : 8 * WIDTH])
    for observation, following, action, *_ in trainer.guided.dataset.transitions:  # the expert's executed decisions
        assert following[-1] == np.float32(action) and np.array_equal(following[8 * WIDTH : -1], observation[8 * WIDTH + 1 :])
