"""Where a rest-to-rest episode loses its time: the earliest arrival k * hold + N*(x_k) along its decisions."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from agents.problems import problem_of
from agents.problems.rest_to_rest import episode_feedback
from envs.wrappers import ActionRepeat
from experiments.cli import main
from optimal.rest_to_rest.feedback import earliest_arrivals

HOLD = 4


def held_episode(env_id, spoil=None, seed=0):
    """The held LP optimum played in the env (decisions every HOLD steps); ``spoil``: {decision: action} replaced."""
    env = ActionRepeat(gym.make(env_id), repeat=HOLD)
    env.reset(seed=seed)
    episode = problem_of(env).episode(env)
    expert = episode_feedback(episode, HOLD)
    states, actions, terminated, truncated = [], [], False, False
    while not (terminated or truncated):
        states.append(np.array(env.unwrapped.state, dtype=np.float64))
        action = float(expert.decide(states[-1]).action)
        action = (spoil or {}).get(len(actions), action)
        actions.append(action)
        _, _, terminated, truncated, _ = env.step(np.array([action], dtype=np.float32))
    elapsed = round(env.unwrapped.elapsed_time / episode.task.dt)  # the env step of the arrival
    env.close()
    assert terminated
    fresh = episode_feedback(episode, HOLD)
    return states, actions, elapsed, fresh


def test_the_held_optimum_keeps_its_earliest_arrival_and_a_spoilt_decision_raises_it():
    states, _, arrival, feedback = held_episode("ViscoElasticRestToRestC-v0")
    arrivals = earliest_arrivals(feedback, states)
    assert arrivals == [arrival] * len(states)  # optimal: nothing lost, and the bound is the arrival itself
    # decision 10 (full force, mid-motion) coasts instead; the expert plays optimally from wherever it is after
    states, _, spoilt_arrival, feedback = held_episode("ViscoElasticRestToRestC-v0", spoil={10: 0.0})
    arrivals = earliest_arrivals(feedback, states)
    assert arrivals[:11] == [arrival] * 11
    assert arrivals[11:] == [spoilt_arrival] * (len(states) - 11) and spoilt_arrival > arrival


def write_result(tmp_path, env_id, states, actions, arrival, dt=0.05, task="rest-to-rest"):
    episode = {
        "task": task, "seed": 0, "states": [list(s) for s in states], "actions": [[a] for a in actions],
        "time": arrival * dt, "success": True, "target": 10.0, "lp_steps": 142,
    }  # fmt: skip
    run = {"config": {"decision_period": HOLD}, "evaluation": {"env_id": env_id, "env_kwargs": {}, "episodes": [episode]}}
    path = tmp_path / "agent.json"
    path.write_text(json.dumps(run))
    return path


def test_the_command_names_the_decisions_that_lost_steps(tmp_path, capsys):
    states, actions, arrival, _ = held_episode("ViscoElasticRestToRestC-v0", spoil={10: 0.0, 20: 1.0})
    path = write_result(tmp_path, "ViscoElasticRestToRestC-v0", states, actions, arrival)
    assert main(["diagnose", "rest-to-rest", str(path)]) == 0
    (report,) = json.loads(capsys.readouterr().out)
    assert report["hold"] == HOLD and report["arrival_steps"] == arrival == report["earliest_arrivals"][-1]
    assert [entry["decision"] for entry in report["lost"]] == [10, 20]
    assert report["held_optimum_steps"] + sum(entry["steps"] for entry in report["lost"]) == arrival


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"task": "energy-pumping"}, "rest-to-rest task"),
        ({"states_shift": 1.0}, "not the recorded episode's start"),
        ({"states": []}, "no recorded trajectory"),
    ],
)
def test_files_that_cannot_be_diagnosed_are_refused_by_name(tmp_path, capsys, change, message):
    states, actions, arrival, _ = held_episode("ViscoElasticRestToRestC-v0")
    path = write_result(
        tmp_path, "ViscoElasticRestToRestC-v0", states, actions, arrival, task=change.get("task", "rest-to-rest")
    )
    run = json.loads(path.read_text())
    episode = run["evaluation"]["episodes"][0]
    if "states" in change:
        episode["states"] = change["states"]
    if "states_shift" in change:
        episode["states"][0][0] += change["states_shift"]
    path.write_text(json.dumps(run))
    assert main(["diagnose", "rest-to-rest", str(path)]) == 2
    assert message in capsys.readouterr().err
    assert main(["diagnose", "rest-to-rest", str(path), "--episode", "3"]) == 2
    assert "--episode" in capsys.readouterr().err
    assert main(["diagnose", "rest-to-rest", str(tmp_path / "missing.json")]) == 2
    assert "not a readable JSON result file" in capsys.readouterr().err
