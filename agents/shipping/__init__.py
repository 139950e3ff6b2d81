r"""Shipped agents: a trained policy as data (NumPy weights and a JSON config), loaded back without pickle.

A stable-baselines3 / sb3-contrib model file is a pickle: loading it runs the code it holds, so it
cannot go into the repository for anyone to re-score (issue 26, item 7). :func:`export` writes what
the *deterministic* action of a trained agent needs, as data, into one folder:

``policy.npz``
    The actor's arrays, saved with ``allow_pickle=False`` semantics (plain float arrays only):
    ``layers.<k>.weight`` / ``layers.<k>.bias`` of each linear layer ``k`` (PyTorch's
    ``(out, in)`` layout), ``layers.<k>.ra_mean`` / ``ra_var`` / ``scale`` / ``bias`` of a
    batch-renormalisation layer (CrossQ), ``log_std`` (PPO's state-independent log standard
    deviation, kept for completeness; the deterministic action does not use it) and, when the run
    normalised its observations, ``obs_rms.mean`` / ``obs_rms.var`` (VecNormalize's statistics).
``policy.json``
    The rest, as plain JSON: ``format`` and ``version``; ``algorithm``; ``layers`` (the actor as a
    list of ``{"type": "linear", "in", "out", "bias"}``, ``{"type": "activation", "name", ...}`` with
    a name of :data:`ACTIVATIONS`, ``{"type": "batch_renorm", "features", "eps", "affine"}``);
    ``architecture`` (hidden layer sizes and activation name, a summary); ``output`` (how the last
    layer becomes an action, a key of :data:`OUTPUT_RULES`); ``observation_space`` and
    ``action_space`` (``Box`` with ``shape``, ``dtype``, flat ``low``/``high``; ``Discrete`` with
    ``n``); ``normalizer`` (``null``, or ``norm_obs``, ``epsilon``, ``clip_obs``, ``count``);
    ``env_id``, ``env_kwargs``, ``wrappers`` (``[{"name": "ActionRepeat", "kwargs": {"repeat": 2}}]``:
    registry names as data, never imported); ``decision_period`` (env steps per decision) and
    free-form ``metadata`` (seed, budget, ``"checkpoint": "selected"`` or ``"final"``, ...).

:func:`load` reads the folder back with ``np.load(..., allow_pickle=False)`` and :mod:`json` and
refuses anything unexpected (unknown activation or output rule, missing or extra keys, shapes that do
not chain, non-finite numbers, object arrays) with a ``ValueError`` naming the file and the key. The
:class:`ShippedPolicy` it returns has stable-baselines3's ``predict`` signature and runs on NumPy
alone (no torch): it applies the observation normaliser as ``VecNormalize.normalize_obs`` does
(``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``, rounded to float32), the network,
and the action rule of the policy's ``predict``:

- ``"clip"`` (PPO, a ``Box`` action, ``squash_output=False``): ``clip(mean, low, high)``;
- ``"tanh_scale"`` (SAC, TQC, CrossQ): :math:`a = \mathrm{low} + (\tanh(\mu) + 1)(\mathrm{high} - \mathrm{low})/2`;
- ``"argmax"`` (PPO on a ``Discrete`` action, e.g. through ``DiscreteActions``): the largest logit.

The arithmetic: the network input is rounded to float32 as SB3's ``obs_to_tensor`` does, then the
layers run in **float64** on the stored float32 weights, and the action is rounded to the action
space's dtype at the end. SB3 runs the same layers in float32, so the two differ by float32 rounding
only (about 1e-7 relative on the networks used here).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

FORMAT = "ejgym-shipped-policy"
"""The ``format`` field of every ``policy.json``."""
VERSION = 1
"""The ``version`` field this module writes and reads."""
POLICY_NPZ = "policy.npz"
"""The arrays of a shipped policy."""
POLICY_JSON = "policy.json"
"""The config of a shipped policy."""
CHECKPOINTS: dict[str, str] = {"selected": "best_model.zip", "final": "final_model.zip"}
"""The models of a run folder that :func:`export_run` ships, by the name of the sub-folder they go to."""
_NORMALIZERS = {"best_model.zip": "best_vecnormalize.pkl", "final_model.zip": "final_vecnormalize.pkl"}

Array = npt.NDArray[np.float64]


def _gelu(x: Array, approximate: str) -> Array:
    if approximate == "tanh":
        return 0.5 * x * (1.0 + np.tanh(math.sqrt(2.0 / math.pi) * (x + 0.044715 * x**3)))
    from scipy.special import erf

    return 0.5 * x * (1.0 + erf(x / math.sqrt(2.0)))


def _silu(x: Array) -> Array:
    from scipy.special import expit

    return x * expit(x)


ACTIVATIONS: dict[str, tuple[dict[str, tuple[type, ...]], Callable[..., Array]]] = {
    "Tanh": ({}, lambda x: np.tanh(x)),
    "ReLU": ({}, lambda x: np.maximum(x, 0.0)),
    "ELU": ({"alpha": (float,)}, lambda x, alpha: np.where(x > 0.0, x, alpha * np.expm1(np.minimum(x, 0.0)))),
    "LeakyReLU": ({"negative_slope": (float,)}, lambda x, negative_slope: np.where(x >= 0.0, x, negative_slope * x)),
    "SiLU": ({}, _silu),
    "GELU": ({"approximate": (str,)}, _gelu),
}
"""The allow-list of activations: ``torch.nn`` class name -> (its parameters with their types, its NumPy function)."""
_GELU_APPROXIMATIONS = ("none", "tanh")

OUTPUT_RULES = ("clip", "tanh_scale", "argmax")
"""How the actor's last layer becomes the action (see the module docstring)."""


# ----------------------------------------------------------------------------------------------------------------
# Export (needs torch and stable-baselines3: the model is a live one)
# ----------------------------------------------------------------------------------------------------------------


