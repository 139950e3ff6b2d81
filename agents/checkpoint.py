"""Files of a training run written atomically, and a checkpoint whose parts belong together.

A run can be killed at any instant (``kill -9``, a full disk, a power cut of the worker): every file
it leaves must be either the old complete one or the new complete one. Single files are written to a
temporary name beside the target and moved over it with ``os.replace``. A checkpoint has several
parts (model with optimiser, replay buffer, normalisation statistics, ``state.json``) that must come
from the same step: they are written into ``checkpoint.partial/`` and that folder is swapped in
for ``checkpoint/`` (via ``checkpoint.old/``, which :func:`checkpoint_ready` puts back if a crash
fell between the two renames). ``state.json`` is written last, so a checkpoint folder without it
is incomplete.

The ``.zip`` and ``.pkl`` files are pickles (stable-baselines3's format): loading one runs whatever
code it holds. Resume only runs you made or trust.

A folder that one process works on is held with :class:`agents.locks.FolderLock`.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import zipfile
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

STATE = "state.json"
_DAMAGED = (EOFError, pickle.UnpicklingError, zipfile.BadZipFile, OSError, ValueError, KeyError, AttributeError)
_DAMAGED += (AssertionError, RuntimeError)  # SB3 asserts on a zip without data, torch raises on a cut tensor


class CheckpointError(ValueError):
    """A checkpoint part that cannot be read: names the file and what to do."""


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training, after the checkpoint was saved; the message says where and how to go on."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "interrupted"


MODEL_SUFFIX = "_model.zip"
"""A run folder's saved models are ``<name>_model.zip`` (``best``, ``final``, ``clone``); its checkpoint's is ``model.zip``."""


def normalizer_file(model_file: str) -> str:
    """The file name of the observation statistics saved beside the model file ``model_file`` (a name, not a path).

    ``<name>_model.zip`` (how a run saves ``best``, ``final`` and ``clone``) has ``<name>_vecnormalize.pkl``; the
    checkpoint's ``model.zip`` has ``vecnormalize.pkl``; any other ``X.zip`` has ``X_vecnormalize.pkl``.
    """
    if model_file == "model.zip":
        return "vecnormalize.pkl"
    if model_file.endswith(MODEL_SUFFIX) and len(model_file) > len(MODEL_SUFFIX):
        return model_file[: -len(MODEL_SUFFIX)] + "_vecnormalize.pkl"
    return Path(model_file).stem + "_vecnormalize.pkl"


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace``."""
    path = Path(path)
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(text)
    os.replace(partial, path)


def atomic_save(path: str | Path, save: Callable[[Path], Any]) -> None:
    """``save(temporary path)`` then move it over ``path`` (the temporary name keeps the suffix SB3 expects)."""
    path = Path(path)
    partial = path.with_name(f".partial.{path.name}")
    save(partial)
    os.replace(partial, path)


def _partial(directory: Path) -> Path:
    return directory.with_name(directory.name + ".partial")


def _old(directory: Path) -> Path:
    return directory.with_name(directory.name + ".old")


def write_checkpoint(directory: str | Path, write_parts: Callable[[Path], None], state: Callable[[], dict[str, Any]]) -> None:
    """Write a whole checkpoint: ``write_parts(folder)`` then ``state()`` as ``state.json``, swapped in as one."""
    directory = Path(directory)
    partial, old = _partial(directory), _old(directory)
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    write_parts(partial)
    (partial / STATE).write_text(json.dumps(state(), indent=2, default=float))
    checkpoint_ready(directory)  # a crash may have left checkpoint.old/ alone: put it back first
    if directory.exists():
        shutil.rmtree(old, ignore_errors=True)
        os.replace(directory, old)
    os.replace(partial, directory)
    shutil.rmtree(old, ignore_errors=True)


def checkpoint_ready(directory: str | Path) -> bool:
    """Whether a complete checkpoint is at ``directory`` (after putting back one a crash left as ``.old``)."""
    directory = Path(directory)
    old = _old(directory)
    if not directory.exists() and (old / STATE).exists():
        os.replace(old, directory)
    return (directory / STATE).exists() or (directory / "model.zip").exists()  # model.zip alone: an older run


