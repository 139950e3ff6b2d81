"""Shipping a run folder: its selected and final models, each loaded from the run's pickles once and exported."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym

from agents.algorithms import algorithm as algorithm_spec
from agents.checkpoint import load_part, normalizer_file
from agents.shipping.files import canonical_wrappers
from agents.shipping.writing import export

CHECKPOINTS: dict[str, str] = {"selected": "best_model.zip", "final": "final_model.zip", "clone": "clone_model.zip"}
"""The models of a run folder that :func:`export_run` ships, by the name of the sub-folder they go to."""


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
        Receives ``selected/`` and ``final/`` (and ``clone/`` for a guided run that saved its pretrained policy,
        ``clone_model.zip``), each a shipped policy (:func:`export`).

    Returns
    -------
    dict
        ``{"selected": folder, "final": folder}`` for the models the run has (an interrupted run may
        lack its final model; a run with neither is a ``ValueError``).
    """
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    record, env_kwargs, wrappers = _read_run_config(run_dir / "config.json")
    config = record["config"]
    spec = algorithm_spec(config["algo"])
    present = {name: run_dir / file for name, file in CHECKPOINTS.items() if (run_dir / file).exists()}
    if not {"selected", "final"} & set(present):
        raise ValueError(f"run_dir: {run_dir} has neither {CHECKPOINTS['selected']} nor {CHECKPOINTS['final']}")
    shipped: dict[str, Path] = {}
    for checkpoint, model_path in present.items():
        model, normalizer = _load_checkpoint(spec, model_path, run_dir / normalizer_file(model_path.name))
        metadata = {
            "checkpoint": checkpoint,
            "source": model_path.name,
            "run": run_dir.name,
            "seed": config["seed"],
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
            env_id=config["env_id"],
            env_kwargs=env_kwargs,
            wrappers=wrappers,
            decision_period=record.get("decision_period"),
        )
    return shipped


def _read_run_config(config_file: Path) -> tuple[dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    """A run's ``config.json`` (its ``config`` holding ``algo``, ``env_id``, ``seed``), its env kwargs and wrappers."""
    try:
        record = json.loads(config_file.read_text())
        config = record["config"]
        _ = config["algo"], config["env_id"], config["seed"]  # each must be there: a KeyError is caught below
        env_kwargs = dict(record["env_kwargs"])
        hyperparams = record["hyperparams"]
        wrappers = canonical_wrappers(hyperparams.get("env_wrapper"), f"{config_file}: hyperparams.env_wrapper")
    except (OSError, KeyError, TypeError, AttributeError, json.JSONDecodeError) as error:
        raise ValueError(f"run_dir: {config_file} is missing or not a run's config ({error!r})") from None
    return record, env_kwargs, wrappers


def _load_checkpoint(spec: Any, model_path: Path, statistics: Path) -> tuple[Any, Any]:
    """The model saved at ``model_path`` and, if ``statistics`` exists, its ``VecNormalize`` (both pickles)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    model = load_part(model_path, lambda path=model_path: spec.load_class().load(path, device="cpu"))
    normalizer = None
    if statistics.exists():
        venv = DummyVecEnv([lambda model=model: _stand_in_env(model)])
        normalizer = load_part(statistics, lambda path=statistics, venv=venv: VecNormalize.load(str(path), venv))
    return model, normalizer


def _stand_in_env(model: Any) -> Any:
    """An env with the model's spaces, for ``VecNormalize.load`` (which checks them; no step is taken)."""

    class Spaces(gym.Env):  # type: ignore[type-arg]
        observation_space = model.observation_space
        action_space = model.action_space

    return Spaces()
