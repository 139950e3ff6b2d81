"""The benchmark's trainings on a Ray cluster (``ejgym benchmark --ray-address``): connecting, retries, Ctrl-C.

Ray is an optional dependency (``pip install "elastic-joint-gym[cluster]"``): it is imported when
``--ray-address`` is given, and handed on as the module :func:`connect_ray` returns.
"""

from __future__ import annotations

import signal
import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from experiments.processes import Interrupted, WorkerError

RAY_RETRIES = 3
"""Times a Ray task is run again after its worker process or node died (Ray's ``max_retries``)."""

RAY_GRACE_SECONDS = 60.0
"""After Ctrl-C, how long the cancelled Ray tasks may take to save their checkpoints."""

RAY_CONNECT_SECONDS = 30.0
"""How long ``--ray-address`` may take to answer (Ray itself would wait for minutes)."""


def connect_ray(address: str, jobs: int) -> Any:
    """``ray.init`` of ``address`` (``'local'``: a cluster started here with ``jobs`` CPUs), bounded in time.

    A bad address is a ``ValueError`` naming ``--ray-address``: a host that does not resolve, a port nothing
    listens on, or no Ray answering within :data:`RAY_CONNECT_SECONDS`.
    """
    try:
        import ray  # optional: only a Ray sweep needs it
    except ImportError as error:
        raise ValueError('--ray-address needs Ray: pip install "elastic-joint-gym[cluster]"') from error
    if ray.is_initialized():
        return ray
    if address == "local":
        ray.init(num_cpus=max(1, jobs), include_dashboard=False, log_to_driver=False)
        return ray
    if address != "auto":
        target = address.removeprefix("ray://")
        host, _, port = target.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"--ray-address must be HOST:PORT (port 1-65535), 'auto' or 'local', got {address!r}")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=5.0):
                pass
        except OSError as error:
            raise ValueError(f"--ray-address {address}: no Ray cluster answers there ({error.strerror or error})") from None
    outcome: list[BaseException | None] = []

    def init() -> None:
        try:  # every node needs this package installed (pip install elastic-joint-gym)
            ray.init(address=address, log_to_driver=False)
            outcome.append(None)
        except BaseException as error:  # reported in the caller's thread
            outcome.append(error)

    thread = threading.Thread(target=init, name="ray-init", daemon=True)
    thread.start()
    thread.join(RAY_CONNECT_SECONDS)
    if not outcome:
        raise ValueError(f"--ray-address {address}: no Ray cluster answered within {RAY_CONNECT_SECONDS:g} s")
    if outcome[0] is not None:
        detail = str(outcome[0]).strip().splitlines()[0] if str(outcome[0]).strip() else type(outcome[0]).__name__
        raise ValueError(f"--ray-address {address}: cannot connect to a Ray cluster ({detail})")
    return ray


def run_on_ray(
    ray: Any,
    units: Sequence[tuple[str, Any]],
    function: Callable[[Any, str], Any],
    runs_dir: str,
    on_result: Callable[[str, Any], None],
) -> None:
    """Run ``function(unit, runs_dir)`` for each ``(name, unit)`` as a Ray task; ``on_result(name, result)`` as each ends.

    Ray re-runs a task whose worker process or node died (``max_retries``, :data:`RAY_RETRIES`); the retry
    runs ``function`` again, which resumes the unit from the checkpoint in its run folder (``runs_dir`` must
    be absolute and on a file system every node sees). Ctrl-C (or ``SIGTERM``) cancels the tasks (each
    running unit saves its checkpoint, as on Ctrl-C of ``ejgym train``), keeps the results of those that
    finish within :data:`RAY_GRACE_SECONDS`, and raises :class:`Interrupted`. A unit that still fails is a
    :class:`WorkerError` after the others have finished. Ray is shut down at the end.
    """
    remote = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(function)
    futures = {remote.remote(unit, runs_dir): name for name, unit in units}
    remaining = list(futures)
    failures: list[str] = []
    try:
        while remaining:
            ready, remaining = ray.wait(remaining, num_returns=1, timeout=1.0)
            for future in ready:
                _collect(ray, future, futures[future], failures, on_result)
    except KeyboardInterrupt as interrupt:
        saved = _cancel(ray, remaining, futures, on_result)
        raise Interrupted(
            f"interrupted: the Ray tasks were cancelled, {saved} finished units kept, the running units saved "
            "their checkpoints; run the same command again to continue",
            getattr(interrupt, "signum", 2),
        ) from None
    finally:
        ray.shutdown()
    if failures:
        raise WorkerError(failures[0] + (f" (and {len(failures) - 1} more units failed)" if len(failures) > 1 else ""))


def _collect(ray: Any, future: Any, name: str, failures: list[str], on_result: Callable[[str, Any], None]) -> bool:
    """Hand on one finished task's result; a task that failed (after its retries) is noted in ``failures``."""
    try:
        result = ray.get(future)
    except ray.exceptions.TaskCancelledError:
        return False
    except ray.exceptions.RayTaskError as error:  # the unit raised (a refusal, a bug): its own message
        cause = error.as_instanceof_cause() if hasattr(error, "as_instanceof_cause") else error
        failures.append(f"{name} failed in its Ray task: {str(cause).strip().splitlines()[-1]}")
        return False
    except ray.exceptions.RayError as error:  # its worker or node was lost more often than it is retried
        failures.append(f"{name}: its Ray worker was lost {RAY_RETRIES + 1} times ({type(error).__name__})")
        return False
    on_result(name, result)
    return True


def _cancel(ray: Any, remaining: list[Any], futures: dict[Any, str], on_result: Callable[[str, Any], None]) -> int:
    """Cancel the tasks not yet collected (a running unit gets a KeyboardInterrupt: it saves its checkpoint)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the saving short
    try:
        for future in remaining:
            ray.cancel(future, force=False)
        saved, failures = 0, []
        deadline = time.monotonic() + RAY_GRACE_SECONDS
        while remaining and time.monotonic() < deadline:
            ready, remaining = ray.wait(remaining, num_returns=1, timeout=1.0)
            for future in ready:
                saved += _collect(ray, future, futures[future], failures, on_result)
        for future in remaining:  # still running after the grace period
            ray.cancel(future, force=True)
        return saved
    finally:
        signal.signal(signal.SIGINT, previous)
