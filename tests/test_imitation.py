"""Behaviour cloning and DAgger from the optimal feedback (issue 13, items 3(b) and 3(c))."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np
import pytest

from agents.algorithms import algorithm as algorithm_spec
from agents.guided import GuidedContext, guided_method
from agents.guided.bc import BehaviourCloning
from agents.guided.dagger import DAgger
from agents.guided.experts import make_expert
from agents.guided.fit import deterministic_actions
from agents.train import TrainConfig, Trainer, make_training_env

VSA = "VSAEnergyPumpingLinearT2-v0"
REST = "ViscoElasticRestToRestA-v0"
THROW = "VSAThrowingLinearT2-v0"  # the throwing objective: the expert maximises |q'(T)|
TINY = {
    "ppo": {"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[32, 32])"},
    "sac": {"learning_starts": 16, "batch_size": 16, "buffer_size": 1000, "policy_kwargs": "dict(net_arch=[32, 32])"},
}
TINY["crossq"] = dict(TINY["sac"])


def config(tmp_path: Any, env_id: str, algo: str = "ppo", guided: dict[str, Any] | None = None) -> TrainConfig:
    return TrainConfig(
        algo=algo,
        env_id=env_id,
        out=str(tmp_path),
        run_name="run",
        overrides=dict(TINY[algo]),
        timesteps=64,
        eval_freq=0,
        checkpoint_freq=0,
        progress_bar=False,
        guided=guided,
    )


def fresh_model(tmp_path: Any, env_id: str, algo: str, guided: dict[str, Any]) -> tuple[Any, Any]:
    """A freshly built model and the guided method of its run, as the trainer makes them (without training)."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)  # as the trainer runs (TrainConfig.torch_threads)
    trainer = Trainer(config(tmp_path, env_id, algo, guided))
    hyperparams = trainer.hyperparams
    vec_env = make_training_env(env_id, hyperparams, trainer.env_kwargs, 0)
    if hyperparams.normalize is not None:
        vec_env = VecNormalize(vec_env, **hyperparams.normalize)
    model = algorithm_spec(algo).load_class()(env=vec_env, seed=0, **hyperparams.model_kwargs)
    return model, trainer.guided


def expert_trajectory(method: Any) -> tuple[np.ndarray, np.ndarray]:
    """The noise-free expert's own observations and actions (one episode from the run's seed)."""
    env = method.context.make_env()
    expert = make_expert(env)
    observation, _ = env.reset(seed=method.context.seed)
    expert.start()
    observations, actions = [], []
    while True:
        action = expert.label()
        assert action is not None
        observations.append(observation)
        actions.append(action)
        observation, _, terminated, truncated, _ = env.step(np.array([action], dtype=np.float32))
        if terminated or truncated:
            return np.asarray(observations, dtype=np.float64), np.asarray(actions)


def agreement(model: Any, observations: np.ndarray, actions: np.ndarray) -> float:
    """Fraction of the states at which the deterministic action is within 0.25 of the expert's."""
    return float(np.mean(np.abs(deterministic_actions(model, observations) - actions) <= 0.25))


@pytest.mark.parametrize(("env_id", "algo"), [(VSA, "ppo"), (VSA, "sac"), (VSA, "crossq"), (REST, "ppo"), (THROW, "ppo")])
def test_behaviour_cloning_makes_the_policy_act_as_the_expert(tmp_path: Any, env_id: str, algo: str) -> None:
    settings = {"method": "bc", "episodes": 3, "epochs": 300, "learning_rate": 3e-3}  # a tiny network: a faster fit
    model, method = fresh_model(tmp_path, env_id, algo, settings)
    observations, actions = expert_trajectory(method)
    before = agreement(model, observations, actions)
    report = method.pretrain(model)
    after = agreement(model, observations, actions)
    assert before <= 0.3  # a fresh network's action is about 0; the expert's are mostly +-1
    assert after >= 0.85, (
        before,
        after,
        report,
    )  # measured 0.93-1.0; the rest-to-rest labels between the bounds are the hard ones
    assert report["fit_loss"] < 0.25 * report["fit_loss_before"]


