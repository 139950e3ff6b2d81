"""``ejgym bench decisions``: a shipped network's cost per decision beside the optimal feedback's (issue 28 item 1).

A tiny PPO (64 timesteps, net_arch [8]) is trained on one preset of each problem with an expert's feedback and
shipped with :func:`agents.shipping.export_run`. The episode the command plays is checked against
:func:`agents.evaluate.evaluate_shipped` on the same seed (the network acts, the feedback is only asked): its
decisions, return and the states at which both sides were asked. The timings are checked for being there and
consistent with one another (the ratios from the reported medians and means), never for their size.
"""

from __future__ import annotations

import io
import json
import math
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from agents.episode_sets import HELD_OUT_SEED
from agents.evaluate import evaluate_shipped
from agents.guided.experts import Expert
from agents.problems import PROBLEMS
from agents.shipping import ShippedPolicy, export_run
from experiments.cli import main

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

ENVS = {"ViscoElasticRestToRestA-v0": "RestToRestExpert", "VSAEnergyPumpingLinearT2-v0": "VSAExpert"}
TINY_PPO = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "policy_kwargs": "dict(net_arch=[8])"}
VSA = "VSAEnergyPumpingLinearT2-v0"


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main([str(a) for a in argv])
    return status, out.getvalue(), err.getvalue()


