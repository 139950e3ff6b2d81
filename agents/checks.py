"""Checks of user input before anything is built or written: env ids, env arguments, hyperparameters.

Each check raises ``ValueError`` naming the argument and what is admissible, so that ``ejgym``
prints one line instead of a traceback from deep inside Gymnasium or stable-baselines3, and so that
a run folder is created only once its settings are known to work.
"""

from __future__ import annotations

import inspect
import math
import re
from pathlib import Path
from typing import Any

import gymnasium as gym

import envs  # noqa: F401  (registers the ids)

# Hyperparameters of SB3's PPO and SAC with their admissible ranges: (low, high, low inclusive).
_RANGES: dict[str, tuple[float, float, bool]] = {
    "n_steps": (1, math.inf, True),
    "batch_size": (1, math.inf, True),
    "n_epochs": (1, math.inf, True),
    "buffer_size": (1, math.inf, True),
    "learning_starts": (0, math.inf, True),
    "gradient_steps": (-1, math.inf, True),
    "learning_rate": (0, math.inf, False),
    "gamma": (0, 1, False),
    "gae_lambda": (0, 1, True),
    "tau": (0, 1, False),
    "clip_range": (0, math.inf, False),
    "vf_coef": (0, math.inf, True),
    "max_grad_norm": (0, math.inf, False),
    "target_update_interval": (1, math.inf, True),
}
_INTEGERS = {"n_steps", "batch_size", "n_epochs", "buffer_size", "learning_starts", "gradient_steps", "target_update_interval"}


def registered_env(env_id: str, flag: str = "--env") -> gym.envs.registration.EnvSpec:
    """The spec of a registered id; ``ValueError`` listing the ids of this package otherwise."""
    if not isinstance(env_id, str) or env_id not in gym.registry:
        ours = sorted(key for key in gym.registry if key.startswith(("ViscoElastic", "VSA")))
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
    """Every key is an argument of ``algorithm`` (an SB3 class) and every known number is in its range."""
    # what ejgym train sets itself, or SB3 internals, cannot come from a block
    reserved = {"self", "env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model"}
    accepted = [name for name in inspect.signature(algorithm.__init__).parameters if name not in reserved]
    unknown = sorted(set(model_kwargs) - set(accepted))
    if unknown:
        raise ValueError(
            f"{where}: {', '.join(map(repr, unknown))} is not a hyperparameter of {algorithm.__name__} here; "
            f"admissible: n_envs, n_timesteps, normalize, env_kwargs, env_wrapper, {', '.join(accepted)}"
        )
    for key, value in model_kwargs.items():
        if key not in _RANGES or callable(value):
            continue
        low, high, inclusive = _RANGES[key]
        if key == "gradient_steps" and value == -1:
            continue
        number_ok = isinstance(value, int | float) and not isinstance(value, bool)
        if key in _INTEGERS and not (isinstance(value, int) and not isinstance(value, bool)):
            raise ValueError(f"{where}: {key} must be an integer >= {low:g}, got {value!r}")
        if key in _INTEGERS and not low <= value:
            raise ValueError(f"{where}: {key} must be an integer >= {low:g}, got {value!r}")
        if not number_ok or not (low <= value if inclusive else low < value) or not value <= high or math.isnan(value):
            interval = f"{'[' if inclusive else '('}{low:g}, {high:g}{']' if high < math.inf else ')'}"
            raise ValueError(f"{where}: {key} must be a number in {interval}, got {value!r}")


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
