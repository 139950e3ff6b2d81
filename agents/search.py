r"""A local search on the output layer of a trained policy, on its own deterministic validation episodes.

Pure RL: it uses the env's episodes and the run's own validation score, never the optimum. Why it
exists (``docs/tuning.md``, on the noise of an on-policy algorithm): the algorithm the search knows
(:data:`SEARCH_ALGORITHM`) maximises the return of its *stochastic* policy, and where the exact
optimum is the slower strategy under its exploration noise it settles on another one, though it is
scored by its deterministic policy. Perturbing the parameters instead of the actions, and keeping a
perturbation only when the deterministic episodes score better, optimises what the score measures.

The search is a hill climb on the last linear layer of the actor (``policy.action_net``: the Gaussian
mean of a continuous action, the logits of a discrete one) with the rest of the network fixed: each
round draws ``candidates`` perturbations :math:`\theta + \sigma s \varepsilon` (:math:`s` the RMS of the
layer's parameters, :math:`\varepsilon \sim N(0, I)`), scores each on the run's validation episodes,
and moves to the best if it beats the current score. It runs in the share ``share`` of the run's
wall-clock budget that RL leaves it (:attr:`agents.train.TrainConfig.search`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from agents.algorithms import ALGORITHMS
from agents.checkpoint import load_part
from agents.rollout import run_episodes

Normalize = Callable[[np.ndarray], np.ndarray]
"""An observation normalisation (a frozen ``VecNormalize.normalize_obs``)."""

SEARCH_ALGORITHM = next(spec.name for spec in ALGORITHMS.values() if spec.output_layer_search)
"""The algorithm whose policy the search knows (an actor-critic policy with a linear ``action_net``), from the table."""

SEARCH_DEFAULTS: dict[str, Any] = {"share": 0.2, "sigma": 0.3, "candidates": 32}
"""``share``: the fraction of the wall-clock budget for the search; ``sigma``: the perturbation's size
relative to the layer's RMS; ``candidates``: perturbations per round."""


def check_search(settings: Any) -> dict[str, Any]:
    """The search settings with their defaults, validated (a ``ValueError`` naming the setting otherwise)."""
    if not isinstance(settings, dict):
        raise ValueError(f"search must be a dict of settings ({', '.join(SEARCH_DEFAULTS)}), got {settings!r}")
    unknown = sorted(set(settings) - set(SEARCH_DEFAULTS))
    if unknown:
        raise ValueError(f"search: unknown setting {', '.join(unknown)} (known: {', '.join(SEARCH_DEFAULTS)})")
    merged = {**SEARCH_DEFAULTS, **settings}
    share, sigma, candidates = merged["share"], merged["sigma"], merged["candidates"]
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0.0 < share < 1.0:
        raise ValueError(f"search share must lie in the open interval (0, 1) (a fraction of the budget), got {share!r}")
    if isinstance(sigma, bool) or not isinstance(sigma, int | float) or not (math.isfinite(sigma) and sigma > 0.0):
        raise ValueError(f"search sigma must be a finite number > 0 (relative to the layer's RMS), got {sigma!r}")
    if isinstance(candidates, bool) or not isinstance(candidates, int) or candidates < 1:
        raise ValueError(f"search candidates must be an integer >= 1, got {candidates!r}")
    return {"share": float(share), "sigma": float(sigma), "candidates": int(candidates)}


class _LayerPolicy:
    """The policy with another output layer, deterministic, with SB3's ``predict`` interface."""

    def __init__(self, policy: Any, action_space: gym.Space, weight: Any, bias: Any) -> None:
        self.policy, self.space, self.weight, self.bias = policy, action_space, weight, bias

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        policy = self.policy
        obs = torch.as_tensor(np.asarray(observation, dtype=np.float32)).reshape(1, -1)
        with torch.no_grad():
            latent = policy.mlp_extractor.forward_actor(policy.extract_features(obs, policy.pi_features_extractor))
            out = (latent @ self.weight.T + self.bias)[0].numpy()
        if isinstance(self.space, gym.spaces.Discrete):
            return np.array(int(np.argmax(out))), state
        return np.clip(out, self.space.low, self.space.high).astype(self.space.dtype), state


