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
from agents.checkpoint import load_part, normalizer_file
from agents.checks import check_env
from agents.episode_sets import HELD_OUT_EPISODES, HELD_OUT_SEED, VALIDATION_SEED  # noqa: F401 (re-exported)
from agents.hyperparams import ALGOS, Hyperparams, parse_zoo_expression
from agents.reference import make_policy
from agents.rollout import EpisodeRecord, run_episodes
from agents.scoring import score_episodes, summarize_episodes
from agents.shipping import POLICY_JSON, POLICY_NPZ, ShippedPolicy
from agents.shipping import load as load_policy
from envs.wrappers import wrappers_from_spec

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
    records: list[EpisodeRecord] = field(default_factory=list, repr=False, compare=False)
    """The episodes as played (not in :meth:`as_dict`): what ``episodes`` was made of, with ``scores``."""
    scores: list[dict[str, Any]] = field(default_factory=list, repr=False, compare=False)
    """Each episode's scores, as :func:`agents.scoring.score_episodes` gave them (merged into ``episodes``)."""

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


def _scored(records: list[EpisodeRecord]) -> tuple[list[dict[str, Any]], dict[str, float], dict[str, Any]]:
    """The episodes' JSON entries (each record with its scores), their summary, and the records and scores themselves."""
    scores = score_episodes(records)
    episodes = [{**record.as_dict(), **score} for record, score in zip(records, scores, strict=True)]
    return episodes, summarize_episodes(records, scores), {"records": records, "scores": scores}


def evaluate_named_policy(
    name: str,
    env_id: str,
    env_kwargs: dict[str, Any] | None = None,
    episodes: int = 1,
    seed: int = 0,
    record_trajectory: bool = False,
    reset_options: dict[str, Any] | None = None,
) -> Evaluation:
    """Evaluate a reference or baseline policy (see :mod:`agents.reference`); ``reset_options`` go to every reset."""
    env_kwargs = dict(env_kwargs or {})
    env = check_env(env_id, env_kwargs)
    policy = make_policy(name, env)
    trajectory = {"record_actions": record_trajectory, "record_states": record_trajectory}
    records = run_episodes(policy, env, episodes, seed=seed, reset_options=reset_options, **trajectory)
    scored, summary, played = _scored(records)
    return Evaluation(name, env_id, env_kwargs, scored, summary, **played)


def _normalizer_beside(model_path: Path, normalizes: bool) -> Path | None:
    """The observation statistics saved beside ``model_path`` (``None`` for a run that does not normalise them).

    A run that normalises its observations but whose statistics are not beside the model is a ``ValueError``: the
    policy would be fed raw observations and score nothing, silently.
    """
    candidate = model_path.parent / normalizer_file(model_path.name)
    if candidate.exists():
        return candidate
    if normalizes:
        raise ValueError(
            f"--model: {model_path} was trained with normalised observations, but its statistics "
            f"{candidate.name} are not beside it"
        )
    return None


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
    normalizes = _normalizes_observations(record["hyperparams"].get("normalize", False), f"--model: {config_file}")
    return {
        "model": model,
        "run_dir": run_dir,
        "record": record,
        "normalizer": _normalizer_beside(model_path, normalizes),
        "hyperparams": hyperparams,
    }


def evaluate_model(
    model_path: str | Path,
    episodes: int = 10,
    seed: int = 0,
    env_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    record_trajectory: bool = False,
    reset_options: dict[str, Any] | None = None,
) -> Evaluation:
    """Evaluate a saved agent (deterministic actions) on its training env, or on ``env_id``/``env_kwargs``.

    ``model_path`` is a ``.zip`` model file in a run folder (a pickle: see :func:`load_run`) or a
    shipped agent's folder (``policy.json`` and ``policy.npz``, data: see :func:`load_shipped`).
    Both are scored by the same code: the env is built with :func:`agents.checks.check_env`, the
    recorded wrappers (registry names) go around it, and the episodes are run and scored alike.
    """
    if Path(model_path).is_dir():
        return evaluate_shipped(model_path, episodes, seed, env_id, env_kwargs, record_trajectory, reset_options)
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = load_run(model_path)
    record = run["record"]
    env_id = env_id or record["config"]["env_id"]
    kwargs = dict(record["env_kwargs"]) if env_kwargs is None else dict(env_kwargs)
    env = _agent_env(run["model"], env_id, kwargs, run["hyperparams"].env_wrappers, record["config"]["env_id"])
    normalize = None
    if run["normalizer"] is not None:
        # another wrapped env (a wrapper may change the observation's shape), not the one the episodes run in
        statistics = DummyVecEnv(
            [lambda: _agent_env(run["model"], env_id, kwargs, run["hyperparams"].env_wrappers, record["config"]["env_id"])]
        )
        normalizer = load_part(run["normalizer"], lambda: VecNormalize.load(str(run["normalizer"]), statistics))
        normalizer.training = False
        normalize = normalizer.normalize_obs
    algo, train_seed = record["config"]["algo"], record["config"]["seed"]
    agent = (run["model"], normalize, algo, train_seed)
    return _evaluate_agent(agent, model_path, env, env_id, kwargs, episodes, seed, record_trajectory, reset_options)