def test_behaviour_cloning_updates_the_observation_statistics(tmp_path: Any) -> None:
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "bc", "episodes": 2, "epochs": 1})
    normalizer = model.get_vec_normalize_env()
    count = float(normalizer.obs_rms.count)
    report = method.pretrain(model)
    assert report["observation_statistics_updated"] is True
    assert normalizer.obs_rms.count == pytest.approx(count + report["dataset_size"])
    observations = np.asarray(method.dataset.observations)
    np.testing.assert_allclose(normalizer.obs_rms.mean, observations.mean(axis=0), atol=1e-3)


def test_the_decision_period_expert_arrives_within_a_decision_of_the_env_optimum(tmp_path: Any) -> None:
    from agents.problems import problem_of

    _, method = fresh_model(tmp_path, REST, "ppo", {"method": "bc"})
    env = method.context.make_env()
    assert make_expert(env, "decision").period == 4 and make_expert(env, "step").period == 1
    expert = make_expert(env, "decision")
    env.reset(seed=0, options={"start": "nominal"})  # the held optimum below is from the paper's start
    episode = problem_of(env).episode(env)
    expert.start()
    while True:
        _, _, terminated, truncated, info = env.step(np.array([expert.label()], dtype=np.float32))
        if terminated or truncated:
            break
    optimum = problem_of(env).optimum(episode)
    assert terminated
    # the held LP arrives within one decision of the env's own N* dt (9.1 s on preset A), never before it
    assert optimum.lp_time - 1e-9 <= info["time"] <= optimum.lp_time + 4 * env.unwrapped.task.dt + 1e-9
    # and exactly when the best policy deciding every 4 steps does (183 steps on A)
    from optimal.rest_to_rest import RestToRestProblem, solve_held_rest_to_rest

    task = env.unwrapped.task
    held = solve_held_rest_to_rest(RestToRestProblem(task.joint, task.target, task.discretisation()), 4)
    assert round(info["time"] / task.dt) == held.diagnostics.steps


def test_dagger_labels_states_the_expert_never_visits(tmp_path: Any) -> None:
    settings = {"method": "dagger", "iterations": 3, "episodes": 1, "epochs": 20, "beta": 0.5, "beta_decay": 0.5}
    model, method = fresh_model(tmp_path, VSA, "ppo", settings)
    expert_observations, _ = expert_trajectory(method)
    report = method.pretrain(model)
    observations = np.asarray(method.dataset.observations)
    distance = np.min(np.linalg.norm(observations[:, None, :] - expert_observations[None, :, :], axis=2), axis=1)
    assert np.sum(distance > 1e-3) >= 10  # off the expert's trajectory
    assert len(observations) == report["dataset_size"] == report["expert_queries"] - report["expert_failures"]
    assert [entry["beta"] for entry in report["iterations"]] == [0.5, 0.25, 0.125]
    assert [entry["dataset_size"] for entry in report["iterations"]] == [50, 100, 150]  # 50 decisions an episode
    for entry in report["iterations"]:
        assert entry["expert_actions_executed"] < entry["decisions"]
        assert np.isfinite(entry["fit_loss"]) and entry["seconds"] > 0.0


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_guided_run_trains_end_to_end_and_writes_its_report(tmp_path: Any, algo: str) -> None:
    run_dir = Trainer(config(tmp_path, VSA, algo, {"method": "bc", "episodes": 2, "epochs": 5, "replay": True})).run()
    report = json.loads((run_dir / "guided.json").read_text())
    for key in ("expert_queries", "expert_seconds", "dataset_size", "fit_loss", "fit_loss_before", "seconds"):
        assert key in report
    assert report["method"] == "bc" and report["dataset_size"] == 100
    assert ("value_loss" in report) == (algo == "ppo")
    if algo == "sac":  # the noise-free first episode, and the noisy episode's decisions whose noise was clipped away
        assert 50 <= report["replay_transitions"] < 100
    else:
        assert report["replay_transitions"] == 0
    summary = json.loads((run_dir / "evaluations.json").read_text())
    assert summary["timesteps"] == 64 and summary["train_seconds"] >= report["seconds"]
    # the clone is scored before RL: the first point of the learning curve, a candidate best model
    first = summary["evaluations"][0]
    assert first["timesteps"] == 0 and not first["final"] and 0.0 <= first["score"] <= 1.0 + 1e-9


