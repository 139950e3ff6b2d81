"""Checks of user input before anything is built or written: env ids, env arguments, hyperparameters.

Each check raises ``ValueError`` naming the argument and what is admissible, so that ``ejgym``
prints one line instead of a traceback from deep inside Gymnasium or stable-baselines3, and so that
a run folder is created only once its settings are known to work.
"""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from torch import nn, optim

import envs  # registers the ids; ENV_IDS lists them


def _integer(low: int) -> Callable[[Any], bool]:
    return lambda value: isinstance(value, int) and not isinstance(value, bool) and value >= low


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _number(low: float, high: float = math.inf, low_open: bool = False, high_open: bool = False) -> Callable[[Any], bool]:
    def inside(value: Any) -> bool:
        if not _finite(value):
            return False
        above = value > low if low_open else value >= low
        below = value < high if high_open else value <= high
        return above and below

    return inside


def _flag(value: Any) -> bool:
    return isinstance(value, bool)


def _auto_entropy(value: Any) -> bool:
    """``'auto'`` or ``'auto_X'`` with ``X`` a finite number > 0 (SB3's learned entropy coefficient, X its start)."""
    if value == "auto":
        return True
    if not isinstance(value, str) or not value.startswith("auto_"):
        return False
    try:
        start = float(value[len("auto_") :])
    except ValueError:
        return False
    return math.isfinite(start) and start > 0


def _train_freq(value: Any) -> bool:
    if _integer(1)(value):
        return True
    return isinstance(value, tuple | list) and len(value) == 2 and _integer(1)(value[0]) and value[1] in ("step", "episode")


_POSITIVE = _number(0, low_open=True)
_SCHEDULE = "a finite number > 0 or a linear schedule lin_X with X a finite number > 0"

# Every hyperparameter of the algorithms of agents.algorithms (SB3's and sb3-contrib's classes) that a block can
# set, with the test of its value and the admissible range in words. Callables (the zoo's lin_X schedules, checked when
# they are parsed: agents.hyperparams) pass.
_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "policy": (lambda value: isinstance(value, str), "a policy name (MlpPolicy)"),
    "learning_rate": (_POSITIVE, _SCHEDULE),
    "clip_range": (_POSITIVE, _SCHEDULE),
    "clip_range_vf": (lambda value: value is None or _POSITIVE(value), f"null (none), {_SCHEDULE}"),
    "n_steps": (_integer(1), "an integer >= 1"),
    "batch_size": (_integer(1), "an integer >= 1"),
    "n_epochs": (_integer(1), "an integer >= 1"),
    "buffer_size": (_integer(1), "an integer >= 1"),
    "learning_starts": (_integer(0), "an integer >= 0"),
    "gradient_steps": (
        lambda value: _integer(1)(value) or (_integer(-1)(value) and value == -1),
        "an integer >= 1, or -1 (as many as env steps collected)",
    ),
    "train_freq": (_train_freq, "an integer >= 1 or [N, 'step' or 'episode'] with N >= 1"),
    "target_update_interval": (_integer(1), "an integer >= 1"),
    "policy_delay": (_integer(1), "an integer >= 1"),
    "stats_window_size": (_integer(1), "an integer >= 1"),
    "sde_sample_freq": (_integer(-1), "an integer >= -1 (-1: only at the start of each rollout)"),
    "gamma": (_number(0, 1, low_open=True), "a number in (0, 1]"),
    "gae_lambda": (_number(0, 1), "a number in [0, 1]"),
    "tau": (_number(0, 1, low_open=True), "a number in (0, 1]"),
    "vf_coef": (_number(0), "a finite number >= 0"),
    "max_grad_norm": (_POSITIVE, "a finite number > 0"),
    "target_kl": (lambda value: value is None or _POSITIVE(value), "null (none) or a finite number > 0"),
    "target_entropy": (lambda value: value == "auto" or _finite(value), "'auto' or a finite number"),
    "normalize_advantage": (_flag, "true or false"),
    "use_sde": (_flag, "true or false"),
    "use_sde_at_warmup": (_flag, "true or false"),
    "optimize_memory_usage": (_flag, "true or false"),
    "replay_buffer_kwargs": (lambda value: value is None or isinstance(value, dict), "dict(...) of the buffer's settings"),
    "rollout_buffer_kwargs": (lambda value: value is None or isinstance(value, dict), "dict(...) of the buffer's settings"),
}
_ENT_COEF_ON_POLICY = (_number(0), "a finite number >= 0")
_ENT_COEF_OFF_POLICY = (
    lambda value: _auto_entropy(value) or _number(0)(value),
    "'auto', 'auto_X' with X a finite number > 0, or a finite number >= 0",
)
_CODE = ("rollout_buffer_class", "replay_buffer_class", "action_noise")
"""Arguments whose values are code (a class, an object): never from a file or a flag."""