def load_shipped(folder: str | Path) -> ShippedPolicy:
    """The shipped agent in ``folder``, read as data (no pickle); ``ValueError`` naming ``--model`` and the file/key."""
    folder = Path(folder)
    if not (folder / POLICY_JSON).is_file():
        raise ValueError(
            f"--model: {folder} is not a shipped agent (no {POLICY_JSON} in it; a shipped agent's folder holds "
            f"{POLICY_JSON} and {POLICY_NPZ}, written by agents.shipping.export_run)"
        )
    try:
        return load_policy(folder)
    except ValueError as error:
        raise ValueError("--model: " + " ".join(str(error).splitlines())) from None


def evaluate_shipped(
    folder: str | Path,
    episodes: int = 10,
    seed: int = 0,
    env_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    record_trajectory: bool = False,
    reset_options: dict[str, Any] | None = None,
    weights: str = "float32",
) -> Evaluation:
    """Evaluate a shipped agent (:mod:`agents.shipping`) as :func:`evaluate_model` does a ``.zip`` model.

    The env is the recorded one (``env_id``, ``env_kwargs``) unless given; the recorded wrappers are
    looked up by registry name. The shipped policy applies its own observation normaliser. ``weights``: the
    policy as stored (``"float32"``), or with its weight matrices rounded to ``"float16"`` or ``"int8"``
    (:func:`agents.shipping.precision.with_weights`: another policy, for ``ejgym diagnose weights``).
    """
    policy = load_shipped(folder)
    if weights != "float32":
        from agents.shipping.precision import with_weights

        policy = with_weights(policy, weights)
    if env_id is None and policy.env_id is None:
        raise ValueError(f"--env: {Path(folder) / POLICY_JSON} records no env id; give --env")
    env_id = env_id or policy.env_id
    kwargs = dict(policy.env_kwargs) if env_kwargs is None else dict(env_kwargs)
    where = f"--model: {Path(folder) / POLICY_JSON}: wrappers"
    wrappers = wrappers_from_spec([{w["name"]: w["kwargs"]} for w in policy.wrappers], where)
    env = _agent_env(policy, env_id, kwargs, wrappers, policy.env_id or env_id)
    train_seed = policy.metadata.get("seed")
    if isinstance(train_seed, bool) or not isinstance(train_seed, int):
        train_seed = None  # free-form metadata: echoed only when it is a seed
    agent = (policy, None, policy.algorithm, train_seed)
    return _evaluate_agent(agent, folder, env, env_id, kwargs, episodes, seed, record_trajectory, reset_options)


def _agent_env(
    model: Any, env_id: str, kwargs: dict[str, Any], wrappers: list[tuple[Callable[..., Any], dict[str, Any]]], trained_on: str
) -> gym.Env:
    """The checked env ``env_id(**kwargs)`` inside ``wrappers`` (outermost last), with the spaces of ``model``."""
    env = check_env(env_id, kwargs)
    for wrapper, wrapper_kwargs in wrappers:
        env = wrapper(env, **wrapper_kwargs)
    _check_spaces(model, env, trained_on, env_id)
    return env


def _evaluate_agent(
    agent: tuple[Any, Callable[[np.ndarray], np.ndarray] | None, str, int | None],
    model_path: str | Path,
    env: gym.Env,
    env_id: str,
    kwargs: dict[str, Any],
    episodes: int,
    seed: int,
    record_trajectory: bool,
    reset_options: dict[str, Any] | None = None,
) -> Evaluation:
    """Run and score the episodes of ``agent`` (policy, observation normaliser or None, algo, training seed)."""
    policy, normalize, algo, train_seed = agent
    records = run_episodes(
        policy,
        env,
        episodes,
        seed=seed,
        normalize_observation=normalize,
        record_actions=record_trajectory,
        record_states=record_trajectory,
        reset_options=reset_options,
    )
    scored, summary, played = _scored(records)
    extra = {"model": str(model_path), "algo": algo, "train_seed": train_seed}
    return Evaluation(f"{algo} ({Path(model_path).name})", env_id, kwargs, scored, summary, extra, **played)


def _check_spaces(model: Any, env: gym.Env, trained_on: str, env_id: str) -> None:
    """The model's observation and action spaces are those of ``env`` (else SB3 asserts deep inside)."""
    for name in ("observation_space", "action_space"):
        theirs, ours = getattr(model, name), getattr(env, name)
        if getattr(theirs, "shape", None) != getattr(ours, "shape", None) or type(theirs) is not type(ours):
            raise ValueError(
                f"--env: the model was trained on {trained_on}, whose {name.replace('_', ' ')} {theirs} differs from "
                f"{ours} of {env_id}; evaluate it on an env with the same spaces"
            )


def _normalizes_observations(recorded: Any, where: str) -> bool:
    """Whether a recorded ``normalize`` setting (a literal or ``dict(...)``, parsed as data) normalises observations."""
    value = parse_zoo_expression(recorded, "normalize", where)
    if isinstance(value, dict):
        return bool(value.get("norm_obs", True))
    return value is True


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
