"""The shipped policy at work: its normaliser, network and action rule on NumPy, behind SB3's ``predict``."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

import envs  # noqa: F401  (registers the ids)
from agents.shipping.files import ACTIVATIONS, POLICY_JSON, Array
from envs.wrappers import WRAPPERS


class ShippedPolicy:
    """A shipped agent: its actor and observation normaliser on NumPy, with stable-baselines3's ``predict``.

    Built by :func:`load`; the attributes are read-only data from ``policy.json`` and ``policy.npz``.

    Attributes
    ----------
    algorithm : str
        The algorithm that trained it (a key of :data:`ACTORS`).
    observation_space, action_space : gymnasium.spaces.Space
        The spaces of the env it acts on (with its wrappers).
    env_id : str or None
        The env it was trained on; ``env_kwargs`` its arguments.
    wrappers : list of dict
        ``{"name", "kwargs"}`` of its wrappers, outermost last (registry names).
    decision_period : int
        Env steps per decision.
    metadata : dict
        Free-form data recorded at export (seed, budget, checkpoint ...).
    path : Path
        The folder it was loaded from.
    """

    def __init__(self, path: Path, config: dict[str, Any], arrays: dict[str, np.ndarray], spaces: tuple[Any, Any]) -> None:
        """Use :func:`load`."""
        self.path = path
        self.config = config
        self.algorithm: str = config["algorithm"]
        self.observation_space, self.action_space = spaces
        self.env_id: str | None = config["env_id"]
        self.env_kwargs: dict[str, Any] = config["env_kwargs"]
        self.wrappers: list[dict[str, Any]] = config["wrappers"]
        self.decision_period: int = config["decision_period"]
        self.metadata: dict[str, Any] = config["metadata"]
        self._layers: list[dict[str, Any]] = config["layers"]
        self._arrays = arrays
        # the float64 weights, converted once (the same arrays, in the same layout, that each call converted)
        self._weights = {
            k: arrays[f"layers.{k}.weight"].astype(np.float64)
            for k, layer in enumerate(self._layers)
            if layer["type"] == "linear"
        }
        self._output: str = config["output"]
        self._normalizer: dict[str, Any] | None = config["normalizer"]
        if self._output != "argmax":
            self._low = np.asarray(self.action_space.low, dtype=np.float64)
            self._high = np.asarray(self.action_space.high, dtype=np.float64)
            self._bounds = (self._low.reshape(-1), self._high.reshape(-1), (self._high - self._low).reshape(-1))
        self._norm, self._steps = self._compile()
        self._size = int(np.prod(self.observation_space.shape))

    def _compile(self) -> tuple[tuple[Any, ...] | None, tuple[tuple[str, Any, Any], ...]]:
        """What one call computes, prepared once: the normaliser's mean and scale, each layer's arrays and function.

        The same NumPy operations on the same arrays as :meth:`normalize_observation` and :meth:`_network` perform
        (``tests/test_shipping.py`` checks the actions bit for bit), without their per-call look-ups: a deployed
        controller's cost per decision is the arithmetic, not the bookkeeping (issue 28's cost goal).
        """
        normalizer = self._normalizer
        if normalizer is not None and normalizer["norm_obs"]:
            mean = self._arrays["obs_rms.mean"]
            scale = np.sqrt(self._arrays["obs_rms.var"] + normalizer["epsilon"])
            clip = float(normalizer["clip_obs"])
            norm: tuple[Any, ...] | None = (mean, scale, -clip, clip)
        else:
            norm = None
        steps: list[tuple[str, Any, Any]] = []
        for k, layer in enumerate(self._layers):
            if layer["type"] == "linear":
                steps.append(("linear", self._weights[k].T, self._arrays[f"layers.{k}.bias"] if layer["bias"] else None))
            elif layer["type"] == "activation":
                parameters, function = ACTIVATIONS[layer["name"]]
                steps.append(("activation", function, {name: layer[name] for name in parameters}))
            else:
                steps.append(("other", k, layer))
        return norm, tuple(steps)

    def normalize_observation(self, observation: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """``observation`` as the network sees it: ``VecNormalize.normalize_obs`` (if the run normalised), as float32.

        ``observation`` is one observation or a batch of them; the result has its shape.
        """
        x = np.asarray(observation, dtype=np.float64)
        if self._norm is not None:
            mean, scale, low, high = self._norm
            x = np.minimum(np.maximum((x.reshape((-1, self._size)) - mean) / scale, low), high).reshape(x.shape)
        return x.astype(np.float32)

    def _network(self, x: Array) -> Array:
        arrays = self._arrays
        for kind, first, second in self._steps:
            if kind == "linear":
                x = x @ first
                if second is not None:
                    x = x + second
                continue
            if kind == "activation":
                x = first(x, **second)
                continue
            k, layer = first, second  # batch_renorm in evaluation mode: the running statistics
            x = (x - arrays[f"layers.{k}.ra_mean"]) / np.sqrt(arrays[f"layers.{k}.ra_var"].astype(np.float64) + layer["eps"])
            if layer["affine"]:
                x = arrays[f"layers.{k}.scale"] * x + arrays[f"layers.{k}.bias"]
        return x

    def predict(
        self,
        observation: npt.ArrayLike,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The deterministic action for ``observation`` (one, or a batch along the first axis), as SB3's ``predict``.

        Parameters
        ----------
        observation
            A raw observation of the env (not normalised: the shipped normaliser is applied here),
            of the observation space's shape, or a batch of them.
        state, episode_start
            Unused (the policy has no memory); ``state`` is returned as given, as SB3 does.
        deterministic
            Must be ``True``: a shipped policy holds the deterministic action only.

        Returns
        -------
        action : numpy.ndarray
            Of the action space's shape and dtype (``int64`` choices for a ``Discrete`` space), with
            a leading batch axis when ``observation`` had one.
        state
            ``state``.
        """
        if not deterministic:
            raise ValueError("deterministic: a shipped policy acts deterministically only; pass deterministic=True")
        obs, vectorized = self._checked_observation(observation)
        batch = obs.reshape((-1, *self.observation_space.shape))
        y = self._network(self.normalize_observation(batch).astype(np.float64).reshape((batch.shape[0], -1)))
        action = self._action(y)
        if not vectorized:
            action = action.squeeze(axis=0)
        return action, state

    def _checked_observation(self, observation: npt.ArrayLike) -> tuple[np.ndarray, bool]:
        """``observation`` as an array, and whether it is a batch; ``ValueError`` unless of the space's shape, finite, real."""
        if isinstance(observation, dict | tuple):
            raise ValueError(
                f"observation: an array of shape {self.observation_space.shape} or a batch of them, "
                f"not a {type(observation).__name__}"
            )
        obs = np.asarray(observation)
        shape = self.observation_space.shape
        if obs.shape == shape:
            vectorized = False
        elif obs.shape[1:] == shape:
            vectorized = True
        else:
            raise ValueError(f"observation: shape {obs.shape} is neither {shape} nor (batch, {', '.join(map(str, shape))})")
        if obs.dtype.kind not in "iuf" or not np.isfinite(obs).all():  # integers and reals; not bool, complex, objects
            raise ValueError("observation: must hold finite real numbers")
        return obs, vectorized

    def _action(self, y: Array) -> np.ndarray:
        """The batch of actions the network's outputs ``y`` (batch, outputs) stand for, by the shipped action rule."""
        if self._output == "argmax":
            return np.argmax(y, axis=1).astype(np.int64)
        low, high, span = self._bounds
        if self._output == "tanh_scale":
            y = low + 0.5 * (np.tanh(y) + 1.0) * span
        else:
            y = np.minimum(np.maximum(y, low), high)
        return y.astype(self.action_space.dtype).reshape((-1, *self.action_space.shape))

    def make_env(self, env_id: str | None = None, env_kwargs: Mapping[str, Any] | None = None) -> Any:
        """The env this policy acts on: ``gym.make(env_id, **env_kwargs)`` with the shipped wrappers around it.

        ``env_id`` / ``env_kwargs`` default to the shipped ones. The wrappers are looked up by name in
        ``envs.wrappers.WRAPPERS`` (nothing is imported by name).
        """
        env_id = env_id or self.env_id
        if env_id is None:
            raise ValueError(f"env_id: {self.path / POLICY_JSON} records no env; pass env_id")
        return wrapped_env(env_id, self.env_kwargs if env_kwargs is None else env_kwargs, self.wrappers)


def wrapped_env(env_id: str, env_kwargs: Mapping[str, Any] | None, wrappers: list[dict[str, Any]]) -> gym.Env:
    """``gym.make(env_id, **env_kwargs)`` inside the shipped ``wrappers`` (``{"name", "kwargs"}``, outermost last)."""
    env = gym.make(env_id, **dict(env_kwargs or {}))
    for wrapper in wrappers:
        env = WRAPPERS[wrapper["name"]](env, **wrapper["kwargs"])
    return env
