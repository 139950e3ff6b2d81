"""Shipped agents (agents/shipping/): a trained policy as data, acting as stable-baselines3's own ``predict`` does.

The reference for every action is SB3's ``model.predict(normalised observation, deterministic=True)``, an
independent implementation (torch, float32); the shipped policy runs on NumPy from ``policy.npz`` and
``policy.json``. Models are trained for a few hundred steps only: what is compared is the function the
network computes, not how good it is.
"""

from __future__ import annotations

import copy
import json
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the ids)
from agents.shipping import ACTIVATIONS, POLICY_JSON, POLICY_NPZ, export, export_run, load
from envs.wrappers import DiscreteActions

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")
sb3_contrib = pytest.importorskip("sb3_contrib")

from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

R2R = "ViscoElasticRestToRestA-v0"
VSA = "VSAEnergyPumpingLinearT2-v0"


def _make(env_id: str, discrete: bool = False, rescale: tuple[float, float] | None = None):
    def make():
        env = gym.make(env_id)
        if discrete:
            env = DiscreteActions(env, n=3)
        if rescale is not None:
            env = gym.wrappers.RescaleAction(env, *rescale)
        return env

    return make


# name: (algorithm, env id, settings of the algorithm, VecNormalize settings or None, options)
CASES = {
    "ppo-r2r-normalised": (
        "PPO",
        R2R,
        {"n_steps": 64, "batch_size": 32, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16], "ortho_init": False}},
        {"clip_obs": 3.0},
        {"steps": 256, "scale_output": 10.0},  # a larger output layer: some actions clipped to the bounds
    ),
    "ppo-vsa-elu-raw": (
        "PPO",
        VSA,
        {"n_steps": 64, "batch_size": 32, "n_epochs": 2, "policy_kwargs": {"net_arch": [8], "activation_fn": "ELU"}},
        None,
        {"steps": 128},
    ),
    "ppo-r2r-discrete-normalised": (
        "PPO",
        R2R,
        {"n_steps": 64, "batch_size": 32, "n_epochs": 2, "policy_kwargs": {"net_arch": [8], "ortho_init": False}},
        {"clip_obs": 5.0},
        {"steps": 128, "discrete": True},
    ),
    "sac-r2r-normalised": (
        "SAC",
        R2R,
        {"learning_starts": 60, "batch_size": 32, "policy_kwargs": {"net_arch": [16, 16]}},
        {"clip_obs": 3.0},
        {"steps": 100},
    ),
    "sac-vsa-rescaled-raw": (
        "SAC",
        VSA,
        {"learning_starts": 60, "batch_size": 32, "policy_kwargs": {"net_arch": [8], "activation_fn": "LeakyReLU"}},
        None,
        {"steps": 100, "rescale": (-0.5, 2.0)},  # asymmetric bounds: the tanh output is scaled, not just passed
    ),
    "tqc-vsa-normalised": (
        "TQC",
        VSA,
        {"learning_starts": 60, "batch_size": 32, "policy_kwargs": {"net_arch": [16, 16], "n_quantiles": 5}},
        {"clip_obs": 10.0},
        {"steps": 100},
    ),
    "crossq-r2r-normalised": (
        "CrossQ",
        R2R,
        {"learning_starts": 60, "batch_size": 32, "policy_kwargs": {"net_arch": [16, 16]}},
        {"clip_obs": 10.0},
        {"steps": 100},
    ),
}


def _train(name: str):
    algo, env_id, settings, normalize, options = CASES[name]
    cls = getattr(sb3_contrib, algo, None) or getattr(sb3, algo)
    settings = {**settings, "policy_kwargs": dict(settings["policy_kwargs"])}
    if "activation_fn" in settings["policy_kwargs"]:
        settings["policy_kwargs"]["activation_fn"] = getattr(torch.nn, settings["policy_kwargs"]["activation_fn"])
    make = _make(env_id, options.get("discrete", False), options.get("rescale"))
    venv = DummyVecEnv([make])
    venv.seed(0)
    if normalize is not None:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, **normalize)
    torch.manual_seed(0)
    model = cls("MlpPolicy", venv, seed=0, device="cpu", **settings)
    model.learn(options["steps"])
    if "scale_output" in options:
        with torch.no_grad():
            model.policy.action_net.weight.mul_(options["scale_output"])
    normalizer = venv if normalize is not None else None
    if normalizer is not None:
        normalizer.training = False
    return model, normalizer, make


