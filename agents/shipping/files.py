"""The shipped-policy format: its names, the allow-lists, the wrapper records and the checks of what is read.

Everything here is data and NumPy: the schema that :func:`agents.shipping.load` holds a ``policy.json``
and a ``policy.npz`` to, and that :func:`agents.shipping.export` writes (see :mod:`agents.shipping`).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from scipy.special import erf, expit

from envs.wrappers import WRAPPER_ALIASES, wrappers_from_spec

FORMAT = "ejgym-shipped-policy"
"""The ``format`` field of every ``policy.json``."""
VERSION = 1
"""The ``version`` field this module writes and reads."""
POLICY_NPZ = "policy.npz"
"""The arrays of a shipped policy."""
POLICY_JSON = "policy.json"
"""The config of a shipped policy."""

Array = npt.NDArray[np.float64]


def _gelu(x: Array, approximate: str) -> Array:
    if approximate == "tanh":
        return 0.5 * x * (1.0 + np.tanh(math.sqrt(2.0 / math.pi) * (x + 0.044715 * x**3)))
    return 0.5 * x * (1.0 + erf(x / math.sqrt(2.0)))


def _silu(x: Array) -> Array:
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


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_LITERALS = (bool, int, float, str, type(None))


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
        arguments. The names are data: nothing is imported. A name must be a key of
        ``envs.wrappers.WRAPPERS`` (or a zoo alias of one) and the arguments must pass the wrapper's own check.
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
        key = WRAPPER_ALIASES.get(name, name)  # the zoo's envs.wrappers.ActionRepeat is ActionRepeat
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
    """Every name is a key of ``envs.wrappers.WRAPPERS`` and its arguments pass the wrapper's own check."""
    wrappers_from_spec([{w["name"]: w["kwargs"]} for w in wrappers], where)


def _architecture(layers: list[dict[str, Any]]) -> dict[str, Any]:
    """The summary of ``layers``: hidden sizes (the outputs of all linear layers but the last) and activation names."""
    linear = [layer["out"] for layer in layers if layer.get("type") == "linear"]
    activations = sorted({layer["name"] for layer in layers if layer.get("type") == "activation"})
    return {"hidden": linear[:-1], "activation": ",".join(activations) if activations else None}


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