def test_dagger_distils_over_a_family_with_the_randomised_quantities_observed(tmp_path: Any) -> None:
    guided = {"method": "dagger", "iterations": 2, "episodes": 2, "epochs": 2, "max_queries": 400}
    model, method = fresh_model(tmp_path, "ViscoElasticRestToRestRandom-v0", "ppo", guided)
    report = method.pretrain(model)
    assert len(report["iterations"]) == 2 and report["expert_failures"] == 0
    assert report["expert_queries"] == report["dataset_size"] <= 400
    observations = np.asarray(method.dataset.observations)
    # the episodes are of different joints and targets: the observed parameters differ between them
    assert np.unique(np.round(observations[:, -4:], 9), axis=0).shape[0] > 1


def test_a_dagger_run_writes_its_iterations(tmp_path: Any) -> None:
    guided = {"method": "dagger", "iterations": 2, "episodes": 1, "epochs": 2}
    run_dir = Trainer(config(tmp_path, VSA, "ppo", guided)).run()
    report = json.loads((run_dir / "guided.json").read_text())
    assert report["method"] == "dagger" and len(report["iterations"]) == 2
    for key in ("expert_queries", "dataset_size", "fit_loss", "seconds", "new_states", "beta"):
        assert key in report["iterations"][-1]
    # each clone is scored on the trainer's validation episodes and the best one is kept
    scores = [entry["validation_score"] for entry in report["iterations"]]
    assert all(0.0 <= score <= 1.0 + 1e-9 for score in scores)
    assert report["validation_score"] >= max(scores)  # the fitted clones', or a better one during a fit
    iteration, epoch = report["kept"]
    assert [epoch, report["validation_score"]] in [v[:2] for v in report["iterations"][iteration]["validations"]]


def scripted_validation(
    method: Any, scores: list[float], returns: list[float] | None = None
) -> tuple[Any, list[np.ndarray], list[Any]]:
    """A context whose validation gives ``scores`` (and ``returns``) in turn, recording the policy's actions and statistics."""
    observations, _ = expert_trajectory(method)
    actions: list[np.ndarray] = []
    statistics: list[Any] = []

    def validate(model: Any) -> float:
        actions.append(deterministic_actions(model, observations))
        statistics.append(model.get_vec_normalize_env().obs_rms.mean.copy())
        index = len(actions) - 1
        return scores[index], (returns[index] if returns else 0.0)

    return dataclasses.replace(method.context, validate=validate), actions, statistics


@pytest.mark.parametrize(("scores", "kept"), [([0.5, 0.9, 0.2], 1), ([0.7, 0.7, 0.1], 1), ([0.1, 0.2, 0.3], 2)])
def test_dagger_keeps_the_clone_that_validates_best(tmp_path: Any, scores: list[float], kept: int) -> None:
    settings = {"iterations": 3, "episodes": 1, "epochs": 20, "beta": 0.5, "validate_every": 0}
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "dagger", **settings})
    context, actions, statistics = scripted_validation(method, scores)
    observations, _ = expert_trajectory(method)
    report = DAgger(context, settings).pretrain(model)
    assert len(actions) == 3 and [entry["validation_score"] for entry in report["iterations"]] == scores
    assert report["kept"] == [kept, 20] and report["validation_score"] == scores[kept]
    assert not np.array_equal(actions[0], actions[2])  # the clones differ, so the check below can fail
    np.testing.assert_array_equal(deterministic_actions(model, observations), actions[kept])
    # the clone is kept with the observation statistics it was fitted under
    np.testing.assert_array_equal(model.get_vec_normalize_env().obs_rms.mean, statistics[kept])


def test_dagger_orders_clones_that_score_alike_by_their_return(tmp_path: Any) -> None:
    settings = {"iterations": 1, "episodes": 1, "epochs": 20, "validate_every": 5}
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "dagger", **settings})
    # none arrives (score 0): the clone that came closest, by its return, is kept
    context, actions, _ = scripted_validation(method, [0.0, 0.0, 0.0, 0.0], [-30.0, -12.0, -20.0, -25.0])
    observations, _ = expert_trajectory(method)
    report = DAgger(context, settings).pretrain(model)
    assert report["kept"] == [0, 10]
    np.testing.assert_array_equal(deterministic_actions(model, observations), actions[1])