def _observations(make, n_rollout: int = 200, n_uniform: int = 200, seed: int = 0) -> np.ndarray:
    """Observations met under random actions, and observations drawn across the whole observation space."""
    env = make()
    env.action_space.seed(seed)
    observations = []
    observation, _ = env.reset(seed=seed)
    while len(observations) < n_rollout:
        observations.append(observation)
        observation, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            observation, _ = env.reset()
    space = env.observation_space
    rng = np.random.default_rng(seed)
    uniform = rng.uniform(space.low, space.high, size=(n_uniform, *space.shape)).astype(space.dtype)
    return np.concatenate([np.asarray(observations, dtype=space.dtype), uniform])


@pytest.fixture(scope="module")
def trained():
    """The models of :data:`CASES`, each trained once, on one torch thread (as ``ejgym train`` does)."""
    cache: dict[str, tuple] = {}
    threads = torch.get_num_threads()

    def get(name: str):
        if name not in cache:
            torch.set_num_threads(1)
            try:
                cache[name] = _train(name)
            finally:
                torch.set_num_threads(threads)
        return cache[name]

    return get


def _reference(model, normalizer, observations):
    network_input = normalizer.normalize_obs(observations) if normalizer is not None else observations
    return model.predict(network_input, deterministic=True)[0]


def _float64_network(model, network_input: np.ndarray) -> np.ndarray:
    """The last layer of SB3's own actor modules run in float64 (the Gaussian mean, tanh's argument, or the logits)."""
    policy = copy.deepcopy(model.policy).double()
    policy.set_training_mode(False)
    x = torch.from_numpy(network_input.astype(np.float64))
    with torch.no_grad():
        if hasattr(policy, "mlp_extractor"):
            return policy.action_net(policy.mlp_extractor.policy_net(x)).numpy()
        return policy.actor.mu(policy.actor.latent_pi(x)).numpy()


@pytest.mark.parametrize("name", list(CASES))
def test_a_shipped_policy_acts_as_sb3_predict(name, trained, tmp_path):
    model, normalizer, make = trained(name)
    shipped = load(export(model, normalizer, tmp_path / "agent", {"checkpoint": "final", "seed": 0}))
    observations = _observations(make)
    reference = _reference(model, normalizer, observations)
    actions, state = shipped.predict(observations)
    assert state is None
    assert actions.shape == reference.shape and actions.dtype == reference.dtype
    if CASES[name][4].get("discrete"):
        np.testing.assert_array_equal(actions, reference)
        assert len(np.unique(reference)) >= 2  # the comparison sees more than one choice
    else:
        # SB3 computes in float32: on raw observations drawn across the whole space (|obs| up to 100, a
        # network input no agent meets) its own rounding reaches 2e-6, so 1e-6 holds on the observations
        # met under random actions and on normalised (clipped) inputs; the float64 check below covers all.
        met = slice(None) if normalizer is not None else slice(0, 200)
        np.testing.assert_allclose(actions[met], reference[met], rtol=0, atol=1e-6)
        assert np.ptp(reference) > 1e-3  # the actions vary with the observation: the comparison is not of constants
    for observation, expected in zip(observations[:20], reference[:20], strict=True):
        action, _ = shipped.predict(observation)  # one observation, no batch axis: as SB3
        assert action.shape == expected.shape
        np.testing.assert_allclose(action, expected, rtol=0, atol=1e-6)
    if normalizer is not None:  # the normaliser is applied, not skipped: raw observations give other actions
        raw = model.predict(observations, deterministic=True)[0]
        assert np.max(np.abs(raw.astype(float) - actions.astype(float))) > 1e-3
    # Every observation, against SB3's actor modules in float64: the network agrees to rounding.
    network_input = normalizer.normalize_obs(observations) if normalizer is not None else observations.astype(np.float32)
    expected = _float64_network(model, network_input)
    np.testing.assert_allclose(shipped._network(network_input.astype(np.float64)), expected, rtol=1e-9, atol=1e-9)


def test_clipping_and_scaling_are_exercised(trained, tmp_path):
    """The PPO case reaches its bounds (the clip rule acts) and the rescaled SAC case spans beyond [-1, 1]."""
    model, normalizer, make = trained("ppo-r2r-normalised")
    actions = _reference(model, normalizer, _observations(make))
    assert np.any(actions == 1.0) or np.any(actions == -1.0)
    model, normalizer, make = trained("sac-vsa-rescaled-raw")
    shipped = load(export(model, normalizer, tmp_path / "agent"))
    assert shipped.action_space.low[0] == -0.5 and shipped.action_space.high[0] == 2.0
    actions = shipped.predict(_observations(make))[0]
    assert np.all(actions >= -0.5) and np.all(actions <= 2.0)


