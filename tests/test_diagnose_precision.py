"""``ejgym diagnose precision``: the optimal feedback with errors on its actions, beside a network's own errors (issue 28).

The errors are checked against their definition (a Gaussian of the asked share of the range's half-width, clipped
to the bounds) with a stand-in expert; the network's distance to the expert is checked to be zero for a "network"
that is the expert itself and to be the distance worked out by hand for a constant one; the refusals are one line
naming the flag.
"""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import gymnasium as gym
import numpy as np
import pytest

from agents.guided.experts import Expert, make_expert
from experiments.cli import main
from experiments.commands import diagnose_precision as precision

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

VSA = "VSAEnergyPumpingLinearT2-v0"
REST = "ViscoElasticRestToRestA-v0"
TINY_PPO = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"}


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main([str(a) for a in argv])
    return status, out.getvalue(), err.getvalue()


class _Constant:
    """A stand-in problem expert: always ``value``."""

    solves = 0

    def __init__(self, value: float) -> None:
        self.value = value

    def start(self) -> None:
        pass

    def action(self) -> float:
        return self.value


def test_the_error_is_a_gaussian_of_the_asked_share_of_the_half_width_clipped_to_the_bounds():
    space = gym.spaces.Box(low=-2.0, high=2.0, shape=(1,), dtype=np.float32)
    player = precision.ExpertWithErrors(Expert(_Constant(0.2), 1), space, sigma=0.1, seed=5)
    actions = np.array([player.predict(None)[0][0] for _ in range(20_000)], dtype=np.float64)
    assert actions.mean() == pytest.approx(0.2, abs=0.01)
    assert actions.std() == pytest.approx(0.1 * 2.0, rel=0.03)  # half-width 2
    at_bound = precision.ExpertWithErrors(Expert(_Constant(2.0), 1), space, sigma=0.5, seed=5)
    pushed = np.array([at_bound.predict(None)[0][0] for _ in range(2_000)])
    assert pushed.max() == 2.0 and 0.4 < np.mean(pushed == 2.0) < 0.6  # half the draws clipped back to the bound
    exact = precision.ExpertWithErrors(Expert(_Constant(-0.7), 1), space, sigma=0.0, seed=5)
    assert exact.predict(None)[0][0] == np.float32(-0.7)


def test_a_network_that_plays_the_experts_own_actions_is_at_distance_zero_at_every_decision():
    from agents.rollout import run_episodes

    env = gym.make(REST)
    played = run_episodes(precision.ExpertWithErrors(make_expert(env), env.action_space, 0.0, 0), env, 1,
                          seed=10_000, record_actions=True)[0]  # fmt: skip
    actions = iter(played.actions)

    class Replay:
        """The expert's episode, action after action: the watching expert sees its own states again."""

        def predict(self, observation, deterministic=True):
            return np.array([next(actions)], dtype=np.float32), None

    records, errors = precision._network_errors(Replay(), env, make_expert(env), episodes=1, seed=10_000)
    env.close()
    assert played.success and records[0].steps == played.steps
    assert errors["all"]["decisions"] == played.steps  # a decision every env step (no action repeat here)
    assert errors["all"]["rms"] == 0.0 and errors["all"]["share_above"]["0.003"] == 0.0
    assert errors["expert_inside"]["decisions"] + errors["expert_at_a_bound"]["decisions"] == played.steps


def test_a_constant_network_is_at_the_distance_worked_out_from_the_experts_actions():
    env = gym.make(REST)
    expert = make_expert(env)
    labels: list[float] = []
    label = expert.label

    def recorded() -> float | None:
        value = label()
        labels.append(value)
        return value

    expert.label = recorded  # type: ignore[method-assign]

    class Zero:
        def predict(self, observation, deterministic=True):
            return np.zeros(1, dtype=np.float32), None

    _, errors = precision._network_errors(Zero(), env, expert, episodes=1, seed=10_000)
    env.close()
    distances = np.abs(np.array(labels))  # the range is [-1, 1]: half-width 1
    assert errors["all"]["decisions"] == len(labels)
    assert errors["all"]["rms"] == pytest.approx(float(np.sqrt(np.mean(distances**2))), rel=1e-12)
    assert errors["expert_at_a_bound"]["decisions"] == int(np.sum(distances >= 1.0))


@pytest.fixture(scope="module")
def vsa_folder(tmp_path_factory):
    """A tiny PPO shipped on the VSA preset."""
    from agents.shipping import export_run
    from agents.train import Trainer
    from agents.train_config import TrainConfig

    root = tmp_path_factory.mktemp("train_vsa")
    torch.set_num_threads(1)
    config = TrainConfig(
        algo="ppo",
        env_id=VSA,
        out=str(root),
        run_name="run",
        overrides=dict(TINY_PPO),
        timesteps=64,
        eval_freq=0,
        eval_episodes=1,
        checkpoint_freq=0,
        progress_bar=False,
    )
    return export_run(Trainer(config).run(), root / "shipped")["selected"]


