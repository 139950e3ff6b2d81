"""The RL layer: metrics, non-learned policies, hyperparameter files, training runs (tiny budgets)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import scipy.stats
from numpy.testing import assert_allclose

import envs
from agents.algorithms import ALGORITHMS
from agents.hyperparams import HYPERPARAMS_DIR, Hyperparams, load_hyperparams
from agents.metrics import bootstrap_interval, interquartile_mean, summarize
from agents.policies import OpenLoopPolicy, constant_policy, per_step_mean
from agents.problems.energy_pumping.policies import stiff_when_moving_outward_policy
from agents.problems.rest_to_rest.policies import rigid_body_policy
from agents.rollout import run_episodes
from agents.train import TrainConfig, Trainer


# ---------------------------------------------------------------------- metrics
def test_interquartile_mean_matches_trimmed_mean_and_hand_values():
    rng = np.random.default_rng(0)
    for size in (4, 8, 20, 100):
        values = rng.normal(size=size)
        assert interquartile_mean(values) == pytest.approx(scipy.stats.trim_mean(values, 0.25))
    # n = 5: cuts at 1.25 and 3.75 -> weights 0, .75, 1, .75, 0 on the sorted values
    assert interquartile_mean([5, 1, 4, 2, 3]) == pytest.approx((0.75 * 2 + 3 + 0.75 * 4) / 2.5)
    assert math.isnan(interquartile_mean([]))


def test_bootstrap_interval_brackets_the_statistic_and_narrows_with_data():
    rng = np.random.default_rng(1)
    small, large = rng.normal(size=10), rng.normal(size=1000)
    low, high = bootstrap_interval(small, "median")
    assert low <= np.median(small) <= high
    low_large, high_large = bootstrap_interval(large, "iqm")
    assert high_large - low_large < high - low
    assert bootstrap_interval([2.0, 2.0, 2.0]) == (2.0, 2.0)


def test_summary_counts_failed_episodes_as_zero_and_rejects_nan():
    summary = summarize([1.0, 0.98, 0.0, 0.99], successes=[True, True, False, True])
    assert summary.success_rate == 0.75 and summary.minimum == 0.0
    assert summary.median == pytest.approx(0.985)
    with pytest.raises(ValueError, match="finite"):
        summarize([1.0, float("nan")])
    with pytest.raises(ValueError, match="one entry per score"):
        summarize([1.0], successes=[True, False])


# ---------------------------------------------------------------------- policies
def test_per_step_mean_by_hand():
    # +1 on [0, 0.125), -1 on [0.125, 0.3), steps of 0.1: means 1, (0.025 - 0.075)/0.1, -1
    assert_allclose(per_step_mean([0.125], [1.0, -1.0], 0.3, 0.1), [1.0, -0.5, -1.0], atol=1e-12)


def test_open_loop_policy_tracks_time_per_copy():
    policy = OpenLoopPolicy([0.5, -0.5, 1.0], after=0.0)
    obs = np.zeros((2, 4), dtype=np.float32)
    actions, state = policy.predict(obs, episode_start=np.array([True, True]))
    assert_allclose(actions[:, 0], [0.5, 0.5])
    actions, state = policy.predict(obs, state=state, episode_start=np.array([False, True]))
    assert_allclose(actions[:, 0], [-0.5, 0.5])
    for _ in range(3):
        actions, state = policy.predict(obs, state=state, episode_start=np.array([False, False]))
    assert_allclose(actions[:, 0], [0.0, 0.0])
    single, _ = policy.predict(np.zeros(4, dtype=np.float32))
    assert single.shape == (1,)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        OpenLoopPolicy([2.0])


def test_rigid_body_baseline_arrives_when_the_motion_matches_the_natural_period():
    """Hand computation: d = 0, half of the rigid motion lasting one natural period.

    M = 1 kg, r_f = 9 m, u_max = 1 N: t_r = 2 sqrt(9) = 6 s, switch at 3 s. With omega = 2 pi / 3 s
    (k = mu omega^2 = 0.25 (2 pi / 3)^2) the deflection completes whole periods in each half, so the
    joint is exactly at rest at r_f at 6 s = 120 steps of 0.05 s; one step earlier the speed is
    0.05 m/s > 1 % of sqrt(9) m/s, outside the box.
    """
    k = 0.25 * (2 * np.pi / 3) ** 2
    env = gym.make("ViscoElasticRestToRest-v0", m=0.5, b=0.5, k=k, d=0.0, target=9.0, dt=0.05)
    task = env.unwrapped.task
    policy = rigid_body_policy(task.joint, task.target, task.dt)
    assert len(policy) == 120
    (record,) = run_episodes(policy, env, episodes=1)
    assert record.success and record.steps == 120 and record.time == pytest.approx(6.0)
    assert_allclose(record.final_state, [9.0, 0.0, 0.0, 0.0], atol=1e-9)


def test_rigid_body_baseline_misses_the_rest_state_of_a_damped_joint_early():
    env = gym.make("ViscoElasticRestToRestA-v0")
    task = env.unwrapped.task
    (record,) = run_episodes(rigid_body_policy(task.joint, task.target, task.dt), env, episodes=1)
    # The CoM is at rest at r_f after t_r = 6.32 s, the deflection still rings: arrival only later.
    assert record.success and record.time > task.joint.rigid_body_time(task.target) + 1.0


def test_vsa_baselines_by_their_definition():
    # the paper's start at every seed (the preset draws its start from a region otherwise, issue 26)
    env = gym.make("VSAEnergyPumpingLinearT2-v0", initial_angle_range=None, initial_rate_range=None)
    (stiff,) = run_episodes(constant_policy(1.0, 3), env, episodes=1, record_actions=True)
    assert stiff.actions == [1.0] * 200
    # Never switching keeps the energy of the stiff spring: 1/2 M phi'^2 = 0.5 J at every instant.
    joint = env.unwrapped.joint
    energy = 0.5 * joint.inertia * stiff.final_state[1] ** 2 + float(joint.stiff.potential(stiff.final_state[0]))
    assert energy == pytest.approx(0.5, rel=1e-12)
    outward = stiff_when_moving_outward_policy()
    observations = np.array(
        [[0.0, 1.0, 1.0], [0.5, 0.3, 0.5], [0.5, -0.3, 0.5], [-0.5, -0.3, 0.5], [-0.5, 0.3, 0.5]], dtype=np.float32
    )
    actions, _ = outward.predict(observations)
    assert_allclose(actions[:, 0], [1.0, 1.0, -1.0, 1.0, -1.0])
    (record,) = run_episodes(outward, env, episodes=1, record_actions=True)
    assert set(record.actions) == {-1.0, 1.0}


# ---------------------------------------------------------------------- hyperparameters
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_every_yaml_block_is_for_a_registered_id_and_preprocesses(algo):
    import yaml

    blocks = yaml.load((HYPERPARAMS_DIR / f"{algo}.yml").read_text(), Loader=yaml.UnsafeLoader)
    assert "ViscoElasticRestToRest-v0" in blocks and "VSAEnergyPumping-v0" in blocks
    for env_id in blocks:
        assert env_id in envs.ENV_IDS
        hyperparams = Hyperparams.from_block(load_hyperparams(algo, env_id))
        assert hyperparams.n_timesteps > 0 and "policy" in hyperparams.model_kwargs
        gym.make(env_id, **hyperparams.env_kwargs)  # the env kwargs are valid


def test_zoo_syntax_is_preprocessed_like_the_zoo():
    block = {
        "n_envs": 4,
        "n_timesteps": 1e4,
        "policy": "MlpPolicy",
        "normalize": "dict(norm_obs=True, norm_reward=False)",
        "gamma": 0.98,
        "learning_rate": "lin_1e-3",
        "policy_kwargs": "dict(net_arch=[8], activation_fn=nn.ReLU)",
        "train_freq": [1, "episode"],
        "env_wrapper": [{"gymnasium.wrappers.ClipAction": {}}],
    }
    hyperparams = Hyperparams.from_block(block)
    assert hyperparams.n_envs == 4 and hyperparams.n_timesteps == 10000
    assert hyperparams.normalize == {"norm_obs": True, "norm_reward": False, "gamma": 0.98}
    assert hyperparams.model_kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    assert hyperparams.model_kwargs["policy_kwargs"]["net_arch"] == [8]
    assert hyperparams.model_kwargs["train_freq"] == (1, "episode")
    assert hyperparams.env_wrappers[0][0] is gym.wrappers.ClipAction
    with pytest.raises(ValueError, match="frame_stack"):
        Hyperparams.from_block({"n_timesteps": 1, "frame_stack": 4})
    with pytest.raises(ValueError, match="no hyperparameters"):
        load_hyperparams("ppo", "CartPole-v1")


# ---------------------------------------------------------------------- training
def tiny(algo: str, env_id: str, tmp_path, **changes) -> TrainConfig:
    overrides = {"policy_kwargs": "dict(net_arch=[8])"}
    overrides |= {"n_steps": 16, "batch_size": 32, "n_envs": 2} if algo == "ppo" else {"learning_starts": 16, "batch_size": 16}
    settings = {
        "algo": algo,
        "env_id": env_id,
        "timesteps": 64,
        "out": str(tmp_path),
        "eval_freq": 32,
        "eval_episodes": 1,
        "checkpoint_freq": 32,
        "progress_bar": False,
        "overrides": overrides,
    }
    settings.update(changes)
    return TrainConfig(**settings)


def constant_scorer(records):
    return [{"score": 0.5} for _ in records]


@pytest.mark.parametrize("algo", list(ALGORITHMS))
@pytest.mark.parametrize("env_id", ["ViscoElasticRestToRestA-v0", "VSAEnergyPumpingLinearT2-v0"])
def test_a_64_step_training_writes_a_complete_run(algo, env_id, tmp_path):
    run_dir = Trainer(tiny(algo, env_id, tmp_path), scorer=constant_scorer).run()
    assert run_dir.name.startswith(f"{env_id}__{algo}__0__")
    for name in ("config.json", "best_model.zip", "best_vecnormalize.pkl", "final_model.zip", "evaluations.json"):
        assert (run_dir / name).exists(), name
    assert (run_dir / "checkpoint" / "model.zip").exists() and (run_dir / "checkpoint" / "vecnormalize.pkl").exists()
    record = json.loads((run_dir / "config.json").read_text())
    assert record["config"]["algo"] == algo and record["package_version"] != "unknown"
    assert record["git_commit"]  # a checkout: the commit is recorded
    curve = json.loads((run_dir / "evaluations.json").read_text())["evaluations"]
    assert curve and all(entry["score"] == 0.5 for entry in curve)
    assert list((run_dir / "tb").rglob("events.out.tfevents.*"))


def test_same_seed_same_learning_curve(tmp_path):
    curves = []
    for name in ("first", "second"):
        run_dir = Trainer(
            tiny("ppo", "VSAEnergyPumpingLinearT2-v0", tmp_path, run_name=name, timesteps=128), scorer=constant_scorer
        ).run()
        curves.append(
            [(e["timesteps"], e["return"]) for e in json.loads((run_dir / "evaluations.json").read_text())["evaluations"]]
        )
    assert curves[0] == curves[1]


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_resume_continues_from_the_checkpoint(algo, tmp_path):
    from stable_baselines3 import PPO, SAC

    config = tiny(algo, "VSAEnergyPumpingLinearT2-v0", tmp_path, run_name="run")
    run_dir = Trainer(config, scorer=constant_scorer).run()
    first = json.loads((run_dir / "checkpoint" / "state.json").read_text())
    longer = TrainConfig(**{**config.__dict__, "timesteps": 160})
    Trainer(longer, run_dir=run_dir, scorer=constant_scorer).run(resume=True)
    state = json.loads((run_dir / "checkpoint" / "state.json").read_text())
    assert state["num_timesteps"] >= 160 > first["num_timesteps"]
    # the wall-clock adds up over the two parts
    summary = json.loads((run_dir / "evaluations.json").read_text())
    assert summary["train_seconds"] > first["train_seconds"] > 0
    # resuming a finished run trains nothing and keeps its record
    Trainer(longer, run_dir=run_dir, scorer=constant_scorer).run(resume=True)
    again = json.loads((run_dir / "evaluations.json").read_text())
    assert again["timesteps"] == summary["timesteps"] and again["evaluations"] == summary["evaluations"]
    assert again["train_seconds"] >= summary["train_seconds"]
    model = {"ppo": PPO, "sac": SAC}[algo].load(run_dir / "checkpoint" / "model.zip")
    assert model.num_timesteps == state["num_timesteps"]
    if algo == "sac":  # the replay buffer came back too: it holds the steps of both parts
        model.load_replay_buffer(run_dir / "checkpoint" / "replay_buffer.pkl")
        assert model.replay_buffer.size() >= 160


def test_ctrl_c_saves_a_checkpoint(tmp_path):
    calls = []

    def interrupting_scorer(records):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return [{"score": 0.1} for _ in records]

    trainer = Trainer(tiny("sac", "VSAEnergyPumpingLinearT2-v0", tmp_path, timesteps=128), scorer=interrupting_scorer)
    with pytest.raises(KeyboardInterrupt):
        trainer.run()
    state = json.loads((trainer.checkpoint_dir / "state.json").read_text())
    assert state["num_timesteps"] >= 64 and len(state["evaluations"]) == 1


def test_bad_training_settings_are_named():
    with pytest.raises(ValueError, match="algo"):
        TrainConfig(algo="dqn", env_id="VSAEnergyPumping-v0")
    with pytest.raises(ValueError, match="env_id"):
        TrainConfig(algo="ppo", env_id="Nope-v0")
    with pytest.raises(ValueError, match="timesteps"):
        TrainConfig(algo="ppo", env_id="VSAEnergyPumping-v0", timesteps=0)


def test_tolerance_curriculum_tightens_the_training_goal_box(tmp_path):
    config = tiny("ppo", "ViscoElasticRestToRestA-v0", tmp_path, curriculum={"tolerance_start": 0.2, "fraction": 0.5})
    trainer = Trainer(config, scorer=constant_scorer)
    schedule = trainer._tolerance_schedule()
    assert schedule(0) == pytest.approx(0.2)
    assert schedule(16) == pytest.approx(0.2 * (0.01 / 0.2) ** 0.5)
    assert schedule(32) == pytest.approx(0.01) and schedule(64) == pytest.approx(0.01)
    # The schedule reaches the batched env through VecNormalize, VecMonitor and the adapter.
    from stable_baselines3.common.vec_env import VecNormalize

    from envs.sb3 import make_sb3_vec_env

    vec_env = VecNormalize(make_sb3_vec_env("ViscoElasticRestToRestA-v0", 2))
    vec_env.env_method("set_tolerance", 0.3)
    assert vec_env.venv.vector_env.task.tolerance.tolist() == [0.3] * 4
    trainer.run()  # and a training with the curriculum runs through
    with pytest.raises(ValueError, match="curriculum"):
        tiny("ppo", "ViscoElasticRestToRestA-v0", tmp_path, curriculum={"fraction": 0.5})
    with pytest.raises(ValueError, match="tolerance curriculum needs an env with set_tolerance"):
        Trainer(tiny("ppo", "VSAEnergyPumpingLinearT2-v0", tmp_path, curriculum={"tolerance_start": 0.2})).run()


def test_set_tolerance_changes_the_goal_of_the_running_episode():
    env = envs.ViscoElasticRestToRestEnv(case="A")
    box = env.task.goal_box()
    env.reset(options={"initial_decoupled_state": box.center + 2.0 * box.half_widths * np.array([1, 0, 0, 0])})
    assert not env.step(np.zeros(1, dtype=np.float32))[2]
    env.set_tolerance(0.05)
    assert env.step(np.zeros(1, dtype=np.float32))[2]


def test_throwing_cubic_t4_trains_ppo_and_its_guided_units_on_the_problems_one_env_side():
    """Pure PPO gets the throwing problem's one block (issue 26: no per-preset tweaks), the VSA block's settings with
    its own budget; the guided units keep the continuous force and the same decision period (they decided every
    0.02 s before issue 26)."""
    from agents.rollout import decision_period
    from agents.train import make_evaluation_env
    from experiments.benchmark import full_protocol

    env_id = "VSAThrowingCubicT4-v0"
    assert load_hyperparams("ppo", env_id) == load_hyperparams("ppo", "VSAThrowingLinearT2-v0")
    plain = Hyperparams.from_block(load_hyperparams("ppo", env_id))
    pumping = load_hyperparams("ppo", "VSAEnergyPumpingCubicT4-v0")
    assert {k: v for k, v in load_hyperparams("ppo", env_id).items() if k != "n_timesteps"} == {
        k: v for k, v in pumping.items() if k != "n_timesteps"
    }
    env = make_evaluation_env(env_id, plain, plain.env_kwargs)
    assert isinstance(env.action_space, gym.spaces.Box) and env.action_space.shape == (1,)
    period = decision_period(env)
    guided = [job for job in full_protocol().training if job.env_id == env_id and job.guided]
    assert guided  # the protocol's guided units of this preset (one per seed)
    for job in guided:
        block = load_hyperparams("ppo", env_id) | dict(job.overrides)
        hyperparams = Hyperparams.from_block(block)
        env = make_evaluation_env(env_id, hyperparams, hyperparams.env_kwargs)
        assert isinstance(env.action_space, gym.spaces.Box) and env.action_space.shape == (1,)
        assert decision_period(env) == period == 4


def test_ppo_on_three_forces_trains_and_is_scored_by_the_forces_it_applies(tmp_path):
    """A short run on throwing cubic T4 with three forces (an override: no block uses them since issue 26): the saved
    model chooses, the evaluation scores the forces."""
    from agents.evaluate import evaluate_model

    config = tiny("ppo", "VSAThrowingCubicT4-v0", tmp_path, timesteps=64)
    three_forces = [{"envs.wrappers.DiscreteActions": {"n": 3}}, {"envs.wrappers.ActionRepeat": {"repeat": 4}}]
    config = replace(config, overrides={**config.overrides, "env_wrapper": three_forces})
    run_dir = Trainer(config, scorer=constant_scorer).run()
    evaluation = evaluate_model(run_dir / "final_model.zip", episodes=1, record_trajectory=True)
    episode = evaluation.episodes[0]
    assert len(episode["actions"]) == 100  # 4 s, a decision every 0.04 s
    assert set(np.round(np.asarray(episode["actions"], dtype=float).ravel(), 12)) <= {-1.0, 0.0, 1.0}
    assert 0.0 <= episode["score"] <= 1.0
