"""The settings of one training run (:class:`TrainConfig`), as given and as recorded in a run folder."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from agents.checks import check_run_name, registered_env
from agents.guided import GUIDED
from agents.hyperparams import ALGOS, Hyperparams, load_hyperparams
from agents.search import SEARCH_ALGORITHM, check_search


@dataclass
class TrainConfig:
    """Every setting of one training run; saved as ``config.json`` beside the run."""

    algo: str
    """A name of :data:`agents.algorithms.ALGORITHMS`."""
    env_id: str
    """A registered id: a problem's env or one of its presets (:mod:`agents.problems`)."""
    seed: int = 0
    """Seed of the algorithm, the environments and the evaluation episodes."""
    timesteps: int | None = None
    """Training budget in environment steps; ``None`` takes ``n_timesteps`` of the YAML block."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the environment, on top of the YAML block's ``env_kwargs``."""
    hyperparams_file: str | None = None
    """A zoo-format YAML file; default ``agents/hyperparams/<algo>.yml``."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Hyperparameters replacing those of the YAML block (same keys and syntax)."""
    out: str = "runs"
    """Folder that receives the run folder."""
    run_name: str | None = None
    """Name of the run folder inside ``out``, a single folder name; default ``<env>__<algo>__<seed>__<UTC time>``."""
    eval_freq: int = 20_000
    """Evaluate every this many environment steps (0: never during training)."""
    eval_episodes: int = 3
    """Deterministic validation episodes per evaluation (seeds ``VALIDATION_SEED + i``, :mod:`agents.episode_sets`):
    the ones that choose the selected model (``best_model.zip``)."""
    curve_test_episodes: int = 0
    """Also score each evaluation's policy on the first this many test episodes (``TEST_SEED + i``), for the
    learning curve on test episodes; never used to choose anything (0: not scored)."""
    checkpoint_freq: int = 50_000
    """Rewrite the latest checkpoint every this many environment steps."""
    torch_threads: int = 1
    """``torch.set_num_threads``: 1 lets two runs share two cores without oversubscription."""
    device: str = "cpu"
    """Torch device."""
    progress_bar: bool = True
    """Show stable-baselines3's progress bar (needs tqdm and rich)."""
    verbose: int = 0
    """Verbosity of stable-baselines3."""
    curriculum: dict[str, float] | None = None
    """Envs with ``set_tolerance`` only (a goal-box tolerance): tighten the goal box during training,
    e.g. ``{"tolerance_start": 0.1, "fraction": 0.5}``: the training envs' tolerance goes geometrically from
    ``tolerance_start`` to the task's own (``tolerance_end``, default the env's tolerance) over the first
    ``fraction`` of the budget. Evaluation always uses the task's own goal box."""
    wall_clock_budget: float | None = None
    """Stop the run when its wall-clock (training, the periodic validation evaluations and a guided method's
    pretraining, over all resumed parts) reaches this many seconds; ``timesteps`` stays the cap. ``None``: the
    budget is ``timesteps`` alone. The benchmark gives every algorithm the same (issue 13)."""
    guided: dict[str, Any] | None = None
    """Train with the optimum (:mod:`agents.guided`): ``{"method": "curriculum" | "bc" | "dagger", setting: value}``.
    Such an agent is reported apart from pure RL."""
    search: dict[str, Any] | None = None
    """:data:`agents.search.SEARCH_ALGORITHM` under a ``wall_clock_budget`` only: after RL, a local search on
    the output layer of the best model (:mod:`agents.search`, pure RL), e.g. ``{"share": 0.2, "sigma": 0.3}``:
    RL gets ``1 - share`` of the budget (its schedules end there), the search the rest. ``None``: no search."""

    def __post_init__(self) -> None:
        """Validate the settings."""
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {self.algo!r}")
        registered_env(self.env_id, "env_id (--env)")
        check_run_name(self.run_name)
        for name in ("eval_freq", "checkpoint_freq"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.eval_episodes < 1:
            raise ValueError(f"eval_episodes must be >= 1, got {self.eval_episodes!r}")
        if self.curve_test_episodes < 0:
            raise ValueError(f"curve_test_episodes must be >= 0, got {self.curve_test_episodes!r}")
        if self.timesteps is not None and self.timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {self.timesteps!r}")
        if self.torch_threads < 1:
            raise ValueError(f"torch_threads must be >= 1, got {self.torch_threads!r}")
        budget = self.wall_clock_budget
        if budget is not None and not (isinstance(budget, int | float) and np.isfinite(budget) and budget > 0):
            raise ValueError(f"wall_clock_budget must be a number of seconds > 0, got {self.wall_clock_budget!r}")
        if self.guided is not None:
            if not isinstance(self.guided, dict) or self.guided.get("method") not in GUIDED:
                raise ValueError(f"guided must be a dict with 'method' among {', '.join(GUIDED)}, got {self.guided!r}")
        if self.search is not None:
            check_search(self.search)
            if self.algo != SEARCH_ALGORITHM:
                raise ValueError(f"search (the output-layer search) needs algo {SEARCH_ALGORITHM!r}, got {self.algo!r}")
            if self.wall_clock_budget is None:
                raise ValueError("search needs a wall_clock_budget: the search runs in its share of it")
        if self.curriculum is not None:
            unknown = set(self.curriculum) - {"tolerance_start", "tolerance_end", "fraction"}
            if unknown or "tolerance_start" not in self.curriculum:
                raise ValueError(
                    f"curriculum needs tolerance_start (and optionally tolerance_end, fraction), got {self.curriculum!r}"
                )
            if not 0.0 < float(self.curriculum.get("fraction", 0.5)) <= 1.0:
                raise ValueError(f"curriculum fraction must lie in (0, 1], got {self.curriculum.get('fraction')!r}")

    def resolved_hyperparams(self) -> tuple[dict[str, Any], Hyperparams]:
        """The YAML block with the overrides, raw and preprocessed."""
        block = load_hyperparams(self.algo, self.env_id, self.hyperparams_file)
        block.update(self.overrides)
        try:
            return block, Hyperparams.from_block(block)
        except (SyntaxError, NameError, TypeError, ImportError, AttributeError) as error:  # a zoo string that is no expression
            raise ValueError(f"hyperparameters (--set/--hyperparams) of {self.env_id}: {error}") from None

    def default_run_name(self) -> str:
        """``env__algo__seed__time``, as CleanRL names its runs."""
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        return f"{self.env_id}__{self.algo}__{self.seed}__{stamp}"


_DISPLAY = ("progress_bar", "verbose", "torch_threads", "device")
"""Settings of how a run is shown and where it computes, not of what it trains: a resumed run takes the caller's."""


def resumed_config(config: TrainConfig, run_dir: Path) -> TrainConfig:
    """The config of the run in ``run_dir`` resumed by ``config``.

    The run's own settings with ``config``'s display settings (:data:`_DISPLAY`) and budget; a setting of
    ``config`` that differs from both its default and the run's own is refused, not ignored.
    """
    recorded = recorded_config(run_dir)
    defaults = TrainConfig(algo=config.algo, env_id=config.env_id)
    for name in (f.name for f in dataclasses.fields(TrainConfig)):
        if name in (*_DISPLAY, "timesteps", "algo", "env_id"):
            continue
        given, own = getattr(config, name), recorded.get(name, getattr(defaults, name))
        if given != getattr(defaults, name) and given != own:
            raise ValueError(
                f"{name} {given!r} cannot change the resumed run in {run_dir} (it has {own!r}); "
                "--resume takes the run's own settings"
            )
    display = {name: getattr(config, name) for name in _DISPLAY}
    return TrainConfig(**{**recorded, **display, "timesteps": config.timesteps or recorded["timesteps"]})


def recorded_config(run_dir: str | Path) -> dict[str, Any]:
    """The :class:`TrainConfig` fields recorded in ``<run_dir>/config.json`` (``ValueError`` naming what is missing)."""
    path = Path(run_dir) / "config.json"
    if not Path(run_dir).is_dir():
        raise ValueError(f"--resume: no run folder at {run_dir}")
    try:
        recorded = json.loads(path.read_text())["config"]
    except FileNotFoundError:
        raise ValueError(f"--resume: {run_dir} is not a run folder (no config.json)") from None
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"--resume: {path} is damaged ({error}); it cannot be resumed") from None
    fields = {f.name for f in dataclasses.fields(TrainConfig)}
    if not isinstance(recorded, dict) or not {"algo", "env_id"} <= set(recorded):
        raise ValueError(f"--resume: {path} records no algo and env_id; it cannot be resumed")
    return {key: value for key, value in recorded.items() if key in fields}
