"""Hyperparameters in rl-baselines3-zoo's YAML format, read and preprocessed as the zoo does.

``agents/hyperparams/<algo>.yml`` (one file per algorithm of :mod:`agents.algorithms`) holds one block
per env id, e.g.::

    <EnvId>-v0:
      n_envs: 8
      n_timesteps: !!float 1e6
      policy: 'MlpPolicy'
      normalize: "dict(norm_obs=True, norm_reward=False)"
      env_kwargs: {shaping: distance, shaping_gamma: 0.99}
      learning_rate: lin_3e-4
      policy_kwargs: "dict(net_arch=[64, 64])"

so that ``python -m rl_zoo3.train --algo <algo> --env <EnvId>-v0 --gym-packages envs
--conf-file agents/hyperparams/<algo>.yml`` trains with the same settings as ``ejgym train``.

A block is data, wherever it comes from (a YAML file, ``--set``, a recorded ``config.json`` or result
file; issue 27): the YAML is read with PyYAML's safe loader (the zoo's ``!!float`` tags are plain YAML;
a ``!!python/...`` tag is refused), the zoo's strings (``policy_kwargs``, ``replay_buffer_kwargs``,
``normalize``) are parsed by :func:`parse_zoo_expression` (literals, ``dict(...)`` and the names of
:func:`agents.checks.allowed_names`), never evaluated, and env wrappers are looked up by name in
:data:`envs.wrappers.WRAPPERS`, never imported.
"""

from __future__ import annotations

import ast
import copy
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS
from agents.checks import allowed_names, check_normalize
from envs.wrappers import wrappers_from_spec

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
ALGOS = ALGORITHMS
"""The algorithms with a hyperparameter file (:data:`agents.algorithms.ALGORITHMS`)."""


def _yaml() -> Any:
    try:
        import yaml
    except ImportError as error:  # pragma: no cover - yaml is in the experiments extra
        raise ImportError('reading hyperparameters needs PyYAML: pip install "elastic-joint-gym[experiments]"') from error
    return yaml


_TAG = re.compile(r"tag '([^']*)'")


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The raw YAML block of ``env_id`` in ``agents/hyperparams/<algo>.yml`` (or ``path``), read with the safe loader."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    file = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    yaml = _yaml()
    try:
        with open(file) as stream:
            blocks = yaml.load(stream, Loader=yaml.SafeLoader)  # plain YAML: !!float, anchors and merge keys, no objects
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"--hyperparams: cannot read {file} ({getattr(error, 'strerror', None) or error})") from None
    except yaml.YAMLError as error:
        where = getattr(error, "problem_mark", None)
        line = f" (line {where.line + 1})" if where is not None else ""
        constructor = isinstance(error, yaml.constructor.ConstructorError)
        found = _TAG.search(str(getattr(error, "problem", ""))) if constructor else None
        if found:  # a tag the safe loader has no constructor for: a Python object (!!python/...) or an unknown type
            tag = found.group(1).replace("tag:yaml.org,2002:", "!!")
            raise ValueError(
                f"--hyperparams: {file} holds the tag {tag}{line}, which is not plain YAML (a Python object or an "
                "unknown type) and is not read; a hyperparameter file is data: numbers, strings, lists, mappings, !!float"
            ) from None
        raise ValueError(f"--hyperparams: {file} is not valid YAML{line}") from None
    if not isinstance(blocks, dict):
        raise ValueError(f"--hyperparams: {file} must map env ids to blocks of hyperparameters (zoo format)")
    if env_id not in blocks:
        raise ValueError(f"no hyperparameters for {env_id!r} in {file}; known ids: {sorted(map(str, blocks))}")
    if not isinstance(blocks[env_id], dict) or "n_timesteps" not in blocks[env_id]:
        raise ValueError(f"--hyperparams: the block of {env_id!r} in {file} must be a mapping with n_timesteps")
    return copy.deepcopy(blocks[env_id])