# policy_kwargs of SB3's and sb3-contrib's policies (ActorCriticPolicy, the off-policy algorithms' actor-critics)
_POLICY_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "n_critics": (_integer(1), "an integer >= 1"),
    "n_quantiles": (_integer(1), "an integer >= 1"),
    "log_std_init": (_finite, "a finite number"),
    "clip_mean": (_POSITIVE, "a finite number > 0"),
    "batch_norm_momentum": (_number(0, 1, low_open=True), "a number in (0, 1]"),
    "batch_norm_eps": (_POSITIVE, "a finite number > 0"),
    "renorm_warmup_steps": (_integer(0), "an integer >= 0"),
    "optimizer_kwargs": (lambda value: value is None or isinstance(value, dict), "dict(...) of the optimizer's settings"),
    **{
        name: (_flag, "true or false")
        for name in (
            "ortho_init",
            "use_sde",
            "full_std",
            "use_expln",
            "squash_output",
            "share_features_extractor",
            "normalize_images",
            "batch_norm",
        )
    },
}
_NET_ARCH = "a list of integers >= 1 (or dict(pi=[...], vf=[...]) / dict(pi=[...], qf=[...]) of such lists)"

NORMALIZE_SETTINGS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "training": (_flag, "true or false"),
    "norm_obs": (_flag, "true or false"),
    "norm_reward": (_flag, "true or false"),
    "clip_obs": (_POSITIVE, "a finite number > 0"),
    "clip_reward": (_POSITIVE, "a finite number > 0"),
    "gamma": (_number(0, 1, low_open=True), "a number in (0, 1]"),
    "epsilon": (_POSITIVE, "a finite number > 0"),
    "norm_obs_keys": (
        lambda value: value is None or (isinstance(value, list) and all(isinstance(key, str) for key in value)),
        "null (none) or a list of observation keys",
    ),
}
"""The settings of stable-baselines3's ``VecNormalize`` (a block's ``normalize``) and their ranges."""


def registered_env(env_id: str, flag: str = "--env") -> gym.envs.registration.EnvSpec:
    """The spec of a registered id; ``ValueError`` listing the ids of this package otherwise."""
    if not isinstance(env_id, str) or env_id not in gym.registry:
        ours = sorted(envs.ENV_IDS)
        raise ValueError(f"{flag} must be a registered env id, one of {', '.join(ours)}; got {env_id!r}")
    return gym.spec(env_id)


def env_parameters(env_id: str) -> list[str] | None:
    """Names of the keyword arguments the env's constructor takes (``None``: it takes any)."""
    spec = registered_env(env_id)
    entry = spec.entry_point
    creator = gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
    signature = inspect.signature(creator)
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature.parameters.values()):
        return None
    positional = inspect.Parameter.VAR_POSITIONAL
    return [name for name, p in signature.parameters.items() if name != "self" and p.kind is not positional]


