"""Worker processes that die with their parent, stop on Ctrl-C, and a lock on a results folder.

A benchmark trains its agents in spawned worker processes. Three things must hold whatever happens
to the main process:

- **Workers die with it.** Each worker asks the kernel for ``SIGKILL`` when its parent dies
  (``prctl(PR_SET_PDEATHSIG)`` on Linux) and, as a portable fallback, watches its parent's pid from
  a thread. ``kill -9`` of the main process leaves no worker training into the run folders.
- **Ctrl-C stops the sweep within seconds.** ``SIGINT`` (to the whole process group, or to the
  main process alone, which forwards it) lets each running unit save its checkpoint; nothing new
  starts; the main process raises :class:`Interrupted`. ``SIGTERM`` of the main process does the same.
- **One sweep per results folder.** :class:`FolderLock` (:mod:`agents.checkpoint`) holds a lock file
  created atomically with the owner's pid and start time; a second sweep on the same folder refuses
  to start while the owner lives and takes a stale lock (its owner gone) over.
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from agents.locks import FolderLock, pid_alive

GRACE_SECONDS = 60.0
"""How long an interrupted worker may take to save its checkpoint before it is killed."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or ``SIGTERM``) stopped the work; the message says what was saved and how to go on."""

    def __init__(self, message: str = "interrupted", signum: int = signal.SIGINT) -> None:
        super().__init__(message)
        self.signum = signum

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "interrupted"


# ---------------------------------------------------------------------- the lock
# The lock lives with the run folders it also guards (agents import nothing from experiments).
__all__ = ["FolderLock", "Interrupted", "Task", "WorkerError", "commit_file", "pid_alive", "run_in_workers"]


