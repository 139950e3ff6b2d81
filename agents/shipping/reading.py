"""Load: a shipped policy read back as data (JSON and an ``.npz`` without pickle) and checked key by key."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.shipping.actors import ACTORS
from agents.shipping.files import (
    _CONFIG_KEYS,
    FORMAT,
    OUTPUT_RULES,
    POLICY_JSON,
    POLICY_NPZ,
    VERSION,
    _architecture,
    _check_layer,
    _expected_arrays,
    _get,
    _number,
    _read_arrays,
    _read_config,
    _refuse,
    _space,
    canonical_wrappers,
)
from agents.shipping.policy import ShippedPolicy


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
    _check_fields(config, json_file)
    observation_space, action_space = _check_spaces(config, json_file)
    if config["normalizer"] is not None:
        _check_normalizer(config["normalizer"], json_file)
    try:
        config["wrappers"] = canonical_wrappers(config["wrappers"], f"{json_file}: wrappers")
    except ValueError as error:
        raise ValueError(str(error) if str(json_file) in str(error) else f"{json_file}: wrappers: {error}") from None
    expected = _expected_arrays(config, int(np.prod(observation_space.shape)), json_file)
    arrays = _checked_arrays(npz_file, expected, config)
    return ShippedPolicy(folder, config, arrays, (observation_space, action_space))


def same_policy(first: str | Path, second: str | Path) -> bool:
    """Whether two shipped folders hold the same policy: equal arrays and equal ``policy.json`` but for ``metadata``.

    Two checkpoints of one run are the same policy when no update came between them (the final model is
    the selected one, or RL never changed the clone); a unit ships such a model once.
    """
    one, other = load(first), load(second)
    if {k: v for k, v in one.config.items() if k != "metadata"} != {k: v for k, v in other.config.items() if k != "metadata"}:
        return False
    a, b = one._arrays, other._arrays
    return a.keys() == b.keys() and all(a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]) for key in a)


def _check_fields(config: dict[str, Any], json_file: Path) -> None:
    """The keys of ``policy.json`` and their types, its format, version, algorithm, output rule and layers."""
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


def _check_spaces(config: dict[str, Any], json_file: Path) -> tuple[Any, Any]:
    """The observation and action spaces of ``policy.json``, checked against each other and the output rule."""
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
    return observation_space, action_space


def _check_normalizer(normalizer: dict[str, Any], json_file: Path) -> None:
    """The ``normalizer`` entry: its four keys, ``norm_obs`` a bool, the numbers finite and positive."""
    if set(normalizer) != {"norm_obs", "epsilon", "clip_obs", "count"}:
        raise _refuse(json_file, "normalizer", f"has the keys norm_obs, epsilon, clip_obs, count; got {sorted(normalizer)}")
    _get(normalizer, "norm_obs", bool, json_file, "normalizer.")
    for key in ("epsilon", "clip_obs", "count"):
        value = _number(normalizer[key], json_file, f"normalizer.{key}")
        if not (math.isfinite(value) and (value > 0 or (key == "count" and value >= 0))):
            raise _refuse(json_file, f"normalizer.{key}", f"{value!r} is not a finite positive number")


def _checked_arrays(npz_file: Path, expected: dict[str, tuple[int, ...]], config: dict[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of ``policy.npz``: exactly those ``expected``, of their shapes, with no negative variance."""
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
    return arrays
