"""Evaluate a trained agent or a reference/baseline policy: episodes scored against their own optimum."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.algorithms import algorithm
from agents.checkpoint import load_part
from agents.checks import check_env
from agents.episode_sets import HELD_OUT_EPISODES, HELD_OUT_SEED, VALIDATION_SEED  # noqa: F401 (re-exported)
from agents.hyperparams import ALGOS, Hyperparams
from agents.reference import make_policy
from agents.rollout import EpisodeRecord, run_episodes
from agents.scoring import score_episodes, summarize_episodes

Scorer = Callable[[list[EpisodeRecord]], list[dict[str, Any]]]
"""Scores a list of episodes (default: :func:`agents.scoring.score_episodes`, each against its own optimum)."""


@dataclass
class Evaluation:
    """Scored episodes of one policy on one environment, and their summary."""

    policy: str
    env_id: str
    env_kwargs: dict[str, Any]
    episodes: list[dict[str, Any]]
    summary: dict[str, float]
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return {
            "policy": self.policy,
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "summary": self.summary,
            "episodes": self.episodes,
            **self.extra,
        }


def _scored(records: list[EpisodeRecord]) -> tuple[list[dict[str, Any]], dict[str, float]]:
    scores = score_episodes(records)
    episodes = [{**record.as_dict(), **score} for record, score in zip(records, scores, strict=True)]
    return episodes, summarize_episodes(records, scores)


def evaluate_named_policy(
    name: str,
    env_id: str,
    env_kwargs: dict[str, Any] | None = None,
    episodes: int = 1,
    seed: int = 0,
    record_trajectory: bool = False,
) -> Evaluation:
    """Evaluate a reference or baseline policy (see :mod:`agents.reference`)."""
    env_kwargs = dict(env_kwargs or {})
    env = check_env(env_id, env_kwargs)
    policy = make_policy(name, env)
    records = run_episodes(policy, env, episodes, seed=seed, record_actions=record_trajectory, record_states=record_trajectory)
    scored, summary = _scored(records)
    return Evaluation(name, env_id, env_kwargs, scored, summary)


def _normalizer_beside(model_path: Path) -> Path | None:
    names = {
        "best_model.zip": "best_vecnormalize.pkl",
        "final_model.zip": "final_vecnormalize.pkl",
        "model.zip": "vecnormalize.pkl",
    }
    candidate = model_path.parent / names.get(model_path.name, model_path.stem + "_vecnormalize.pkl")
    return candidate if candidate.exists() else None


def load_run(model_path: str | Path) -> dict[str, Any]:
    """The model, its normalisation statistics and the run's config, from a model file in a run folder."""
    model_path = Path(model_path)
    if not model_path.exists():
        raise ValueError(f"--model: no such file {model_path}")
    run_dir = model_path.parent.parent if model_path.parent.name == "checkpoint" else model_path.parent
    config_file = run_dir / "config.json"
    if not config_file.exists():
        raise ValueError(f"--model: {model_path} is not in a run folder (no config.json in {run_dir})")
    try:
        record = json.loads(config_file.read_text())
        algo = record["config"]["algo"]
        _ = (record["config"]["env_id"], record["config"]["seed"], record["env_kwargs"], record["hyperparams"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"--model: {config_file} is damaged or not a run's config ({error!r})") from None
    if algo not in ALGOS:
        raise ValueError(f"--model: {config_file} records algo {algo!r}, not one of {', '.join(ALGOS)}")
    if not isinstance(record["hyperparams"], dict):
        raise ValueError(f"--model: {config_file} records hyperparams that are not a mapping")
    # The config is data: its wrappers are registry names (checked here, before anything is loaded).
    hyperparams = Hyperparams.from_block(_raw_block(record), f"--model: {config_file}: hyperparameters")
    # SB3 model files are pickles: loading one runs the code it holds. Load only runs you made or trust.
    model = load_part(model_path, lambda: algorithm(algo).load_class().load(model_path, device="cpu"))
    return {
        "model": model,
        "run_dir": run_dir,
        "record": record,
        "normalizer": _normalizer_beside(model_path),
        "hyperparams": hyperparams,
    }


def evaluate_model(
    model_path: str | Path,
    episodes: int = 10,
    seed: int = 0,
    env_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    record_trajectory: bool = False,
) -> Evaluation:
    """Evaluate a saved agent (deterministic actions) on its training env, or on ``env_id``/``env_kwargs``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = load_run(model_path)
    record = run["record"]
    env_id = env_id or record["config"]["env_id"]
    kwargs = dict(record["env_kwargs"]) if env_kwargs is None else dict(env_kwargs)
    env = check_env(env_id, kwargs)
    for wrapper, wrapper_kwargs in run["hyperparams"].env_wrappers:
        env = wrapper(env, **wrapper_kwargs)
    _check_spaces(run["model"], env, record["config"]["env_id"], env_id)
    normalize = None
    if run["normalizer"] is not None:
        statistics = DummyVecEnv([lambda: gym.make(env_id, **kwargs)])
        normalizer = load_part(run["normalizer"], lambda: VecNormalize.load(str(run["normalizer"]), statistics))
        normalizer.training = False
        normalize = normalizer.normalize_obs
    records = run_episodes(
        run["model"],
        env,
        episodes,
        seed=seed,
        normalize_observation=normalize,
        record_actions=record_trajectory,
        record_states=record_trajectory,
    )
    scored, summary = _scored(records)
    extra = {"model": str(model_path), "algo": record["config"]["algo"], "train_seed": record["config"]["seed"]}
    return Evaluation(f"{record['config']['algo']} ({Path(model_path).name})", env_id, kwargs, scored, summary, extra)


def _check_spaces(model: Any, env: gym.Env, trained_on: str, env_id: str) -> None:
    """The model's observation and action spaces are those of ``env`` (else SB3 asserts deep inside)."""
    for name in ("observation_space", "action_space"):
        theirs, ours = getattr(model, name), getattr(env, name)
        if getattr(theirs, "shape", None) != getattr(ours, "shape", None) or type(theirs) is not type(ours):
            raise ValueError(
                f"--env: the model was trained on {trained_on}, whose {name.replace('_', ' ')} {theirs} differs from "
                f"{ours} of {env_id}; evaluate it on an env with the same spaces"
            )


def _raw_block(record: dict[str, Any]) -> dict[str, Any]:
    """The hyperparameter block as recorded in config.json (only what builds the env matters here)."""
    block = dict(record["hyperparams"])
    # Only the env wrappers are needed to rebuild the evaluation env; model settings may be reprs.
    return {"n_timesteps": 1, "env_wrapper": block.get("env_wrapper")}


def validation_summary(records: list[EpisodeRecord], scorer: Scorer) -> dict[str, float]:
    """Success rate, mean time and return, and median score (by ``scorer``) of a policy's validation episodes.

    The validation episodes of a training run are the ones that choose its best model.
    """
    summary = {
        "success_rate": float(np.mean([r.success for r in records])),
        "time": float(np.mean([r.time for r in records])),
        "return": float(np.mean([r.episode_return for r in records])),
    }
    scores = scorer(records)
    summary["score"] = float(np.median([s["score"] for s in scores]))
    return summary