def output_layer(model: Any) -> Any:
    """The actor's output layer of ``model`` (``policy.action_net``); a ``ValueError`` for other policies."""
    policy = getattr(model, "policy", None)
    layer = getattr(policy, "action_net", None)
    if not isinstance(policy, ActorCriticPolicy) or not isinstance(layer, torch.nn.Linear) or policy.use_sde:
        title = ALGORITHMS[SEARCH_ALGORITHM].title
        raise ValueError(
            f"the output-layer search needs {title}'s actor-critic policy with a linear output layer and no gSDE, "
            f"got {type(policy).__name__}"
        )
    return layer


def search_output_layer(
    model: Any,
    score: Callable[[Any], float],
    seconds: float,
    settings: dict[str, Any],
    rng: np.random.Generator,
) -> dict[str, Any]:
    """Hill-climb ``model``'s output layer for ``seconds``; the layer is left at the best found.

    ``score(policy)`` scores a deterministic policy (``predict``) on the validation episodes. Returns
    the report: the score before and after, the candidates scored, the rounds, the improvements
    ``[(candidates so far, score), ...]`` and the seconds spent.
    """
    settings = check_search(settings)
    layer = output_layer(model)
    space = model.action_space
    if not isinstance(space, gym.spaces.Box | gym.spaces.Discrete):
        raise ValueError(f"the output-layer search needs a Box or Discrete action space, got {space!r}")
    started = time.perf_counter()
    shape, split = layer.weight.shape, layer.weight.numel()
    with torch.no_grad():
        theta = torch.cat([layer.weight.detach().flatten(), layer.bias.detach()]).clone()

    def policy_of(vector: Any) -> _LayerPolicy:
        return _LayerPolicy(model.policy, space, vector[:split].reshape(shape), vector[split:])

    best = float(score(policy_of(theta)))
    before, scored, rounds, improvements = best, 1, 0, []
    scale = float(theta.pow(2).mean().sqrt()) or 1.0
    step = settings["sigma"] * scale
    while time.perf_counter() - started < seconds:
        noise = torch.as_tensor(rng.standard_normal((settings["candidates"], theta.numel())), dtype=theta.dtype)
        round_best, round_vector = -math.inf, None
        for row in noise:
            if time.perf_counter() - started >= seconds:
                break
            candidate = theta + step * row
            value = float(score(policy_of(candidate)))
            scored += 1
            if value > round_best:
                round_best, round_vector = value, candidate
        rounds += 1
        if round_vector is not None and round_best > best:
            best, theta = round_best, round_vector
            improvements.append((scored, best))
    with torch.no_grad():
        layer.weight.copy_(theta[:split].reshape(shape))
        layer.bias.copy_(theta[split:])
    return {
        "score_before": before,
        "score": best,
        "candidates": scored,
        "rounds": rounds,
        "improvements": improvements,
        "seconds": time.perf_counter() - started,
        "settings": settings,
    }


def validation_scorer(
    env: gym.Env,
    episodes: int,
    seed: int,
    normalize: Normalize | None,
    scorer: Callable[[Sequence[Any]], list[dict[str, Any]]],
) -> Callable[[Any], float]:
    """``score(policy)``: the median score of ``policy``'s deterministic episodes of ``env`` (seeds ``seed, ...``)."""

    def score(policy: Any) -> float:
        records = run_episodes(policy, env, episodes, seed=seed, normalize_observation=normalize)
        return float(np.median([entry["score"] for entry in scorer(records)]))

    return score


def load_best_model(
    run_dir: Path, algorithm: type, device: str, make_env: Callable[[], gym.Env]
) -> tuple[Any, Normalize | None]:
    """The run's best model (``best_model.zip``) and its frozen observation normalisation (``best_vecnormalize.pkl``).

    ``make_env`` makes one plain env that holds the statistics. The search starts from these, after RL.
    """
    best_path, statistics_path = run_dir / "best_model.zip", run_dir / "best_vecnormalize.pkl"
    model = load_part(best_path, lambda: algorithm.load(best_path, device=device))
    if not statistics_path.exists():
        return model, None
    holder = DummyVecEnv([make_env])
    normalizer = load_part(statistics_path, lambda: VecNormalize.load(str(statistics_path), holder))
    normalizer.training = False
    return model, normalizer.normalize_obs