def check_env(env_id: str, env_kwargs: dict[str, Any] | None = None, flag: str = "--env") -> gym.Env:
    """Build ``gym.make(env_id, **env_kwargs)``, turning unknown ids and arguments into one-line errors."""
    registered_env(env_id, flag)
    env_kwargs = dict(env_kwargs or {})
    names = env_parameters(env_id)
    if names is not None:
        unknown = sorted(set(env_kwargs) - set(names))
        if unknown:
            raise ValueError(
                f"--env-kwargs: {env_id} takes no argument {', '.join(map(repr, unknown))}; it takes {', '.join(names)}"
            )
    try:
        return gym.make(env_id, **env_kwargs)
    except (TypeError, AttributeError) as error:  # e.g. a string where a number belongs
        raise ValueError(f"--env-kwargs: {env_id} rejects {env_kwargs}: {error}") from None


def check_model_kwargs(algorithm: Any, model_kwargs: dict[str, Any], where: str) -> None:
    """Every key is an argument of ``algorithm`` (an SB3 class) and every value is in its range (``ValueError`` naming it)."""
    # what ejgym train sets itself, or SB3 internals, cannot come from a block
    reserved = {"self", "env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model"}
    accepted = [name for name in inspect.signature(algorithm.__init__).parameters if name not in reserved]
    unknown = sorted(set(model_kwargs) - set(accepted))
    if unknown:
        raise ValueError(
            f"{where}: {', '.join(map(repr, unknown))} is not a hyperparameter of {algorithm.__name__} here; "
            f"admissible: n_envs, n_timesteps, normalize, env_kwargs, env_wrapper, {', '.join(accepted)}"
        )
    code = [key for key in _CODE if key in model_kwargs]
    if code:
        raise ValueError(f"{where}: {', '.join(code)} is code (a class or an object) and cannot be set from a file or --set")
    ent_coef = _ENT_COEF_OFF_POLICY if issubclass(algorithm, OffPolicyAlgorithm) else _ENT_COEF_ON_POLICY
    checks = {**_CHECKS, "ent_coef": ent_coef}
    policy_kwargs = model_kwargs.get("policy_kwargs")
    if "policy_kwargs" in model_kwargs:
        check_policy_kwargs(policy_kwargs, where)
    for key, value in model_kwargs.items():
        if key in checks and not callable(value):
            admissible, words = checks[key]
            if not admissible(value):
                raise ValueError(f"{where}: {key} must be {words}, got {value!r}")
    if "top_quantiles_to_drop_per_net" in model_kwargs:
        # fewer than the policy's quantiles: those of policy_kwargs, or the default of the policy class it names
        default = _policy_default(algorithm, model_kwargs.get("policy", "MlpPolicy"), "n_quantiles")
        quantiles = (policy_kwargs or {}).get("n_quantiles", default)
        value = model_kwargs["top_quantiles_to_drop_per_net"]
        if quantiles is not None and not (_integer(0)(value) and value < quantiles):  # None: no such policy, SB3 says so
            raise ValueError(
                f"{where}: top_quantiles_to_drop_per_net must be an integer in [0, {quantiles}) (fewer than "
                f"n_quantiles of policy_kwargs), got {value!r}"
            )


def _policy_default(algorithm: Any, policy: Any, key: str) -> Any:
    """The default of ``key`` of the policy class that ``algorithm`` builds for ``policy`` (e.g. ``'MlpPolicy'``)."""
    policy_class = algorithm.policy_aliases.get(policy, policy) if isinstance(policy, str) else policy
    parameters = inspect.signature(policy_class.__init__).parameters if isinstance(policy_class, type) else {}
    return parameters[key].default if key in parameters else None


