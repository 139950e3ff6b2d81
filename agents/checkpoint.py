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

A folder that one process works on (a run folder being trained or resumed, a benchmark's results
folder) is held with :class:`FolderLock`, created atomically and stale only when its owner is gone.
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import shutil
import socket
import time
import zipfile
from collections.abc import Callable, Iterator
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


# ---------------------------------------------------------------------- the folder lock
def pid_alive(pid: int) -> bool:
    """Whether a process with this pid exists on this machine (a zombie counts as gone)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it exists, it is someone else's
    except OverflowError:
        return False  # no such pid can exist
    try:  # a zombie (killed, not yet reaped by its parent) holds its pid but runs nothing
        status = Path(f"/proc/{pid}/stat").read_text()
        return status.rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def process_start_time(pid: int) -> str | None:
    """The kernel's start time of ``pid`` (field 22 of ``/proc/PID/stat``, Linux): tells a reused pid from its first owner."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


WRITING_SECONDS = 5.0
"""A lock file that is empty (or has no complete line) is being written by its owner for at most this long;
older, it is the remnant of a crash while writing and is stale."""


@contextlib.contextmanager
def _guard(folder: Path) -> Iterator[None]:
    """Mutual exclusion among the processes that judge (and remove) a stale lock file of ``folder``.

    A ``flock`` of the folder itself, which the kernel releases when its holder dies: without it, two
    processes that both found the same lock stale could each remove it, and the second would remove the
    first one's new lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on Linux or macOS: judging stays unguarded
        yield
        return
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)  # releases the flock


class FolderLock:
    """``<folder>/.lock``: one process at a time works on ``folder``.

    The lock file is created atomically (``O_CREAT | O_EXCL``) and holds the owner's pid, its start time
    (from ``/proc/PID/stat``) and its host. :meth:`acquire` refuses while that process lives; the lock is
    stale, and taken over, only when that process is gone (or its pid now belongs to a process with
    another start time). A lock file still being written (empty, or with no complete line) is waited for,
    never taken; one left so for more than :data:`WRITING_SECONDS` is the remnant of a crash and stale.
    A lock of another host cannot be judged from here: it is refused, naming its host and the file.
    """

    def __init__(self, folder: str | Path, what: str = "another process") -> None:
        """Lock ``folder`` (created if needed) once :meth:`acquire` succeeds; ``what`` names the owner in refusals."""
        self.folder = Path(folder)
        self.path = self.folder / ".lock"
        self.what = what
        self.held = False

    def _record(self) -> tuple[int, str | None, str | None] | None:
        """``(pid, start time, host)`` of a complete lock file, ``None`` if there is none or it is incomplete."""
        try:
            text = self.path.read_text()
        except (OSError, UnicodeDecodeError):
            return None
        if not text.endswith("\n"):
            return None
        fields = text.split()
        try:
            pid = int(fields[0])
        except (ValueError, IndexError):
            return None
        start = fields[1] if len(fields) > 1 else None
        host = fields[2] if len(fields) > 2 else None
        return pid, start, host

    def owner(self) -> int | None:
        """The pid in the lock file, if there is a complete one."""
        record = self._record()
        return record[0] if record is not None else None

    def _verdict(self) -> str:
        """``'none'`` (no lock file), ``'alive'``, ``'stale'`` or ``'writing'``."""
        try:
            age = time.time() - self.path.stat().st_mtime
        except FileNotFoundError:
            return "none"
        record = self._record()
        if record is None:
            return "writing" if age < WRITING_SECONDS else "stale"
        pid, start, host = record
        if host is not None and host != socket.gethostname():
            return "alive"
        if not pid_alive(pid):
            return "stale"
        current = process_start_time(pid)
        if start is None or current is None:
            return "alive"  # no start time to compare: the live pid holds it
        return "alive" if current == start else "stale"  # another start time: the pid was reused

    def acquire(self) -> None:
        """Take the lock, or raise ``ValueError`` naming the live owner and the lock file."""
        self.folder.mkdir(parents=True, exist_ok=True)
        content = f"{os.getpid()} {process_start_time(os.getpid()) or '-'} {socket.gethostname()}\n".encode()
        deadline = time.monotonic() + 2 * WRITING_SECONDS
        while True:
            try:
                descriptor = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pass
            else:
                try:
                    os.write(descriptor, content)
                    ours = os.fstat(descriptor).st_ino
                finally:
                    os.close(descriptor)
                try:
                    if self.path.stat().st_ino == ours:
                        self.held = True
                        return
                except FileNotFoundError:
                    pass
                continue  # judged stale while we were writing it (stalled for seconds): try again
            with _guard(self.folder):
                verdict = self._verdict()
                if verdict == "stale":
                    with contextlib.suppress(FileNotFoundError):
                        self.path.unlink()
                    continue
            if verdict == "alive":
                record = self._record()
                owner = f"pid {record[0]}" if record is not None else "a process"
                if record is not None and record[2] not in (None, socket.gethostname()):
                    owner += f" on host {record[2]}"
                raise ValueError(
                    f"{self.what} ({owner}) is working on {self.folder}; wait for it or stop it (its lock file is "
                    f"{self.path}, to delete by hand only if that process is gone)"
                )
            if verdict == "writing" and time.monotonic() > deadline:
                raise ValueError(f"could not take the lock {self.path}: it stays incomplete; delete it if no process uses it")
            time.sleep(0.005)

    def release(self) -> None:
        """Remove the lock file if this process holds it."""
        if self.held:
            record = self._record()
            if record is not None and record[0] == os.getpid():
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
        self.held = False

    def __enter__(self) -> FolderLock:
        """Acquire."""
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        """Release."""
        self.release()
