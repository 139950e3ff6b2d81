"""Hyperparameters in rl-baselines3-zoo's YAML format, read and preprocessed as the zoo does.

``agents/hyperparams/ppo.yml`` and ``sac.yml`` hold one block per env id, e.g.::

    ViscoElasticRestToRest-v0:
      n_envs: 8
      n_timesteps: !!float 1e6
      policy: 'MlpPolicy'
      normalize: "dict(norm_obs=True, norm_reward=False)"
      env_kwargs: {shaping: distance, shaping_gamma: 0.99}
      learning_rate: lin_3e-4
      policy_kwargs: "dict(net_arch=[64, 64])"

so that ``python -m rl_zoo3.train --algo ppo --env ViscoElasticRestToRest-v0 --gym-packages envs
--conf-file agents/hyperparams/ppo.yml`` trains with the same settings as ``ejgym train``.
"""

from __future__ import annotations

import copy
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.algorithms import ALGORITHMS

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
ALGOS = ALGORITHMS
"""The algorithms with a hyperparameter file (:data:`agents.algorithms.ALGORITHMS`)."""


def _yaml() -> Any:
    try:
        import yaml
    except ImportError as error:  # pragma: no cover - yaml is in the experiments extra
        raise ImportError('reading hyperparameters needs PyYAML: pip install "elastic-joint-gym[experiments]"') from error
    return yaml


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The raw YAML block of ``env_id`` in ``agents/hyperparams/<algo>.yml`` (or ``path``)."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    file = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    with open(file) as stream:
        blocks = _yaml().load(stream, Loader=_yaml().UnsafeLoader)  # the zoo's loader: !!float tags, python dicts
    if env_id not in blocks:
        raise ValueError(f"no hyperparameters for {env_id!r} in {file}; known ids: {sorted(blocks)}")
    return copy.deepcopy(blocks[env_id])


def _evaluate_string(value: Any) -> Any:
    """Evaluate a zoo string such as ``"dict(net_arch=[64, 64])"`` (with ``nn`` from torch available)."""
    if not isinstance(value, str):
        return value
    from torch import nn

    return eval(value, {"__builtins__": {}}, {"dict": dict, "nn": nn, "list": list, "tuple": tuple})


def _schedule(value: Any) -> Any:
    """``"lin_3e-4"`` -> a linear schedule from 3e-4 to 0 over training (the zoo's convention)."""
    if isinstance(value, str) and value.startswith("lin_"):
        initial = float(value.split("_", 1)[1])
        return lambda progress_remaining: progress_remaining * initial
    return value


def _import(name: str) -> Any:
    module, _, attribute = name.rpartition(".")
    return getattr(importlib.import_module(module), attribute)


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
    def from_block(cls, block: dict[str, Any]) -> Hyperparams:
        """Preprocess a raw YAML block the way ``rl_zoo3``'s ``ExperimentManager`` does."""
        block = copy.deepcopy(block)
        n_envs = int(block.pop("n_envs", 1))
        n_timesteps = int(block.pop("n_timesteps"))
        normalize_value = block.pop("normalize", False)
        if isinstance(normalize_value, str):
            normalize_value = _evaluate_string(normalize_value)
        if normalize_value is True:
            normalize: dict[str, Any] | None = {}
        elif isinstance(normalize_value, dict):
            normalize = dict(normalize_value)
        else:
            normalize = None
        if normalize is not None and "gamma" in block:
            normalize["gamma"] = block["gamma"]  # as the zoo does
        env_kwargs = dict(block.pop("env_kwargs", {}) or {})
        wrappers: list[tuple[Callable[..., Any], dict[str, Any]]] = []
        wrapper_spec = block.pop("env_wrapper", None)
        for item in wrapper_spec if isinstance(wrapper_spec, list) else ([wrapper_spec] if wrapper_spec else []):
            if isinstance(item, dict):
                (name, kwargs), *_ = item.items()
            else:
                name, kwargs = item, {}
            wrappers.append((_import(name), dict(kwargs or {})))
        for key in ("policy_kwargs", "replay_buffer_kwargs"):
            if key in block:
                block[key] = _evaluate_string(block[key])
        for key in ("learning_rate", "clip_range"):
            if key in block:
                block[key] = _schedule(block[key])
        if isinstance(block.get("train_freq"), list):
            block["train_freq"] = tuple(block["train_freq"])
        for unsupported in ("frame_stack", "callback", "vec_env_wrapper", "monitor_kwargs"):
            if unsupported in block:
                raise ValueError(f"hyperparameter {unsupported!r} is not supported by ejgym train")
        return cls(n_envs, n_timesteps, normalize, env_kwargs, wrappers, block)