def _shipped(trained, tmp_path, name: str = "ppo-r2r-normalised") -> Path:
    model, normalizer, _ = trained(name)
    return export(
        model,
        normalizer,
        tmp_path / "agent",
        {"checkpoint": "selected", "seed": 3},
        env_id=R2R,
        env_kwargs={},
        wrappers=[{"envs.wrappers.ActionRepeat": {"repeat": 2}}],
        decision_period=2,
    )


def test_the_files_are_plain_arrays_and_plain_json(trained, tmp_path):
    folder = _shipped(trained, tmp_path)
    assert sorted(p.name for p in folder.iterdir()) == [POLICY_JSON, POLICY_NPZ]
    with np.load(folder / POLICY_NPZ, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}  # would raise on an object (pickled) array
    assert all(array.dtype in (np.float32, np.float64) for array in arrays.values())
    with zipfile.ZipFile(folder / POLICY_NPZ) as archive:  # every member a .npy of a plain dtype, none a pickle
        for member in archive.namelist():
            assert member.endswith(".npy")
            with archive.open(member) as stream:
                version = np.lib.format.read_magic(stream)
                read_header = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
                _, _, dtype = read_header[version](stream)
                assert not dtype.hasobject, member

    def no_constant(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    config = json.loads((folder / POLICY_JSON).read_text(), parse_constant=no_constant)
    assert config["algorithm"] == "ppo" and config["output"] == "clip"
    assert config["architecture"] == {"hidden": [16, 16], "activation": "Tanh"}
    assert config["wrappers"] == [{"name": "ActionRepeat", "kwargs": {"repeat": 2}}]  # the registry key, as data
    assert config["decision_period"] == 2 and config["env_id"] == R2R
    assert config["metadata"] == {"checkpoint": "selected", "seed": 3}
    assert config["normalizer"]["clip_obs"] == 3.0 and config["normalizer"]["norm_obs"] is True
    assert config["observation_space"]["low"] == [-55.0, -48.0, -12.0, -48.0]
    _, normalizer, _ = trained("ppo-r2r-normalised")
    np.testing.assert_array_equal(arrays["obs_rms.mean"], normalizer.obs_rms.mean)
    np.testing.assert_array_equal(arrays["obs_rms.var"], normalizer.obs_rms.var)
    assert arrays["log_std"].shape == (1,)


def test_a_shipped_policy_runs_without_torch(trained, tmp_path):
    """Loaded and run in a fresh interpreter where torch and stable-baselines3 cannot be imported."""
    folder = _shipped(trained, tmp_path)
    observations = _observations(_make(R2R), n_rollout=50, n_uniform=50)
    np.save(tmp_path / "observations.npy", observations)
    script = textwrap.dedent(
        f"""
        import sys
        class Refuse:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("torch", "stable_baselines3", "sb3_contrib"):
                    raise ImportError("blocked: " + name)
        sys.meta_path.insert(0, Refuse())
        import numpy as np
        from agents.shipping import load
        policy = load({str(folder)!r})
        actions, _ = policy.predict(np.load({str(tmp_path / "observations.npy")!r}))
        np.save({str(tmp_path / "actions.npy")!r}, actions)
        assert "torch" not in sys.modules
        """
    )
    subprocess.run([sys.executable, "-c", script], check=True, cwd=Path(__file__).resolve().parents[1])
    model, normalizer, _ = trained("ppo-r2r-normalised")
    np.testing.assert_allclose(
        np.load(tmp_path / "actions.npy"), _reference(model, normalizer, observations), rtol=0, atol=1e-6
    )


def _edit_json(folder: Path, change) -> None:
    config = json.loads((folder / POLICY_JSON).read_text())
    change(config)
    (folder / POLICY_JSON).write_text(json.dumps(config))


def _edit_npz(folder: Path, change) -> None:
    with np.load(folder / POLICY_NPZ) as data:
        arrays = {key: data[key] for key in data.files}
    change(arrays)
    with open(folder / POLICY_NPZ, "wb") as stream:
        np.savez(stream, **arrays)


def _nan_weight(arrays):
    arrays["layers.0.weight"] = arrays["layers.0.weight"].copy()
    arrays["layers.0.weight"][0, 0] = np.nan


TAMPERINGS = {
    "unknown activation": (
        POLICY_JSON,
        r"layers\[1\]\.name",
        lambda f: _edit_json(f, lambda c: c["layers"][1].update(name="Evil")),
    ),
    "architecture that is not the layers": (
        POLICY_JSON,
        "architecture",
        lambda f: _edit_json(f, lambda c: c.update(architecture={"hidden": [64, 64], "activation": "Tanh"})),
    ),
    "missing key": (POLICY_JSON, "action_space", lambda f: _edit_json(f, lambda c: c.pop("action_space"))),
    "extra key": (POLICY_JSON, "code", lambda f: _edit_json(f, lambda c: c.update(code="import os"))),
    "unknown output rule": (POLICY_JSON, "output", lambda f: _edit_json(f, lambda c: c.update(output="exec"))),
    "layer width": (POLICY_JSON, r"layers\[2\]\.in", lambda f: _edit_json(f, lambda c: c["layers"][2].update({"in": 15}))),
    "wrapper as a module path": (
        POLICY_JSON,
        "wrappers",
        lambda f: _edit_json(f, lambda c: c.update(wrappers=[{"name": "os.system", "kwargs": {}}])),
    ),
    "NaN in the config": (
        POLICY_JSON,
        r"\(file\)",
        lambda f: (f / POLICY_JSON).write_text((f / POLICY_JSON).read_text().replace('"clip_obs": 3.0', '"clip_obs": NaN')),
    ),
    "missing array": (POLICY_NPZ, r"layers\.2\.bias", lambda f: _edit_npz(f, lambda a: a.pop("layers.2.bias"))),
    "extra array": (POLICY_NPZ, "payload", lambda f: _edit_npz(f, lambda a: a.update(payload=np.zeros(3)))),
    "wrong shape": (
        POLICY_NPZ,
        r"layers\.0\.weight",
        lambda f: _edit_npz(f, lambda a: a.update({"layers.0.weight": np.zeros((16, 5))})),
    ),
    "NaN weight": (POLICY_NPZ, r"layers\.0\.weight", lambda f: _edit_npz(f, _nan_weight)),
    "object array": (
        POLICY_NPZ,
        r"obs_rms\.mean",
        lambda f: _edit_npz(f, lambda a: a.update({"obs_rms.mean": np.array([{"x": 1}, None, 2, 3], dtype=object)})),
    ),
    "negative variance": (
        POLICY_NPZ,
        r"obs_rms\.var",
        lambda f: _edit_npz(f, lambda a: a.update({"obs_rms.var": -a["obs_rms.var"]})),
    ),
    "a pickle for the archive": (
        POLICY_NPZ,
        r"\(file\)",
        lambda f: (f / POLICY_NPZ).write_bytes(b"\x80\x04\x95\x05\x00\x00\x00\x00\x00\x00\x00K\x01."),
    ),
}


@pytest.mark.parametrize("what", list(TAMPERINGS))
def test_a_tampered_file_is_refused_naming_file_and_key(what, trained, tmp_path):
    folder = _shipped(trained, tmp_path)
    load(folder)  # the untampered files load
    file, key, tamper = TAMPERINGS[what]
    tamper(folder)
    with pytest.raises(ValueError, match=re.escape(str(folder / file)) + ".*" + key):
        load(folder)


def test_a_missing_file_is_refused(trained, tmp_path):
    folder = _shipped(trained, tmp_path)
    (folder / POLICY_NPZ).unlink()
    with pytest.raises(ValueError, match=re.escape(str(folder / POLICY_NPZ)) + r": \(file\): missing"):
        load(folder)


def test_bad_observations_and_stochastic_requests_are_refused(trained, tmp_path):
    policy = load(_shipped(trained, tmp_path))
    with pytest.raises(ValueError, match=r"observation: shape \(3,\)"):
        policy.predict(np.zeros(3))
    with pytest.raises(ValueError, match="observation: must hold finite"):
        policy.predict(np.array([0.0, np.nan, 0.0, 0.0]))
    text = np.array(["0", "1", "2", "3"])
    not_reals = (np.zeros(4, dtype=bool), np.zeros(4, dtype=complex), text, np.zeros(4, dtype=object))
    for not_real in not_reals:
        with pytest.raises(ValueError, match="observation: must hold finite real numbers"):
            policy.predict(not_real)
    assert policy.predict(np.zeros(4, dtype=np.int64))[0].shape == policy.action_space.shape  # integers are numbers
    with pytest.raises(ValueError, match="deterministic"):
        policy.predict(np.zeros(4), deterministic=False)


@pytest.mark.parametrize("name", list(ACTIVATIONS))
def test_each_activation_is_torchs(name):
    x = np.linspace(-8.0, 8.0, 2001)
    parameters, function = ACTIVATIONS[name]
    settings = {"alpha": 0.7, "negative_slope": 0.05, "approximate": "none"}
    variants = [{}] if name != "GELU" else [{"approximate": "none"}, {"approximate": "tanh"}]
    for variant in variants:
        kwargs = {key: variant.get(key, settings[key]) for key in parameters}
        expected = getattr(torch.nn, name)(**kwargs)(torch.from_numpy(x)).numpy()
        np.testing.assert_allclose(function(x, **kwargs), expected, rtol=1e-12, atol=1e-12)


def test_an_unshippable_model_is_refused(tmp_path):
    venv = DummyVecEnv([_make(VSA)])
    model = sb3.SAC("MlpPolicy", venv, use_sde=True, policy_kwargs={"net_arch": [8]}, device="cpu", seed=0)
    with pytest.raises(ValueError, match="gSDE"):
        export(model, None, tmp_path / "agent")
    assert not (tmp_path / "agent" / POLICY_JSON).exists()


def test_the_size_of_a_64_64_ppo_policy(tmp_path):
    """About 18 kB: 60 MB holds some 3000 of them, 2 checkpoints each of 1500 units."""
    model = sb3.PPO("MlpPolicy", DummyVecEnv([_make(R2R)]), policy_kwargs={"net_arch": [64, 64]}, device="cpu", seed=0)
    venv = VecNormalize(DummyVecEnv([_make(R2R)]))
    folder = export(model, venv, tmp_path / "agent")
    with np.load(folder / POLICY_NPZ, allow_pickle=False) as data:
        count = sum(data[key].size for key in data.files)
    # 4 -> 64 -> 64 -> 1 weights and biases, one log_std, 4 means and 4 variances, counted by hand.
    assert count == (4 * 64 + 64) + (64 * 64 + 64) + (64 * 1 + 1) + 1 + 4 + 4
    size = (folder / POLICY_NPZ).stat().st_size + (folder / POLICY_JSON).stat().st_size
    print(
        f"[64, 64] PPO shipped policy: {(folder / POLICY_NPZ).stat().st_size} + {(folder / POLICY_JSON).stat().st_size} bytes"
    )
    assert size < 30_000


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A 64-step SAC run of ``ejgym train`` on the VSA (its YAML block: VecNormalize and ActionRepeat 4)."""
    from agents.train import TrainConfig, Trainer

    root = tmp_path_factory.mktemp("run")
    config = TrainConfig(
        algo="sac",
        env_id=VSA,
        timesteps=64,
        out=str(root),
        run_name="run",
        eval_freq=32,
        eval_episodes=1,
        progress_bar=False,
        overrides={"policy_kwargs": "dict(net_arch=[8])", "learning_starts": 16, "batch_size": 16, "buffer_size": 1000},
    )
    return Trainer(config, scorer=lambda records: [{"score": 0.5} for _ in records]).run()


def test_export_run_ships_the_selected_and_the_final_model(run_folder, tmp_path):
    record = json.loads((run_folder / "config.json").read_text())
    shipped = export_run(run_folder, tmp_path / "shipped")
    assert set(shipped) == {"selected", "final"}
    for checkpoint, model_file, statistics in (
        ("selected", "best_model.zip", "best_vecnormalize.pkl"),
        ("final", "final_model.zip", "final_vecnormalize.pkl"),
    ):
        policy = load(shipped[checkpoint])
        assert policy.metadata["checkpoint"] == checkpoint and policy.metadata["source"] == model_file
        assert policy.metadata["seed"] == 0 and policy.metadata["budget_timesteps"] == 64
        assert policy.env_id == VSA and policy.env_kwargs == record["env_kwargs"]
        assert policy.decision_period == record["decision_period"] == 4
        assert policy.wrappers == [{"name": "ActionRepeat", "kwargs": {"repeat": 4}}]
        # The reference: the run's own files, loaded as ejgym evaluate does.
        model = sb3.SAC.load(run_folder / model_file, device="cpu")
        normalizer = VecNormalize.load(str(run_folder / statistics), DummyVecEnv([_make(VSA)]))
        normalizer.training = False
        observations = _observations(_make(VSA), n_rollout=100, n_uniform=100)
        np.testing.assert_allclose(
            policy.predict(observations)[0], _reference(model, normalizer, observations), rtol=0, atol=1e-6
        )
        env = policy.make_env()
        try:
            assert env.action_space == policy.action_space and env.repeat == 4
        finally:
            env.close()


def test_same_policy_ignores_metadata_and_sees_any_changed_weight(run_folder, tmp_path):
    from agents.shipping import same_policy

    shipped = export_run(run_folder, tmp_path / "shipped")
    copy = tmp_path / "copy"
    shutil.copytree(shipped["selected"], copy)
    config = json.loads((copy / "policy.json").read_text())
    config["metadata"]["checkpoint"] = "final"
    (copy / "policy.json").write_text(json.dumps(config))
    assert same_policy(shipped["selected"], copy)
    arrays = dict(np.load(copy / "policy.npz"))
    key = sorted(arrays)[0]
    arrays[key] = arrays[key].copy()
    arrays[key].flat[0] = np.nextafter(arrays[key].flat[0], np.inf)  # one ulp of one weight
    np.savez(copy / "policy.npz", **arrays)
    assert not same_policy(shipped["selected"], copy)


def test_a_unit_ships_a_model_equal_to_an_earlier_one_once(run_folder, tmp_path):
    from experiments.benchmark import load_protocol
    from experiments.orchestration import BenchmarkRun

    shipped = export_run(run_folder, tmp_path / "run-shipped")
    twin = tmp_path / "twin"
    shutil.copytree(shipped["selected"], twin)  # e.g. the clone that RL did not change
    run = BenchmarkRun(load_protocol("smoke"), tmp_path / "results", tmp_path / "runs", log=lambda _: None)
    job = run.protocol.training[0]
    parts = {"selected": str(shipped["selected"]), "final": str(shipped["final"]), "clone": str(twin)}
    record = run._ship(job, {"shipped": parts})
    unit = f"shipped/{job.name}"
    assert record["shipped"]["selected"] == f"{unit}/selected" and record["shipped"]["clone"] == f"{unit}/selected"
    assert sorted(p.name for p in (run.folder / unit).iterdir()) == sorted({"selected", Path(record["shipped"]["final"]).name})


def test_export_run_refuses_a_folder_without_models(run_folder, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    shutil.copy(run_folder / "config.json", empty / "config.json")
    with pytest.raises(ValueError, match=r"run_dir: .* has neither best_model\.zip nor final_model\.zip"):
        export_run(empty, tmp_path / "out")
    with pytest.raises(ValueError, match=r"run_dir: .*config\.json is missing"):
        export_run(tmp_path / "nowhere", tmp_path / "out")


def test_normalizer_file_names_follow_how_a_run_saves_its_models():
    from agents.checkpoint import normalizer_file

    assert normalizer_file("best_model.zip") == "best_vecnormalize.pkl"
    assert normalizer_file("final_model.zip") == "final_vecnormalize.pkl"
    assert normalizer_file("clone_model.zip") == "clone_vecnormalize.pkl"
    assert normalizer_file("model.zip") == "vecnormalize.pkl"  # a checkpoint's
    assert normalizer_file("mine.zip") == "mine_vecnormalize.pkl"
    assert normalizer_file("_model.zip") == "_model_vecnormalize.pkl"


def test_evaluate_finds_a_clone_models_statistics_and_refuses_a_model_without_them(run_folder, tmp_path):
    """``clone_model.zip`` is scored under ``clone_vecnormalize.pkl`` (it was once scored on raw observations)."""
    import shutil

    from agents.evaluate import evaluate_model, load_run

    folder = tmp_path / "run"
    shutil.copytree(run_folder, folder)
    shutil.copy(folder / "best_model.zip", folder / "clone_model.zip")
    shutil.copy(folder / "best_vecnormalize.pkl", folder / "clone_vecnormalize.pkl")
    assert load_run(folder / "clone_model.zip")["normalizer"] == folder / "clone_vecnormalize.pkl"
    clone = evaluate_model(folder / "clone_model.zip", episodes=1, seed=10_000, record_trajectory=True)
    best = evaluate_model(folder / "best_model.zip", episodes=1, seed=10_000, record_trajectory=True)
    assert clone.episodes[0]["actions"] == best.episodes[0]["actions"]
    (folder / "clone_vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match=r"--model: .*clone_model.zip .*normalised observations.*clone_vecnormalize.pkl"):
        load_run(folder / "clone_model.zip")