def test_dagger_without_selection_keeps_the_last_clone_and_never_validates(tmp_path: Any) -> None:
    settings = {"iterations": 2, "episodes": 1, "epochs": 20, "beta": 0.5, "select": False}
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "dagger", **settings})
    context, actions, _ = scripted_validation(method, [1.0, 0.0])
    report = DAgger(context, settings).pretrain(model)
    assert actions == [] and report["kept"] is None and report["validation_score"] is None


def test_dagger_validates_during_a_fit_and_keeps_the_best_epoch(tmp_path: Any) -> None:
    settings = {"iterations": 1, "episodes": 1, "epochs": 20, "validate_every": 5}
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "dagger", **settings})
    context, actions, _ = scripted_validation(method, [0.1, 0.9, 0.3, 0.2])
    observations, _ = expert_trajectory(method)
    report = DAgger(context, settings).pretrain(model)
    assert report["iterations"][0]["validations"] == [[5, 0.1, 0.0], [10, 0.9, 0.0], [15, 0.3, 0.0], [20, 0.2, 0.0]]
    assert report["kept"] == [0, 10] and report["iterations"][0]["validation_score"] == 0.2
    assert not np.array_equal(actions[1], actions[3])
    np.testing.assert_array_equal(deterministic_actions(model, observations), actions[1])


def test_the_expert_budget_stops_the_rollouts(tmp_path: Any) -> None:
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "bc", "episodes": 5, "epochs": 1, "max_queries": 70})
    report = method.pretrain(model)
    assert report["expert_queries"] == 70 and report["episodes"] == 2


def test_under_a_wall_clock_budget_pretraining_stops_at_its_share(tmp_path: Any) -> None:
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "bc"})
    calls = []

    def clock() -> float:  # one second a look: the rollouts look at every decision, the fit after every epoch
        calls.append(None)
        return float(len(calls))

    context = dataclasses.replace(method.context, wall_clock_budget=100.0, train_seconds=clock)
    settings = {"episodes": 3, "epochs": 50, "budget_share": 0.5, "action_noise": 0.0, "fit_share": 0.0}
    report = BehaviourCloning(context, settings).pretrain(model)
    assert report["out_of_time"] is True and report["rollouts_out_of_time"] is True
    assert report["dataset_size"] == 49  # the 50th look is at 50 s = 0.5 of 100 s: 49 decisions labelled
    assert report["epochs"] == 1 and report["episodes"] == 1


def test_behaviour_cloning_keeps_its_fit_share_of_the_pretraining_time(tmp_path: Any) -> None:
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "bc"})
    calls = []

    def clock() -> float:  # one second a look, as above
        calls.append(None)
        return float(len(calls))

    context = dataclasses.replace(method.context, wall_clock_budget=100.0, train_seconds=clock)
    settings = {"episodes": 3, "epochs": 50, "budget_share": 0.5, "action_noise": 0.0, "fit_share": 0.4}
    report = BehaviourCloning(context, settings).pretrain(model)
    # the rollouts stop at (1 - 0.4) * 0.5 of 100 s = 30 s: the 30th look, 29 decisions labelled
    assert report["rollouts_out_of_time"] is True and report["dataset_size"] == 29
    # the fit looks after each epoch from the 31st look on and stops at the 50th (50 s): 1 + 19 epochs
    assert report["epochs"] == 20 and report["fit_loss"] < report["fit_loss_before"]


def test_a_spent_rollout_share_leaves_the_model_unfitted_without_an_error(tmp_path: Any) -> None:
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "bc"})
    # 40 s of 100: past the rollouts' 0.7 * 0.5, before the pretraining's 0.5
    context = dataclasses.replace(method.context, wall_clock_budget=100.0, train_seconds=lambda: 40.0)
    report = BehaviourCloning(context, {"budget_share": 0.5, "fit_share": 0.3}).pretrain(model)
    assert report["dataset_size"] == 0 and report["expert_queries"] == 0 and report["out_of_time"] is True


