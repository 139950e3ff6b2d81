"""The actor of a live stable-baselines3 / sb3-contrib model, read as the layers and arrays of the shipped format.

torch and stable-baselines3 are imported inside the functions that read a model: the rest of
:mod:`agents.shipping` (loading and acting) must run where they are not installed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from agents.algorithms import ALGORITHMS
from agents.shipping.files import ACTIVATIONS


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
    for cls in type(model).__mro__:
        for spec in ALGORITHMS.values():
            if cls.__name__ == spec.class_name and cls.__module__.split(".")[0] == spec.module:
                return spec.name
    raise ValueError(f"model: {type(model).__name__} is none of the algorithms {', '.join(ALGORITHMS)}")


def read_actor(model: Any) -> tuple[str, list[dict[str, Any]], str, dict[str, np.ndarray]]:
    """``model``'s algorithm name, its actor's JSON layers, output rule and arrays; ``ValueError`` if it cannot be shipped."""
    algorithm = _algorithm_name(model)
    arrays: dict[str, np.ndarray] = {}
    layers, output = ACTORS[algorithm](model, arrays)
    for name, array in arrays.items():
        if not np.all(np.isfinite(array)):
            raise ValueError(f"model: array {name} of the actor is not finite (a diverged model cannot be shipped)")
    return algorithm, layers, output, arrays