# ---------------------------------------------------------------------- the zoo's strings
_MAX_EXPRESSION = 2_000
"""Characters of a zoo string (the committed ones hold at most 60)."""


def _dotted(node: ast.AST) -> str | None:
    """``nn.ReLU`` for the attribute chain ``nn.ReLU``; ``None`` if the chain does not start at a plain name."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def _short(text: str) -> str:
    return text if len(text) <= 80 else text[:77] + "..."


class _Refused(Exception):
    """Something a zoo string may not hold (the message says what)."""


def _value(node: ast.AST) -> Any:
    """The value of one node of a zoo string: literals, ``dict(name=value)`` and allowed names, nothing else."""
    if isinstance(node, ast.Constant):
        if node.value is None or isinstance(node.value, bool | int | float | str):
            return node.value
        raise _Refused(f"the constant {_short(repr(node.value))}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        operand = node.operand
        number = getattr(operand, "value", None)
        if isinstance(operand, ast.Constant) and isinstance(number, int | float) and not isinstance(number, bool):
            return -number if isinstance(node.op, ast.USub) else number
        raise _Refused(f"the sign before {_short(ast.unparse(operand))!r}")
    if isinstance(node, ast.List):
        return [_value(item) for item in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_value(item) for item in node.elts)
    if isinstance(node, ast.Dict):
        result = {}
        for key, item in zip(node.keys, node.values, strict=True):
            if key is None or not (isinstance(key, ast.Constant) and isinstance(key.value, str)):
                shown = "**" if key is None else ast.unparse(key)
                raise _Refused(f"the key {_short(shown)!r} of a mapping (a key must be a string)")
            result[key.value] = _value(item)
        return result
    if isinstance(node, ast.Call):
        name = _dotted(node.func)
        if name != "dict":
            raise _Refused(f"the call of {_short(name or ast.unparse(node.func))!r}")
        if node.args or any(keyword.arg is None for keyword in node.keywords):
            raise _Refused("dict(...) with other than keyword arguments name=value")
        return {keyword.arg: _value(keyword.value) for keyword in node.keywords}
    if isinstance(node, ast.Name | ast.Attribute):
        name = _dotted(node)
        names = allowed_names()
        if name in names:
            return names[name]
        raise _Refused(f"the name {_short(name or ast.unparse(node))!r}")
    raise _Refused(f"{_short(ast.unparse(node))!r} ({type(node).__name__})")


def parse_zoo_expression(value: Any, key: str, where: str = "hyperparameters") -> Any:
    """A zoo string such as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` as the value it writes; never evaluated.

    The grammar: numbers (with a sign), strings, ``True``/``False``/``None``, lists, tuples,
    ``{'name': value}`` mappings, ``dict(name=value, ...)``, and the names of :func:`allowed_names`.
    Anything else (another call, an attribute of an allowed name, an operator, a comprehension) is a
    ``ValueError`` naming ``key``. A value that is not a string (a YAML mapping) is returned as it is.
    """
    if not isinstance(value, str):
        return value
    shown = _short(value)
    if len(value) > _MAX_EXPRESSION:
        raise ValueError(f"{where}: {key} is not a zoo expression (longer than {_MAX_EXPRESSION} characters), got {shown!r}")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as error:
        reason = getattr(error, "msg", None) or str(error) or type(error).__name__
        example = '"dict(net_arch=[64, 64])"'
        raise ValueError(f"{where}: {key} is not a zoo expression such as {example} ({reason}), got {shown!r}") from None
    try:
        return _value(tree.body)
    except _Refused as refused:
        raise ValueError(
            f"{where}: {key}: {refused} is not allowed; a zoo expression holds literals, dict(name=value, ...) and the "
            f"names {', '.join(allowed_names())}; got {shown!r}"
        ) from None
    except RecursionError:
        raise ValueError(f"{where}: {key} is not a zoo expression (nested too deeply), got {shown!r}") from None


_SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")
"""The hyperparameters the zoo reads ``lin_X`` for (a linear schedule from X to 0)."""


def _linear(initial: float) -> Callable[[float], float]:
    return lambda progress_remaining: progress_remaining * initial


def _schedule(key: str, value: Any, where: str) -> Any:
    """``"lin_3e-4"`` -> a linear schedule from 3e-4 to 0 over training (the zoo's convention); X finite > 0."""
    if not (isinstance(value, str) and value.startswith("lin_")):
        return value
    try:
        initial = float(value[len("lin_") :])
    except ValueError:
        initial = math.nan
    if not math.isfinite(initial) or initial <= 0:
        optional = "null (none), " if key == "clip_range_vf" else ""
        raise ValueError(
            f"{where}: {key} must be {optional}a finite number > 0 or a linear schedule lin_X with X a finite number > 0, "
            f"got {value!r}"
        )
    return _linear(initial)


def _count(value: Any, key: str, where: str) -> int:
    """A positive whole number: an integer, or a float with an integer value (``!!float 1e6``)."""
    whole = isinstance(value, int) or (isinstance(value, float) and math.isfinite(value) and value.is_integer())
    if isinstance(value, bool) or not whole or value < 1:
        example = " (e.g. !!float 1e6)" if key == "n_timesteps" else ""
        raise ValueError(f"{where}: {key} must be an integer >= 1{example}, got {value!r}")
    return int(value)


@dataclass
class Hyperparams:
    """A zoo block split into what builds the environments and what goes to the algorithm."""

    n_envs: int
    n_timesteps: int
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    env_wrappers: list[tuple[Callable[..., Any], dict[str, Any]]]
    model_kwargs: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_block(cls, block: dict[str, Any], where: str = "hyperparameters (--set/--hyperparams)") -> Hyperparams:
        """Preprocess a raw YAML block the way ``rl_zoo3``'s ``ExperimentManager`` does, parsing and checking its data.

        ``where`` starts every error message (the block's origin: by default ``ejgym train``'s flags).
        """
        block = copy.deepcopy(block)
        for unsupported in ("frame_stack", "callback", "vec_env_wrapper", "monitor_kwargs"):
            if unsupported in block:
                raise ValueError(f"{where}: hyperparameter {unsupported!r} is not supported by ejgym train")
        n_envs = _count(block.pop("n_envs", 1), "n_envs", where)
        n_timesteps = _count(block.pop("n_timesteps"), "n_timesteps", where)
        normalize_value = parse_zoo_expression(block.pop("normalize", False), "normalize", where)
        if normalize_value is True:
            normalize: dict[str, Any] | None = {}
        elif isinstance(normalize_value, dict):
            normalize = dict(normalize_value)
        elif normalize_value is False or normalize_value is None:
            normalize = None
        else:
            raise ValueError(
                f"{where}: normalize must be true, false or dict(...) of VecNormalize's settings, got {normalize_value!r}"
            )
        if normalize is not None and "gamma" in block:
            normalize["gamma"] = block["gamma"]  # as the zoo does
        check_normalize(normalize, where)
        env_kwargs = block.pop("env_kwargs", {}) or {}
        if not isinstance(env_kwargs, dict):
            raise ValueError(f"{where}: env_kwargs must be a mapping of the env's arguments, got {env_kwargs!r}")
        wrappers = wrappers_from_spec(block.pop("env_wrapper", None), f"{where}: env_wrapper")
        for key in ("policy_kwargs", "replay_buffer_kwargs"):
            if key in block:
                block[key] = parse_zoo_expression(block[key], key, where)
        for key in _SCHEDULED:
            if key in block:
                block[key] = _schedule(key, block[key], where)
        if isinstance(block.get("train_freq"), list):
            block["train_freq"] = tuple(block["train_freq"])
        return cls(n_envs, n_timesteps, normalize, dict(env_kwargs), list(wrappers), block)