def _activation_layer(module: Any) -> dict[str, Any] | None:
    """The JSON layer of a ``torch.nn`` activation of the allow-list, ``None`` if ``module`` is not one."""
    import torch.nn as nn

    name = type(module).__name__
    if name not in ACTIVATIONS or type(module) is not getattr(nn, name, None):
        return None
    layer: dict[str, Any] = {"type": "activation", "name": name}
    for parameter, types in ACTIVATIONS[name][0].items():
        value = getattr(module, parameter)
        layer[parameter] = float(value) if float in types else str(value)
    return layer


def _array(tensor: Any) -> np.ndarray:
    return tensor.detach().cpu().numpy().copy()


def _layers(modules: Sequence[Any], where: str, arrays: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The JSON layers of ``modules`` (linear, activation, batch renorm), their arrays added to ``arrays``."""
    import torch.nn as nn

    layers: list[dict[str, Any]] = []
    for module in modules:
        k = len(layers)
        if type(module) is nn.Linear:
            arrays[f"layers.{k}.weight"] = _array(module.weight)
            if module.bias is not None:
                arrays[f"layers.{k}.bias"] = _array(module.bias)
            layers.append(
                {"type": "linear", "in": module.in_features, "out": module.out_features, "bias": module.bias is not None}
            )
        elif type(module) is nn.Identity:
            continue
        elif type(module).__name__ in ("BatchRenorm1d", "BatchRenorm") and type(module).__module__.startswith("sb3_contrib."):
            arrays[f"layers.{k}.ra_mean"] = _array(module.ra_mean)
            arrays[f"layers.{k}.ra_var"] = _array(module.ra_var)
            if module.affine:
                arrays[f"layers.{k}.scale"] = _array(module.scale)
                arrays[f"layers.{k}.bias"] = _array(module.bias)
            layers.append(
                {
                    "type": "batch_renorm",
                    "features": int(module.num_features),
                    "eps": float(module.eps),
                    "affine": bool(module.affine),
                }
            )
        else:
            activation = _activation_layer(module)
            if activation is None:
                raise ValueError(
                    f"{where}: layer {module!r} cannot be shipped; admissible: Linear, Identity, sb3-contrib's BatchRenorm "
                    f"and the activations {', '.join(ACTIVATIONS)}"
                )
            layers.append(activation)
    return layers


def _check_flatten(extractor: Any, where: str) -> None:
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if type(extractor) is not FlattenExtractor:
        raise ValueError(
            f"{where}: features extractor {type(extractor).__name__} cannot be shipped (only FlattenExtractor, MlpPolicy's)"
        )


def _actor_critic(model: Any, arrays: dict[str, np.ndarray]) -> tuple[list[dict[str, Any]], str]:
    """PPO's actor: the policy half of the MLP extractor, then ``action_net``; the Gaussian's mean or the logits."""
    from stable_baselines3.common.distributions import CategoricalDistribution, DiagGaussianDistribution

    policy = model.policy
    where = f"{type(model).__name__} policy"
    _check_flatten(getattr(policy, "pi_features_extractor", policy.features_extractor), where)
    layers = _layers([*policy.mlp_extractor.policy_net, policy.action_net], where, arrays)
    if type(policy.action_dist) is DiagGaussianDistribution and not policy.squash_output:
        arrays["log_std"] = _array(policy.log_std)
        return layers, "clip"
    if type(policy.action_dist) is CategoricalDistribution:
        return layers, "argmax"
    raise ValueError(
        f"{where}: action distribution {type(policy.action_dist).__name__} (squash_output={policy.squash_output}) cannot be "
        "shipped; admissible: DiagGaussianDistribution (Box actions, no gSDE) and CategoricalDistribution (Discrete actions)"
    )


def _squashed_actor(model: Any, arrays: dict[str, np.ndarray]) -> tuple[list[dict[str, Any]], str]:
    """SAC's, TQC's and CrossQ's actor: ``latent_pi`` then ``mu``, squashed by tanh."""
    actor = model.actor
    where = f"{type(model).__name__} actor"
    if actor.use_sde:
        raise ValueError(f"{where}: an actor with gSDE (use_sde=True) cannot be shipped")
    _check_flatten(actor.features_extractor, where)
    return _layers([*actor.latent_pi, actor.mu], where, arrays), "tanh_scale"


ACTORS: dict[str, Callable[[Any, dict[str, np.ndarray]], tuple[list[dict[str, Any]], str]]] = {
    "ppo": _actor_critic,
    "sac": _squashed_actor,
    "tqc": _squashed_actor,
    "crossq": _squashed_actor,
}
"""How the actor of each algorithm of :data:`agents.algorithms.ALGORITHMS` is read from its SB3 policy."""


def _algorithm_name(model: Any) -> str:
    from agents.algorithms import ALGORITHMS

    for cls in type(model).__mro__:
        for spec in ALGORITHMS.values():
            if cls.__name__ == spec.class_name and cls.__module__.split(".")[0] == spec.module:
                return spec.name
    raise ValueError(f"model: {type(model).__name__} is none of the algorithms {', '.join(ALGORITHMS)}")


def _finite_list(values: np.ndarray) -> list[float | str]:
    """Flat list of a float array, infinities as the strings ``"inf"`` / ``"-inf"`` (JSON has none)."""
    out: list[float | str] = []
    for value in np.asarray(values, dtype=np.float64).reshape(-1):
        if np.isnan(value):
            raise ValueError("a space bound is NaN")
        out.append(float(value) if np.isfinite(value) else ("inf" if value > 0 else "-inf"))
    return out


def _space_record(space: Any, name: str) -> dict[str, Any]:
    import gymnasium as gym

    if type(space) is gym.spaces.Box:
        return {
            "type": "Box",
            "shape": [int(n) for n in space.shape],
            "dtype": np.dtype(space.dtype).name,
            "low": _finite_list(space.low),
            "high": _finite_list(space.high),
        }
    if type(space) is gym.spaces.Discrete:
        if int(space.start) != 0:
            raise ValueError(f"{name}: a Discrete space starting at {int(space.start)} cannot be shipped (only start 0)")
        return {"type": "Discrete", "n": int(space.n)}
    raise ValueError(f"{name}: {space!r} cannot be shipped; admissible: Box, Discrete")


def _json_safe(value: Any, where: str) -> Any:
    """``value`` as plain JSON types (NumPy scalars and arrays turned into numbers and lists); ``ValueError`` otherwise."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        if not np.isfinite(value):
            raise ValueError(f"{where}: {value!r} is not a finite number")
        return float(value)
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist(), where)
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(f"{where}: key {key!r} is not a string")
            out[key] = _json_safe(item, f"{where}.{key}")
        return out
    if isinstance(value, list | tuple):
        return [_json_safe(item, f"{where}[{i}]") for i, item in enumerate(value)]
    raise ValueError(
        f"{where}: {type(value).__name__} {value!r} is not JSON data (a number, string, bool, null, list or mapping)"
    )


_WRAPPER_PREFIXES = ("envs.wrappers.", "gymnasium.wrappers.")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_LITERALS = (bool, int, float, str, type(None))


def _wrapper_key(name: str) -> str:
    """The registry key of a wrapper name: ``envs.wrappers.ActionRepeat`` (the zoo's spelling) is ``ActionRepeat``."""
    from envs import wrappers as registry

    aliases = getattr(registry, "WRAPPER_ALIASES", None)
    if isinstance(aliases, dict) and name in aliases:
        return str(aliases[name])
    for prefix in _WRAPPER_PREFIXES:
        if name.startswith(prefix):
            return name[len(prefix) :]
    return name


def canonical_wrappers(spec: Any, where: str = "wrappers") -> list[dict[str, Any]]:
    """The wrappers of ``spec`` as ``[{"name": key, "kwargs": {...}}]``, outermost last; ``ValueError`` naming ``where``.

    Parameters
    ----------
    spec
        A zoo ``env_wrapper`` value (a name, ``{name: {arg: value}}`` or a list of these), or the
        shipped form itself (``{"name": ..., "kwargs": ...}`` entries); ``None`` is no wrapper.
    where
        What to name in an error.

    Returns
    -------
    list of dict
        Registry keys (``"ActionRepeat"``, not ``"envs.wrappers.ActionRepeat"``) with literal keyword
        arguments. The names are data: nothing is imported. Where ``envs.wrappers`` has a ``WRAPPERS``
        registry, a name must be one of its keys and the arguments must pass the wrapper's own check.
    """
    if spec is None or spec == "" or spec == []:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out: list[dict[str, Any]] = []
    for i, item in enumerate(items):
        if isinstance(item, dict) and set(item) == {"name", "kwargs"}:
            name, kwargs = item["name"], item["kwargs"]
        elif isinstance(item, dict) and len(item) == 1:
            ((name, kwargs),) = item.items()
        elif isinstance(item, str):
            name, kwargs = item, None
        else:
            raise ValueError(
                f"{where}[{i}]: {item!r} is not a wrapper (a name, {{name: {{argument: value}}}}, or {{'name', 'kwargs'}})"
            )
        if not isinstance(name, str):
            raise ValueError(f"{where}[{i}].name: {name!r} is not a wrapper name")
        key = _wrapper_key(name)
        if not _NAME.fullmatch(key):
            raise ValueError(f"{where}[{i}].name: {name!r} is not a wrapper registry name (letters, digits, _)")
        kwargs = {} if kwargs is None else kwargs
        if not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
            raise ValueError(f"{where}[{i}].kwargs: the arguments of {key} must be a mapping of name: value, got {kwargs!r}")
        for argument, value in kwargs.items():
            if not isinstance(value, _LITERALS) or (isinstance(value, float) and not math.isfinite(value)):
                raise ValueError(
                    f"{where}[{i}].kwargs.{argument}: {value!r} is not a literal (a finite number, a string, true/false)"
                )
        out.append({"name": key, "kwargs": dict(kwargs)})
    _check_registered(out, where)
    return out


def _check_registered(wrappers: list[dict[str, Any]], where: str) -> None:
    """Where ``envs.wrappers.WRAPPERS`` exists, every name is a key of it and its arguments pass its check."""
    from envs import wrappers as registry

    if isinstance(getattr(registry, "WRAPPERS", None), dict) and hasattr(registry, "wrappers_from_spec"):
        registry.wrappers_from_spec([{w["name"]: w["kwargs"]} for w in wrappers], where)


def export(
    model: Any,
    normalizer: Any | None,
    path_dir: str | Path,
    metadata: Mapping[str, Any] | None = None,
    *,
    env_id: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    wrappers: Any = None,
    decision_period: int | None = None,
) -> Path:
    """Write ``model``'s deterministic actor and ``normalizer``'s statistics to ``path_dir`` as data.

    Parameters
    ----------
    model
        A trained stable-baselines3 / sb3-contrib model of an algorithm of :data:`ACTORS`, with an
        ``MlpPolicy`` (a ``FlattenExtractor``, no gSDE).
    normalizer
        The ``VecNormalize`` whose ``normalize_obs`` the model's observations went through, or ``None``.
    path_dir
        The folder that receives ``policy.npz`` and ``policy.json`` (created; files replaced atomically).
    metadata
        Free-form JSON-safe data recorded as ``metadata`` (seed, budget, ``"checkpoint"``: ``"selected"``
        or ``"final"``, ...).
    env_id, env_kwargs
        The env the agent acts on (recorded, not checked).
    wrappers
        Its wrappers, outermost last, as registry names with literal arguments (see :func:`canonical_wrappers`).
    decision_period
        Env steps per decision; default: the product of the ``repeat`` of the wrappers (1 without).

    Returns
    -------
    Path
        ``path_dir``.
    """
    algorithm = _algorithm_name(model)
    arrays: dict[str, np.ndarray] = {}
    layers, output = ACTORS[algorithm](model, arrays)
    for name, array in arrays.items():
        if not np.all(np.isfinite(array)):
            raise ValueError(f"model: array {name} of the actor is not finite (a diverged model cannot be shipped)")
    normalizer_record: dict[str, Any] | None = None
    if normalizer is not None:
        from stable_baselines3.common.running_mean_std import RunningMeanStd

        if not isinstance(normalizer.obs_rms, RunningMeanStd):
            raise ValueError("normalizer: only a VecNormalize of Box observations (one RunningMeanStd) can be shipped")
        normalizer_record = {
            "norm_obs": bool(normalizer.norm_obs),
            "epsilon": float(normalizer.epsilon),
            "clip_obs": float(normalizer.clip_obs),
            "count": float(normalizer.obs_rms.count),
        }
        if normalizer.norm_obs:
            arrays["obs_rms.mean"] = np.asarray(normalizer.obs_rms.mean, dtype=np.float64).reshape(-1).copy()
            arrays["obs_rms.var"] = np.asarray(normalizer.obs_rms.var, dtype=np.float64).reshape(-1).copy()
    shipped_wrappers = canonical_wrappers(wrappers)
    if decision_period is None:
        decision_period = _decision_period(env_id, env_kwargs, shipped_wrappers)
    config = {
        "format": FORMAT,
        "version": VERSION,
        "algorithm": algorithm,
        "architecture": _architecture(layers),
        "layers": layers,
        "output": output,
        "observation_space": _space_record(model.observation_space, "observation_space"),
        "action_space": _space_record(model.action_space, "action_space"),
        "normalizer": normalizer_record,
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs or {}),
        "wrappers": shipped_wrappers,
        "decision_period": int(decision_period),
        "metadata": dict(metadata or {}),
    }
    config = _json_safe(config, POLICY_JSON)
    text = json.dumps(config, indent=2, allow_nan=False)
    folder = Path(path_dir)
    folder.mkdir(parents=True, exist_ok=True)
    partial = folder / f".{POLICY_NPZ}.partial"
    with open(partial, "wb") as stream:
        np.savez_compressed(stream, **arrays)
    os.replace(partial, folder / POLICY_NPZ)
    partial = folder / f".{POLICY_JSON}.partial"
    partial.write_text(text + "\n")
    os.replace(partial, folder / POLICY_JSON)
    # The written files must load: a shipped policy that cannot be read back is not shipped.
    try:
        load(folder)
    except ValueError:
        for name in (POLICY_NPZ, POLICY_JSON):
            (folder / name).unlink(missing_ok=True)
        raise
    return folder


def _architecture(layers: list[dict[str, Any]]) -> dict[str, Any]:
    """The summary of ``layers``: hidden sizes (the outputs of all linear layers but the last) and activation names."""
    linear = [layer["out"] for layer in layers if layer.get("type") == "linear"]
    activations = sorted({layer["name"] for layer in layers if layer.get("type") == "activation"})
    return {"hidden": linear[:-1], "activation": ",".join(activations) if activations else None}


def _decision_period(env_id: str | None, env_kwargs: Mapping[str, Any] | None, wrappers: list[dict[str, Any]]) -> int:
    """Env steps per decision of ``env_id`` with ``wrappers``, the trainer's rule (:func:`agents.rollout.decision_period`)."""
    if not wrappers:
        return 1
    from envs import wrappers as registry

    if env_id is None or not isinstance(getattr(registry, "WRAPPERS", None), dict):
        raise ValueError("decision_period: give it (env steps per decision) for an agent with wrappers")
    import gymnasium as gym

    import envs  # noqa: F401  (registers the ids)
    from agents.rollout import decision_period

    env = gym.make(env_id, **dict(env_kwargs or {}))
    for wrapper in wrappers:
        env = registry.WRAPPERS[wrapper["name"]](env, **wrapper["kwargs"])
    try:
        return decision_period(env)
    finally:
        env.close()


def export_run(run_dir: str | Path, out_dir: str | Path) -> dict[str, Path]:
    """Ship the selected (``best_model.zip``) and final (``final_model.zip``) models of a run folder.

    The run's own ``.zip`` models and ``*_vecnormalize.pkl`` statistics are pickles: this function
    loads them, which runs the code they hold. That is fine for a run folder you trained yourself
    (or trust): the point of shipping is that nobody after you has to load a pickle. The env, its
    wrappers and the decision period come from the run's ``config.json`` (data).

    Parameters
    ----------
    run_dir
        A folder written by ``ejgym train`` (``config.json``, ``best_model.zip`` with
        ``best_vecnormalize.pkl``, ``final_model.zip`` with ``final_vecnormalize.pkl``).
    out_dir
        Receives ``selected/`` and ``final/``, each a shipped policy (:func:`export`).

    Returns
    -------
    dict
        ``{"selected": folder, "final": folder}`` for the models the run has (an interrupted run may
        lack its final model; a run with neither is a ``ValueError``).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.algorithms import algorithm as algorithm_spec
    from agents.checkpoint import load_part

    run_dir, out_dir = Path(run_dir), Path(out_dir)
    config_file = run_dir / "config.json"
    try:
        record = json.loads(config_file.read_text())
        config = record["config"]
        algo, env_id, seed = config["algo"], config["env_id"], config["seed"]
        env_kwargs = dict(record["env_kwargs"])
        hyperparams = record["hyperparams"]
        wrappers = canonical_wrappers(hyperparams.get("env_wrapper"), f"{config_file}: hyperparams.env_wrapper")
    except (OSError, KeyError, TypeError, AttributeError, json.JSONDecodeError) as error:
        raise ValueError(f"run_dir: {config_file} is missing or not a run's config ({error!r})") from None
    spec = algorithm_spec(algo)
    present = {name: run_dir / file for name, file in CHECKPOINTS.items() if (run_dir / file).exists()}
    if not present:
        raise ValueError(f"run_dir: {run_dir} has neither {' nor '.join(CHECKPOINTS.values())}")
    shipped: dict[str, Path] = {}
    for checkpoint, model_path in present.items():
        model = load_part(model_path, lambda path=model_path: spec.load_class().load(path, device="cpu"))
        normalizer = None
        statistics = run_dir / _NORMALIZERS[model_path.name]
        if statistics.exists():
            venv = DummyVecEnv([lambda model=model: _stand_in_env(model)])
            normalizer = load_part(statistics, lambda path=statistics, venv=venv: VecNormalize.load(str(path), venv))
        metadata = {
            "checkpoint": checkpoint,
            "source": model_path.name,
            "run": run_dir.name,
            "seed": seed,
            "budget_timesteps": record.get("timesteps"),
            "wall_clock_budget": config.get("wall_clock_budget"),
            "guided": config.get("guided"),
            "search": config.get("search"),
            "num_timesteps": int(model.num_timesteps),
            "git_commit": record.get("git_commit"),
            "package_version": record.get("package_version"),
        }
        shipped[checkpoint] = export(
            model,
            normalizer,
            out_dir / checkpoint,
            metadata,
            env_id=env_id,
            env_kwargs=env_kwargs,
            wrappers=wrappers,
            decision_period=record.get("decision_period"),
        )
    return shipped


def _stand_in_env(model: Any) -> Any:
    """An env with the model's spaces, for ``VecNormalize.load`` (which checks them; no step is taken)."""
    import gymnasium as gym

    class Spaces(gym.Env):  # type: ignore[type-arg]
        observation_space = model.observation_space
        action_space = model.action_space

    return Spaces()


# ----------------------------------------------------------------------------------------------------------------
# Load (NumPy, JSON and gymnasium's spaces only: no torch, no pickle)
# ----------------------------------------------------------------------------------------------------------------


def _refuse(file: Path, key: str, why: str) -> ValueError:
    return ValueError(f"{file}: {key}: {why}")


def _get(mapping: Mapping[str, Any], key: str, types: type | tuple[type, ...], file: Path, where: str = "") -> Any:
    name = f"{where}{key}"
    if key not in mapping:
        raise _refuse(file, name, "missing")
    value = mapping[key]
    if isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
        raise _refuse(file, name, f"{value!r} is not of type {types}")
    if not isinstance(value, types):
        raise _refuse(file, name, f"{value!r} is not of type {types}")
    return value


def _number(value: Any, file: Path, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _refuse(file, key, f"{value!r} is not a number")
    return float(value)


def _bounds(values: Any, size: int, file: Path, key: str) -> np.ndarray:
    if not isinstance(values, list) or len(values) != size:
        raise _refuse(file, key, f"must be a list of {size} numbers")
    out = np.empty(size, dtype=np.float64)
    for i, value in enumerate(values):
        if value in ("inf", "-inf"):
            out[i] = np.inf if value == "inf" else -np.inf
        else:
            out[i] = _number(value, file, f"{key}[{i}]")
    return out


def _space(record: Any, file: Path, key: str) -> Any:
    import gymnasium as gym

    if not isinstance(record, dict):
        raise _refuse(file, key, "must be a mapping")
    kind = _get(record, "type", str, file, f"{key}.")
    if kind == "Discrete":
        if set(record) != {"type", "n"}:
            raise _refuse(file, key, f"a Discrete space has the keys type, n; got {sorted(record)}")
        n = _get(record, "n", int, file, f"{key}.")
        if n < 1:
            raise _refuse(file, f"{key}.n", f"must be >= 1, got {n}")
        return gym.spaces.Discrete(n)
    if kind != "Box":
        raise _refuse(file, f"{key}.type", f"{kind!r} is not a shipped space; admissible: Box, Discrete")
    if set(record) != {"type", "shape", "dtype", "low", "high"}:
        raise _refuse(file, key, f"a Box space has the keys type, shape, dtype, low, high; got {sorted(record)}")
    shape = _get(record, "shape", list, file, f"{key}.")
    if not shape or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in shape):
        raise _refuse(file, f"{key}.shape", f"must be a non-empty list of positive integers, got {shape!r}")
    dtype = _get(record, "dtype", str, file, f"{key}.")
    if dtype not in ("float32", "float64"):
        raise _refuse(file, f"{key}.dtype", f"{dtype!r} is not float32 or float64")
    size = int(np.prod(shape))
    low = _bounds(record["low"], size, file, f"{key}.low")
    high = _bounds(record["high"], size, file, f"{key}.high")
    if np.any(low > high):
        raise _refuse(file, key, "low exceeds high")
    return gym.spaces.Box(low.reshape(shape).astype(dtype), high.reshape(shape).astype(dtype), dtype=np.dtype(dtype))


def _read_arrays(file: Path) -> dict[str, np.ndarray]:
    """The arrays of ``file`` (an ``.npz`` of plain numeric arrays); ``ValueError`` naming the file and key otherwise."""
    try:
        data = np.load(file, allow_pickle=False)
    except FileNotFoundError:
        raise _refuse(file, "(file)", "missing") from None
    except (OSError, ValueError, EOFError) as error:
        raise _refuse(file, "(file)", f"not a NumPy .npz archive of plain arrays ({error})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise _refuse(file, "(file)", "a single .npy array, not an .npz archive")
    arrays: dict[str, np.ndarray] = {}
    with data:
        for key in data.files:
            try:
                array = data[key]
            except (ValueError, OSError, EOFError) as error:
                raise _refuse(file, key, f"cannot be read without pickle ({error})") from None
            if array.dtype not in (np.float32, np.float64):
                raise _refuse(file, key, f"dtype {array.dtype} is not float32 or float64")
            if not np.all(np.isfinite(array)):
                raise _refuse(file, key, "holds NaN or infinite values")
            arrays[key] = array
    return arrays


def _parse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON data (a shipped config holds finite numbers only)")


def _read_config(file: Path) -> dict[str, Any]:
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _refuse(file, "(file)", "missing") from None
    except (OSError, UnicodeDecodeError) as error:
        raise _refuse(file, "(file)", f"cannot be read ({error})") from None
    try:
        config = json.loads(text, parse_constant=_parse_constant)
    except ValueError as error:
        raise _refuse(file, "(file)", f"not plain JSON ({error})") from None
    if not isinstance(config, dict):
        raise _refuse(file, "(file)", "must hold a JSON object")
    return config


_CONFIG_KEYS = {
    "format": str,
    "version": int,
    "algorithm": str,
    "architecture": dict,
    "layers": list,
    "output": str,
    "observation_space": dict,
    "action_space": dict,
    "normalizer": (dict, type(None)),
    "env_id": (str, type(None)),
    "env_kwargs": dict,
    "wrappers": list,
    "decision_period": int,
    "metadata": dict,
}


def _check_layer(layer: Any, k: int, file: Path) -> dict[str, Any]:
    key = f"layers[{k}]"
    if not isinstance(layer, dict):
        raise _refuse(file, key, "must be a mapping")
    kind = _get(layer, "type", str, file, f"{key}.")
    if kind == "linear":
        expected = {"type", "in", "out", "bias"}
        for name in ("in", "out"):
            if _get(layer, name, int, file, f"{key}.") < 1:
                raise _refuse(file, f"{key}.{name}", "must be >= 1")
        _get(layer, "bias", bool, file, f"{key}.")
    elif kind == "activation":
        name = _get(layer, "name", str, file, f"{key}.")
        if name not in ACTIVATIONS:
            raise _refuse(file, f"{key}.name", f"activation {name!r} is not one of {', '.join(ACTIVATIONS)}")
        parameters = ACTIVATIONS[name][0]
        expected = {"type", "name", *parameters}
        for parameter, types in parameters.items():
            value = layer.get(parameter)
            if float in types:
                if not math.isfinite(_number(value, file, f"{key}.{parameter}")):
                    raise _refuse(file, f"{key}.{parameter}", "must be finite")
            elif not isinstance(value, str) or (name == "GELU" and value not in _GELU_APPROXIMATIONS):
                raise _refuse(file, f"{key}.{parameter}", f"{value!r} is not one of {', '.join(_GELU_APPROXIMATIONS)}")
    elif kind == "batch_renorm":
        expected = {"type", "features", "eps", "affine"}
        if _get(layer, "features", int, file, f"{key}.") < 1:
            raise _refuse(file, f"{key}.features", "must be >= 1")
        if not _number(layer.get("eps"), file, f"{key}.eps") > 0:
            raise _refuse(file, f"{key}.eps", "must be > 0")
        _get(layer, "affine", bool, file, f"{key}.")
    else:
        raise _refuse(file, f"{key}.type", f"{kind!r} is not a layer type; admissible: linear, activation, batch_renorm")
    if set(layer) != expected:
        raise _refuse(file, key, f"a {kind} layer has the keys {', '.join(sorted(expected))}; got {', '.join(sorted(layer))}")
    return layer


class ShippedPolicy:
    """A shipped agent: its actor and observation normaliser on NumPy, with stable-baselines3's ``predict``.

    Built by :func:`load`; the attributes are read-only data from ``policy.json`` and ``policy.npz``.

    Attributes
    ----------
    algorithm : str
        The algorithm that trained it (a key of :data:`ACTORS`).
    observation_space, action_space : gymnasium.spaces.Space
        The spaces of the env it acts on (with its wrappers).
    env_id : str or None
        The env it was trained on; ``env_kwargs`` its arguments.
    wrappers : list of dict
        ``{"name", "kwargs"}`` of its wrappers, outermost last (registry names).
    decision_period : int
        Env steps per decision.
    metadata : dict
        Free-form data recorded at export (seed, budget, checkpoint ...).
    path : Path
        The folder it was loaded from.
    """

    def __init__(self, path: Path, config: dict[str, Any], arrays: dict[str, np.ndarray], spaces: tuple[Any, Any]) -> None:
        """Use :func:`load`."""
        self.path = path
        self.config = config
        self.algorithm: str = config["algorithm"]
        self.observation_space, self.action_space = spaces
        self.env_id: str | None = config["env_id"]
        self.env_kwargs: dict[str, Any] = config["env_kwargs"]
        self.wrappers: list[dict[str, Any]] = config["wrappers"]
        self.decision_period: int = config["decision_period"]
        self.metadata: dict[str, Any] = config["metadata"]
        self._layers: list[dict[str, Any]] = config["layers"]
        self._arrays = arrays
        self._output: str = config["output"]
        self._normalizer: dict[str, Any] | None = config["normalizer"]
        if self._output != "argmax":
            self._low = np.asarray(self.action_space.low, dtype=np.float64)
            self._high = np.asarray(self.action_space.high, dtype=np.float64)

    def normalize_observation(self, observation: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """``observation`` as the network sees it: ``VecNormalize.normalize_obs`` (if the run normalised), as float32.

        ``observation`` is one observation or a batch of them; the result has its shape.
        """
        x = np.asarray(observation, dtype=np.float64)
        normalizer = self._normalizer
        if normalizer is not None and normalizer["norm_obs"]:
            shape = self.observation_space.shape
            flat = x.reshape((-1, int(np.prod(shape))))
            mean, var = self._arrays["obs_rms.mean"], self._arrays["obs_rms.var"]
            clip = normalizer["clip_obs"]
            x = np.clip((flat - mean) / np.sqrt(var + normalizer["epsilon"]), -clip, clip).reshape(x.shape)
        return x.astype(np.float32)

    def _network(self, x: Array) -> Array:
        arrays = self._arrays
        for k, layer in enumerate(self._layers):
            kind = layer["type"]
            if kind == "linear":
                x = x @ arrays[f"layers.{k}.weight"].astype(np.float64).T
                if layer["bias"]:
                    x = x + arrays[f"layers.{k}.bias"]
            elif kind == "activation":
                parameters, function = ACTIVATIONS[layer["name"]]
                x = function(x, **{name: layer[name] for name in parameters})
            else:  # batch_renorm in evaluation mode: the running statistics
                x = (x - arrays[f"layers.{k}.ra_mean"]) / np.sqrt(
                    arrays[f"layers.{k}.ra_var"].astype(np.float64) + layer["eps"]
                )
                if layer["affine"]:
                    x = arrays[f"layers.{k}.scale"] * x + arrays[f"layers.{k}.bias"]
        return x

    def predict(
        self,
        observation: npt.ArrayLike,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The deterministic action for ``observation`` (one, or a batch along the first axis), as SB3's ``predict``.

        Parameters
        ----------
        observation
            A raw observation of the env (not normalised: the shipped normaliser is applied here),
            of the observation space's shape, or a batch of them.
        state, episode_start
            Unused (the policy has no memory); ``state`` is returned as given, as SB3 does.
        deterministic
            Must be ``True``: a shipped policy holds the deterministic action only.

        Returns
        -------
        action : numpy.ndarray
            Of the action space's shape and dtype (``int64`` choices for a ``Discrete`` space), with
            a leading batch axis when ``observation`` had one.
        state
            ``state``.
        """
        if not deterministic:
            raise ValueError("deterministic: a shipped policy acts deterministically only; pass deterministic=True")
        if isinstance(observation, dict | tuple):
            raise ValueError(
                f"observation: an array of shape {self.observation_space.shape} or a batch of them, "
                f"not a {type(observation).__name__}"
            )
        obs = np.asarray(observation)
        shape = self.observation_space.shape
        if obs.shape == shape:
            vectorized = False
        elif obs.shape[1:] == shape:
            vectorized = True
        else:
            raise ValueError(f"observation: shape {obs.shape} is neither {shape} nor (batch, {', '.join(map(str, shape))})")
        if (
            not np.issubdtype(obs.dtype, np.number)
            or np.issubdtype(obs.dtype, np.complexfloating)
            or not np.all(np.isfinite(obs))
        ):
            raise ValueError("observation: must hold finite real numbers")
        batch = obs.reshape((-1, *shape))
        y = self._network(self.normalize_observation(batch).astype(np.float64).reshape((batch.shape[0], -1)))
        if self._output == "argmax":
            action = np.argmax(y, axis=1).astype(np.int64)
        else:
            if self._output == "tanh_scale":
                y = self._low.reshape(-1) + 0.5 * (np.tanh(y) + 1.0) * (self._high - self._low).reshape(-1)
            else:
                y = np.clip(y, self._low.reshape(-1), self._high.reshape(-1))
            action = y.astype(self.action_space.dtype).reshape((-1, *self.action_space.shape))
        if not vectorized:
            action = action.squeeze(axis=0)
        return action, state

    def make_env(self, env_id: str | None = None, env_kwargs: Mapping[str, Any] | None = None) -> Any:
        """The env this policy acts on: ``gym.make(env_id, **env_kwargs)`` with the shipped wrappers around it.

        ``env_id`` / ``env_kwargs`` default to the shipped ones. The wrappers are looked up by name in
        ``envs.wrappers.WRAPPERS`` (nothing is imported by name); ``ValueError`` if that registry is absent.
        """
        import gymnasium as gym

        import envs  # noqa: F401  (registers the ids)
        from envs import wrappers as registry

        env_id = env_id or self.env_id
        if env_id is None:
            raise ValueError(f"env_id: {self.path / POLICY_JSON} records no env; pass env_id")
        if not isinstance(getattr(registry, "WRAPPERS", None), dict) and self.wrappers:
            raise ValueError("wrappers: envs.wrappers has no WRAPPERS registry to look the shipped wrappers up in")
        env = gym.make(env_id, **dict(self.env_kwargs if env_kwargs is None else env_kwargs))
        for wrapper in self.wrappers:
            env = registry.WRAPPERS[wrapper["name"]](env, **wrapper["kwargs"])
        return env


def _expected_arrays(config: dict[str, Any], obs_size: int, file: Path) -> dict[str, tuple[int, ...]]:
    """The arrays the config calls for, with their shapes; ``ValueError`` if the layers do not chain."""
    expected: dict[str, tuple[int, ...]] = {}
    width = obs_size
    for k, layer in enumerate(config["layers"]):
        if layer["type"] == "linear":
            if layer["in"] != width:
                raise _refuse(file, f"layers[{k}].in", f"{layer['in']} does not match the {width} features before it")
            expected[f"layers.{k}.weight"] = (layer["out"], layer["in"])
            if layer["bias"]:
                expected[f"layers.{k}.bias"] = (layer["out"],)
            width = layer["out"]
        elif layer["type"] == "batch_renorm":
            if layer["features"] != width:
                raise _refuse(
                    file, f"layers[{k}].features", f"{layer['features']} does not match the {width} features before it"
                )
            for name in ("ra_mean", "ra_var", *(("scale", "bias") if layer["affine"] else ())):
                expected[f"layers.{k}.{name}"] = (width,)
    if not any(layer["type"] == "linear" for layer in config["layers"]) or config["layers"][-1]["type"] != "linear":
        raise _refuse(file, "layers", "must end with a linear layer")
    space = config["action_space"]
    out = space["n"] if space["type"] == "Discrete" else int(np.prod(space["shape"]))
    if width != out:
        raise _refuse(file, "layers", f"the network gives {width} outputs, the action space needs {out}")
    if config["output"] == "clip":
        expected["log_std"] = (out,)
    normalizer = config["normalizer"]
    if normalizer is not None and normalizer["norm_obs"]:
        expected["obs_rms.mean"] = (obs_size,)
        expected["obs_rms.var"] = (obs_size,)
    return expected


def load(path_dir: str | Path) -> ShippedPolicy:
    """The shipped policy in ``path_dir`` (``policy.json`` and ``policy.npz``), read as data.

    Parameters
    ----------
    path_dir
        A folder written by :func:`export`.

    Returns
    -------
    ShippedPolicy
        Ready to ``predict``; needs NumPy, SciPy (for SiLU/GELU) and gymnasium's spaces, not torch.

    Raises
    ------
    ValueError
        Naming the file and the key, for anything unexpected: a missing or extra key, an unknown
        format, version, algorithm, activation, layer type or output rule, layers that do not
        chain from the observation to the action, arrays of the wrong shape or dtype, NaN or
        infinite numbers, an object array (which would need pickle), a wrapper that is not a
        registry name with literal arguments.
    """
    folder = Path(path_dir)
    json_file, npz_file = folder / POLICY_JSON, folder / POLICY_NPZ
    config = _read_config(json_file)
    for key, types in _CONFIG_KEYS.items():
        _get(config, key, types, json_file)
    extra = sorted(set(config) - set(_CONFIG_KEYS))
    if extra:
        raise _refuse(json_file, extra[0], f"is not a key of a shipped policy ({', '.join(_CONFIG_KEYS)})")
    if config["format"] != FORMAT:
        raise _refuse(json_file, "format", f"{config['format']!r} is not {FORMAT!r}")
    if config["version"] != VERSION:
        raise _refuse(json_file, "version", f"{config['version']} is not {VERSION} (the version this code reads)")
    if config["algorithm"] not in ACTORS:
        raise _refuse(json_file, "algorithm", f"{config['algorithm']!r} is not one of {', '.join(ACTORS)}")
    if config["output"] not in OUTPUT_RULES:
        raise _refuse(json_file, "output", f"{config['output']!r} is not one of {', '.join(OUTPUT_RULES)}")
    if config["decision_period"] < 1:
        raise _refuse(json_file, "decision_period", f"must be >= 1, got {config['decision_period']}")
    for k, layer in enumerate(config["layers"]):
        _check_layer(layer, k, json_file)
    if config["architecture"] != _architecture(config["layers"]):
        raise _refuse(json_file, "architecture", f"{config['architecture']} does not summarise the layers")
    observation_space = _space(config["observation_space"], json_file, "observation_space")
    action_space = _space(config["action_space"], json_file, "action_space")
    if config["observation_space"]["type"] != "Box":
        raise _refuse(json_file, "observation_space.type", "a shipped policy observes a Box")
    discrete = config["action_space"]["type"] == "Discrete"
    if discrete != (config["output"] == "argmax"):
        raise _refuse(
            json_file, "output", f"{config['output']!r} does not fit a {config['action_space']['type']} action space"
        )
    if config["output"] == "tanh_scale" and not (
        np.all(np.isfinite(action_space.low)) and np.all(np.isfinite(action_space.high))
    ):
        raise _refuse(json_file, "action_space", "tanh_scale needs finite bounds")
    normalizer = config["normalizer"]
    if normalizer is not None:
        if set(normalizer) != {"norm_obs", "epsilon", "clip_obs", "count"}:
            raise _refuse(
                json_file, "normalizer", f"has the keys norm_obs, epsilon, clip_obs, count; got {sorted(normalizer)}"
            )
        _get(normalizer, "norm_obs", bool, json_file, "normalizer.")
        for key in ("epsilon", "clip_obs", "count"):
            value = _number(normalizer[key], json_file, f"normalizer.{key}")
            if not (math.isfinite(value) and (value > 0 or (key == "count" and value >= 0))):
                raise _refuse(json_file, f"normalizer.{key}", f"{value!r} is not a finite positive number")
    try:
        config["wrappers"] = canonical_wrappers(config["wrappers"], f"{json_file}: wrappers")
    except ValueError as error:
        raise ValueError(str(error) if str(json_file) in str(error) else f"{json_file}: wrappers: {error}") from None
    expected = _expected_arrays(config, int(np.prod(observation_space.shape)), json_file)
    arrays = _read_arrays(npz_file)
    for key, shape in expected.items():
        if key not in arrays:
            raise _refuse(npz_file, key, f"missing (layers in {POLICY_JSON} call for it)")
        if arrays[key].shape != shape:
            raise _refuse(npz_file, key, f"shape {arrays[key].shape} does not match {shape} of {POLICY_JSON}")
    extra = sorted(set(arrays) - set(expected))
    if extra:
        raise _refuse(npz_file, extra[0], f"is not an array {POLICY_JSON} calls for")
    if "obs_rms.var" in arrays and np.any(arrays["obs_rms.var"] < 0):
        raise _refuse(npz_file, "obs_rms.var", "a variance is negative")
    for k, layer in enumerate(config["layers"]):
        if layer["type"] == "batch_renorm" and np.any(arrays[f"layers.{k}.ra_var"] < 0):
            raise _refuse(npz_file, f"layers.{k}.ra_var", "a variance is negative")
    return ShippedPolicy(folder, config, arrays, (observation_space, action_space))