# ---------------------------------------------------------------------- signals of the main process
@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, ``SIGTERM`` raises :class:`Interrupted` as Ctrl-C would (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Interrupted("terminated", signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# ---------------------------------------------------------------------- the worker side
_state = {"running": False, "interrupted": False}


def _on_sigint(signum: int, frame: Any) -> None:
    # The first Ctrl-C interrupts the unit (it saves its checkpoint); the copies that follow (the
    # group's signal and the one the main process forwards) must not interrupt that save.
    if _state["interrupted"]:
        return
    _state["interrupted"] = True
    if _state["running"]:
        raise KeyboardInterrupt


def die_with_parent(parent_pid: int) -> None:
    """Make this process end when ``parent_pid`` (its parent) does: prctl on Linux, a watchdog thread anywhere."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            pr_set_pdeathsig = 1
            libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog below still works
            pass
    if os.getppid() != parent_pid:  # the parent died before we got here
        os._exit(1)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(1.0)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _worker_main(key: str, function: Callable[..., Any], args: tuple[Any, ...], results: Any, parent_pid: int) -> None:
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, _on_sigint)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked since its start (_sigint_deferred)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if _state["interrupted"]:
        results.put((key, "interrupted", None))
        return
    _state["running"] = True
    try:
        value = function(*args)
    except KeyboardInterrupt:
        _state["running"] = False
        results.put((key, "interrupted", None))
        return
    except ValueError as error:  # a refusal (bad setting, damaged checkpoint): its one-line message says it all
        _state["running"] = False
        results.put((key, "error", str(error)))
        return
    except BaseException as error:  # a bug: the main process shows the worker's traceback
        _state["running"] = False
        results.put((key, "error", "".join(traceback.format_exception(error)).rstrip()))
        return
    _state["running"] = False
    results.put((key, "done", value))


# ---------------------------------------------------------------------- the main side
@dataclass(frozen=True)
class Task:
    """One unit of work for :func:`run_in_workers`: ``function(*args)`` in a fresh process."""

    key: str
    function: Callable[..., Any]
    args: tuple[Any, ...] = ()


class WorkerError(RuntimeError):
    """A unit raised in its worker; the message holds the worker's traceback."""


def run_in_workers(
    tasks: Sequence[Task],
    jobs: int,
    on_result: Callable[[str, Any], None],
    on_start: Callable[[str, int], None] | None = None,
    grace_seconds: float = GRACE_SECONDS,
) -> None:
    """Run ``tasks``, ``jobs`` at a time, each in its own spawned process; ``on_result(key, value)`` in this one.

    Raises :class:`Interrupted` after Ctrl-C (or ``SIGTERM``): the running units have saved their
    checkpoints (or were killed after ``grace_seconds``), nothing new was started. Raises
    :class:`WorkerError` for the first unit that failed, after the others running with it finished.
    """
    context = get_context("spawn")
    results = context.Queue()
    pending = list(tasks)
    running: dict[str, Any] = {}
    failures: list[str] = []
    with sigterm_as_interrupt():
        try:
            while pending or running:
                while pending and len(running) < jobs and not failures:
                    task = pending.pop(0)
                    with _sigint_deferred():  # a Ctrl-C meanwhile stops it too: it is in ``running`` first
                        running[task.key] = _start(context, task, results)
                    if on_start is not None:
                        on_start(task.key, running[task.key].pid)
                if not running:
                    break
                _collect(results, running, on_result, failures, timeout=1.0)
        except KeyboardInterrupt as interrupt:
            _stop(running, results, on_result, grace_seconds)
            signum = getattr(interrupt, "signum", signal.SIGINT)
            raise Interrupted(
                "interrupted: the running units saved their checkpoints and nothing new was started; "
                "run the same command again to continue",
                signum,
            ) from None
        finally:
            for process in running.values():  # only after an unexpected error: leave nothing behind
                process.kill()
            results.close()
    if failures:
        raise WorkerError(failures[0])


def _start(context: Any, task: Task, results: Any) -> Any:
    """Start a worker (within :func:`_sigint_deferred`: it starts with SIGINT blocked)."""
    process = context.Process(
        target=_worker_main, args=(task.key, task.function, task.args, results, os.getpid()), name=task.key, daemon=True
    )
    process.start()
    return process


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold a Ctrl-C back while a worker starts, and raise it (``KeyboardInterrupt``) once the worker is started.

    SIGINT is blocked in this thread: the worker inherits the mask through exec, so that a Ctrl-C during its imports
    prints no traceback from its bootstrap, and :func:`_worker_main` unblocks it once its own handler is installed
    (a SIGINT sent meanwhile is then taken, not lost). Here, a SIGINT another thread takes in the meantime is
    recorded by a handler, and a pending one is taken when the mask is lifted. (Ignoring SIGINT instead, as this
    did before, discarded a Ctrl-C that arrived while a worker started: the sweep ran on.)
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a pending SIGINT goes to the recorder ...
        signal.signal(signal.SIGINT, previous)  # ... which runs before the handler changes (CPython checks first)
    if caught:
        raise KeyboardInterrupt


def _collect(
    results: Any, running: dict[str, Any], on_result: Callable[[str, Any], None], failures: list[str], timeout: float
) -> None:
    """Take one message (or notice a worker that died without one)."""
    try:
        key, status, value = results.get(timeout=timeout)
    except queue.Empty:
        for key, process in list(running.items()):
            if not process.is_alive():
                process.join()
                del running[key]
                failures.append(f"the worker of {key} died (exit code {process.exitcode}) without a result")
        return
    process = running.pop(key, None)
    if process is not None:
        process.join(timeout=30)
    if status == "done":
        on_result(key, value)
    elif status == "error":
        failures.append(f"{key} failed in its worker: {value}")
    else:  # interrupted although this process was not (a signal sent to the worker alone)
        raise KeyboardInterrupt


def _stop(running: dict[str, Any], results: Any, on_result: Callable[[str, Any], None], grace_seconds: float) -> None:
    """Interrupt the running workers, keep what they finish, kill what outlives the grace period."""
    deadline = time.monotonic() + grace_seconds
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if threading.current_thread() is threading.main_thread() else None
    try:
        while running and time.monotonic() < deadline:
            for process in running.values():  # again each round: a worker still starting ignored the first
                if process.is_alive() and process.pid is not None:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(process.pid, signal.SIGINT)
            try:
                key, status, value = results.get(timeout=0.5)
            except queue.Empty:
                for key, process in list(running.items()):
                    if not process.is_alive():
                        process.join()
                        del running[key]
                continue
            process = running.pop(key, None)
            if process is not None:
                process.join(timeout=10)
            if status == "done":  # it finished before it saw the signal: keep the result
                on_result(key, value)
        for process in running.values():
            process.kill()
            process.join(timeout=10)
        running.clear()
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def commit_file(path: str | Path | Sequence[str | Path], message: str, attempts: int = 10) -> bool:
    """``git commit`` one file (or several files and folders) and only it; True when it is committed as it is now.

    A sweep runs for hours beside other work in the same checkout (a second sweep, a study, the
    developer's own git commands), so a busy index is retried with a growing pause, and a commit
    that still cannot be made is reported, not raised: the file stays in the work tree and the
    next commit of it takes it along.
    """
    import subprocess

    paths = [str(path)] if isinstance(path, str | Path) else [str(item) for item in path]
    for attempt in range(attempts):
        added = subprocess.run(["git", "add", "--", *paths], capture_output=True, text=True)
        if added.returncode == 0:
            staged = subprocess.run(["git", "diff", "--cached", "--quiet", "--", *paths], capture_output=True)
            if staged.returncode == 0:
                return True  # nothing to commit: the file is already committed as it is
            committed = subprocess.run(["git", "commit", "-q", "-m", message, "--", *paths], capture_output=True, text=True)
            if committed.returncode == 0:
                return True
        time.sleep(1.0 + attempt)
    return False