def _ship(env_id: str, root) -> object:
    """The selected model of a tiny PPO run on ``env_id`` (64 timesteps), shipped under ``root``."""
    from agents.train import Trainer
    from agents.train_config import TrainConfig

    torch.set_num_threads(1)
    config = TrainConfig(
        algo="ppo",
        env_id=env_id,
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


@pytest.fixture(scope="module", params=list(ENVS))
def shipped(request, tmp_path_factory):
    """``(env id, folder)`` of a tiny PPO shipped on each preset."""
    return request.param, _ship(request.param, tmp_path_factory.mktemp("train"))


@pytest.fixture(scope="module")
def vsa_folder(tmp_path_factory):
    """A tiny PPO shipped on the VSA preset, for the refusals."""
    return _ship(VSA, tmp_path_factory.mktemp("train_vsa"))


def _asked(monkeypatch) -> dict[str, list]:
    """Record the env state at every feedback query and count the network's predictions (both still run)."""
    asked: dict[str, list] = {"feedback_states": [], "network_calls": []}
    label, predict = Expert.label, ShippedPolicy.predict

    def recorded_label(self):
        asked["feedback_states"].append(np.array(self.problem_expert.env.unwrapped.state, dtype=np.float64))
        return label(self)

    def recorded_predict(self, observation, *args, **kwargs):
        asked["network_calls"].append(np.array(observation))
        return predict(self, observation, *args, **kwargs)

    monkeypatch.setattr(Expert, "label", recorded_label)
    monkeypatch.setattr(ShippedPolicy, "predict", recorded_predict)
    return asked


def test_the_network_plays_the_episode_and_both_sides_are_timed_at_each_of_its_decisions(shipped, monkeypatch):
    env_id, folder = shipped
    reference = evaluate_shipped(folder, episodes=1, seed=HELD_OUT_SEED, record_trajectory=True).episodes[0]
    asked = _asked(monkeypatch)
    status, out, err = _cli(["bench", "decisions", "--model", folder, "--episodes", "1", "--json"])
    monkeypatch.undo()
    assert status == 0, err
    result = json.loads(out)
    steps = reference["steps"]
    assert steps > 1
    assert result["env_id"] == env_id and result["episodes"] == 1 and result["seed"] == HELD_OUT_SEED
    assert result["decisions"] == steps and [e["decisions"] for e in result["per_episode"]] == [steps]
    episode = result["per_episode"][0]
    assert episode["seed"] == HELD_OUT_SEED
    assert episode["return"] == pytest.approx(reference["episode_return"], rel=1e-12, abs=1e-12)
    assert episode["time"] == pytest.approx(reference["time"], rel=1e-12)
    # the feedback was asked once per decision, at the states the network's episode went through
    # and the network once at each decision beside it, then once more on the same observations, alone
    calls = asked["network_calls"]
    assert len(calls) == 2 * steps
    np.testing.assert_array_equal(np.array(calls[:steps]), np.array(calls[steps:]))
    assert len(result["network_alone"]["wall"]) == 3
    np.testing.assert_allclose(np.array(asked["feedback_states"]), np.array(reference["states"][:-1]), rtol=0, atol=0)
    assert result["feedback"]["expert"] == ENVS[env_id]
    assert result["decision_period"] == 4  # the presets' ActionRepeat 4 (their YAML blocks)


def test_the_timings_are_all_there_and_the_ratios_are_of_the_reported_numbers(shipped):
    _, folder = shipped
    status, out, err = _cli(["bench", "decisions", "--model", folder, "--episodes", "1", "--json"])
    assert status == 0, err
    result = json.loads(out)
    for side in ("network", "feedback", "network_alone"):
        for clock in ("wall", "cpu"):
            numbers = result[side][clock]
            assert set(numbers) == {"median_s", "mean_s", "p95_s"}
            assert all(math.isfinite(value) and value > 0 for value in numbers.values()), (side, clock, numbers)
            assert numbers["median_s"] <= numbers["p95_s"]
    for clock in ("wall", "cpu"):
        for kind in ("median", "mean"):
            expected = result["network"][clock][f"{kind}_s"] / result["feedback"][clock][f"{kind}_s"]
            assert result["ratio"][clock][kind] == pytest.approx(expected, rel=1e-12)
            alone = result["network_alone"][clock][f"{kind}_s"] / result["feedback"][clock][f"{kind}_s"]
            assert result["ratio_alone"][clock][kind] == pytest.approx(alone, rel=1e-12)
    assert result["goal_ratio"] == 0.01
    assert result["meets_goal"] == (result["ratio"]["wall"]["median"] <= 0.01)
    assert result["meets_goal_alone"] == (result["ratio_alone"]["wall"]["median"] <= 0.01)
    assert result["feedback"]["failures"] == sum(e["feedback_failures"] for e in result["per_episode"])
    assert result["feedback"]["setup_s"]["wall"] > 0
    assert result["command"] == f"ejgym bench decisions --model {folder} --episodes 1 --json"
    assert result["date"] == result["machine"]["date"] and result["machine"]["cpus"] >= 1


def test_without_json_one_summary_line(vsa_folder):
    status, out, err = _cli(["bench", "decisions", "--model", vsa_folder, "--episodes", "1", "--seed", "7"])
    assert status == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1
    assert VSA in lines[0] and "1 episodes" in lines[0] and "VSAExpert" in lines[0] and "ratio" in lines[0]


BAD = [
    (["--model", "nowhere"], "--model"),
    (["--model", "afile"], "--model"),
    (["--model", "folder"], "--model"),
    (["--episodes", "0"], "--episodes"),
    (["--episodes", "1001"], "--episodes"),
    (["--episodes", "two"], "--episodes"),
    (["--seed", "-1"], "--seed"),
    (["--env", "NoSuchEnv-v0"], "--env"),
    (["--env", "Pendulum-v1"], "--env"),
    (["--env-kwargs", "no_such_argument=1"], "--env-kwargs"),
]


@pytest.mark.parametrize(("extra", "flag"), BAD)
def test_bad_input_is_one_line_naming_the_flag(extra, flag, vsa_folder, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "folder").mkdir()
    argv = ["bench", "decisions", "--model", vsa_folder, "--episodes", "1"]
    status, out, err = _cli([*argv, *extra])
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("ejgym: error:") and flag in err, err


def test_a_problem_without_an_optimal_feedback_is_refused_by_name(vsa_folder, monkeypatch):
    monkeypatch.setattr(PROBLEMS["energy-pumping"], "expert", None)
    status, out, err = _cli(["bench", "decisions", "--model", vsa_folder, "--episodes", "1"])
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "--env" in err and "optimal feedback" in err, err
    assert "rest-to-rest" in err  # names where a feedback exists