def allowed_names() -> dict[str, Any]:
    """The names a zoo string may hold (``activation_fn=nn.ReLU``, ``optimizer_class=th.optim.Adam``): the allow-list."""
    return {
        "nn.ReLU": nn.ReLU,
        "nn.Tanh": nn.Tanh,
        "nn.ELU": nn.ELU,
        "nn.LeakyReLU": nn.LeakyReLU,
        "nn.SiLU": nn.SiLU,
        "nn.GELU": nn.GELU,
        "th.optim.Adam": optim.Adam,
        "th.optim.AdamW": optim.AdamW,
        "th.optim.RMSprop": optim.RMSprop,
        "th.optim.SGD": optim.SGD,
    }


def check_policy_kwargs(policy_kwargs: Any, where: str) -> None:
    """``policy_kwargs`` (parsed: :func:`agents.hyperparams.parse_zoo_expression`) hold networks and settings in range."""
    if policy_kwargs is None:
        return
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"{where}: policy_kwargs must be dict(...) of the policy's settings, got {policy_kwargs!r}")
    for key, value in policy_kwargs.items():
        if key == "net_arch":
            layers = list(value.values()) if isinstance(value, dict) else [value]
            keys_ok = not isinstance(value, dict) or set(value) <= {"pi", "vf", "qf"}
            if not keys_ok or not all(isinstance(units, list | tuple) and all(map(_integer(1), units)) for units in layers):
                raise ValueError(f"{where}: policy_kwargs: net_arch must be {_NET_ARCH}, got {value!r}")
        elif key in ("activation_fn", "optimizer_class"):
            kind = "nn." if key == "activation_fn" else "th.optim."
            names = {name: item for name, item in allowed_names().items() if name.startswith(kind)}
            if not any(value is item for item in names.values()):
                raise ValueError(f"{where}: policy_kwargs: {key} must be one of {', '.join(names)}, got {value!r}")
        elif key == "features_extractor_class":
            raise ValueError(f"{where}: policy_kwargs: {key} is code (a class) and cannot be set from a file or --set")
        elif key in _POLICY_CHECKS:
            admissible, words = _POLICY_CHECKS[key]
            if not admissible(value):
                raise ValueError(f"{where}: policy_kwargs: {key} must be {words}, got {value!r}")


def check_normalize(normalize: dict[str, Any] | None, where: str) -> None:
    """The settings of a block's ``normalize`` (``VecNormalize``'s arguments) are known and in range."""
    if normalize is None:
        return
    unknown = [key for key in normalize if key not in NORMALIZE_SETTINGS]
    if unknown:
        raise ValueError(
            f"{where}: normalize: {', '.join(map(repr, unknown))} is not a setting of VecNormalize; "
            f"admissible: {', '.join(NORMALIZE_SETTINGS)}"
        )
    for key, value in normalize.items():
        admissible, words = NORMALIZE_SETTINGS[key]
        if not admissible(value):
            raise ValueError(f"{where}: normalize: {key} must be {words}, got {value!r}")


def check_counts(n_envs: Any, n_timesteps: Any, where: str) -> None:
    """``n_envs`` and ``n_timesteps`` of a block are positive integers."""
    for key, value in (("n_envs", n_envs), ("n_timesteps", n_timesteps)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ValueError(f"{where}: {key} must be an integer >= 1, got {value!r}")


_SEPARATORS = re.compile(r"[/\\]")


def check_run_name(run_name: str | None) -> None:
    """A run name is one folder name: no separator, not ``.`` or ``..``, not empty."""
    if run_name is None:
        return
    if not isinstance(run_name, str) or not run_name.strip() or run_name in (".", "..") or _SEPARATORS.search(run_name):
        raise ValueError(f"--run-name must be a single folder name (no '/', not '.' or '..'), got {run_name!r}")
    if Path(run_name).name != run_name or "\0" in run_name:
        raise ValueError(f"--run-name must be a single folder name, got {run_name!r}")


def check_out_folder(out: str | Path, flag: str = "--out") -> Path:
    """Create the output folder ``out`` (with its parents) or say why it cannot be."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} must be a folder, but {path} is an existing file")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"{flag}: cannot create the folder {path} ({error.strerror or error})") from None
    return path
