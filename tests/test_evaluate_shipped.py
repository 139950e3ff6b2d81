"""``ejgym evaluate --model DIR`` scores a shipped agent (agents/shipping/) as it scores the run's own ``.zip``.

One tiny PPO run (a few hundred steps, net_arch [8], VecNormalize and ActionRepeat 4 from the VSA's YAML
block) is trained through :func:`agents.train.train` and shipped with :func:`agents.shipping.export_run`.
The independent reference is ``ejgym evaluate --model RUN/best_model.zip``: SB3's own model (torch,
float32) behind VecNormalize's own statistics, both loaded from the run's pickles. The shipped agent is
evaluated from its folder alone (the run folder gone, pickle disabled). SB3 computes in float32 and the
shipped policy in float64 on the same float32 weights, so the actions agree to float32 rounding only.
"""

from __future__ import annotations

import io
import json
import pickle
import shutil
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from agents.evaluate import evaluate_model
from agents.shipping import POLICY_JSON, POLICY_NPZ, export_run
from agents.train import train
from agents.train_config import TrainConfig
from experiments.cli import main

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

VSA = "VSAEnergyPumpingLinearT2-v0"
OTHER = "VSAEnergyPumpingCubicT2-v0"  # same spaces, other dynamics: an --env override
EPISODES = ["--episodes", "3"]
ACTION_RTOL = 1e-6  # of the largest action: float32 rounding (~6e-8 relative) of a [8] network's few operations
SCORE_RTOL = 1e-6
STATE_TOL = {"rtol": 1e-6, "atol": 1e-8}  # the same dynamics driven by actions that differ by float32 rounding


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main([str(a) for a in argv])
    return status, out.getvalue(), err.getvalue()