def test_a_spent_budget_leaves_the_model_unfitted(tmp_path: Any) -> None:
    model, method = fresh_model(tmp_path, VSA, "ppo", {"method": "dagger"})
    context = dataclasses.replace(method.context, wall_clock_budget=10.0, train_seconds=lambda: 10.0)
    observations, _ = expert_trajectory(method)
    before = deterministic_actions(model, observations)
    report = DAgger(context, {}).pretrain(model)
    assert report["out_of_time"] is True and report["dataset_size"] == 0 and report["expert_queries"] == 0
    np.testing.assert_array_equal(deterministic_actions(model, observations), before)


def test_the_trainer_gives_pretraining_its_clock(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import time as real_time
    import types

    import agents.train

    # The trainer's clock, one second a look (a real one would make the test depend on the machine's speed: the
    # VSA expert took 0.7-50 ms a decision on these machines)
    looks = iter(range(10**9))
    fake_time = types.SimpleNamespace(
        time=lambda: float(next(looks)), perf_counter=real_time.perf_counter, process_time=real_time.process_time
    )
    monkeypatch.setattr(agents.train, "time", fake_time)
    guided = {"method": "bc", "budget_share": 0.5}
    run_dir = Trainer(
        dataclasses.replace(config(tmp_path, VSA, "ppo", guided), timesteps=10**7, wall_clock_budget=100.0)
    ).run()
    report = json.loads((run_dir / "guided.json").read_text())
    # the rollouts get 0.7 of 0.5 of 100 s, 35 looks of the clock: inside the first of the 10 episodes (200 decisions)
    assert report["out_of_time"] is True and report["rollouts_out_of_time"] is True
    assert report["episodes"] == 1 and 0 < report["dataset_size"] < 35
    assert json.loads((run_dir / "evaluations.json").read_text())["stopped_by"] == "wall_clock"


def test_a_fit_tolerance_stops_the_fit_once_the_whole_datasets_loss_reaches_it(tmp_path: Any) -> None:
    from agents.guided.fit import TOLERANCE_EVERY

    settings = {"method": "bc", "episodes": 1, "action_noise": 0.0, "epochs": 5000, "fit_tolerance": 1e-3}
    model, method = fresh_model(tmp_path, VSA, "ppo", settings)
    report = method.pretrain(model)
    assert report["fit_stopped"] == "tolerance" and report["fit_loss"] <= 1e-3 < report["fit_loss_before"]
    # stopped at the first look at or under the tolerance: well before the cap, on a look's epoch
    assert 0 < report["epochs"] < 5000 and report["epochs"] % TOLERANCE_EVERY == 0
    # the same fit without the tolerance runs all its epochs
    model, method = fresh_model(tmp_path, VSA, "ppo", {**settings, "fit_tolerance": None, "epochs": report["epochs"] + 50})
    untolerant = method.pretrain(model)
    assert untolerant["fit_stopped"] == "epochs" and untolerant["epochs"] == report["epochs"] + 50


def test_an_unreachable_fit_tolerance_leaves_the_epochs_as_the_cap(tmp_path: Any) -> None:
    settings = {"method": "bc", "episodes": 1, "action_noise": 0.0, "epochs": 25, "fit_tolerance": 1e-30}
    model, method = fresh_model(tmp_path, VSA, "ppo", settings)
    report = method.pretrain(model)
    assert report["fit_stopped"] == "epochs" and report["epochs"] == 25 and report["fit_loss"] > 1e-30


BAD = [
    ("bc", "episodes", 0),
    ("bc", "episodes", 2.5),
    ("bc", "action_noise", -0.1),
    ("bc", "action_noise", float("nan")),
    ("bc", "epochs", 0),
    ("bc", "batch_size", True),
    ("bc", "batch_size", 1),
    ("bc", "learning_rate", 0.0),
    ("bc", "max_queries", 0),
    ("bc", "expert", "open-loop"),
    ("bc", "value", "yes"),
    ("bc", "replay", 1),
    ("bc", "log_std", float("inf")),
    ("bc", "budget_share", 0.0),
    ("bc", "budget_share", 1.5),
    ("bc", "fit_share", -0.1),
    ("bc", "fit_tolerance", 0.0),
    ("bc", "fit_tolerance", -1e-10),
    ("bc", "fit_tolerance", float("nan")),
    ("dagger", "fit_tolerance", "1e-10"),
    ("bc", "fit_share", 1.0),
    ("dagger", "iterations", 0),
    ("dagger", "beta", 1.5),
    ("dagger", "beta_decay", -0.5),
    ("dagger", "select", 1),
    ("dagger", "validate_every", -1),
    ("dagger", "learning_rate_final", 0.0),
    ("dagger", "learning_rate_final", 2e-3),  # above the learning rate (1e-3 by default): not a decay
    ("bc", "learning_rate_final", float("nan")),
    ("dagger", "interior_weight", 0.0),
    ("bc", "interior_weight", -1.0),
    ("dagger", "interior_weight", float("nan")),
]


@pytest.mark.parametrize("weight", [1.0, 5.0])
def test_the_action_loss_weights_labels_inside_the_bounds_by_the_interior_weight(tmp_path: Any, weight: float) -> None:
    """Worked out by hand from the policy's own actions: a bound label past which the action goes costs nothing,
    an interior label's squared residual counts ``interior_weight`` times, and the loss is the weighted mean."""
    import torch

    from agents.guided.dataset import Dataset
    from agents.guided.fit import _Losses

    model, _ = fresh_model(tmp_path, REST, "ppo", {"method": "dagger"})
    rng = np.random.default_rng(3)
    observations = [rng.normal(size=model.observation_space.shape) for _ in range(4)]
    labels = [1.0, -1.0, 0.3, -0.2]
    dataset = Dataset(observations=observations, labels=labels, returns=[0.0] * 4)
    losses = _Losses(model, dataset, fit_value=False, interior_weight=weight)
    model.policy.set_training_mode(False)
    with torch.no_grad():
        actions = model.policy._predict(losses.obs, deterministic=True).numpy().reshape(-1).astype(np.float64)
    residuals = actions - np.array(labels)
    residuals[0] = min(residuals[0], 0.0)  # above the upper bound label: free
    residuals[1] = max(residuals[1], 0.0)  # below the lower bound label: free
    weights = np.array([1.0, 1.0, weight, weight])
    expected = float(np.sum(weights * residuals**2) / np.sum(weights))
    assert losses.full()[0] == pytest.approx(expected, rel=1e-5)
    assert expected > 0.0


def test_the_fit_decays_its_learning_rate_by_a_cosine_to_the_final_one() -> None:
    """Written out by hand: lr_e = final + (start - final) (1 + cos(pi e / (E - 1))) / 2 for the E epochs e = 0 .. E-1."""
    from agents.guided.fit import _learning_rate

    rate = _learning_rate({"learning_rate": 1e-3, "learning_rate_final": 1e-5, "epochs": 5})
    expected = [1e-3, 1e-5 + 0.99e-3 * (1 + 0.5**0.5) / 2, 1e-5 + 0.99e-3 / 2, 1e-5 + 0.99e-3 * (1 - 0.5**0.5) / 2, 1e-5]
    assert [rate(epoch) for epoch in range(5)] == pytest.approx(expected, rel=1e-12)
    constant = _learning_rate({"learning_rate": 1e-3, "learning_rate_final": None, "epochs": 5})
    assert {constant(epoch) for epoch in range(5)} == {1e-3}


def test_a_decayed_fit_ends_on_its_final_learning_rate(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """The optimiser's learning rate at each epoch of a real fit is the schedule's (spied on Adam's step)."""
    import torch

    seen: list[float] = []
    step = torch.optim.Adam.step

    def spy(self: Any, *args: Any, **kwargs: Any) -> Any:
        seen.append(self.param_groups[0]["lr"])
        return step(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.Adam, "step", spy)
    settings = {
        "method": "bc",
        "episodes": 1,
        "action_noise": 0.0,
        "epochs": 3,
        "batch_size": 1_000_000,
        "learning_rate": 1e-3,
        "learning_rate_final": 1e-4,
    }
    model, method = fresh_model(tmp_path, VSA, "ppo", settings)
    seen.clear()
    report = method.pretrain(model)
    assert report["epochs"] == 3
    assert seen == pytest.approx([1e-3, 5.5e-4, 1e-4], rel=1e-12)  # one batch per epoch: one step each


@pytest.mark.parametrize(("name", "setting", "value"), BAD)
def test_bad_settings_are_refused_by_name(name: str, setting: str, value: Any) -> None:
    context = GuidedContext(VSA, {}, 0, 64, lambda: None)  # type: ignore[arg-type,return-value]
    with pytest.raises(ValueError, match=f"setting {setting} must"):
        guided_method({"method": name, setting: value}, context)


def test_the_registry_finds_both_methods() -> None:
    context = GuidedContext(VSA, {}, 0, 64, lambda: None)  # type: ignore[arg-type,return-value]
    assert type(guided_method({"method": "bc"}, context)) is BehaviourCloning
    assert type(guided_method({"method": "dagger"}, context)) is DAgger
    with pytest.raises(ValueError, match="unknown setting"):
        guided_method({"method": "bc", "iterations": 3}, context)


@pytest.mark.parametrize("freeze", [True, False])
def test_the_clones_observation_statistics_stay_frozen_through_rl_and_a_save(tmp_path: Any, freeze: bool) -> None:
    """RL's rollouts must not move the statistics the clone was fitted under (unless asked to), and a
    saved and reloaded normaliser stays as it was."""
    from stable_baselines3.common.vec_env import VecNormalize

    settings = {"method": "bc", "episodes": 1, "epochs": 5, "freeze_statistics": freeze}
    model, method = fresh_model(tmp_path, VSA, "ppo", settings)
    report = method.pretrain(model)
    assert report.get("observation_statistics_frozen", False) is freeze
    normalizer = model.get_vec_normalize_env()
    mean = np.array(normalizer.obs_rms.mean)
    model.learn(total_timesteps=64)  # RL rollouts through the normaliser
    assert np.array_equal(normalizer.obs_rms.mean, mean) is freeze
    normalizer.save(str(tmp_path / "vecnormalize.pkl"))
    loaded = VecNormalize.load(str(tmp_path / "vecnormalize.pkl"), model.get_env().venv)
    assert np.array_equal(loaded.obs_rms.mean, normalizer.obs_rms.mean)
    loaded.reset()
    loaded.step_async(np.zeros((loaded.num_envs, 1), dtype=np.float32))
    loaded.step_wait()
    assert np.array_equal(loaded.obs_rms.mean, normalizer.obs_rms.mean) is freeze


def test_the_rest_to_rest_clone_fitted_to_its_tolerance_replays_the_held_optimum(tmp_path: Any) -> None:
    """Case C seed 1: with 2000 epochs its fit stopped at 2e-6 and the clone never arrived (2026-12-21).

    On the paper's start (no start region), where the expert's one episode is the validation episode: the property
    is that a clone fitted to its tolerance replays its expert's episode, not that it generalises to other starts.
    """
    from agents.problems.base import EXACT_CLONE

    guided = {"method": "bc", **EXACT_CLONE, "log_std": -2.0, "budget_share": 0.5}
    trainer = Trainer(
        TrainConfig(
            algo="ppo",
            env_id="ViscoElasticRestToRestC-v0",
            env_kwargs={"start_range": None},
            seed=1,
            timesteps=16,
            out=str(tmp_path),
            run_name="run",
            eval_freq=0,
            checkpoint_freq=0,
            eval_episodes=1,
            progress_bar=False,
            guided=guided,
        )
    )
    run_dir = trainer.run()
    report = json.loads((run_dir / "guided.json").read_text())
    assert report["fit_stopped"] == "tolerance" and report["fit_loss"] <= 1e-10
    clone = trainer.evaluations[0]  # right after the fit, before any RL
    # the LP's minimum time on the 0.05 s grid is the best any policy can do: t_lp / t = 1
    assert clone["success_rate"] == 1.0 and clone["score"] == pytest.approx(1.0, abs=1e-9), clone
