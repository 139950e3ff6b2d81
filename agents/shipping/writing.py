"""Export: a trained model's deterministic actor and its observation normaliser written as a shipped policy."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.rollout import decision_period as rollout_decision_period
from agents.shipping.actors import read_actor
from agents.shipping.files import FORMAT, POLICY_JSON, POLICY_NPZ, VERSION, _architecture, canonical_wrappers
from agents.shipping.policy import wrapped_env
from agents.shipping.reading import load


def _finite_list(values: np.ndarray) -> list[float | str]:
    """Flat list of a float array, infinities as the strings ``"inf"`` / ``"-inf"`` (JSON has none)."""
    out: list[float | str] = []
    for value in np.asarray(values, dtype=np.float64).reshape(-1):
        if np.isnan(value):
            raise ValueError("a space bound is NaN")
        out.append(float(value) if np.isfinite(value) else ("inf" if value > 0 else "-inf"))
    return out


def _space_record(space: Any, name: str) -> dict[str, Any]:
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
    algorithm, layers, output, arrays = read_actor(model)
    normalizer_record = None if normalizer is None else _normalizer_record(normalizer, arrays)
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
    return _write(Path(path_dir), arrays, json.dumps(config, indent=2, allow_nan=False))


def _normalizer_record(normalizer: Any, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The ``normalizer`` entry of ``policy.json`` for a ``VecNormalize``; its ``obs_rms`` arrays added to ``arrays``."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    if not isinstance(normalizer.obs_rms, RunningMeanStd):
        raise ValueError("normalizer: only a VecNormalize of Box observations (one RunningMeanStd) can be shipped")
    record = {
        "norm_obs": bool(normalizer.norm_obs),
        "epsilon": float(normalizer.epsilon),
        "clip_obs": float(normalizer.clip_obs),
        "count": float(normalizer.obs_rms.count),
    }
    if normalizer.norm_obs:
        arrays["obs_rms.mean"] = np.asarray(normalizer.obs_rms.mean, dtype=np.float64).reshape(-1).copy()
        arrays["obs_rms.var"] = np.asarray(normalizer.obs_rms.var, dtype=np.float64).reshape(-1).copy()
    return record


def _write(folder: Path, arrays: dict[str, np.ndarray], text: str) -> Path:
    """Write ``policy.npz`` and ``policy.json`` into ``folder``, each replaced atomically, and check that they load."""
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


def _decision_period(env_id: str | None, env_kwargs: Mapping[str, Any] | None, wrappers: list[dict[str, Any]]) -> int:
    """Env steps per decision of ``env_id`` with ``wrappers``, the trainer's rule (:func:`agents.rollout.decision_period`)."""
    if not wrappers:
        return 1
    if env_id is None:
        raise ValueError("decision_period: give it (env steps per decision) for an agent with wrappers")
    env = wrapped_env(env_id, env_kwargs, wrappers)
    try:
        return rollout_decision_period(env)
    finally:
        env.close()