def test_the_json_has_both_measurements_on_validation_episodes_by_default(vsa_folder):
    status, out, err = _cli(["diagnose", "precision", "--model", vsa_folder, "--episodes", "2", "--sigma", "0,0.5"])
    assert status == 0, err
    result = json.loads(out)
    assert result["seed"] == 10_000 and result["validation_episodes"] is True and result["episodes"] == 2
    assert [row["sigma"] for row in result["expert_with_errors"]] == [0.0, 0.5]
    exact, noisy = result["expert_with_errors"]
    assert exact["median"] >= noisy["median"]  # errors as large as half the range cost the feedback its optimum
    assert set(result["network_errors"]) == {"all", "expert_at_a_bound", "expert_inside"}
    assert 0.0 <= result["network"]["median"] <= 1.0 + 1e-9


BAD = [
    (["--sigma", "-0.1"], "--sigma"),
    (["--sigma", "nan"], "--sigma"),
    (["--sigma", "0,three"], "--sigma"),
    (["--sigma", "2.5"], "--sigma"),
    (["--episodes", "0"], "--episodes"),
    (["--seed", "-1"], "--seed"),
    (["--model", "nowhere"], "--model"),
    (["--env-kwargs", "no_such_argument=1"], "--env-kwargs"),
]


@pytest.mark.parametrize(("extra", "flag"), BAD)
def test_bad_input_is_one_line_naming_the_flag(extra, flag, vsa_folder, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status, out, err = _cli(["diagnose", "precision", "--model", vsa_folder, "--episodes", "1", *extra])
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("ejgym: error:") and flag in err, err


def test_episodes_off_the_validation_seeds_are_said_to_be(vsa_folder):
    status, out, err = _cli(["diagnose", "precision", "--model", vsa_folder, "--episodes", "1", "--sigma", "0",
                             "--seed", "1000000"])  # fmt: skip
    assert status == 0, err
    assert json.loads(out)["validation_episodes"] is False  # the test episodes' first seed


@pytest.fixture(scope="module")
def rest_folder(tmp_path_factory):
    """A tiny PPO shipped on a rest-to-rest preset."""
    from agents.shipping import export_run
    from agents.train import Trainer
    from agents.train_config import TrainConfig

    root = tmp_path_factory.mktemp("train_rest")
    torch.set_num_threads(1)
    config = TrainConfig(algo="ppo", env_id=REST, out=str(root), run_name="run", overrides=dict(TINY_PPO), timesteps=64,
                         eval_freq=0, eval_episodes=1, checkpoint_freq=0, progress_bar=False)  # fmt: skip
    return export_run(Trainer(config).run(), root / "shipped")["selected"]


def test_the_feedback_moved_by_no_perturbation_gives_the_same_action_and_steps(rest_folder):
    """``--perturb 0``: re-solved from the very state, fresh, the feedback changes nothing (the measurement's zero);
    a move of a few goal boxes changes the steps somewhere and never gives a change outside the action range."""
    result = precision.diagnose(rest_folder, None, None, 1, 10_000, (0.0,), perturbations=(0.0, 3.0))
    assert result["perturbation_unit"].startswith("the goal box's half-width")
    still, moved = result["label_sensitivity"]
    assert still["perturbation"] == 0.0 and still["steps_changed"] == 0.0
    decisions = still["expert_inside"]["decisions"] + still["expert_at_a_bound"]["decisions"]
    assert decisions > 0
    for part in ("expert_inside", "expert_at_a_bound"):
        if still[part]["decisions"]:
            assert still[part]["median"] == 0.0 and still[part]["share_above"] == {"0.01": 0.0, "0.1": 0.0}
        if moved[part]["decisions"]:
            assert 0.0 <= moved[part]["median"] <= 2.0
    assert moved["expert_inside"]["decisions"] + moved["expert_at_a_bound"]["decisions"] <= decisions
    assert moved["steps_changed"] > 0.0  # three goal boxes away the least number of steps is not always the same


@pytest.mark.parametrize("value", ["-1", "nan", "0,x", "101"])
def test_a_bad_perturbation_is_one_line_naming_the_flag(value, vsa_folder):
    status, out, err = _cli(["diagnose", "precision", "--model", vsa_folder, "--episodes", "1", "--perturb", value])
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--perturb" in err, err


def test_a_perturbation_asked_of_a_problem_without_a_goal_box_is_refused(vsa_folder):
    status, out, err = _cli(["diagnose", "precision", "--model", vsa_folder, "--episodes", "1", "--sigma", "0",
                             "--perturb", "0.1"])  # fmt: skip
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert "--perturb" in err and "goal box" in err and "Traceback" not in err
