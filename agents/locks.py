"""A lock on a folder that one process works on (a run folder being trained or resumed, a benchmark's results folder).

The lock file is created atomically and is stale only when its owner is gone (:class:`FolderLock`).
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path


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