def _json(argv: list[str]) -> dict:
    status, out, err = _cli([*argv, "--json"])
    assert status == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The run folder, its shipped copy and the references scored from the run's ``.zip`` files (before they go)."""
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("train")
    config = TrainConfig(
        algo="ppo",
        env_id=VSA,
        timesteps=256,
        out=str(root),
        run_name="run",
        eval_freq=128,
        eval_episodes=1,
        progress_bar=False,
        overrides={"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 2, "policy_kwargs": "dict(net_arch=[8])"},
    )
    run_dir = train(config, scorer=lambda records: [{"score": 0.5} for _ in records])
    shipped = export_run(run_dir, tmp_path_factory.mktemp("ship") / "shipped")
    zips = {name: run_dir / f"{stem}.zip" for name, stem in (("selected", "best_model"), ("final", "final_model"))}
    reference = {name: _json(["evaluate", "--model", model, *EPISODES]) for name, model in zips.items()} | {
        "other": _json(["evaluate", "--model", zips["selected"], "--env", OTHER, *EPISODES])
    }
    trajectories = evaluate_model(zips["selected"], episodes=3, record_trajectory=True).episodes
    record = json.loads((run_dir / "config.json").read_text())
    shutil.rmtree(run_dir)  # the shipped folders must stand alone
    return {"shipped": shipped, "reference": reference, "trajectories": trajectories, "record": record}


@pytest.fixture
def no_pickle(monkeypatch):
    """Any unpickling while the shipped agent is evaluated fails the test."""

    def refuse(*args, **kwargs):
        raise AssertionError("a pickle was loaded")

    for name in ("load", "loads", "Unpickler"):
        monkeypatch.setattr(pickle, name, refuse)


def _assert_same_scores(ours: dict, theirs: dict) -> None:
    assert len(ours["episodes"]) == len(theirs["episodes"]) == 3
    for a, b in zip(ours["episodes"], theirs["episodes"], strict=True):
        assert a["seed"] == b["seed"] and a["steps"] == b["steps"] and a["success"] == b["success"]
        np.testing.assert_allclose(a["score"], b["score"], rtol=SCORE_RTOL)
        np.testing.assert_allclose(a["final_state"], b["final_state"], **STATE_TOL)
    for key, value in theirs["summary"].items():
        if isinstance(value, float):
            np.testing.assert_allclose(ours["summary"][key], value, rtol=SCORE_RTOL, err_msg=key)
        else:
            assert ours["summary"][key] == value, key


@pytest.mark.parametrize("checkpoint", ["selected", "final"])
def test_a_shipped_agent_scores_as_its_zip(run, checkpoint, no_pickle):
    ours = _json(["evaluate", "--model", run["shipped"][checkpoint], *EPISODES])
    theirs = run["reference"][checkpoint]
    assert set(ours) == set(theirs)  # the same JSON fields
    assert ours["env_id"] == theirs["env_id"] == VSA
    assert ours["env_kwargs"] == theirs["env_kwargs"] == run["record"]["env_kwargs"]
    assert ours["algo"] == theirs["algo"] == "ppo" and ours["train_seed"] == theirs["train_seed"] == 0
    assert ours["model"] == str(run["shipped"][checkpoint]) and ours["policy"] == f"ppo ({checkpoint})"
    _assert_same_scores(ours, theirs)


def test_a_shipped_agent_acts_as_its_zip(run, no_pickle):
    ours = evaluate_model(run["shipped"]["selected"], episodes=3, record_trajectory=True).episodes
    theirs = run["trajectories"]
    for a, b in zip(ours, theirs, strict=True):
        assert len(a["actions"]) == len(b["actions"]) > 20  # one action per decision (ActionRepeat 4), as the zip
        largest = float(np.max(np.abs(b["actions"])))
        # a barely trained [8] network acts inside the bounds (-1, 1): the network, not the clipping, is compared
        assert 0 < largest < 0.99 and len(set(b["actions"])) == len(b["actions"])
        np.testing.assert_allclose(a["actions"], b["actions"], rtol=0, atol=ACTION_RTOL * largest)
        np.testing.assert_allclose(a["states"], b["states"], **STATE_TOL)


def test_env_overrides_apply_to_a_shipped_agent(run, no_pickle):
    ours = _json(["evaluate", "--model", run["shipped"]["selected"], "--env", OTHER, *EPISODES])
    assert ours["env_id"] == OTHER
    _assert_same_scores(ours, run["reference"]["other"])
    status, _, err = _cli(["evaluate", "--model", run["shipped"]["selected"], "--env-kwargs", "bogus=1", *EPISODES])
    assert status == 2 and "bogus" in err and len(err.strip().splitlines()) == 1


def _copy(run, tmp_path: Path) -> Path:
    folder = tmp_path / "agent"
    shutil.copytree(run["shipped"]["selected"], folder)
    return folder


def _refused(argv: list[str], *needles: str) -> str:
    status, out, err = _cli(argv)
    lines = err.strip().splitlines()
    assert status == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith("ejgym: error: --model") and "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def test_a_folder_without_policy_json_is_refused(run, tmp_path):
    folder = _copy(run, tmp_path)
    (folder / POLICY_JSON).unlink()
    _refused(["evaluate", "--model", folder], str(folder), POLICY_JSON)
    _refused(["evaluate", "--model", tmp_path / "nowhere"], "nowhere")


def test_a_folder_without_policy_npz_is_refused(run, tmp_path):
    folder = _copy(run, tmp_path)
    (folder / POLICY_NPZ).unlink()
    _refused(["evaluate", "--model", folder], str(folder / POLICY_NPZ), "missing")


def test_a_tampered_policy_json_is_refused_naming_the_key(run, tmp_path, no_pickle):
    folder = _copy(run, tmp_path)
    config = json.loads((folder / POLICY_JSON).read_text())
    k = next(i for i, layer in enumerate(config["layers"]) if layer["type"] == "activation")
    config["layers"][k]["name"] = "os.system"
    (folder / POLICY_JSON).write_text(json.dumps(config))
    _refused(["evaluate", "--model", folder], str(folder / POLICY_JSON), f"layers[{k}].name", "os.system")
    config = json.loads((run["shipped"]["selected"] / POLICY_JSON).read_text())
    config["wrappers"] = [{"name": "subprocess.Popen", "kwargs": {}}]
    (folder / POLICY_JSON).write_text(json.dumps(config))
    _refused(["evaluate", "--model", folder], str(folder / POLICY_JSON), "wrappers", "subprocess.Popen")


def test_a_tampered_policy_npz_is_refused_naming_the_key(run, tmp_path, no_pickle):
    folder = _copy(run, tmp_path)
    with np.load(folder / POLICY_NPZ) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["layers.0.weight"] = arrays["layers.0.weight"][:, :-1]
    np.savez(folder / POLICY_NPZ, **arrays)
    _refused(["evaluate", "--model", folder], str(folder / POLICY_NPZ), "layers.0.weight", "shape")
    arrays["layers.0.weight"] = np.array([print], dtype=object)  # would need pickle to read
    np.savez(folder / POLICY_NPZ, **arrays)
    _refused(["evaluate", "--model", folder], str(folder / POLICY_NPZ), "layers.0.weight")