def read_state(directory: str | Path) -> dict[str, Any]:
    """``state.json`` of a checkpoint; :class:`CheckpointError` naming it if it is missing or damaged."""
    path = Path(directory) / STATE
    try:
        state = json.loads(path.read_text())
    except FileNotFoundError:
        raise CheckpointError(f"{path} is missing: the checkpoint is incomplete; {_advice(directory)}") from None
    except (OSError, ValueError) as error:
        raise CheckpointError(f"{path} is damaged ({error}); {_advice(directory)}") from None
    if not isinstance(state, dict) or not isinstance(state.get("num_timesteps"), int):
        raise CheckpointError(f"{path} is not a checkpoint state (no num_timesteps); {_advice(directory)}")
    state.setdefault("evaluations", [])
    state.setdefault("best_score", float("-inf"))
    return state


def load_part(path: str | Path, load: Callable[[], Any]) -> Any:
    """``load()`` of one checkpoint part; a truncated or damaged file gives :class:`CheckpointError` naming it."""
    path = Path(path)
    try:
        return load()
    except CheckpointError:
        raise
    except _DAMAGED as error:
        detail = str(error) or type(error).__name__
        raise CheckpointError(f"{path} is damaged ({detail}); {_advice(path.parent)}") from None


def _advice(directory: str | Path) -> str:
    return f"delete {directory} to train the run again from the start, or restore the file from a copy"


def checkpoint_problem(directory: str | Path, normaliser: bool, replay_buffer: bool) -> str | None:
    """What is missing from, or damaged in, the checkpoint at ``directory`` (``None``: it can be resumed).

    ``normaliser``: the run normalises its observations, so ``vecnormalize.pkl`` must be there (a model
    resumed without its statistics would see raw observations); ``replay_buffer``: an off-policy run,
    whose ``replay_buffer.pkl`` must be there once it has trained. Checks what can be checked without
    loading a pickle: the parts exist, ``state.json`` is a state, the zip files are whole.
    """
    directory = Path(directory)
    if not checkpoint_ready(directory):
        return f"{directory} holds no checkpoint"
    try:
        state = read_state(directory)
    except CheckpointError as error:
        return str(error).split(";")[0]
    model = directory / "model.zip"
    if not model.exists():
        return f"{model} is missing"
    if not _whole_zip(model):
        return f"{model} is damaged (not a whole zip file)"
    if normaliser and not (directory / "vecnormalize.pkl").exists():
        return f"{directory / 'vecnormalize.pkl'} (the observation normaliser) is missing"
    if replay_buffer and state["num_timesteps"] > 0 and not (directory / "replay_buffer.pkl").exists():
        return f"{directory / 'replay_buffer.pkl'} is missing from the checkpoint of an off-policy run"
    for part in ("vecnormalize.pkl", "replay_buffer.pkl"):
        path = directory / part
        if path.exists() and path.stat().st_size == 0:
            return f"{path} is empty"
    return None


def _whole_zip(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as archive:
            return archive.testzip() is None
    except (OSError, zipfile.BadZipFile, ValueError, EOFError):
        return False


def recorded_train_seconds(run_dir: Path, state: dict[str, Any]) -> float:
    """The wall-clock seconds a run spent up to its checkpoint (``state``, read from ``run_dir/checkpoint``).

    A checkpoint from before the wall-clock was recorded: the finished run's own record
    (``evaluations.json`` at the same step), else the span from the run's creation to the checkpoint.
    """
    if "train_seconds" in state:
        return float(state["train_seconds"])
    record = run_dir / "evaluations.json"
    if record.exists():
        summary = json.loads(record.read_text())
        if summary.get("timesteps") == state["num_timesteps"] and "train_seconds" in summary:
            return float(summary["train_seconds"])
    created = datetime.fromisoformat(json.loads((run_dir / "config.json").read_text())["created"])
    return max(0.0, (run_dir / "checkpoint" / STATE).stat().st_mtime - created.timestamp())
